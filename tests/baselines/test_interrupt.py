"""Ctrl-C stops a sweep promptly, keeps its finished runs, and the same command resumes from them (slow marker)."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from baselines.experiments.runner import check_run
from tests.processes import as_from_a_terminal

pytestmark = [pytest.mark.slow, pytest.mark.skipif(os.name != "posix", reason="sends SIGINT to a process group")]


def _rows(runs):
    return {p.name: p.read_bytes() for p in sorted(runs.glob("*.json"))}


def test_ctrl_c_stops_within_seconds_and_the_rerun_keeps_the_finished_runs(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "baselines.experiments.cli", "--workers", "2", "--users", "2", "--duration", "20",
           "--updaters", "gn,lqt,vm,gc", "--out", str(out), "--no-progress", "--no-figures"]  # fmt: skip
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            preexec_fn=as_from_a_terminal)  # fmt: skip
    try:
        deadline = time.time() + 180
        while not list((out / "runs").glob("*.json")) and time.time() < deadline:
            time.sleep(0.2)
        assert list((out / "runs").glob("*.json")), "no run finished"
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole foreground group
        sent = time.time()
        code = proc.wait(timeout=30)
        stopped_after = time.time() - sent
        err = [line for line in proc.stderr.read().splitlines() if line.strip()]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert code == 130 and stopped_after < 15.0, (code, stopped_after)
    assert len(err) == 1 and "interrupted" in err[0] and "resume" in err[0], err
    kept = _rows(out / "runs")
    assert kept and all(check_run(out / "runs" / name)[0] is not None for name in kept)
    assert not (out / "summary.json").exists() or "stale" in (out / "summary.json").read_text()

    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    after = _rows(out / "runs")
    assert all(after[name] == row for name, row in kept.items())  # the finished runs were not redone
    summary = json.loads((out / "summary.json").read_text())
    assert len(after) == (2 + 4) * 2 and "stale" not in summary  # (CR: gn, lqt; TF: all four) x 2 users
