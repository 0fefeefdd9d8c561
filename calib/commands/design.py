"""``calib design``: write an experimental design as a run table (CSV).

::

    calib design pb        --factors FACTORS.csv -o DESIGN.csv
                           [--runs 12|20|24] [--center 0] [--dummies N|all]
    calib design ascent    --factors FACTORS.csv -o PATH.csv --effects SCREEN.json
                           (--direction ascent|descent | --gap G) [--base-step 0.5]
                           [--runs 5] [--start centre|edge] [--step-rule proportional|equal]
    calib design bbd       --factors FACTORS.csv -o DESIGN.csv [--center 5]
    calib design ccd       --factors FACTORS.csv -o DESIGN.csv [--center 6]
                           [--kind circumscribed|inscribed|face-centred] [--alpha rotatable|...|2.0]
    calib design factorial --factors FACTORS.csv -o DESIGN.csv [--center 0]
                           [--generators "a b c abc" | --resolution 4]

The run order is randomised with ``--seed`` (``--no-randomize`` keeps the standard order);
the table has actual and coded columns (see :mod:`calib.doe.table`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

__all__ = ["register", "run"]

_KINDS = ("pb", "ascent", "bbd", "ccd", "factorial")


def register(subparsers) -> None:
    """Add the ``design`` sub-command."""
    parser = subparsers.add_parser(
        "design",
        help="write a screening, steepest-ascent or response-surface design as CSV",
        description="Write an experimental design (coded and actual columns) as a CSV run table.",
    )
    parser.add_argument("kind", choices=_KINDS, help="design type")
    parser.add_argument(
        "--factors",
        required=True,
        type=Path,
        metavar="FACTORS.csv",
        help="factor table with columns name,low,high[,unit,label]",
    )
    parser.add_argument(
        "-o", "--output", required=True, type=Path, metavar="DESIGN.csv", help="CSV file to write"
    )
    parser.add_argument(
        "--center",
        type=int,
        default=None,
        metavar="N",
        help="centre runs (default: pb 0, bbd 5, ccd 6, factorial 0)",
    )
    parser.add_argument("--seed", type=int, default=None, help="seed of the randomised run order")
    parser.add_argument("--no-randomize", action="store_true", help="keep the standard run order")
    pb = parser.add_argument_group("pb")
    pb.add_argument(
        "--runs",
        type=int,
        default=None,
        help="pb: 12, 20 or 24 runs (default 12); ascent: points on the path (default 5)",
    )
    pb.add_argument(
        "--dummies",
        default="0",
        metavar="N|all",
        help="pb: dummy columns to add (all = every unused column)",
    )
    ccd = parser.add_argument_group("ccd")
    ccd.add_argument(
        "--kind",
        dest="ccd_kind",
        default="circumscribed",
        choices=("circumscribed", "inscribed", "face-centred"),
        help="ccd: placement",
    )
    ccd.add_argument(
        "--alpha",
        default="rotatable",
        help="ccd: rotatable, orthogonal, spherical, practical or a number",
    )
    ccd.add_argument(
        "--half-fraction", action="store_true", help="ccd: half-fraction cube (5+ factors)"
    )
    fact = parser.add_argument_group("factorial")
    fact.add_argument(
        "--generators", default=None, help='factorial: pyDOE3 generators, e.g. "a b c abc"'
    )
    fact.add_argument("--resolution", type=int, default=None, help="factorial: fraction resolution")
    ascent = parser.add_argument_group("ascent")
    ascent.add_argument(
        "--effects",
        type=Path,
        default=None,
        metavar="FILE",
        help="ascent: screening FIT.json from 'calib fit', or CSV name,effect",
    )
    ascent.add_argument(
        "--direction",
        choices=("ascent", "descent"),
        default=None,
        help="ascent: raise or lower the response",
    )
    ascent.add_argument(
        "--gap",
        type=float,
        default=None,
        help="ascent: target minus the response at the start (its sign sets the direction)",
    )
    ascent.add_argument(
        "--base-step",
        type=float,
        default=0.5,
        help="ascent: coded step per run of the largest effect (default 0.5)",
    )
    ascent.add_argument(
        "--start",
        choices=("centre", "edge"),
        default="centre",
        help="ascent: start at the centre or at the edge each factor leaves from",
    )
    ascent.add_argument(
        "--step-rule",
        choices=("proportional", "equal"),
        default="proportional",
        help="ascent: steps proportional to the effects, or equal coded steps",
    )
    parser.set_defaults(func=run)


def _read_effects(path: Path) -> dict[str, float]:
    from calib.errors import InputError

    if not path.is_file():
        raise InputError(f"{path}: effects file not found")
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}: not valid JSON ({exc})") from None
        if isinstance(data.get("effects"), list):
            return {e["term"]: float(e["effect"]) for e in data["effects"]}
        if isinstance(data.get("coefficients_coded"), dict):
            return {
                t: 2.0 * float(v) for t, v in data["coefficients_coded"].items() if t != "Intercept"
            }
        raise InputError(f"{path}: has neither 'effects' nor 'coefficients_coded'")
    import pandas as pd

    frame = pd.read_csv(path)
    if not {"name", "effect"} <= set(frame.columns):
        raise InputError(f"{path}: needs columns name,effect (found {','.join(frame.columns)})")
    try:
        return {str(n): float(e) for n, e in zip(frame["name"], frame["effect"], strict=True)}
    except ValueError as exc:
        raise InputError(f"{path}: column 'effect' is not numeric ({exc})") from None


def _coded_design(args, factors):
    from calib import doe
    from calib.errors import DesignError

    k = len(factors)
    if args.kind != "pb" and args.dummies != "0":
        raise DesignError(f"--dummies {args.dummies}: dummy columns belong to Plackett-Burman designs (pb), "
                          f"not {args.kind}; leave --dummies out")
    if args.kind == "pb":
        n_runs = args.runs or 12
        spare = doe.plackett_burman_dummies(k, n_runs)
        if args.dummies == "all":
            dummies = spare
        else:
            try:
                dummies = int(args.dummies)
            except ValueError:
                raise DesignError(
                    f"--dummies must be a number or 'all', not {args.dummies!r}"
                ) from None
            if dummies < 0:
                raise DesignError(f"--dummies {dummies}: must be 0 or more (or 'all')")
        if dummies > spare:
            raise DesignError(
                f"a {n_runs}-run design with {k} factors has room for {spare} dummies, not {dummies}"
            )
        return doe.plackett_burman(k + dummies, n_runs, args.center or 0), dummies, None
    if args.kind == "bbd":
        return doe.box_behnken(k, 5 if args.center is None else args.center), 0, None
    if args.kind == "ccd":
        try:
            alpha = float(args.alpha)
        except ValueError:
            alpha = args.alpha
        coded = doe.central_composite(
            k, args.ccd_kind, alpha, 6 if args.center is None else args.center, args.half_fraction
        )
        return coded, 0, None
    if args.kind == "factorial":
        return doe.factorial(k, args.generators, args.resolution, args.center or 0), 0, None
    if args.effects is None:
        raise DesignError(
            "an ascent design needs --effects (a screening FIT.json or name,effect CSV)"
        )
    coded = doe.steepest_ascent(
        factors,
        _read_effects(args.effects),
        direction=args.direction,
        gap=args.gap,
        base_step=args.base_step,
        n_runs=args.runs or 5,
        start=args.start,
        step_rule=args.step_rule,
    )
    return coded, 0, "path"


def run(args: argparse.Namespace) -> int:
    """Build the design, write the CSV, print the table."""
    from calib import doe

    factors = doe.read_factors(args.factors)
    coded, dummies, point_type = _coded_design(args, factors)
    randomize = not args.no_randomize and args.kind != "ascent"
    table = doe.design_table(
        coded, factors, randomize=randomize, rng=args.seed, dummies=dummies, point_type=point_type
    )
    doe.write_design_csv(args.output, table)
    print(table.to_string(index=False))
    for factor in factors:
        if factor.low >= 0 and (table[factor.name] < 0).any():
            first = int(table.loc[table[factor.name] < 0, "run"].iloc[0])
            print(
                f"warning: {factor.name} becomes negative from run {first}, although its "
                "levels are not; shorten the path or the step"
            )
    order = (
        "standard order"
        if not randomize
        else (
            f"random order, seed {args.seed}"
            if args.seed is not None
            else "random order, no seed given"
        )
    )
    print(f"\nwrote {args.output} ({len(table)} runs, {args.kind}, {order})")
    return 0
