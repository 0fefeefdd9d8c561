"""``calib fit``: fit a response surface to run data and print its ANOVA.

::

    calib fit DATA.csv --factors FACTORS.csv --response COLUMN
              [--model linear|2fi|quadratic] [--reduce] [--alpha-out 0.1]
              [--json OUT.json] [--plots DIR] [--dummies NAME,NAME]

DATA.csv has a column per factor in actual units and the response column; FACTORS.csv has
``name,low,high`` (optionally ``unit,label``), low and high being the coded -1 and +1. With
``--model linear`` on a two-level design the screening table (effects, % contribution, rank)
is printed too. OUT.json is FIT.json (:mod:`calib.rsm.results`), plus the paths and SHA-256
of the two input files under ``inputs``, written atomically; a ``--json`` or ``--plots`` path
that is an input, a folder (``--json``) or a campaign's file is refused before the fit.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from calib.errors import InputError
from calib.output_paths import check_output, write_atomic

__all__ = ["register", "run"]


def register(subparsers) -> None:
    """Add the ``fit`` sub-command."""
    parser = subparsers.add_parser(
        "fit",
        help="fit a linear, 2FI or quadratic response surface and print its ANOVA",
        description="Fit a response surface in coded units and print the Design-Expert ANOVA.",
    )
    parser.add_argument(
        "data", type=Path, metavar="DATA.csv", help="runs: factor columns and the response"
    )
    parser.add_argument(
        "--factors",
        required=True,
        type=Path,
        metavar="FACTORS.csv",
        help="factor table with columns name,low,high[,unit,label]",
    )
    parser.add_argument(
        "--response", required=True, metavar="COLUMN", help="response column of DATA.csv"
    )
    parser.add_argument(
        "--model",
        choices=("linear", "2fi", "quadratic"),
        default="quadratic",
        help="model order (default quadratic)",
    )
    parser.add_argument(
        "--reduce",
        action="store_true",
        help="backward elimination of terms with p > alpha out, keeping hierarchy",
    )
    parser.add_argument(
        "--alpha-out", type=float, default=0.1, help="p-value to leave the model (0.1)"
    )
    parser.add_argument(
        "--json", type=Path, default=None, metavar="OUT.json", help="write FIT.json here"
    )
    parser.add_argument(
        "--plots",
        type=Path,
        default=None,
        metavar="DIR",
        help="save diagnostics, surface and contour (and Pareto) plots in DIR",
    )
    parser.add_argument(
        "--dummies",
        default="",
        metavar="NAMES",
        help="comma-separated dummy columns of DATA.csv (screening, pooled into the residual)",
    )
    parser.set_defaults(func=run)


def _digest(path: Path) -> dict:
    from calib.sim.engine import file_sha256

    return {"path": str(path), "sha256": file_sha256(path)}


def _is_two_level(fit) -> bool:
    import numpy as np

    coded = fit.coded
    centre = np.all(np.abs(coded) < 1e-6, axis=1)
    return bool(np.all(np.abs(np.abs(coded[~centre]) - 1) < 1e-6))


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuse a ``--json`` or ``--plots`` path that is an input or a campaign's file."""
    inputs = (args.data, args.factors)
    if args.json is not None:
        check_output(args.json, inputs=inputs, option="--json")
    if args.plots is not None:
        check_output(args.plots, inputs=inputs, option="--plots", folder=True)
        if args.plots.exists() and not args.plots.is_dir():
            raise InputError(f"--plots {args.plots}: is a file; give a folder for the plots")


def _check_response(args: argparse.Namespace, factors) -> None:
    """Refuse ``--response`` naming a factor (a factor fitted on itself is a perfect, empty fit)."""
    names = [f.name for f in factors]
    if args.response in names:
        raise InputError(f"--response {args.response}: is a factor of {args.factors}, not a response; give the "
                         f"response column of {args.data} (factors: {', '.join(names)})")


def run(args: argparse.Namespace) -> int:
    """Fit, print the analysis, write FIT.json and plots if asked."""
    from calib.doe import read_factors
    from calib.rsm import analyze_screening, fit_response_surface, read_design_data

    _check_outputs(args)
    factors = read_factors(args.factors)
    _check_response(args, factors)
    frame = read_design_data(args.data)
    dummies = [d.strip() for d in args.dummies.split(",") if d.strip()]
    source = str(args.data)
    fit = fit_response_surface(
        frame,
        factors,
        args.response,
        args.model,
        args.reduce,
        alpha_out=args.alpha_out,
        source=source,
    )
    result = fit
    if args.model == "linear" and not args.reduce and _is_two_level(fit):
        result = analyze_screening(frame, factors, args.response, dummies=dummies, source=source)
    elif dummies:
        raise InputError(f"--dummies {args.dummies}: dummy columns are pooled only by a screening analysis "
                         "(a linear model, not reduced, on a two-level design); leave --dummies out")
    print(result.summary())
    if args.json is not None:
        data = result.to_dict()
        data["inputs"] = {"data": _digest(args.data), "factors": _digest(args.factors)}
        write_atomic(args.json, json.dumps(data, indent=2, allow_nan=False) + "\n")
        print(f"\nwrote {args.json}")
    if args.plots is not None:
        paths = [fit.plot_diagnostics(args.plots / "diagnostics.png")]
        if len(factors) >= 2:
            paths += fit.plot_surfaces(args.plots)
        if result is not fit:
            paths.append(result.plot_pareto(args.plots / "pareto.png"))
        print(f"wrote {len(paths)} plots in {args.plots}")
    return 0
