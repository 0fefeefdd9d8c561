"""A campaign of two tests at once (``[[tests]]``) on the fake lift and the fake drum."""

from __future__ import annotations

import html as htmllib
import json
import re
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

from calib.intervals import t_half_width
from calib.runs.fake_rig import true_dynamic_angle, true_repose_angle

EXAMPLE = Path(__file__).resolve().parents[1] / "data" / "studies" / "two_tests_fake.toml"


def calib(*argv) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "calib", *map(str, argv)], capture_output=True, text=True, timeout=600)


def run_chain_variant(folder: Path, name: str, sections: str, *, noise_sd_deg: float | None = None):
    """The example study's materials and tests run by the papers' chain (its ``[stages]`` replaced by
    ``sections``), as study ``name`` in ``folder``; the drum's noise set to ``noise_sd_deg`` if given.
    Returns the output folder and the finished process."""
    text = EXAMPLE.read_text().split("[stages]")[0].replace('"two_tests_fake"', f'"{name}"')
    if noise_sd_deg is not None:
        text = text.replace("fixed = { noise_sd_deg = 0.3 }", f"fixed = {{ noise_sd_deg = {noise_sd_deg} }}")
    study = folder / f"{name}.toml"
    study.write_text(text + sections)
    out = folder / "out"
    done = calib("run", study, "--out", out, "--workers", 1)
    assert done.returncode == 0, done.stderr
    return out, done


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    """``python -m calib run`` on the example two-test study (the sequential method)."""
    out = tmp_path_factory.mktemp("two") / "out"
    done = calib("run", EXAMPLE, "--out", out, "--workers", 1)
    assert done.returncode == 0, done.stderr
    return out, json.loads((out / "calibrated.json").read_text())


def test_every_point_runs_on_both_rigs(sequential):
    """Each search point and repeat is one lift run and one drum run; both targets are met."""
    out, calibrated = sequential
    rigs = [json.loads((d / "result.json").read_text())["rig"] for d in (out / "runs").iterdir()]
    assert rigs.count("fake_repose") == rigs.count("fake_drum") > 8
    tests = {t["name"]: t for t in calibrated["tests"]}
    assert set(tests) == {"fake_repose", "drum"}
    assert tests["drum"]["response"] == "dynamic_angle_deg" and len(tests["drum"]["run_ids"]) == 4
    for row in tests.values():
        assert row["relative_error_percent"] < 3.0 and row["error_in_sd"] < 2.0
    params = calibrated["rig_params"]
    assert abs(true_repose_angle(params) - 31.07) < 2 * 0.73
    assert abs(true_dynamic_angle(params) - 36.0) < 2 * 0.5


def test_the_drum_narrows_the_wall_friction_the_lift_leaves_free(sequential):
    """Shrinkage: static_friction_pw is open over most of its range with the lift alone, pinned with both."""
    out, _ = sequential
    first, both = json.loads((out / "stages" / "sequential" / "tests.json").read_text())["shrinkage"]
    assert first["tests"] == ["fake_repose"] and both["tests"] == ["fake_repose", "drum"]
    low1, high1 = first["ranges"]["static_friction_pw"]
    low2, high2 = both["ranges"]["static_friction_pw"]
    assert high1 - low1 > 0.5 * (0.9 - 0.2)  # the lift alone: more than half the range stays open
    assert high2 - low2 < 0.25 * (high1 - low1)  # the drum cuts it to a quarter or less
    assert 0.3 < low2 < high2 < 0.6  # about the 0.44 where the fake drum gives 36 deg
    assert both["region_fraction"] < 0.5 * first["region_fraction"]


def test_a_second_run_is_up_to_date(sequential):
    """The drum's runs are done on their own rig: a second ``calib run`` redoes nothing."""
    out, _ = sequential
    done = calib("run", EXAMPLE, "--out", out, "--workers", 1)
    assert done.returncode == 0, done.stderr
    assert "(up to date)" in done.stdout and "test drum (fake_drum): dynamic_angle_deg" in done.stdout


def _text(html: str) -> str:
    return " ".join(htmllib.unescape(re.sub(r"<[^>]+>", " ", html)).split())


def test_the_report_shows_each_test_and_the_narrowing(sequential, tmp_path):
    """``python -m calib report``: a Tests section, a row per test, the ranges with the lift alone and with both."""
    out, calibrated = sequential
    page = tmp_path / "report.html"
    done = calib("report", out, "--html", page)
    assert done.returncode == 0, done.stderr
    text = _text(page.read_text())
    section = text[text.index("Tests Each test"):]
    drum = next(t for t in calibrated["tests"] if t["name"] == "drum")
    assert f"drum fake_drum dynamic_angle_deg 36 ± 0.5 {drum['achieved']:.4g} 3" in section
    narrowing = json.loads((out / "stages" / "sequential" / "tests.json").read_text())["shrinkage"]
    (a1, b1), (a2, b2) = (step["ranges"]["static_friction_pw"] for step in narrowing)
    share = 100 * (b2 - a2) / (b1 - a1)
    assert f"static_friction_pw 0.2 – 0.9 {a1:.4g} – {b1:.4g} {a2:.4g} – {b2:.4g} {share:.0f} %" in section
    assert "with fake_repose + drum" in section


@pytest.fixture(scope="module")
def classic(tmp_path_factory):
    """The example two-test study run by the papers' chain (screening to validation)."""
    out, done = run_chain_variant(tmp_path_factory.mktemp("chain"), "two_tests_chain",
                                  "[rsm]\ncenter_points = 3\n\n[validation]\nsolutions = 3\nrepeats = 3\n")
    return out, json.loads((out / "calibrated.json").read_text()), done.stdout


def test_the_chain_runs_every_design_point_on_both_rigs(classic):
    """Screening and the Box-Behnken design run on both rigs; a surface (with its ANOVA) per test."""
    out, _, stdout = classic
    rsm = out / "stages" / "rsm"
    lift, drum = (json.loads((rsm / name).read_text()) for name in ("fit.json", "fit-drum.json"))
    assert lift["response"] == "repose_angle_deg" and drum["response"] == "dynamic_angle_deg"
    assert len((rsm / "design-drum.csv").read_text().splitlines()) == len((rsm / "design.csv").read_text().splitlines())
    assert {r["source"] for r in drum["anova"]} >= {"Model", "Residual"}
    assert drum["r2"] > 0.95
    screening = json.loads((out / "stages" / "screening" / "decision.json").read_text())
    # the drum's dominant factor leads the ranking though the lift barely sees it
    assert screening["selected"][0] == "static_friction_pw"
    assert screening["scores"]["static_friction_pw"] > 2 * screening["effects_by_test"]["fake_repose"][
        "static_friction_pw"] / 0.73
    assert "ascent: skipped" in stdout


def test_the_screening_p_is_corrected_for_testing_on_two_rigs(classic):
    """A factor's p over two tests is twice the smaller of its two p values (Bonferroni), at most 1."""
    out, _, _ = classic
    screening = json.loads((out / "stages" / "screening" / "decision.json").read_text())
    by_test = screening["p_values_by_test"]
    for term, p in screening["p_values"].items():
        if term.startswith("dummy"):
            continue
        smallest = min(by_test[name][term] for name in by_test)
        assert p == pytest.approx(min(1.0, 2 * smallest))
    assert "Bonferroni" in screening["ranking_rule"]


def test_the_chain_meets_both_targets_and_the_drum_narrows_the_box(classic):
    """The joint optimum, validated on both rigs, meets both targets; the surfaces' ±2 sd box shrinks for
    static_friction_pw."""
    out, calibrated, _ = classic
    tests = {t["name"]: t for t in calibrated["tests"]}
    assert tests["fake_repose"]["error_in_sd"] < 1.5 and tests["drum"]["error_in_sd"] < 1.5
    params = calibrated["rig_params"]
    assert abs(true_dynamic_angle(params) - 36.0) < 2 * 0.5 and abs(true_repose_angle(params) - 31.07) < 2 * 0.73
    first, both = json.loads((out / "stages" / "rsm" / "tests.json").read_text())["narrowing"]
    low1, high1 = first["ranges"]["static_friction_pw"]
    low2, high2 = both["ranges"]["static_friction_pw"]
    assert high1 - low1 > 0.9 * (0.9 - 0.2)  # the lift's ±2 sd box leaves the wall friction free
    assert high2 - low2 < 0.4 * (high1 - low1)
    assert both["fraction"] < 0.5 * first["fraction"]
    solutions = json.loads((out / "stages" / "optimize" / "solutions.json").read_text())
    assert solutions[0]["objective"] == min(s["objective"] for s in solutions) < 0.01


def test_the_chain_report_has_the_tests_section(classic, tmp_path):
    out, _, _ = classic
    page = tmp_path / "report.html"
    done = calib("report", out, "--html", page)
    assert done.returncode == 0, done.stderr
    text = _text(page.read_text())
    assert "with fake_repose + drum" in text and "drum fake_drum dynamic_angle_deg 36 ± 0.5" in text


def test_the_chosen_solution_is_repeated_on_every_rig_until_each_interval_is_narrow(tmp_path):
    """With ``ci_half_width_deg`` the chosen solution is repeated on both rigs, a batch at a time, until the
    95 % interval of each test's mean is at most that wide (or max_repeats): both tests end with the same
    number of repeats, each within the width asked."""
    out, _ = run_chain_variant(tmp_path, "two_tests_precise",
                               "[rsm]\ncenter_points = 3\n\n[validation]\nsolutions = 2\nrepeats = 2\n"
                               "ci_half_width_deg = 0.45\nmax_repeats = 12\n")
    record = json.loads((out / "stages" / "validation" / "tests.json").read_text())
    rows = {row["name"]: row for row in record["tests"]}
    n = rows["fake_repose"]["n"]
    assert 2 < n <= 12 and rows["drum"]["n"] == n and len(rows["drum"]["values"]) == n
    summary = json.loads((out / "stages" / "validation" / "summary.json").read_text())
    chosen = next(s for s in summary["solutions"] if s["solution"] == summary["chosen"])
    assert chosen["n"] == n and chosen["ci_half_width"] <= 0.45
    drum = rows["drum"]["values"]
    assert t_half_width(statistics.stdev(drum), len(drum)) <= 0.45 + 1e-9


def test_the_noisier_rig_sets_the_copies_of_the_design_for_precision(tmp_path):
    """With ``[rsm] se_target_deg`` each copy of the design runs on both rigs, each test's pure error comes
    from its own runs, and the noisier drum (sd 0.9 against the lift's 0.3) sets the copies run."""
    out, _ = run_chain_variant(tmp_path, "two_tests_replicated",
                               "[rsm]\ncenter_points = 1\nreplicates = 2\nse_target_deg = 0.45\nmax_replicates = 6\n\n"
                               "[validation]\nsolutions = 1\nrepeats = 2\n", noise_sd_deg=0.9)
    record = json.loads((out / "stages" / "rsm" / "decision.json").read_text())["replication"]
    by_test = record["by_test"]
    assert set(by_test) == {"fake_repose", "drum"} and record["test"] == "drum"
    assert by_test["drum"]["pure_error_sd"] > 2 * by_test["fake_repose"]["pure_error_sd"]
    assert by_test["drum"]["replicates_needed"] > by_test["fake_repose"]["replicates_needed"]
    assert record["replicates"] >= min(by_test["drum"]["replicates_needed"], 6) > 2
    design = (out / "stages" / "rsm" / "design.csv").read_text().splitlines()
    assert len((out / "stages" / "rsm" / "design-drum.csv").read_text().splitlines()) == len(design)
    assert len(design) - 1 == record["runs"]
