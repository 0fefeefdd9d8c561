"""Synthetic piles for the measurement tests (no YADE)."""

from __future__ import annotations

import numpy as np


def cone(angle_deg, n=30000, radius=0.1, rng=None, r_sphere=0.002):
    """Sphere centres filling a cone of ``angle_deg`` and base ``radius`` (m) on the plate z = 0, and their radii:
    ``n`` points drawn over the base square, those inside the circle kept."""
    rng = np.random.default_rng(rng)
    xy = rng.uniform(-radius, radius, (n, 2))
    d = np.hypot(*xy.T)
    xy = xy[d < radius]
    d = d[d < radius]
    z = rng.uniform(0, 1, len(d)) * (radius - d) * np.tan(np.radians(angle_deg))
    return np.column_stack([xy, z + r_sphere]), np.full(len(d), r_sphere)
