"""Runs lost on every attempt and runs cached one by one (docs/discrepancy.md), without YADE.

A fake rig run stands behind :class:`YadeConditionModel` (the YADE rig's ``run``), a flaky stand-in
behind the whole workflow.
"""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from calib.discrepancy import yade_model
from calib.discrepancy.case import load_case
from calib.discrepancy.evaluate import CachedModel, predict
from calib.discrepancy.model import Condition, DiscrepancyError, LostRun, Request
from calib.discrepancy.standin import StandinModel, write_case
from calib.discrepancy.workflow import diagnose
from calib.discrepancy.yade_model import YadeConditionModel
from calib.errors import SimulationError
from calib.runs.rigs import YadeRig

COHESION = {"static_friction": 0.45, "restitution": 0.4, "surface_energy_per_moisture_j_m2_pct": 0.0008}
A, B = Condition("drum_a", "drum", {"drum_speed_rpm": 6.0}), Condition("drum_b", "drum", {"drum_speed_rpm": 12.0})
SEED_OFFSET_DEG = {0: 0.0, 1: 3.0, 2: -1.0}


class _Scripted:
    """Angle = 10 x friction + speed + a fixed offset per seed; ``lose`` lists the (condition, seed, friction) to
    lose."""

    observables = ("dynamic_angle_deg",)

    def __init__(self, lose=()):
        self.lose = set(lose)

    def evaluate(self, requests):
        out = []
        for r in requests:
            if (r.condition.id, r.seed, r.params["static_friction"]) in self.lose:
                out.append(LostRun(f"run {r.condition.id}/{r.seed}: diverged"))
            else:
                value = (10 * r.params["static_friction"] + r.condition.variables["drum_speed_rpm"]
                         + SEED_OFFSET_DEG[r.seed])
                out.append({"dynamic_angle_deg": value})
        return out


def test_a_seed_lost_at_one_point_is_left_out_at_every_point_of_the_batch():
    """Seed 1 lost at drum_a at the second point: drum_a's means use seed 0 at both points (their difference
    is exactly the friction's, paired), drum_b keeps both seeds, and drum_a's one-seed standard error is the
    point's pooled seed scatter (drum_b's), not zero."""
    points = [{"static_friction": 0.5}, {"static_friction": 0.6}]
    full = predict(_Scripted(), points, [A, B], [0, 1])
    lossy = predict(_Scripted(lose={("drum_a", 1, 0.6)}), points, [A, B], [0, 1])
    key_a, key_b = ("drum_a", "dynamic_angle_deg"), ("drum_b", "dynamic_angle_deg")
    assert lossy[0].mean[key_a] == pytest.approx(5.0 + 6.0) and lossy[1].mean[key_a] == pytest.approx(6.0 + 6.0)
    assert lossy[1].mean[key_a] - lossy[0].mean[key_a] == pytest.approx(1.0, abs=1e-12)
    for p in (0, 1):
        assert (lossy[p].mean[key_b] == full[p].mean[key_b]
                and lossy[p].standard_error[key_b] == full[p].standard_error[key_b])
        assert lossy[p].standard_error[key_a] == pytest.approx(np.std([0.0, 3.0], ddof=1))
        assert lossy[p].seeds == 2


def test_seeds_lost_crosswise_keep_each_points_own():
    """Seed 0 lost at the first point and seed 1 at the second (no seed common to both): each point keeps its own."""
    points = [{"static_friction": 0.5}, {"static_friction": 0.6}]
    lossy = predict(_Scripted(lose={("drum_a", 0, 0.5), ("drum_a", 1, 0.6)}), points, [A, B], [0, 1])
    assert lossy[0].mean[("drum_a", "dynamic_angle_deg")] == pytest.approx(5.0 + 6.0 + 3.0)
    assert lossy[1].mean[("drum_a", "dynamic_angle_deg")] == pytest.approx(6.0 + 6.0)


def test_a_condition_with_no_run_left_stops_and_names_the_run():
    """Both seeds of drum_a lost at one point: no mean can be formed there; the error names the condition,
    the point, how many runs were lost and why."""
    lose = {("drum_a", 0, 0.6), ("drum_a", 1, 0.6)}
    with pytest.raises(DiscrepancyError) as info:
        predict(_Scripted(lose=lose), [{"static_friction": 0.5}, {"static_friction": 0.6}], [A, B], [0, 1])
    assert str(info.value) == ("condition drum_a (drum): every run at static_friction = 0.6 failed on every attempt "
                               "(2 of 8 model runs of this batch were lost), so its mean cannot be formed and the "
                               "workflow stops here; first: seed 0: run drum_a/0: diverged")


class _Flaky(StandinModel):
    """The stand-in, losing the first request that matches ``condition`` and ``seed`` (one run of one batch)."""

    def __init__(self, condition: str, seed: int):
        super().__init__()
        self.target, self.lost = (condition, seed), []

    def evaluate(self, requests):
        out = super().evaluate(requests)
        for i, r in enumerate(requests):
            if not self.lost and (r.condition.id, r.seed) == self.target:
                self.lost.append(r)
                out[i] = LostRun(f"the drum run of condition {r.condition.id} failed on all 2 attempt(s): "
                                 f"seed {r.seed}: RunError: yade exited with 1 (run runs/drum/abc)")
        return out


def test_the_workflow_goes_on_without_a_lost_run_and_says_so(tmp_path):
    """One run of the base calibration's first batch lost: the diagnosis still names the hidden cohesion, prints
    one line for the lost run as it happens, records it, and lists it in the summary; the cache keeps none of it."""
    directory = write_case(tmp_path / "c", COHESION, seed=1)
    case = load_case(directory)
    model, lines = _Flaky("drum_m10_r6", case.seed + 1), []
    d = diagnose(case, model, cache_dir=tmp_path / "cache", report=lines.append)
    assert len(model.lost) == 1 and d.chosen_name == "liquid_bridge_cohesion"
    assert len(lines) == 1 and lines[0].startswith("lost run: condition drum_m10_r6 (drum), seed 2, at ")
    assert "yade exited with 1 (run runs/drum/abc); going on without it where its condition has other seeds" in lines[0]
    record = d.to_dict()["lost_runs"]
    assert [(r["condition"], r["seed"]) for r in record] == [("drum_m10_r6", 2)]
    assert record[0]["params"] == dict(sorted(model.lost[0].params.items()))
    assert ("lost run (left out where its condition had other seeds): condition drum_m10_r6 (drum), seed 2"
            in d.summary())
    # the lost request is not cached: a re-run asks the model for it (then for what its answer changes)
    again = StandinModel()
    second = diagnose(case, again, cache_dir=tmp_path / "cache")
    assert second.evaluations >= 1 and second.to_dict()["lost_runs"] == []


def test_counts_print_model_runs_apart_from_cache_hits(tmp_path):
    """The first diagnosis runs every request (none from cache); the second runs none and reads them all; the
    summary prints both counts for the base calibration and the whole workflow."""
    directory = write_case(tmp_path / "c", COHESION, seed=1)
    first = diagnose(load_case(directory), StandinModel(), cache_dir=tmp_path / "cache")
    second = diagnose(load_case(directory), StandinModel(), cache_dir=tmp_path / "cache")
    runs = first.base_counts["model_runs"]
    assert runs > 0 and first.base_counts["from_cache"] == 0
    assert second.base_counts == {"model_runs": 0, "from_cache": first.base.evaluations}
    assert f"(chi2 = {first.base.chi2:.4g}, {runs} model runs, 0 from cache)" in first.summary()
    assert f", 0 model runs, {first.base.evaluations} from cache)" in second.summary()
    assert f"Model evaluations: 0 model runs, {second.cache_hits} from cache" in second.summary()
    assert second.cache_hits >= first.evaluations + first.cache_hits and second.evaluations == 0


# --- the YADE adapter with a fake rig run -----------------------------------------------------------------


class _FakeRuns:
    """Stands in for the drum's YADE run (``YadeRig.run`` and ``figures``): the drum angle from the params;
    fails the runs whose seed is in ``fail``."""

    def __init__(self, fail=(), interrupt_after=None):
        self.fail, self.interrupt_after = set(fail), interrupt_after
        self.calls, self.lock = [], threading.Lock()

    def __call__(self, params):
        with self.lock:
            self.calls.append((params["seed"], params["drum_speed_rpm"]))
            if self.interrupt_after is not None and len(self.calls) > self.interrupt_after:
                raise KeyboardInterrupt
        if params["seed"] in self.fail:
            raise SimulationError("drum exited with 1 ('NoneType' object has no attribute 'shape')")
        return 20.0 + params["drum_speed_rpm"] + params["seed"] % 7


def _install(monkeypatch, angle_of):
    """YADE drum runs answered by ``angle_of(params)`` (a SimulationError fails the run)."""
    def run(self, params, run_dir, timeout_s):
        return {"params": params, "metrics": {"dynamic_angle_deg": angle_of(params)}, "wall_s": 1.0}, False

    monkeypatch.setattr(YadeRig, "run", run)
    monkeypatch.setattr(YadeRig, "figures", lambda self, run_dir, result: dict(result["metrics"]))


def _requests(n_conditions=3, seeds=(0, 1)):
    conditions = [Condition(f"drum_r{10 * (k + 1)}", "drum", {"drum_speed_rpm": 10.0 * (k + 1)})
                  for k in range(n_conditions)]
    return [Request({"static_friction": 0.5}, c, s) for c in conditions for s in seeds]


def _cache_files(cache):
    return sorted(p for p in cache.rglob("*") if p.is_file())


@pytest.mark.parametrize("workers", [1, 2])
def test_a_batch_with_one_failure_caches_the_good_runs_and_a_rerun_redoes_only_it(tmp_path, monkeypatch, workers):
    """Seed 1 of drum_r20 fails on both attempts (its own seed and the derived retry seed): its place is a LostRun
    naming both attempts, the five good runs are cached (complete files, nothing half-written), and the next
    evaluation of the same batch sends the model only the lost request."""
    requests = _requests()
    lost_index = 3   # drum_r20, seed 1
    fake = _FakeRuns()
    retry = yade_model.retry_seed(1, 1)

    def flaky(params):
        if params["drum_speed_rpm"] == 20.0 and params["seed"] in (1, retry):
            fake.calls.append(("failed", params["seed"]))
            raise SimulationError("drum exited with 1")
        return fake(params)

    _install(monkeypatch, flaky)
    model = YadeConditionModel(None, "quick", tmp_path / "runs", rigs={"drum": {}}, workers=workers)
    lines = []
    cached = CachedModel(model, tmp_path / "cache", "key", report=lines.append)
    results = cached.evaluate(requests)
    assert isinstance(results[lost_index], LostRun)
    assert results[lost_index].reason.startswith("the drum run of condition drum_r20 failed on all 2 attempt(s): "
                                                 "seed 1: drum exited with 1 (run ")
    assert f"; seed {retry}: drum exited with 1 (run " in results[lost_index].reason
    assert all(isinstance(r, dict) for i, r in enumerate(results) if i != lost_index)
    files = _cache_files(tmp_path / "cache")
    assert len(files) == 5 and not any(p.name.startswith(".tmp-") for p in files)
    assert {json.loads(p.read_text())["request"]["seed"] for p in files} == {0, 1}
    assert cached.evaluations == 6 and cached.cache_hits == 0 and len(cached.lost) == 1 and len(lines) == 1
    # the rig works again: a re-run evaluates the lost request only
    _install(monkeypatch, fake)
    fake.calls.clear()
    again = CachedModel(YadeConditionModel(None, "quick", tmp_path / "runs", rigs={"drum": {}}, workers=workers),
                        tmp_path / "cache", "key")
    second = again.evaluate(requests)
    assert fake.calls == [(1, 20.0)] and again.evaluations == 1 and again.cache_hits == 5
    assert second[:lost_index] + second[lost_index + 1:] == results[:lost_index] + results[lost_index + 1:]
    assert second[lost_index] == {"dynamic_angle_deg": 20.0 + 20.0 + 1}
    assert len(_cache_files(tmp_path / "cache")) == 6


def test_a_stopped_batch_keeps_the_runs_already_finished(tmp_path, monkeypatch):
    """Ctrl-C during the third run of a batch (one worker): the two finished runs are cached, whole; the stop goes
    on."""
    fake = _FakeRuns(interrupt_after=2)
    _install(monkeypatch, fake)
    cached = CachedModel(YadeConditionModel(None, "quick", tmp_path / "runs", rigs={"drum": {}}, workers=1),
                         tmp_path / "cache", "key")
    with pytest.raises(KeyboardInterrupt):
        cached.evaluate(_requests())
    files = _cache_files(tmp_path / "cache")
    assert len(files) == 2 and not any(p.name.startswith(".tmp-") for p in files)
    stored = sorted((json.loads(p.read_text())["request"]["seed"], json.loads(p.read_text())["result"]) for p in files)
    assert stored == [(0, {"dynamic_angle_deg": 30.0}), (1, {"dynamic_angle_deg": 31.0})]   # drum_r10's two seeds


def test_progress_says_each_batch_of_model_runs_and_nothing_for_cache_hits(tmp_path):
    """``progress`` gets one line before and one after each batch the model has to run, with its size, the
    batch's cache hits and the counts so far; a second diagnosis answered from the cache prints none."""
    directory = write_case(tmp_path / "c", COHESION, seed=1)
    case = load_case(directory)
    lines: list[str] = []
    first = diagnose(case, StandinModel(), cache_dir=tmp_path / "cache", progress=lines.append)
    starts = [ln for ln in lines if ln.endswith("so far)")]
    ends = [ln for ln in lines if ln.startswith("model runs: ") and " done in " in ln]
    assert len(starts) == len(ends) >= 2 and len(lines) == 2 * len(starts)
    assert starts[0].startswith("model runs: ") and "0 run and 0 from the cache so far" in starts[0]
    assert sum(int(ln.split()[2]) for ln in starts) == first.evaluations
    again: list[str] = []
    diagnose(case, StandinModel(), cache_dir=tmp_path / "cache", progress=again.append)
    assert again == []
