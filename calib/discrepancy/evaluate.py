"""Model evaluations for the workflow: a content-hash cache on disk and seed-averaged predictions.

:class:`CachedModel` wraps a :class:`~calib.discrepancy.model.ConditionModel`: a request's
result is stored as ``<cache>/<hh>/<hash>.json`` (hash of the model key and the request,
sorted-keys JSON), written atomically; a re-run evaluates only the requests not yet stored.
:func:`predict` evaluates several parameter points at several conditions, each with the same
seeds (common random numbers), in one batch, and returns the seed mean and the standard error
of that mean per (condition, observable).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from calib.discrepancy.model import Condition, ConditionModel, DiscrepancyError, Request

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


class CachedModel:
    """A condition model whose results are cached on disk by content hash (see the module docstring)."""

    def __init__(self, model: ConditionModel, cache_dir: str | Path | None, model_key: str = "") -> None:
        self.model = model
        self.observables = tuple(model.observables)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else None
        self.model_key = model_key
        self.evaluations = 0   # requests actually sent to the model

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

    def evaluate(self, requests: Sequence[Request]) -> list[dict[str, float]]:
        digests = [request_hash(r, self.model_key) for r in requests]
        results: list[dict[str, float] | None] = [self._load(d) for d in digests]
        todo = sorted({d: i for i, d in enumerate(digests) if results[i] is None}.values())
        if todo:
            fresh = self.model.evaluate([requests[i] for i in todo])
            if len(fresh) != len(todo):
                raise DiscrepancyError(f"the model returned {len(fresh)} results for {len(todo)} requests")
            self.evaluations += len(todo)
            for i, result in zip(todo, fresh, strict=True):
                result = {k: float(v) for k, v in result.items()}
                if self.cache_dir is not None:
                    _write_json_atomic(self._path(digests[i]), {"schema_version": CACHE_SCHEMA_VERSION,
                                                                "request": requests[i].to_dict(), "result": result})
                results[i] = result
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


def predict(model: ConditionModel, points: Sequence[Mapping[str, float]], conditions: Sequence[Condition],
            seeds: Sequence[int], needed: Mapping[str, Sequence[str]] | None = None) -> list[Prediction]:
    """Evaluate every point at every condition and seed in one batch; one :class:`Prediction` per point.

    ``needed`` maps a condition id to the observables it must produce; a missing one means the
    measured and simulated conditions do not match (a :class:`DiscrepancyError`).
    """
    requests = [Request(dict(point), condition, int(seed)) for point in points for condition in conditions for seed in seeds]
    if not requests:
        return [Prediction(dict(p), {}, {}, len(seeds)) for p in points]
    results = iter(model.evaluate(requests))
    out = []
    for point in points:
        mean, error = {}, {}
        for condition in conditions:
            runs = [next(results) for _ in seeds]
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
                error[(condition.id, observable)] = float(values.std(ddof=1) / np.sqrt(len(values))) if len(values) > 1 else 0.0
        out.append(Prediction(dict(point), mean, error, len(seeds)))
    return out
