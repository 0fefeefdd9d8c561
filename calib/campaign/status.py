"""``calib status STUDY``: per stage, its state and its runs (done, failed, running).

A stage is ``done`` (its decision is current), ``stale`` (its decision is there but its
inputs or outputs changed since: the next ``calib run`` redoes it), ``running`` (runs
recorded, no decision yet) or ``pending``. The run counts come from the index; a run left
``running`` by a killed campaign whose result is there counts as done.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from calib.campaign.layout import StudyLayout
from calib.campaign.records import input_hashes, read_json, stage_is_current
from calib.errors import CalibError, StudyError

__all__ = ["campaign_status", "format_status", "open_study"]


def open_study(target: str | Path):
    """A study folder or a study file -> (Study, StudyLayout); the folder must exist."""
    from calib.campaign.pipeline import study_dir_for
    from calib.campaign.study_file import load_study, study_from_mapping

    target = Path(target)
    if target.is_dir():
        layout = StudyLayout(target)
        if not layout.is_study():
            raise StudyError(f"{target}: not a study folder (no study.json); give a study file or run 'calib run' first")
        study = study_from_mapping(read_json(layout.study_json), Path("/"), source=str(layout.study_json),
                                   input_hashes=read_json(layout.study_json).get("resolved", {}).get("input_hashes"))
        return study, layout
    study = load_study(target)
    layout = StudyLayout(study_dir_for(study))
    if layout.is_study():  # the measured target (photos) is in study.json
        data = read_json(layout.study_json)
        value = data.get("target", {}).get("value")
        if study.target.photos and value is not None:
            study = study.with_target_value(value, data["target"].get("sd"))
    return study, layout


def campaign_status(target: str | Path) -> dict[str, Any]:
    """The status of a study as a dict (``stages``: one entry per stage, in order)."""
    from calib.campaign.backends import InlineBackend
    from calib.campaign.executor import RunContext
    from calib.campaign.stages import pipeline_for
    from calib.campaign.store import RunStore

    study, layout = open_study(target)
    counts: dict[str, dict[str, int]] = {}
    walls: dict[str, float] = {}
    if layout.index.is_file():
        with RunStore(layout.index, readonly=True) as store:
            counts = store.counts()
            for row in store.rows():
                walls[row["stage"]] = walls.get(row["stage"], 0.0) + (row["wall_s"] or 0.0)
    ctx = RunContext(study, layout, None, InlineBackend(), None)
    stages = []
    for module in pipeline_for(study):
        stage = module.STAGE
        decision_path = layout.decision(stage)
        runs = counts.get(stage, {})
        if decision_path.is_file():
            try:
                current = stage_is_current(layout, stage, input_hashes(layout, study, stage, module.inputs(ctx)))
            except CalibError:
                current = False
            state = "done" if current else "stale"
            decision = read_json(decision_path).get("decision", "")
        else:
            state, decision = ("running" if runs else "pending"), ""
        stages.append({"stage": stage, "state": state, "decision": decision, "runs": runs,
                       "wall_s": round(walls.get(stage, 0.0), 1)})
    out = {"study": study.name, "folder": str(layout.root), "rig": study.rig.name, "stages": stages,
           "calibrated": layout.calibrated.is_file()}
    if layout.calibrated.is_file():
        cal = read_json(layout.calibrated)
        out["result"] = {"params": cal["params"], "achieved": cal["achieved"],
                         "relative_error_percent": cal["relative_error_percent"]}
    return out


def format_status(status: dict[str, Any]) -> str:
    """The status as a table."""
    lines = [f"study {status['study']} ({status['rig']}) in {status['folder']}", "",
             f"{'stage':<11s} {'state':<8s} {'done':>5s} {'failed':>6s} {'running':>7s} {'wall s':>8s}  decision"]
    for s in status["stages"]:
        r = s["runs"]
        running = r.get("running", 0) + r.get("interrupted", 0)
        lines.append(f"{s['stage']:<11s} {s['state']:<8s} {r.get('done', 0):>5d} {r.get('failed', 0):>6d} "
                     f"{running:>7d} {s['wall_s']:>8.1f}  {s['decision']}")
    if "result" in status:
        res = status["result"]
        params = ", ".join(f"{k} = {v:.4g}" for k, v in res["params"].items())
        lines += ["", f"calibrated: {params}", f"achieved {res['achieved']:.3f} ({res['relative_error_percent']:.2f}% from target)"]
    else:
        lines += ["", "not calibrated yet (calib run STUDY.toml continues where it stopped)"]
    return "\n".join(lines)
