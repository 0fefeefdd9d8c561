"""The report's figures label what they plot (no rendering of the whole report)."""

from __future__ import annotations

from pathlib import Path

from calib.report import figures
from calib.report.files import Table


def test_the_validation_plot_labels_its_axis_with_the_response_not_the_last_solution(tmp_path, monkeypatch):
    """The loop over solutions once reused the name of the axis label: the y axis read '3'."""
    saved = []
    monkeypatch.setattr(figures, "_save", lambda figure, path: saved.append(figure) or Path(path))
    rows = tuple({"solution": s, "repeat": r, "response": v}
                 for s, r, v in (("1", "1", "28.2"), ("1", "2", "31.0"), ("3", "1", "25.3")))
    repeats = Table(tmp_path / "repeats.csv", ("solution", "repeat", "response"), rows)
    figures.draw_validation(repeats, "response", "angle of repose (deg)", 31.07, 0.73, tmp_path / "v.png")
    axes = saved[0].axes[0]
    assert axes.get_ylabel() == "angle of repose (deg)"
    assert [t.get_text() for t in axes.get_xticklabels()] == ["solution 1", "solution 3"]


def test_the_simulated_pile_states_its_view_the_runs_response_and_the_profile_apart(tmp_path):
    """One rendered side view is not the run's response: the picture gives the three figures apart.

    The report used to title a straw pile "angle of repose 19.53°" (its one side view) beside a
    table giving the run 28.21°, with the overlay's own labels too small to read.
    """
    import numpy as np

    from calib.measure import (
        measure_pile_image,
        pile_render_scale,
        profile_angle,
        render_pile,
        synthetic_sphere_pile,
    )
    from calib.report.piles import (
        _turned,
        pile_comparison,
        representative_view_deg,
        simulated_picture,
    )

    pile = synthetic_sphere_pile(rng=5, n_spheres=600, angle_deg=30.0)
    particles = {"positions": pile.positions, "radii": pile.radii}
    picture = simulated_picture(particles, None, "Simulated: run abc", ("repose_angle_deg", 28.21))
    turned = _turned(pile.positions, representative_view_deg(pile.positions, pile.radii, 28.21))
    base = float(np.min(pile.positions[:, 2] - pile.radii))
    scale = pile_render_scale(turned, pile.radii, image_size=(1280, 720), base_z=base)
    view = measure_pile_image(render_pile(turned, pile.radii, px_per_m=scale, image_size=(1280, 720),
                                          base_z=base), px_per_mm=scale / 1000.0, min_points=20)
    assert picture.subtitle.startswith("side view at ")
    assert f"closest to the run's mean) as a photograph: {view.repose_angle_deg:.2f}°" in picture.subtitle
    assert "the run's repose_angle_deg: 28.21° (silhouettes from 12 directions)" in picture.note
    profile = profile_angle(pile.positions, pile.radii, base_z=base)
    assert f"radial profile of the particles (profile_angle_deg): {profile.repose_angle_deg:.2f}°" in picture.note
    assert pile_comparison(None, picture, tmp_path / "piles.png").is_file()
    # without a known response the picture still names the view and the profile
    assert "the run's" not in simulated_picture(particles, None, "Simulated", None).note


def test_the_view_shown_is_the_one_that_reads_the_runs_mean():
    """An oval heap, steep across x and gentle across y: the view is chosen by the angle it must show."""
    import numpy as np

    from calib.measure import synthetic_sphere_pile
    from calib.report.piles import representative_view_deg
    from calib.sim.pile_angle import silhouette_angle

    pile = synthetic_sphere_pile(rng=2, n_spheres=1500, angle_deg=40.0)
    oval = pile.positions * np.array([1.0, 2.0, 1.0])  # the y flanks half as steep
    steep = silhouette_angle(oval, pile.radii, n_views=1).repose_angle_deg
    gentle = silhouette_angle(oval[:, [1, 0, 2]], pile.radii, n_views=1).repose_angle_deg
    assert steep > gentle + 10
    assert representative_view_deg(oval, pile.radii, steep, flank_fit="band") == 0.0
    assert representative_view_deg(oval, pile.radii, gentle, flank_fit="band") == 90.0
