"""The sequential method as one campaign stage (``[stages] method = "sequential"``).

:func:`calib.sequential.calibrate_sequential` chooses the runs; this stage evaluates each batch
it asks for through :func:`calib.campaign.executor.run_points`, so the runs live in the same
run store as the classic chain's (content-hashed directories, the SQLite index, retries, the
progress bar, Ctrl-C and resume). A setting asked for again (the validation repeats of the
recommended point) is the next replicate: a new seed. The search is deterministic given the
study seed and the responses, so a resumed campaign replays it from the finished runs without
running YADE again and continues where it stopped.

Files: ``stages/sequential/result.json`` (:meth:`SequentialResult.to_dict`: the consistent
region, the identified factors, the recommended point and its validation), ``runs.csv`` (one
row per run) and ``region.png`` (projection plots), then ``decision.json``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from calib.campaign.executor import RunContext, RunPoint, run_points
from calib.campaign.records import input_hashes, write_decision, write_frame, write_json
from calib.campaign.stages._common import values_with

__all__ = ["STAGE", "inputs", "plan", "run"]

STAGE = "sequential"


def inputs(ctx: RunContext) -> list[Path]:
    return []


def plan(ctx: RunContext) -> list[RunPoint]:
    """Unknown before running: each batch is chosen from the runs before it."""
    return []


def _evaluator(ctx: RunContext):
    from calib.sequential import ReplicateTracker

    study, response = ctx.study, ctx.study.target.response
    tracker = ReplicateTracker()
    asked = [0]

    def evaluate(batch: list[dict[str, float]]) -> list[dict[str, float]]:
        points = []
        for settings in batch:
            asked[0] += 1
            values = values_with(study, settings)
            points.append(RunPoint(f"seq-{asked[0]:02d}", values, tracker.next(values)))
        outcomes = run_points(ctx, STAGE, points, require_all=False)
        return [{response: o.response if o.response is not None else math.nan} for o in outcomes]

    return evaluate


def run(ctx: RunContext) -> dict[str, Any]:
    from calib.sequential import calibrate_sequential

    study, layout = ctx.study, ctx.layout
    opts = study.sequential
    hashes = input_hashes(layout, study, STAGE, inputs(ctx))
    target = study.target
    factors = [f.as_factor() for f in study.factors]
    result = calibrate_sequential(
        factors,
        {target.response: (target.value, target.sd)},
        _evaluator(ctx),
        budget=opts.budget,
        batch_size=max(1, ctx.backend.workers),
        rng=study.seed,
        n_initial=opts.n_initial or None,
        relative_tolerance=opts.relative_tolerance,
        n_sd=opts.n_sd,
        validation_repeats=opts.validation_repeats,
        callback=lambda b: ctx.logger.info("sequential: batch %d, best relative error %.2f %%", b.batch,
                                           b.best_relative_error_percent),
    )
    result_json = write_json(layout.stage_file(STAGE, "result.json"), result.to_dict())
    runs_csv = write_frame(layout.stage_file(STAGE, "runs.csv"), result.to_frame())
    outputs = [result_json, runs_csv]
    try:
        region_png = layout.stage_file(STAGE, "region.png")
        result.plot(region_png)
        outputs.append(region_png)
    except Exception as exc:  # noqa: BLE001 - a plot must not lose the calibration
        ctx.logger.warning("sequential: region plot not drawn: %s", exc)
    result.raise_for_status()  # an unreachable target: the message names the closest value and the limiting factor
    rec, val = result.recommended, result.validation
    verdicts = "; ".join(f"{i.factor} {i.verdict} ({i.low:.4g}-{i.high:.4g})" for i in result.identification)
    reason = (f"{result.message}; {result.n_runs} search runs + {result.n_validation_runs} validation repeats; "
              f"consistent region {100 * result.region_fraction:.1f} % of the factor box; {verdicts}")
    return write_decision(
        layout, STAGE,
        decision=f"recommend {', '.join(f'{k} = {v:.4g}' for k, v in rec.settings.items())} ({result.status})",
        reason=reason,
        inputs=hashes,
        outputs=outputs,
        status=result.status,
        settings=dict(rec.settings),
        run_ids=_run_ids(ctx, rec.settings, val),
        validation=val.to_dict() if val else None,
        recommended=rec.to_dict(),
    )


def _run_ids(ctx: RunContext, settings: dict[str, float], validation) -> list[str]:
    """Run ids of the recommended point's runs (search run and repeats) from the index."""
    rows = [r for r in ctx.store.rows() if r["stage"] == STAGE and r["status"] == "done"]
    from calib.campaign.executor import point_seed
    from calib.sim.runner import run_id as content_id

    values = values_with(ctx.study, settings)
    wanted = []
    n = 1 + (len(validation.values[ctx.study.target.response]) if validation else 0)
    done = {r["run_id"] for r in rows}
    for replicate in range(n + 2):
        for attempt in range(ctx.study.execution.retries + 1):
            seed = point_seed(ctx.study.seed, values, replicate, attempt)
            rid = content_id(ctx.study.rig.name, ctx.params(values, seed))
            if rid in done:
                wanted.append(rid)
                break
    return wanted
