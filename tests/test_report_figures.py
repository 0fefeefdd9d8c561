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
