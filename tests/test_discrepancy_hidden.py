"""The discrepancy workflow on the YADE-generated hidden-effect data (data/hidden_effect/).

Every DEM run the diagnoses need is in the committed cache ``data/hidden_effect/cache/`` (made by
``calib discrepancy data/hidden_effect/<case> --cache ...``, see data/hidden_effect/README.md), so
these tests run the whole workflow on real YADE results in seconds; the model behind the cache
refuses to run, so a cache miss (a changed case, rig or workflow) fails loudly instead of quietly
starting YADE. ``test_cached_run_reproduces_in_yade`` (marked yade) re-runs one cached point in
YADE and checks that the cache still says what YADE says.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from calib.discrepancy.case import load_case
from calib.discrepancy.workflow import diagnose

DATA = Path(__file__).resolve().parents[1] / "data" / "hidden_effect"


class CacheMiss(AssertionError):
    """A request the committed cache does not hold (answering it would need a YADE run)."""


class _CacheOnly:
    """A condition model that only answers from the cache (any request reaching it is a miss)."""

    observables = ("repose_angle_deg", "dynamic_angle_deg")

    def evaluate(self, requests):
        raise CacheMiss(f"{len(requests)} request(s) missing from data/hidden_effect/cache "
                        f"(first: {requests[0].to_dict()}); regenerate it (data/hidden_effect/README.md)")


#: The elongation case's diagnosis with the candidate's rod continuous in the aspect ratio (three spheres spread over
#: the rod, calib/discrepancy/effects.py) and 4 Gauss-Newton steps a leg asks for YADE runs the committed cache does
#: not hold yet (data/hidden_effect/README.md says where its regeneration stands). Strict: once the cache holds them
#: the test runs on the cached answers, and the mark must go.
_NEEDS_NEW_RUNS = pytest.mark.xfail(
    raises=CacheMiss, strict=True,
    reason="the elongation case's diagnosis needs YADE runs not yet in data/hidden_effect/cache: regenerate it")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    copy = tmp_path_factory.mktemp("cache") / "cache"
    shutil.copytree(DATA / "cache", copy)  # the workflow never writes to the repository
    return copy


@pytest.fixture(scope="module")
def diagnoses(cache):
    """Each case's diagnosis from the cache, made when a test first asks for it (a case whose runs are
    missing fails only its own test)."""
    class _Lazy(dict):
        def __missing__(self, name):
            self[name] = diagnose(load_case(DATA / name), _CacheOnly(), cache_dir=cache)
            return self[name]

    return _Lazy()


def _truth(name: str) -> dict:
    return json.loads((DATA / name / "truth.json").read_text())


def test_control_names_no_effect(diagnoses):
    """Data from the base model itself (plus noise): nothing is missing, on real YADE runs too."""
    d = diagnoses["control"]
    assert _truth("control")["hidden_effect"] is None
    assert d.chosen_name is None and d.gap_after is None
    assert d.to_dict()["verdict"].startswith("No effect is missing")
    assert d.analysis.lack_of_fit["p_value"] > 0.05


def test_weak_cohesion_is_ranked_first_but_not_claimed(diagnoses):
    """0.0022 J/m2 per % moisture raises the lift angle ~8 deg over 0-20 % against a residual sd of
    2.8 deg: cohesion leads the ranking (moisture trend of the lift residual), but its evidence
    stays above the naming level, and the workflow says so rather than guessing."""
    d = diagnoses["cohesion_weak"]
    top = d.ranking["candidates"][0]
    assert top["effect"] == _truth("cohesion_weak")["hidden_effect"]["effect"] == "liquid_bridge_cohesion"
    assert top["strength"]["surface_energy_per_moisture_j_m2_pct"] > 0
    assert d.chosen_name is None and top["p_holm"] > d.case.options.alpha
    assert "the screening's leading candidate, liquid_bridge_cohesion, explains" in d.to_dict()["verdict"]


@_NEEDS_NEW_RUNS
def test_elongation_is_named_and_its_aspect_ratio_recovered(diagnoses):
    """Rods of three spheres measured against a sphere base, in two lifts and six drums (the
    walls' share varied by pile size, drum length and fill): the base is rejected, elongation is
    named (not wall friction, which fitted the first five conditions as well) and leaves no
    significant lack of fit, and with the rod continuous in the aspect ratio the recalibration
    reaches the truth's 3 within its 95 % interval (rods changing in whole spheres stopped at 2.09);
    the gap shrinks, most at the held-out drum."""
    d = diagnoses["elongation"]
    truth = _truth("elongation")
    assert d.base.converged
    assert d.analysis.lack_of_fit["p_value"] < d.case.options.alpha
    ranking = {c["effect"]: c for c in d.ranking["candidates"] if c["testable"]}
    assert d.chosen_name == truth["hidden_effect"]["effect"] == "particle_elongation"
    assert ranking["particle_elongation"]["p_holm"] < d.case.options.alpha
    chosen = d.to_dict()["chosen"]
    assert chosen["confirmation"]["confirmed"] and chosen["confirmation"]["explains_residual"]
    aspect, aspect_se = chosen["recalibrated"]["aspect_ratio"], chosen["recalibrated_standard_errors"]["aspect_ratio"]
    assert abs(aspect - truth["hidden_effect"]["parameters"]["aspect_ratio"]) < 1.96 * aspect_se
    before, after = d.gap_before["z_rmse"], d.gap_after["z_rmse"]
    assert after["all"] < 0.8 * before["all"] and after["held_out"] < before["held_out"]


def test_cohesion_is_named_and_the_gap_halves(diagnoses):
    """Moisture cohesion hidden in YADE data (lift and drum, 5 moistures, 3 replicates, 2 seeds per
    simulated point): named against a converged base, confirmed by recalibration, the standardised
    RMSE over all conditions at least halves (2.07 -> 0.62) and the held-out conditions' error
    shrinks by 40 % or more (z 1.64 -> 0.82; lift 3.51 -> 2.00 deg, drum 3.79 -> 1.27 deg: against
    the unconverged base of before, whose held-out error was larger, it had shrunk tenfold); the
    recalibrated values lie near the truth (0.6, 0.1, 0.0028 J/m2 per %)."""
    d = diagnoses["cohesion"]
    truth = _truth("cohesion")
    assert d.chosen_name == truth["hidden_effect"]["effect"] == "liquid_bridge_cohesion"
    before, after = d.gap_before["z_rmse"], d.gap_after["z_rmse"]
    assert d.base.converged
    assert after["all"] <= 0.5 * before["all"] and after["held_out"] <= 0.6 * before["held_out"]
    for observable, rmse in d.gap_before["rmse"]["held_out"].items():
        assert d.gap_after["rmse"]["held_out"][observable] <= 0.6 * rmse
    chosen = d.to_dict()["chosen"]
    k, k_se = (chosen["recalibrated"]["surface_energy_per_moisture_j_m2_pct"],
               chosen["recalibrated_standard_errors"]["surface_energy_per_moisture_j_m2_pct"])
    assert abs(k - truth["hidden_effect"]["parameters"]["surface_energy_per_moisture_j_m2_pct"]) < 3 * k_se
    assert abs(chosen["recalibrated"]["static_friction"] - truth["true_base"]["static_friction"]) < 0.1


@pytest.mark.yade
def test_cached_run_reproduces_in_yade(tmp_path):
    """One cached point of the cohesion case (a wet cylinder lift), run again in YADE, gives the cached
    angle: the committed cache is what this YADE and these rigs produce."""
    from calib.discrepancy.evaluate import request_hash
    from calib.discrepancy.model import Condition, Request
    from calib.discrepancy.yade_model import model_from_case

    case = load_case(DATA / "cohesion")
    key = case.model_hash()
    for path in sorted((DATA / "cache").glob("*/*.json")):
        stored = json.loads(path.read_text())
        r = stored["request"]
        request = Request(r["params"],
                          Condition(r["condition"]["id"], r["condition"]["rig"], r["condition"]["variables"]),
                          r["seed"])
        if request_hash(request, key) == path.stem and r["condition"]["rig"] == "cylinder_lift" \
                and r["condition"]["variables"].get("moisture_pct", 0.0) > 0:
            break
    else:
        pytest.fail("no cached wet cylinder lift of the cohesion case")
    value = model_from_case(case, tmp_path).evaluate([request])[0]
    assert value == pytest.approx(stored["result"], abs=1e-9)


@pytest.mark.parametrize(("name", "unresolved"), [("cohesion", ["rolling_friction"]),
                                                 ("elongation", ["static_friction", "rolling_friction"]),
                                                 ("control", ["static_friction", "rolling_friction"]),
                                                 ("cohesion_weak", ["static_friction", "rolling_friction"])])
def test_first_base_batch_resolves_few_columns_in_yade_noise(cache, name, unresolved):
    """The finite-difference check on real YADE runs (all cached): at each case's start, a finite difference of 0.1 of
    the range changes the responses by less than twice their noise for the columns listed (with one seed per point,
    control and cohesion_weak, by a quarter to two fifths of it): the calibration now says so."""
    from calib.discrepancy.calibrate import ParameterRange, calibrate
    from calib.discrepancy.data import load_measured
    from calib.discrepancy.evaluate import CachedModel

    case = load_case(DATA / name)
    measured = load_measured(case.directory, case.variables)
    train = [c for c in measured.conditions if c.id not in case.held_out]
    ranges = [ParameterRange(f.name, f.low, f.high, float(f.start)) for f in case.factors]
    model = CachedModel(_CacheOnly(), cache, case.model_hash())
    first = calibrate(model, ranges, case.model.fixed, measured, train,
                      [case.seed + i for i in range(case.model.seeds)],
                      max_iterations=1).history[0]
    assert first["unresolved"] == unresolved
    if case.model.seeds == 1:
        assert max(first["fd_rms_z"].values()) < 0.5
