"""The angle of repose measured directly on particle positions (no image).

The pile's surface profile is read in radial bins around its axis, separately for the two
halves seen as the left and right flanks of a side view (x below and above the axis when the
camera looks along y). In each radial bin the half-annulus is cut into cells about two
particle diameters long; the surface height of the bin is the 90th percentile over its cells
of the highest sphere top in each cell. Cells of equal size make the shortfall of "the highest
top" below the true surface the same in every bin, so it does not tilt the profile; taking
an upper percentile rather than the maximum ignores a sphere perched on the surface, and
rather than the median, cells that happen to hold only buried spheres. Each flank is then
fitted like a photographed one (:func:`calib.measure.flanks.fit_straight_window`): crest and
toe left out by the window of maximal R² (at least half the height long).
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from calib.errors import MeasureError
from calib.measure.flanks import FlankLine, fit_straight_window
from calib.measure.pile_image import flank_warnings
from calib.measure.render import check_particles
from calib.measure.results import FlankFit, PileResult
from calib.measure.sources import check_min_r2

__all__ = ["pile_axis_xy", "profile_angle", "surface_profile"]

#: Length of an azimuthal cell along its bin, in mean particle diameters.
CELL_DIAMETERS = 2.0
#: Percentile of the cells' highest tops taken as a bin's surface height.
SURFACE_PERCENTILE = 90.0


def pile_axis_xy(positions_m: np.ndarray, radii_m: np.ndarray) -> tuple[float, float]:
    """The pile's vertical axis: the volume-weighted centroid of the particles in plan view."""
    weights = np.asarray(radii_m, dtype=float) ** 3
    centre = np.average(np.asarray(positions_m, dtype=float)[:, :2], axis=0, weights=weights)
    return float(centre[0]), float(centre[1])


def surface_profile(
    radial_m: np.ndarray,
    azimuth_rad: np.ndarray,
    top_m: np.ndarray,
    *,
    bin_edges_m: np.ndarray,
    cell_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Surface height in each radial bin of one half of a pile.

    Parameters
    ----------
    radial_m, azimuth_rad, top_m : ndarray, shape (n,)
        Distance from the axis, azimuth (within the half, any origin) and sphere-top height
        above the base of each particle.
    bin_edges_m : ndarray
        Radial bin edges.
    cell_m : float
        Arc length of one azimuthal cell.

    Returns
    -------
    centres_m, heights_m : ndarray
        Bin centres and surface heights, for the bins holding particles.
    """
    centres, heights = [], []
    bins = np.digitize(radial_m, bin_edges_m) - 1
    for index in range(bin_edges_m.size - 1):
        members = bins == index
        if not members.any():
            continue
        r_mid = 0.5 * (bin_edges_m[index] + bin_edges_m[index + 1])
        n_cells = max(1, int(round(math.pi * r_mid / cell_m)))
        span = np.ptp(azimuth_rad[members]) if members.sum() > 1 else 0.0
        cell = np.minimum(
            (
                (azimuth_rad[members] - azimuth_rad[members].min()) / max(span, 1e-12) * n_cells
            ).astype(int),
            n_cells - 1,
        )
        tops = top_m[members]
        highest = np.full(n_cells, -np.inf)
        np.maximum.at(highest, cell, tops)
        centres.append(r_mid)
        heights.append(float(np.percentile(highest[np.isfinite(highest)], SURFACE_PERCENTILE)))
    return np.array(centres), np.array(heights)


def _flank_fit(line: FlankLine, sign: float) -> FlankFit:
    # the fit ran on u = -r; back to signed radial distance (left negative, right positive)
    u0, u1 = line.u_range
    h0, h1 = line.intercept + line.slope * u0, line.intercept + line.slope * u1
    return FlankFit(
        angle_deg=abs(line.angle_deg),
        r2=line.r2,
        n_points=line.n_points,
        segment=((sign * -u0, h0), (sign * -u1, h1)),
        window=line.window,
    )


def profile_angle(
    positions_m: np.ndarray,
    radii_m: np.ndarray,
    *,
    axis_center_xy: tuple[float, float] | None = None,
    n_bins: int | None = None,
    view_axis: Literal["x", "y"] = "y",
    base_z: float | None = None,
    min_r2: float = 0.9,
    min_points: int = 5,
    source: str = "particles",
) -> PileResult:
    """Measure the angle of repose directly from particle positions and radii.

    Parameters
    ----------
    positions_m : ndarray, shape (n, 3)
        Sphere or clump-member centres in metres, z up.
    radii_m : ndarray, shape (n,)
        Radii in metres.
    axis_center_xy : (x, y), optional
        The pile axis; default :func:`pile_axis_xy`.
    n_bins : int, optional
        Radial bins per half; default about two per mean particle diameter, 12 to 80.
    view_axis : {"y", "x"}
        The side view whose left and right flanks are reported (as :func:`render_pile`).
    base_z : float, optional
        Height of the plate; default the lowest sphere bottom.
    min_r2, min_points
        Below these a flank fit gets a warning (bins, not pixels, so fewer points).
    source : str
        Name used in errors and in the result.

    Returns
    -------
    PileResult
        ``method == "profile"``; boundary points and segments are (signed radial distance,
        height) in metres, left flank at negative distances.

    Raises
    ------
    MeasureError
        Bad arrays, or no pile shape (a flat layer, a heap without flanks).

    Examples
    --------
    >>> from calib.measure.synthetic_spheres import synthetic_sphere_pile
    >>> pile = synthetic_sphere_pile(rng=1, n_spheres=1500, angle_deg=30.0)
    >>> abs(profile_angle(pile.positions, pile.radii).repose_angle_deg - 30.0) < 2.0
    True
    """
    check_min_r2(min_r2, source)
    positions, radii = check_particles(positions_m, radii_m, source)
    if view_axis not in ("x", "y"):
        raise ValueError(f"view_axis must be 'x' or 'y', got {view_axis!r}")
    cx, cy = (
        pile_axis_xy(positions, radii)
        if axis_center_xy is None
        else (float(v) for v in axis_center_xy)
    )
    base = float(np.min(positions[:, 2] - radii)) if base_z is None else float(base_z)
    dx, dy = positions[:, 0] - cx, positions[:, 1] - cy
    radial = np.hypot(dx, dy)
    top = positions[:, 2] + radii - base
    across, depth = (dx, dy) if view_axis == "y" else (dy, -dx)
    diameter = 2.0 * float(np.mean(radii))
    extent = float(np.percentile(radial, 99.5)) + diameter
    if n_bins is None:
        n_bins = int(np.clip(round(2.0 * extent / diameter), 12, 80))
    if n_bins < 4:
        raise ValueError(f"n_bins must be at least 4, got {n_bins}")
    edges = np.linspace(0.0, extent, n_bins + 1)
    halves = {}
    for name, members in (("left", across < 0), ("right", across >= 0)):
        azimuth = np.arctan2(depth[members], np.abs(across[members]))
        halves[name] = surface_profile(
            radial[members],
            azimuth,
            top[members],
            bin_edges_m=edges,
            cell_m=CELL_DIAMETERS * diameter,
        )
    crest = max(float(np.max(h)) if h.size else 0.0 for _, h in halves.values())
    if crest < 3.0 * diameter:
        raise MeasureError(
            f"{source}: no pile shape (the particles lie in a layer {crest * 1000:.1f} mm high)"
        )
    fits, outline, widths = {}, [], []
    for name, sign in (("left", -1.0), ("right", 1.0)):
        centres, heights = halves[name]
        if centres.size < 4:
            raise MeasureError(
                f"{source}: the {name} half of the pile holds too few particles to measure"
            )
        order = np.argsort(-centres)
        u, h = -centres[order], heights[order]
        line = fit_straight_window(u, h, crest_height=crest, min_points=3, smoothing=3)
        fits[name] = _flank_fit(line, sign)
        outline.append(np.column_stack([sign * centres, heights]))
        raised = centres[heights > 0.02 * crest]
        widths.append(float(raised.max()) + 0.5 * (edges[1] - edges[0]) if raised.size else 0.0)
    warnings = flank_warnings(fits["left"], fits["right"], min_r2=min_r2, min_points=min_points)
    points = np.vstack(outline)
    points = points[np.argsort(points[:, 0])]
    return PileResult(
        left=fits["left"],
        right=fits["right"],
        method="profile",
        boundary_points=points,
        base_line=((-widths[0], 0.0), (widths[1], 0.0)),
        height_m=crest,
        base_width_m=widths[0] + widths[1],
        warnings=tuple(warnings),
        source=source,
    )
