"""The report of a study run by the sequential method: one section for the search, numbers from its files."""

from __future__ import annotations

import json
import subprocess

import pytest
from test_campaign_sequential import sequential_text

from calib.campaign import load_study, run_campaign
from calib.cli import main


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("seqreport")
    (folder / "study.toml").write_text(sequential_text())
    out = folder / "out"
    run_campaign(load_study(folder / "study.toml"), out, backend="inline")
    assert main(["report", str(out)]) == 0
    text = subprocess.run(["pdftotext", "-layout", str(out / "report.pdf"), "-"], check=True, capture_output=True,
                          text=True).stdout
    return out, text


def test_sequential_section_replaces_the_chain(report):
    """No screening, ascent, response-surface sections: the search, its region and identification."""
    _, text = report
    assert "3. Sequential calibration" in text and "4. Calibrated parameters" in text
    for absent in ("Plackett", "Steepest ascent", "Box-Behnken"):
        assert absent not in text
    assert "What the measurement identifies" in text and "Validation repeats at the recommended point" in text


def test_sequential_numbers_equal_the_result_file(report):
    out, text = report
    result = json.loads((out / "stages/sequential/result.json").read_text())
    for ident in result["region"]["identification"]:
        rows = [ln for ln in text.splitlines() if ln.strip().startswith(ident["factor"] + " ") and "identified" in ln]
        assert any(ident["verdict"] in r and f"{ident['median']:.4g}" in r for r in rows)
    mean = result["validation"]["mean"]["repose_angle_deg"]
    assert f"{mean:.4g}" in text
