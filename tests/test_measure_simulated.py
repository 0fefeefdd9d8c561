"""Simulated piles: rendering, the direct profile measurement, their agreement, NPZ files."""

from __future__ import annotations

import numpy as np
import pytest

from calib.errors import MeasureError
from calib.measure import (
    SimulatedPile,
    load_pile_npz,
    measure_pile_image,
    measure_simulated_pile,
    pile_render_scale,
    profile_angle,
    render_pile,
    synthetic_sphere_pile,
)

#: (spheres, flank angle) of the piles on which the two measurements must agree.
AGREEMENT_PILES = [(2000, 26.0), (2500, 35.0), (3000, 43.0)]


@pytest.fixture(scope="module")
def piles():
    """Synthetic sphere piles of known slope, one per entry of AGREEMENT_PILES."""
    return [
        synthetic_sphere_pile(rng=40 + i, n_spheres=n, angle_deg=a)
        for i, (n, a) in enumerate(AGREEMENT_PILES)
    ]


def test_rendered_view_and_particle_profile_agree_within_one_degree(piles):
    """The rendered side view measured as a photo and the direct profile agree within 1°."""
    for pile, (_, angle) in zip(piles, AGREEMENT_PILES, strict=True):
        both = measure_simulated_pile(pile)
        assert abs(both.difference_deg) < 1.0
        assert both.image.repose_angle_deg == pytest.approx(angle, abs=1.5)
        assert both.profile.repose_angle_deg == pytest.approx(angle, abs=1.5)
        assert not any("differ" in warning for warning in both.warnings)


def test_small_pile_is_measured_with_crest_and_toe_left_out():
    """A 300-sphere pile, mostly crest and toe, still gives sensible angles both ways."""
    pile = synthetic_sphere_pile(rng=7, n_spheres=300, angle_deg=32.0)
    both = measure_simulated_pile(pile)
    for result in (both.image, both.profile):
        assert result.repose_angle_deg == pytest.approx(32.0, abs=3.0)
        for flank in (result.left, result.right):
            assert flank.window[0] >= 0.1 and flank.window[1] <= 0.9
    assert both.profile.height_m == pytest.approx(both.image.height_m, rel=0.15)


def test_direct_profile_result_is_in_metres(piles):
    """The direct result is a PileResult in metres, with the same keys as an image result."""
    pile = piles[1]
    result = profile_angle(pile.positions, pile.radii)
    assert result.method == "profile"
    assert result.height_px is None
    top = float(np.max(pile.positions[:, 2] + pile.radii))
    assert result.height_m == pytest.approx(top, rel=0.1)
    left_r, right_r = result.boundary_points[0, 0], result.boundary_points[-1, 0]
    assert left_r < 0 < right_r
    data = result.to_dict()
    for key in ("repose_angle_deg", "left_angle_deg", "right_angle_deg", "left_r2", "right_r2"):
        assert data[key] is not None


def test_axis_is_found_wherever_the_pile_stands(piles):
    """Moving the pile in plan view, or giving its axis, does not change the direct angle."""
    pile = piles[0]
    reference = profile_angle(pile.positions, pile.radii).repose_angle_deg
    moved = pile.positions + np.array([0.31, -0.12, 0.0])
    assert profile_angle(moved, pile.radii).repose_angle_deg == pytest.approx(reference, abs=1e-6)
    given = profile_angle(moved, pile.radii, axis_center_xy=(0.31, -0.12)).repose_angle_deg
    assert given == pytest.approx(reference, abs=0.5)


def test_pile_on_a_raised_plate_is_measured_from_its_bottom(piles):
    """A pile standing on a plate at z = 0.2 m gives the same angles as one on z = 0."""
    pile = piles[0]
    raised = pile.positions + np.array([0.0, 0.0, 0.2])
    assert profile_angle(raised, pile.radii).repose_angle_deg == pytest.approx(
        profile_angle(pile.positions, pile.radii).repose_angle_deg, abs=1e-6
    )


def test_render_is_an_orthographic_side_view():
    """A sphere is drawn as a disc of its radius at its horizontal position and height."""
    positions = np.array([[x, 0.0, 0.01] for x in np.linspace(-0.1, 0.1, 25)])
    positions[12, 2] = 0.05
    radii = np.full(25, 0.01)
    scale = 2000.0
    image = render_pile(positions, radii, px_per_m=scale, image_size=(640, 480))
    plate_row = 0.8 * 480
    column = int(round(320 + positions[12, 0] * scale))
    dark = np.flatnonzero(image[:, column, 1] < 128)
    top = dark.min()
    assert top == pytest.approx(plate_row - (0.05 + 0.01) * scale, abs=1.5)
    side = render_pile(
        positions[:, [1, 0, 2]], radii, view_axis="x", px_per_m=scale, image_size=(640, 480)
    )
    assert np.array_equal(side, image)


def test_render_scale_fits_the_pile(piles):
    """The automatic scale keeps the pile inside the image with room for the plate."""
    pile = piles[2]
    scale = pile_render_scale(pile.positions, pile.radii)
    image = render_pile(pile.positions, pile.radii)
    assert image.shape == (720, 1280, 3)
    width = np.ptp(pile.positions[:, 0]) + 2 * pile.radii.max()
    assert width * scale <= 0.8 * 1280 + 1
    assert measure_pile_image(image).base_tilt_deg == pytest.approx(0.0, abs=0.05)


def test_npz_file_round_trip(tmp_path, piles):
    """A rig's NPZ file is read and measured like the pile itself."""
    pile = piles[0]
    path = tmp_path / "pile.npz"
    np.savez(
        path,
        positions=pile.positions,
        radii=pile.radii,
        clump_ids=pile.clump_ids,
        material_ids=pile.material_ids,
    )
    loaded = load_pile_npz(path)
    assert loaded.n_particles == pile.n_particles
    assert np.array_equal(loaded.clump_ids, pile.clump_ids)
    assert measure_simulated_pile(path).to_dict()["profile_angle_deg"] == pytest.approx(
        measure_simulated_pile(pile).profile.repose_angle_deg, abs=1e-3
    )


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"not a zip", "not a readable NPZ"),
        ({"positions": np.zeros((30, 3))}, "lacks radii"),
        ({"positions": np.zeros((30, 2)), "radii": np.ones(30)}, "N x 3"),
        ({"positions": np.zeros((5, 3)), "radii": np.ones(5)}, "too few"),
        ({"positions": np.zeros((30, 3)), "radii": -np.ones(30)}, "positive"),
    ],
)
def test_bad_npz_files_raise(tmp_path, content, message):
    """Broken or incomplete particle files raise MeasureError naming the file."""
    path = tmp_path / "bad.npz"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        np.savez(path, **content)
    with pytest.raises(MeasureError, match=message) as caught:
        load_pile_npz(path)
    assert str(path) in str(caught.value)


def test_flat_layer_is_not_a_pile():
    """Spheres lying in one layer have no flanks: the direct measurement refuses them."""
    grid = np.stack(np.meshgrid(np.arange(20), np.arange(20)), axis=-1).reshape(-1, 2) * 0.004
    positions = np.column_stack([grid, np.full(len(grid), 0.002)])
    with pytest.raises(MeasureError, match="no pile shape"):
        profile_angle(positions, np.full(len(grid), 0.002))


def test_clump_ids_must_match_the_spheres():
    """Ids of another length than the radii are refused."""
    with pytest.raises(MeasureError, match="clump_ids"):
        SimulatedPile(np.zeros((30, 3)), np.ones(30), clump_ids=np.arange(5))


def test_a_pile_with_grains_spread_over_the_plate_is_framed_whole(piles):
    """A skirt of grains touching the pile, reaching farther than its outermost 0.5 %, stays in the frame.

    A frame of the 0.5-99.5 % extent left the skirt running into the image border, and the photo
    method refused the pile as "cut by the border" (as it did 13 of 20 side views of quick
    rice-straw piles).
    """
    pile = piles[1]
    reach, grain = 0.5 * np.ptp(pile.positions[:, 0]), pile.radii.max()
    # 10 overlapping grains a side on the plate from the toe out to 1.5 half-widths, a few of
    # them with a second grain on top (26 grains: 1 % of the spheres)
    row = np.linspace(reach, 1.5 * reach, 10)
    x = np.concatenate([-row, row, -row[1::3], row[1::3]])
    z = np.concatenate([np.full(20, grain), np.full(6, 3.0 * grain)])
    spread = SimulatedPile(
        positions=np.vstack([pile.positions, np.column_stack([x, np.zeros(x.size), z])]),
        radii=np.concatenate([pile.radii, np.full(x.size, grain)]),
    )
    both = measure_simulated_pile(spread)
    assert both.image.repose_angle_deg == pytest.approx(35.0, abs=1.5)
