"""The second look (docs/discrepancy.md, "The second look"): a rejected, converged base with no candidate
significant in the linear screening still has its first-ranked candidate recalibrated, the drop judged at
alpha over the number of candidates tested. The elongation case needs it: its base re-tunes rolling friction to
its bound to stand in for the rods, and the screening about that base gives elongation Holm p 0.027."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import pytest

from calib.discrepancy import workflow
from calib.discrepancy.case import load_case
from calib.discrepancy.effects import EFFECTS
from calib.discrepancy.standin import REFERENCE_DENSITY_KG_M3, StandinModel, write_case
from calib.discrepancy.workflow import _contenders, diagnose

CASE = SimpleNamespace(options=SimpleNamespace(alpha=0.01))
CONVERGED = SimpleNamespace(converged=True)
REJECTED = {"p_value": 5.3e-4}


def ranking(*rows):
    keys = ("effect", "significant", "testable", "delta_aic")
    return {"candidates": [dict(zip(keys, row, strict=True)) for row in rows]}


#: the elongation case's screening (docs/discrepancy.md): none significant at Holm p < 0.01
ELONGATION = ranking(("particle_elongation", False, True, 4.8), ("wall_friction", False, True, 0.7),
                     ("size_polydispersity", False, True, -1.8), ("breakage", False, False, 0.0))


@pytest.fixture()
def blind_screening(monkeypatch):
    """The screening made blind: no candidate significant, whatever the data."""
    real = workflow.rank_candidates

    def blind(*args, **kwargs):
        result = real(*args, **kwargs)
        for row in result["candidates"]:
            row["significant"] = False
        return result

    monkeypatch.setattr(workflow, "rank_candidates", blind)


def test_a_rejected_base_gets_its_first_ranked_candidate_recalibrated():
    chosen, alpha, screened = _contenders(CASE, ELONGATION, CONVERGED, REJECTED)
    assert [r["effect"] for r in chosen] == ["particle_elongation"]
    assert alpha == pytest.approx(0.01 / 3) and screened is False


@pytest.mark.parametrize("base, lack_of_fit, rows", [
    (CONVERGED, {"p_value": 0.2}, ELONGATION),                       # the base agrees with the data
    (CONVERGED, {"p_value": None}, ELONGATION),                      # no pure error to test it against
    (SimpleNamespace(converged=False), REJECTED, ELONGATION),        # its optimisation is unfinished
    (CONVERGED, REJECTED, ranking(("wall_friction", False, True, -0.5))),   # the best fits worse than the base
])
def test_no_second_look_without_a_rejected_converged_base_and_a_better_candidate(base, lack_of_fit, rows):
    assert _contenders(CASE, rows, base, lack_of_fit) == ([], 0.01, True)


def test_significant_candidates_are_judged_at_alpha():
    rows = ranking(("wall_friction", True, True, 12.0), ("particle_elongation", False, True, 4.8))
    chosen, alpha, screened = _contenders(CASE, rows, CONVERGED, REJECTED)
    assert [r["effect"] for r in chosen] == ["wall_friction"] and alpha == 0.01 and screened


def test_the_second_look_names_an_effect_the_screening_missed(tmp_path, blind_screening):
    """Size polydispersity hidden (spread 0.45) and the screening made blind (nothing significant): the second
    look recalibrates the first-ranked candidate, polydispersity, confirms it at alpha / 3 and names it, saying
    it was short of significance in the screening."""
    directory = write_case(tmp_path / "poly", {"static_friction": 0.45, "restitution": 0.4, "size_spread": 0.45},
                           name="poly", seed=1)
    (directory / "truth.json").unlink()
    d = diagnose(load_case(directory), StandinModel(), cache_dir=directory / "cache")
    assert [c["effect"] for c in d.confirmations] == ["size_polydispersity"]
    c = d.confirmations[0]
    tested = sum(1 for r in d.ranking["candidates"] if r["testable"])
    assert c["screening_significant"] is False and c["confirm_alpha"] == pytest.approx(0.01 / tested)
    assert c["confirmed"] and c["p_value"] < c["confirm_alpha"]
    assert d.chosen_name == "size_polydispersity"
    text = d.to_dict()["verdict"]
    assert text.startswith("Missing effect: size_polydispersity")
    assert f"alpha / candidates tested = {0.01 / tested:.2g}" in text


def denser_with_wall_friction_only(tmp_path):
    """The stand-in's particles twice as dense (an effect outside the library) against a library of wall
    friction and elongation: wall friction is first-ranked (delta-AIC 23.9), elongation below zero."""
    truth = {"static_friction": 0.45, "restitution": 0.4, "density_kg_m3": 2 * REFERENCE_DENSITY_KG_M3}
    directory = write_case(tmp_path / "denser", truth, name="denser", seed=1)
    (directory / "truth.json").unlink()
    library = {name: EFFECTS[name] for name in ("wall_friction", "particle_elongation")}
    return diagnose(load_case(directory), StandinModel(), cache_dir=directory / "cache", library=library)


def test_a_second_look_that_explains_only_part_names_nothing(tmp_path, blind_screening):
    """Wall friction, recalibrated as the second look at alpha / 2, lowers the chi-square significantly but leaves
    a significant lack of fit: "No candidate explains it", and the verdict says where the candidate came from."""
    d = denser_with_wall_friction_only(tmp_path)
    (c,) = d.confirmations
    assert c["effect"] == "wall_friction" and c["confirm_alpha"] == pytest.approx(0.005)
    assert c["confirmed"] and not c["explains_residual"] and d.chosen_name is None
    text = d.to_dict()["verdict"]
    assert text.startswith("No candidate explains it") and "short of significance in the linear screening" in text
    assert "alpha / candidates tested = 0.005" in text


def test_a_second_look_whose_drop_is_not_significant_names_nothing(tmp_path, blind_screening):
    """The elongation case's ending (chi-square 24.12 -> 23.73, p = 0.53 against alpha / 3): with the drop made as
    small and a parameter's finite differences unresolved (as there: static and rolling friction), the verdict says
    that no candidate explains it, the drop, the level it was judged at and what would resolve the slopes."""
    d = denser_with_wall_friction_only(tmp_path)
    (c,) = d.confirmations
    small = {**c, "confirmed": False, "chi2_after": c["chi2_before"] - 0.39, "delta_chi2": 0.39, "p_value": 0.53,
             "fraction_explained": 0.39 / c["chi2_before"], "reason": "",
             "calibration": {**c["calibration"], "unresolved": ["static_friction"]}}
    text = replace(d, confirmations=[small]).to_dict()["verdict"]
    assert text.startswith("No candidate explains it: the base model disagrees with the data beyond noise")
    assert "no candidate is significant in the screening. It was short of significance" in text
    assert (f"With wall_friction the chi-square falls {c['chi2_before']:.4g} -> {c['chi2_before'] - 0.39:.4g} "
            "(p = 0.53, 0 %) but the drop is not significant at 0.005, and its finite differences in "
            "static_friction stayed inside the simulation noise (more seeds per point would resolve them); "
            "so none is named") in text
    assert "the dynamic_angle_deg residual falls with drum_speed_rpm" in text
