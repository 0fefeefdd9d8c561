"""The YADE runner's contract, exercised with a stand-in ``yade`` executable (no YADE needed)."""

from __future__ import annotations

import json
import os
import stat
import sys
import textwrap

import pytest

from calib.errors import SimulationError, YadeNotFoundError
from calib.sim.params import resolve_params
from calib.sim.runner import run_rig

FAKE = textwrap.dedent(
    """\
    #!{python}
    import json, os, sys, time
    mode = os.environ["FAKE_MODE"]
    params_path, result_path = sys.argv[4], sys.argv[5]
    params = json.load(open(params_path))
    print("Running script", sys.argv[3])
    if mode == "crash":
        print("Traceback (most recent call last):\\nZeroDivisionError: division by zero")
        sys.exit(1)
    if mode == "diverge":
        print("calib-rig-error: diverged: kinetic energy is nan at t=0.01 s", file=sys.stderr)
        sys.exit(3)
    if mode == "sleep":
        time.sleep(60)
    if mode == "slow":
        time.sleep(3)
    if mode == "noecho":
        params = dict(params, seed=params["seed"] + 1)
    open(os.path.join(os.path.dirname(result_path), "counter"), "a").write("x")
    result = dict(schema_version=1, rig="drop", params=params, seed=params["seed"], yade_version="fake",
                  steps=10, sim_time_s=0.1, timestep_s=0.01, wall_s=0.0, stop_reason="rebounded", metrics={{}}, raw={{}})
    json.dump(result, open(result_path + ".tmp", "w"))
    os.replace(result_path + ".tmp", result_path)
    """
)


@pytest.fixture
def fake_yade(tmp_path, monkeypatch):
    exe = tmp_path / "fake-yade"
    exe.write_text(FAKE.format(python=sys.executable))
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    monkeypatch.setenv("CALIB_YADE", str(exe))

    def set_mode(mode):
        monkeypatch.setenv("FAKE_MODE", mode)

    return set_mode


@pytest.fixture
def params():
    return resolve_params("drop")


def test_finished_run_is_reused_not_repeated(fake_yade, params, tmp_path):
    """A run is done exactly when its valid result exists: the second call starts nothing."""
    fake_yade("ok")
    first = run_rig("drop", params, tmp_path / "run")
    second = run_rig("drop", params, tmp_path / "run")
    assert not first.reused and second.reused
    assert (tmp_path / "run" / "counter").read_text() == "x"
    assert json.loads((tmp_path / "run" / "params.json").read_text()) == params


def test_relative_run_dir_works(fake_yade, params, tmp_path, monkeypatch):
    """YADE runs with the run directory as its cwd: a relative run dir (``calib run`` with a
    relative out dir, as in the README) must not be resolved twice (runs/x/runs/x/params.json)."""
    fake_yade("ok")
    monkeypatch.chdir(tmp_path)
    result = run_rig("drop", params, "runs/study/runs/abc")
    assert result.result["params"] == params
    assert (tmp_path / "runs/study/runs/abc/result.json").exists()


def test_changed_params_rerun(fake_yade, params, tmp_path):
    """A result echoing other params does not count as done for these params."""
    fake_yade("ok")
    run_rig("drop", params, tmp_path / "run")
    run_rig("drop", dict(params, seed=5), tmp_path / "run")
    assert (tmp_path / "run" / "counter").read_text() == "xx"


def test_crash_carries_run_dir_and_log_tail(fake_yade, params, tmp_path):
    """A crashed run raises SimulationError with its directory and the log's last lines."""
    fake_yade("crash")
    with pytest.raises(SimulationError) as info:
        run_rig("drop", params, tmp_path / "run")
    text = str(info.value)
    assert "status 1" in text and str(tmp_path / "run") in text and "ZeroDivisionError" in text
    assert not (tmp_path / "run" / "result.json").exists()


def test_divergence_reason_is_reported(fake_yade, params, tmp_path):
    """The rig's own reason (here a divergence) is the error's headline."""
    fake_yade("diverge")
    with pytest.raises(SimulationError, match="drop run failed: diverged: kinetic energy is nan"):
        run_rig("drop", params, tmp_path / "run")


def test_overtime_run_is_killed(fake_yade, params, tmp_path):
    """A run over its time limit is killed and reported; no result is left behind."""
    fake_yade("sleep")
    with pytest.raises(SimulationError, match="exceeded its time limit of 1 s"):
        run_rig("drop", params, tmp_path / "run", timeout_s=1)
    assert not (tmp_path / "run" / "result.json").exists()


def test_run_left_by_a_killed_controller_is_waited_for_not_repeated(fake_yade, params, tmp_path):
    """kill -9 of the controller leaves its YADE run going (own session); asking for the same run
    again waits for that process and reuses its result instead of starting a second YADE."""
    import signal
    import subprocess
    import time

    fake_yade("slow")
    run = tmp_path / "run"
    code = ("import json, sys; from calib.sim.runner import run_rig; "
            f"run_rig('drop', json.load(open({str(tmp_path / 'p.json')!r})), {str(run)!r})")
    (tmp_path / "p.json").write_text(json.dumps(params))
    controller = subprocess.Popen([sys.executable, "-c", code])
    deadline = time.monotonic() + 30
    while not (run / "log.txt").exists() or "Running script" not in (run / "log.txt").read_text():
        assert time.monotonic() < deadline and controller.poll() is None
        time.sleep(0.05)
    os.kill(controller.pid, signal.SIGKILL)
    controller.wait()
    result = run_rig("drop", params, run)
    assert result.reused and result.result["params"] == params
    assert (run / "counter").read_text() == "x"  # one YADE execution, not two


def test_result_must_echo_the_params(fake_yade, params, tmp_path):
    """A result whose echoed params differ from the request is an error, not a result."""
    fake_yade("noecho")
    with pytest.raises(SimulationError, match="without a valid result.json echoing its params"):
        run_rig("drop", params, tmp_path / "run")


def test_missing_yade_is_a_clear_error(monkeypatch, params, tmp_path):
    """Without yade on PATH the error says how to install it."""
    monkeypatch.setenv("CALIB_YADE", "no-such-yade-here")
    with pytest.raises(YadeNotFoundError, match="apt-get install -y yade"):
        run_rig("drop", params, tmp_path / "run")
    assert os.path.isdir(tmp_path / "run")
