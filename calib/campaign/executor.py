"""Running a stage's design points: reuse what is done, run the gaps, retry failures once.

A design point is a set of factor values and a replicate number. Its seed is a hash of the
study seed, the values, the replicate and the attempt, so the same point asks for the same run
in every stage and every session (a run is keyed by the hash of its full params: the BBD's
first centre run *is* the ascent run at that point). For each point:

1. attempt 0: if its run directory holds a valid ``result.json``, it is done (nothing runs);
   if the index records that attempt as failed, go to the next attempt (``retry_failed``
   runs it again); otherwise the run is sent to the backend;
2. a failed run (crash, divergence, time limit: :class:`~calib.errors.SimulationError`) is
   recorded with its log tail and retried with another seed (``[execution] retries``, 1);
3. a point whose every attempt failed is reported; :func:`run_points` then raises
   :class:`~calib.errors.CampaignError` unless the stage accepts missing points.

A run sent to the backend is recorded ``queued`` (no start time); it becomes ``running``, with
its start time, once a worker has taken it (a backend that cannot tell, Dask, keeps it
``queued`` until it ends, then records the worker's start time). Ctrl-C stops the backend's
runs, marks the running rows ``interrupted`` and the queued ones ``cancelled``, and re-raises;
a backend that loses its cluster (:class:`~calib.errors.ClusterLostError`: the Dask scheduler
went away) has its rows marked the same way and the error re-raised with the stage and how to
resume.
The runs each stage used are kept in :attr:`RunContext.used_runs` (the pipeline records them
in the stage's decision, so a later session can check they are still done).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from calib.campaign.layout import StudyLayout
from calib.campaign.progress import StageProgress
from calib.campaign.store import RunStore
from calib.campaign.study import Study
from calib.errors import CalibError, CampaignError, ClusterLostError, SimulationError
from calib.interrupts import interrupt_at_safe_points
from calib.runs.backends import Backend
from calib.runs.batch import run_keys
from calib.runs.rigs import RunTask, finished_result, now_utc, resolve_run_params, response_of
from calib.runs.seeds import derive_seed
from calib.sim.runner import run_id as content_id

__all__ = ["PointOutcome", "RunContext", "RunPoint", "point_seed", "run_points"]


def point_seed(study_seed: int, values: dict[str, float], replicate: int, attempt: int) -> int:
    """The seed of one attempt at one design point (31 bits, stable across versions)."""
    return derive_seed({"seed": study_seed, "values": values, "replicate": replicate, "attempt": attempt})


@dataclass(frozen=True)
class RunPoint:
    """One design point of a stage: every factor's value, and which replicate it is."""

    label: str
    values: dict[str, float]
    replicate: int = 0


@dataclass
class PointOutcome:
    """How a design point went: its response (None if every attempt failed) and its attempts."""

    point: RunPoint
    status: str = "pending"
    response: float | None = None
    run_id: str | None = None
    seed: int | None = None
    wall_s: float = 0.0
    reused: bool = False
    attempts: list[dict[str, Any]] = field(default_factory=list)
    #: a replicated point's responses, one per replicate (its ``response`` is their mean)
    replicate_responses: list[float] = field(default_factory=list)

    @property
    def error(self) -> str | None:
        return self.attempts[-1].get("error") if self.attempts else None


@dataclass
class RunContext:
    """What running points needs: the study, its folder, index, backend and options."""

    study: Study
    layout: StudyLayout
    store: RunStore
    backend: Backend
    logger: Any
    progress: bool | None = None
    retry_failed: bool = False
    #: stage -> run ids of the finished runs its points used (this session)
    used_runs: dict[str, set[str]] = field(default_factory=dict)

    def params(self, values: dict[str, float], seed: int) -> dict[str, Any]:
        rig = self.study.rig
        return resolve_run_params(rig.name, self.study.material_file, rig.fidelity, rig.fixed, values, seed)

    def planned_run(self, point: RunPoint, attempt: int) -> tuple[int, dict[str, Any], str, Path]:
        """Attempt ``attempt`` at ``point`` on this study's rig: its seed, params, run id and run folder
        (the run :func:`run_points` makes, and ``calib export-batch`` lists)."""
        seed = point_seed(self.study.seed, point.values, point.replicate, attempt)
        params = self.params(point.values, seed)
        rid = content_id(self.study.rig.name, params)
        return seed, params, rid, self.layout.run_dir(rid)


def run_points(ctx: RunContext, stage: str, points: list[RunPoint], *, require_all: bool = True) -> list[PointOutcome]:
    """Make sure every point has a finished run (see the module notes); outcomes in order."""
    with interrupt_at_safe_points() as interrupted:
        return _run_points(ctx, stage, points, require_all, interrupted)


def _run_points(ctx: RunContext, stage: str, points: list[RunPoint], require_all: bool,
                interrupted: Callable[[], bool]) -> list[PointOutcome]:
    study, rig = ctx.study, ctx.study.rig.name
    outcomes = [PointOutcome(p) for p in points]
    bar = StageProgress(stage, len(points), enabled=ctx.progress)
    queued: set[str] = set()     # run ids sent to the backend and not yet back
    recorded: set[str] = set()   # run ids recorded done from a run of this call
    started: set[str] = set()    # run ids recorded as running (a worker has them)

    def prepare(i: int, attempt: int):
        """Attempt ``attempt`` at point ``i``: reuse a finished run, skip a recorded failure, or run it."""
        point, out = points[i], outcomes[i]
        if attempt > study.execution.retries:
            return None
        try:
            seed, params, rid, run_dir = ctx.planned_run(point, attempt)
        except CalibError as exc:
            raise CampaignError(f"{stage}: design point {point.label} is outside what rig {rig!r} accepts ({exc}); "
                                "narrow the factor ranges or the ascent step") from None
        out.run_id, out.seed = rid, seed
        task = RunTask(rig, params, str(run_dir), study.target.response, study.rig.timeout_s)
        if rid in queued:  # the same run asked twice in this stage: wait for it once
            return task
        decided = {"decided": True, "seed": seed, "run_dir": str(run_dir)}
        result = finished_result(rig, params, run_dir)
        if result is not None:
            try:
                value = response_of(rig, run_dir, result, study.target.response)
            except SimulationError as exc:
                _failed(ctx, stage, out, rid, attempt, seed, str(exc), None)
                bar.failed()
                return {**decided, "status": "failed", "error": str(exc)}
            row = ctx.store.get(stage, rid)
            if row is None or row["status"] != "done" or row["response"] != value:
                ctx.store.record(stage, rid, label=point.label, attempt=attempt, status="done", seed=seed,
                                 wall_s=result.get("wall_s"), response=value,
                                 finished=(row or {}).get("finished") or None, error=None)
            out.response, out.reused, out.wall_s = value, True, float(result.get("wall_s") or 0.0)
            out.attempts.append({"run_id": rid, "seed": seed, "status": "done"})
            return {**decided, "status": "done", "response": value, "reused": True}
        row = ctx.store.get(stage, rid)
        if row is not None and row["status"] == "failed" and not ctx.retry_failed:
            out.attempts.append({"run_id": rid, "seed": seed, "status": "failed", "error": row["error"]})
            return {**decided, "status": "failed", "error": row["error"]}
        ctx.store.record(stage, rid, label=point.label, attempt=attempt, status="queued", seed=seed,
                         started=None, finished=None, error=None, response=None, wall_s=None)
        queued.add(rid)
        return task

    def on_attempt(i: int, attempt: int, result: dict[str, Any]) -> None:
        if result.get("decided"):
            return  # prepare recorded it
        out, rid = outcomes[i], Path(result["run_dir"]).name
        queued.discard(rid)
        if result["status"] == "done":
            out.response, out.wall_s, out.reused = result["response"], result["wall_s"], result["reused"]
            out.attempts.append({"run_id": rid, "seed": result["seed"], "status": "done"})
            if rid not in recorded:
                recorded.add(rid)
                ctx.store.record(stage, rid, status="done", started=result["started"], finished=result["finished"],
                                 wall_s=result["wall_s"], response=result["response"], error=None)
        else:
            _failed(ctx, stage, out, rid, attempt, result["seed"], result["error"], result)
            bar.failed()

    def on_done(i: int, last: dict[str, Any] | None) -> None:
        outcomes[i].status = "done" if last is not None and last["status"] == "done" else "failed"
        bar.advance()

    def on_started(keys: list[int], task: RunTask) -> None:
        rid = Path(task.run_dir).name
        if rid not in started:
            started.add(rid)
            ctx.store.record(stage, rid, status="running", started=now_utc())

    try:
        run_keys(range(len(points)), prepare, backend=ctx.backend, on_attempt=on_attempt, on_done=on_done,
                 on_started=on_started, interrupted=interrupted)
    except KeyboardInterrupt:
        n = ctx.store.mark_interrupted()
        ctx.logger.warning("%s: interrupted; %d running run(s) stopped, finished runs are kept", stage, n)
        raise
    except ClusterLostError as exc:
        n_lost = len(queued)
        ctx.store.mark_interrupted()
        ctx.logger.warning("%s: %s; %d run(s) in flight lost, finished runs are kept", stage, exc, n_lost)
        raise ClusterLostError(
            f"{stage}: {exc}; {n_lost} run(s) in flight are lost, the finished ones are kept. Run 'calib run' "
            "again (with --scheduler once a scheduler is up, or without it to run here) to finish the study"
        ) from None
    finally:
        bar.close()
    ctx.used_runs.setdefault(stage, set()).update(o.run_id for o in outcomes if o.status == "done" and o.run_id)
    failed = [o for o in outcomes if o.status != "done"]
    if failed and require_all:
        first = failed[0]
        raise CampaignError(
            f"stage {stage} cannot be completed: {len(failed)} of {len(points)} design points failed on every "
            f"attempt (first: {first.point.label}). Fix the cause and run 'calib run' again "
            f"(--retry-failed runs failed attempts again). Last error: {first.error}"
        )
    return outcomes


def _failed(ctx: RunContext, stage: str, out: PointOutcome, rid: str, attempt: int, seed: int, error: str,
            result: dict[str, Any] | None) -> None:
    out.attempts.append({"run_id": rid, "seed": seed, "status": "failed", "error": error})
    extra = {k: result[k] for k in ("started", "finished", "wall_s")} if result else {}
    ctx.store.record(stage, rid, label=out.point.label, attempt=attempt, status="failed", seed=seed, error=error,
                     **extra)
    retry = "retrying with another seed" if attempt < ctx.study.execution.retries else "no retries left"
    ctx.logger.warning("%s: %s run %s (seed %s) failed, %s: %s", stage, out.point.label, rid, seed, retry, error)
