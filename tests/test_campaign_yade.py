"""A tiny real campaign in YADE: every stage, real cylinder-lift runs, a calibrated.json."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from calib.campaign import export_batch, load_study, run_campaign

ROOT = Path(__file__).resolve().parents[1]

STUDY = f"""
[study]
name = "tiny_rice_straw"
seed = 3

[material]
file = "{ROOT / 'data/materials/rice_straw.toml'}"

[rig]
name = "cylinder_lift"
fidelity = "quick"
timeout_s = 600

[fixed]
particle_count = 30
cylinder_radius_m = 0.025
rod_lengths_m = [0.02, 0.03]
rod_length_mass_fractions = [0.5, 0.5]
lift_speed_m_s = 0.1
stiffness_scale = 0.1

[target]
value = 30.0

[factors]
static_friction_pp = [0.3, 0.9]
rolling_friction_pp = [0.02, 0.15]

[screening]
design = "factorial"
min_factors = 2
max_factors = 2

[ascent]
enabled = false

[rsm]
design = "ccd"
ccd_kind = "face-centred"
center_points = 1

[validation]
solutions = 1
repeats = 2

[execution]
workers = 2
"""


@pytest.mark.yade
def test_tiny_real_campaign(tmp_path):
    """Two factors on a 30-rod cylinder lift: factorial, face-centred CCD (its corners reused), optimum, 2 repeats."""
    path = tmp_path / "tiny.toml"
    path.write_text(STUDY)
    calibrated = run_campaign(load_study(path), tmp_path / "out", progress=False)
    out = tmp_path / "out"
    for stage in ("screening", "ascent", "rsm", "optimize", "validation"):
        assert (out / "stages" / stage / "decision.json").is_file()
    provenance = calibrated["provenance"]
    assert provenance["dem_runs"] == 4 + 5 + 2  # the CCD's four corners are the factorial's runs
    assert provenance["yade_version"].startswith("20")
    for run in provenance["run_ids"]:
        result = json.loads((out / "runs" / run / "result.json").read_text())
        assert result["rig"] == "cylinder_lift" and result["params"]["particle_count"] == 30
    assert 0.3 <= calibrated["params"]["static_friction_pp"] <= 0.9
    assert 0 < calibrated["achieved"] < 90 and calibrated["relative_error_percent"] >= 0


@pytest.mark.yade
def test_export_batch_runs_in_yade_batch_and_the_campaign_reuses_them(tmp_path):
    """The exported screening table runs in YADE's own yade-batch (its generated batch_run.py starts the
    rig script of each line); the campaign then finds every run done and starts no YADE process."""
    path = tmp_path / "tiny.toml"
    path.write_text(STUDY)
    study, out = load_study(path), tmp_path / "out"
    table, count = export_batch(study, "screening", out)
    assert count == 4
    done = subprocess.run(["yade-batch", "--job-threads=1", "-j", "1", str(table),
                           str(table.parent / "batch_run.py")], cwd=tmp_path, capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    results = sorted((out / "runs").glob("*/result.json"))
    assert len(results) == 4 and all(json.loads(r.read_text())["rig"] == "cylinder_lift" for r in results)
    before = {r: r.stat().st_mtime_ns for r in results}
    assert run_campaign(study, out, progress=False, until="screening", backend="inline") is None
    assert (out / "stages" / "screening" / "decision.json").is_file()
    assert {r: r.stat().st_mtime_ns for r in sorted((out / "runs").glob("*/result.json"))} == before
