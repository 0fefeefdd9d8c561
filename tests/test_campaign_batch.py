"""`calib export-batch`: a stage's runs as a yade-batch table, picked up by the next `calib run`."""

from __future__ import annotations

import ast
import json
import shlex
from pathlib import Path

import pytest
from campaign_helpers import fake_study_text, write_study

from calib.campaign import export_batch, load_study
from calib.cli import main
from calib.errors import CalibError, StudyError

STUDIES = Path(__file__).resolve().parents[1] / "data" / "studies"


def test_screening_table_lists_every_run_with_its_params(tmp_path, capsys):
    """The screening table has one line per Plackett-Burman run, each with a params.json in its run folder."""
    assert main(["export-batch", str(STUDIES / "rice_straw.toml"), "screening", "--out", str(tmp_path)]) == 0
    assert "yade-batch --job-threads=1 -j 2" in capsys.readouterr().out
    lines = [ln for ln in (tmp_path / "batch/screening/table.txt").read_text().splitlines() if not ln.startswith("#")]
    header, rows = lines[0].split(), [shlex.split(ln) for ln in lines[1:]]
    assert header[:3] == ["description", "run_dir", "rig_script"] and len(rows) == 12
    study = load_study(STUDIES / "rice_straw.toml")
    for row in rows:
        params = json.loads((Path(row[1]) / "params.json").read_text())
        assert params["particle_count"] > 0 and Path(row[1]).name in row[0]
        assert Path(row[2]).name == "cylinder_lift.py" and Path(row[2]).is_file()
        assert [params[n] for n in study.factor_names] == [float(v) for v in row[3:]]


def test_batch_script_stays_inside_yade(tmp_path):
    """The generated YADE script imports only the standard library and yade, and names the rig script."""
    export_batch(load_study(STUDIES / "rice_straw.toml"), "screening", tmp_path)
    source = (tmp_path / "batch/screening/batch_run.py").read_text()
    tree = ast.parse(source)
    modules = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert modules <= {"os", "sys", "yade"} and "table.rig_script" in source


def test_later_stage_needs_earlier_results(tmp_path):
    """Exporting the ascent before screening has results is a clear error."""
    with pytest.raises(CalibError, match="depend on earlier stages"):
        export_batch(load_study(STUDIES / "rice_straw.toml"), "ascent", tmp_path)


def test_fake_rig_has_nothing_for_yade_batch(tmp_path):
    """A study on the fake rig cannot be exported: there is no YADE script to run."""
    with pytest.raises(StudyError, match="has no YADE script"):
        export_batch(load_study(write_study(tmp_path, fake_study_text())), "screening", tmp_path / "out")


_TWO_TESTS = """
[study]
name = "lift_and_drum"
seed = 5

[material]
file = "{material}"

[rig]
name = "cylinder_lift"
fidelity = "quick"

[target]
response = "repose_angle_deg"
value = 31.0
sd = 0.7

[[tests]]
name = "drum"
rig = {{ name = "drum", fidelity = "quick" }}
target = {{ response = "dynamic_angle_deg", value = 36.0, sd = 0.5 }}

[factors]
static_friction_pp = {{ low = 0.3, high = 0.8 }}
rolling_friction_pp = {{ low = 0.01, high = 0.2 }}
restitution_pp = {{ low = 0.2, high = 0.6 }}
"""


def test_two_tests_list_every_point_on_each_rig(tmp_path):
    """A study of a lift and a drum exports each screening point twice, once per rig, each line naming its
    rig's script, the drum's labels ending in its test name; the two runs of a point differ only by rig."""
    material = STUDIES.parent / "materials" / "rice_straw.toml"
    study_file = tmp_path / "two.toml"
    study_file.write_text(_TWO_TESTS.format(material=material))
    table, count = export_batch(load_study(study_file), "screening", tmp_path / "out")
    lines = [ln for ln in table.read_text().splitlines() if not ln.startswith("#")]
    rows = [shlex.split(ln) for ln in lines[1:]]
    scripts = [Path(r[2]).name for r in rows]
    assert count == len(rows) == 2 * scripts.count("drum.py") and set(scripts) == {"cylinder_lift.py", "drum.py"}
    lift = {r[0].rsplit(".", 1)[0]: r for r in rows if r[2].endswith("cylinder_lift.py")}
    drum = {r[0].rsplit(".", 1)[0]: r for r in rows if r[2].endswith("drum.py")}
    assert set(drum) == {f"{label}-drum" for label in lift}
    for label, row in lift.items():
        assert drum[f"{label}-drum"][3:] == row[3:] and drum[f"{label}-drum"][1] != row[1]
        assert "drum_diameter_m" in json.loads((Path(drum[f"{label}-drum"][1]) / "params.json").read_text())


def test_two_tests_reading_one_run_list_it_once(tmp_path):
    """Two tests on the same rig and params (the pile's angle and its height) share each run: the table
    lists it once, so two yade-batch jobs never write one result.json."""
    material = STUDIES.parent / "materials" / "rice_straw.toml"
    text = _TWO_TESTS.format(material=material).replace(
        'rig = { name = "drum", fidelity = "quick" }', 'rig = { name = "cylinder_lift", fidelity = "quick" }').replace(
        'response = "dynamic_angle_deg", value = 36.0', 'response = "pile_height_m", value = 0.03')
    study_file = tmp_path / "two.toml"
    study_file.write_text(text)
    table, count = export_batch(load_study(study_file), "screening", tmp_path / "out")
    rows = [shlex.split(ln) for ln in table.read_text().splitlines()[2:]]
    assert count == len(rows) == len({r[1] for r in rows}) == 12


def test_a_space_in_the_study_folder_is_refused_before_anything_is_written(tmp_path):
    """yade-batch splits table lines on white space: a study folder with a space is a one-line error, and
    no folder is made."""
    out = tmp_path / "my study"
    with pytest.raises(StudyError, match="space in its path"):
        export_batch(load_study(STUDIES / "rice_straw.toml"), "screening", out)
    assert not out.exists()
