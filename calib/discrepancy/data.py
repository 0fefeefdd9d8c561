"""Measured data of a case: replicates per condition and observable, their means and noise.

``measured.csv`` has the columns ``condition, rig, <condition variables>, observable,
replicate, value`` (one row per replicate measurement). An optional ``profile.csv``
(``condition, replicate, radius_m, height_m``) adds the observable ``profile_concavity`` of
each replicate pile (:func:`calib.discrepancy.profiles.profile_concavity`).

:class:`MeasuredData` keeps the conditions (in file order), the raw rows and the summary per
(condition, observable): mean, sd, number of replicates, and the pooled replicate sd of each
observable (pure error, with its degrees of freedom).

The scatter that weights a condition's residual (:meth:`MeasuredData.replicate_sd`) is pooled
within its test type (rig and observable), so that one noisy drum does not widen every other
drum's uncertainty nor a lift's: a condition with at least :data:`MIN_OWN_REPLICATES` replicates
whose scatter is larger than the rest of its test type beyond chance (one-sided F test of its
variance against the pool of the others, Holm step-down over the type's conditions at
:data:`NOISIER_ALPHA`: the noisiest first, then again without it) keeps its own sd, and the
type's pool leaves it out. A condition's own sd is not used otherwise: from 3 replicates it has
2 degrees of freedom, falls below half the true sd in 22 % of conditions (chi-square with 2
dof below 0.5), and residuals divided by it have t-distributed tails with 2 dof (an infinite
mean square), which would make every chi-square test here wrong.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from calib.discrepancy.model import Condition, DiscrepancyError
from calib.discrepancy.profiles import profile_rows

__all__ = ["MIN_OWN_REPLICATES", "NOISIER_ALPHA", "MeasuredData", "load_measured", "measured_from_frame",
           "replicate_scatter"]

#: replicates a condition needs before its own sd can replace its test type's pooled sd
MIN_OWN_REPLICATES = 3
#: family-wise level (Holm over a test type's conditions) of "noisier than the rest of its type"
NOISIER_ALPHA = 0.05

_BASE_COLUMNS = ("condition", "rig", "observable", "replicate", "value")


@dataclass(frozen=True)
class MeasuredData:
    """Replicate measurements over conditions (see the module docstring)."""

    conditions: tuple[Condition, ...]
    rows: pd.DataFrame
    summary: pd.DataFrame          # condition, observable, mean, sd, n
    pooled_sd: dict[str, float]    # observable -> pooled replicate sd
    pooled_dof: dict[str, int]     # observable -> its degrees of freedom
    scatter: dict[tuple[str, str], dict] | None = None  # (condition, observable) -> replicate_scatter() entry

    @property
    def observables(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(self.summary["observable"]))

    def condition(self, condition_id: str) -> Condition:
        return next(c for c in self.conditions if c.id == condition_id)

    def pairs(self, condition_ids: Sequence[str] | None = None) -> list[tuple[str, str]]:
        """The (condition, observable) pairs measured, in order, optionally of some conditions."""
        keep = None if condition_ids is None else set(condition_ids)
        return [(c, o) for c, o in zip(self.summary["condition"], self.summary["observable"], strict=True)
                if keep is None or c in keep]

    def observables_by_condition(self, condition_ids: Sequence[str]) -> dict[str, list[str]]:
        """The observables measured at each of these conditions, in :meth:`pairs` order (what a
        prediction of them must produce)."""
        out: dict[str, list[str]] = {}
        for c, o in self.pairs(condition_ids):
            out.setdefault(c, []).append(o)
        return out

    def mean(self, condition_id: str, observable: str) -> float:
        return float(self._row(condition_id, observable)["mean"])

    def replicate_sd(self, condition_id: str, observable: str) -> float:
        """The replicate sd that weights this condition (see the module docstring)."""
        if self.scatter is None:
            return float(self.pooled_sd[observable])
        return float(self.scatter[(condition_id, observable)]["sd"])

    def replicate_dof(self, condition_id: str, observable: str) -> int:
        """The degrees of freedom of :meth:`replicate_sd` (its own replicates', or its pool's)."""
        if self.scatter is None:
            return int(self.pooled_dof[observable])
        return int(self.scatter[(condition_id, observable)]["dof"])

    def type_sd(self, condition_id: str, observable: str) -> float:
        """The pooled replicate sd of this condition's test type (rig, observable), noisier conditions left out."""
        if self.scatter is None:
            return float(self.pooled_sd[observable])
        return float(self.scatter[(condition_id, observable)]["type_sd"])

    def standard_error(self, condition_id: str, observable: str) -> float:
        """Standard error of a condition's mean: its replicate sd (:meth:`replicate_sd`) / sqrt(n)."""
        row = self._row(condition_id, observable)
        return float(self.replicate_sd(condition_id, observable) / np.sqrt(row["n"]))

    def scatter_records(self) -> list[dict]:
        """One row per (condition, observable): the sd used, its source and dof (for the diagnosis file)."""
        if self.scatter is None:
            return []
        return [{"condition": c, "observable": o, **entry} for (c, o), entry in self.scatter.items()]

    def _row(self, condition_id: str, observable: str) -> pd.Series:
        hit = self.summary[(self.summary["condition"] == condition_id) & (self.summary["observable"] == observable)]
        return hit.iloc[0]


def measured_from_frame(frame: pd.DataFrame, variables: Sequence[str], where: str = "measured.csv") -> MeasuredData:
    """Validate the rows of ``measured.csv`` and summarise them per condition and observable."""
    missing = [c for c in (*_BASE_COLUMNS, *variables) if c not in frame.columns]
    if missing:
        raise DiscrepancyError(f"{where}: missing column(s) {', '.join(missing)} "
                               f"(need {', '.join(_BASE_COLUMNS[:2])}, the condition variables, observable, replicate, "
                               "value)")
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
        raise DiscrepancyError(f"{where}: condition {row['condition']}, {row['observable']}: replicate "
                               f"{row['replicate']} appears twice")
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
    return MeasuredData(tuple(conditions), frame, summary, pooled_sd, pooled_dof, replicate_scatter(frame))


def _pool(groups: Sequence[np.ndarray]) -> tuple[float, int]:
    dof = sum(len(g) - 1 for g in groups)
    if dof < 1:
        return float("nan"), 0
    return float(np.sqrt(sum(((g - g.mean()) ** 2).sum() for g in groups) / dof)), int(dof)


def replicate_scatter(frame: pd.DataFrame) -> dict[tuple[str, str], dict]:
    """The replicate sd weighting each (condition, observable) of ``measured.csv`` rows (module docstring).

    Each entry: ``sd`` (the one used), ``source`` (``"condition"``: its own replicates,
    ``"test type"``: pooled within its rig and observable, ``"observable"``: pooled over every
    condition of the observable, where its test type has no replicate dof), ``dof`` (of that sd),
    ``type_sd`` (the type's pool without the noisier conditions), ``own_sd``, ``n`` and, for a
    condition tested, ``p_noisier`` (F test of its variance against the rest of its type).
    """
    out: dict[tuple[str, str], dict] = {}
    for observable, rows in frame.groupby("observable", sort=False):
        everything = [g.to_numpy(dtype=float) for _, g in rows.groupby("condition", sort=False)["value"]]
        all_sd, all_dof = _pool(everything)
        for _rig, type_rows in rows.groupby("rig", sort=False):
            groups = {c: g.to_numpy(dtype=float) for c, g in type_rows.groupby("condition", sort=False)["value"]}
            p_noisier: dict[str, float] = {}
            noisier: list[str] = []
            while True:
                candidates = [c for c, g in groups.items() if len(g) >= MIN_OWN_REPLICATES and c not in noisier]
                tests = {}
                for c in candidates:
                    rest_sd, rest_dof = _pool([g for k, g in groups.items() if k != c and k not in noisier])
                    if rest_dof < 1 or rest_sd <= 0:
                        continue
                    ratio = float(np.var(groups[c], ddof=1)) / rest_sd**2
                    tests[c] = float(stats.f.sf(ratio, len(groups[c]) - 1, rest_dof))
                p_noisier.update(tests)
                if not tests:
                    break
                worst = min(tests, key=tests.get)
                if tests[worst] >= NOISIER_ALPHA / len(tests):
                    break
                noisier.append(worst)
            type_sd, type_dof = _pool([g for c, g in groups.items() if c not in noisier])
            source = "test type"
            if type_dof < 1 or not type_sd > 0:
                type_sd, type_dof, source = all_sd, all_dof, "observable"
            for c, g in groups.items():
                own = float(np.std(g, ddof=1)) if len(g) > 1 else None
                entry = {"sd": own if c in noisier else type_sd, "source": "condition" if c in noisier else source,
                         "dof": len(g) - 1 if c in noisier else type_dof, "type_sd": type_sd, "own_sd": own,
                         "n": len(g)}
                if c in p_noisier:
                    entry["p_noisier"] = p_noisier[c]
                out[(str(c), str(observable))] = entry
    return out


def load_measured(directory: str | Path, variables: Sequence[str]) -> MeasuredData:
    """Read ``measured.csv`` (and ``profile.csv`` if present) of a case directory."""
    directory = Path(directory)
    path = directory / "measured.csv"
    if not path.is_file():
        raise DiscrepancyError(f"{path}: no measured data (columns: condition, rig, <variables>, observable, "
                               "replicate, value)")
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise DiscrepancyError(f"{path}: not a readable CSV file ({exc})") from None
    profile_path = directory / "profile.csv"
    if profile_path.is_file():
        frame = pd.concat([frame, profile_rows(pd.read_csv(profile_path), frame, where=str(profile_path))],
                          ignore_index=True)
    return measured_from_frame(frame, variables, where=str(path))
