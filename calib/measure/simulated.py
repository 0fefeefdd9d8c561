"""Simulated piles: reading a rig's particle file and measuring it both ways.

A pile rig writes its final particles as an NPZ file with ``positions`` (N x 3, metres, z
up), ``radii`` (N, metres) and, for clumps and mixtures, ``clump_ids`` and ``material_ids``.
:func:`measure_simulated_pile` renders the side view and measures it with the same function as
a photograph, measures the particle positions directly, and reports both with their
difference, so a calibration compares a simulated pile with a photographed one by the same
yardstick.
"""

from __future__ import annotations

import math
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np

from calib.errors import MeasureError
from calib.measure.pile_image import measure_pile_image
from calib.measure.profile import profile_angle
from calib.measure.render import check_particles, pile_render_scale, render_pile
from calib.measure.results import PileResult

__all__ = ["SimulatedPile", "SimulatedPileMeasurement", "load_pile_npz", "measure_simulated_pile"]


@dataclass(frozen=True)
class SimulatedPile:
    """The particles of a simulated pile (SI units, z up)."""

    positions: np.ndarray = field(repr=False)
    radii: np.ndarray = field(repr=False)
    clump_ids: np.ndarray | None = field(default=None, repr=False)
    material_ids: np.ndarray | None = field(default=None, repr=False)
    source: str = "particles"

    def __post_init__(self) -> None:
        positions, radii = check_particles(self.positions, self.radii, self.source)
        object.__setattr__(self, "positions", positions)
        object.__setattr__(self, "radii", radii)
        for name in ("clump_ids", "material_ids"):
            ids = getattr(self, name)
            if ids is not None and np.shape(ids) != radii.shape:
                raise MeasureError(
                    f"{self.source}: {name} must hold {radii.size} values, got shape {np.shape(ids)}"
                )
            if ids is not None and np.asarray(ids).dtype.kind not in "iu":
                raise MeasureError(
                    f"{self.source}: {name} must be whole numbers, got values of type {np.asarray(ids).dtype}"
                )

    @property
    def n_particles(self) -> int:
        """Number of spheres (clump members counted one by one)."""
        return int(self.radii.size)


def load_pile_npz(path: str | os.PathLike) -> SimulatedPile:
    """Read a pile rig's NPZ file (``positions``, ``radii``, optional ``clump_ids``, ``material_ids``).

    Raises
    ------
    MeasureError
        Missing file, not an NPZ archive, missing keys or bad arrays.
    """
    path = Path(path)
    if not path.is_file():
        raise MeasureError(f"{path}: file not found")
    try:
        with np.load(path, allow_pickle=False) as archive:
            missing = [key for key in ("positions", "radii") if key not in archive.files]
            if missing:
                raise MeasureError(
                    f"{path}: NPZ file lacks {', '.join(missing)} (has {', '.join(archive.files) or 'nothing'})"
                )
            arrays = {
                key: archive[key]
                for key in ("positions", "radii", "clump_ids", "material_ids")
                if key in archive.files
            }
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise MeasureError(f"{path}: not a readable NPZ file ({exc})") from exc
    return SimulatedPile(source=str(path), **arrays)


@dataclass(frozen=True)
class SimulatedPileMeasurement:
    """A simulated pile measured on its rendered side view and directly on its particles.

    Attributes
    ----------
    image : PileResult
        The rendered side view measured by :func:`calib.measure.measure_pile_image`, heights
        in metres through the render scale. This is the number to compare with a photograph.
    profile : PileResult
        The direct measurement from particle positions (:func:`calib.measure.profile_angle`).
    rendering : ndarray
        The rendered side view (BGR), for the overlay.
    px_per_m : float
        Scale of the rendering.
    """

    image: PileResult
    profile: PileResult
    rendering: np.ndarray = field(repr=False)
    px_per_m: float

    @property
    def repose_angle_deg(self) -> float:
        """The angle of repose of the rendered side view (the photograph's yardstick)."""
        return self.image.repose_angle_deg

    @property
    def difference_deg(self) -> float:
        """Rendered-view angle minus direct angle."""
        return self.image.repose_angle_deg - self.profile.repose_angle_deg

    @property
    def warnings(self) -> tuple[str, ...]:
        """Warnings of both measurements, and their disagreement beyond 1°."""
        extra = ()
        if abs(self.difference_deg) > 1.0:
            extra = (f"side view and particle profile differ by {self.difference_deg:+.2f}°",)
        return self.image.warnings + tuple(f"profile: {w}" for w in self.profile.warnings) + extra

    def to_dict(self) -> dict:
        """The image measurement's dictionary, plus ``profile`` and ``difference_deg``."""
        out = self.image.to_dict()
        out["method"] = "rendered side view"
        out["px_per_m"] = round(self.px_per_m, 3)
        out["profile"] = self.profile.to_dict()
        out["profile_angle_deg"] = out["profile"]["repose_angle_deg"]
        out["difference_deg"] = round(self.difference_deg, 4)
        out["warnings"] = list(self.warnings)
        return out

    def summary(self) -> str:
        """One line: the side-view angle, the direct angle and their difference."""
        return (
            f"{self.image.summary()}; particle profile {self.profile.repose_angle_deg:.2f}° "
            f"(difference {self.difference_deg:+.2f}°)"
        )


def measure_simulated_pile(
    pile: SimulatedPile | str | os.PathLike,
    *,
    view_axis: Literal["x", "y"] = "y",
    image_size: tuple[int, int] = (1280, 720),
    n_bins: int | None = None,
) -> SimulatedPileMeasurement:
    """Render a simulated pile's side view, measure it like a photo, and measure it directly.

    Parameters
    ----------
    pile : SimulatedPile or path to an NPZ file
    view_axis : {"y", "x"}
        The camera looks along this axis.
    image_size : (width, height)
        Size of the rendering, as a photograph's.
    n_bins : int, optional
        Radial bins of the direct measurement.

    Examples
    --------
    >>> from calib.measure.synthetic_spheres import synthetic_sphere_pile
    >>> both = measure_simulated_pile(synthetic_sphere_pile(rng=4, n_spheres=2000, angle_deg=35.0))
    >>> abs(both.difference_deg) < 1.0
    True
    """
    if not isinstance(pile, SimulatedPile):
        pile = load_pile_npz(pile)
    base = float(np.min(pile.positions[:, 2] - pile.radii))
    px_per_m = pile_render_scale(
        pile.positions, pile.radii, view_axis=view_axis, image_size=image_size, base_z=base
    )
    rendering = render_pile(
        pile.positions,
        pile.radii,
        view_axis=view_axis,
        px_per_m=px_per_m,
        image_size=image_size,
        base_z=base,
    )
    image_result = measure_pile_image(
        rendering, px_per_mm=px_per_m / 1000.0, source=pile.source, min_points=20
    )
    profile_result = profile_angle(
        pile.positions,
        pile.radii,
        view_axis=view_axis,
        base_z=base,
        n_bins=n_bins,
        source=pile.source,
    )
    if not math.isfinite(image_result.repose_angle_deg):
        raise MeasureError(f"{pile.source}: the rendered side view could not be measured")
    return SimulatedPileMeasurement(image_result, profile_result, rendering, px_per_m)
