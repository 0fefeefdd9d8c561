"""The multi-view silhouette angle of simulated piles (no YADE needed)."""

from __future__ import annotations

import numpy as np
import pytest
from pile_helpers import cone

from calib.errors import MeasureError
from calib.sim.pile_angle import silhouette_angle


@pytest.mark.parametrize("angle", [20.0, 31.07, 45.0])
def test_cone_angle_is_recovered(angle):
    """A cone of spheres gives its own angle within 1.5 degrees, from every view alike."""
    pos, rad = cone(angle, rng=3)
    result = silhouette_angle(pos, rad)
    assert result.repose_angle_deg == pytest.approx(angle, abs=1.5)
    assert result.flank_sd_deg < 2.0
    assert len(result.flank_angles_deg) == 2 * result.n_views


def test_the_measurement_ignores_where_the_pile_stands():
    """Shifting the pile on the plate or raising the plate changes nothing."""
    pos, rad = cone(35.0, rng=4)
    a = silhouette_angle(pos, rad).repose_angle_deg
    b = silhouette_angle(pos + [0.3, -0.2, 0.05], rad).repose_angle_deg
    assert a == pytest.approx(b, abs=1e-9)


def test_a_flat_layer_is_not_a_pile():
    """A layer without flanks is an error, not an angle."""
    rng = np.random.default_rng(5)
    pos = np.column_stack([rng.uniform(-0.1, 0.1, (2000, 2)), np.full(2000, 0.002)])
    with pytest.raises(MeasureError, match=r"no pile shape\): the pile is 4\.0 mm high, 1\.0 sphere diameters "
                                           r".*raise particle_count"):
        silhouette_angle(pos, np.full(2000, 0.002))


def skirted_cone(angle_deg, rng=6, skirt_to_m=0.14):
    """A cone of 2 mm spheres 60 mm across with a skirt of 3 mm spheres spread on the plate around it."""
    pos, rad = cone(angle_deg, radius=0.06, rng=rng)
    rng = np.random.default_rng(rng)
    r = np.sqrt(rng.uniform(0.06**2, skirt_to_m**2, 1500))
    phi = rng.uniform(0, 2 * np.pi, r.size)
    skirt = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.full(r.size, 0.003)])
    return np.vstack([pos, skirt]), np.concatenate([rad, np.full(r.size, 0.003)])


def test_the_window_fit_leaves_out_a_skirt_on_the_plate_and_the_band_does_not():
    """Grains spread over the plate beyond the toe (a sphere pile's skirt) are not the flank.

    The skirt stands 6 mm high, above the band's 15 % of the 38 mm crest, so the band fit runs
    through it and reads the pile some 15 degrees too flat (wheat_stubble's soil at quick: 13.7 deg by
    the band, 29.1 deg by the window); the window of maximal R², as on a photograph, does not.
    """
    pos, rad = skirted_cone(32.0)
    window = silhouette_angle(pos, rad, flank_fit="window")
    band = silhouette_angle(pos, rad, flank_fit="band")
    assert window.repose_angle_deg == pytest.approx(32.0, abs=2.0)
    assert band.repose_angle_deg < 25.0
    assert np.median(window.flank_r2) > 0.9 > np.median(band.flank_r2)


@pytest.mark.parametrize("angle", [20.0, 31.07, 45.0])
def test_both_fits_agree_on_a_clean_cone(angle):
    pos, rad = cone(angle, rng=3)
    assert silhouette_angle(pos, rad, flank_fit="window").repose_angle_deg == pytest.approx(angle, abs=1.5)


def test_an_unknown_flank_fit_is_refused():
    pos, rad = cone(30.0, rng=3)
    with pytest.raises(ValueError, match="flank_fit must be 'band' or 'window'"):
        silhouette_angle(pos, rad, flank_fit="median")


def _lift_run(tmp_path, params):
    """A finished cylinder-lift run holding the skirted cone (no YADE: its result.json as a rig writes it)."""
    from calib.sim.runner import RunResult

    pos, rad = skirted_cone(32.0)
    np.savez(tmp_path / "particles.npz", positions=pos, radii=rad, clump_ids=np.full(rad.size, -1),
             material_ids=np.zeros(rad.size, dtype=np.int64))
    return RunResult(tmp_path, {"params": params, "metrics": {"pile_height_m": 0.04},
                                "raw": {"particles_npz": "particles.npz"}})


def test_the_lift_reads_its_headline_angle_with_the_runs_flank_fit(tmp_path):
    """repose_angle_deg follows the run's pile_flank_fit: window by default, band when pinned or
    when the run predates the parameter (the hidden-effect cases' cached values were read so)."""
    from calib.sim.analysis import rig_figures
    from calib.sim.params import resolve_params

    assert resolve_params("cylinder_lift")["pile_flank_fit"] == "window"
    window = rig_figures("cylinder_lift", _lift_run(tmp_path, {"pile_flank_fit": "window"}))
    band = rig_figures("cylinder_lift", _lift_run(tmp_path, {"pile_flank_fit": "band"}))
    older = rig_figures("cylinder_lift", _lift_run(tmp_path, {}))
    assert window["repose_angle_deg"] == pytest.approx(32.0, abs=2.0) and window["pile_flank_fit"] == "window"
    assert band["repose_angle_deg"] < 25.0 and band["pile_flank_fit"] == "band"
    assert older["repose_angle_deg"] == band["repose_angle_deg"]
    assert any("pile_flank_fit window" in w for w in band["warnings"])


def test_an_unknown_pile_flank_fit_is_refused_before_yade_starts():
    from calib.errors import ParamError
    from calib.sim.params import resolve_params

    with pytest.raises(ParamError, match="pile_flank_fit"):
        resolve_params("cylinder_lift", overrides={"pile_flank_fit": "median"})
