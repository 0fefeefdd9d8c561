"""The papers' chain with several tests (``[[tests]]``): each stage's part for the further tests.

Every design point runs on every test's rig (:mod:`calib.campaign.multi_test`); the main test's
files are written as for a study of one test and each further test's beside them, named
``<file>-<test name>`` (``design-drum.csv``, ``fit-drum.json``). The rules:

- **screening**: one ANOVA per test; a factor's score is its largest effect over the tests in
  units of that test's measurement sd (``|effect| / sd``), its p the smallest p over the tests
  times the number of tests that gave one, capped at 1 (Bonferroni: significant for any test at
  the study's alpha over all of them; the uncorrected smallest p is kept as ``p_min``); the
  factors are ranked by score and selected by the usual rule;
- **ascent**: a path toward one target is not defined for several, so the response surface
  spans the screening ranges of the selected factors (as with ``[ascent] enabled = false``);
- **response surface**: one fit (with its ANOVA) per test on the same design, and
  ``tests.json``: each test's fit statistics and the narrowing, the box of factor values whose
  predictions lie within ±2 sd of the first target, then of the first two, ...
  (:func:`calib.rsm.joint.consistent_box`);
- **optimisation**: the sum over the tests of ``((predicted - target) / sd)^2`` is minimised
  (:func:`calib.rsm.joint.joint_optimize`);
- **validation**: each solution's repeats run on every rig; the solution with the smallest
  sum of ``((mean - target) / sd)^2`` is chosen; ``tests.json`` gives each test's error.
  Confirmation and precision repeats (``confirm_repeats``, ``ci_half_width_deg``) run on every
  rig, until each test's interval is as narrow as asked;
- **precision** (``[rsm] se_target_deg``): each copy of the design runs on every rig and the copies
  asked for are those of the test whose pure error needs the most.
"""

from __future__ import annotations

import statistics
from pathlib import Path
from typing import Any

from calib.campaign.executor import PointOutcome, RunContext, RunPoint, run_points
from calib.campaign.multi_test import context_for_test, labels_for_test, response_key
from calib.campaign.records import read_json, sha256_file, write_frame, write_json
from calib.campaign.stages._common import add_outcomes, relative_error_percent
from calib.campaign.study import TestSpec
from calib.rsm import ResponseSurface, analyze_screening, fit_response_surface
from calib.rsm.joint import consistent_box, joint_optimize

__all__ = ["choose_over_tests", "optimize_over_tests", "p_over_tests", "responses_on_tests", "rsm_on_tests",
           "screen_on_tests", "surfaces_of_tests", "file_of_test", "validation_on_tests"]


def file_of_test(ctx: RunContext, stage: str, name: str, test: TestSpec) -> Path:
    """``stages/<stage>/<stem>-<test name><suffix>``: a further test's file beside the main one's."""
    stem, _, suffix = name.rpartition(".")
    return ctx.layout.stage_file(stage, f"{stem}-{test.name}.{suffix}")


def _run_on(ctx: RunContext, stage: str, test: TestSpec, points: list[RunPoint], require_all: bool = True):
    return run_points(context_for_test(ctx, test), stage, labels_for_test(points, test, False), require_all=require_all)


def p_over_tests(p_values: list[float]) -> float | None:
    """A factor's screening p over several tests: the smallest times their number, at most 1.

    Bonferroni's bound: a factor that affects none of k tests reaches the smallest of k p values
    below alpha with a chance of up to k x alpha, so the smallest is multiplied by k. None when
    no test gave a p (a saturated design).
    """
    return min(1.0, len(p_values) * min(p_values)) if p_values else None


def screen_on_tests(ctx: RunContext, stage: str, table, dummies: list[str], points: list[RunPoint],
                    main_effects: list[dict]) -> tuple[list[dict], dict[str, Any], list[Path]]:
    """The screening design on every further test; the effects ranked over all tests.

    Returns the combined effects (``term``, ``effect``: the main test's, ``p``: the smallest
    over the tests, Bonferroni-corrected by :func:`p_over_tests`; ``p_min``, ``score``,
    ``rank``), the decision's extra keys and the files written.
    """
    study = ctx.study
    factors = [f.as_factor() for f in study.factors]
    by_test = {study.all_tests[0].name: main_effects}
    outputs = []
    for test in study.tests:
        outcomes = _run_on(ctx, stage, test, points)
        frame = add_outcomes(table, outcomes, test.target.response)
        design_csv = write_frame(file_of_test(ctx, stage, "design.csv", test), frame)
        screen = analyze_screening(frame, factors, test.target.response, dummies=dummies, alpha=study.screening.alpha,
                                   source=ctx.layout.relative(design_csv))
        anova = screen.to_dict()
        outputs += [design_csv, write_json(file_of_test(ctx, stage, "anova.json", test), anova)]
        by_test[test.name] = anova["effects"]
    sds = {t.name: t.target.sd for t in study.all_tests}
    combined = []
    for e in main_effects:
        scores = {name: abs(next(x for x in effects if x["term"] == e["term"])["effect"]) / sds[name]
                  for name, effects in by_test.items()}
        ps = [next(x for x in effects if x["term"] == e["term"])["p"] for effects in by_test.values()]
        ps = [p for p in ps if p is not None]
        combined.append({"term": e["term"], "effect": e["effect"], "p": p_over_tests(ps),
                         "p_min": min(ps) if ps else None, "score": max(scores.values()), "scores": scores})
    for rank, e in enumerate(sorted(combined, key=lambda e: -e["score"]), start=1):
        e["rank"] = rank
    details = {
        "ranking_rule": ("over every test: score = the largest |effect| / measurement sd, "
                         "p = the smallest p times the number of tests (Bonferroni, at most 1)"),
        "effects_by_test": {name: {x["term"]: x["effect"] for x in effects} for name, effects in by_test.items()},
        "p_values_by_test": {name: {x["term"]: x["p"] for x in effects} for name, effects in by_test.items()},
        "scores": {e["term"]: e["score"] for e in combined},
    }
    return combined, details, outputs


def responses_on_tests(ctx: RunContext, stage: str, points: list[RunPoint]) -> dict[str, list[float]]:
    """Each further test's responses at ``points``, run on its rig (runs already made are reused)."""
    return {test.name: [o.response for o in _run_on(ctx, stage, test, points)] for test in ctx.study.tests}


def rsm_on_tests(ctx: RunContext, stage: str, factors, table, points: list[RunPoint],
                 main_fit: dict[str, Any]) -> tuple[dict[str, Any], list[Path]]:
    """The response-surface design on every further test, a fit per test, and the narrowing boxes."""
    study = ctx.study
    opts = study.rsm
    surfaces = [ResponseSurface.from_dict(main_fit, source="stages/rsm/fit.json")]
    fits = [_fit_row(study.all_tests[0], main_fit)]
    outputs = []
    for test in study.tests:
        outcomes = _run_on(ctx, stage, test, points)
        frame = add_outcomes(table, outcomes, test.target.response)
        design_csv = write_frame(file_of_test(ctx, stage, "design.csv", test), frame)
        fit = fit_response_surface(frame, factors, test.target.response, model=opts.model, reduce=opts.reduce,
                                   source=ctx.layout.relative(design_csv))
        data = fit.to_dict()
        data["inputs"] = {"data": {"path": ctx.layout.relative(design_csv), "sha256": sha256_file(design_csv)}}
        outputs += [design_csv, write_json(file_of_test(ctx, stage, "fit.json", test), data)]
        surfaces.append(ResponseSurface.from_dict(data, source=f"stages/rsm/fit-{test.name}.json"))
        fits.append(_fit_row(test, data))
    targets = [(t.target.value, t.target.sd) for t in study.all_tests]
    steps = consistent_box(surfaces, targets, n_sd=2.0, rng=study.seed)
    narrowing = [{"tests": [t.name for t in study.all_tests[: m + 1]], "n_sd": 2.0, **step}
                 for m, step in enumerate(steps)]
    record = {"surfaces": fits, "narrowing": narrowing}
    outputs.append(write_json(ctx.layout.stage_file(stage, "tests.json"), record))
    return {"tests": fits, "narrowing": narrowing}, outputs


def _fit_row(test: TestSpec, data: dict[str, Any]) -> dict[str, Any]:
    rows = {r["source"]: r for r in data["anova"]}
    return {"name": test.name, "rig": test.rig.name, "response": test.target.response,
            "r2": data["r2"], "adj_r2": data["adj_r2"], "model_p": rows.get("Model", {}).get("p"),
            "lack_of_fit_p": rows.get("Lack of Fit", {}).get("p")}


def surfaces_of_tests(ctx: RunContext) -> list[ResponseSurface]:
    """Each test's fitted surface, main test first (``fit.json``, then ``fit-<name>.json``)."""
    out = [ResponseSurface.from_dict(read_json(ctx.layout.stage_file("rsm", "fit.json")), source="stages/rsm/fit.json")]
    for test in ctx.study.tests:
        out.append(ResponseSurface.from_dict(read_json(file_of_test(ctx, "rsm", "fit.json", test)),
                                             source=f"stages/rsm/fit-{test.name}.json"))
    return out


def optimize_over_tests(ctx: RunContext) -> tuple[list[dict[str, Any]], str]:
    """Solutions minimising the sum of each test's ``((predicted - target) / sd)^2``, in solutions.json's shape."""
    study = ctx.study
    surfaces = surfaces_of_tests(ctx)
    targets = [(t.target.value, t.target.sd) for t in study.all_tests]
    found = joint_optimize(surfaces, targets, n_solutions=study.optimize.solutions, rng=study.seed,
                           n_starts=study.optimize.starts or None)
    main = surfaces[0]
    solutions = []
    for sol in found:
        try:
            low, high = main.prediction_interval(sol["settings"])
            interval = [float(low[0]), float(high[0])]
        except Exception:  # noqa: BLE001 - a surface without residual variance has no interval
            interval = None
        solutions.append({
            "rank": sol["rank"], "settings": sol["settings"], "coded": sol["coded"],
            "predicted": sol["predictions"][0], "prediction_interval": interval, "desirability": None,
            "predictions": {response_key(study, t): y
                            for t, y in zip(study.all_tests, sol["predictions"], strict=True)},
            "z": {t.name: z for t, z in zip(study.all_tests, sol["z"], strict=True)},
            "objective": sol["objective"],
        })
    best = solutions[0]
    reason = (f"minimised the sum over {len(targets)} tests of ((predicted - target)/sd)^2: best "
              f"{best['objective']:.3g} ("
              + ", ".join(f"{name} z = {z:+.2f}" for name, z in best["z"].items()) + ")")
    return solutions, reason


def validation_on_tests(ctx: RunContext, stage: str, points: list[RunPoint]) -> dict[str, list[PointOutcome]]:
    """The solutions' repeats on every further test's rig: ``test name -> outcomes`` (failures kept)."""
    return {test.name: _run_on(ctx, stage, test, points, require_all=False) for test in ctx.study.tests}


def _stats(values: list[float], test: TestSpec) -> dict[str, Any]:
    mean = statistics.fmean(values) if values else None
    return {"name": test.name, "rig": test.rig.name, "response": test.target.response, "target": test.target.value,
            "sd": test.target.sd, "values": values, "n": len(values), "achieved": mean,
            "relative_error_percent": None if mean is None else relative_error_percent(mean, test.target.value),
            "error_in_sd": None if mean is None else abs(mean - test.target.value) / test.target.sd}


def choose_over_tests(ctx: RunContext, summaries: list[dict], outcomes: dict[str, list[PointOutcome]],
                      repeats: int) -> tuple[dict | None, list[dict[str, Any]]]:
    """The solution with the smallest sum over the tests of ``((mean - target) / sd)^2``.

    ``outcomes``: each test's repeats (main test included), ``repeats`` per solution in the
    solutions' order. Returns the chosen entry (None if no solution has a run on every rig)
    and, per solution, its objective and per-test table.
    """
    per_solution = []
    for k, entry in enumerate(summaries):
        rows = []
        for test in ctx.study.all_tests:
            group = outcomes[test.name][k * repeats: (k + 1) * repeats]
            row = _stats([o.response for o in group if o.status == "done"], test)
            row["run_ids"] = [o.run_id for o in group if o.status == "done"]
            rows.append(row)
        ok = all(r["achieved"] is not None for r in rows)
        objective = sum(r["error_in_sd"] ** 2 for r in rows) if ok else None
        per_solution.append({"solution": entry["solution"], "objective": objective, "tests": rows})
    usable = [s for s in per_solution if s["objective"] is not None]
    chosen = min(usable, key=lambda s: (s["objective"], s["solution"])) if usable else None
    return chosen, per_solution
