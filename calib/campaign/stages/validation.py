"""Validation: simulate the best solutions with repeated seeds; choose by measured error.

The first ``[validation] solutions`` solutions are each run ``repeats`` times (seeds of their
own, never those of a design run; factors not in the response surface at their hold values). The solution whose mean
simulated response has the smallest relative error to the target is chosen, as liu2025 chose
solution 4 of Table 9 by simulation. With ``confirm_repeats`` the chosen solution is then run
until it has that many repeats (liu2025 repeated its choice five times); its figures are
those of all its repeats, the choice stays that of the first ``repeats``. With
``ci_half_width_deg`` the chosen solution is repeated further, a batch of
:data:`PRECISION_BATCH` at a time, until the 95 % confidence interval of its mean
(``t(0.975, n - 1) sd / sqrt(n)``) is at most that wide on each side or it has ``max_repeats``
repeats; the summary records the width asked, the width reached and whether it got there. In a study of
several tests the chosen solution's further repeats run on every test's rig, and the interval asked holds
for each test whose figure is an angle (``*_deg``). A solution whose every
repeat failed is reported and left out; the stage fails only if none is left. Writes
``repeats.csv`` (solution, repeat, seed, run_id, status, response), ``summary.json`` and
``decision.json``.
"""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

import pandas as pd

from calib.campaign.executor import RunContext, RunPoint, run_points
from calib.campaign.records import input_hashes, read_json, write_decision, write_frame, write_json
from calib.campaign.solution_records import (
    SUMMARY_SCHEMA_VERSION,
    ValidatedSolution,
    ValidationSummary,
)
from calib.campaign.stages._common import relative_error_percent, values_with
from calib.campaign.stages._tests import choose_over_tests, validation_on_tests
from calib.errors import CampaignError
from calib.intervals import t_half_width

__all__ = ["STAGE", "inputs", "plan", "run", "SUMMARY_SCHEMA_VERSION"]

STAGE = "validation"
#: Replicate number of a solution's first repeat: its seeds differ from every design run's, so a
#: solution on a design point is still checked with new simulations.
FIRST_REPEAT = 100
#: repeats added at a time while the chosen solution's interval is wider than asked (two cores)
PRECISION_BATCH = 2


def inputs(ctx: RunContext) -> list[Path]:
    return [ctx.layout.stage_file("optimize", "solutions.json")]


def _solutions(ctx: RunContext) -> list[dict[str, Any]]:
    return read_json(inputs(ctx)[0])[: ctx.study.validation.solutions]


def plan(ctx: RunContext) -> list[RunPoint]:
    points = []
    for sol in _solutions(ctx):
        values = values_with(ctx.study, sol["settings"])
        points += [RunPoint(f"sol{sol['rank']}-rep{r + 1}", values, FIRST_REPEAT + r)
                   for r in range(ctx.study.validation.repeats)]
    return points


def confirm_plan(ctx: RunContext, solution: dict[str, Any], first: int | None = None,
                 last: int | None = None) -> list[RunPoint]:
    """The chosen solution's repeats ``first + 1`` to ``last`` (default: up to ``confirm_repeats``)."""
    values = values_with(ctx.study, solution["settings"])
    first = ctx.study.validation.repeats if first is None else first
    last = ctx.study.validation.confirm_repeats if last is None else last
    return [RunPoint(f"sol{solution['rank']}-rep{r + 1}", values, FIRST_REPEAT + r) for r in range(first, last)]


def ci_half_width(values: list[float]) -> float | None:
    """Half-width of the 95 % confidence interval of the mean of ``values`` (None below 2).

    >>> round(ci_half_width([30.0, 31.0, 32.0]), 4)
    2.4841
    """
    if len(values) < 2:
        return None
    return t_half_width(statistics.stdev(values), len(values))


def _widest_interval(study, mine: list, further: dict[str, list]) -> float | None:
    """The widest 95 % half-width of the chosen solution's mean over the tests whose figure is an angle
    (``*_deg``; the main test always): the precision asked holds when every one is at most that wide."""
    widths = [ci_half_width([o.response for o in mine if o.status == "done"])]
    for test in study.tests:
        if test.target.response.endswith("_deg"):
            widths.append(ci_half_width([o.response for o in further[test.name] if o.status == "done"]))
    return None if any(w is None for w in widths) else max(widths)


def _summary(sol: dict[str, Any], outcomes: list, target: float) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """One solution's mean, sd, CV and relative error over its repeats, and its rows of repeats.csv."""
    rows = [{"solution": sol["rank"], "repeat": r, "seed": o.seed, "run_id": o.run_id, "status": o.status,
             "response": o.response} for r, o in enumerate(outcomes, start=1)]
    values = [o.response for o in outcomes if o.status == "done"]
    entry: dict[str, Any] = {"solution": sol["rank"], "settings": sol["settings"], "predicted": sol["predicted"],
                             "n": len(values), "failed": len(outcomes) - len(values),
                             "run_ids": [o.run_id for o in outcomes if o.status == "done"],
                             "seeds": [o.seed for o in outcomes if o.status == "done"]}
    if values:
        mean = statistics.fmean(values)
        sd = statistics.stdev(values) if len(values) > 1 else None
        entry.update(mean=mean, sd=sd, cv_percent=None if sd is None else 100.0 * sd / abs(mean),
                     relative_error_percent=relative_error_percent(mean, target))
    return entry, rows


def run(ctx: RunContext) -> dict[str, Any]:
    study, layout = ctx.study, ctx.layout
    hashes = input_hashes(layout, study, STAGE, inputs(ctx))
    solutions = _solutions(ctx)
    repeats = study.validation.repeats
    outcomes = run_points(ctx, STAGE, plan(ctx), require_all=False)
    target = study.target.value
    per_solution = [_summary(sol, outcomes[k * repeats: (k + 1) * repeats], target) for k, sol in enumerate(solutions)]
    summaries = [entry for entry, _ in per_solution]
    usable = [s for s in summaries if s["n"]]
    if not usable:
        raise CampaignError("validation: every repeat of every solution failed; see runs.sqlite and the run logs")
    chosen = min(usable, key=lambda s: (s["relative_error_percent"], s["solution"]))
    errors = ", ".join(f"solution {s['solution']}: {s['relative_error_percent']:.2f}%" for s in usable)
    dropped = [str(s["solution"]) for s in summaries if not s["n"]]
    reason = f"smallest relative error of the mean of {repeats} repeats ({errors})"
    over_tests, runs = None, {}
    if study.tests:  # every solution's repeats on every rig; chosen by the sum of ((mean - target)/sd)^2
        runs = {study.all_tests[0].name: outcomes, **validation_on_tests(ctx, STAGE, plan(ctx))}
        best, over_tests = choose_over_tests(ctx, summaries, runs, repeats)
        if best is None:
            raise CampaignError("validation: no solution has a finished repeat on every test's rig; see runs.sqlite")
        chosen = next(s for s in summaries if s["solution"] == best["solution"])
        reason = (f"smallest sum over {len(study.all_tests)} tests of ((mean of {repeats} repeats - target)/sd)^2 ("
                  + ", ".join(f"solution {s['solution']}: {s['objective']:.3g}" for s in over_tests
                              if s["objective"] is not None) + ")")
    if dropped:
        reason += f"; solution(s) {', '.join(dropped)} left out: every repeat failed"
    confirm = study.validation.confirm_repeats
    k = next(i for i, s in enumerate(summaries) if s is chosen)
    mine = outcomes[k * repeats: (k + 1) * repeats]
    # a study of several tests repeats the chosen solution on every test's rig: its further tests' runs
    further = {t.name: runs[t.name][k * repeats: (k + 1) * repeats] for t in study.tests}

    def repeat_chosen(first: int, last: int) -> None:
        nonlocal mine
        points = confirm_plan(ctx, solutions[k], first, last)
        mine = mine + run_points(ctx, STAGE, points, require_all=False)
        for name, done in validation_on_tests(ctx, STAGE, points).items():
            further[name] = further[name] + done

    if confirm > repeats:  # the chosen solution topped up to confirm repeats (liu2025: five)
        repeat_chosen(repeats, confirm)
        per_solution[k] = _summary(solutions[k], mine, target)
        chosen = summaries[k] = per_solution[k][0]
        chosen["chosen_by_repeats"] = repeats
        reason += (f"; confirmed with {chosen['n']} repeats in all: mean {chosen['mean']:.4g}, "
                   f"relative error {chosen['relative_error_percent']:.2f}%")
    precision = study.validation.ci_half_width_deg
    if precision > 0:
        cap = study.validation.max_repeats
        while True:
            width = _widest_interval(study, mine, further)
            if (width is not None and width <= precision) or len(mine) >= cap:
                break
            repeat_chosen(len(mine), min(len(mine) + PRECISION_BATCH, cap))
        per_solution[k] = _summary(solutions[k], mine, target)
        first_choice = chosen.get("chosen_by_repeats", repeats)
        chosen = summaries[k] = per_solution[k][0]
        chosen["chosen_by_repeats"] = first_choice
        reached = width is not None and width <= precision
        chosen.update(ci_half_width_asked=precision, ci_half_width=width, ci_half_width_reached=reached)
        shown = "undefined" if width is None else f"{width:.3g}"
        over = f" (the widest of the {len(study.all_tests)} tests' angles)" if study.tests else ""
        reason += (f"; repeated for precision: 95 % interval of the mean ±{shown}{over} with {chosen['n']} repeats "
                   + (f"(asked ±{precision:g}: reached)" if reached else
                      f"(asked ±{precision:g}: not reached within max_repeats = {cap})"))
    if over_tests is not None and len(mine) > repeats:  # the chosen solution's rows with all its repeats
        _, rows_now = choose_over_tests(ctx, [chosen], {study.all_tests[0].name: mine, **further}, len(mine))
        next(s for s in over_tests if s["solution"] == chosen["solution"])["tests"] = rows_now[0]["tests"]
    rows = [row for _, solution_rows in per_solution for row in solution_rows]
    repeats_csv = write_frame(layout.stage_file(STAGE, "repeats.csv"), pd.DataFrame(rows))
    summary = ValidationSummary(
        solutions=tuple(ValidatedSolution(**{**s, "run_ids": tuple(s["run_ids"]), "seeds": tuple(s["seeds"])})
                        for s in summaries),
        chosen=chosen["solution"], response=study.target.response, target=target, target_sd=study.target.sd,
        repeats=repeats, confirm_repeats=confirm, ci_half_width_deg=precision,
        max_repeats=study.validation.max_repeats).to_json()
    summary_json = write_json(layout.stage_file(STAGE, "summary.json"), summary)
    test_files = []
    if over_tests is not None:
        test_files.append(write_json(layout.stage_file(STAGE, "tests.json"),
                                     _tests_record(study, chosen, over_tests)))
    return write_decision(
        layout, STAGE,
        decision=f"choose solution {chosen['solution']}",
        reason=reason,
        inputs=hashes,
        outputs=[repeats_csv, summary_json, *test_files],
        chosen=chosen["solution"],
        settings=chosen["settings"],
        mean=chosen["mean"],
        relative_error_percent=chosen["relative_error_percent"],
    )


def _tests_record(study, chosen: dict[str, Any], over_tests: list[dict[str, Any]]) -> dict[str, Any]:
    """``tests.json``: each solution's per-test errors, the chosen one, and the chosen solution's row per test.

    The main test's row is the chosen solution's figures (its confirmation repeats included).
    """
    mine = next(s for s in over_tests if s["solution"] == chosen["solution"])
    rows = [dict(row) for row in mine["tests"]]
    main = rows[0]
    main.update(achieved=chosen["mean"], relative_error_percent=chosen["relative_error_percent"],
                error_in_sd=abs(chosen["mean"] - study.target.value) / study.target.sd, run_ids=chosen["run_ids"],
                values=None, n=chosen["n"])
    return {"rule": "smallest sum over the tests of ((mean - target) / sd)^2", "chosen": chosen["solution"],
            "tests": rows, "solutions": over_tests}
