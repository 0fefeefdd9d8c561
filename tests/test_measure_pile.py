"""Static-pile photographs: accuracy on a fixed synthetic subset, tilt, scale, warnings, errors."""

from __future__ import annotations

import dataclasses
import json

import cv2
import numpy as np
import pytest

from calib.errors import MeasureError
from calib.measure import (
    PileResult,
    draw_overlay,
    encode_photo,
    measure_pile_image,
    synthetic_pile_photo,
)
from calib.measure.synthetic_camera import apply_camera

#: The regression subset: seeds 0-7 of the generator, as they come, PNG and JPEG alternating.
SUBSET = range(8)


def _decoded(photo, fmt: str, quality: int = 80) -> np.ndarray:
    return cv2.imdecode(
        np.frombuffer(encode_photo(photo.image, fmt, quality), np.uint8), cv2.IMREAD_COLOR
    )


@pytest.fixture(scope="module")
def subset_errors():
    """Flank and mean-angle errors on the fixed subset."""
    flank, mean = [], []
    for seed in SUBSET:
        photo = synthetic_pile_photo(rng=seed)
        result = measure_pile_image(_decoded(photo, "jpg" if seed % 2 else "png"))
        flank += [
            result.left_angle_deg - photo.left_angle_deg,
            result.right_angle_deg - photo.right_angle_deg,
        ]
        mean.append(result.repose_angle_deg - photo.repose_angle_deg)
    return np.abs(flank), np.abs(mean)


def test_fixed_subset_meets_the_accuracy_goal(subset_errors):
    """On the fixed subset the flank errors have median <= 0.3° and maximum <= 1.0°."""
    flank, mean = subset_errors
    assert np.median(flank) <= 0.3
    assert flank.max() <= 1.0
    assert mean.max() <= 0.6


def test_camera_roll_is_corrected():
    """A photo taken with the camera rolled 3° gives the tilt and the true flank angles."""
    photo = synthetic_pile_photo(rng=11, tilt_deg=3.0, left_angle_deg=30.0, right_angle_deg=36.0)
    result = measure_pile_image(photo.image)
    assert result.base_tilt_deg == pytest.approx(3.0, abs=0.2)
    assert result.left_angle_deg == pytest.approx(30.0, abs=0.8)
    assert result.right_angle_deg == pytest.approx(36.0, abs=0.8)


@pytest.mark.parametrize("polarity", ["dark", "light"])
def test_polarity_is_found(polarity):
    """A dark pile on a light background and the reverse are both measured, polarity reported."""
    photo = synthetic_pile_photo(
        rng=21, polarity=polarity, left_angle_deg=38.0, right_angle_deg=38.0
    )
    result = measure_pile_image(photo.image)
    assert result.polarity == polarity
    assert result.repose_angle_deg == pytest.approx(38.0, abs=0.6)


def test_scale_gives_millimetres():
    """With pixels per mm the height and base width are reported in mm and metres."""
    photo = synthetic_pile_photo(rng=4)
    result = measure_pile_image(photo.image, px_per_mm=4.0)
    assert result.height_mm == pytest.approx(result.height_px / 4.0)
    assert result.base_width_mm == pytest.approx(result.base_width_px / 4.0)
    assert result.height_m == pytest.approx(result.height_px / 4000.0)
    assert result.height_px == pytest.approx(photo.details["height_px"], rel=0.25)


def test_file_gray_and_float_inputs_agree(tmp_path):
    """A file path, a gray array and a float image give the same angles."""
    photo = synthetic_pile_photo(rng=6)
    path = tmp_path / "pile.png"
    path.write_bytes(encode_photo(photo.image, "png"))
    from_file = measure_pile_image(path)
    gray = cv2.cvtColor(photo.image, cv2.COLOR_BGR2GRAY)
    from_gray = measure_pile_image(gray)
    from_float = measure_pile_image(gray.astype(np.float32) / 255.0)
    assert from_file.source == str(path)
    for other in (from_gray, from_float):
        assert other.left_angle_deg == pytest.approx(from_file.left_angle_deg, abs=0.05)
        assert other.right_angle_deg == pytest.approx(from_file.right_angle_deg, abs=0.05)


def test_result_serialises_with_the_required_keys():
    """``to_dict`` is JSON-ready and holds the angle, both flanks and both R²."""
    result = measure_pile_image(synthetic_pile_photo(rng=2).image)
    data = json.loads(json.dumps(result.to_dict(points=True)))
    for key in (
        "repose_angle_deg",
        "left_angle_deg",
        "right_angle_deg",
        "left_r2",
        "right_r2",
        "warnings",
    ):
        assert key in data
    assert data["repose_angle_deg"] == pytest.approx(
        0.5 * (data["left_angle_deg"] + data["right_angle_deg"]), abs=1e-3
    )
    assert len(data["boundary_points"]) == result.boundary_points.shape[0]
    assert result.left.window[0] >= 0.1 and result.left.window[1] <= 0.9


def _drawn_pile(shape: str) -> np.ndarray:
    """A plain dark pile on a dark plate, light background: a dome, or a small steep cone."""
    if shape == "dome":
        image = np.full((720, 1280, 3), 225, np.uint8)
        image[600:620] = 60
        cv2.ellipse(image, (640, 600), (420, 300), 0, 180, 360, (60, 60, 60), -1, cv2.LINE_AA)
    else:
        image = np.full((160, 240, 3), 225, np.uint8)
        image[130:140] = 60
        cv2.fillPoly(
            image,
            [np.array([[100, 130], [120, 90], [140, 130]], np.int32)],
            (60, 60, 60),
            cv2.LINE_AA,
        )
    return image


def test_curved_flanks_give_a_low_r2_warning_in_result_and_overlay():
    """A dome has no straight flank: the fit is flagged, and the overlay shows the warning."""
    image = _drawn_pile("dome")
    result = measure_pile_image(image, min_r2=0.999)
    assert any("R²" in warning for warning in result.warnings)
    quiet = dataclasses.replace(result, warnings=())
    banner = slice(0, 160)
    assert np.any(draw_overlay(image, result)[banner] != draw_overlay(image, quiet)[banner])


def test_small_pile_warns_about_few_points():
    """A pile only 40 px wide gets a warning that too few boundary points were fitted."""
    result = measure_pile_image(_drawn_pile("triangle"))
    assert any("boundary points" in warning for warning in result.warnings)


def test_overlay_has_the_image_size():
    """The overlay is a BGR copy of the image, the original left untouched."""
    photo = synthetic_pile_photo(rng=3)
    before = photo.image.copy()
    overlay = draw_overlay(photo.image, measure_pile_image(photo.image))
    assert overlay.shape == photo.image.shape
    assert np.array_equal(photo.image, before)
    assert isinstance(measure_pile_image(photo.image), PileResult)


def _empty_scene() -> np.ndarray:
    """A plain wall under strong vignetting and a lighting gradient, with sensor noise."""
    rng = np.random.default_rng(0)
    wall = np.full((720, 1280, 3), 150, np.uint8)
    return apply_camera(wall, rng, gradient=0.3, vignette=0.3, blur_px=1.0, noise=5.0)


def _two_heaps(plate: str) -> np.ndarray:
    photo = synthetic_pile_photo(rng=8, tilt_deg=0.0, plate=plate, clutter=0)
    half = cv2.resize(photo.image, (640, 720), interpolation=cv2.INTER_AREA)
    return np.hstack([half, half])


def _cut(side: str) -> np.ndarray:
    image = synthetic_pile_photo(rng=9, clutter=0).image
    result = measure_pile_image(image)
    crest_x, crest_y = result.boundary_points[np.argmin(result.boundary_points[:, 1])]
    if side == "left":
        return image[:, int(crest_x) :]
    if side == "right":
        return image[:, : int(crest_x)]
    return image[int(crest_y) + 30 :, :]


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: np.full((480, 640, 3), 180, np.uint8), "no pile"),
        (lambda: _empty_scene(), "no pile"),
        (lambda: synthetic_pile_photo(rng=5, clutter=0).image[:150, :], "no pile"),
        (lambda: _two_heaps("band"), "two separate heaps"),
        (lambda: _two_heaps("none"), "two separate heaps"),
        (lambda: _cut("left"), "cut by the left image border"),
        (lambda: _cut("right"), "cut by the right image border"),
        (lambda: _cut("top"), "cut by the top image border"),
        (lambda: np.zeros((20, 20), np.uint8), "too small"),
    ],
)
def test_bad_images_raise_a_one_line_error(make, message):
    """Images that cannot be measured raise MeasureError (exit status 2) naming the image."""
    with pytest.raises(MeasureError) as caught:
        measure_pile_image(make(), source="photo.jpg")
    text = str(caught.value)
    assert message in text and text.startswith("photo.jpg: ") and "\n" not in text
    assert caught.value.exit_code == 2


@pytest.mark.parametrize("scale", [0.6, 1.0, 2.0])
def test_overlay_text_sits_on_its_outline(scale):
    """The coloured letters lie inside their black outline along the whole line.

    With OpenCV 5 a thicker black copy underneath drifted out of register: the advance of its
    glyphs grows with the stroke, and by the end of a warning line the yellow text stood
    some 20 px short of its outline.
    """
    from calib.measure.overlay import YELLOW, _text

    canvas = np.full((240, 1600, 3), 235, np.uint8)
    _text(canvas, "WARNING: right flank: R2 0.920 below 0.95 (low-confidence fit)", (10, 120), scale, YELLOW)
    yellow = (canvas[..., 2] > 200) & (canvas[..., 1] > 150) & (canvas[..., 0] < 100)
    black = canvas.max(axis=2) < 60
    ys, xs = np.nonzero(yellow)
    bys, bxs = np.nonzero(black)
    margin = 2 * max(1, round(scale)) + 1
    assert xs.size and bxs.size
    assert abs(int(xs.max()) - int(bxs.max())) <= margin and abs(int(xs.min()) - int(bxs.min())) <= margin
    assert abs(int(ys.max()) - int(bys.max())) <= margin and abs(int(ys.min()) - int(bys.min())) <= margin
