"""How much of the cylinder-lift angle's scatter is the fill, and how much the collapse.

    .venv/bin/python benchmarks/same_fill_scatter.py [--seeds 1,3] [--speeds 0.0500,0.0501,0.0502,0.0499,0.0498]
        [--fidelity quick] [--material data/materials/rice_straw.toml] [--set KEY=VALUE] [--workers 2]

A seed fixes the fill (the particles' sizes, places and orientations, and the fill's settling,
which ends before the lift starts). Keeping the seed and changing the lift speed by a tenth of
a per cent changes nothing but the collapse. The script prints, per seed, the angle at each
speed and its spread; compare it with the spread over seeds (``calib sim --seeds``). If the
same fill scatters as much as different fills do, the scatter is the pile's collapse and no
fill procedure, estimator or finer numerics will remove it; only more piles (replicates) will.
Each invocation runs afresh in a timestamped folder under --out.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from calib.sim import simulate
from calib.sim.materials import load_material
from calib.sim.params import parse_assignment
from calib.sim.replicates import parse_seeds

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1,3")
    ap.add_argument("--speeds", default="0.0500,0.0501,0.0502,0.0499,0.0498", help="lift speeds, m/s")
    ap.add_argument("--fidelity", default="quick")
    ap.add_argument("--material", default=str(ROOT / "data/materials/rice_straw.toml"))
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "runs/same_fill"))
    args = ap.parse_args(argv)
    material = load_material(args.material)
    seeds = parse_seeds(args.seeds)
    speeds = [float(v) for v in args.speeds.split(",")]
    fixed = dict(parse_assignment(a) for a in args.overrides)
    folder = Path(args.out) / time.strftime("%Y%m%d-%H%M%S")

    def one(seed: int, speed: float) -> dict:
        return simulate("cylinder_lift", material=material, fidelity=args.fidelity,
                        overrides={**fixed, "lift_speed_m_s": speed}, seed=seed,
                        run_dir=folder / f"seed-{seed}" / f"{speed:.5f}")

    jobs = [(s, v) for s in seeds for v in speeds]
    with ThreadPoolExecutor(args.workers) as pool:
        outs = list(pool.map(lambda job: one(*job), jobs))
    print(f"cylinder_lift ({args.fidelity}), {Path(args.material).name}, lift speeds {args.speeds} m/s")
    print(f"{'seed':>5s} {'lift_speed_m_s':>15s} {'angle_deg':>10s} {'steps':>7s} {'wall_s':>7s}")
    by_seed: dict[int, list[float]] = {}
    for (seed, speed), out in zip(jobs, outs, strict=True):
        by_seed.setdefault(seed, []).append(out["repose_angle_deg"])
        print(f"{seed:>5d} {speed:>15.5f} {out['repose_angle_deg']:>10.2f} {out['steps']:>7d} {out['wall_s']:>7.1f}")
    for seed, angles in by_seed.items():
        sd = statistics.stdev(angles) if len(angles) > 1 else float("nan")
        print(f"seed {seed}: same fill, {len(angles)} lift speeds: angle {min(angles):.2f}-{max(angles):.2f} deg, "
              f"mean {statistics.mean(angles):.2f}, sd {sd:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
