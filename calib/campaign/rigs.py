"""One interface over the YADE rigs and the fake rig: resolve params, run, read the response.

The controller resolves a run's full params (:func:`resolve_run_params`) and hands a
:class:`RunTask` to a backend; a worker executes it with :func:`execute_task`, which calls
:func:`calib.sim.run_rig` (one single-thread ``yade -n -x`` process) or
:func:`calib.campaign.fake_rig.run_fake`, both writing the same files in the run directory,
and returns a plain dict (picklable, small: fit for a process pool or a Dask cluster).
A :class:`~calib.errors.SimulationError` becomes a ``failed`` outcome carrying the log tail;
any other exception is a bug and propagates.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import lru_cache
from pathlib import Path
from typing import Any

from calib.campaign.fake_rig import (
    FAKE_RIG,
    FAKE_SPECS,
    load_fake_result,
    resolve_fake_params,
    run_fake,
)
from calib.errors import ParamError, SimulationError
from calib.sim.analysis import RESPONSES
from calib.sim.runner import run_id as content_id

__all__ = [
    "RIG_RESPONSES",
    "RunTask",
    "available_rigs",
    "now_utc",
    "execute_task",
    "finished_result",
    "numeric_params",
    "resolve_run_params",
    "response_of",
    "rig_exists",
    "rig_responses",
    "run_is_done",
]

#: What ``[target] response`` may name: the scalar figures of each rig's analysis
#: (:data:`calib.sim.analysis.RESPONSES`) and the fake rig's. A rig missing here is not checked.
RIG_RESPONSES: dict[str, tuple[str, ...]] = {FAKE_RIG: ("repose_angle_deg",), **RESPONSES}


def available_rigs() -> list[str]:
    """Rigs a study may name: the YADE rigs with a declared schema, and ``fake_repose``."""
    from calib.sim.schema import known_rigs

    return sorted({*known_rigs(), FAKE_RIG})


def rig_exists(rig: str) -> bool:
    return rig in available_rigs()


def numeric_params(rig: str) -> set[str]:
    """Names of the rig's numeric scalar parameters (those a study may vary)."""
    if rig == FAKE_RIG:
        return {k for k, spec in FAKE_SPECS.items() if not isinstance(spec[0], str) and k != "seed"}
    from calib.sim.schema import rig_specs

    return {
        name
        for name, spec in rig_specs(rig).items()
        if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool) and name != "seed"
    }


@lru_cache(maxsize=8)
def _material(path: str):
    from calib.sim.materials import load_material

    return load_material(path)


def resolve_run_params(
    rig: str,
    material_file: str | None,
    fidelity: str,
    fixed: dict[str, Any],
    values: dict[str, float],
    seed: int,
) -> dict[str, Any]:
    """Full validated params: rig defaults < material < fidelity < fixed < factor values < seed."""
    overrides = {**fixed, **values}
    if rig == FAKE_RIG:
        return resolve_fake_params(overrides, seed=seed)
    from calib.sim.params import resolve_params

    material = _material(str(material_file)) if material_file else None
    return resolve_params(rig, material=material, fidelity=fidelity, overrides=overrides, seed=seed)


def rig_responses(rig: str) -> tuple[str, ...] | None:
    """The responses a study on ``rig`` may calibrate (None: the rig's figures are not listed)."""
    return RIG_RESPONSES.get(rig)


def finished_result(rig: str, params: dict[str, Any], run_dir: Path) -> dict[str, Any] | None:
    """The valid result of this exact run, if it is done; else None (a run is done exactly then).

    Valid: ``result.json`` parses, is of this rig and schema, echoes ``params``, has its
    metrics table (and, for a YADE rig, unchanged engine files and its raw files).
    """
    if rig == FAKE_RIG:
        result = load_fake_result(run_dir, params)
    else:
        from calib.sim.runner import load_result

        result = load_result(run_dir, rig, params)
    if result is None or not isinstance(result.get("metrics"), dict):
        return None
    return result


def run_is_done(rig: str, run_dir: Path) -> bool:
    """Whether the run in ``run_dir`` is done: its ``result.json`` is valid and is this run's.

    The params it echoes must hash to the folder's run id (a run is keyed by its params).
    """
    try:
        result = json.loads((Path(run_dir) / "result.json").read_text())
    except (OSError, ValueError):
        return False
    params = result.get("params") if isinstance(result, dict) else None
    if not isinstance(params, dict):
        return False
    try:
        if content_id(rig, params) != Path(run_dir).name:
            return False
    except (TypeError, ValueError):
        return False
    return finished_result(rig, params, Path(run_dir)) is not None


def response_of(rig: str, run_dir: Path, result: dict[str, Any], response: str) -> float:
    """The named figure of a finished run (its rig's analysis, or a metric in result.json)."""
    if rig == FAKE_RIG:
        value = result["metrics"].get(response)
    else:
        from calib.sim.analysis import rig_figures
        from calib.sim.runner import RunResult

        figures = rig_figures(rig, RunResult(Path(run_dir), result))
        value = figures.get(response, result.get("metrics", {}).get(response))
    if value is None or isinstance(value, bool) or not math.isfinite(float(value)):
        raise SimulationError(f"{rig} run gave no finite {response} (got {value!r})", run_dir)
    return float(value)


@dataclass(frozen=True)
class RunTask:
    """One run to execute: everything a worker needs, nothing it must look up."""

    rig: str
    params: dict[str, Any]
    run_dir: str
    response: str
    timeout_s: float


def now_utc() -> str:
    """The current UTC time, ISO 8601 to the second (the index's started/finished)."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def execute_task(task: RunTask) -> dict[str, Any]:
    """Run (or reuse) one task and return its outcome: status, response, timings, error."""
    started = now_utc()
    clock = time.perf_counter()
    run_dir = Path(task.run_dir)
    outcome: dict[str, Any] = {"run_dir": task.run_dir, "started": started, "seed": task.params.get("seed")}
    try:
        if task.rig == FAKE_RIG:
            result = run_fake(task.params, run_dir, timeout_s=task.timeout_s)
            reused = bool(result.pop("reused", False))
        else:
            from calib.sim.runner import run_rig

            run = run_rig(task.rig, task.params, run_dir, timeout_s=task.timeout_s)
            result, reused = run.result, run.reused
        value = response_of(task.rig, run_dir, result, task.response)
    except (SimulationError, ParamError) as exc:
        outcome.update(status="failed", error=str(exc), response=None, reused=False, yade_version=None)
    else:
        outcome.update(status="done", error=None, response=value, reused=reused, yade_version=result.get("yade_version"))
    outcome["finished"] = now_utc()
    outcome["wall_s"] = round(time.perf_counter() - clock, 3)
    return outcome
