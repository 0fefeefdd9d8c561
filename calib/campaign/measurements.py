"""Targets given as photographs: measure each with calib.measure, write its result and overlay.

For ``[target] photos = [...]`` (and a ``[[tests]]`` entry's ``target.photos``) every photograph
is measured as its rig's test is photographed: a rotating drum's (a rig that reports
``dynamic_angle_deg``) with :func:`calib.measure.measure_drum_image`, a pile's with
:func:`calib.measure.measure_pile_image`. ``measurements/<name>.json`` is the result's
``to_dict(points=True)`` (plus the photo and its SHA-256) and ``measurements/<name>_overlay.png``
the photo with the measurement drawn on it (:func:`calib.measure.draw_overlay`); ``<name>`` is
the photo's file name without its suffix, prefixed ``<test>-`` for a further test's. The target
is the mean angle, its sd the photos' sample sd (or the target's ``sd`` for a single photo; a
study of several tests needs one, to weigh the test).
"""

from __future__ import annotations

from pathlib import Path

from calib.campaign.layout import StudyLayout
from calib.campaign.records import sha256_file, write_json
from calib.campaign.study import Study, TestSpec
from calib.errors import StudyError
from calib.intervals import mean_and_sd
from calib.measure import draw_overlay, measure_drum_image, measure_pile_image, read_image, write_image
from calib.runs.rigs import rig_responses

__all__ = ["measure_target", "photographs_a_drum"]


def photographs_a_drum(rig: str) -> bool:
    """Whether the rig's test is a rotating drum (it reports ``dynamic_angle_deg``): its photographs
    are drum images, not piles."""
    return "dynamic_angle_deg" in (rig_responses(rig) or ())


def _measure_photo(photo: str, rig: str, px_per_mm: float | None, overlay_path: Path):
    image = read_image(photo)
    if photographs_a_drum(rig):
        result = measure_drum_image(image, source=photo)
    else:
        result = measure_pile_image(image, px_per_mm=px_per_mm, source=photo)
    write_image(overlay_path, draw_overlay(image, result))
    return result


def _where(study: Study, test: TestSpec) -> str:
    if study.is_main_test(test):
        return "[target]"
    return f"[[tests]] {[t.name for t in study.tests].index(test.name) + 1} target"


def _measure_test(study: Study, test: TestSpec, layout: StudyLayout, logger) -> tuple[float, float | None]:
    """Measure one test's photographs; their mean angle and sd (the given sd for one photo)."""
    main = study.is_main_test(test)
    angles = []
    for photo in test.target.photos:
        name = Path(photo).stem if main else f"{test.name}-{Path(photo).stem}"
        json_path, overlay_path = layout.measurement(name)
        json_path.parent.mkdir(parents=True, exist_ok=True)
        result = _measure_photo(photo, test.rig.name, test.target.px_per_mm, overlay_path)
        data = result.to_dict(points=True)
        data["photo"] = photo
        data["photo_sha256"] = sha256_file(Path(photo))
        if not main:
            data["test"] = test.name
        write_json(json_path, data)
        angles.append(float(result.repose_angle_deg))
        if logger:
            logger.info("measured %s: %.2f deg%s", photo, result.repose_angle_deg,
                        f" (warnings: {'; '.join(result.warnings)})" if result.warnings else "")
    mean, sd = mean_and_sd(angles)
    sd = test.target.sd if sd is None else sd
    where = _where(study, test)
    if test.target.is_angle and not 0 < mean < 90:
        raise StudyError(f"{study.path}: {where} photos: measured angle {mean:g}° is not a possible angle of repose")
    if study.tests and not (sd is not None and sd > 0):
        raise StudyError(f"{study.path}: {where} photos: one photograph gives no sd, and a study of several tests "
                         "weighs each test by its sd: give sd, or more photographs")
    return mean, sd


def measure_target(study: Study, layout: StudyLayout, logger=None) -> Study:
    """The study with every target given as photographs measured (unchanged without photos)."""
    for test in study.all_tests:
        if test.target.photos:
            mean, sd = _measure_test(study, test, layout, logger)
            study = study.with_target_value(mean, sd, test=test.name)
    return study
