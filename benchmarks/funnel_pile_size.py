"""How many particles the funnel needs for a pile, and what a pile costs.

    .venv/bin/python benchmarks/funnel_pile_size.py [--counts 150,600,1500,4000] [--seeds 1]
        [--fidelity quick] [--set KEY=VALUE ...] [--out runs/bench-funnel-size] [--timeout-s 7200]

Runs the funnel with the Leymus seed-straw mixture (``data/materials/leymus_seed_straw.toml``,
leymus2025) at each particle count, one YADE process at a time, and prints per run: particles,
spheres, the sample's mass (leymus2025 pours 10 g), steps, simulated time, wall and CPU
seconds, the pile's height and both flanks' angle and R² from the radial profile, and whether
it is a pile: both flanks fitted with R² >= 0.9 (the goal of the funnel's speed issue). A count
whose runs are all piles gives the smallest sample the rig measures at that fidelity; its CPU
seconds are what one calibration run costs (the funnel presets fill 1 000). With several seeds
the summary gives the angle's mean and sd over them. Runs already in ``--out`` with the same params are
reused (delete the folder to time them again).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from _cpu import children_cpu_s

from calib.sim import simulate
from calib.sim.materials import load_material
from calib.sim.params import parse_assignment
from calib.sim.replicates import parse_seeds

ROOT = Path(__file__).resolve().parents[1]
MATERIAL = ROOT / "data/materials/leymus_seed_straw.toml"
PILE_MIN_R2 = 0.9  # both flanks, the issue's criterion for "a pile, not a layer"
PAPER_SAMPLE_G = 10.0  # leymus2025: the SC-104B tester's sample


def is_pile(out: dict) -> bool:
    """Both flanks of the radial profile fitted with R² >= :data:`PILE_MIN_R2`."""
    r2 = (out.get("left_r2"), out.get("right_r2"))
    return all(v is not None and v >= PILE_MIN_R2 for v in r2)


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def row(count: int, seed: int, out: dict, metrics: dict, cpu_s: float) -> str:
    mass_g = 1e3 * metrics["total_mass_kg"]
    height_mm = None if out.get("pile_height_m") is None else 1e3 * out["pile_height_m"]
    return (f"{count:6d} {seed:4d} {out['spheres']:7d} {mass_g:7.2f} {out['steps']:7d} {out['sim_time_s']:6.2f} "
            f"{out['wall_s']:7.1f} {cpu_s:7.1f} {_fmt(height_mm, '6.1f')} "
            f"{_fmt(out.get('repose_angle_deg'), '6.2f')} {_fmt(out.get('left_r2'), '5.2f')} "
            f"{_fmt(out.get('right_r2'), '5.2f')}  {'yes' if is_pile(out) else 'no':4s} {out['stop_reason']}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--counts", default="150,600,1500,4000", help="comma-separated particle counts")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--fidelity", default="quick")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="a funnel param for every run (repeatable)")
    ap.add_argument("--out", default=str(ROOT / "runs/bench-funnel-size"))
    ap.add_argument("--timeout-s", type=float, default=7200.0)
    args = ap.parse_args(argv)
    try:
        counts = [int(c) for c in args.counts.split(",")]
        overrides = dict(parse_assignment(a) for a in args.overrides)
    except ValueError as exc:
        print(f"Error: {exc}", file=sys.stderr)
        return 2
    material = load_material(MATERIAL)
    print(f"funnel, {MATERIAL.relative_to(ROOT)}, fidelity {args.fidelity}, overrides {overrides or 'none'}; "
          f"leymus2025's sample {PAPER_SAMPLE_G:g} g; pile = both flanks R² >= {PILE_MIN_R2}")
    print(f"{'count':>6s} {'seed':>4s} {'spheres':>7s} {'mass_g':>7s} {'steps':>7s} {'sim_s':>6s} {'wall_s':>7s} "
          f"{'cpu_s':>7s} {'h_mm':>6s} {'angle':>6s} {'R2 l':>5s} {'R2 r':>5s}  pile stop")
    summary = []
    for count in counts:
        piles, angles = [], []
        for seed in parse_seeds(args.seeds):
            folder = Path(args.out) / args.fidelity / str(count) / str(seed)
            cpu0 = children_cpu_s()
            out = simulate("funnel", material=material, fidelity=args.fidelity,
                           overrides={**overrides, "particle_count": count}, seed=seed, run_dir=folder,
                           timeout_s=args.timeout_s)
            cpu = children_cpu_s() - cpu0 if not out["reused"] else float("nan")
            metrics = json.loads((folder / "result.json").read_text())["metrics"]
            print(row(count, seed, out, metrics, cpu), flush=True)
            piles.append(is_pile(out))
            if out.get("repose_angle_deg") is not None:
                angles.append(float(out["repose_angle_deg"]))
        spread = (f", angle {np.mean(angles):.2f} deg, sd {np.std(angles, ddof=1):.2f} over {len(angles)} seeds"
                  if len(angles) > 1 else "")
        summary.append(f"{count:6d} particles: {sum(piles)}/{len(piles)} piles{spread}")
    print("\n".join(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
