"""Turning a rig's raw output into its figures (simulate raw, analyse outside YADE).

Each rig has one function ``<rig>_figures(run: RunResult) -> dict``; :func:`rig_figures`
dispatches on the rig name. Angle rigs report ``repose_angle_deg``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from calib.breakage.simulation import crusher_figures, impact_figures
from calib.errors import MeasureError
from calib.measure import profile_angle
from calib.sim.bonded_beam import bending_analysis
from calib.sim.drum_surface import drum_series
from calib.sim.pile_angle import silhouette_angle
from calib.sim.runner import RunResult

__all__ = ["rig_figures", "load_particles", "ANGLE_RIGS"]

ANGLE_RIGS = ("cylinder_lift", "funnel", "drum")
#: a drum run that lost more than this fraction of its particles (they left the drum) is flagged
DRUM_LOST_WARN_FRACTION = 0.01
#: a clogged funnel whose pile holds at least this share of the mass is measured all the same (with a
#: warning): a few rods wedged over the outlet after the rest has run out leave the pile the test makes
FUNNEL_CLOG_MEASURED_FRACTION = 0.98


def load_particles(run: RunResult) -> dict[str, np.ndarray]:
    """The final particle state of a run: positions (N,3) m, radii m, clump and material ids."""
    with np.load(run.raw_path("particles_npz")) as data:
        return {key: data[key] for key in data.files}


def _csv(run: RunResult, key: str) -> np.ndarray:
    return np.genfromtxt(run.raw_path(key), delimiter=",", names=True)


def cylinder_lift_figures(run: RunResult) -> dict[str, Any]:
    """Angle of repose of the final pile.

    The headline ``repose_angle_deg`` is the mean flank angle of the pile's silhouette over
    12 view directions (:mod:`calib.sim.pile_angle`): one side view of a small straw pile
    is too irregular to calibrate on. Each flank is fitted as the run's ``pile_flank_fit``
    says: ``window`` (the photograph's maximal-R² window) or ``band`` (15-85 % of the height;
    a run made before the parameter existed was read so). ``profile_angle_deg`` is
    calib.measure's radial surface-profile measurement of the same pile, reported beside it.
    """
    parts = load_particles(run)
    flank_fit = run.result.get("params", {}).get("pile_flank_fit", "band")
    sil = silhouette_angle(parts["positions"], parts["radii"], flank_fit=flank_fit)
    out: dict[str, Any] = {
        "repose_angle_deg": sil.repose_angle_deg,
        "pile_flank_fit": flank_fit,
        "repose_angle_flank_sd_deg": sil.flank_sd_deg,
        "flank_angles_deg": list(sil.flank_angles_deg),
        "pile_height_m": run.metrics.get("pile_height_m"),
        "fill_top_m": run.metrics.get("fill_top_m"),
        "fill_rod_tilt_median_deg": run.metrics.get("fill_rod_tilt_median_deg"),
        "particles_lost": run.metrics.get("particles_lost", 0),
        "warnings": list(sil.warnings),
    }
    try:
        pile = profile_angle(parts["positions"], parts["radii"])
    except MeasureError as exc:
        out["profile_angle_deg"] = None
        out["warnings"].append(f"radial profile: {exc}")
    else:
        out.update(
            profile_angle_deg=pile.repose_angle_deg,
            left_angle_deg=pile.left_angle_deg,
            right_angle_deg=pile.right_angle_deg,
            left_r2=pile.left_r2,
            right_r2=pile.right_r2,
        )
        out["warnings"].extend(f"radial profile: {w}" for w in pile.warnings)
    return out


def drop_figures(run: RunResult) -> dict[str, Any]:
    """Measured restitution: rebound / impact speed (gravity during contact added back)."""
    m, p = run.metrics, run.result["params"]
    e_pw = (m["pw_rebound_speed_m_s"] + m["gravity_m_s2"] * m["pw_contact_time_s"]) / m["pw_impact_speed_m_s"]
    e_pp = m["pp_separation_speed_m_s"] / m["pp_approach_speed_m_s"]
    return {
        "restitution_pw_measured": e_pw,
        "restitution_pp_measured": e_pp,
        "restitution_pw_error": e_pw / p["restitution_pw"] - 1.0,
        "restitution_pp_error": e_pp / p["restitution_pp"] - 1.0,
        "contact_steps": m["contact_steps_pw"],
    }


def slide_figures(run: RunResult) -> dict[str, Any]:
    """Onset slope of sliding against atan(static friction), per pair."""
    m, p = run.metrics, run.result["params"]
    out: dict[str, Any] = {}
    for pair in ("pw", "pp"):
        expected = math.degrees(math.atan(p[f"static_friction_{pair}"]))
        onset = m.get(f"onset_slope_{pair}_deg")
        out[f"onset_slope_{pair}_deg"] = onset
        out[f"friction_angle_{pair}_deg"] = expected
        out[f"onset_error_{pair}"] = None if onset is None else onset / expected - 1.0
    return out


def roll_figures(run: RunResult) -> dict[str, Any]:
    """Rolling deceleration (fitted while the sphere rolls) against 5/7 g mu_r, and the slope hold."""
    p = run.result["params"]
    traj = _csv(run, "trajectory_csv")
    t, v = traj["time_s"], traj["vx_a_m_s"]
    v0 = p["launch_speed_m_s"]
    rolling = (t > 0.01) & (v > 0.05 * v0)
    decel = float(-np.polyfit(t[rolling], v[rolling], 1)[0]) if rolling.sum() >= 3 else None
    mu_r = p["rolling_friction_pw"]
    slope = math.radians(p["slope_deg"])
    return {
        "rolling_deceleration_m_s2": decel,
        "rolling_deceleration_predicted_m_s2": 5.0 / 7.0 * 9.81 * mu_r,
        "rolled_distance_m": run.metrics["rolled_distance_a_m"],
        "slope_held": run.metrics["displacement_b_m"] < 0.05 * p["sphere_radius_m"],
        "slope_should_hold": math.tan(slope) < mu_r,
    }


#: The scalar figures each rig's analysis reports, by rig: what a study's ``[target] response``
#: may name; keep it in step with the ``*_figures`` functions of this module.
RESPONSES: dict[str, tuple[str, ...]] = {
    "cylinder_lift": ("repose_angle_deg", "repose_angle_flank_sd_deg", "profile_angle_deg", "left_angle_deg",
                      "right_angle_deg", "left_r2", "right_r2", "pile_height_m", "fill_top_m",
                      "fill_rod_tilt_median_deg", "particles_lost"),
    "funnel": ("repose_angle_deg", "silhouette_angle_deg", "pile_height_m", "discharged_mass_fraction",
               "outlet_to_particle_size", "particles_lost"),
    "drum": ("dynamic_angle_deg", "repose_angle_deg", "repose_angle_sd_deg", "revolution_sd_deg",
             "snapshots_measured", "froude_number", "froude_number_check", "fill_level_measured", "particles_lost",
             "particles_lost_rotating"),
    "drop": ("restitution_pw_measured", "restitution_pp_measured", "restitution_pw_error", "restitution_pp_error",
             "contact_steps"),
    "slide": ("onset_slope_pw_deg", "onset_slope_pp_deg", "friction_angle_pw_deg", "friction_angle_pp_deg",
              "onset_error_pw", "onset_error_pp"),
    "roll": ("rolling_deceleration_m_s2", "rolling_deceleration_predicted_m_s2", "rolled_distance_m"),
    "bending": ("bending_stiffness_measured_n_m2", "bending_stiffness_theory_n_m2", "bending_stiffness_beam_n_m2",
                "bending_stiffness_error", "tip_deflection_m", "tip_deflection_theory_m", "tip_deflection_error",
                "deflection_profile_rms_error_m", "shear_deflection_share", "bond_normal_stress_max_pa",
                "clamp_bond_stress_theory_pa", "bonds_broken", "bonds_total"),
}


# --- the funnel, drum and bending rigs (docs/rigs.md) ---


def funnel_figures(run: RunResult) -> dict[str, Any]:
    """Angle of the pile under the funnel (both flanks); a clogged funnel gives no angle unless its
    pile holds :data:`FUNNEL_CLOG_MEASURED_FRACTION` of the mass.

    ``repose_angle_deg`` is calib.measure's radial surface profile (both flanks): particles
    falling from the funnel scatter over the plate, and the profile's upper percentile per
    bin ignores them, where the cylinder lift's multi-view silhouette
    (:mod:`calib.sim.pile_angle`, reported as ``silhouette_angle_deg``) follows the scattered
    particles out to the plate and loses the friction dependence (tiny rod piles: 9.4 vs
    11.3 degrees for static friction 0.3 and 0.9, where the profile gave 10.5 and 19.8).
    Particles still in the funnel (above the outlet) are left out.
    """
    m = run.metrics
    out: dict[str, Any] = {
        "clogged": bool(m["clogged"]),
        "heap_reached_outlet": bool(m["heap_reached_outlet"]),
        "discharged_mass_fraction": m["discharged_mass_fraction"],
        "outlet_to_particle_size": m["outlet_to_particle_size"],
        "mass_fractions_requested": m["mass_fractions_requested"],
        "mass_fractions_generated": m["mass_fractions_generated"],
        "particles_lost": m.get("particles_lost", 0),
        "pile_height_m": m.get("pile_height_m"),
        "repose_angle_deg": None,
        "warnings": [],
    }
    if m["clogged"]:
        held = 1.0 - m["discharged_mass_fraction"]
        if m["discharged_mass_fraction"] < FUNNEL_CLOG_MEASURED_FRACTION:
            out["warnings"].append(
                f"the funnel clogged: {m['particles_in_funnel']} particles stayed in it ({100 * held:.1f} % of the "
                f"mass; outlet / particle size {m['outlet_to_particle_size']:.2f}); no angle is measured"
            )
            return out
        out["warnings"].append(
            f"the funnel clogged at the end: {m['particles_in_funnel']} particles ({100 * held:.2f} % of the mass) "
            f"stayed wedged in it; the pile below holds the rest and is measured"
        )
    if m["heap_reached_outlet"]:
        out["warnings"].append("the heap reached the outlet and stopped the discharge (a fixed-height cone)")
    if run.result["stop_reason"] == "time_limit":
        out["warnings"].append("the run hit its time limit before the pile settled")
    parts = load_particles(run)
    below = parts["positions"][:, 2] < m["outlet_z_m"]
    positions, radii = parts["positions"][below], parts["radii"][below]
    try:
        pile = profile_angle(positions, radii, source="funnel pile")
    except MeasureError as exc:
        out["warnings"].append(str(exc))
    else:
        out.update(
            repose_angle_deg=pile.repose_angle_deg,
            left_angle_deg=pile.left_angle_deg,
            right_angle_deg=pile.right_angle_deg,
            left_r2=pile.left_r2,
            right_r2=pile.right_r2,
        )
        out["warnings"].extend(pile.warnings)
    try:
        out["silhouette_angle_deg"] = silhouette_angle(positions, radii).repose_angle_deg
    except MeasureError:
        out["silhouette_angle_deg"] = None
    return out


def _drum_lost_warning(run: RunResult) -> str | None:
    """A warning when more than :data:`DRUM_LOST_WARN_FRACTION` of the drum's particles were lost."""
    m = run.metrics
    lost, rotating = int(m.get("particles_lost", 0)), int(m.get("particles_lost_rotating", 0))
    filled = int(run.result.get("particles") or 0) + lost - rotating  # placed, before any left
    if filled <= 0 or lost <= DRUM_LOST_WARN_FRACTION * filled:
        return None
    return (f"{lost} of {filled} particles ({100.0 * lost / filled:.1f} %) left the drum ({rotating} while it turned): "
            f"the bed is smaller than the one filled, and its angle is not that of the fill asked for")


def drum_figures(run: RunResult) -> dict[str, Any]:
    """Dynamic angle: mean over the snapshots after start-up, its sd, per-revolution means, Froude number.

    A particle lost while the drum turned (it left the drum and was erased, counted in
    ``particles_lost`` and ``particles_lost_rotating``) is NaN in the snapshots after it went
    and left out of their surfaces; more than :data:`DRUM_LOST_WARN_FRACTION` lost is warned of.
    """
    m, p = run.metrics, run.result["params"]
    radius = p["drum_diameter_m"] / 2.0
    with np.load(run.raw_path("drum_snapshots_npz")) as data:
        times, positions, radii = data["times_s"], data["positions"], data["radii"]
    labels = [f"t={t:.3f}s" for t in times]
    series = drum_series(positions, radii, radius, labels)
    angles = series.angles_deg
    measured_t = np.array([t for t, lb in zip(times, labels, strict=True) if lb in series.frame_labels])
    revolution = np.floor((measured_t - m["first_snapshot_s"]) / m["revolution_period_s"] + 1e-9).astype(int)
    per_rev = [float(np.mean(angles[revolution == k])) for k in np.unique(revolution)]
    froude = m["froude_number"]
    warnings = list(m.get("warnings", [])) + list(series.warnings)
    if (lost_warning := _drum_lost_warning(run)) is not None:
        warnings.append(lost_warning)
    return {
        "repose_angle_deg": series.repose_angle_deg,
        "repose_angle_sd_deg": series.repose_angle_std_deg,
        "dynamic_angle_deg": series.repose_angle_deg,
        "revolution_angles_deg": per_rev,
        "revolution_sd_deg": float(np.std(per_rev, ddof=1)) if len(per_rev) > 1 else None,
        "snapshot_angles_deg": [float(a) for a in angles],
        "snapshots_measured": len(series.frames),
        "surface_r2_mean": float(np.mean([f.surface.r2 for f in series.frames])),
        "froude_number": froude,
        "froude_number_check": (p["drum_speed_rpm"] * 2 * math.pi / 60) ** 2 * radius / 9.81,
        "rolling_regime": bool(1e-4 < froude < 1e-2),
        "fill_level_measured": m["fill_level_measured"],
        "mass_fractions_requested": m["mass_fractions_requested"],
        "mass_fractions_generated": m["mass_fractions_generated"],
        "particles_lost": m.get("particles_lost", 0),
        "particles_lost_rotating": m.get("particles_lost_rotating", 0),
        "warnings": warnings,
    }


def bending_figures(run: RunResult) -> dict[str, Any]:
    """Tip deflection and bending stiffness against beam theory; bonds broken."""
    return bending_analysis(run.metrics, run.result["params"], _csv(run, "chain_csv"))


#: every rig's figures (the breakage rigs' are calib.breakage.simulation's)
_FIGURES = {
    "cylinder_lift": cylinder_lift_figures,
    "drop": drop_figures,
    "slide": slide_figures,
    "roll": roll_figures,
    "funnel": funnel_figures,
    "drum": drum_figures,
    "bending": bending_figures,
    "impact": impact_figures,
    "crusher": crusher_figures,
}


def rig_figures(rig: str, run: RunResult) -> dict[str, Any]:
    """The headline figures of a finished run (empty for a rig without analysis)."""
    func = _FIGURES.get(rig)
    return func(run) if func else {}
