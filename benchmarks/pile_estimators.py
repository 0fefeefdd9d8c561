"""Does a different angle estimator make simulated straw piles agree better between seeds?

    .venv/bin/python benchmarks/pile_estimators.py runs/bench/<stamp>/cylinder_lift/quick [DIR ...]

Each DIR holds one run folder per seed (as ``benchmarks/rig_speed.py`` writes them), each with
its ``particles.npz``. For every DIR the script prints the mean and the standard deviation over
the seeds of several estimators of the same piles (degrees):

- ``silhouette``: the rig's headline angle (:func:`calib.sim.pile_angle.silhouette_angle`, 12
  views, flanks fitted between 15 % and 85 % of the height);
- ``median_flank``: the median of its 24 flank angles instead of the mean;
- ``band_30_90``: the silhouette fitted between 30 % and 90 % of the height;
- ``views_36``: 36 views instead of 12;
- ``mean_profile``: one fit to the silhouette averaged over all views and both flanks;
- ``window``: each of the 24 flanks fitted on its straight window of maximal R² (as a
  photograph's flank, :func:`calib.measure.flanks.fit_straight_window`) instead of the band;
- ``radial``: the radial surface profile (:func:`calib.measure.profile_angle`, the rig's
  ``profile_angle_deg``).

If the piles were alike and only badly measured, a better estimator would shrink the sd; if
the sd stays, the piles themselves differ.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

from calib.measure import profile_angle
from calib.sim.pile_angle import silhouette_angle

ESTIMATORS = ("silhouette", "median_flank", "band_30_90", "views_36", "mean_profile", "window", "radial")


def mean_profile_angle_deg(positions_m: np.ndarray, radii_m: np.ndarray, n_views: int = 12,
                           band: tuple[float, float] = (0.15, 0.85)) -> float:
    """Flank angle of the silhouette averaged over ``n_views`` views and both flanks."""
    centre = np.average(positions_m[:, :2], axis=0, weights=radii_m**3)
    x, y = (positions_m[:, :2] - centre).T
    top = positions_m[:, 2] + radii_m - (positions_m[:, 2] - radii_m).min()
    width = 2.0 * float(np.median(radii_m))
    reach = float(np.hypot(x, y).max()) + width
    edges = np.arange(-reach, reach + width, width)
    centres = edges[:-1] + width / 2
    profiles = []
    for k in range(n_views):
        phi = np.pi * k / n_views
        u = x * np.cos(phi) + y * np.sin(phi)
        idx = np.clip(((u - edges[0]) / width).astype(int), 0, len(edges) - 2)
        h = np.zeros(len(edges) - 1)
        np.maximum.at(h, idx, top)
        profiles += [h, h[::-1]]
    h = np.mean(profiles, axis=0)
    peak = int(np.argmax(h))
    hs, us = h[peak + 1:], centres[peak + 1:]
    keep = (hs > band[0] * h[peak]) & (hs < band[1] * h[peak])
    slope = np.polyfit(us[keep], hs[keep], 1)[0]
    return float(np.degrees(np.arctan(abs(slope))))


def estimates(npz: Path) -> dict[str, float]:
    with np.load(npz) as data:
        pos, rad = data["positions"], data["radii"]
    base = silhouette_angle(pos, rad)
    return {
        "silhouette": base.repose_angle_deg,
        "median_flank": float(np.median(base.flank_angles_deg)),
        "band_30_90": silhouette_angle(pos, rad, band=(0.3, 0.9)).repose_angle_deg,
        "views_36": silhouette_angle(pos, rad, n_views=36).repose_angle_deg,
        "mean_profile": mean_profile_angle_deg(pos, rad),
        "window": silhouette_angle(pos, rad, flank_fit="window").repose_angle_deg,
        "radial": profile_angle(pos, rad).repose_angle_deg,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dirs", nargs="+", help="folders of run folders (one per seed)")
    args = ap.parse_args(argv)
    print(f"{'piles':60s} {'n':>2s}  " + "  ".join(f"{name:>14s}" for name in ESTIMATORS))
    for folder in args.dirs:
        files = sorted(Path(folder).glob("*/particles.npz"))
        if len(files) < 2:
            print(f"Error: {folder}: fewer than 2 runs with particles.npz", file=sys.stderr)
            return 1
        rows = [estimates(f) for f in files]
        cells = []
        for name in ESTIMATORS:
            values = [r[name] for r in rows]
            cells.append(f"{statistics.mean(values):5.1f} ± {statistics.stdev(values):4.1f}")
        print(f"{str(folder)[-60:]:60s} {len(rows):2d}  " + "  ".join(f"{c:>14s}" for c in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
