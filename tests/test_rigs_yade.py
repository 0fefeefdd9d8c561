"""Real YADE runs of the funnel, drum and bonded-straw rigs and of mixtures, at tiny sizes.

Marked ``yade``: ``tox -e yade`` runs them; they fail (never skip) without YADE.
"""

from __future__ import annotations

import math

import pytest

from calib.sim import simulate
from calib.sim.params import resolve_params
from calib.sim.runner import run_rig

pytestmark = pytest.mark.yade

# A tiny drum: 60 mm x 20 mm, 4 mm spheres, 45 rpm (Fr 0.068), half a revolution measured.
TINY_DRUM = {
    "drum_diameter_m": 0.06,
    "drum_length_m": 0.02,
    "sphere_radius_m": 0.002,
    "drum_speed_rpm": 45.0,
    "startup_revolutions": 0.25,
    "measure_revolutions": 0.5,
    "snapshots_per_revolution": 8,
    "coarse_grain_factor": 1.0,
    "stiffness_scale": 0.01,
    "fill_round_time_s": 0.25,
    "static_friction_pp": 0.5,
    "rolling_friction_pp": 0.1,
    "static_friction_pw": 0.5,
    "rolling_friction_pw": 0.1,
}

# A tiny funnel: 160 rods of 20 and 30 mm through a 70 mm outlet 60 mm above the plate.
TINY_FUNNEL = {
    "shape": "rod",
    "rod_lengths_m": [0.02, 0.03],
    "rod_length_mass_fractions": [0.5, 0.5],
    "particle_count": 160,
    "funnel_outlet_diameter_m": 0.07,
    "funnel_top_diameter_m": 0.14,
    "funnel_outlet_height_m": 0.06,
    "stiffness_scale": 0.1,
    "restitution_pp": 0.2,
    "restitution_pw": 0.2,
    "rolling_friction_pp": 0.1,
}

# A bonded straw of 30 mm (9 spheres of 3.5 mm), shear as stiff as the normal direction.
STRAW = {"straw_length_m": 0.03, "bond_normal_stiffness_n_m3": 1e10, "bond_shear_stiffness_n_m3": 1e10}


def drum(tmp_path, name, **over):
    return simulate("drum", overrides=dict(TINY_DRUM, **over), run_dir=tmp_path / name)


def test_drum_angle_rises_with_static_and_rolling_friction_and_reports_sd(tmp_path):
    """The dynamic angle rises with static friction (0.1 -> 0.5) and rolling friction (0 -> 0.1);
    Fr = omega^2 R / g; sd over revolutions."""
    base = drum(tmp_path, "base", measure_revolutions=2.0, snapshots_per_revolution=4)
    slick = drum(tmp_path, "slick", static_friction_pp=0.1, static_friction_pw=0.1)
    free_rolling = drum(tmp_path, "free_rolling", rolling_friction_pp=0.0, rolling_friction_pw=0.0)
    angle = base["repose_angle_deg"]
    assert (slick["repose_angle_deg"] < angle - 3.0
            and free_rolling["repose_angle_deg"] < angle - 3.0), (slick, base, free_rolling)
    omega = 45.0 * 2 * math.pi / 60
    assert base["froude_number"] == pytest.approx(omega**2 * 0.03 / 9.81, rel=1e-9)
    assert not base["rolling_regime"] and any("rolling regime" in w for w in base["warnings"])
    assert len(base["revolution_angles_deg"]) == 2 and base["revolution_sd_deg"] is not None
    assert base["repose_angle_sd_deg"] > 0 and base["snapshots_measured"] >= 6
    assert abs(base["fill_level_measured"] - 0.5) < 0.1


def test_drum_that_loses_particles_while_turning_finishes_and_counts_them(tmp_path):
    """Very soft spheres (stiffness_scale 1e-4) flung at 150 rpm go through the drum's facets while it turns:
    the run finishes (it crashed reading the erased bodies), counts them in particles_lost, says so, and the
    snapshots keep every sphere (NaN once gone) with an angle still measured."""
    import numpy as np

    out = drum(tmp_path, "leaky", stiffness_scale=1e-4, drum_speed_rpm=150.0, restitution_pp=0.9, restitution_pw=0.9)
    assert out["stop_reason"] == "measured"
    assert out["particles_lost_rotating"] >= 1 and out["particles_lost"] >= out["particles_lost_rotating"]
    assert any("left the drum while it turned" in w for w in out["warnings"])
    with np.load(tmp_path / "leaky" / "drum_snapshots.npz") as snaps:
        positions, radii = snaps["positions"], snaps["radii"]
    gone = np.isnan(positions).any(axis=2).sum(axis=1)   # spheres gone, per snapshot: only ever more
    assert positions.shape[1] == radii.size and np.all(np.diff(gone) >= 0)
    assert 1 <= gone[-1] <= out["particles_lost_rotating"] and np.all(np.isfinite(radii))
    assert math.isfinite(out["dynamic_angle_deg"]) and out["snapshots_measured"] >= 1


def test_funnel_angle_rises_with_friction(tmp_path):
    """Rods through the funnel pile steeper with more friction."""
    low = simulate("funnel", overrides=dict(TINY_FUNNEL, static_friction_pp=0.3, static_friction_pw=0.3),
                   run_dir=tmp_path / "low")
    high = simulate("funnel", overrides=dict(TINY_FUNNEL, static_friction_pp=0.9, static_friction_pw=0.9),
                    run_dir=tmp_path / "high")
    assert not low["clogged"] and not high["clogged"]
    assert high["repose_angle_deg"] > low["repose_angle_deg"] + 5.0, (low, high)


def test_too_small_outlet_is_reported_as_clogged(tmp_path):
    """An outlet narrower than the rods are long clogs: reported as clogged, no angle."""
    out = simulate("funnel", overrides=dict(TINY_FUNNEL, funnel_outlet_diameter_m=0.015), run_dir=tmp_path / "clog")
    assert out["stop_reason"] == "clogged" and out["clogged"]
    assert out["repose_angle_deg"] is None and out["discharged_mass_fraction"] < 0.5
    assert any("clogged" in w for w in out["warnings"])


@pytest.mark.parametrize("sn", [1e9, 1e10])
def test_bonded_straw_bending_stiffness_matches_beam_theory(tmp_path, sn):
    """Cantilever under its own weight: EI from the tip deflection within 10 % of Sn * I * spacing."""
    out = simulate("bending", overrides=dict(STRAW, bond_normal_stiffness_n_m3=sn, bond_shear_stiffness_n_m3=sn),
                   run_dir=tmp_path / "b")
    assert out["stop_reason"] == "settled" and out["bonds_broken"] == 0
    assert out["bending_stiffness_measured_n_m2"] == pytest.approx(out["bending_stiffness_theory_n_m2"], rel=0.10)
    rb = 0.5714 * 0.00175
    assert out["bending_stiffness_theory_n_m2"] == pytest.approx(
        sn * math.pi * rb**4 / 4 * out_spacing(tmp_path / "b"), rel=1e-9)


def out_spacing(run_dir):
    import json

    return json.loads((run_dir / "result.json").read_text())["metrics"]["bond_spacing_m"]


def test_bond_breaks_when_its_strength_is_exceeded(tmp_path):
    """A strength below the clamp bond's stress breaks it (counted); above, no bond breaks."""
    tip = 2e-3  # N: the clamp bond then carries about 0.07 MPa
    strong = simulate("bending", overrides=dict(STRAW, tip_load_n=tip, bond_normal_strength_pa=1e6),
                      run_dir=tmp_path / "strong")
    stress = strong["clamp_bond_stress_theory_pa"]
    assert strong["bonds_broken"] == 0 and strong["bond_normal_stress_max_pa"] == pytest.approx(stress, rel=0.15)
    weak = simulate("bending", overrides=dict(STRAW, tip_load_n=tip, bond_normal_strength_pa=0.5 * stress),
                    run_dir=tmp_path / "weak")
    assert weak["stop_reason"] == "bond_broken" and weak["bonds_broken"] >= 1 and weak["bonds_total"] == 8
    assert weak["first_broken_bond"] == 0


def test_mixture_mass_fractions_match_the_request(tmp_path):
    """Three materials (spheres, rods, seed clusters) at 50/30/20 % by mass: generated within 2 %."""
    over = {
        "particle_count": 400,
        "mixture_mass_fractions": [0.5, 0.3, 0.2],
        "sphere_radius_m": 0.002,
        "size_ratio_min": 0.8,
        "size_ratio_max": 1.2,
        "m2_shape": "rod",
        "m2_sphere_radius_m": 0.0015,
        "m2_rod_lengths_m": [0.006, 0.012],
        "m2_rod_length_mass_fractions": [0.5, 0.5],
        "m2_density_kg_m3": 500.0,
        "m3_shape": "cluster",
        "m3_cluster_spheres": 6,
        "m3_cluster_length_m": 0.008,
        "m3_cluster_width_m": 0.004,
        "m3_cluster_thickness_m": 0.003,
        "m3_density_kg_m3": 1200.0,
        "max_sim_time_s": 0.02,
        "stiffness_scale": 0.1,
    }
    result = run_rig("funnel", resolve_params("funnel", overrides=over), tmp_path / "mix").result
    generated = result["metrics"]["mass_fractions_generated"]
    for want, got in zip([0.5, 0.3, 0.2], generated, strict=True):
        assert got == pytest.approx(want, rel=0.02), generated


def test_mixture_pairs_carry_their_own_coefficients_in_the_cylinder_lift(tmp_path):
    """Any rig takes a mixture: in a cylinder lift each of the five pairs carries its own coefficients."""
    over = {
        "particle_count": 70,
        "cylinder_radius_m": 0.025,
        "lift_speed_m_s": 0.1,
        "stiffness_scale": 0.1,
        "timestep_fraction": 0.6,
        "mixture_mass_fractions": [0.6, 0.4],
        "shape": "rod",
        "rod_lengths_m": [0.02],
        "m2_sphere_radius_m": 0.003,
        "static_friction_pp": 0.7, "rolling_friction_pp": 0.15,
        "static_friction_pw": 0.3, "rolling_friction_pw": 0.05,
        "m2_static_friction_pp": 0.4, "m2_rolling_friction_pp": 0.08,
        "m2_static_friction_pw": 0.2, "m2_rolling_friction_pw": 0.02,
        "m2_static_friction_m1": 0.55, "m2_rolling_friction_m1": 0.12,
    }  # fmt: skip
    pairs = run_rig("cylinder_lift", resolve_params("cylinder_lift", overrides=over),
                    tmp_path / "lift").metrics["contact_pairs"]
    expected = {"1-1": (0.7, 0.15), "1-2": (0.55, 0.12), "2-2": (0.4, 0.08), "1-w": (0.3, 0.05), "2-w": (0.2, 0.02)}
    for pair, (mu, mu_r) in expected.items():
        got = pairs[pair]
        assert got["contacts"] > 0, (pair, pairs)
        assert got["static_friction_min"] == pytest.approx(mu) and got["static_friction_max"] == pytest.approx(mu), pair
        assert (got["rolling_friction_min"] == pytest.approx(mu_r)
                and got["rolling_friction_max"] == pytest.approx(mu_r)), pair


def test_clump_time_step_follows_the_rods_inertia_and_leaves_spheres_alone(tmp_path):
    """timestep_basis = clump: rods of 5 touching spheres get the step factor of their rigid
    body (yade_scripts/timestep.py, computed here from the rod's geometry); single spheres
    keep YADE's P-wave step exactly."""
    from test_timestep import _rod, ts

    base = {"particle_count": 12, "cylinder_radius_m": 0.02, "stiffness_scale": 0.1, "timestep_fraction": 0.5,
            "max_sim_time_s": 0.002, "sphere_radius_m": 0.002}
    steps = {}
    for shape, extra in (("rod", {"shape": "rod", "rod_lengths_m": [0.02], "rod_length_mass_fractions": [1.0]}),
                         ("sphere", {"shape": "sphere", "size_ratio_min": 1.0, "size_ratio_max": 1.0})):
        for basis in ("sphere", "clump"):
            over = dict(base, timestep_basis=basis, **extra)
            run = run_rig("cylinder_lift", resolve_params("cylinder_lift", overrides=over),
                          tmp_path / f"{shape}_{basis}")
            steps[shape, basis] = run.result["timestep_s"]
    m, mass, inertia, xs = _rod(5)
    factor = ts.step_factor(m, ts.member_effective_mass(mass, inertia, [xs[-1], 0.0, 0.0], 1.0))
    assert factor > 1.2
    # YADE's clump mass and inertia come from a grid (clump_discretization 12): a few per cent
    assert steps["rod", "clump"] / steps["rod", "sphere"] == pytest.approx(factor, rel=0.04)
    assert steps["sphere", "clump"] == steps["sphere", "sphere"]


def test_elongation_candidate_rods_run_overlapping_and_parted(tmp_path):
    """The discrepancy library's elongation rod (three spheres spread over the rod, calib/discrepancy/effects.py)
    runs in YADE at aspect ratio 2 (spheres overlapping by half) and 4.5 (parted by 1.5 radii): three spheres per
    particle, YADE's clump mass from its grid within a few per cent of the template's volume times the density."""
    from calib.discrepancy.effects import EFFECTS

    elongation = EFFECTS["particle_elongation"]
    base = {"particle_count": 16, "cylinder_radius_m": 0.02, "stiffness_scale": 0.1, "max_sim_time_s": 0.01,
            "sphere_radius_m": 0.002, "size_ratio_min": 1.0, "size_ratio_max": 1.0}
    for aspect, parted in ((2.0, False), (4.5, True)):
        over = {**base, **elongation.rig_overrides({"aspect_ratio": aspect, "sphere_radius_m": 0.002}, None)}
        params = resolve_params("cylinder_lift", overrides=over)
        result = run_rig("cylinder_lift", params, tmp_path / f"aspect_{aspect}").result
        assert result["spheres"] == 3 * result["particles"] == 48, aspect
        if parted:  # the clump is three whole spheres
            sphere_mass = params["density_kg_m3"] * 4.0 / 3.0 * math.pi * 0.002**3
            assert result["metrics"]["total_mass_kg"] == pytest.approx(48 * sphere_mass, rel=0.05)
