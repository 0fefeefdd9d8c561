"""Each bundled study's calibration beside its paper's: runs, time, result and interval, factors.

    .venv/bin/python benchmarks/studies.py runs/rice_straw runs/cotton_drum [--thumbnails docs/img]

For every study folder a finished ``calib run`` left, it prints the runs the stages used, the
time (the stages' own "done in" seconds in the last pass ``campaign.log`` records, so the time of
an uninterrupted ``calib run``, and the runs' own YADE seconds), the validated mean of the chosen solution with
its 95 % interval (Student t over its repeats), its error against the target, whether that is
within 2 %, the screening's carried factors against the paper's significant ones, and the
response surface's adjusted and predicted R². The paper's figures are written below, each with
the table or sentence it comes from. ``--thumbnails DIR`` renders the page of each folder's
``report.pdf`` that holds its validation section to ``DIR/<study>-validation.png`` (poppler's
``pdftotext`` and ``pdftoppm``).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

from calib.intervals import t_half_width

#: what each paper reports for the bundled study of the same name
PAPERS: dict[str, dict] = {
    "rice_straw": {
        "citation": "liu2025",
        "significant": ("restitution_pp", "static_friction_pp", "rolling_friction_pp"),  # Table 4 (A, B, C)
        "validated": "31.73 (5 EDEM repeats, CV 2.03 %, 2.13 % error)",  # section "Validation"
    },
    "cotton_drum": {
        "citation": "residual_film",
        # Table 3: soil-soil static (T2) and rolling (T3) friction, residue-residue static friction (T5)
        "significant": ("static_friction_pp", "rolling_friction_pp", "m2_static_friction_pp"),
        "validated": "40.23 (sd 1.09, 2.64 % error)",  # its validation repeats
    },
    "leymus_funnel": {
        "citation": "leymus2025",
        # its Plackett-Burman: seed-seed static friction (B), seed-straw static (E) and dynamic (F) friction
        "significant": ("static_friction_pp", "m2_static_friction_m1", "m2_rolling_friction_m1"),
        "validated": "42.04 (2.14 % error)",
    },
    "soil": {
        "citation": "wheat_stubble",
        # Tables 2-3: soil rolling friction, soil-device static friction, soil static friction (and the
        # bond's normal stiffness, not a parameter of this rig)
        "significant": ("rolling_friction_pp", "static_friction_pw", "static_friction_pp"),
        "validated": "34.12 (3 repeats, 3.1 % error)",
    },
    "wheat_straw": {
        "citation": "wheat_stubble",
        # Tables 6 and 9: straw static friction (X4), device-straw restitution (X1) and rolling friction (X5)
        "significant": ("static_friction_pp", "restitution_pw", "rolling_friction_pw"),
        "validated": "31.73 (3 repeats, 1.45 % error)",  # section "Optimization and validation"
    },
}
PAPERS["rice_straw_sequential"] = PAPERS["rice_straw"]  # the same paper, calibrated sequentially

_DONE_IN = re.compile(r"INFO (\w+): .*\(done in ([0-9.]+) s\)")


def _json(path: Path) -> dict:
    return json.loads(path.read_text(encoding="utf-8"))


def _elapsed_s(log: Path) -> float:
    """The stages' "done in" seconds in the last pass ``campaign.log`` records (an uninterrupted run's time)."""
    if not log.is_file():
        return float("nan")
    lines = log.read_text(encoding="utf-8").splitlines()
    starts = [i for i, line in enumerate(lines) if " INFO campaign " in line]
    last = lines[starts[-1]:] if starts else lines
    return sum(float(m.group(2)) for m in map(_DONE_IN.search, last) if m)


def _yade_s(folder: Path, run_ids: set[str]) -> float:
    """The runs' own wall seconds (each run's ``result.json``)."""
    total = 0.0
    for run_id in run_ids:
        result = folder / "runs" / run_id / "result.json"
        if result.is_file():
            total += float(_json(result).get("wall_s") or 0.0)
    return total


def summarize(folder: Path) -> dict:
    """One study folder's figures (raises SystemExit naming what is missing)."""
    study = _json(folder / "study.json")
    name = study.get("study", {}).get("name") or folder.name
    decisions = {p.parent.name: _json(p) for p in sorted((folder / "stages").glob("*/decision.json"))}
    if "validation" not in decisions:
        raise SystemExit(f"studies: {folder}: no validation decision: run 'calib run' to the end first")
    run_ids = {r for d in decisions.values() for r in d.get("runs_used", [])}
    summary = _json(folder / "stages" / "validation" / "summary.json")
    chosen = next(s for s in summary["solutions"] if s["solution"] == decisions["validation"]["chosen"])
    half = t_half_width(chosen["sd"], chosen["n"]) if chosen["n"] > 1 else float("nan")
    target = summary["target"]
    fit = _json(folder / "stages" / "rsm" / "fit.json") if (folder / "stages" / "rsm" / "fit.json").is_file() else {}
    paper = PAPERS.get(name, {})
    carried = tuple(decisions.get("screening", {}).get("selected", ()))
    return {
        "study": name, "rig": study.get("rig", {}).get("name"), "fidelity": study.get("rig", {}).get("fidelity"),
        "runs": len(run_ids),
        "elapsed_s": _elapsed_s(folder / "campaign.log"), "yade_s": _yade_s(folder, run_ids),
        "target": target, "mean": chosen["mean"], "sd": chosen["sd"], "n": chosen["n"], "ci_half_width": half,
        "error_percent": 100.0 * abs(chosen["mean"] - target) / abs(target),
        "adj_r2": fit.get("adj_r2"), "pred_r2": fit.get("pred_r2"),
        "carried": carried, "paper_significant": tuple(paper.get("significant", ())),
        "paper": paper.get("citation", "?"), "paper_validated": paper.get("validated", "?"),
    }


def validation_page(pdf: Path) -> int | None:
    """The 1-based page of ``pdf`` whose text starts the validation section."""
    text = subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True, text=True, check=True).stdout
    for number, page in enumerate(text.split("\f"), start=1):
        if re.search(r"^\s*\d+\.\s+Validation\s*$", page, flags=re.MULTILINE):
            return number
    return None


def thumbnail(folder: Path, name: str, out_dir: Path) -> Path | None:
    pdf = folder / "report.pdf"
    page = validation_page(pdf) if pdf.is_file() else None
    if page is None:
        return None
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = out_dir / f"{name}-validation"
    subprocess.run(["pdftoppm", "-png", "-singlefile", "-f", str(page), "-l", str(page), "-scale-to", "420",
                    str(pdf), str(stem)], check=True)
    return stem.with_suffix(".png")


def _row(s: dict) -> str:
    same = set(s["carried"]) & set(s["paper_significant"])
    return (f"{s['study']:<16s} {s['rig']:<14s} {s['fidelity']:<6s} {s['runs']:>4d} {s['elapsed_s'] / 60:>7.1f} "
            f"{s['yade_s'] / 60:>7.1f} {s['target']:>7.2f} {s['mean']:>7.2f} ±{s['ci_half_width']:<5.2f} {s['n']:>3d} "
            f"{s['error_percent']:>6.2f} {'yes' if s['error_percent'] <= 2.0 else 'no':>4s} "
            f"{_num(s['adj_r2']):>6s} {_num(s['pred_r2']):>6s}  {len(same)}/{len(s['paper_significant'])}")


def _num(value) -> str:
    return "-" if value is None else f"{value:.2f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="study folders (runs/<study>/)")
    ap.add_argument("--thumbnails", type=Path, metavar="DIR", help="write each report's validation page as a PNG")
    args = ap.parse_args(argv)
    summaries = [summarize(f) for f in args.folders]
    print(f"{'study':<16s} {'rig':<14s} {'fid.':<6s} {'runs':>4s} {'min':>7s} {'YADE min':>7s} {'target':>7s} "
          f"{'mean':>7s} {'95% CI':<6s} {'n':>3s} {'err %':>6s} {'≤2%':>4s} {'adjR2':>6s} {'predR2':>6s}  paper's "
          "factors")
    for s in summaries:
        print(_row(s))
    for s in summaries:
        print(f"  {s['study']}: carried {', '.join(s['carried']) or '-'}; {s['paper']} found "
              f"{', '.join(s['paper_significant']) or '(not transcribed)'}; {s['paper']} validated "
              f"{s['paper_validated']}")
    if args.thumbnails:
        for folder, s in zip(args.folders, summaries, strict=True):
            png = thumbnail(folder, s["study"], args.thumbnails)
            print(f"  {s['study']}: {png or 'no report.pdf with a validation section'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
