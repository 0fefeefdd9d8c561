"""Weighted least-squares calibration over conditions by a few damped Gauss-Newton steps.

Each model evaluation is a DEM run, so each iteration is one batch: the proposed point and
its forward finite-difference neighbours (one per parameter, ``fd_step`` of the range; backward
at the upper bound), at every training condition and seed (common random numbers). The
objective is chi-square: the sum over (condition, observable) of
``((measured mean - simulated mean) / sigma)**2`` with ``sigma`` the residual uncertainty
(:func:`residual_sigma`, fixed after the first batch). A worse step is refused and the
damping raised; the search stops after ``max_iterations`` batches, on a step below 1e-3 of the
range or below half the parameters' standard errors, or when chi-square improves by less than
0.5 % or by less than 0.5 (noise level); those three stops mean converged
(:attr:`Calibration.converged`, :attr:`Calibration.stop`), the iteration limit does not.

Finite differences inside the noise: the seeds are common to a point and its neighbours, but
DEM runs decorrelate, so each column's change is compared with its noise
(:func:`difference_resolution`: RMS over the pairs of change / (sqrt(2) x the simulation's
standard error), resolved from :data:`RESOLVED_RMS_Z`). An unresolved column's parameter is held
for that step (its slope is noise, and a Gauss-Newton step on it jumps across the range) and is
probed with twice the step in the next batch, up to :data:`MAX_FD_STEP`; the calibrated point
is re-probed before a stop while a column can still be enlarged. Each iteration records its
steps, each column's RMS z and the unresolved parameters; :attr:`Calibration.unresolved` names
those whose final column is inside the noise (their standard errors are not to be trusted).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from calib.discrepancy.data import MeasuredData
from calib.discrepancy.evaluate import Prediction, predict
from calib.discrepancy.model import Condition, ConditionModel

__all__ = ["CONVERGED_STOPS", "MAX_FD_STEP", "RESOLVED_RMS_Z", "STOP_REASONS", "Calibration", "ParameterRange",
           "calibrate", "continue_calibration", "difference_resolution", "residual_sigma", "simulation_standard_error"]

#: a finite-difference column is resolved when its change is this many times its noise (RMS over the pairs)
RESOLVED_RMS_Z = 2.0
#: the largest finite-difference step (fraction of the range) an unresolved column is enlarged to
MAX_FD_STEP = 0.5
STOP_REASONS = {
    "step": "the step fell below 1e-3 of the range",
    "noise": "the step fell below half the parameters' standard errors",
    "chi2": "chi-square improved by less than 0.5 % or 0.5",
    "iterations": "the iteration limit was reached before a step or chi-square criterion was met",
    "unresolved": "no parameter's finite difference rose above the simulation noise, even at the largest step",
}
#: the stops that mean converged
CONVERGED_STOPS = ("step", "noise", "chi2")


@dataclass(frozen=True)
class ParameterRange:
    """A calibrated parameter: name, physical range and start value."""

    name: str
    low: float
    high: float
    start: float

    @property
    def span(self) -> float:
        return self.high - self.low


@dataclass(frozen=True)
class Calibration:
    """The calibrated point, its chi-square, Jacobian (per physical unit) and prediction."""

    params: dict[str, float]            # calibrated values (no fixed constants)
    chi2: float
    jacobian: np.ndarray                # d simulated mean / d parameter, rows = pairs
    pairs: tuple[tuple[str, str], ...]
    sigma: np.ndarray                   # residual uncertainty per pair
    prediction: Prediction              # at the calibrated point (with the fixed constants)
    standard_errors: dict[str, float]
    history: list[dict] = field(default_factory=list)
    evaluations: int = 0
    converged: bool = False             # a step or chi-square criterion stopped it (not the iteration limit)
    stop: str = "iterations"            # which: STOP_REASONS
    unresolved: tuple[str, ...] = ()    # parameters whose Jacobian column is inside the simulation noise
    fd_steps: dict[str, float] = field(default_factory=dict)  # coded finite-difference steps it ended with
    continued_after: int = 0            # iterations of the first leg, when continued (continue_calibration)
    fd_rms_z: dict[str, float] = field(default_factory=dict)        # each final Jacobian column's change over its noise
    jacobian_steps: dict[str, float] = field(default_factory=dict)  # the coded steps that final Jacobian was taken with

    @property
    def stop_reason(self) -> str:
        return STOP_REASONS[self.stop]

    @property
    def remedy(self) -> str:
        """What would let it converge: more seeds where its finite differences stay inside the noise, else more
        iterations."""
        if self.stop == "unresolved" or (self.stop == "iterations" and self.unresolved):
            return ("use more seeds per point ([model] seeds) so that the finite differences rise above the simulation "
                    "noise, or more iterations ([discrepancy] max_iterations)")
        return "raise [discrepancy] max_iterations"

    def to_dict(self) -> dict:
        return {"params": dict(self.params), "standard_errors": dict(self.standard_errors), "chi2": self.chi2,
                "iterations": len(self.history), "evaluations": self.evaluations, "converged": self.converged,
                "stop": self.stop, "stop_reason": self.stop_reason, "unresolved": list(self.unresolved),
                "fd_rms_z": dict(self.fd_rms_z), "jacobian_steps": dict(self.jacobian_steps),
                "continued_after": self.continued_after, "history": list(self.history)}


def residual_sigma(measured: MeasuredData, prediction: Prediction, pairs: Sequence[tuple[str, str]]) -> np.ndarray:
    """Uncertainty of each residual: measured standard error (:meth:`MeasuredData.standard_error`:
    replicate sd pooled within the test type, or the condition's own where it is noisier, over
    sqrt(n)) and the simulation's standard error of its seed mean (pooled over the conditions of
    each observable, :func:`simulation_standard_error`).

    With one seed per point the simulation's scatter cannot be estimated from the runs; it is
    then taken as the measurement's pooled replicate sd of the test type (one DEM run of a small pile is about as
    scattered as one test of it), never as zero, which would count every seed's noise as
    discrepancy."""
    simulated = simulation_standard_error(measured, prediction, pairs)
    return np.array([np.hypot(measured.standard_error(c, o), s) for (c, o), s in zip(pairs, simulated, strict=True)])


def simulation_standard_error(measured: MeasuredData, prediction: Prediction,
                              pairs: Sequence[tuple[str, str]]) -> np.ndarray:
    """The simulation's standard error of its seed mean per pair: the seeds' scatter pooled over the
    conditions of each observable; with one seed, the measured replicate sd of the pair's test type
    (:meth:`MeasuredData.type_sd`: one DEM run is about as scattered as one test)."""
    if prediction.seeds < 2:
        return np.array([measured.type_sd(c, o) for c, o in pairs])
    pooled_sim = {}
    for observable in {o for _, o in pairs}:
        errors = [prediction.standard_error[p] for p in pairs if p[1] == observable]
        pooled_sim[observable] = float(np.sqrt(np.mean(np.square(errors)))) if errors else 0.0
    return np.array([pooled_sim[o] for _, o in pairs])


def _decode(ranges: Sequence[ParameterRange], coded: np.ndarray) -> dict[str, float]:
    return {r.name: float(r.low + u * r.span) for r, u in zip(ranges, coded, strict=True)}


def _within_noise(step: np.ndarray, weighted_jac: np.ndarray) -> bool:
    """Whether every component of ``step`` is below half its parameter's standard error (noise cannot resolve it)."""
    if weighted_jac.shape[1] == 0:
        return True
    try:
        errors = np.sqrt(np.maximum(np.diag(np.linalg.inv(weighted_jac.T @ weighted_jac)), 0.0))
    except np.linalg.LinAlgError:
        return False
    return bool(np.all(np.abs(step) < 0.5 * errors))


def difference_resolution(change: np.ndarray, simulation_se: np.ndarray) -> float:
    """How far a finite-difference change stands above its own noise: the RMS over the pairs of
    ``change / (sqrt(2) * simulation_se)`` (the difference of two seed means, each with that standard
    error, independent: DEM runs decorrelate even on a common seed). Pure noise gives about 1; a
    column is resolved from :data:`RESOLVED_RMS_Z` (infinite where the simulation has no scatter).

    >>> round(difference_resolution(np.array([2.0, -2.0]), np.array([0.5, 0.5])), 3)
    2.828
    """
    noise = np.sqrt(2.0) * np.asarray(simulation_se, dtype=float)
    change = np.asarray(change, dtype=float)
    quiet = noise <= 0
    if np.any(change[quiet] != 0):
        return float("inf")
    if quiet.all():
        return 0.0
    return float(np.sqrt(np.mean((change[~quiet] / noise[~quiet]) ** 2)))


def _fd_steps(coded: np.ndarray, fd: np.ndarray) -> np.ndarray:
    """Forward steps, backward where the forward one leaves the range."""
    return np.where(coded + fd <= 1.0, fd, -fd)


def calibrate(model: ConditionModel, ranges: Sequence[ParameterRange], fixed: Mapping[str, float],
              measured: MeasuredData, conditions: Sequence[Condition], seeds: Sequence[int], *,
              max_iterations: int = 6, fd_step: float = 0.1, sigma: np.ndarray | None = None,
              fd_steps: Mapping[str, float] | None = None) -> Calibration:
    """Calibrate ``ranges`` at ``conditions`` against ``measured`` (see the module docstring).

    ``fd_steps`` (coded, by parameter) overrides ``fd_step`` for some parameters: a continued
    calibration starts with the steps its first leg had enlarged to.
    """
    ids = [c.id for c in conditions]
    pairs = tuple(measured.pairs(ids))
    needed = measured.observables_by_condition(ids)
    target = np.array([measured.mean(c, o) for c, o in pairs])
    coded = np.array([(r.start - r.low) / r.span for r in ranges])
    fd = np.array([float((fd_steps or {}).get(r.name, fd_step)) for r in ranges])
    names = [r.name for r in ranges]
    damping = 1e-3
    history: list[dict] = []
    evaluations = 0
    best = None
    stop = "iterations"
    for iteration in range(max_iterations):
        steps = _fd_steps(coded, fd)
        points = [coded] + [coded + steps[j] * np.eye(len(ranges))[j] for j in range(len(ranges))]
        predictions = predict(model, [{**fixed, **_decode(ranges, p)} for p in points], conditions, seeds, needed)
        evaluations += len(points) * len(conditions) * len(seeds)
        if sigma is None:
            sigma = residual_sigma(measured, predictions[0], pairs)
        centre = predictions[0].vector(pairs)
        chi2 = float(np.sum(((target - centre) / sigma) ** 2))
        changes = [predictions[j + 1].vector(pairs) - centre for j in range(len(ranges))]
        jac_coded = np.column_stack([changes[j] / steps[j] for j in range(len(ranges))])
        simulation_se = simulation_standard_error(measured, predictions[0], pairs)
        rms_z = np.array([difference_resolution(change, simulation_se) for change in changes])
        resolved = rms_z >= RESOLVED_RMS_Z
        same_point = best is not None and np.array_equal(coded, best[0])
        accepted = best is None or chi2 < best[1]
        history.append({"iteration": iteration + 1, "params": _decode(ranges, coded), "chi2": chi2,
                        "accepted": bool(accepted or same_point),
                        "fd_step": {n: float(f) for n, f in zip(names, fd, strict=True)},
                        "fd_rms_z": {n: float(z) for n, z in zip(names, rms_z, strict=True)},
                        "unresolved": [n for n, ok in zip(names, resolved, strict=True) if not ok]})
        small_drop = False
        if same_point:  # the same point probed with larger steps: a better Jacobian, nothing to accept
            best = (coded, best[1], jac_coded, best[3], resolved, rms_z, steps)
        elif accepted:
            drop = np.inf if best is None else best[1] - chi2
            best = (coded, chi2, jac_coded, predictions[0], resolved, rms_z, steps)
            damping = max(damping / 3.0, 1e-6)
            small_drop = drop < max(0.005 * chi2, 0.5)  # below 0.5 % or below noise (half a unit of chi-square)
        else:  # refused: at least halve the step
            damping = max(10.0 * damping, 1.0)
        base_coded, base_chi2, base_jac, base_prediction, base_resolved = best[:5]
        # a column inside the noise: hold its parameter for this step, probe it twice as far next time
        can_enlarge = np.zeros(len(ranges), dtype=bool)
        if accepted or same_point:
            enlarged = np.where(~resolved, np.minimum(2.0 * fd, MAX_FD_STEP), fd)
            can_enlarge, fd = enlarged > fd, enlarged
        if small_drop and not can_enlarge.any():
            stop = "chi2"
            break
        step = np.zeros(len(ranges))
        use = np.flatnonzero(base_resolved)
        weighted_jac = base_jac[:, use] / sigma[:, None]
        if len(use):
            weighted_res = (target - base_prediction.vector(pairs)) / sigma
            scale = np.sqrt(np.maximum(np.sum(weighted_jac**2, axis=0), 1e-12))
            lhs = np.vstack([weighted_jac, np.sqrt(damping) * np.diag(scale)])
            rhs = np.concatenate([weighted_res, np.zeros(len(use))])
            step[use] = np.clip(np.linalg.lstsq(lhs, rhs, rcond=None)[0], -0.5, 0.5)
        proposal = np.clip(base_coded + step, 0.0, 1.0)
        move = proposal - base_coded
        if np.max(np.abs(move)) < 1e-3 or _within_noise(move[use], weighted_jac):
            if not can_enlarge.any():
                stop = "unresolved" if not len(use) else ("step" if np.max(np.abs(move)) < 1e-3 else "noise")
                break
            proposal = base_coded  # the resolved parameters are done: re-probe the others from here
        coded = proposal
    base_coded, chi2, jac_coded, prediction, resolved, rms_z, steps = best
    spans = np.array([r.span for r in ranges])
    jacobian = jac_coded / spans
    weighted = jacobian / sigma[:, None]
    try:
        covariance = np.linalg.inv(weighted.T @ weighted)
        errors = np.sqrt(np.maximum(np.diag(covariance), 0.0))
    except np.linalg.LinAlgError:
        errors = np.full(len(ranges), np.inf)
    return Calibration(params=_decode(ranges, base_coded), chi2=chi2, jacobian=jacobian, pairs=pairs, sigma=sigma,
                       prediction=prediction,
                       standard_errors={r.name: float(e) for r, e in zip(ranges, errors, strict=True)},
                       history=history, evaluations=evaluations, converged=stop in CONVERGED_STOPS, stop=stop,
                       unresolved=tuple(n for n, ok in zip(names, resolved, strict=True) if not ok),
                       fd_steps={n: float(f) for n, f in zip(names, fd, strict=True)},
                       fd_rms_z={n: float(z) for n, z in zip(names, rms_z, strict=True)},
                       jacobian_steps={n: float(abs(h)) for n, h in zip(names, steps, strict=True)})


def continue_calibration(model: ConditionModel, calibration: Calibration, ranges: Sequence[ParameterRange],
                         fixed: Mapping[str, float], measured: MeasuredData, conditions: Sequence[Condition],
                         seeds: Sequence[int], *, max_iterations: int, fd_step: float = 0.1) -> Calibration:
    """``calibration`` continued from its point for up to ``max_iterations`` more batches, with its sigma
    and the finite-difference steps it had enlarged to: one :class:`Calibration` of both legs (its
    history numbered on, its first new row the old point again, whose runs are cached)."""
    restart = [replace(r, start=float(calibration.params[r.name])) for r in ranges]
    more = calibrate(model, restart, fixed, measured, conditions, seeds, max_iterations=max_iterations, fd_step=fd_step,
                     sigma=calibration.sigma, fd_steps=calibration.fd_steps)
    first = len(calibration.history)
    history = list(calibration.history) + [{**row, "iteration": first + row["iteration"], "continued": True}
                                           for row in more.history]
    return replace(more, history=history, evaluations=calibration.evaluations + more.evaluations, continued_after=first)
