"""The result of the discrepancy workflow: serialises (``to_dict``), presents (``summary``), writes itself.

:meth:`Diagnosis.write` puts ``discrepancy.json`` (schema-versioned) and ``discrepancy.txt``
(the human table) in a folder, each written to a temporary file first and moved into place
with ``os.replace``: a diagnosis file is complete or absent. The report reads
``discrepancy.json`` (:data:`DIAGNOSIS_FILE`) from a study directory.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from calib.discrepancy.formatting import format_diagnosis

__all__ = ["DIAGNOSIS_FILE", "DIAGNOSIS_SCHEMA_VERSION", "VERDICT_KINDS", "Diagnosis", "assess", "verdict"]

DIAGNOSIS_FILE = "discrepancy.json"
#: 2: ``verdict_kind``; each confirmation's ``fraction_explained``, ``lack_of_fit_after``,
#: ``explains_residual``, ``trends_after`` and ``worst_after`` (1: without them)
DIAGNOSIS_SCHEMA_VERSION = 2
#: what a verdict says (:func:`assess`): an effect named; nothing missing; the base calibration not
#: converged; contenders not confirmed by recalibration; no candidate explains the residual
VERDICT_KINDS = ("named", "nothing_missing", "base_not_converged", "not_confirmed", "not_explained")
#: a confirmation's ``reason`` when its held-out error grew beyond noise (calib.discrepancy.workflow)
HELD_OUT_GREW = "the error at the held-out conditions grew beyond noise"


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _records(frame: pd.DataFrame | None) -> list[dict] | None:
    return None if frame is None else _plain(frame.to_dict("records"))


@dataclass(frozen=True)
class Diagnosis:
    """Everything the workflow found (see :func:`calib.discrepancy.workflow.diagnose`)."""

    case: Any
    measured: Any
    base: Any
    analysis: Any
    ranking: dict
    confirmations: list
    chosen: Any
    after: pd.DataFrame | None
    gap_before: dict
    gap_after: dict | None
    evaluations: int                    # requests the model ran (model runs)
    library: Any = None
    cache_hits: int = 0                 # requests the cache answered
    base_counts: dict | None = None     # model runs and cache hits of the base calibration
    lost_runs: tuple = ()               # runs that failed on every attempt (the workflow went on without them)

    @property
    def chosen_name(self) -> str | None:
        return self.chosen.name if self.chosen is not None else None

    def to_dict(self) -> dict:
        chosen = None
        if self.chosen is not None:
            row = next(r for r in self.ranking["candidates"] if r["effect"] == self.chosen.name)
            confirmation = next(c for c in self.confirmations if c["effect"] == self.chosen.name)
            chosen = {**self.chosen.to_dict(),
                      "evidence": {k: row[k] for k in ("delta_aic", "delta_bic", "delta_chi2", "p_value", "p_holm",
                                                       "fraction_explained", "strength", "units")},
                      "recalibrated": confirmation["calibration"]["params"],
                      "recalibrated_standard_errors": confirmation["calibration"]["standard_errors"],
                      "confirmation": {k: v for k, v in confirmation.items() if k != "calibration"}}
        return _plain({
            "schema_version": DIAGNOSIS_SCHEMA_VERSION,
            "case": self.case.to_dict(),
            "conditions": [c.to_dict() for c in self.measured.conditions],
            "noise": {"pooled_sd": self.measured.pooled_sd, "pooled_dof": self.measured.pooled_dof,
                      "replicate_scatter": self.measured.scatter_records()},
            "base_calibration": {**self.base.to_dict(), **(self.base_counts or {})},
            **self.analysis.to_dict(),
            "ranking": self.ranking,
            "confirmations": self.confirmations,
            "chosen": chosen,
            "residuals_after": _records(self.after),
            "gap": {"before": self.gap_before, "after": self.gap_after},
            "verdict_kind": assess(self)[0],
            "verdict": verdict(self),
            "model_evaluations": self.evaluations,
            "cache_hits": self.cache_hits,
            "lost_runs": list(self.lost_runs),
        })

    def summary(self) -> str:
        """The human table: residuals, tests, candidate ranking, chosen effect, gap before and after."""

        return format_diagnosis(self.to_dict())

    def write(self, folder: str | Path) -> tuple[Path, Path]:
        """Write ``discrepancy.json`` and ``discrepancy.txt`` into ``folder`` atomically."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        texts = {DIAGNOSIS_FILE: json.dumps(self.to_dict(), indent=1, sort_keys=False) + "\n",
                 "discrepancy.txt": self.summary() + "\n"}
        temporaries = {}
        try:
            for name, text in texts.items():
                handle, temporary = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
                with os.fdopen(handle, "w", encoding="utf-8") as stream:
                    stream.write(text)
                temporaries[name] = temporary
            for name, temporary in temporaries.items():
                os.replace(temporary, folder / name)
        finally:
            for temporary in temporaries.values():
                Path(temporary).unlink(missing_ok=True)
        return folder / DIAGNOSIS_FILE, folder / "discrepancy.txt"


def _leading(diagnosis: Diagnosis) -> str:
    """", though X leads ..." for a first-ranked candidate short of significance (Holm p < 10 alpha), else ""."""
    ranked = [r for r in diagnosis.ranking.get("candidates", []) if r.get("testable") and r.get("p_holm") is not None]
    alpha = diagnosis.case.options.alpha
    if not ranked or ranked[0].get("significant") or not ranked[0]["p_holm"] < 10 * alpha:
        return ""
    top = ranked[0]
    return (f" (the screening's leading candidate, {top['effect']}, explains {100 * top['fraction_explained']:.0f} % "
            f"at Holm p = {top['p_holm']:.2g}, short of the case's alpha {alpha:g}: more replicates or seeds "
            "could tell)")


def _trend_text(trend: dict) -> str:
    direction = "rises" if trend["slope"] > 0 else "falls"
    return (f"the {trend['observable']} residual {direction} with {trend['variable']} (slope {trend['slope']:.3g} "
            f"± {trend['slope_se']:.2g} per unit, p = {trend['p_value']:.2g})")


def _pattern(trends: list[dict], worst: dict | None) -> str:
    """What the residual left shows: its significant trends by condition variable, else its worst value."""
    if trends:
        return "; ".join(_trend_text(t) for t in trends)
    if worst is None:
        return "no residual trend by condition variable is significant"
    return (f"no residual trend by condition variable is significant; the largest residual is at {worst['condition']} "
            f"{worst['observable']} (z = {worst['z']:.2f})")


def _significant_trends(diagnosis: Diagnosis) -> list[dict]:
    """The base's residual trends significant at the case's alpha."""
    return [t for t in diagnosis.analysis.trends if t["p_value"] < diagnosis.case.options.alpha]


def _second_look(confirmation: dict) -> str:
    """" It was short of significance in the screening; ..." for a candidate recalibrated as the second look."""
    if confirmation.get("screening_significant", True):
        return ""
    return (f" It was short of significance in the linear screening, but the base is rejected, so the first-ranked "
            f"candidate was recalibrated all the same, its chi-square drop judged at alpha / candidates tested "
            f"= {confirmation['confirm_alpha']:.2g} (a base re-tuned to stand in for an effect can hide its linear "
            "signature).")


def _not_explained(diagnosis: Diagnosis, lof_text: str) -> str:
    """The verdict when the recalibrated contenders leave a significant lack of fit."""
    partial = sorted((c for c in diagnosis.confirmations if c["confirmed"]), key=lambda c: c["chi2_after"])
    best = partial[0]
    row = next(r for r in diagnosis.ranking["candidates"] if r["effect"] == best["effect"])
    left = best["lack_of_fit_after"]
    others = "".join(f" {c['effect']} explains {100 * c['fraction_explained']:.0f} % and leaves a lack of fit too "
                     f"(p = {c['lack_of_fit_after']['p_value']:.2g})." for c in partial[1:])
    significant = _significant_trends(diagnosis)
    return (f"No candidate explains it: the base model disagrees with the data beyond noise ({lof_text}), and none of "
            f"the library's effects accounts for the disagreement. The best, {best['effect']}, is ranked {row['rank']} "
            f"in the screening (delta-AIC = {row['delta_aic']:.1f}, Holm-adjusted p = {row['p_holm']:.2g}, "
            f"{100 * row['fraction_explained']:.0f} % beyond re-tuning the base factors).{_second_look(best)} "
            f"Recalibrating with it "
            f"lowers the chi-square {best['chi2_before']:.4g} -> {best['chi2_after']:.4g} (p = {best['p_value']:.2g}): "
            f"it explains {100 * best['fraction_explained']:.0f} % but leaves a significant lack of fit "
            f"(chi2 = {left['chi2']:.4g} on {left['dof']} dof, p = {left['p_value']:.2g}), "
            f"so it is not named.{others} What the residual shows: before, {_pattern(significant, None)}; with "
            f"{best['effect']}, {_pattern(best.get('trends_after', []), best.get('worst_after'))}. Look outside the "
            f"library for an effect with that pattern (a particle property or a test procedure unlike the base "
            f"model's), or measure where it would differ from {best['effect']}.")


def _none_confirmed(diagnosis: Diagnosis, lof_text: str) -> str:
    """The verdict when the base is rejected and no recalibrated candidate is confirmed: each one's
    chi-square drop and why it does not count."""
    significant = _significant_trends(diagnosis)
    first = diagnosis.confirmations[0]
    screened = first.get("screening_significant", True)
    screening = (f"the screening favoured {', '.join(c['effect'] for c in diagnosis.confirmations)}" if screened else
                 f"no candidate is significant in the screening.{_second_look(first)}")
    tried = []
    for c in diagnosis.confirmations:
        held = (f"{HELD_OUT_GREW} (z RMSE {c['held_out_z_rmse_before']:.2f} "
                f"-> {c['held_out_z_rmse_after']:.2f})" if c.get("reason") == HELD_OUT_GREW
                else f"the drop is not significant at {c.get('confirm_alpha', diagnosis.case.options.alpha):.2g}")
        unresolved = c.get("calibration", {}).get("unresolved", [])
        noise = (f", and its finite differences in {', '.join(unresolved)} stayed inside the simulation noise "
                 "(more seeds per point would resolve them)" if unresolved else "")
        tried.append(f"with {c['effect']} the chi-square falls {c['chi2_before']:.4g} -> {c['chi2_after']:.4g} "
                     f"(p = {c['p_value']:.2g}, {100 * c['fraction_explained']:.0f} %) but {held}{noise}")
    joined = "; ".join(tried)
    return (f"No candidate explains it: the base model disagrees with the data beyond noise ({lof_text}), and "
            f"{screening}{': ' + joined if screened else ' ' + joined[0].upper() + joined[1:]}; so none is named: "
            f"the missing effect is not in "
            f"the library or these conditions cannot tell it from re-tuning the base factors. What the residual "
            f"shows: {_pattern(significant, None)}.")


def assess(diagnosis: Diagnosis) -> tuple[str, str]:
    """The verdict's kind (one of :data:`VERDICT_KINDS`) and its paragraph: the named effect with its
    evidence, or why none is named."""
    lof = diagnosis.analysis.lack_of_fit
    lof_text = f"lack-of-fit p = {lof['p_value']:.3g}" if lof.get("p_value") is not None else "lack of fit not testable"
    if diagnosis.chosen is not None:
        row = next(r for r in diagnosis.ranking["candidates"] if r["effect"] == diagnosis.chosen.name)
        strength = ", ".join(f"{k} = {v:.4g}" + ("" if row["units"][k] == "1" else f" {row['units'][k]}")
                             for k, v in row["strength"].items())
        before, after = diagnosis.gap_before["z_rmse"]["all"], diagnosis.gap_after["z_rmse"]["all"]
        others = [c for c in diagnosis.confirmations if c["confirmed"] and c["effect"] != diagnosis.chosen.name]
        tied = set(next(c for c in diagnosis.confirmations
                        if c["effect"] == diagnosis.chosen.name).get("tied_with", []))
        also = "".join(
            f" {c['effect']} was also confirmed and fits the calibration data as well (chi2 {c['chi2_after']:.4g}, "
            f"AIC within 2), but not the held-out conditions (z RMSE {c['held_out_z_rmse_after']:.2f})."
            if c["effect"] in tied and c.get("held_out_z_rmse_after") is not None else
            f" {c['effect']} was also confirmed but fits worse (chi2 {c['chi2_after']:.4g})." for c in others)
        chosen = next(c for c in diagnosis.confirmations if c["effect"] == diagnosis.chosen.name)
        return "named", (
                f"Missing effect: {diagnosis.chosen.name} ({diagnosis.chosen.meaning}). Base model: {lof_text}. "
                f"Screening: delta-AIC = {row['delta_aic']:.1f}, Holm-adjusted p = {row['p_holm']:.2g}, it explains "
                f"{100 * row['fraction_explained']:.0f} % of the residual chi-square beyond re-tuning the base "
                f"factors; fitted {strength}.{_second_look(chosen)} Confirmed by recalibration: standardised RMSE "
                f"over all conditions {before:.2f} -> {after:.2f}.{also}")
    base = diagnosis.base
    fits = lof.get("p_value") is not None and lof["p_value"] >= diagnosis.case.options.alpha
    if not getattr(base, "converged", True) and fits and not diagnosis.confirmations:
        # nothing to credit: the base already agrees with the data within noise, converged or not
        return "nothing_missing", (
                f"No effect is missing: the base model agrees with the data within noise ({lof_text}) and no "
                f"candidate explains the residuals better than noise{_leading(diagnosis)}. Its calibration did not "
                f"converge in {len(base.history)} iterations ({base.stop_reason}), so its parameters are loosely "
                "determined: "
                f"to pin them, {base.remedy}.")
    if not getattr(base, "converged", True):
        favoured = [c["effect"] for c in diagnosis.confirmations]
        favoured_text = f" The screening favoured {', '.join(favoured)}." if favoured else ""
        return "base_not_converged", (
                f"No effect named: the base calibration did not converge in {len(base.history)} iterations "
                f"({base.stop_reason}), so what it leaves unexplained may be its unfinished optimisation rather than "
                f"a missing effect ({lof_text}).{favoured_text} To converge it, {base.remedy}.")
    if any(c["confirmed"] for c in diagnosis.confirmations):  # confirmed, but each leaves a significant lack of fit
        return "not_explained", _not_explained(diagnosis, lof_text)
    tried = [c["effect"] for c in diagnosis.confirmations]
    rejected = lof.get("p_value") is not None and lof["p_value"] < diagnosis.case.options.alpha
    if tried and rejected:
        return "not_explained", _none_confirmed(diagnosis, lof_text)
    if tried:
        return "not_confirmed", (
                f"No effect named: the screening favoured {', '.join(tried)}, but recalibrating with it did not "
                f"lower the chi-square significantly without a larger held-out error ({lof_text}).")
    if rejected:
        significant = _significant_trends(diagnosis)
        ranked = [r for r in diagnosis.ranking.get("candidates", []) if r.get("testable")]
        best = (f" (the best in the screening, {ranked[0]['effect']}, explains "
                f"{100 * ranked[0]['fraction_explained']:.0f} % "
                f"at Holm p = {ranked[0]['p_holm']:.2g})") if ranked else ""
        return "not_explained", (
                f"No candidate explains it: the base model disagrees with the data beyond noise ({lof_text}), but no "
                f"candidate in the library explains the residual pattern better than noise{best}; the missing effect "
                f"is not in the library or these conditions cannot tell it from re-tuning the base factors. What the "
                f"residual shows: {_pattern(significant, None)}.")
    return "nothing_missing", (f"No effect is missing: no candidate explains the residuals better than noise "
                               f"({lof_text}).")


def verdict(diagnosis: Diagnosis) -> str:
    """One paragraph: the named effect with its evidence, or why none is named (:func:`assess`)."""
    return assess(diagnosis)[1]
