"""A side view of a simulated pile, drawn like a photograph, to be measured like one.

The spheres (or clump members) are projected orthographically onto the vertical plane seen
along ``view_axis``: each is a filled disc of its radius at its (horizontal, z) position, so
the outline is the same silhouette a camera far away would see. The plate is a band of the
pile's class under the lowest sphere bottom, across the whole width, so the measurement finds
the base line on its shoulders, exactly as on a photo of a pile on a plate. Colours and size
default to a 1280 x 720 photograph of a dark pile on a light background.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np

from calib.errors import MeasureError

__all__ = ["check_particles", "horizontal_extent_m", "pile_render_scale", "render_pile"]

#: Fraction of the image width and height the pile may fill when the scale is automatic.
FILL_WIDTH, FILL_HEIGHT = 0.8, 0.6
#: Height of the plate line, as a fraction of the image height from the top.
PLATE_ROW = 0.8
#: Sub-pixel bits used when drawing the discs.
_SHIFT = 4


def _numeric_array(values, name: str, source: str) -> np.ndarray:
    """``values`` as a float array; text, bools, objects or ragged lists are a :class:`MeasureError`."""
    try:
        array = np.asarray(values)
    except ValueError as exc:  # ragged nested lists
        raise MeasureError(f"{source}: {name} is not an array of numbers ({exc})") from None
    if array.dtype.kind not in "iuf":
        kinds = {"U": "text", "S": "bytes", "b": "true/false values", "O": "Python objects", "c": "complex numbers"}
        raise MeasureError(
            f"{source}: {name} must be numbers (metres), got {kinds.get(array.dtype.kind, 'values')} "
            f"of type {array.dtype}"
        )
    return array.astype(float)


def check_particles(
    positions_m: np.ndarray, radii_m: np.ndarray, source: str = "particles"
) -> tuple[np.ndarray, np.ndarray]:
    """Validate positions (N x 3, metres, z up) and radii (N, metres) and return them as floats.

    Raises
    ------
    MeasureError
        Wrong shapes, fewer than 20 particles, non-finite values or non-positive radii.
    """
    positions = _numeric_array(positions_m, "positions", source)
    radii = _numeric_array(radii_m, "radii", source)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise MeasureError(
            f"{source}: positions must be an N x 3 array, got shape {positions.shape}"
        )
    if radii.shape != (positions.shape[0],):
        raise MeasureError(
            f"{source}: radii must be an array of {positions.shape[0]} values, got shape {radii.shape}"
        )
    if positions.shape[0] < 20:
        raise MeasureError(
            f"{source}: only {positions.shape[0]} particles, too few for a pile (at least 20)"
        )
    if not (np.all(np.isfinite(positions)) and np.all(np.isfinite(radii))):
        raise MeasureError(f"{source}: positions or radii contain NaN or infinite values")
    if np.any(radii <= 0):
        raise MeasureError(f"{source}: radii must be positive")
    return positions, radii


def _axes(view_axis: str) -> int:
    if view_axis not in ("x", "y"):
        raise ValueError(f"view_axis must be 'x' or 'y', got {view_axis!r}")
    return 1 if view_axis == "x" else 0


def horizontal_extent_m(
    positions_m: np.ndarray, radii_m: np.ndarray, *, view_axis: Literal["x", "y"] = "y"
) -> tuple[float, float]:
    """Left and right end, in metres, of everything on the plate in the side view along ``view_axis``.

    Every sphere is in the frame: straws and a skirt of grains spread over the plate touch the
    pile, so a frame that cut off even the outermost 0.5 % left the pile touching the image
    border (measured as "cut by the border": 13 of 20 side views of 10 quick rice-straw piles, all
    10 of 5 quick soil piles with a skirt).
    """
    horizontal = np.asarray(positions_m, dtype=float)[:, _axes(view_axis)]
    radii = np.asarray(radii_m, dtype=float)
    return float(np.min(horizontal - radii)), float(np.max(horizontal + radii))


def pile_render_scale(
    positions_m: np.ndarray,
    radii_m: np.ndarray,
    *,
    view_axis: Literal["x", "y"] = "y",
    image_size: tuple[int, int] = (1280, 720),
    base_z: float | None = None,
) -> float:
    """The automatic scale of :func:`render_pile`: pixels per metre fitting the pile in the image."""
    positions, radii = check_particles(positions_m, radii_m)
    low, high = horizontal_extent_m(positions, radii, view_axis=view_axis)
    width_m = high - low
    base = float(np.min(positions[:, 2] - radii)) if base_z is None else float(base_z)
    height_m = float(np.max(positions[:, 2] + radii) - base)
    width_px, height_px = image_size
    return min(FILL_WIDTH * width_px / width_m, FILL_HEIGHT * height_px / max(height_m, 1e-12))


def render_pile(
    positions_m: np.ndarray,
    radii_m: np.ndarray,
    *,
    view_axis: Literal["x", "y"] = "y",
    px_per_m: float | None = None,
    image_size: tuple[int, int] = (1280, 720),
    base_z: float | None = None,
    pile_bgr: tuple[int, int, int] = (45, 70, 105),
    background_bgr: tuple[int, int, int] = (235, 235, 235),
    plate_bgr: tuple[int, int, int] = (70, 70, 70),
) -> np.ndarray:
    """Render the side view of a simulated pile as a BGR photograph.

    Parameters
    ----------
    positions_m : ndarray, shape (n, 3)
        Sphere (or clump member) centres in metres, z up.
    radii_m : ndarray, shape (n,)
        Their radii in metres.
    view_axis : {"y", "x"}
        The camera looks along this axis: ``"y"`` shows x horizontally, ``"x"`` shows y.
    px_per_m : float, optional
        Scale; by default everything on the plate fills 80 % of the width, or the pile 60 % of
        the height (:func:`pile_render_scale`).
    image_size : (width, height)
        Image size in pixels.
    base_z : float, optional
        Height of the plate; default the lowest sphere bottom.
    pile_bgr, background_bgr, plate_bgr : BGR colours
        A dark pile on a light background by default; the plate is of the pile's class.

    Returns
    -------
    ndarray of uint8, shape (height, width, 3)
        The pile sits on the plate line at 80 % of the image height, centred horizontally.

    Examples
    --------
    >>> from calib.measure.synthetic_spheres import synthetic_sphere_pile
    >>> pile = synthetic_sphere_pile(rng=0, n_spheres=300, angle_deg=30.0)
    >>> render_pile(pile.positions, pile.radii).shape
    (720, 1280, 3)
    """
    positions, radii = check_particles(positions_m, radii_m)
    width_px, height_px = image_size
    if px_per_m is None:
        px_per_m = pile_render_scale(
            positions, radii, view_axis=view_axis, image_size=image_size, base_z=base_z
        )
    if not (np.isfinite(px_per_m) and px_per_m > 0):
        raise MeasureError(
            f"particles: scale must be a positive number of pixels per metre, got {px_per_m!r}"
        )
    horizontal = positions[:, _axes(view_axis)]
    base = float(np.min(positions[:, 2] - radii)) if base_z is None else float(base_z)
    centre = 0.5 * sum(horizontal_extent_m(positions, radii, view_axis=view_axis))
    plate_row = PLATE_ROW * height_px
    x_px = width_px / 2 + (horizontal - centre) * px_per_m
    y_px = plate_row - (positions[:, 2] - base) * px_per_m
    r_px = np.maximum(radii * px_per_m, 0.5)
    image = np.empty((height_px, width_px, 3), dtype=np.uint8)
    image[:] = background_bgr
    plate_top = int(round(plate_row))
    plate_thickness = max(4, int(0.02 * height_px))
    image[plate_top : plate_top + plate_thickness] = plate_bgr
    scale = 1 << _SHIFT
    centres = np.round(np.column_stack([x_px, y_px]) * scale).astype(np.int64)
    sizes = np.round(r_px * scale).astype(np.int64)
    for (cx, cy), size in zip(centres.tolist(), sizes.tolist(), strict=True):
        cv2.circle(image, (cx, cy), size, pile_bgr, -1, cv2.LINE_AA, _SHIFT)
    return image
