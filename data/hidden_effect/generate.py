"""Generate "measured" data in which an effect the base model lacks is hidden.

    .venv/bin/python data/hidden_effect/generate.py                 # every case, 2 workers
    .venv/bin/python data/hidden_effect/generate.py --cases cohesion,control --workers 2

Each case is simulated with YADE (``yade -n -x``, one single-thread process per run, through
:class:`calib.discrepancy.yade_model.YadeConditionModel`, so the runs are exactly what the
workflow's base model runs, plus the hidden effect). A case directory gets:

- ``measured.csv``: ``condition, rig, <condition variables>, observable, replicate, value``,
  one row per replicate: the simulated value of one seed plus Gaussian measurement noise;
- ``case.toml``: the BASE model (material, fidelity, fixed rig parameters, base factors with
  ranges, held-out conditions); it names no effect;
- ``truth.json``: the hidden effect and its values, the true base values, seeds and noise
  (for tests and the README only: the workflow never reads it);
- ``simulated.csv``: the noise-free value of every run with its seed, run id and wall time.

The runs are stored under ``--runs`` (default ``runs/hidden_effect/``, git-ignored); run again,
the generator reuses them (content-hash run ids) and rewrites the same files.

Cases (truth.json has the numbers):

- ``cohesion``: moisture-dependent liquid-bridge cohesion: DMT adhesion surface energy
  (particle-particle and particle-wall) = k * moisture_pct, at moisture 0, 5, 10, 15, 20 %,
  in a cylinder lift and a rotating drum, soil aggregates (pairs of 4 mm spheres);
- ``control``: the base model itself at the same conditions (no effect missing);
- ``elongation``: rods of three touching spheres measured against a base model of single
  spheres of the same sphere radius, in two cylinder lifts (500 particles in 30 mm, 1000 in
  38 mm) and the drum at 20, 30, 45 and 60 rpm, twice as long at 30 and 60 rpm and 30 % full
  at 30 rpm (every condition carries every variable; each rig ignores the other's keys, and
  the lifts' ``drum_speed_rpm`` is 0: they do not turn);
- ``poured`` (an effect outside the candidate library: docs/discrepancy.md): the lab pours the
  cylinder (``fill_method = "pour"``, batches of 50 falling from ``pour_height_m``), the base
  model settles a loose column (the presets' ``column``), soil aggregates as in ``cohesion``,
  no moisture; lifts poured from 0.10, 0.15, 0.20 and 0.30 m (the base ignores the height) and
  the drum at 20, 30, 45 and 60 rpm (its bed forgets its fill). No candidate follows the lift's
  pour height; the workflow should reject the base and say that no candidate explains it.

``--plan`` resolves every run of the chosen cases (no YADE) and prints how many there are.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))

from calib.discrepancy.model import Condition, Request  # noqa: E402
from calib.discrepancy.yade_model import RIG_OBSERVABLES, YadeConditionModel  # noqa: E402

SCHEMA_VERSION = 1

# small, cheap rigs (figures: data/hidden_effect/README.md)
LIFT = {
    "particle_count": 400,
    "cylinder_radius_m": 0.015,
    "lift_speed_m_s": 0.1,
    "stiffness_scale": 0.01,
    "timestep_fraction": 0.6,
    "max_sim_time_s": 2.0,
    # YADE's own step, the total kinetic energy and rest checked every 200 steps in one
    # sample, as when the cases were simulated (the lift presets now take the clump step,
    # settle on the moving energy over a 0.1 s window): the committed cache holds these runs
    "timestep_basis": "sphere",
    "settle_energy": "total",
    "energy_interval_s": 0.0,
    "settle_window_s": 0.0,
    # the rolling springs softened with the particles, as then (the lift presets now keep the material's)
    "rolling_stiffness_basis": "scaled",
    # the angle read with the flank band, as then (the rig now fits the photograph's window)
    "pile_flank_fit": "band",
}
DRUM = {
    "drum_diameter_m": 0.06,
    "drum_length_m": 0.02,
    "drum_speed_rpm": 30.0,
    "startup_revolutions": 0.25,
    "measure_revolutions": 1.0,
    "snapshots_per_revolution": 12,
    "coarse_grain_factor": 1.0,
    "stiffness_scale": 0.01,
    "timestep_fraction": 0.6,
    "fill_round_time_s": 0.25,
}
MOISTURE = (0.0, 5.0, 10.0, 15.0, 20.0)
#: the elongation case's lift: 500 particles (400 single spheres of this size spread into a
#: layer: 2.9 deg, flank R2 0.64)
ELONGATION_LIFT = {**LIFT, "particle_count": 500}
#: the elongation case's condition variables at the rigs' values (each rig ignores the
#: other's keys: the lift does not turn, the drum has no particle count)
ELONGATION_VARIABLES_AT_BASE = {"drum_speed_rpm": 30.0, "drum_length_m": DRUM["drum_length_m"], "fill_level": 0.5,
                                "particle_count": ELONGATION_LIFT["particle_count"],
                                "cylinder_radius_m": ELONGATION_LIFT["cylinder_radius_m"]}


@dataclass(frozen=True)
class CaseSpec:
    """One case: the base model, its true values, the hidden effect, the conditions."""

    name: str
    description: str
    material: str                                   # file name in data/materials/
    rigs: dict[str, dict[str, Any]]
    fixed: dict[str, float]
    factors: dict[str, tuple[float, float]]
    true_base: dict[str, float]
    conditions: tuple[Condition, ...]
    variables: tuple[str, ...]
    held_out: tuple[str, ...]
    hidden: dict[str, Any] | None                   # for truth.json
    truth_rigs: dict[str, Any] = field(default_factory=dict)              # constant rig keys of the effect
    truth_rig_keys: dict[str, dict[str, Any]] = field(default_factory=dict)  # ... of one rig only (rig -> keys)
    truth_params: Callable[[Condition], dict[str, float]] = lambda c: {}  # condition-dependent rig keys
    replicates: int = 3
    model_seeds: int = 1                            # the workflow's DEM runs per point ([model] seeds)
    noise_sd: float = 1.0
    seed: int = 0
    fidelity: str = "quick"
    max_iterations: int = 2                         # [discrepancy] max_iterations


def _moisture_conditions() -> tuple[Condition, ...]:
    out = []
    for rig, tag in (("cylinder_lift", "lift"), ("drum", "drum")):
        for m in MOISTURE:
            out.append(Condition(f"{tag}_m{m:g}", rig, {"moisture_pct": m}))
    return tuple(out)


#: the hidden cohesion: DMT surface energy per percent moisture (J/m2 per %): 0.056 J/m2 at 20 %.
#: The weaker 0.0022 (case cohesion_weak) raised the lift angle by ~8 deg over 0-20 % against a
#: residual sd of 2.8 deg: the workflow ranked cohesion first but could not name it at
#: alpha = 0.01 (p = 0.054 after Holm's correction), which is the right answer for that data.
COHESION_K = 0.0028
COHESION_K_WEAK = 0.0022
FACTORS = {"static_friction": (0.2, 1.0), "rolling_friction": (0.0, 0.3)}
TRUE_BASE = {"static_friction": 0.6, "rolling_friction": 0.1}
FIXED = {"restitution": 0.4, "sphere_radius_m": 0.002}


def _cohesion_with(k: float) -> Callable[[Condition], dict[str, float]]:
    def cohesion(condition: Condition) -> dict[str, float]:
        energy = k * condition.variables["moisture_pct"]
        return {"adhesion_surface_energy_pp_j_m2": energy, "adhesion_surface_energy_pw_j_m2": energy}

    return cohesion


def _cohesion_case(name: str, k: float, note: str = "", model_seeds: int = 1) -> CaseSpec:
    return CaseSpec(
        name=name,
        description="Moist sandy-loam aggregates in a cylinder lift and a rotating drum at five moisture contents; "
                    "the base model has no cohesion." + note,
        material="sandy_loam_aggregates.toml",
        rigs={"cylinder_lift": LIFT, "drum": DRUM}, fixed=FIXED, factors=FACTORS, true_base=TRUE_BASE,
        conditions=_moisture_conditions(), variables=("moisture_pct",), held_out=("lift_m15", "drum_m15"),
        hidden={"effect": "liquid_bridge_cohesion",
                "meaning": "DMT adhesion (liquid bridges) between particles and with the walls, surface energy "
                           "proportional to the moisture content",
                "parameters": {"surface_energy_per_moisture_j_m2_pct": k},
                "rig_keys": "adhesion_surface_energy_pp_j_m2 = adhesion_surface_energy_pw_j_m2 = k * moisture_pct"},
        truth_params=_cohesion_with(k), seed=1000, model_seeds=model_seeds,
    )


CASES = {
    "cohesion": _cohesion_case("cohesion", COHESION_K, model_seeds=2),
    "cohesion_weak": _cohesion_case("cohesion_weak", COHESION_K_WEAK,
                                    " A weaker cohesion than case cohesion's (0.0022 J/m2 per %)."),
    "control": CaseSpec(
        name="control",
        description="The same aggregates, rigs and moisture contents as the cohesion case, measured on the base "
                    "model itself (nothing missing).",
        material="sandy_loam_aggregates.toml",
        rigs={"cylinder_lift": LIFT, "drum": DRUM}, fixed=FIXED, factors=FACTORS, true_base=TRUE_BASE,
        conditions=_moisture_conditions(), variables=("moisture_pct",), held_out=("lift_m15", "drum_m15"),
        hidden=None, seed=2000,
    ),
    "elongation": CaseSpec(
        name="elongation",
        description="Elongated soil-residue particles in a cylinder lift and a drum at three speeds, against a base "
                    "model of single spheres of the same sphere radius.",
        material="sandy_loam_spheres.toml",
        rigs={"cylinder_lift": ELONGATION_LIFT, "drum": DRUM}, fixed=FIXED, factors=FACTORS,
        true_base=TRUE_BASE,
        # Conditions 1-5: the lift and the drum at four speeds. With those alone a lower
        # particle-wall friction explained the residuals as well as elongation (98 % vs 25 %,
        # neither named): both act on the lift and flatten the drum's speed trend. Conditions
        # 6-9 change the share of the walls in each rig, which a wall effect follows and a
        # shape effect does not: a bigger pile in a wider cylinder (twice the particles, the
        # same column aspect), a drum twice as long (end walls half as important) at two
        # speeds, and a drum 30 % full (more of the bed on the shell).
        conditions=tuple(Condition(cid, rig, {**ELONGATION_VARIABLES_AT_BASE, **values}) for cid, rig, values in (
            ("lift", "cylinder_lift", {"drum_speed_rpm": 0.0}),
            ("drum_r20", "drum", {"drum_speed_rpm": 20.0}),
            ("drum_r30", "drum", {"drum_speed_rpm": 30.0}),
            ("drum_r45", "drum", {"drum_speed_rpm": 45.0}),
            # a fifth condition: with one held out, 3 values cannot calibrate 2 factors and test an effect
            ("drum_r60", "drum", {"drum_speed_rpm": 60.0}),
            ("lift_big", "cylinder_lift", {"drum_speed_rpm": 0.0, "particle_count": 1000, "cylinder_radius_m": 0.019}),
            ("drum_long_r30", "drum", {"drum_speed_rpm": 30.0, "drum_length_m": 0.04}),
            ("drum_long_r60", "drum", {"drum_speed_rpm": 60.0, "drum_length_m": 0.04}),
            ("drum_fill30_r30", "drum", {"drum_speed_rpm": 30.0, "fill_level": 0.3}),
        )),
        variables=tuple(ELONGATION_VARIABLES_AT_BASE), held_out=("drum_r30",),
        hidden={"effect": "particle_elongation",
                "meaning": "rigid rods of three touching spheres (aspect ratio 3) instead of single spheres",
                "parameters": {"aspect_ratio": 3.0},
                "rig_keys": "shape = rod, rod_lengths_m = [3 * 2 * sphere_radius_m], rod_sphere_spacing = 2"},
        truth_rigs={"shape": "rod", "rod_lengths_m": [0.012], "rod_length_mass_fractions": [1.0],
                    "rod_sphere_spacing": 2.0},
        # 6 replicates and 2 simulated seeds per point: with 3 and 1 (the single run's scatter
        # of ~3.5 deg in the lifts dominating their sigma) elongation was ranked first (55 %
        # explained, aspect ratio 2.67) but its Holm p was 0.078
        replicates=6, model_seeds=2, seed=3000,
        # its base ends at the rolling friction's upper bound (0.3), where a refused step used up the
        # 2 + 3 iterations of the other cases before the base converged: the workflow said "raise
        # [discrepancy] max_iterations", which this does
        max_iterations=4,
    ),
}


#: the poured case's lift: the truth pours it in batches of 50 (a poured fill's simulated time counts
#: towards max_sim_time_s: eight batches, their fall and settling before the lift)
POURED_LIFT_TRUTH = {"fill_method": "pour", "pour_batch_count": 50, "max_sim_time_s": 6.0}
#: every condition of the poured case carries both variables (the drum has no pour height, the lifts do not turn)
POURED_VARIABLES_AT_BASE = {"pour_height_m": 0.15, "drum_speed_rpm": 30.0}
CASES["poured"] = CaseSpec(
    name="poured",
    description="Dry sandy-loam aggregates poured into the cylinder lift from four heights, as in the lab, and turned "
                "in the drum at four speeds; the base model fills the cylinder as a settled loose column.",
    material="sandy_loam_aggregates.toml",
    rigs={"cylinder_lift": LIFT, "drum": DRUM}, fixed=FIXED, factors=FACTORS, true_base=TRUE_BASE,
    conditions=tuple(Condition(cid, rig, {**POURED_VARIABLES_AT_BASE, **values}) for cid, rig, values in (
        ("lift_h10", "cylinder_lift", {"pour_height_m": 0.10, "drum_speed_rpm": 0.0}),
        ("lift_h15", "cylinder_lift", {"pour_height_m": 0.15, "drum_speed_rpm": 0.0}),
        ("lift_h20", "cylinder_lift", {"pour_height_m": 0.20, "drum_speed_rpm": 0.0}),
        ("lift_h30", "cylinder_lift", {"pour_height_m": 0.30, "drum_speed_rpm": 0.0}),
        ("drum_r20", "drum", {"drum_speed_rpm": 20.0}),
        ("drum_r30", "drum", {"drum_speed_rpm": 30.0}),
        ("drum_r45", "drum", {"drum_speed_rpm": 45.0}),
        ("drum_r60", "drum", {"drum_speed_rpm": 60.0}),
    )),
    variables=tuple(POURED_VARIABLES_AT_BASE), held_out=("lift_h15",),
    hidden={"effect": None, "outside_library": "fill procedure",
            "meaning": "the cylinder poured in batches of 50 from pour_height_m (fill_method pour), where the base "
                       "model settles a loose column (fill_method column); no candidate effect models the fill",
            "parameters": {},
            "rig_keys": "cylinder_lift only: " + ", ".join(f"{k} = {v}" for k, v in POURED_LIFT_TRUTH.items())},
    truth_rig_keys={"cylinder_lift": POURED_LIFT_TRUTH},
    replicates=4, model_seeds=2, seed=4000,
)


def replicate_seed(spec: CaseSpec, index: int, replicate: int) -> int:
    """Seed of one measured replicate: distinct from the workflow's simulation seeds (case seed + i)."""
    return spec.seed + 100 * (index + 1) + replicate


def _toml_value(value: Any) -> str:
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


def case_toml(spec: CaseSpec) -> str:
    """The BASE model's case file (names no effect)."""
    lines = [
        f"# {spec.description}",
        "# Written by data/hidden_effect/generate.py; the data were simulated with YADE (README.md).",
        f"schema_version = {SCHEMA_VERSION}", "",
        "[case]", f"name = {json.dumps(spec.name)}", f"description = {json.dumps(spec.description)}", "seed = 0", "",
        "[model]", 'backend = "yade"', f"material = {json.dumps('../../materials/' + spec.material)}",
        f"fidelity = {json.dumps(spec.fidelity)}",
        "seeds = 1             # one DEM run per point (its scatter is taken from the replicates: "
        "calib/discrepancy/calibrate.py)"
        if spec.model_seeds == 1 else
        f"seeds = {spec.model_seeds}             # DEM runs (seeds) per point: one seed's scatter drowned the effect's "
        "signature",
        "timeout_s = 600.0", "workers = 0", "",
        "[model.fixed]",
    ]
    lines += [f"{k} = {_toml_value(v)}" for k, v in spec.fixed.items()]
    for rig, keys in spec.rigs.items():
        lines += ["", f"[rigs.{rig}]"] + [f"{k} = {_toml_value(v)}" for k, v in keys.items()]
    for name, (low, high) in spec.factors.items():
        lines += ["", f"[factors.{name}]", f"low = {low!r}", f"high = {high!r}"]
    lines += ["", "[conditions]", f"variables = {_toml_value(list(spec.variables))}",
              f"held_out = {_toml_value(list(spec.held_out))}", "",
              "[discrepancy]",
              f"max_iterations = {spec.max_iterations}    # Gauss-Newton steps per calibration (each one batch of DEM "
              "runs)", ""]
    return "\n".join(lines)


def truth_model(spec: CaseSpec, runs_dir: Path, workers: int) -> YadeConditionModel:
    """The YADE model of the truth: the base's rigs plus the effect's constant rig keys."""
    rigs = {rig: {**keys, **spec.truth_rigs, **spec.truth_rig_keys.get(rig, {})} for rig, keys in spec.rigs.items()}
    return YadeConditionModel(ROOT / "data" / "materials" / spec.material, spec.fidelity, runs_dir / spec.name,
                              rigs=rigs, workers=workers, timeout_s=600.0, library={})


def truth_requests(spec: CaseSpec) -> tuple[list[Request], list[tuple[Condition, int]]]:
    """Every replicate of every condition (the truth's runs) and its (condition, replicate)."""
    requests, keys = [], []
    for index, condition in enumerate(spec.conditions):
        params = {**spec.fixed, **spec.true_base, **spec.truth_params(condition)}
        for replicate in range(spec.replicates):
            requests.append(Request(params, condition, replicate_seed(spec, index, replicate)))
            keys.append((condition, replicate))
    return requests, keys


def plan(names: list[str], runs_dir: Path) -> None:
    """Resolve every truth run of each case (no YADE) and print how many there are, per rig."""
    for name in names:
        spec = CASES[name]
        model = truth_model(spec, runs_dir, 1)
        requests, _ = truth_requests(spec)
        per_rig: dict[str, int] = {}
        for request in requests:
            model.run_params(request)   # raises on a key no rig takes or a value out of range
            per_rig[request.condition.rig] = per_rig.get(request.condition.rig, 0) + 1
        print(f"{name}: {len(requests)} YADE runs to generate ({', '.join(f'{r} {n}' for r, n in per_rig.items())}); "
              f"{len(spec.conditions)} conditions x {spec.replicates} replicates; the diagnosis runs "
              f"{spec.model_seeds} seed(s) per simulated point")


def simulate_case(spec: CaseSpec, runs_dir: Path, workers: int) -> list[dict[str, Any]]:
    """Run every replicate of every condition (the truth); one row per run."""
    model = truth_model(spec, runs_dir, workers)
    requests, keys = truth_requests(spec)
    clock = time.perf_counter()
    values = model.evaluate(requests)
    elapsed = time.perf_counter() - clock
    rows = []
    for request, (condition, replicate), value in zip(requests, keys, values, strict=True):
        params = model.run_params(request)
        run_dir = model.run_directory(condition.rig, params)
        result = json.loads((run_dir / "result.json").read_text())
        observable = RIG_OBSERVABLES[condition.rig]
        rows.append({"condition": condition.id, "rig": condition.rig, **condition.variables, "observable": observable,
                     "replicate": replicate, "seed": request.seed, "simulated": value[observable],
                     "run_id": run_dir.name, "steps": result["steps"], "wall_s": result["wall_s"],
                     "particles": result.get("particles"), "spheres": result.get("spheres")})
    print(f"{spec.name}: {len(rows)} runs ({model.runs_started} started, {model.wall_s:.0f} s of YADE wall time), "
          f"{elapsed:.0f} s elapsed with {workers} workers", flush=True)
    return rows


def _write_csv(path: Path, rows: list[dict[str, Any]], columns: list[str]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})


def write_case(spec: CaseSpec, rows: list[dict[str, Any]]) -> None:
    folder = HERE / spec.name
    folder.mkdir(exist_ok=True)
    rng = np.random.default_rng(spec.seed)
    measured = [{**row, "value": row["simulated"] + spec.noise_sd * rng.standard_normal()} for row in rows]
    base = ["condition", "rig", *spec.variables, "observable", "replicate"]
    _write_csv(folder / "measured.csv", measured, [*base, "value"])
    _write_csv(folder / "simulated.csv", rows,
               [*base, "seed", "simulated", "run_id", "steps", "wall_s", "particles", "spheres"])
    (folder / "case.toml").write_text(case_toml(spec))


def summary(names: list[str]) -> None:
    """Print, from the committed files (no YADE), each case's runs: values per condition, wall times."""
    import pandas as pd

    for name in names:
        folder = HERE / name
        runs = pd.read_csv(folder / "simulated.csv")
        measured = pd.read_csv(folder / "measured.csv")
        truth = json.loads((folder / "truth.json").read_text())
        print(f"== {name}: hidden effect {truth['hidden_effect'] and truth['hidden_effect']['effect']}, "
              f"{truth['runs']} runs, {truth['yade_wall_s']:.0f} s of YADE wall time, generated in "
              f"{truth['elapsed_s']:.0f} s")
        table = runs.groupby(["condition", "rig", "observable"], sort=False).agg(
            simulated_mean=("simulated", "mean"), simulated_sd=("simulated", "std"), wall_s_mean=("wall_s", "mean"),
            spheres=("spheres", "mean"))
        table["measured_mean"] = measured.groupby("condition", sort=False)["value"].mean()
        print(table.round(2).to_string())
        print(runs.groupby("rig")["wall_s"].describe()[["count", "mean", "min", "max"]].round(1).to_string())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated cases (default: all)")
    parser.add_argument("--workers", type=int, default=2, help="parallel YADE runs (default 2)")
    parser.add_argument("--runs", default=str(ROOT / "runs" / "hidden_effect"), help="run cache (git-ignored)")
    parser.add_argument("--summary", action="store_true", help="print the committed cases' figures (no YADE) and stop")
    parser.add_argument("--plan", action="store_true",
                        help="resolve the cases' runs and print their count (no YADE) and stop")
    args = parser.parse_args(argv)
    if args.plan:
        plan(args.cases.split(","), Path(args.runs))
        return 0
    if args.summary:
        summary(args.cases.split(","))
        return 0
    for name in args.cases.split(","):
        spec = CASES[name]
        clock = time.perf_counter()
        rows = simulate_case(spec, Path(args.runs), args.workers)
        write_case(spec, rows)
        truth = {
            "schema_version": SCHEMA_VERSION, "case": spec.name, "hidden_effect": spec.hidden,
            "true_base": {**spec.fixed, **spec.true_base}, "noise_sd": spec.noise_sd,
            "noise": "Gaussian, added to each replicate's simulated value (numpy default_rng(case seed))",
            "replicates": spec.replicates, "case_seed": spec.seed,
            "replicate_seeds": sorted({int(r["seed"]) for r in rows}),
            "runs": len(rows), "yade_wall_s": round(sum(float(r["wall_s"]) for r in rows), 1),
            "elapsed_s": round(time.perf_counter() - clock, 1),
            "yade_version": _yade_version(Path(args.runs) / spec.name),
        }
        (HERE / spec.name / "truth.json").write_text(json.dumps(truth, indent=1, sort_keys=True) + "\n")
    return 0


def _yade_version(runs: Path) -> str:
    for path in sorted(runs.glob("*/*/result.json")):
        return json.loads(path.read_text()).get("yade_version", "")
    return ""


if __name__ == "__main__":
    sys.exit(main())
