"""Targets given as photographs: measured with calib.measure before the stages, kept in measurements/."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from campaign_helpers import fake_study_text, write_study

from calib.campaign import load_study, run_campaign
from calib.campaign.measurements import photographs_a_drum
from calib.errors import StudyError
from calib.measure import encode_photo, synthetic_drum_photo, synthetic_pile_photo


def test_photo_target_is_measured_and_recorded(tmp_path):
    """Two photographs give the target (their mean angle), a result file and an overlay each."""
    truths = []
    for i, (left, right) in enumerate([(30.0, 32.0), (31.0, 33.0)]):
        photo = synthetic_pile_photo(rng=i + 1, left_angle_deg=left, right_angle_deg=right)
        (tmp_path / f"pile{i + 1}.png").write_bytes(encode_photo(photo.image))
        truths.append(photo.repose_angle_deg)
    study = load_study(write_study(tmp_path, fake_study_text(target='photos = ["pile1.png", "pile2.png"]')))
    out = tmp_path / "out"
    run_campaign(study, out, backend="inline", until="ascent")
    resolved = json.loads((out / "study.json").read_text())["target"]
    assert abs(resolved["value"] - sum(truths) / 2) < 1.0 and resolved["sd"] is not None
    for name in ("pile1", "pile2"):
        data = json.loads((out / "measurements" / f"{name}.json").read_text())
        assert abs(data["repose_angle_deg"] - resolved["value"]) < 2.0 and data["photo_sha256"]
        assert (out / "measurements" / f"{name}_overlay.png").stat().st_size > 1000
    ascent = json.loads((out / "stages/ascent/decision.json").read_text())
    assert f"relative error to {resolved['value']:g}" in ascent["reason"]


def test_missing_photo_is_named(tmp_path):
    """A photograph that is not there is an error naming it and its key, before any run."""
    path = write_study(tmp_path, fake_study_text(target='photos = ["nowhere.jpg"]'))
    with pytest.raises(StudyError, match=r"\[target\] photos\[0\]: nowhere\.jpg does not exist"):
        load_study(path)


TWO_TESTS = Path(__file__).resolve().parents[1] / "data" / "studies" / "two_tests_fake.toml"


def _two_test_study(tmp_path, drum_target: str) -> Path:
    """The two-test example (lift + drum) with the drum's target replaced, run until the screening."""
    text = TWO_TESTS.read_text().split("[stages]")[0]
    text = text.replace('target = { response = "dynamic_angle_deg", value = 36.0, sd = 0.5, source = "dynamic angle '
                        'of the fake drum" }', f"target = {{ {drum_target} }}")
    assert drum_target in text
    path = tmp_path / "two.toml"
    path.write_text(text)
    return path


def test_a_further_tests_drum_photos_are_measured_as_a_drum(tmp_path):
    """[[tests]] target.photos of the drum test: each drum photograph is measured as a rotating drum (not as a pile),
    the test's target is their mean with their sd, and its files carry the test's name."""
    truths = []
    for i, angle in enumerate((35.0, 37.0)):
        photo = synthetic_drum_photo(rng=i + 3, angle_deg=angle)
        (tmp_path / f"drum{i + 1}.png").write_bytes(encode_photo(photo.image))
        truths.append(photo.left_angle_deg)
    path = _two_test_study(tmp_path, 'response = "dynamic_angle_deg", photos = ["drum1.png", "drum2.png"]')
    study = load_study(path)
    assert study.tests[0].target.value is None and len(study.tests[0].target.photos) == 2
    out = tmp_path / "out"
    run_campaign(study, out, backend="inline", until="screening")
    resolved = json.loads((out / "study.json").read_text())
    drum = resolved["tests"][0]["target"]
    assert drum["value"] == pytest.approx(sum(truths) / 2, abs=0.5) and drum["sd"] == pytest.approx(1.41, abs=0.5)
    assert resolved["target"]["value"] == 31.07  # the main target as given
    for name in ("drum-drum1", "drum-drum2"):
        data = json.loads((out / "measurements" / f"{name}.json").read_text())
        assert data["test"] == "drum" and data["mode"] == "drum" and data["photo_sha256"]
        assert (out / "measurements" / f"{name}_overlay.png").stat().st_size > 1000


def test_a_further_test_with_one_photo_and_no_sd_is_refused(tmp_path):
    """One photograph gives no sd, and a study of several tests weighs each by its sd: a one-line error naming the
    test, before any run."""
    photo = synthetic_drum_photo(rng=4, angle_deg=36.0)
    (tmp_path / "drum1.png").write_bytes(encode_photo(photo.image))
    study = load_study(_two_test_study(tmp_path, 'response = "dynamic_angle_deg", photos = ["drum1.png"]'))
    with pytest.raises(StudyError, match=r"\[\[tests\]\] 1 target photos: one photograph gives no sd"):
        run_campaign(study, tmp_path / "out", backend="inline", until="screening")
    assert not list((tmp_path / "out").glob("stages/*/decision.json"))


def test_a_further_tests_missing_photo_is_named(tmp_path):
    path = _two_test_study(tmp_path, 'response = "dynamic_angle_deg", sd = 0.5, photos = ["nowhere.png"]')
    with pytest.raises(StudyError, match=r"\[\[tests\]\] 1 target\.photos\[0\]: nowhere\.png does not exist"):
        load_study(path)


@pytest.mark.parametrize("rig, drum", [("drum", True), ("fake_drum", True), ("cylinder_lift", False),
                                       ("funnel", False), ("fake_repose", False)])
def test_drum_rigs_photographs_are_measured_as_drums(rig, drum):
    """The main target's photos too: a drum study's (cotton_drum's rig) are drum images, a lift's or a funnel's
    piles."""
    assert photographs_a_drum(rig) is drum
