"""The discrepancy interface: conditions, requests, the effect library and its rig overrides."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

import calib.discrepancy as discrepancy
from calib.discrepancy.case import load_case
from calib.discrepancy.data import load_measured
from calib.discrepancy.effects import EFFECTS, effects_in, request_rig_overrides
from calib.discrepancy.model import (
    Condition,
    ConditionModel,
    DiscrepancyError,
    Request,
    rig_overrides,
)
from calib.discrepancy.standin import StandinModel
from calib.discrepancy.yade_model import model_from_case
from calib.errors import CalibError

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "yade_scripts"))
import particles  # noqa: E402  (the rig's rod template: standard library and numpy only)

DEFAULTS = Path(__file__).resolve().parents[1] / "yade_scripts" / "defaults"
# keys the YADE side adds for the cohesion effect (DMT adhesion); not in _contact.json before it does
ADHESION_KEYS = {"adhesion_surface_energy_pp_j_m2", "adhesion_surface_energy_pw_j_m2"}


def rig_keys() -> set[str]:
    keys = set()
    for path in DEFAULTS.glob("*.json"):
        keys |= set(json.loads(path.read_text())["params"])
    return keys


LIFT = Condition("lift_m15", "cylinder_lift", {"moisture_pct": 15.0})


def test_public_surface():
    """The package exports the interface the YADE adapter codes against and the workflow's entry points."""
    assert {"Condition", "ConditionModel", "DiscrepancyError", "Request", "TIED_PAIRS", "base_rig_overrides",
            "rig_overrides"} <= set(discrepancy.__all__)
    for name in discrepancy.__all__:
        assert getattr(discrepancy, name) is not None
    assert discrepancy.diagnose.__module__ == "calib.discrepancy.workflow"


def test_condition_rejects_bad_values():
    """A condition with a non-finite variable or a bad id is a DiscrepancyError (a CalibError, a ValueError)."""
    with pytest.raises(DiscrepancyError, match="moisture_pct"):
        Condition("c1", "drum", {"moisture_pct": float("nan")})
    with pytest.raises(ValueError, match="condition id"):
        Condition("a b", "drum", {})
    assert issubclass(DiscrepancyError, CalibError)


def test_tied_pairs_expand_and_effects_override_the_base():
    """A tied base name sets the pp and pw keys; an effect's overrides are laid over the base."""
    wall = EFFECTS["wall_friction"]
    out = rig_overrides({"static_friction": 0.5, "wall_friction_ratio": 0.4}, LIFT, (wall,))
    assert out == {"static_friction_pp": 0.5, "static_friction_pw": 0.2}


def test_cohesion_is_proportional_to_moisture():
    """Liquid-bridge cohesion: surface energy = coefficient x moisture, particle-particle and particle-wall."""
    cohesion = EFFECTS["liquid_bridge_cohesion"]
    dry = Condition("lift_m0", "cylinder_lift", {"moisture_pct": 0.0})
    values = {"surface_energy_per_moisture_j_m2_pct": 0.002}
    assert cohesion.rig_overrides(values, LIFT)["adhesion_surface_energy_pp_j_m2"] == pytest.approx(0.03)
    assert cohesion.rig_overrides(values, dry)["adhesion_surface_energy_pw_j_m2"] == 0.0


def test_elongation_makes_rods_of_the_sphere_radius():
    """Elongation: rod length = aspect ratio x sphere diameter; at aspect 3 the three spheres touch
    (spacing 2 radii); aspect 1 is a sphere."""
    elongation = EFFECTS["particle_elongation"]
    rod = elongation.rig_overrides({"aspect_ratio": 3.0, "sphere_radius_m": 0.001}, LIFT)
    assert rod["shape"] == "rod" and rod["rod_lengths_m"] == [pytest.approx(0.006)] and rod["rod_sphere_spacing"] == 2.0
    assert elongation.rig_overrides({"aspect_ratio": 1.0}, LIFT) == {"shape": "sphere"}
    with pytest.raises(DiscrepancyError, match="sphere_radius_m"):
        elongation.rig_overrides({"aspect_ratio": 2.0}, LIFT)


def test_elongation_rod_changes_continuously_with_the_aspect_ratio():
    """The rig's rod template (yade_scripts/particles.py) builds the candidate's rod with three spheres
    at every aspect ratio of its range, their centres moving continuously with it, the rod's tips
    at +-aspect * r; rods whose sphere count followed the length jumped from 2 to 3 spheres at 2.5."""
    elongation = EFFECTS["particle_elongation"]
    (parameter,) = elongation.parameters
    radius = 0.002
    previous = None
    for aspect in np.linspace(1.05, parameter.high, 80):
        rod = elongation.rig_overrides({"aspect_ratio": aspect, "sphere_radius_m": radius}, LIFT)
        pos, radii = particles.rod_template(rod["rod_lengths_m"][0], radius, rod["rod_sphere_spacing"])
        assert len(radii) == 3, aspect
        assert pos[:, 0].max() + radius == pytest.approx(aspect * radius)
        if previous is not None:
            assert np.abs(pos - previous).max() < 0.1 * radius  # a small step in aspect moves the spheres a little
        previous = pos


def test_breakage_acts_only_in_impact_and_crusher():
    """Breakage switches on only in the rigs that simulate it."""
    breakage = EFFECTS["breakage"]
    values = {"breakage_selection_s_kg_j": 0.004}
    assert breakage.rig_overrides(values, LIFT) == {}
    assert breakage.rig_overrides(values, Condition("c", "impact", {})) == {"breakage": "on", "S_kg_J": 0.004}


@pytest.mark.parametrize("name", sorted(EFFECTS))
def test_every_effect_sets_existing_rig_keys_and_is_pure(name):
    """Each effect's overrides at its probe are keys of yade_scripts/defaults (or the adhesion keys) and do not depend
    on call order."""
    effect = EFFECTS[name]
    assert effect.meaning and effect.condition_dependence and effect.parameters
    for parameter in effect.parameters:
        assert parameter.unit and parameter.low <= parameter.off <= parameter.high
    rig = effect.rigs[0] if effect.rigs else "cylinder_lift"
    condition = Condition("c1", rig, {"moisture_pct": 10.0})
    values = {"static_friction": 0.5, "sphere_radius_m": 0.002, **{p.name: p.probe for p in effect.parameters}}
    first = effect.rig_overrides(values, condition)
    assert first and set(first) <= rig_keys() | ADHESION_KEYS
    assert effect.rig_overrides(dict(values), condition) == first and values["static_friction"] == 0.5


def test_library_covers_the_required_effects():
    """The library has cohesion, rolling resistance, elongation, polydispersity, wall friction and breakage."""
    assert {"liquid_bridge_cohesion", "rolling_resistance", "particle_elongation", "size_polydispersity",
            "wall_friction", "breakage"} <= set(EFFECTS)


def test_effects_in_and_request_overrides():
    """The effects of a request are found by their parameters; the standin applies the same overrides."""
    request = Request({"static_friction": 0.4, "surface_energy_per_moisture_j_m2_pct": 0.001}, LIFT, 3)
    assert [e.name for e in effects_in(request.params)] == ["liquid_bridge_cohesion"]
    overrides = request_rig_overrides(request)
    assert overrides["adhesion_surface_energy_pp_j_m2"] == pytest.approx(0.015)
    assert "surface_energy_per_moisture_j_m2_pct" not in overrides
    model = StandinModel()
    assert isinstance(model, ConditionModel)
    assert model.rig_params(request)["static_friction_pw"] == 0.4


def test_standin_is_deterministic_per_request_and_noisy_across_seeds():
    """The stand-in gives the same value for the same request and different values for other seeds."""
    model = StandinModel()
    a, b, c = model.evaluate([Request({"static_friction": 0.5}, LIFT, s) for s in (1, 1, 2)])
    assert a == b and a["repose_angle_deg"] != c["repose_angle_deg"]
    assert set(a) == {"repose_angle_deg", "profile_concavity"}


@pytest.mark.parametrize("module", ["model", "effects", "profiles", "ranking"])
def test_docstring_examples_run(module):
    """The examples in the discrepancy modules' docstrings give what they show."""
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(f"calib.discrepancy.{module}"))
    assert result.attempted > 0 and result.failed == 0


def test_request_hash_is_stable():
    """The cache key of a request is pinned: changing it would silently drop every cached model run."""
    from calib.discrepancy.evaluate import request_hash

    request = Request({"static_friction": 0.5, "surface_energy_per_moisture_j_m2_pct": 0.001}, LIFT, 3)
    assert request_hash(request, "abc") == "57392bdf0aa105a2ab2f1af185721b2e800fa9438e88280611623cca2099f299"
    reordered = Request({"surface_energy_per_moisture_j_m2_pct": 0.001, "static_friction": 0.5}, LIFT, 3)
    assert request_hash(reordered, "abc") == request_hash(request, "abc") != request_hash(request, "other model")


def test_yade_model_takes_the_elongation_rod_over_its_whole_range(tmp_path):
    """Every aspect ratio of the candidate's range resolves into run params of both rigs of the committed
    elongation case (the rigs' declared rod_sphere_spacing admits the three spheres' spacing, 0 to 4
    radii): a step above the truth's 3 does not stop the workflow with a parameter error."""
    folder = Path(__file__).resolve().parents[1] / "data" / "hidden_effect" / "elongation"
    case = load_case(folder)
    conditions = load_measured(folder, case.variables).conditions
    model = model_from_case(case, tmp_path)
    (parameter,) = EFFECTS["particle_elongation"].parameters
    base = {**case.model.fixed, "static_friction": 0.6, "rolling_friction": 0.1}
    for aspect in (1.0 + 1e-6, 1.05, 2.0, 3.0, 3.5, parameter.high):
        for condition in conditions:
            params = model.run_params(Request({**base, "aspect_ratio": aspect}, condition, 0))
            assert params["shape"] == "rod" and params["rod_sphere_spacing"] == pytest.approx(aspect - 1.0)
