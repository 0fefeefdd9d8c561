"""Response surface: a Box-Behnken (or central composite) design on the ascent's levels, and its fit.

The levels come from the ascent's decision (the best step as centre, its neighbours as -1
and +1) or, with the ascent skipped, from the screening ranges. The quadratic model (or the
``[rsm] model``) is fitted with :func:`calib.rsm.fit_response_surface`; ``fit.json`` is its
``to_dict()``, the ``calib fit`` contract, with the design file's hash under ``inputs``.
With ``[rsm] replicates = K`` every design row runs K times (K seeds, K piles) and the fit
takes every run: the replicates give the ANOVA its pure error and average the pile's scatter.
"""

from __future__ import annotations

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
from calib.campaign.stages._common import add_outcomes, points_from_rows, replicated_table, tidy

__all__ = ["STAGE", "design", "inputs", "plan", "run"]

STAGE = "rsm"


def inputs(ctx: RunContext) -> list[Path]:
    return [ctx.layout.decision("ascent")]


def _factors(ctx: RunContext):
    from calib.doe import Factor

    ascent = read_json(ctx.layout.decision("ascent"))
    return [Factor(r["name"], r["low"], r["high"], label=ctx.study.factor(r["name"]).label) for r in ascent["rsm_factors"]]


def design(ctx: RunContext):
    """The factors (with the levels the design is coded in) and the run table."""
    from calib.doe import box_behnken, central_composite, design_table

    factors = _factors(ctx)
    opts = ctx.study.rsm
    if opts.design == "bbd":
        coded = box_behnken(len(factors), center_points=opts.center_points)
    else:
        coded = central_composite(len(factors), kind=opts.ccd_kind, alpha=opts.ccd_alpha, center_points=opts.center_points)
    return factors, replicated_table(coded, opts.replicates, lambda c: design_table(c, factors, randomize=False))


def plan(ctx: RunContext) -> list[RunPoint]:
    factors, table = design(ctx)
    return points_from_rows(ctx.study, table[[f.name for f in factors]].to_dict("records"), ctx.study.rsm.design)


def run(ctx: RunContext) -> dict[str, Any]:
    from calib.rsm import fit_response_surface

    study, layout = ctx.study, ctx.layout
    hashes = input_hashes(layout, study, STAGE, inputs(ctx))
    factors, table = design(ctx)
    outcomes = run_points(ctx, STAGE, plan(ctx))
    response = study.target.response
    table = add_outcomes(table, outcomes, response)
    design_csv = write_frame(layout.stage_file(STAGE, "design.csv"), table)
    opts = study.rsm
    fit = fit_response_surface(table, factors, response, model=opts.model, reduce=opts.reduce,
                               source=layout.relative(design_csv))
    data = fit.to_dict()
    data["inputs"] = {"data": {"path": layout.relative(design_csv), "sha256": sha256_file(design_csv)}}
    fit_json = write_json(layout.stage_file(STAGE, "fit.json"), data)
    rows = {r["source"]: r for r in data["anova"]}
    terms = [t for t in data["terms"] if rows.get(t, {}).get("p") is not None]
    significant = {t: rows[t]["p"] for t in terms if rows[t]["p"] < opts.alpha}
    model_p = rows.get("Model", {}).get("p")
    lack = rows.get("Lack of Fit", {}).get("p")
    reason = (f"{opts.model} model of {len(outcomes)} runs: p(model) = {_p(model_p)}, R² = {data['r2']:.4f}, "
              f"adjusted R² = {data['adj_r2']:.4f}, lack of fit p = {_p(lack)}; terms with p < {opts.alpha:g}: "
              + (", ".join(f"{t} ({p:.4g})" for t, p in significant.items()) or "none"))
    return write_decision(
        layout, STAGE,
        decision=f"fit the {opts.model} response surface ({opts.design}, {len(outcomes)} runs)",
        reason=reason,
        inputs=hashes,
        outputs=[design_csv, fit_json],
        factors=[{"name": f.name, "low": f.low, "centre": tidy(f.centre), "high": f.high} for f in factors],
        model_p=model_p,
        r2=data["r2"],
        adj_r2=data["adj_r2"],
        lack_of_fit_p=lack,
        significant_terms=significant,
        warnings=data.get("warnings", []),
    )


def _p(p: float | None) -> str:
    return "n/a" if p is None else ("< 0.0001" if p < 1e-4 else f"{p:.4f}")
