"""A run's time limit: an updater that hangs fails its runs, the others finish, and no process is left behind."""

import csv
import logging
import os
import subprocess
import sys
import time

import pytest

from baselines import _reaper
from baselines.experiments import PROTOCOLS, run_sweep, runner
from baselines.experiments.cli import run_time_limit_argument
from baselines.profiles import sample_population
from tests.processes import command_line, live_group
from vf_envs import VFError

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")

LIMIT = 3.0  # [s]; a 0.6 s GN run takes well under a second once its worker has started
#: [s] what a tiny sweep with one hanging updater may take: spawns, the warm-ups, the limit twice, the GN run.
BOUND = 120.0

#: An updater of one's own that hangs at its first update, registered the plug-in way; it also blocks the signals
#: a polite stop would send (SIGINT, SIGTERM, SIGALRM), so only a SIGKILL stops it in a worker.
PLUGIN = '''
import signal

from vf_envs.phase import register_updater
from vf_envs.phase.gauss_newton import GaussNewtonUpdater


@register_updater("test_hangs")
class Hangs(GaussNewtonUpdater):
    def advance(self, x, xdot):
        import multiprocessing

        if multiprocessing.parent_process() is not None:  # in a worker: deaf to everything but SIGKILL
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM, signal.SIGALRM})
        while True:
            pass
'''


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """The module ``my_hanging_updater`` (it registers "test_hangs"), importable here and in spawned workers."""
    from vf_envs.phase import registry

    (tmp_path / "my_hanging_updater.py").write_text(PLUGIN)
    monkeypatch.syspath_prepend(str(tmp_path))  # a spawned worker gets this process's sys.path
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))  # the registration ends with the test
    monkeypatch.delitem(sys.modules, "my_hanging_updater", raising=False)
    __import__("my_hanging_updater")
    yield tmp_path
    sys.modules.pop("my_hanging_updater", None)


def _specs(*updaters):
    protocol = PROTOCOLS["quick"].override(max_users=1, duration=0.6, tasks=("target_following",))
    return protocol.runs(sample_population(0), 0, updaters=updaters)


def _workers_alive():
    """This process's live descendants (the sweep's workers, its watchdog), with their command lines.

    Not multiprocessing's resource tracker: one per process, started with the first spawned child and kept for the
    next, it exits with this process.
    """
    alive = {pid: command_line(pid)[:4] for pid in _reaper.descendants(os.getpid())}
    return {pid: cmd for pid, cmd in alive.items() if cmd and "resource_tracker" not in " ".join(cmd)}


def test_a_hanging_updater_s_worker_is_killed_and_the_other_runs_finish(plugin, caplog):
    specs = sorted(_specs("gn", "test_hangs"), key=lambda s: s.updater != "test_hangs")  # its warm-up first
    start = time.monotonic()
    with caplog.at_level(logging.WARNING), pytest.raises(RuntimeError, match=r"1 run\(s\) failed") as info:
        run_sweep(specs, plugin / "out", 0, workers=2, progress=False, time_limit=LIMIT, in_process=False)
    took = time.monotonic() - start
    assert took < BOUND, took
    warnings = [r.getMessage() for r in caplog.records]  # the warm-up, in the first worker: killed too
    assert any("warm-up of target_following / test_hangs / scripted failed (RunTimeLimitError" in w and
               "its worker was killed" in w for w in warnings), warnings  # fmt: skip
    hung = next(s for s in specs if s.updater == "test_hangs")
    message = str(info.value)
    assert (f"{hung.run_id}: RunTimeLimitError: run {hung.run_id} (updater test_hangs) took longer than its time "
            "limit of 3 s; its worker was killed") in message, message  # fmt: skip
    rows = runner.load_results(plugin / "out")
    assert [r["updater"] for r in rows] == ["gn"]
    deadline = time.monotonic() + 5.0
    while _workers_alive() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _workers_alive() == {}


def test_in_this_process_the_run_and_its_warm_up_are_interrupted(plugin, caplog):
    """workers=1: the runs are in this process; the hang (Python code) is interrupted, warm-up included."""
    specs = sorted(_specs("gn", "test_hangs"), key=lambda s: s.updater != "test_hangs")  # its warm-up first: not skipped
    start = time.monotonic()
    with caplog.at_level(logging.WARNING), pytest.raises(RuntimeError, match=r"1 run\(s\) failed") as info:
        run_sweep(specs, plugin / "out", 0, workers=1, progress=False, time_limit=1.0)
    assert time.monotonic() - start < BOUND
    message = str(info.value)
    assert "(updater test_hangs) took longer than its time limit of 1 s; interrupted in Hangs.advance" in message
    warnings = [r.getMessage() for r in caplog.records]
    assert any("warm-up of target_following / test_hangs / scripted failed (RunTimeLimitError: run" in w
               for w in warnings), warnings  # fmt: skip
    assert [r["updater"] for r in runner.load_results(plugin / "out")] == ["gn"]


def test_vf_report_records_the_hanging_run_as_failed_and_reports_on_the_others(plugin):
    out = plugin / "report"
    cmd = [sys.executable, "-m", "baselines.experiments.cli", "--import", "my_hanging_updater", "--updaters",
           "gn,test_hangs", "--tasks", "target_following", "--users", "1", "--duration", "0.6", "--workers", "2",
           "--run-time-limit", str(LIMIT), "--out", str(out), "--no-progress", "--no-figures"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(plugin), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)  # fmt: skip
    try:
        _, err = proc.communicate(timeout=BOUND)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, 9)
    assert proc.returncode == 1, err
    assert "wrote a report on 1 of 2 runs" in err and "(updater test_hangs) took longer than its time limit of 3 s" in err
    with open(out / "results.csv") as fh:
        assert [row["updater"] for row in csv.DictReader(fh)] == ["gn"]
    assert (out / "report.md").exists()
    deadline = time.monotonic() + 5.0
    while live_group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert live_group(proc.pid) == [], [command_line(pid)[:4] for pid in live_group(proc.pid)]


def test_the_default_limit_grows_with_the_simulated_time():
    spec = _specs("gn")[0]
    assert runner.run_time_limit(spec) == runner.RUN_TIME_ALLOWANCE + runner.RUN_TIME_PER_SIMULATED_S * 0.6
    assert runner.run_time_limit(spec, 12) == 12.0
    assert runner.run_time_limit(spec, 0) is None and runner.run_time_limit(spec, None) is None
    for bad in (-1.0, float("nan"), "fast", True):
        with pytest.raises(VFError, match="time_limit must be 'auto', a number of seconds > 0, or 0 or None"):
            runner.run_time_limit(spec, bad)
        with pytest.raises(VFError, match="time_limit must be"):
            run_sweep(_specs("gn"), "unused", 0, time_limit=bad)


def test_the_command_line_option():
    assert run_time_limit_argument("auto") == "auto"
    assert run_time_limit_argument("90") == 90.0
    assert run_time_limit_argument("0") is None and run_time_limit_argument("none") is None
    proc = subprocess.run([sys.executable, "-m", "baselines.experiments.cli", "--run-time-limit", "-5"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--run-time-limit: must be 'auto', a number of seconds > 0, or 0 or 'none'" in lines[0]
