"""The multi-view silhouette angle of simulated piles (no YADE needed)."""

from __future__ import annotations

import numpy as np
import pytest

from calib.errors import MeasureError
from calib.sim.pile_angle import silhouette_angle


def cone(angle_deg, n=30000, radius=0.1, rng=None, r_sphere=0.002):
    rng = np.random.default_rng(rng)
    xy = rng.uniform(-radius, radius, (n, 2))
    d = np.hypot(*xy.T)
    xy = xy[d < radius]
    d = d[d < radius]
    z = rng.uniform(0, 1, len(d)) * (radius - d) * np.tan(np.radians(angle_deg))
    return np.column_stack([xy, z + r_sphere]), np.full(len(d), r_sphere)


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
    with pytest.raises(MeasureError, match=r"no pile shape\): the pile is 4\.0 mm high, 1\.0 sphere diameters .*raise particle_count"):
        silhouette_angle(pos, np.full(2000, 0.002))
