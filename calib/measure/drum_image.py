"""The dynamic angle of repose in a rotating drum, from one image or a series of frames.

Pipeline: find the drum circle (Hough transform on a reduced copy, or the centre and radius
given by the user), keep the inside of the drum, threshold it into bed and empty drum (the
polarity follows from the top of the drum, which is empty), take the bed connected to the
bottom of the drum, read its free surface column by column, and fit a least-squares line on
the central region: the surface points within ``central_fraction`` x R of the foot of the
perpendicular from the drum axis onto the surface (0.6 R by default). The angle of that line
to the image horizontal is the dynamic angle; the two halves of the central region are also
fitted, so an S-shaped surface shows.

A video or a folder of frames gives the mean and standard deviation over frames
(:func:`measure_drum_frames`); the circle is found once, on the first frame.
"""

from __future__ import annotations

import math
import os

import cv2
import numpy as np

from calib.errors import MeasureError
from calib.measure.flanks import fit_line
from calib.measure.results import DrumResult, DrumSeriesResult, FlankFit
from calib.measure.segmentation import segment_material
from calib.measure.sources import as_gray, check_min_r2, iter_frames, read_image

__all__ = ["find_drum_circle", "measure_drum_frames", "measure_drum_image"]

#: The bed is segmented inside this fraction of the drum radius (the wall and its rim are out).
INSIDE_FRACTION = 0.92
#: Long side of the reduced copy searched for the drum circle.
HOUGH_LONG_SIDE = 480


def find_drum_circle(image: np.ndarray, source: str = "image") -> tuple[float, float, float]:
    """Find the drum: the strongest large circle (Hough gradient method), inner rim preferred.

    Returns
    -------
    (cx, cy, radius) in pixels

    Raises
    ------
    MeasureError
        No circle of at least a quarter of the short image side is found.
    """
    gray = as_gray(image, source)
    scale = HOUGH_LONG_SIDE / max(gray.shape)
    small = cv2.resize(gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), 1.5)
    short = min(small.shape)
    circles = cv2.HoughCircles(
        small,
        cv2.HOUGH_GRADIENT,
        dp=1.0,
        minDist=short,
        param1=120,
        param2=40,
        minRadius=int(0.25 * short),
        maxRadius=int(0.55 * short),
    )
    if circles is None:
        raise MeasureError(f"{source}: no drum circle found (give --drum-center and --drum-radius)")
    cx, cy, radius = (float(v) / scale for v in circles[0][0])
    return cx, cy, _inner_radius(gray, cx, cy, radius)


def _inner_radius(gray: np.ndarray, cx: float, cy: float, radius: float) -> float:
    """The innermost strong circular edge near ``radius`` (the inner wall, not the rim's outside).

    Looks at the median grey level on circles of growing radius over the upper half of the drum
    (empty in any measurable image) and takes the first edge at least a quarter as strong as the
    strongest between 0.8 and 1.1 radii. A rim of the wall's own colour shows no inner edge;
    then the outer one is kept, and the 0.92 R mask still excludes a rim of up to 8 % R.
    """
    angles = np.radians(np.arange(-165.0, -14.0, 2.0))
    radii = np.arange(0.8 * radius, 1.1 * radius, 1.0)
    xs = np.clip(np.round(cx + np.outer(radii, np.cos(angles))).astype(int), 0, gray.shape[1] - 1)
    ys = np.clip(np.round(cy + np.outer(radii, np.sin(angles))).astype(int), 0, gray.shape[0] - 1)
    smooth = cv2.GaussianBlur(gray, (0, 0), 1.5).astype(float)
    ring = np.median(smooth[ys, xs], axis=1)
    edge = np.abs(np.gradient(ring))
    if edge.max() <= 0:
        return radius
    strong = np.flatnonzero(edge >= 0.25 * edge.max())
    first = strong[0]
    run_end = first
    while run_end + 1 < edge.size and edge[run_end + 1] >= 0.25 * edge.max():
        run_end += 1
    peak = first + int(np.argmax(edge[first : run_end + 1]))
    return float(radii[peak])


def _check_circle(circle, shape, source: str) -> tuple[float, float, float]:
    try:
        cx, cy, radius = (float(v) for v in circle)
    except (TypeError, ValueError) as exc:
        raise MeasureError(
            f"{source}: drum circle must be (cx, cy, radius), got {circle!r}"
        ) from exc
    height, width = shape[:2]
    if not (radius > 10 and 0 <= cx < width and 0 <= cy < height):
        raise MeasureError(
            f"{source}: drum circle {circle!r} is not inside the {width}x{height} image"
        )
    return cx, cy, radius


def _fit(x: np.ndarray, y: np.ndarray, window: tuple[float, float]) -> FlankFit:
    slope, intercept, r2 = fit_line(x, y)
    x_ends = np.array([x.min(), x.max()])
    y_ends = intercept + slope * x_ends
    return FlankFit(
        angle_deg=abs(math.degrees(math.atan(slope))),
        r2=r2,
        n_points=int(x.size),
        segment=((float(x_ends[0]), float(y_ends[0])), (float(x_ends[1]), float(y_ends[1]))),
        window=window,
    )


def _trimmed(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Mask of points within 3 robust standard deviations of a line fitted to all of them."""
    slope, intercept, _ = fit_line(x, y)
    residual = y - (intercept + slope * x)
    spread = 1.4826 * float(np.median(np.abs(residual))) + 0.5
    return np.abs(residual) <= 3.0 * spread


def _free_surface(mask: np.ndarray, cx: float, cy: float, radius: float, source: str):
    """Top of the bed connected to the drum bottom, column by column, away from the wall."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise MeasureError(f"{source}: no bed found at the bottom of the drum")
    bottom = (int(round(cx)), int(round(cy + 0.85 * radius)))
    touching = [c for c in contours if cv2.pointPolygonTest(c, bottom, False) >= 0]
    filled = np.zeros_like(mask)
    cv2.drawContours(filled, touching or [max(contours, key=cv2.contourArea)], -1, 255, cv2.FILLED)
    columns = np.flatnonzero(filled.any(axis=0))
    top = np.argmax(filled[:, columns] > 0, axis=0).astype(float)
    x = columns.astype(float)
    wall_gap = 3.0 * max(3, min(mask.shape) // 150)
    off_wall = np.hypot(x - cx, top - cy) < INSIDE_FRACTION * radius - wall_gap
    if off_wall.sum() < 10:
        raise MeasureError(f"{source}: no free surface found inside the drum")
    return x[off_wall], top[off_wall]


def _drum_warnings(
    surface: FlankFit,
    left: FlankFit,
    right: FlankFit,
    coverage: float,
    min_r2: float,
    min_points: int,
) -> list[str]:
    """Warnings for a low-confidence surface fit, a curved surface or a short surface."""
    warnings = []
    if surface.r2 < min_r2:
        warnings.append(f"surface fit: R² {surface.r2:.3f} below {min_r2:g} (low-confidence fit)")
    if surface.n_points < min_points:
        warnings.append(
            f"surface fit: only {surface.n_points} boundary points (fewer than {min_points})"
        )
    if abs(left.angle_deg - right.angle_deg) > 5.0:
        warnings.append(
            f"surface halves differ by {abs(left.angle_deg - right.angle_deg):.1f}° (curved surface)"
        )
    if coverage < 0.75:
        warnings.append("the free surface covers less than three quarters of the central region")
    return warnings


def measure_drum_image(
    image: np.ndarray | str | os.PathLike,
    *,
    drum_circle: tuple[float, float, float] | None = None,
    central_fraction: float = 0.6,
    polarity: str = "auto",
    min_r2: float = 0.95,
    min_points: int = 20,
    source: str | None = None,
) -> DrumResult:
    """Measure the dynamic angle of repose of the bed in a rotating-drum image.

    Parameters
    ----------
    image : ndarray or path
        The drum seen along its axis (gray, BGR or BGRA array, or an image file).
    drum_circle : (cx, cy, radius), optional
        The drum's inner wall in pixels; found with a Hough transform when not given.
    central_fraction : float
        Half-length of the fitted central region of the free surface, in drum radii.
    polarity : {"auto", "dark", "light"}
        Whether the bed is darker or lighter than the empty part of the drum.
    min_r2, min_points
        Below these the result carries a warning.
    source : str, optional
        Name used in errors and in the result.

    Raises
    ------
    MeasureError
        Unreadable image, no drum circle, no bed or no free surface inside the drum.

    Examples
    --------
    >>> from calib.measure.synthetic_drum import synthetic_drum_photo
    >>> photo = synthetic_drum_photo(rng=2, angle_deg=35.0)
    >>> abs(measure_drum_image(photo.image).repose_angle_deg - photo.left_angle_deg) < 1.0
    True
    """
    if isinstance(image, (str, os.PathLike)):
        source = source or str(image)
        check_min_r2(min_r2, source)
        image = read_image(image)
    source = source or "image"
    check_min_r2(min_r2, source)
    if not 0.1 <= central_fraction <= 0.9:
        raise MeasureError(
            f"{source}: central fraction {central_fraction} is outside 0.1-0.9 drum radii"
        )
    gray = as_gray(image, source)
    if drum_circle is None:
        drum_circle = find_drum_circle(gray, source)
    cx, cy, radius = _check_circle(drum_circle, gray.shape, source)
    height, width = gray.shape
    ys, xs = np.ogrid[:height, :width]
    distance = np.sqrt((xs - cx) ** 2 + (ys - cy) ** 2)
    inside = distance < INSIDE_FRACTION * radius
    empty_cap = inside & (ys < cy - 0.75 * radius)
    bed_cap = inside & (ys > cy + 0.75 * radius)
    if not empty_cap.any() or not bed_cap.any():
        raise MeasureError(f"{source}: the drum circle is cut by the image border")
    material = segment_material(gray, empty_cap, polarity=polarity, region=inside)
    bed = material.mask > 0
    if bed[bed_cap].mean() < 0.5:
        raise MeasureError(f"{source}: no bed found at the bottom of the drum")
    if bed[empty_cap].mean() > 0.5:
        raise MeasureError(f"{source}: the drum looks full (no empty space above the bed)")
    x, top = _free_surface(material.mask, cx, cy, radius, source)
    keep = _trimmed(x, top)
    slope, intercept, _ = fit_line(x[keep], top[keep])
    direction = np.array([1.0, slope]) / math.hypot(1.0, slope)
    foot_t = cx * direction[0] + (cy - intercept) * direction[1]
    foot = np.array([0.0, intercept]) + foot_t * direction
    along = (x - foot[0]) * direction[0] + (top - foot[1]) * direction[1]
    central = np.abs(along) <= central_fraction * radius
    if central.sum() < 4:
        raise MeasureError(
            f"{source}: the free surface does not reach the central region of the drum"
        )
    xc, yc, ac = x[central], top[central], along[central]
    keep = _trimmed(xc, yc)
    xc, yc, ac = xc[keep], yc[keep], ac[keep]
    surface = _fit(xc, yc, (-central_fraction, central_fraction))
    left_half, right_half = ac <= 0, ac >= 0
    if left_half.sum() < 3 or right_half.sum() < 3:
        raise MeasureError(f"{source}: the free surface covers only one side of the drum centre")
    left = _fit(xc[left_half], yc[left_half], (-central_fraction, 0.0))
    right = _fit(xc[right_half], yc[right_half], (0.0, central_fraction))
    warnings = _drum_warnings(
        surface, left, right, np.ptp(ac) / (2 * central_fraction * radius), min_r2, min_points
    )
    return DrumResult(
        surface=surface,
        left=left,
        right=right,
        rising_side="right" if slope < 0 else "left",
        drum_circle=(cx, cy, radius),
        boundary_points=np.column_stack([xc, yc]),
        polarity=material.polarity,
        warnings=tuple(warnings),
        source=source,
    )


def measure_drum_frames(
    path: str | os.PathLike,
    *,
    every: int = 1,
    max_frames: int | None = None,
    drum_circle: tuple[float, float, float] | None = None,
    **options,
) -> DrumSeriesResult:
    """Measure every frame of a video, a folder of images or one image of a rotating drum.

    Frames that cannot be measured are listed in ``failed``; the drum circle is found once on
    the first frame unless given. Options are passed to :func:`measure_drum_image`.

    Raises
    ------
    MeasureError
        The path cannot be read, or no frame could be measured.
    """
    source = str(path)
    if "min_r2" in options:  # refused once, not frame by frame
        check_min_r2(options["min_r2"], source)
    central = options.get("central_fraction", 0.6)
    if not (isinstance(central, (int, float)) and 0.1 <= central <= 0.9):  # also nan
        raise MeasureError(f"{source}: central fraction {central} is outside 0.1-0.9 drum radii")
    results, labels, failed = [], [], []
    for label, frame in iter_frames(path, every=every, max_frames=max_frames):
        try:
            if drum_circle is None:
                drum_circle = find_drum_circle(frame, f"{source} ({label})")
            results.append(
                measure_drum_image(
                    frame, drum_circle=drum_circle, source=f"{source} ({label})", **options
                )
            )
            labels.append(label)
        except MeasureError as exc:
            failed.append(f"{label}: {str(exc).split(': ', 1)[-1]}")
    if not results:
        reason = failed[0] if failed else "no frames"
        raise MeasureError(f"{source}: no frame could be measured ({reason})")
    return DrumSeriesResult(tuple(results), tuple(labels), tuple(failed), source)
