"""How often ``calib discrepancy`` names the right effect, over noise draws of the analytic stand-in.

    .venv/bin/python benchmarks/discrepancy_power.py [--seeds 1-24] [--cases all]

For each stand-in case (a truth with one effect hidden, or none, or one outside the library) it
writes the case with each seed's measurement noise (``calib.discrepancy.standin.write_case``:
five lifts and six drums over moisture and drum speed, 3 replicates, one lift held out), runs
the whole workflow (``calib.discrepancy.workflow.diagnose`` on ``StandinModel``) and counts the
verdicts: the hidden effect named (right), another effect named (wrong), nothing named. For the
control and the out-of-library case the right answer is nothing named: "no effect is missing"
for the control, "no candidate explains it" when the base is rejected and no candidate is
confirmed. It prints one row per case and the seeds of every wrong or missed answer. No YADE
run: a diagnosis takes about half a second.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from calib.discrepancy.case import load_case
from calib.discrepancy.standin import REFERENCE_DENSITY_KG_M3, StandinModel, write_case
from calib.discrepancy.workflow import diagnose
from calib.sim.replicates import parse_seeds

BASE_TRUTH = {"static_friction": 0.45, "restitution": 0.4}
#: case: (truth, the effect a right verdict names; None: nothing is to be named)
CASES = {
    "control": (BASE_TRUTH, None),
    "cohesion": ({**BASE_TRUTH, "surface_energy_per_moisture_j_m2_pct": 0.0008}, "liquid_bridge_cohesion"),
    "elongation": ({**BASE_TRUTH, "aspect_ratio": 3.0}, "particle_elongation"),
    "polydispersity": ({**BASE_TRUTH, "size_spread": 0.4}, "size_polydispersity"),
    "wall_friction": ({**BASE_TRUTH, "wall_friction_ratio": 0.33}, "wall_friction"),
    "rolling_resistance": ({**BASE_TRUTH, "rolling_friction": 0.1}, "rolling_resistance"),
    "denser (out of library)": ({**BASE_TRUTH, "density_kg_m3": 2 * REFERENCE_DENSITY_KG_M3}, None),
}


def verdict_kind(diagnosis) -> str:
    """The verdict's first words: what it concluded."""
    verdict = diagnosis.to_dict()["verdict"]
    for start, kind in (("No effect is missing", "nothing missing"), ("No candidate explains it", "none explains it"),
                        ("No effect named", "nothing named")):
        if verdict.startswith(start):
            return kind
    return "named"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="1-24", help="noise draws (write_case seeds), e.g. 1-24 or 1,5,9")
    ap.add_argument("--cases", default="all", help=f"comma-separated, of: {', '.join(CASES)}")
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    names = list(CASES) if args.cases == "all" else [c.strip() for c in args.cases.split(",")]
    unknown = [n for n in names if n not in CASES]
    if unknown:
        print(f"Error: --cases: unknown case {unknown[0]!r} (known: {', '.join(CASES)})", file=sys.stderr)
        return 2
    print(f"calib discrepancy on the analytic stand-in, {len(seeds)} noise draws per case ({args.seeds})")
    print(f"{'case':<24s} {'hidden':<24s} {'right':>5s} {'wrong':>5s} {'nothing':>7s} {'s':>5s}  verdicts")
    details = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            truth, expected = CASES[name]
            right = wrong = nothing = 0
            kinds: dict[str, int] = {}
            clock = time.perf_counter()
            for seed in seeds:
                folder = write_case(Path(tmp) / f"{name.split()[0]}_{seed}", truth, name=name.split()[0], seed=seed)
                (folder / "truth.json").unlink()
                d = diagnose(load_case(folder), StandinModel(), cache_dir=folder / "cache")
                kind = verdict_kind(d)
                kinds[kind] = kinds.get(kind, 0) + 1
                if d.chosen_name is None:
                    nothing += 1
                    ok = expected is None
                else:
                    ok = d.chosen_name == expected
                    right, wrong = right + ok, wrong + (not ok)
                if expected is None and d.chosen_name is None:
                    right += 1
                if not ok:
                    details.append(f"  {name}, seed {seed}: {d.chosen_name or kind}")
            summary = ", ".join(f"{k} {v}" for k, v in sorted(kinds.items()))
            print(f"{name:<24s} {expected or 'none':<24s} {right:5d} {wrong:5d} {nothing:7d} "
                  f"{time.perf_counter() - clock:5.1f}  {summary}", flush=True)
    if details:
        print("wrong or missed:")
        print("\n".join(details))
    return 0


if __name__ == "__main__":
    sys.exit(main())
