"""Fidelity presets: what each rig trades between cost and accuracy.

A preset states the particle count and the stiffness scaling (and time-step fraction);
everything else is the physical test. The figures behind these choices are printed by
``benchmarks/rig_speed.py`` and ``benchmarks/fidelity_levers.py``.

Levers, with their effect on the angle of repose (docs/rigs.md, "Fidelity presets"; figures in
docs/results.md, "Fidelity and speed"):

- ``stiffness_scale``: the shear modulus is divided (EDEM users divide it by 10-100). The
  time step grows with 1/sqrt(scale). Rice straw's measured G = 1.2 MPa is already soft.
- ``timestep_fraction``: fraction of YADE's P-wave time step.
- ``particle_count``: the smallest count whose angle is stable over seeds.
- ``rolling_stiffness_basis``: ``material`` keeps the rolling springs of the unscaled
  material when ``stiffness_scale`` softens the particles (the lift presets).
"""

from __future__ import annotations

from typing import Any

from calib.errors import ParamError

__all__ = ["FIDELITIES", "fidelity_params"]

FIDELITIES = ("quick", "default", "fine")

#: rest is 0.06 s of simulated time with the energy below its threshold, sampled every 20 ms
#: (about the old 200-step interval of a quick lift; a 10 ms / 0.1 s pair cost 13 % more steps)
_CALM: dict[str, Any] = {"energy_interval_s": 0.02, "settle_window_s": 0.06}

#: the rolling springs of stiffness_scale 1 at any scale (the same at fine; docs/rigs.md "Contact model")
_MATERIAL_ROLLING: dict[str, Any] = {"rolling_stiffness_basis": "material"}

_PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "cylinder_lift": {
        # the same amount of material at every fidelity (the pile's angle depends on it);
        # quick and default soften the straw and lengthen the step; quick also takes the step
        # from the rods' inertia (timestep_basis clump: 18 % fewer steps, docs/rigs.md "Fidelity presets");
        # every preset settles on the energy that moves material (a sphere pile's spin never stops),
        # checked every 20 ms of simulated time at every step and only after 0.06 s of calm
        # (checked every 200 steps, a fine run looked 10x more often and stopped its fill and its
        # pile at the first lull: docs/rigs.md "Fidelity presets")
        # the softened presets keep the material's rolling springs (rolling_stiffness_basis material:
        # with softened springs quick read 2.9 deg below fine on straw, 1.7 deg on spheres)
        "quick": {"particle_count": 150, "stiffness_scale": 0.03, "timestep_fraction": 0.6, "timestep_basis": "clump",
                  "settle_energy": "moving", **_CALM, **_MATERIAL_ROLLING},
        "default": {"particle_count": 150, "stiffness_scale": 0.1, "timestep_fraction": 0.5, "settle_energy": "moving",
                    **_CALM, **_MATERIAL_ROLLING},
        "fine": {"particle_count": 150, "stiffness_scale": 1.0, "timestep_fraction": 0.4, "settle_energy": "moving",
                 **_CALM, **_MATERIAL_ROLLING},
    },
    "drop": {
        "quick": {"timestep_fraction": 0.5},
        "default": {"timestep_fraction": 0.3},
        "fine": {"timestep_fraction": 0.1},
    },
    "slide": {
        "quick": {"stiffness_scale": 0.1, "timestep_fraction": 0.5},
        "default": {"stiffness_scale": 0.1, "timestep_fraction": 0.4},
        "fine": {"stiffness_scale": 1.0, "timestep_fraction": 0.3},
    },
    "roll": {
        "quick": {"timestep_fraction": 0.5},
        "default": {"timestep_fraction": 0.4},
        "fine": {"timestep_fraction": 0.2},
    },
    # funnel, drum, bonded straw (figures: benchmarks/rig_speed.py, docs/results.md "Fidelity and speed")
    "funnel": {
        # seed clusters dominate the cost (their rim spheres set YADE's P-wave step): quick
        # keeps 6 of their 24 spheres and takes the step from the clumps' inertia
        # (timestep_basis clump, yade_scripts/timestep.py: 2.6x fewer steps, seed 1's angle
        # 8.45 -> 8.58 deg); fine keeps YADE's step as the reference
        # every preset fills 1 000 particles (0.55 g of the Leymus mixture): the smallest sample that
        # piles (150 and 600 left a layer or a low heap; benchmarks/funnel_pile_size.py), the same at every
        # fidelity (the pile's angle depends on the amount of material)
        "quick": {"particle_count": 1000, "cluster_spheres": 6, "stiffness_scale": 0.01, "timestep_fraction": 0.9,
                  "timestep_basis": "clump"},
        "default": {"particle_count": 1000, "cluster_spheres": 12, "stiffness_scale": 0.03, "timestep_fraction": 0.5},
        "fine": {"particle_count": 1000, "cluster_spheres": 24, "stiffness_scale": 0.1, "timestep_fraction": 0.4},
    },
    "drum": {
        # coarse graining keeps the drum, its speed (Froude number) and fill; the particles
        # grow (residual_film's 3 mm soil: 15 mm at quick, D/d = 10; 9 mm at default)
        # (restitution stays within ~5 % up to 1.5 P-wave steps, ../shared/YADE_NOTES.md)
        # quick turns a quarter revolution before measuring and measures half a revolution
        # in 12 snapshots (residual_film measures over several); its cost is the bed's contacts at
        # every step, so fewer steps is the lever: 0.9 of the P-wave step is near the edge
        # (1.0 x the clump-aware step with a 50-step rolling fix diverged at t = 6 s)
        "quick": {"coarse_grain_factor": 5.0, "stiffness_scale": 0.01, "timestep_fraction": 0.9,
                  "startup_revolutions": 0.25, "measure_revolutions": 0.5, "snapshots_per_revolution": 24},
        "default": {"coarse_grain_factor": 3.0, "stiffness_scale": 0.03, "timestep_fraction": 0.5},
        "fine": {"coarse_grain_factor": 1.5, "stiffness_scale": 0.1, "timestep_fraction": 0.4},
    },
    "bending": {
        "quick": {"timestep_fraction": 0.5},
        "default": {"timestep_fraction": 0.4},
        "fine": {"timestep_fraction": 0.2},
    },
}


def fidelity_params(rig: str, fidelity: str) -> dict[str, Any]:
    """The parameters a fidelity preset sets for ``rig`` (empty for rigs without presets)."""
    if fidelity not in FIDELITIES:
        raise ParamError(f"unknown fidelity {fidelity!r} (choose {', '.join(FIDELITIES)})")
    return dict(_PRESETS.get(rig, {}).get(fidelity, {}))


# --- the breakage rigs: the impact's contacts need ~30 samples of loading; the crusher's
# feed count sets the statistics of its broken fraction (docs/breakage.md; speed: docs/results.md "Breakage rigs")
_PRESETS.update(
    {
        "impact": {
            "quick": {"particles_per_speed": 2, "timestep_fraction": 0.15},
            "default": {"particles_per_speed": 4, "timestep_fraction": 0.1},
            "fine": {"particles_per_speed": 10, "timestep_fraction": 0.05},
        },
        "crusher": {
            "quick": {"feed_count": 8, "timestep_fraction": 0.5, "contact_energy_interval_steps": 3},
            "default": {"feed_count": 20, "timestep_fraction": 0.4, "contact_energy_interval_steps": 2},
            "fine": {"feed_count": 60, "timestep_fraction": 0.25, "contact_energy_interval_steps": 1},
        },
    }
)
