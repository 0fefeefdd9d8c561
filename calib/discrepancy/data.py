"""Measured data of a case: replicates per condition and observable, their means and noise.

``measured.csv`` has the columns ``condition, rig, <condition variables>, observable,
replicate, value`` (one row per replicate measurement). An optional ``profile.csv``
(``condition, replicate, radius_m, height_m``) adds the observable ``profile_concavity`` of
each replicate pile (:func:`calib.discrepancy.profiles.profile_concavity`).

:class:`MeasuredData` keeps the conditions (in file order), the raw rows and the summary per
(condition, observable): mean, sd, number of replicates, and the pooled replicate sd of each
observable (pure error, with its degrees of freedom), which weights the residuals.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from calib.discrepancy.model import Condition, DiscrepancyError

__all__ = ["MeasuredData", "load_measured", "measured_from_frame"]

_BASE_COLUMNS = ("condition", "rig", "observable", "replicate", "value")


@dataclass(frozen=True)
class MeasuredData:
    """Replicate measurements over conditions (see the module docstring)."""

    conditions: tuple[Condition, ...]
    rows: pd.DataFrame
    summary: pd.DataFrame          # condition, observable, mean, sd, n
    pooled_sd: dict[str, float]    # observable -> pooled replicate sd
    pooled_dof: dict[str, int]     # observable -> its degrees of freedom

    @property
    def observables(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(self.summary["observable"]))

    def condition(self, condition_id: str) -> Condition:
        return next(c for c in self.conditions if c.id == condition_id)

    def pairs(self, condition_ids: Sequence[str] | None = None) -> list[tuple[str, str]]:
        """The (condition, observable) pairs measured, in order, optionally of some conditions."""
        keep = None if condition_ids is None else set(condition_ids)
        return [(c, o) for c, o in zip(self.summary["condition"], self.summary["observable"], strict=True) if keep is None or c in keep]

    def mean(self, condition_id: str, observable: str) -> float:
        return float(self._row(condition_id, observable)["mean"])

    def standard_error(self, condition_id: str, observable: str) -> float:
        """Standard error of a condition's mean: pooled replicate sd / sqrt(n)."""
        row = self._row(condition_id, observable)
        return float(self.pooled_sd[observable] / np.sqrt(row["n"]))

    def _row(self, condition_id: str, observable: str) -> pd.Series:
        hit = self.summary[(self.summary["condition"] == condition_id) & (self.summary["observable"] == observable)]
        return hit.iloc[0]


def measured_from_frame(frame: pd.DataFrame, variables: Sequence[str], where: str = "measured.csv") -> MeasuredData:
    """Validate the rows of ``measured.csv`` and summarise them per condition and observable."""
    missing = [c for c in (*_BASE_COLUMNS, *variables) if c not in frame.columns]
    if missing:
        raise DiscrepancyError(f"{where}: missing column(s) {', '.join(missing)} "
                               f"(need {', '.join(_BASE_COLUMNS[:2])}, the condition variables, observable, replicate, value)")
    extra = [c for c in frame.columns if c not in (*_BASE_COLUMNS, *variables)]
    if extra:
        raise DiscrepancyError(f"{where}: column {extra[0]} is neither a base column nor a condition variable "
                               f"listed in [conditions] variables of case.toml")
    if frame.empty:
        raise DiscrepancyError(f"{where}: no rows")
    frame = frame.copy()
    frame["condition"] = frame["condition"].astype(str)
    frame["rig"] = frame["rig"].astype(str)
    frame["observable"] = frame["observable"].astype(str)
    for column in (*variables, "value"):
        frame[column] = pd.to_numeric(frame[column], errors="coerce")
        bad = frame[~np.isfinite(frame[column].to_numpy(dtype=float))]
        if not bad.empty:
            raise DiscrepancyError(f"{where}: condition {bad['condition'].iloc[0]}: {column} is not a finite number")
    conditions = []
    for condition_id, rows in frame.groupby("condition", sort=False):
        described = rows[["rig", *variables]].drop_duplicates()
        if len(described) > 1:
            raise DiscrepancyError(f"{where}: condition {condition_id} has more than one rig or variable value")
        first = described.iloc[0]
        conditions.append(Condition(condition_id, first["rig"], {v: float(first[v]) for v in variables}))
    duplicated = frame.duplicated(["condition", "observable", "replicate"])
    if duplicated.any():
        row = frame[duplicated].iloc[0]
        raise DiscrepancyError(f"{where}: condition {row['condition']}, {row['observable']}: replicate {row['replicate']} appears twice")
    summary = (frame.groupby(["condition", "observable"], sort=False)["value"]
               .agg(mean="mean", sd=lambda v: float(np.std(v, ddof=1)) if len(v) > 1 else np.nan, n="count")
               .reset_index())
    pooled_sd, pooled_dof = {}, {}
    for observable, rows in frame.groupby("observable", sort=False):
        groups = [g.to_numpy(dtype=float) for _, g in rows.groupby("condition")["value"]]
        dof = sum(len(g) - 1 for g in groups)
        if dof < 1:
            raise DiscrepancyError(
                f"{where}: {observable} has no replicates (one measurement per condition), so the measurement "
                f"noise cannot be estimated: measure each condition at least twice (three or more is better)")
        pooled_sd[observable] = float(np.sqrt(sum(((g - g.mean()) ** 2).sum() for g in groups) / dof))
        pooled_dof[observable] = int(dof)
        if pooled_sd[observable] <= 0:
            raise DiscrepancyError(f"{where}: {observable}: the replicates are all identical (zero scatter), "
                                   f"so the noise cannot be estimated: give the raw replicate values")
    return MeasuredData(tuple(conditions), frame, summary, pooled_sd, pooled_dof)


def load_measured(directory: str | Path, variables: Sequence[str]) -> MeasuredData:
    """Read ``measured.csv`` (and ``profile.csv`` if present) of a case directory."""
    directory = Path(directory)
    path = directory / "measured.csv"
    if not path.is_file():
        raise DiscrepancyError(f"{path}: no measured data (columns: condition, rig, <variables>, observable, replicate, value)")
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise DiscrepancyError(f"{path}: not a readable CSV file ({exc})") from None
    profile_path = directory / "profile.csv"
    if profile_path.is_file():
        from calib.discrepancy.profiles import profile_rows

        frame = pd.concat([frame, profile_rows(pd.read_csv(profile_path), frame, where=str(profile_path))],
                          ignore_index=True)
    return measured_from_frame(frame, variables, where=str(path))
