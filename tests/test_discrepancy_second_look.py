"""The second look (docs/discrepancy.md, "The second look"): a rejected, converged base with no candidate
significant in the linear screening still has its first-ranked candidate recalibrated, the drop judged at
alpha over the number of candidates tested. The elongation case needs it: its base re-tunes rolling friction to
its bound to stand in for the rods, and the screening about that base gives elongation Holm p 0.027."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from calib.discrepancy import workflow
from calib.discrepancy.case import load_case
from calib.discrepancy.standin import StandinModel, write_case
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


def test_the_second_look_names_an_effect_the_screening_missed(tmp_path, monkeypatch):
    """Size polydispersity hidden (spread 0.45) and the screening made blind (nothing significant): the second
    look recalibrates the first-ranked candidate, polydispersity, confirms it at alpha / 3 and names it, saying
    it was short of significance in the screening."""
    real = workflow.rank_candidates

    def blind(*args, **kwargs):
        result = real(*args, **kwargs)
        for row in result["candidates"]:
            row["significant"] = False
        return result

    monkeypatch.setattr(workflow, "rank_candidates", blind)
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
