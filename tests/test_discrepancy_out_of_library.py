"""An effect none of the library's (docs/discrepancy.md, "When the missing effect is not in the library"): the
workflow rejects the base, says that no candidate explains the residual, with the best one's evidence, and does
not name the nearest candidate.

The stand-in's particle density unlike the base's (calib/discrepancy/standin.py: measured particles
twice as heavy as the base's 228 kg/m3) bends the pile's flank concave and lowers the drum angle the
faster the drum turns. Before the rule that a named candidate must leave no significant lack of fit,
the workflow named size polydispersity (seed 1: 53 % of the chi-square explained, lack of fit left
p = 5.7e-6), wall friction (seed 2) or cohesion (seed 3): each was confirmed by its significant
chi-square drop, and each left the drum's speed trend behind.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

from calib.discrepancy.case import load_case
from calib.discrepancy.diagnosis import DIAGNOSIS_SCHEMA_VERSION, VERDICT_KINDS
from calib.discrepancy.effects import EFFECTS
from calib.discrepancy.model import Condition, Request
from calib.discrepancy.standin import REFERENCE_DENSITY_KG_M3, StandinModel, write_case
from calib.discrepancy.workflow import diagnose

BASE_TRUTH = {"static_friction": 0.45, "restitution": 0.4}
DENSER = {**BASE_TRUTH, "density_kg_m3": 2 * REFERENCE_DENSITY_KG_M3}
#: a library effect as strong: the base's chi-square 145 against the denser case's 156 (seed 1)
POLYDISPERSE = {**BASE_TRUTH, "size_spread": 0.45}


def run(tmp_path, name, truth, seed=1, library=EFFECTS):
    directory = write_case(tmp_path / name, truth, name=name, seed=seed)
    (directory / "truth.json").unlink()
    return diagnose(load_case(directory), StandinModel(), cache_dir=directory / "cache", library=library)


@pytest.fixture(scope="module")
def denser(tmp_path_factory):
    return run(tmp_path_factory.mktemp("denser"), "denser", DENSER)


def test_density_acts_through_the_stand_in_and_only_off_its_reference():
    """Twice the density: a more concave flank and a drum angle lower the faster the drum turns; at the
    reference density the responses are those of the stand-in without it, to the bit."""
    model = StandinModel(noise_scale=0.0)
    lift = Condition("lift", "cylinder_lift", {"moisture_pct": 10.0, "drum_speed_rpm": 0.0})
    slow = Condition("slow", "drum", {"moisture_pct": 10.0, "drum_speed_rpm": 3.0})
    fast = Condition("fast", "drum", {"moisture_pct": 10.0, "drum_speed_rpm": 12.0})
    conditions = (lift, slow, fast)

    def values(params):
        return model.evaluate([Request(params, c, 0) for c in conditions])

    plain, reference, heavy = (values(BASE_TRUTH), values({**BASE_TRUTH, "density_kg_m3": REFERENCE_DENSITY_KG_M3}),
                               values(DENSER))
    assert plain == reference
    assert heavy[0]["profile_concavity"] > plain[0]["profile_concavity"] + 0.01
    assert heavy[0]["repose_angle_deg"] < plain[0]["repose_angle_deg"]
    drop_slow = plain[1]["dynamic_angle_deg"] - heavy[1]["dynamic_angle_deg"]
    drop_fast = plain[2]["dynamic_angle_deg"] - heavy[2]["dynamic_angle_deg"]
    assert drop_fast == pytest.approx(4 * drop_slow) and drop_fast > 3.0


def test_out_of_library_case_ends_with_no_candidate_explains_it(denser):
    """The base is rejected; the nearest candidates are significant and confirmed but each leaves a significant
    lack of fit, so none is named and the verdict gives the best one's evidence and the pattern left."""
    d, data = denser, denser.to_dict()
    alpha = d.case.options.alpha
    assert d.base.converged and d.analysis.lack_of_fit["p_value"] < 1e-6
    assert d.chosen_name is None and d.gap_after is None
    assert data["verdict_kind"] == "not_explained" and data["chosen"] is None
    confirmed = [c for c in d.confirmations if c["confirmed"]]
    assert confirmed and not any(c["explains_residual"] for c in d.confirmations)
    best = min(confirmed, key=lambda c: c["chi2_after"])
    # polydispersity, cohesion and rolling resistance each explain about half (53-55 %): the nearest candidates
    # all fit equally badly, none is the missing effect
    assert {c["effect"] for c in confirmed} == {"size_polydispersity", "liquid_bridge_cohesion", "rolling_resistance"}
    assert all(0.45 < c["fraction_explained"] < 0.6 for c in confirmed)
    assert best["lack_of_fit_after"]["p_value"] < alpha and 0.3 < best["fraction_explained"] < 0.8
    row = next(r for r in d.ranking["candidates"] if r["effect"] == best["effect"])
    text = data["verdict"]
    assert text.startswith("No candidate explains it: the base model disagrees with the data beyond noise")
    assert f"The best, {best['effect']}, is ranked {row['rank']}" in text
    assert f"Holm-adjusted p = {row['p_holm']:.2g}" in text
    assert f"explains {100 * best['fraction_explained']:.0f} % but leaves a significant lack of fit" in text
    assert f"{best['chi2_before']:.4g} -> {best['chi2_after']:.4g}" in text
    assert f"p = {best['lack_of_fit_after']['p_value']:.2g}), so it is not named" in text
    # what to try: the drum's speed trend, which no candidate has, is still there after the best one
    trend = next(t for t in best["trends_after"] if t["observable"] == "dynamic_angle_deg")
    assert trend["variable"] == "drum_speed_rpm" and trend["slope"] < 0 and trend["p_value"] < alpha
    assert "the dynamic_angle_deg residual falls with drum_speed_rpm" in text
    assert "confirmed, but explains" in d.summary() and "leaves a significant lack of fit: not named" in d.summary()


@pytest.mark.parametrize("seed", [2, 3])
def test_other_noise_draws_name_no_candidate_either(tmp_path, seed):
    """Other noise draws put other candidates nearest: none is named. Seed 2's cohesion and polydispersity
    each lower the chi-square significantly (157.6 -> 100.5 and -> 90.08) but the held-out lift's z RMSE grows
    1.16 -> 4.59 and -> 5.34 (beyond noise with the parameters' uncertainty too), so neither is confirmed; the
    base is rejected, so the verdict still says that no
    candidate explains it, with each one's drop and why it does not count."""
    d = run(tmp_path, "denser", DENSER, seed=seed)
    data = d.to_dict()
    text = data["verdict"]
    assert d.chosen_name is None and data["verdict_kind"] == "not_explained"
    assert text.startswith("No candidate explains it: the base model disagrees with the data beyond noise")
    assert d.confirmations and not any(c["confirmed"] and c["explains_residual"] for c in d.confirmations)
    if any(c["confirmed"] for c in d.confirmations):   # seed 3: confirmed, but leaving a lack of fit
        assert "so it is not named" in text
        return
    for c in d.confirmations:
        assert f"with {c['effect']} the chi-square falls {c['chi2_before']:.4g} -> {c['chi2_after']:.4g}" in text
        assert c["reason"] == "the error at the held-out conditions grew beyond noise"
        assert f"z RMSE {c['held_out_z_rmse_before']:.2f} -> {c['held_out_z_rmse_after']:.2f}" in text


def test_a_library_effect_as_strong_is_still_named(tmp_path, denser):
    """Size polydispersity hidden, disagreeing with the base as much as the denser particles do: named,
    its recalibrated fit consistent with pure error."""
    d = run(tmp_path, "poly", POLYDISPERSE)
    assert d.base.chi2 == pytest.approx(denser.base.chi2, rel=0.15)
    assert d.chosen_name == "size_polydispersity" and d.to_dict()["verdict_kind"] == "named"
    chosen = next(c for c in d.confirmations if c["chosen"])
    assert chosen["explains_residual"] and chosen["lack_of_fit_after"]["p_value"] >= d.case.options.alpha


def test_no_significant_candidate_at_all_says_so_too(tmp_path):
    """With a library whose only testable candidate cannot follow the pattern, the rejected base
    ends the same way: no candidate explains it, the screening's best named with its evidence."""
    library = {name: EFFECTS[name] for name in ("particle_elongation", "breakage")}
    d = run(tmp_path, "denser", DENSER, library=library)
    data = d.to_dict()
    assert not d.confirmations and data["verdict_kind"] == "not_explained"
    assert data["verdict"].startswith("No candidate explains it") and "particle_elongation" in data["verdict"]
    assert "the dynamic_angle_deg residual falls with drum_speed_rpm" in data["verdict"]


def test_json_records_the_verdict_kind(tmp_path, denser):
    """discrepancy.json (schema 2) carries the verdict kind and, per recalibration, the lack of fit it leaves."""
    path, _ = denser.write(tmp_path / "out")
    data = json.loads(path.read_text())
    assert data["schema_version"] == DIAGNOSIS_SCHEMA_VERSION == 2
    assert data["verdict_kind"] == "not_explained" and data["verdict_kind"] in VERDICT_KINDS
    for confirmation in data["confirmations"]:
        assert {"fraction_explained", "lack_of_fit_after", "explains_residual", "trends_after",
                "worst_after"} <= set(confirmation)


def _generator():
    path = Path(__file__).resolve().parents[1] / "data" / "hidden_effect" / "generate.py"
    spec = importlib.util.spec_from_file_location("hidden_effect_generate", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module   # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_yade_poured_case_resolves_without_yade(tmp_path):
    """data/hidden_effect/generate.py's out-of-library case (its data in data/hidden_effect/poured): every truth run
    resolves with a poured lift from its condition's height; the base model of its case.toml resolves the
    same lifts as a settled column (the height reaches it and changes nothing it simulates) and the drums
    without either key."""
    from calib.discrepancy.yade_model import model_from_case

    generate = _generator()
    spec = generate.CASES["poured"]
    model = generate.truth_model(spec, tmp_path / "runs", 1)
    requests, _ = generate.truth_requests(spec)
    assert len(requests) == len(spec.conditions) * spec.replicates == 32
    lifts = [model.run_params(r) for r in requests if r.condition.rig == "cylinder_lift"]
    assert {p["fill_method"] for p in lifts} == {"pour"} and {p["pour_height_m"] for p in lifts} == {0.10, 0.15,
                                                                                                     0.20, 0.30}
    folder = tmp_path / "hidden" / "poured"
    folder.mkdir(parents=True)
    (tmp_path / "materials").symlink_to(Path(__file__).resolve().parents[1] / "data" / "materials")
    (folder / "case.toml").write_text(generate.case_toml(spec))
    case = load_case(folder)
    assert case.held_out == ("lift_h15",) and set(case.factor_names) == {"static_friction", "rolling_friction"}
    base = model_from_case(case, tmp_path / "base_runs")
    point = {**case.model.fixed, **spec.true_base}
    by_rig = {}
    for condition in spec.conditions:
        by_rig.setdefault(condition.rig, []).append(base.run_params(Request(point, condition, 0)))
    assert {p["fill_method"] for p in by_rig["cylinder_lift"]} == {"column"}
    assert all("pour_height_m" not in p and "fill_method" not in p for p in by_rig["drum"])
    assert sorted(p["drum_speed_rpm"] for p in by_rig["drum"]) == [20.0, 30.0, 45.0, 60.0]
