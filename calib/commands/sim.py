"""``calib sim RIG``: run one rig in YADE and print its figures."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from calib.errors import ParamError, SimulationError
from calib.output_paths import check_output

__all__ = ["register", "run"]

#: What a run folder may hold before its params.json is written (lock, log, temporary files).
_RUN_SCRATCH = frozenset({"run.lock", "log.txt", "params.json.tmp", "result.json.tmp"})
_RUN_RECORDS = ("params.json", "result.json")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim",
        help="run one test rig in YADE and print its figures",
        description=(
            "Run one rig (cylinder_lift, drop, slide, roll, funnel, drum, bending) as 'yade -n -x' and print "
            "the measured figures: the angle of repose for angle rigs (for the drum the dynamic angle, with "
            "its sd over time and the Froude number; a funnel that clogs holding back more than 2 % of its "
            "mass gives none), restitution / sliding "
            "onset / rolling deceleration for the micro-rigs, bending stiffness against beam theory and "
            "broken bonds for bending. A run whose valid result already exists in --out is reused. "
            "With --seeds the same parameters run once per seed (in parallel) and every figure is "
            "summarised: mean, sd, standard error and 95% confidence half-width; one simulated pile is "
            "one draw (rice straw scatters 5-7 degrees between seeds)."
        ),
    )
    p.add_argument("rig", help="rig name")
    p.add_argument("--material", type=Path, help="material file (data/materials/*.toml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="set one rig parameter (SI units; repeatable)")
    p.add_argument("--fidelity", default="default", choices=["quick", "default", "fine"],
                   help="fidelity preset (particle count, stiffness scaling)")
    seeds = p.add_mutually_exclusive_group()
    seeds.add_argument("--seed", type=int, help="random seed")
    seeds.add_argument("--seeds", metavar="LIST", help="run once per seed and summarise, e.g. 1-5 or 1,2,7")
    p.add_argument("--workers", type=int, help="with --seeds: runs in parallel (default one per core)")
    p.add_argument("--out", help="run directory: new, empty or this run's own (default runs/<rig>/<run id>; "
                   "with --seeds, OUT/seed-N)")
    p.add_argument("--timeout", type=float, default=3600.0, help="wall-time limit in seconds (default 3600)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--list-params", action="store_true", help="print the rig's parameters with defaults and exit")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from calib.sim import resolve_params, simulate
    from calib.sim.materials import load_material
    from calib.sim.params import parse_assignment
    from calib.sim.schema import rig_specs

    if args.list_params:
        for name, spec in sorted(rig_specs(args.rig).items()):
            print(f"{name:28s} {json.dumps(spec.default):>14s}  {spec.doc}")
        return 0
    material = load_material(args.material) if args.material else None
    overrides = dict(parse_assignment(a) for a in args.overrides)
    if args.seeds is not None:
        return _run_seeds(args, material, overrides)
    if args.workers is not None:
        raise ParamError("--workers: only with --seeds (one run uses one core)")
    out = None
    if args.out is not None:
        out = _out_folder(args)
        params = resolve_params(args.rig, material=material, fidelity=args.fidelity, overrides=overrides,
                                seed=args.seed)
        _check_run_folder(out, args.rig, params)
    outcome = simulate(args.rig, material=material, fidelity=args.fidelity, overrides=overrides, seed=args.seed,
                       run_dir=out, timeout_s=args.timeout)
    if args.json:
        json.dump(outcome, sys.stdout, sort_keys=True)
        sys.stdout.write("\n")
    else:
        for key in sorted(outcome):
            print(f"{key:36s} {outcome[key]}")
    return 0


def _out_folder(args: argparse.Namespace) -> Path:
    """``--out`` as a folder path; refuses an empty path, a file, an input's folder, campaign data."""
    material = [args.material] if args.material else []
    out = check_output(args.out, inputs=material, option="--out", folder=True, error=ParamError)
    if out.exists() and not out.is_dir():
        raise ParamError(f"--out {out}: is a file; give a run folder")
    return out


def _check_run_folder(folder: Path, rig: str, params: dict, option: str = "--out") -> None:
    """Refuse ``folder`` unless it is new, empty or a folder of this very run (same rig and params).

    A folder holding another run's ``params.json`` or ``result.json`` would be overwritten, and
    a non-empty folder that is not a run folder would get run files among its own.
    """
    if not folder.exists():
        return
    if not folder.is_dir():
        raise ParamError(f"{option} {folder}: is a file; give a run folder")
    wanted = json.loads(json.dumps(params))
    records = [name for name in _RUN_RECORDS if (folder / name).exists()]
    for name in records:
        try:
            data = json.loads((folder / name).read_text())
        except (OSError, UnicodeDecodeError, ValueError):
            raise ParamError(f"{option} {folder}: holds an unreadable {name} (another run's?); "
                             "choose another --out or remove the folder") from None
        if name == "result.json" and isinstance(data, dict) and data.get("rig") not in (None, rig):
            raise ParamError(f"{option} {folder}: holds a run of rig {data.get('rig')!r}, not {rig!r}; "
                             "choose another --out or remove the folder")
        found = data.get("params") if name == "result.json" and isinstance(data, dict) else data
        if found != wanted:
            raise ParamError(f"{option} {folder}: holds another run ({name} {_difference(found, wanted)}); "
                             "choose another --out or remove the folder")
    if not records:
        others = sorted(p.name for p in folder.iterdir() if p.name not in _RUN_SCRATCH)
        if others:
            raise ParamError(f"{option} {folder}: not empty and not a run folder (holds {others[0]}); "
                             "give a new or empty folder")


def _difference(found, wanted: dict) -> str:
    """How a run folder's recorded params differ from the wanted ones, in a few words."""
    if not isinstance(found, dict):
        return "is not a parameter table"
    missing = object()
    differ = sorted(k for k in set(wanted) | set(found) if found.get(k, missing) != wanted.get(k, missing))
    return "has other values of " + ", ".join(differ[:4]) + (", ..." if len(differ) > 4 else "")


def _run_seeds(args: argparse.Namespace, material, overrides: dict) -> int:
    from calib.runs.replicates import simulate_seeds
    from calib.sim import resolve_params
    from calib.sim.replicates import headline_figure, parse_seeds

    seeds = parse_seeds(args.seeds)
    out = None
    if args.out is not None:
        out = _out_folder(args)
        records = [name for name in _RUN_RECORDS if (out / name).exists()]
        if records:
            raise ParamError(f"--out {out}: is a run folder (holds {records[0]}); with --seeds it holds "
                             "seed-N folders, give another")
        for seed in seeds:
            params = resolve_params(args.rig, material=material, fidelity=args.fidelity, overrides=overrides, seed=seed)
            _check_run_folder(out / f"seed-{seed}", args.rig, params)
    report = simulate_seeds(args.rig, seeds, material=material, fidelity=args.fidelity, overrides=overrides,
                            out_dir=out, timeout_s=args.timeout, workers=args.workers)
    if args.json:
        json.dump(report, sys.stdout, sort_keys=True)
        sys.stdout.write("\n")
    else:
        _print_seeds(report, headline_figure(report["runs"][0]) if report["runs"] else None)
    if report["failures"]:
        first = report["failures"][0]
        raise SimulationError(
            f"{len(report['failures'])} of {len(seeds)} seeds failed (first: seed {first['seed']}: {first['error']}); "
            "the finished runs are kept and reused when you run the same command again"
        )
    return 0


def _print_seeds(report: dict, headline: str | None) -> None:
    runs = report["runs"]
    print(f"{report['rig']} ({report['fidelity']}), {len(report['seeds'])} seeds, {report['workers']} parallel")
    name = headline or "figure"
    print(f"{'seed':>6s} {name:>22s} {'wall_s':>8s} {'steps':>9s}  {'stop':10s} run")
    for r in runs:
        value = r.get(headline) if headline else None
        shown = f"{value:.4g}" if isinstance(value, (int, float)) else "-"
        print(f"{r['seed']:>6d} {shown:>22s} {r['wall_s']:>8.1f} {r['steps']:>9d}  "
              f"{r['stop_reason']:10s} {r['run_dir']}")
        for w in r.get("warnings") or []:
            print(f"{'':>6s} warning: {w}")
    for f in report["failures"]:
        print(f"{f['seed']:>6d} failed: {f['error']}")
    if not report["summary"]:
        return
    print()
    print(f"{'figure':36s} {'n':>3s} {'mean':>11s} {'sd':>11s} {'se':>11s} {'95% CI +-':>11s} "
          f"{'min':>11s} {'max':>11s}")
    for key, s in report["summary"].items():
        cells = [s[k] for k in ("mean", "sd", "se", "ci95_half_width", "min", "max")]
        text = " ".join(f"{c:>11.5g}" if c is not None else f"{'-':>11s}" for c in cells)
        print(f"{key:36s} {s['n']:>3d} {text}")
