"""Overlay images: what was measured, drawn on the picture it was measured on.

The overlay is what a user looks at to trust a number, and what the report embeds: the
boundary points used (red), the fitted flank or surface lines extended a little (green), the
base line or drum circle (blue), the angles with their R², and any warning in a red banner.
:func:`write_image` writes atomically (:func:`calib.output_paths.write_atomic`: a temporary
file beside the target, then ``os.replace``), so an interrupted or failed run never leaves
half an image, or a temporary file, behind.
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from calib.errors import MeasureError
from calib.measure.results import DrumResult, FlankFit, PileResult
from calib.output_paths import write_atomic

__all__ = ["IMAGE_SUFFIXES", "draw_overlay", "encode_image", "encode_png", "image_format", "write_image"]

RED, GREEN, BLUE, WHITE, BLACK, YELLOW = (
    (40, 40, 230),
    (60, 200, 60),
    (230, 120, 30),
    (255, 255, 255),
    (0, 0, 0),
    (0, 215, 255),
)


def _to_bgr(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        return cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
    return image.copy()


def _point(xy) -> tuple[int, int]:
    return int(round(float(xy[0]))), int(round(float(xy[1])))


def _extended(segment, fraction: float = 0.12):
    (x0, y0), (x1, y1) = segment
    dx, dy = x1 - x0, y1 - y0
    return (x0 - fraction * dx, y0 - fraction * dy), (x1 + fraction * dx, y1 + fraction * dy)


def _text(canvas: np.ndarray, text: str, origin: tuple[int, int], scale: float, colour) -> None:
    """``text`` in ``colour`` with a black outline, readable on light and dark pictures.

    The outline is the same text, at the same thickness, shifted by a pixel or two in eight
    directions: OpenCV 5 sets its glyphs' advance by the stroke thickness, so a thicker
    black copy underneath (the usual outline) drifts out of register along the line.
    """
    thickness = max(1, int(round(2 * scale)))
    reach = max(1, int(round(scale)))
    x, y = origin
    for dx in (-reach, 0, reach):
        for dy in (-reach, 0, reach):
            if dx or dy:
                cv2.putText(canvas, text, (x + dx, y + dy), cv2.FONT_HERSHEY_SIMPLEX, scale, BLACK,
                            thickness, cv2.LINE_AA)
    cv2.putText(canvas, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, colour, thickness, cv2.LINE_AA)


def _draw_fit(canvas: np.ndarray, fit: FlankFit, label: str, scale: float, line_px: int, labels: bool = True) -> None:
    """The fitted line, and its angle and R² written beside it, outside the pile."""
    start, end = _extended(fit.segment)
    cv2.line(canvas, _point(start), _point(end), GREEN, line_px, cv2.LINE_AA)
    if not labels:
        return
    (x0, y0), (x1, y1) = fit.segment
    text = f"{label} {fit.angle_deg:.2f} deg  R2 {fit.r2:.4f}"
    size = 0.6 * scale
    (text_width, _), _ = cv2.getTextSize(
        text, cv2.FONT_HERSHEY_SIMPLEX, size, max(1, int(round(2 * size)))
    )
    gap = int(14 * scale)
    x_mid, y_mid = int(0.5 * (x0 + x1)), int(0.5 * (y0 + y1)) - gap
    x_text = x_mid - text_width - gap if label == "L" else x_mid + gap
    x_text = int(np.clip(x_text, 0, max(0, canvas.shape[1] - text_width)))
    _text(canvas, text, (x_text, y_mid), size, GREEN)


def _banner(canvas: np.ndarray, lines: list[str], warnings: tuple[str, ...], scale: float) -> None:
    step = int(30 * scale)
    for row, line in enumerate(lines):
        _text(canvas, line, (int(12 * scale), step * (row + 1)), 0.8 * scale, WHITE)
    for row, warning in enumerate(warnings):
        y = step * (len(lines) + row + 1)
        _text(canvas, f"WARNING: {warning}", (int(12 * scale), y), 0.6 * scale, YELLOW)


def draw_overlay(image: np.ndarray, result: PileResult | DrumResult, *, labels: bool = True,
                 line_px: int | None = None) -> np.ndarray:
    """Draw a measurement on a copy of the image it was measured on.

    Parameters
    ----------
    image : ndarray
        The measured image (gray, BGR or BGRA).
    result : PileResult or DrumResult
        An image measurement (``method == "image"`` for piles).
    labels : bool
        Write the angles, R² and warnings on the picture (False: only the lines and points,
        for a figure that states the numbers in its own, larger type).
    line_px : int, optional
        Width of the drawn lines in pixels (default: 2 per 720 px of the shorter side).

    Returns
    -------
    ndarray of uint8, shape (h, w, 3)
    """
    if isinstance(result, PileResult) and result.method != "image":
        raise ValueError("only image measurements can be drawn on an image (render the pile first)")
    canvas = _to_bgr(np.ascontiguousarray(image))
    scale = max(0.6, min(canvas.shape[:2]) / 720.0)
    line_px = max(1, int(round(2 * scale))) if line_px is None else max(1, int(line_px))
    points = np.round(result.boundary_points).astype(np.int32).reshape(-1, 1, 2)
    if isinstance(result, PileResult):
        start, end = result.base_line
        cv2.line(canvas, _point(start), _point(end), BLUE, line_px, cv2.LINE_AA)
        cv2.polylines(canvas, [points], False, RED, max(1, line_px - 1), cv2.LINE_AA)
        _draw_fit(canvas, result.left, "L", scale, line_px, labels)
        _draw_fit(canvas, result.right, "R", scale, line_px, labels)
        lines = [
            f"angle of repose {result.repose_angle_deg:.2f} deg",
            f"left {result.left_angle_deg:.2f}  right {result.right_angle_deg:.2f}"
            f"  base tilt {result.base_tilt_deg:.2f}",
        ]
        if result.height_mm is not None and result.base_width_mm is not None:
            lines.append(f"height {result.height_mm:.1f} mm  base {result.base_width_mm:.1f} mm")

    else:
        cx, cy, radius = result.drum_circle
        cv2.circle(canvas, _point((cx, cy)), int(round(radius)), BLUE, line_px, cv2.LINE_AA)
        for point in points[:, 0, :]:
            cv2.circle(canvas, (int(point[0]), int(point[1])), max(1, line_px - 1), RED, -1)
        start, end = _extended(result.surface.segment, 0.25)
        cv2.line(canvas, _point(start), _point(end), GREEN, line_px, cv2.LINE_AA)
        lines = [
            f"dynamic angle {result.repose_angle_deg:.2f} deg  R2 {result.surface.r2:.4f}",
            f"halves {result.left.angle_deg:.2f} / {result.right.angle_deg:.2f}  rising {result.rising_side}",
        ]
    if labels:
        _banner(canvas, lines, result.warnings, scale)
    return canvas


def encode_png(image: np.ndarray) -> bytes:
    """PNG bytes of an image (for embedding in a report)."""
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise ValueError("OpenCV could not encode the image as PNG")
    return data.tobytes()


#: The image formats an overlay can be written in (by suffix; no suffix is PNG).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


def image_format(path: str | os.PathLike) -> str:
    """The suffix of the format ``path`` is written in (no suffix: ``.png``).

    Raises
    ------
    MeasureError
        Unknown suffix (names ``path``).
    """
    suffix = Path(path).suffix.lower() or ".png"
    if suffix not in IMAGE_SUFFIXES:
        raise MeasureError(f"{path}: cannot write an overlay in this format (use .png or .jpg)")
    return suffix


def encode_image(path: str | os.PathLike, image: np.ndarray) -> bytes:
    """The bytes of ``image`` in the format of ``path``'s suffix (:func:`image_format`)."""
    ok, data = cv2.imencode(image_format(path), image)
    if not ok:
        raise MeasureError(f"{path}: OpenCV could not encode the overlay")
    return data.tobytes()


def write_image(path: str | os.PathLike, image: np.ndarray) -> Path:
    """Write an image atomically; the format follows the suffix (.png, .jpg, ...).

    Raises
    ------
    MeasureError
        Unknown suffix or the folder cannot be written.
    """
    path = Path(path)
    return write_atomic(path, encode_image(path, image), error=MeasureError)
