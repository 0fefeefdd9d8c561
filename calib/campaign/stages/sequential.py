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

A study of several tests (``[[tests]]``) runs each point on every test's rig and calibrates to
every target at once (:mod:`calib.campaign.multi_test`); ``tests.json`` (also in the decision)
then holds each test's target, the recommended point's values and error, and the shrinkage:
the consistent region with the first test alone and with each test added, as each factor's
5-95 % range.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from calib.campaign.executor import PointOutcome, RunContext, RunPoint, run_points
from calib.campaign.multi_test import response_key, run_points_on_tests
from calib.campaign.records import input_hashes, write_decision, write_frame, write_json
from calib.campaign.stage_records import SequentialRecord
from calib.campaign.stages._common import values_with
from calib.sequential import ReplicateTracker, calibrate_sequential

__all__ = ["STAGE", "inputs", "plan", "run"]

STAGE = "sequential"


def inputs(ctx: RunContext) -> list[Path]:
    return []


def plan(ctx: RunContext) -> list[RunPoint]:
    """Unknown before running: each batch is chosen from the runs before it."""
    return []


def _point_namer(study, outcomes: list[PointOutcome]):
    """``next_points(batch)``: the batch's settings as run points named ``seq-NN`` after the runs in
    ``outcomes``, each with its replicate number at its values."""
    tracker = ReplicateTracker()

    def next_points(batch: list[dict[str, float]]) -> list[RunPoint]:
        points = []
        for settings in batch:
            values = values_with(study, settings)
            points.append(RunPoint(f"seq-{len(outcomes) + len(points) + 1:02d}", values, tracker.next(values)))
        return points

    return next_points


def _evaluator(ctx: RunContext, outcomes: list[PointOutcome]):
    """``evaluate(batch)`` for the search; every run's outcome is appended to ``outcomes``."""

    response = ctx.study.target.response
    next_points = _point_namer(ctx.study, outcomes)

    def evaluate(batch: list[dict[str, float]]) -> list[dict[str, float]]:
        done = run_points(ctx, STAGE, next_points(batch), require_all=False)
        outcomes.extend(done)
        return [{response: o.response if o.response is not None else math.nan} for o in done]

    return evaluate


def _tests_evaluator(ctx: RunContext, outcomes: list[PointOutcome], others: dict[str, list[PointOutcome]]):
    """``evaluate(batch)`` of a study of several tests: each point runs on every test's rig.

    The main test's outcomes go to ``outcomes`` (as for one test), the others' to ``others``
    by test name; the responses are named by :func:`response_key`.
    """

    study = ctx.study
    next_points = _point_namer(study, outcomes)

    def evaluate(batch: list[dict[str, float]]) -> list[dict[str, float]]:
        points = next_points(batch)
        by_test = run_points_on_tests(ctx, STAGE, points, require_all=False)
        responses: list[dict[str, float]] = [{} for _ in points]
        for i, test in enumerate(study.all_tests):
            done = by_test[test.name]
            (outcomes if i == 0 else others.setdefault(test.name, [])).extend(done)
            key = response_key(study, test)
            for row, o in zip(responses, done, strict=True):
                row[key] = o.response if o.response is not None else math.nan
        return responses

    return evaluate


def _tests_record(study, result, wanted: dict[str, float], outcomes: list[PointOutcome],
                  others: dict[str, list[PointOutcome]]) -> dict[str, Any]:
    """Per test: its target, the recommended point's observed/predicted value, the repeats, the error.

    Plus the shrinkage: the consistent region with the first test alone, then with each test
    added (region share of the box and each factor's 5-95 % range).
    """

    rows = []
    rec, val = result.recommended, result.validation
    for i, test in enumerate(study.all_tests):
        key = response_key(study, test)
        done = outcomes if i == 0 else others.get(test.name, [])
        mine = [o for o in done if o.status == "done" and o.point.values == wanted]
        values = list(val.values[key]) if val is not None else ([rec.observed[key]] if rec is not None else [])
        mean = sum(values) / len(values) if values else None
        rows.append({
            "name": test.name, "rig": test.rig.name, "fidelity": test.rig.fidelity, "response": test.target.response,
            "key": key, "target": test.target.value, "sd": test.target.sd, "source": test.target.source,
            "predicted": rec.predicted[key] if rec is not None else None,
            "values": values, "achieved": mean,
            "relative_error_percent": (100.0 * abs(mean - test.target.value) / abs(test.target.value)
                                       if mean is not None else None),
            "error_in_sd": abs(mean - test.target.value) / test.target.sd if mean is not None else None,
            "run_ids": [o.run_id for o in mine],
        })
    shrinkage = [dict(step.to_dict(), tests=[study.all_tests[m].name for m in range(len(step.targets))])
                 for step in result.shrinkage]
    return {"tests": rows, "shrinkage": shrinkage}


def run(ctx: RunContext) -> dict[str, Any]:
    study, layout = ctx.study, ctx.layout
    opts = study.sequential
    hashes = input_hashes(layout, study, STAGE, inputs(ctx))
    target = study.target
    factors = [f.as_factor() for f in study.factors]
    outcomes: list[PointOutcome] = []
    others: dict[str, list[PointOutcome]] = {}
    targets = {response_key(study, t): (t.target.value, t.target.sd) for t in study.all_tests}
    result = calibrate_sequential(
        factors,
        targets if study.tests else {target.response: (target.value, target.sd)},
        _tests_evaluator(ctx, outcomes, others) if study.tests else _evaluator(ctx, outcomes),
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
    path = layout.stage_file(STAGE, "result.json")
    result_json = write_json(path, SequentialRecord.from_json(result.to_dict(), layout.relative(path)).to_json())
    runs_csv = write_frame(layout.stage_file(STAGE, "runs.csv"), result.to_frame())
    outputs = [result_json, runs_csv]
    tests = None
    if study.tests and result.recommended is not None:
        tests = _tests_record(study, result, values_with(study, result.recommended.settings), outcomes, others)
        outputs.append(write_json(layout.stage_file(STAGE, "tests.json"), tests))
    try:
        region_png = layout.stage_file(STAGE, "region.png")
        result.plot(region_png)
        outputs.append(region_png)
    except Exception as exc:  # noqa: BLE001 - a plot must not lose the calibration
        ctx.logger.warning("sequential: region plot not drawn: %s", exc)
    result.raise_for_status()  # an unreachable target: the message names the closest value and the limiting factor
    rec, val = result.recommended, result.validation
    wanted = values_with(study, rec.settings)
    mine = [o for o in outcomes if o.status == "done" and o.point.values == wanted]  # search run + repeats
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
        run_ids=[o.run_id for o in mine],
        seeds=[o.seed for o in mine],
        validation=val.to_dict() if val else None,
        recommended=rec.to_dict(),
        **({"tests": tests["tests"], "shrinkage": tests["shrinkage"]} if tests else {}),
    )
