"""Held-out conditions: does a recalibration predict them worse than the base, beyond noise?

The held-out conditions are not fitted, so they test what a candidate effect predicts where it
was not tuned. A recalibration fails that test when the held-out chi-square (sum of z squared,
z = residual / residual sigma) grows from the base's by more than noise would make it grow:
``n`` times the 95 % point (:data:`GROWTH_QUANTILE`) of F on ``n`` held-out pairs and the dof
of their replicate sd (:func:`growth_limit`). The sigma holds the replicates' scatter,
estimated from a few replicates; with chi-square's quantile instead, a low estimate of it
turned the noise of one held-out mean into "grew beyond noise" (the stand-in's seed 2: the lift
concavity's type pool, 8 dof once its noisiest condition keeps its own sd, is half the true sd).

The residual sigma holds the measurement's and the simulation's noise, not the uncertainty of
the recalibrated parameters, and a prediction outside the fitted conditions carries that
uncertainty too: it grows with the number of parameters (the base's plus the effect's) and with
how far the held-out conditions lie from the fitted ones. Ignoring it rejects true effects
whose extrapolation is merely uncertain (the stand-in with size polydispersity hidden: 3 of 24
noise draws named nothing). So when the plain test says "worse" and it would decide the
verdict, the recalibrated parameters' covariance is carried to the held-out conditions by their
own finite differences (:func:`parameter_covariance`: ``J_h C J_h^T``, one batch of
``parameters x held-out conditions x seeds`` runs, at the recalibration's own steps), and the
after-chi-square is the Mahalanobis form ``r^T (diag(sigma^2) + J_h C J_h^T)^-1 r``
(:func:`held_out_chi2`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import stats

from calib.discrepancy.calibrate import Calibration, ParameterRange
from calib.discrepancy.data import MeasuredData
from calib.discrepancy.evaluate import Prediction, predict
from calib.discrepancy.model import Condition, ConditionModel

__all__ = ["GROWTH_QUANTILE", "growth_limit", "held_out_chi2", "held_out_z_rmse", "parameter_covariance"]

#: the held-out chi-square may grow by up to this quantile of chi-square (dof: held-out pairs)
GROWTH_QUANTILE = 0.95


def _rows(table: pd.DataFrame) -> pd.DataFrame:
    return table[table["held_out"]]


def held_out_z_rmse(table: pd.DataFrame) -> float | None:
    """RMS of z over the held-out rows; None without held-out conditions."""
    rows = _rows(table)
    return float(np.sqrt(np.mean(rows["z"] ** 2))) if len(rows) else None


def growth_limit(table: pd.DataFrame, measured: MeasuredData) -> float | None:
    """How much the held-out chi-square may grow by noise alone: ``n`` times the F quantile on ``n``
    and the fewest dof of the held-out rows' replicate sd (:meth:`MeasuredData.replicate_dof`:
    their sigma is estimated from replicates, and with few dof chi-square's quantile would take a
    low estimate of it for a large error). None without held-out conditions."""
    rows = _rows(table)
    n = len(rows)
    if n == 0:
        return None
    dof = min((measured.replicate_dof(c, o) for c, o in zip(rows["condition"], rows["observable"], strict=True)),
              default=0)
    if dof < 1:
        return float(stats.chi2.ppf(GROWTH_QUANTILE, n))
    return float(n * stats.f.ppf(GROWTH_QUANTILE, n, dof))


def held_out_chi2(table: pd.DataFrame, covariance: np.ndarray | None = None) -> float:
    """The held-out chi-square; with ``covariance`` (the prediction's parameter covariance over the
    held-out rows, in their order) the Mahalanobis form with it added to the residual variance."""
    rows = _rows(table)
    if covariance is None:
        return float(np.sum(rows["z"] ** 2))
    residual = rows["residual"].to_numpy(dtype=float)
    total = np.diag(rows["sigma"].to_numpy(dtype=float) ** 2) + covariance
    return float(residual @ np.linalg.solve(total, residual))


def parameter_covariance(model: ConditionModel, calibration: Calibration, ranges: Sequence[ParameterRange],
                         fixed: Mapping[str, float], held_out: Sequence[Condition], seeds: Sequence[int],
                         at: Prediction, pairs: Sequence[tuple[str, str]],
                         needed: Mapping[str, Sequence[str]]) -> np.ndarray:
    """``J_h C J_h^T`` over the held-out ``pairs``: ``C`` the calibration's parameter covariance
    (Gauss-Newton, from its Jacobian and sigma), ``J_h`` forward differences at the held-out
    conditions with the calibration's final steps (backward where forward would leave the range),
    against ``at``, the calibrated point's held-out prediction (same seeds)."""
    weighted = calibration.jacobian / calibration.sigma[:, None]
    covariance = np.linalg.pinv(weighted.T @ weighted)
    point = {**fixed, **calibration.params}
    steps, points = [], []
    for r in ranges:
        h = calibration.jacobian_steps.get(r.name, 0.1) * r.span
        if calibration.params[r.name] + h > r.high:
            h = -h
        steps.append(h)
        points.append({**point, r.name: calibration.params[r.name] + h})
    shifted = predict(model, points, held_out, seeds, needed)
    centre = at.vector(pairs)
    jacobian = np.column_stack([(s.vector(pairs) - centre) / h for s, h in zip(shifted, steps, strict=True)])
    return jacobian @ covariance @ jacobian.T
