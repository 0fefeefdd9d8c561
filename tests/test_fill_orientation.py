"""The fill's particle orientations (``yade_scripts/particles.py``, pure numpy): uniformly random
in 3-D, or lying nearly flat as straw poured and settled in layers would."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "yade_scripts"))
import particles as pm  # noqa: E402


def _tilts_deg(rotations):
    """Tilt from the horizontal of each rotation's image of the template's x axis (the rod's axis)."""
    return np.degrees(np.arcsin(np.abs([r[2, 0] for r in rotations])))


def test_lying_rotations_are_proper_and_tilt_the_rod_axis_by_the_asked_sd():
    """lying_rotation gives rotation matrices (orthonormal, det +1) whose rod axes tilt from the
    horizontal with the asked sd (|N(0, 10 deg)|: median 6.7 deg), at every yaw."""
    rng = np.random.default_rng(1)
    rots = [pm.lying_rotation(rng, 10.0) for _ in range(4000)]
    for r in rots[:50]:
        assert np.allclose(r @ r.T, np.eye(3), atol=1e-12) and math.isclose(np.linalg.det(r), 1.0)
    tilts = _tilts_deg(rots)
    assert abs(np.median(tilts) - 10.0 * 0.6745) < 0.4
    yaw = np.degrees(np.arctan2([r[1, 0] for r in rots], [r[0, 0] for r in rots]))
    assert np.histogram(yaw, bins=8, range=(-180, 180))[0].min() > 400  # every direction alike


def test_uniform_rotations_tilt_the_rod_axis_as_uniform_3d_directions_do():
    """random_rotation spreads the rod axis uniformly over the sphere: sin(tilt) is uniform on [0, 1]
    (median tilt 30 deg), far from a flat fill's."""
    rng = np.random.default_rng(2)
    tilts = _tilts_deg([pm.random_rotation(rng) for _ in range(4000)])
    assert abs(np.median(tilts) - 30.0) < 1.5


def test_a_flat_fill_places_rods_nearly_flat_inside_the_tube_without_overlap():
    """fill_cylinder with tilt_sd_deg: every rod within the tube's radius, no two spheres
    overlapping, the rods' axes nearly horizontal."""
    rng = np.random.default_rng(3)
    temps = [pm.rod_template(0.03, 0.00285, 2.0), pm.rod_template(0.05, 0.00285, 2.0)]
    items = [(0, 1.0)] * 20 + [(1, 1.0)] * 12
    placed, height = pm.fill_cylinder(temps, items, 0.04, 0.0, rng, start_height_m=0.05, tilt_sd_deg=5.0)
    pos = np.vstack([w for w, _ in placed])
    rad = np.concatenate([r for _, r in placed])
    assert (np.hypot(pos[:, 0], pos[:, 1]) + rad <= 0.04 + 1e-12).all() and (pos[:, 2] - rad >= -1e-12).all()
    owner = np.concatenate([[k] * len(r) for k, (_, r) in enumerate(placed)])
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    other = owner[:, None] != owner[None, :]
    assert (d[other] >= (rad[:, None] + rad[None, :])[other] - 1e-12).all()
    axes = [w[-1] - w[0] for w, _ in placed]
    tilts = np.degrees(np.arcsin([abs(a[2]) / np.linalg.norm(a) for a in axes]))
    assert np.median(tilts) < 6.0 and height >= 0.05
