"""Response surface: a Box-Behnken (or central composite) design on the ascent's levels, and its fit.

The levels come from the ascent's decision (the best step as centre, its neighbours as -1
and +1) or, with the ascent skipped, from the screening ranges. The quadratic model (or the
``[rsm] model``) is fitted with :func:`calib.rsm.fit_response_surface`; ``fit.json`` is its
``to_dict()``, the ``calib fit`` contract, with the design file's hash under ``inputs``.
With ``[rsm] replicates = K`` every design row runs K times (K seeds, K piles) and the fit
takes every run: the replicates give the ANOVA its pure error and average the pile's scatter.

With ``[rsm] se_target_deg = X`` the stage then spends runs where the scatter requires: from
the K copies it estimates the per-run sd (pooled within-setting sd, centre points included),
asks for ``n = ceil((sd / X)^2)`` copies (a setting's mean then has a standard error of at most
X) and runs further whole copies of the design, in the :func:`replicated_table` order (the
first copies are the same points and seeds as without the key), a batch at a time: half the
copies still estimated missing, rounded up, then the sd is estimated again from every run. It
stops when the copies run reach the copies asked for, or ``max_replicates``. Whole copies keep
the design balanced (every setting as often as in the design), as the ANOVA's pure error and
lack of fit expect; the per-setting sd of a few replicates is too uncertain to give one setting
more runs than another (with 2 degrees of freedom its 95 % interval spans a factor of ten in
variance). The extra copies depend on the responses, so ``calib export-batch`` lists only the
first K (:func:`plan`); ``calib run`` runs the rest. The decision records the target, the sd,
the copies and whether the target was reached (``replication``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from calib.campaign.executor import RunContext, RunPoint, run_points
from calib.campaign.records import (
    input_hashes,
    read_json,
    sha256_file,
    write_decision,
    write_frame,
    write_json,
)
from calib.campaign.stage_records import FitRecord
from calib.campaign.stages._common import add_outcomes, points_from_rows, replicated_table, tidy
from calib.campaign.stages._tests import responses_on_tests, rsm_on_tests
from calib.doe import Factor, box_behnken, central_composite, design_table
from calib.errors import CampaignError
from calib.rsm import fit_response_surface, pooled_pure_error_sd, replicates_for_standard_error

__all__ = ["STAGE", "design", "inputs", "plan", "replicate_for_precision", "run"]

STAGE = "rsm"


def inputs(ctx: RunContext) -> list[Path]:
    return [ctx.layout.decision("ascent")]


def _factors(ctx: RunContext):
    ascent = read_json(ctx.layout.decision("ascent"))
    return [Factor(r["name"], r["low"], r["high"], label=ctx.study.factor(r["name"]).label)
            for r in ascent["rsm_factors"]]


def design(ctx: RunContext, replicates: int | None = None):
    """The factors (with the levels the design is coded in) and the run table.

    ``replicates`` copies of the design (default: ``[rsm] replicates``).
    """

    factors = _factors(ctx)
    opts = ctx.study.rsm
    if opts.design == "bbd":
        coded = box_behnken(len(factors), center_points=opts.center_points)
    else:
        coded = central_composite(len(factors), kind=opts.ccd_kind, alpha=opts.ccd_alpha,
                                  center_points=opts.center_points)
    copies = opts.replicates if replicates is None else replicates
    return factors, replicated_table(coded, copies, lambda c: design_table(c, factors, randomize=False))


def _points(ctx: RunContext, factors, table) -> list[RunPoint]:
    return points_from_rows(ctx.study, table[[f.name for f in factors]].to_dict("records"), ctx.study.rsm.design)


def plan(ctx: RunContext) -> list[RunPoint]:
    factors, table = design(ctx)
    return _points(ctx, factors, table)


def replicate_for_precision(ctx: RunContext, outcomes: list) -> tuple[Any, list, dict[str, Any]]:
    """Further whole copies of the design until a setting's mean has the standard error asked.

    ``outcomes`` are those of the first ``[rsm] replicates`` copies. Returns the run table of
    every copy run, the outcomes of all its rows and the ``replication`` record: the target,
    the sd and its degrees of freedom, the copies asked for and run, the standard error
    reached, whether the target was reached, and one entry per estimate (``estimates``). With
    several tests every copy runs on every rig, each test's pure error is estimated from its own
    runs, and the test that needs the most copies sets them (``test``; ``by_test`` has each
    test's sd, degrees of freedom and copies needed).
    """

    opts = ctx.study.rsm
    target, cap, copies = opts.se_target_deg, opts.max_replicates, opts.replicates
    factors, table = design(ctx, copies)
    coded_columns = [f"{f.name}_coded" for f in factors]
    estimates = []
    while True:
        by_test = _pure_errors(ctx, factors, table, outcomes, coded_columns)
        worst = max(by_test, key=lambda name: by_test[name]["replicates_needed"])
        sd, df, needed = (by_test[worst][k] for k in ("pure_error_sd", "pure_error_df", "replicates_needed"))
        estimate = {"replicates": copies, "runs": len(outcomes), "pure_error_sd": sd, "pure_error_df": df,
                    "replicates_needed": needed}
        if len(by_test) > 1:
            estimate.update(test=worst, by_test=by_test)
        estimates.append(estimate)
        if copies >= needed or copies >= cap:
            break
        copies += math.ceil((min(needed, cap) - copies) / 2)
        factors, table = design(ctx, copies)
        outcomes = outcomes + run_points(ctx, STAGE, _points(ctx, factors, table)[len(outcomes):])
    se = sd / math.sqrt(copies)
    record = {"se_target_deg": target, "max_replicates": cap, "pure_error_sd": sd, "pure_error_df": df,
              "replicates_needed": needed, "replicates": copies, "runs": len(outcomes), "se_deg": se,
              "reached": copies >= needed, "estimates": estimates}
    if len(by_test) > 1:
        record.update(test=worst, by_test=by_test)
    return table, outcomes, record


def _pure_errors(ctx: RunContext, factors, table, outcomes: list, coded_columns: list[str]) -> dict[str, dict]:
    """Per test (the main one first): its pure-error sd, degrees of freedom and the copies it needs.

    A further test's runs of ``table`` are made on its rig here (the fit reuses them).
    """
    study = ctx.study
    responses = {study.all_tests[0].name: [o.response for o in outcomes]}
    if study.tests:
        responses.update(responses_on_tests(ctx, STAGE, _points(ctx, factors, table)))
    coded = table[coded_columns].to_numpy()
    out = {}
    for name, values in responses.items():
        sd, df = pooled_pure_error_sd(values, coded)
        if sd is None:
            raise CampaignError("rsm: [rsm] se_target_deg needs replicated runs to estimate the pure error from")
        out[name] = {"pure_error_sd": sd, "pure_error_df": df,
                     "replicates_needed": replicates_for_standard_error(sd, study.rsm.se_target_deg)}
    return out


def _replication_reason(record: dict[str, Any], first: int) -> str:
    """One clause for the decision's reason: what the precision asked cost and whether it was reached."""
    ran = (f"the design ran {record['replicates']} times ({first} asked, {record['replicates'] - first} more for "
           "precision)"
           if record["replicates"] > first else f"the design ran {first} times, as asked")
    result = ("reached" if record["reached"] else
              f"not reached within max_replicates = {record['max_replicates']} ({record['replicates_needed']} needed)")
    of = f" on {record['test']}, the test that needs the most copies," if "test" in record else ""
    return (f"; standard error of a setting's mean asked ≤ {record['se_target_deg']:g}: pure-error sd "
            f"{record['pure_error_sd']:.3g} per run{of} ({record['pure_error_df']} df), {ran}, "
            f"standard error {record['se_deg']:.3g}: {result}")


def run(ctx: RunContext) -> dict[str, Any]:
    study, layout = ctx.study, ctx.layout
    hashes = input_hashes(layout, study, STAGE, inputs(ctx))
    factors, table = design(ctx)
    outcomes = run_points(ctx, STAGE, _points(ctx, factors, table))
    opts = study.rsm
    replication = None
    if opts.se_target_deg > 0:
        table, outcomes, replication = replicate_for_precision(ctx, outcomes)
    response = study.target.response
    plain = table  # the run table before the responses (a further test's runs are added to it)
    table = add_outcomes(table, outcomes, response)
    design_csv = write_frame(layout.stage_file(STAGE, "design.csv"), table)
    fit = fit_response_surface(table, factors, response, model=opts.model, reduce=opts.reduce,
                               source=layout.relative(design_csv))
    data = fit.to_dict()
    data["inputs"] = {"data": {"path": layout.relative(design_csv), "sha256": sha256_file(design_csv)}}
    path = layout.stage_file(STAGE, "fit.json")
    data = FitRecord.from_json(data, layout.relative(path)).to_json()
    fit_json = write_json(path, data)
    tests, test_files = {}, []
    if study.tests:  # the same design on every further test's rig, a surface per test
        tests, test_files = rsm_on_tests(ctx, STAGE, factors, plain, _points(ctx, factors, plain), data)
    rows = {r["source"]: r for r in data["anova"]}
    terms = [t for t in data["terms"] if rows.get(t, {}).get("p") is not None]
    significant = {t: rows[t]["p"] for t in terms if rows[t]["p"] < opts.alpha}
    model_p = rows.get("Model", {}).get("p")
    lack = rows.get("Lack of Fit", {}).get("p")
    reason = (f"{opts.model} model of {len(outcomes)} runs: p(model) = {_p(model_p)}, R² = {data['r2']:.4f}, "
              f"adjusted R² = {data['adj_r2']:.4f}, lack of fit p = {_p(lack)}; terms with p < {opts.alpha:g}: "
              + (", ".join(f"{t} ({p:.4g})" for t, p in significant.items()) or "none"))
    extra = {}
    if replication is not None:
        reason += _replication_reason(replication, opts.replicates)
        extra["replication"] = replication
    return write_decision(
        layout, STAGE,
        decision=f"fit the {opts.model} response surface ({opts.design}, {len(outcomes)} runs)",
        reason=reason,
        inputs=hashes,
        outputs=[design_csv, fit_json, *test_files],
        factors=[{"name": f.name, "low": f.low, "centre": tidy(f.centre), "high": f.high} for f in factors],
        model_p=model_p,
        r2=data["r2"],
        adj_r2=data["adj_r2"],
        lack_of_fit_p=lack,
        significant_terms=significant,
        warnings=data.get("warnings", []),
        **extra,
        **tests,
    )


def _p(p: float | None) -> str:
    return "n/a" if p is None else ("< 0.0001" if p < 1e-4 else f"{p:.4f}")
