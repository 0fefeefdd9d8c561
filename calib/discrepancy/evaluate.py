"""Model evaluations for the workflow: a content-hash cache on disk and seed-averaged predictions.

:class:`CachedModel` wraps a :class:`~calib.discrepancy.model.ConditionModel`: a request's
result is stored as ``<cache>/<hh>/<hash>.json`` (hash of the model key and the request,
sorted-keys JSON), written atomically (temporary file, then ``os.replace``) as soon as the
model has it (a model taking ``on_result``, as the YADE adapter does, reports each run as it
finishes; the others when their batch returns), so a stopped batch or one with a failed run
keeps its good runs; a re-run evaluates only the requests not yet stored. It counts the
requests it sent to the model (``evaluations``, the model runs) apart from those the cache
answered (``cache_hits``), and records each :class:`~calib.discrepancy.model.LostRun` (a run
that failed on every attempt; never cached) in ``lost``, reporting one line for it.

:func:`predict` evaluates several parameter points at several conditions, each with the same
seeds (common random numbers), in one batch, and returns the seed mean and the standard error
of that mean per (condition, observable). A lost run does not stop it while its condition has
a run left: a seed lost at a condition is left out there for every point of the batch (the
differences between points, finite-difference Jacobian columns and signatures, stay paired),
or, when no seed survives at every point, each point keeps the seeds it has. A mean of one
seed takes the seed scatter of the other conditions of its point (pooled) as its standard
error. Only a condition left with no run at some point stops the workflow, naming the runs.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import os
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from calib.discrepancy.model import Condition, ConditionModel, DiscrepancyError, LostRun, Request

__all__ = ["CACHE_SCHEMA_VERSION", "CachedModel", "Prediction", "predict", "request_hash"]

CACHE_SCHEMA_VERSION = 1


def request_hash(request: Request, model_key: str = "") -> str:
    """SHA-256 of a request (and the model it is asked of) as sorted-keys JSON."""
    text = json.dumps({"model": model_key, "request": request.to_dict()}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _write_json_atomic(path: Path, data: Mapping) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            json.dump(data, stream, sort_keys=True, indent=1)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _point_text(params: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}" for k, v in sorted(params.items()))


def _takes_on_result(model: ConditionModel) -> bool:
    try:
        return "on_result" in inspect.signature(model.evaluate).parameters
    except (TypeError, ValueError):
        return False


class CachedModel:
    """A condition model whose results are cached on disk by content hash (see the module docstring).

    ``report`` receives the one-line notice of each lost run (the workflow prints it);
    ``progress``, if given, one line before and one after each batch that needs model runs
    (how many, how many of the batch the cache answered, the counts so far, the batch's time):
    a YADE diagnosis runs for an hour or more, and ``calib discrepancy`` prints these.
    """

    def __init__(self, model: ConditionModel, cache_dir: str | Path | None, model_key: str = "",
                 report: Callable[[str], None] | None = None,
                 progress: Callable[[str], None] | None = None) -> None:
        self.model = model
        self.observables = tuple(model.observables)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self.model_key = model_key
        self.report = report
        self.progress = progress
        self.evaluations = 0   # requests actually sent to the model (model runs)
        self.cache_hits = 0    # requests answered from the cache
        self.lost: list[dict[str, Any]] = []   # runs that failed on every attempt, in order
        self._lost_digests: set[str] = set()

    def _path(self, digest: str) -> Path:
        return self.cache_dir / digest[:2] / f"{digest}.json"

    def _load(self, digest: str) -> dict[str, float] | None:
        if self.cache_dir is None:
            return None
        try:
            stored = json.loads(self._path(digest).read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            return None
        if stored.get("schema_version") != CACHE_SCHEMA_VERSION:
            return None
        return {k: float(v) for k, v in stored["result"].items()}

    def _store(self, digest: str, request: Request, result: Mapping[str, float]) -> dict[str, float]:
        result = {k: float(v) for k, v in result.items()}
        if self.cache_dir is not None:
            _write_json_atomic(self._path(digest), {"schema_version": CACHE_SCHEMA_VERSION,
                                                    "request": request.to_dict(), "result": result})
        return result

    def _note_lost(self, digest: str, request: Request, lost: LostRun) -> None:
        if digest in self._lost_digests:
            return
        self._lost_digests.add(digest)
        c = request.condition
        self.lost.append({"condition": c.id, "rig": c.rig, "seed": int(request.seed),
                          "params": dict(sorted(request.params.items())), "reason": lost.reason})
        if self.report is not None:
            self.report(f"lost run: condition {c.id} ({c.rig}), seed {request.seed}, at {_point_text(request.params)}: "
                        f"{lost.reason}; going on without it where its condition has other seeds")

    def evaluate(self, requests: Sequence[Request]) -> list[dict[str, float] | LostRun]:
        digests = [request_hash(r, self.model_key) for r in requests]
        results: list[dict[str, float] | LostRun | None] = [self._load(d) for d in digests]
        self.cache_hits += sum(r is not None for r in results)
        todo = sorted({d: i for i, d in enumerate(digests) if results[i] is None}.values())
        if todo:
            stored: set[int] = set()

            def keep(k: int, result: Mapping[str, float] | LostRun) -> None:
                """Cache the good result of ``todo[k]`` now (called by the model as each run finishes)."""
                i = todo[k]
                if isinstance(result, LostRun) or i in stored:
                    return
                results[i] = self._store(digests[i], requests[i], result)
                stored.add(i)

            batch = [requests[i] for i in todo]
            self.evaluations += len(todo)
            if self.progress is not None:
                self.progress(f"model runs: {len(todo)} to do ({len(requests) - len(todo)} of this batch from the "
                              f"cache; {self.evaluations - len(todo)} run and {self.cache_hits} from the cache so far)")
            started = time.monotonic()
            fresh = (self.model.evaluate(batch, on_result=keep) if _takes_on_result(self.model)
                     else self.model.evaluate(batch))
            if self.progress is not None:
                self.progress(f"model runs: {len(todo)} done in {time.monotonic() - started:.0f} s")
            if len(fresh) != len(todo):
                raise DiscrepancyError(f"the model returned {len(fresh)} results for {len(todo)} requests")
            for k, (i, result) in enumerate(zip(todo, fresh, strict=True)):
                if isinstance(result, LostRun):
                    results[i] = result
                    self._note_lost(digests[i], requests[i], result)
                else:
                    keep(k, result)
            for i, digest in enumerate(digests):  # duplicates of a fresh request
                if results[i] is None:
                    results[i] = results[digests.index(digest)]
        return results  # type: ignore[return-value]


@dataclass(frozen=True)
class Prediction:
    """Seed mean and standard error of the mean per (condition id, observable) of one parameter point."""

    params: Mapping[str, float]
    mean: Mapping[tuple[str, str], float]
    standard_error: Mapping[tuple[str, str], float]
    seeds: int

    def vector(self, pairs: Sequence[tuple[str, str]]) -> np.ndarray:
        return np.array([self.mean[p] for p in pairs], dtype=float)

    def error_vector(self, pairs: Sequence[tuple[str, str]]) -> np.ndarray:
        return np.array([self.standard_error[p] for p in pairs], dtype=float)


def _kept_seeds(answers: Sequence[Sequence[object]], n_seeds: int) -> list[int] | None:
    """The seeds (indices) answered at every point of one condition; None when some point has none of those."""
    common = [s for s in range(n_seeds) if not any(isinstance(runs[s], LostRun) for runs in answers)]
    return common or None


def _no_run_left(condition: Condition, point: Mapping[str, float], runs: Sequence[LostRun], seeds: Sequence[int],
                 lost: int, total: int) -> DiscrepancyError:
    first = next((s, r) for s, r in zip(seeds, runs, strict=True) if isinstance(r, LostRun))
    return DiscrepancyError(
        f"condition {condition.id} ({condition.rig}): every run at {_point_text(point)} failed on every attempt "
        f"({lost} of {total} model runs of this batch were lost), so its mean cannot be formed and the workflow "
        f"stops here; first: seed {first[0]}: {first[1].reason}")


def predict(model: ConditionModel, points: Sequence[Mapping[str, float]], conditions: Sequence[Condition],
            seeds: Sequence[int], needed: Mapping[str, Sequence[str]] | None = None) -> list[Prediction]:
    """Evaluate every point at every condition and seed in one batch; one :class:`Prediction` per point.

    ``needed`` maps a condition id to the observables it must produce; a missing one means the
    measured and simulated conditions do not match (a :class:`DiscrepancyError`). Lost runs: see
    the module docstring.
    """
    requests = [Request(dict(point), condition, int(seed)) for point in points for condition in conditions
                for seed in seeds]
    if not requests:
        return [Prediction(dict(p), {}, {}, len(seeds)) for p in points]
    answers = list(model.evaluate(requests))
    n_c, n_s = len(conditions), len(seeds)
    grid = [[answers[(p * n_c + c) * n_s:(p * n_c + c + 1) * n_s] for c in range(n_c)] for p in range(len(points))]
    lost = sum(isinstance(a, LostRun) for a in answers)
    kept = [_kept_seeds([grid[p][c] for p in range(len(points))], n_s) if lost else list(range(n_s))
            for c in range(n_c)]
    out = []
    for p, point in enumerate(points):
        mean, error, used, single = {}, {}, {}, []
        for c, condition in enumerate(conditions):
            if kept[c] is not None:
                runs = [grid[p][c][s] for s in kept[c]]
            else:
                runs = [r for r in grid[p][c] if not isinstance(r, LostRun)]
            if not runs:
                raise _no_run_left(condition, point, grid[p][c], seeds, lost, len(requests))
            wanted = list(needed.get(condition.id, ())) if needed else sorted(set().union(*runs))
            for observable in wanted:
                values = [run.get(observable) for run in runs]
                if any(v is None or not np.isfinite(v) for v in values):
                    raise DiscrepancyError(
                        f"condition {condition.id} ({condition.rig}): the model gives no {observable}, which was "
                        f"measured there; measured and simulated conditions must match (measure only observables "
                        f"the rig produces, or use a rig that produces {observable})")
                values = np.asarray(values, dtype=float)
                mean[(condition.id, observable)] = float(values.mean())
                used[(condition.id, observable)] = len(values)
                if len(values) == 1 and n_s > 1:
                    single.append((condition.id, observable))
                    continue
                error[(condition.id, observable)] = (float(values.std(ddof=1) / np.sqrt(len(values)))
                                                     if len(values) > 1 else 0.0)
        pooled = {}  # one seed left of several: the point's pooled seed scatter of that observable
        for key in single:
            if key[1] not in pooled:
                scatter = [error[k] ** 2 * used[k] for k in error if k[1] == key[1]]
                pooled[key[1]] = float(np.sqrt(np.mean(scatter))) if scatter else 0.0
        for key in single:
            error[key] = pooled[key[1]]
        out.append(Prediction(dict(point), mean, {k: error[k] for k in mean}, len(seeds)))
    return out
