"""The discrepancy workflow: calibrate the base, find where it disagrees, name the missing effect, add it.

:func:`diagnose` runs, on a case and a :class:`ConditionModel`:

1. the base calibration (base factors, weighted least squares over the non-held-out
   conditions, :func:`calib.discrepancy.calibrate.calibrate`), continued once for as many
   iterations again when it has not converged
   (:func:`calib.discrepancy.calibrate.continue_calibration`; its first batch is the calibrated
   point again, whose runs are cached), and its prediction at the
   held-out conditions;
2. the residual analysis (:mod:`calib.discrepancy.residuals`);
3. the candidate screening and signatures (:mod:`calib.discrepancy.signatures`) and the
   ranking (:mod:`calib.discrepancy.ranking`);
4. the recalibration with the best significant candidate's parameter(s) added, and with
   those of the candidates the screening cannot tell from it (delta-AIC within
   :data:`AMBIGUITY_DAIC`); a candidate is confirmed when the nonlinear chi-square drop is
   itself significant and the held-out error does not grow beyond noise. The drop is measured
   from the converged base; against a base that has not converged even continued, nothing is
   confirmed (the base's unfinished work is not the effect's: the reason says so). A confirmed
   candidate *explains the residual* when, recalibrated with it, the lack of fit is no longer
   significant (the calibration residuals' chi-square over their dof, as an F ratio against the
   replicates' pure error, p at or above the case's alpha); one that leaves a significant lack
   of fit explains only part of it, and the next contender is tried (up to
   :data:`MAX_CONFIRMATIONS`). The confirmed one that explains the residual with the lowest AIC
   is the chosen effect; such ones within :data:`AIC_TIE` of it fit the calibration data
   equally well, and the lowest held-out error among them decides (with no held-out
   conditions, the lowest AIC). Its gap before and after is reported. When confirmed
   candidates only explain part, none is named: the verdict says no candidate explains it,
   with the best one's evidence and the residual trends it leaves (what to look for outside
   the library). When none is significant in the screening but the base is rejected, the
   first-ranked one is recalibrated as a second look (:func:`_confirm`).

The result is a :class:`calib.discrepancy.diagnosis.Diagnosis`. The workflow reads
``case.toml``, ``measured.csv`` and ``profile.csv`` only (never ``truth.json``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from scipy import stats

from calib.discrepancy.calibrate import (
    ParameterRange,
    calibrate,
    continue_calibration,
    residual_sigma,
)
from calib.discrepancy.case import Case
from calib.discrepancy.data import MeasuredData, load_measured
from calib.discrepancy.diagnosis import HELD_OUT_GREW, Diagnosis
from calib.discrepancy.effects import EFFECTS, Effect, base_model_values
from calib.discrepancy.evaluate import CachedModel, Prediction, predict
from calib.discrepancy.gap import gap_summary
from calib.discrepancy.held_out import growth_limit, held_out_chi2, held_out_z_rmse, parameter_covariance
from calib.discrepancy.model import ConditionModel, DiscrepancyError
from calib.discrepancy.ranking import rank_candidates
from calib.discrepancy.residuals import analyse_residuals, lack_of_fit, residual_table, trends
from calib.discrepancy.signatures import screen_candidates, signatures
from calib.errors import CalibError
from calib.sim.materials import load_material

__all__ = ["AIC_TIE", "AMBIGUITY_DAIC", "MAX_CONFIRMATIONS", "choose", "diagnose"]

MAX_CONFIRMATIONS = 3
#: candidates whose screening delta-AIC is within this of the best are recalibrated too
AMBIGUITY_DAIC = 10.0
#: confirmed candidates whose recalibrated AIC is within this of the lowest fit the calibration data equally well
AIC_TIE = 2.0


def _check_data(case: Case, measured: MeasuredData) -> None:
    ids = {c.id for c in measured.conditions}
    unknown = [h for h in case.held_out if h not in ids]
    if unknown:
        raise DiscrepancyError(f"[conditions] held_out: {unknown[0]} is not a condition of measured.csv "
                               f"(its conditions: {', '.join(sorted(ids))})")
    if case.rigs:
        stray = [c for c in measured.conditions if c.rig not in case.rigs]
        if stray:
            raise DiscrepancyError(f"condition {stray[0].id} of measured.csv uses the rig {stray[0].rig}, which "
                                   f"case.toml does not simulate (its [rigs]: {', '.join(sorted(case.rigs))}); add "
                                   f"[rigs.{stray[0].rig}] or drop that condition: measured and simulated "
                                   "conditions must match")
    train = [c for c in measured.conditions if c.id not in case.held_out]
    n_pairs = len(measured.pairs([c.id for c in train]))
    need = len(case.factors) + 2
    if len(train) < 2 or n_pairs < need:
        raise DiscrepancyError(
            f"{len(train)} calibration condition(s) with {n_pairs} measured value(s) cannot calibrate "
            f"{len(case.factors)} base factor(s) and test an effect against noise: measure at least {need} "
            f"condition-observable values outside the held-out conditions (more conditions, varying the "
            f"condition variables {', '.join(case.variables) or '(none listed)'})")


def _material_params(case: Case) -> dict:
    """The rig values the case's material file sets ({} without one): a signature's base values."""
    if not case.model.material:
        return {}

    try:
        return load_material(case.model.material).to_params()
    except (CalibError, OSError) as exc:
        raise DiscrepancyError(f"[model] material: {case.model.material} cannot be read ({exc})") from None


def _full_prediction(model: ConditionModel, point: Mapping[str, float], train: Prediction, measured: MeasuredData,
                     held_out: list, seeds: list[int]) -> Prediction:
    if not held_out:
        return train
    needed = measured.observables_by_condition([c.id for c in held_out])
    extra = predict(model, [point], held_out, seeds, needed)[0]
    return Prediction(dict(point), {**train.mean, **extra.mean}, {**train.standard_error, **extra.standard_error},
                      train.seeds)


def _recalibrate(case: Case, model: ConditionModel, measured: MeasuredData, effect: Effect, row: Mapping,
                 base_params: Mapping[str, float], train: list, seeds: list[int], sigma: np.ndarray,
                 shifted: bool = True):
    """Base factors plus the effect, started where the linear screening put them (the effect's strength, and
    the base factors re-tuned by the screening's ``base_shift``; with ``shifted`` False, at the base's own)."""
    shift = (row.get("base_shift") if shifted else None) or [0.0] * len(case.factors)
    ranges = [ParameterRange(f.name, f.low, f.high, float(np.clip(base_params[f.name] + d, f.low, f.high)))
              for f, d in zip(case.factors, shift, strict=True)]
    for p in effect.parameters:
        start = float(np.clip(row["strength"][p.name], p.low, p.high))
        ranges.append(ParameterRange(p.name, p.low, p.high, start))
    recal = calibrate(model, ranges, case.model.fixed, measured, train, seeds,
                      max_iterations=case.options.max_iterations, fd_step=case.options.fd_step, sigma=sigma)
    return recal, ranges


def _recalibrated(case, model, measured, effect, row, base, train, held, seeds, sigma_all, alpha: float):
    """The recalibration with ``effect`` (:func:`_recalibrate`), its prediction everywhere, residual table, lack
    of fit, and its restart: when its drop counts but it leaves a significant lack of fit, the search may have
    stalled in the factors the screening re-tuned, so it runs once more from the base's own and the better fit
    is kept (``restart``: where from, its chi-square, whether kept; None when not needed)."""
    n_params = len(base.params) + len(effect.parameters)
    recal, ranges = _recalibrate(case, model, measured, effect, row, base.params, train, seeds, base.sigma)
    full, table, lof = _fit_everywhere(case, model, measured, recal, held, seeds, sigma_all, n_params)
    if not (_significant(base, recal, len(effect.parameters), alpha) and _lack_of_fit_left(lof, case)
            and row.get("base_shift")):
        return recal, ranges, full, table, lof, None
    again, ranges_again = _recalibrate(case, model, measured, effect, row, base.params, train, seeds, base.sigma,
                                       shifted=False)
    restart = {"start": "the base's own factors", "chi2": again.chi2, "kept": again.chi2 < recal.chi2}
    if not restart["kept"]:
        return recal, ranges, full, table, lof, restart
    return (again, ranges_again, *_fit_everywhere(case, model, measured, again, held, seeds, sigma_all, n_params),
            restart)


def _fit_everywhere(case, model, measured, recal, held, seeds, sigma_all, n_params: int):
    """A recalibration's prediction at every condition (held-out too), its residual table and lack of fit."""
    full = _full_prediction(model, {**case.model.fixed, **recal.params}, recal.prediction, measured, held, seeds)
    table = residual_table(measured, full, sigma_all, case.held_out)
    return full, table, lack_of_fit(table, measured, n_params)


def _significant(base, recal, k: int, alpha: float) -> bool:
    """Whether a recalibration's chi-square drop counts: significant on k dof, positive delta-AIC, from a
    converged base."""
    drop = base.chi2 - recal.chi2
    return bool(stats.chi2.sf(max(drop, 0.0), k) < alpha and drop - 2 * k > 0 and base.converged)


def _lack_of_fit_left(lof: Mapping, case) -> bool:
    return lof["p_value"] is not None and lof["p_value"] < case.options.alpha


def _held_out_check(case, model, measured, recal, ranges, held, seeds, full, table_before, table_after,
                    decides: bool) -> tuple[bool, dict]:
    """Whether the held-out chi-square grew beyond noise (:mod:`calib.discrepancy.held_out`); the
    parameters' uncertainty is carried to the held-out conditions only when the plain test says it
    grew and the answer ``decides`` the verdict (its runs are spent only then). Whether it passed, and the
    figures recorded."""
    before, after = held_out_chi2(table_before), held_out_chi2(table_after)
    check = {"held_out_chi2_before": before, "held_out_chi2_after": after,
             "held_out_chi2_after_with_parameters": None, "held_out_growth_limit": growth_limit(table_before, measured)}
    worse = bool(held) and after - before > check["held_out_growth_limit"]
    if worse and decides:
        rows = table_after[table_after["held_out"]]
        pairs = list(zip(rows["condition"], rows["observable"], strict=True))
        covariance = parameter_covariance(model, recal, ranges, case.model.fixed, held, seeds, full, pairs,
                                          measured.observables_by_condition([c.id for c in held]))
        check["held_out_chi2_after_with_parameters"] = held_out_chi2(table_after, covariance)
        worse = check["held_out_chi2_after_with_parameters"] - before > check["held_out_growth_limit"]
    return not worse, check


def _worst(table) -> dict:
    row = table.loc[table["z"].abs().idxmax()]
    return {"condition": str(row["condition"]), "observable": str(row["observable"]), "z": float(row["z"])}


def _unconfirmed_reason(base, held_ok: bool) -> str:
    if not base.converged:
        return (f"the base calibration did not converge in {len(base.history)} iterations ({base.stop_reason}), so "
                f"the chi-square drop may be the base's unfinished optimisation, not the effect: {base.remedy}")
    return "" if held_ok else HELD_OUT_GREW


def _contenders(case, ranking, base, lof_before: Mapping) -> tuple[list[dict], float, bool]:
    """The candidates to recalibrate, the alpha their chi-square drop is judged at, and whether they are
    the screening's significant ones (else the second look: see :func:`_confirm`)."""
    alpha = case.options.alpha
    significant = [r for r in ranking["candidates"] if r.get("significant")]
    if significant:
        return significant, alpha, True
    tested = [r for r in ranking["candidates"] if r.get("testable")]
    rejected = lof_before.get("p_value") is not None and lof_before["p_value"] < alpha
    if rejected and base.converged and tested and tested[0]["delta_aic"] > 0:
        return tested[:1], alpha / len(tested), False
    return [], alpha, True


def _confirm(case, model, measured, ranking, by_name, base, train, held, seeds, sigma_all, table_before,
             lof_before: Mapping):
    """Recalibrate the contenders: the best significant candidate and those within
    :data:`AMBIGUITY_DAIC` of it (more while none is confirmed and explains the residual), at most
    :data:`MAX_CONFIRMATIONS`.

    The second look: when the base is rejected (significant lack of fit) and converged but no
    candidate is significant in the screening, the first-ranked one (positive delta-AIC) is
    recalibrated all the same, its drop judged at alpha over the number of candidates tested
    (Bonferroni, as Holm's first step). The screening is linear about the base, and a base that
    re-tuned itself to stand in for the effect (rolling friction at its bound for elongated
    particles) can leave the effect's linear signature small where its nonlinear fit is not.

    A contender is confirmed when its recalibrated chi-square drop is significant (chi-square
    with k dof, below alpha, and positive delta-AIC) and, with held-out conditions, its
    chi-square there has not grown by more than noise would (:mod:`calib.discrepancy.held_out`), and
    only against a converged base: from an unconverged one the drop partly measures finishing
    the base's optimisation (docs/discrepancy.md, "Guarding the verdict"), so nothing is confirmed and the reason says
    so.
    """
    contenders, alpha, screened = _contenders(case, ranking, base, lof_before)
    confirmations, tables = [], {}
    held_before = held_out_z_rmse(table_before)
    for index, row in enumerate(contenders[:MAX_CONFIRMATIONS]):
        ambiguous = row["delta_aic"] >= contenders[0]["delta_aic"] - AMBIGUITY_DAIC
        if index > 0 and not ambiguous and any(c["confirmed"] and c["explains_residual"] for c in confirmations):
            break
        effect = by_name[row["effect"]]
        k = len(effect.parameters)
        recal, ranges, full, tables[effect.name], lof_after, restart = _recalibrated(
            case, model, measured, effect, row, base, train, held, seeds, sigma_all, alpha)
        drop = base.chi2 - recal.chi2
        p_value = float(stats.chi2.sf(max(drop, 0.0), k))
        held_after = held_out_z_rmse(tables[effect.name])
        significant = _significant(base, recal, k, alpha)
        held_ok, check = _held_out_check(case, model, measured, recal, ranges, held, seeds, full, table_before,
                                         tables[effect.name], decides=significant)
        confirmations.append({
            "effect": effect.name, "chi2_before": base.chi2, "base_converged": base.converged,
            "recalibration_converged": recal.converged, "chi2_after": recal.chi2, "delta_chi2": drop,
            "p_value": p_value, "aic_after": recal.chi2 + 2 * (len(base.params) + k),
            "held_out_z_rmse_before": held_before, "held_out_z_rmse_after": held_after,
            "confirm_alpha": alpha, "screening_significant": screened,
            **check, "confirmed": bool(significant and held_ok),
            "reason": _unconfirmed_reason(base, held_ok),
            "fraction_explained": drop / base.chi2 if base.chi2 > 0 else 0.0,
            "lack_of_fit_after": lof_after,
            "explains_residual": not _lack_of_fit_left(lof_after, case), "restart": restart,
            "trends_after": [t for t in trends(tables[effect.name], measured.observables, case.variables)
                             if t["p_value"] < case.options.alpha],
            "worst_after": _worst(tables[effect.name]),
            "calibration": recal.to_dict()})
    return confirmations, tables


def choose(confirmations: list[dict]) -> dict | None:
    """The chosen confirmation (see the module docstring), confirmed and explaining the residual; marks
    each ``chosen`` and, within :data:`AIC_TIE` of the lowest AIC, ``tied_with`` (the others) and ``chosen_by``."""
    confirmed = [c for c in confirmations if c["confirmed"] and c["explains_residual"]]
    best = min(confirmed, key=lambda c: c["aic_after"]) if confirmed else None
    if best is not None:
        tied = [c for c in confirmed if c["aic_after"] - best["aic_after"] < AIC_TIE]
        held = [c for c in tied if c["held_out_z_rmse_after"] is not None]
        if len(tied) > 1 and len(held) == len(tied):
            best = min(tied, key=lambda c: c["held_out_z_rmse_after"])
        for c in tied:
            c["tied_with"] = [o["effect"] for o in tied if o is not c]
        best["chosen_by"] = ("the lowest held-out error among candidates within "
                             f"{AIC_TIE:g} of the lowest AIC" if len(tied) > 1 and len(held) == len(tied)
                             else "the lowest AIC")
    for c in confirmations:
        c["chosen"] = best is not None and c["effect"] == best["effect"]
    return best


def diagnose(case: Case, model: ConditionModel, *, measured: MeasuredData | None = None,
             cache_dir: str | Path | None = None, library: Mapping[str, Effect] = EFFECTS,
             report: Callable[[str], None] | None = None,
             progress: Callable[[str], None] | None = None) -> Diagnosis:
    """Run the whole workflow on ``case`` with ``model`` (see the module docstring).

    A run the model loses (every attempt failed) is left out where its condition has other
    seeds (:mod:`calib.discrepancy.evaluate`); ``report`` gets one line for each as it happens,
    and the diagnosis records them (``lost_runs``); ``progress`` one line before and after each
    batch of model runs (:class:`calib.discrepancy.evaluate.CachedModel`).
    """
    if measured is None:
        measured = load_measured(case.directory, case.variables)
    _check_data(case, measured)
    cached = CachedModel(model, cache_dir, case.model_hash(), report=report, progress=progress)
    seeds = [case.seed + i for i in range(case.model.seeds)]
    train = [c for c in measured.conditions if c.id not in case.held_out]
    held = [c for c in measured.conditions if c.id in case.held_out]
    options = case.options

    ranges = [ParameterRange(f.name, f.low, f.high, float(f.start)) for f in case.factors]
    base = calibrate(cached, ranges, case.model.fixed, measured, train, seeds,
                     max_iterations=options.max_iterations, fd_step=options.fd_step)
    if not base.converged:  # an effect must not be credited with the base's unfinished optimisation
        base = continue_calibration(cached, base, ranges, case.model.fixed, measured, train, seeds,
                                    max_iterations=options.max_iterations + 1, fd_step=options.fd_step)
    base_counts = {"model_runs": cached.evaluations, "from_cache": cached.cache_hits}
    base_point = {**case.model.fixed, **base.params}
    base_full = _full_prediction(cached, base_point, base.prediction, measured, held, seeds)
    all_pairs = measured.pairs()
    sigma_all = residual_sigma(measured, base_full, all_pairs)
    analysis = analyse_residuals(measured, base, base_full, sigma_all, case.variables, case.held_out)

    testable, skipped = screen_candidates(library, case.factor_names, case.base_names, train, len(base.pairs),
                                          shape=case.particle_shape())
    if not testable:
        reasons = "; ".join(f"{s['effect']}: {s['reason']}" for s in skipped)
        raise DiscrepancyError(f"no candidate effect can be tested with these data ({reasons})")
    testable = [effect.scaled(base_point, train) for effect in testable]  # ranges and probes for these particles
    by_name = {effect.name: effect for effect in testable}
    sigs = signatures(cached, testable, base_point, base.prediction, train, seeds, base.pairs,
                      base_values=base_model_values(base_point, _material_params(case)))
    target = np.array([measured.mean(c, o) for c, o in base.pairs])
    ranking = rank_candidates(target - base.prediction.vector(base.pairs), base.sigma, base.jacobian, sigs,
                              options.alpha)
    ranking["skipped"] = skipped

    confirmations, tables = _confirm(case, cached, measured, ranking, by_name, base, train, held, seeds, sigma_all,
                                     analysis.table, analysis.lack_of_fit)
    best = choose(confirmations)
    chosen = by_name[best["effect"]] if best else None
    after = tables[best["effect"]] if best else None

    return Diagnosis(
        case=case, measured=measured, base=base, analysis=analysis, ranking=ranking, confirmations=confirmations,
        chosen=chosen, after=after, gap_before=gap_summary(analysis.table),
        gap_after=gap_summary(after) if after is not None else None, evaluations=cached.evaluations,
        library=library, cache_hits=cached.cache_hits, base_counts=base_counts, lost_runs=tuple(cached.lost),
    )
