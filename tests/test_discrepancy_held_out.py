"""The held-out test: noise in the replicates' sd and the recalibrated parameters' uncertainty are not held
against a true effect, and a real failure to predict the held-out conditions still is."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from calib.discrepancy.calibrate import Calibration, ParameterRange
from calib.discrepancy.data import measured_from_frame
from calib.discrepancy.evaluate import Prediction
from calib.discrepancy.held_out import growth_limit, held_out_chi2, parameter_covariance
from calib.discrepancy.model import Condition

sys.path.insert(0, str(Path(__file__).parent))
from test_discrepancy_workflow import BASE_TRUTH, run  # noqa: E402

HELD = [Condition("lift_far", "cylinder_lift", {"moisture_pct": 30.0})]
PAIRS = [("lift_far", "repose_angle_deg"), ("lift_far", "profile_concavity")]
SLOPES = {"repose_angle_deg": (20.0, 4.0), "profile_concavity": (0.1, 0.3)}  # d/d static_friction, d/d spread


class LinearModel:
    """Observables linear in two parameters, no noise: finite differences are the exact slopes."""

    def evaluate(self, requests):
        return [{o: a * r.params["static_friction"] + b * r.params["size_spread"] for o, (a, b) in SLOPES.items()}
                for r in requests]


def _table(residual, sigma) -> pd.DataFrame:
    return pd.DataFrame({"condition": "lift_far", "observable": [o for _, o in PAIRS], "residual": residual,
                         "sigma": sigma, "z": np.asarray(residual) / np.asarray(sigma), "held_out": True})


def _measured(replicates: int):
    rows = [{"condition": c, "rig": "cylinder_lift", "moisture_pct": m, "observable": o, "replicate": i,
             "value": v + 0.01 * i * (1 if o == "profile_concavity" else 30)}
            for c, m in (("lift_a", 10.0), ("lift_far", 30.0)) for o, v in (("repose_angle_deg", 30.0),
                                                                            ("profile_concavity", 0.05))
            for i in range(1, replicates + 1)]
    return measured_from_frame(pd.DataFrame(rows), ["moisture_pct"], where="measured.csv")


def test_growth_limit_is_f_on_the_replicates_dof_and_tends_to_chi_square():
    """With 2 replicates a condition (2 dof per observable's pool) the limit is 2 F(2, 2); with many it nears
    chi-square's 95 % point on 2 dof."""
    table = _table([1.0, 0.01], [1.0, 0.01])
    few = growth_limit(table, _measured(2))
    assert few == pytest.approx(2 * stats.f.ppf(0.95, 2, 2))
    many = growth_limit(table, _measured(400))
    assert few > 3 * many
    assert many == pytest.approx(stats.chi2.ppf(0.95, 2), rel=0.02)


def test_parameter_covariance_is_the_exact_propagation_on_a_linear_model():
    """J_h C J_h^T from finite differences at the held-out condition equals the propagation with the true slopes,
    and it lowers the held-out chi-square of a prediction whose error it covers."""
    ranges = [ParameterRange("static_friction", 0.2, 0.9, 0.5), ParameterRange("size_spread", 0.0, 0.5, 0.3)]
    jacobian = np.array([[10.0, 1.0], [0.0, 3.0], [5.0, 5.0]])  # the fitted conditions' slopes
    sigma = np.array([0.5, 0.5, 0.5])
    params = {"static_friction": 0.5, "size_spread": 0.48}  # forward would leave the spread's range: backward
    model = LinearModel()
    at = Prediction(params, dict(zip(PAIRS, model.evaluate([type("R", (), {"params": params})])[0].values(),
                                     strict=True)), {p: 0.0 for p in PAIRS}, 1)
    calibration = Calibration(params=params, chi2=1.0, jacobian=jacobian, pairs=(), sigma=sigma, prediction=at,
                              standard_errors={}, jacobian_steps={"static_friction": 0.1, "size_spread": 0.1})
    got = parameter_covariance(model, calibration, ranges, {}, HELD, [1], at, PAIRS,
                               {"lift_far": [o for _, o in PAIRS]})
    held_jacobian = np.array([SLOPES[o] for _, o in PAIRS])
    weighted = jacobian / sigma[:, None]
    expected = held_jacobian @ np.linalg.inv(weighted.T @ weighted) @ held_jacobian.T
    np.testing.assert_allclose(got, expected, rtol=1e-6)
    table = _table([0.8, 0.02], [0.3, 0.01])
    assert held_out_chi2(table, got) < held_out_chi2(table) == pytest.approx((0.8 / 0.3) ** 2 + 4.0)


@pytest.mark.parametrize("seed", [2, 24])
def test_true_effect_whose_extrapolation_is_uncertain_is_named(tmp_path, seed):
    """Size polydispersity hidden (spread 0.4): in these noise draws its recalibration predicts the held-out lift
    worse than the base by more than chi-square's 95 % point (seed 2: 2.58 -> 15.08), which named nothing
    before. Its parameters' uncertainty carried to the held-out lift and the replicate sd's few dof (F, not
    chi-square) put the growth within noise, and it is named."""
    d = run(tmp_path, f"poly{seed}", {**BASE_TRUTH, "size_spread": 0.4}, seed=seed)
    assert d.chosen_name == "size_polydispersity"
    c = next(c for c in d.confirmations if c["effect"] == "size_polydispersity")
    plain_growth = c["held_out_chi2_after"] - c["held_out_chi2_before"]
    assert plain_growth > stats.chi2.ppf(0.95, 2)  # the old rule's rejection
    assert plain_growth > c["held_out_growth_limit"]  # F alone is not enough: the parameters' uncertainty is
    assert c["held_out_chi2_after_with_parameters"] < c["held_out_chi2_after"]
    assert c["held_out_chi2_after_with_parameters"] - c["held_out_chi2_before"] <= c["held_out_growth_limit"]


@pytest.mark.parametrize("name, truth, seed", [
    ("liquid_bridge_cohesion", {**BASE_TRUTH, "surface_energy_per_moisture_j_m2_pct": 0.0008}, 2),
    ("particle_elongation", {**BASE_TRUTH, "aspect_ratio": 3.0}, 16),
])
def test_a_stalled_recalibration_is_started_again_from_the_base(tmp_path, name, truth, seed):
    """The recalibration starts where the screening re-tuned the base factors; in these noise draws it stalls there
    (cohesion, seed 2: chi2 37.2 where the truth gives 8.0) and leaves a significant lack of fit, so the true effect
    was "none explains it". Started once more from the base's own factors, it fits, and the effect is named."""
    d = run(tmp_path, f"{name}{seed}", truth, seed=seed)
    assert d.chosen_name == name
    c = next(c for c in d.confirmations if c["effect"] == name)
    assert c["restart"]["kept"] and c["restart"]["chi2"] == c["chi2_after"]
    assert c["explains_residual"]
