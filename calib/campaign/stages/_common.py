"""Helpers shared by the stages: factor values of design rows, outcome columns, relative error."""

from __future__ import annotations

from collections.abc import Sequence

from calib.campaign.executor import PointOutcome, RunPoint
from calib.campaign.study import Study

__all__ = ["add_outcomes", "points_from_rows", "relative_error_percent", "replicated_table", "tidy", "values_with"]


def tidy(value: float) -> float:
    """A factor value to 12 significant digits (stable in files and run hashes)."""
    return float(f"{float(value):.12g}") + 0.0


def values_with(study: Study, varied: dict[str, float]) -> dict[str, float]:
    """Every factor's value: the ``varied`` ones as given, the others at their hold values."""
    values = study.held_values()
    values.update({k: tidy(v) for k, v in varied.items()})
    return values


def points_from_rows(study: Study, rows: Sequence[dict[str, float]], prefix: str) -> list[RunPoint]:
    """Design points for rows of factor values; identical rows become replicates 0, 1, ..."""
    seen: dict[tuple, int] = {}
    points = []
    for i, row in enumerate(rows, start=1):
        values = values_with(study, row)
        key = tuple(sorted(values.items()))
        replicate = seen.get(key, 0)
        seen[key] = replicate + 1
        points.append(RunPoint(f"{prefix}-{i:02d}", values, replicate))
    return points


def replicated_table(coded, replicates: int, make_table):
    """The run table of a coded design run ``replicates`` times: the whole design, then again.

    ``make_table(coded)`` builds the table of one copy. The copies keep the design's
    ``std_order``; ``run`` counts on. The first copy's rows are the unreplicated design's
    (same points, same seeds), so raising ``replicates`` reuses the runs already made.
    """
    import numpy as np

    one = make_table(coded)
    if replicates == 1:
        return one
    table = make_table(np.tile(np.asarray(coded, dtype=float), (replicates, 1)))
    table["std_order"] = np.tile(one["std_order"].to_numpy(), replicates)
    return table


def add_outcomes(frame, outcomes: Sequence[PointOutcome], response: str):
    """The run table with ``run_id``, ``seed`` and the response column appended."""
    frame = frame.copy()
    frame["run_id"] = [o.run_id for o in outcomes]
    frame["seed"] = [o.seed for o in outcomes]
    frame[response] = [o.response for o in outcomes]
    return frame


def relative_error_percent(value: float, target: float) -> float:
    """``100 |value - target| / |target|``."""
    return 100.0 * abs(value - target) / abs(target)
