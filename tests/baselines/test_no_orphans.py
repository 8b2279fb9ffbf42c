"""A killed sweep or trainer leaves no worker behind."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _group(pgid):
    """PIDs of the live (not zombie) processes of process group ``pgid``."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def _kill_9_leaves_no_worker(cmd, processes=3):
    """Start ``cmd`` in its own session, wait for ``processes`` in its group, kill -9 it: the group is empty in 5 s."""
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while len(_group(proc.pid)) < processes and time.time() < deadline:  # e.g. the parent and two workers
            time.sleep(0.2)
        assert len(_group(proc.pid)) >= processes, "the workers never started"
        time.sleep(1.0)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.time() + 5.0
        while _group(proc.pid) and time.time() < deadline:
            time.sleep(0.1)
        assert _group(proc.pid) == []
    finally:
        for pid in _group(proc.pid):
            os.kill(pid, signal.SIGKILL)


def test_kill_9_of_vf_report_leaves_no_worker_alive_after_5_s(tmp_path):
    _kill_9_leaves_no_worker([sys.executable, "-m", "baselines.experiments.cli", "--workers", "2", "--users", "1",
                              "--duration", "30", "--updaters", "gn,lqt", "--out", str(tmp_path / "out"),
                              "--no-progress", "--no-figures"])  # fmt: skip


def test_kill_9_of_vf_train_leaves_no_subprocess_env_alive_after_5_s(tmp_path):
    _kill_9_leaves_no_worker([sys.executable, "-m", "baselines.ppo", "--task", "target_following", "--updater", "gc",
                              "--timesteps", "1000000", "--n-envs", "2", "--vec-env", "subproc", "--out", str(tmp_path / "out"),
                              "--no-progress"])  # fmt: skip


@pytest.mark.slow
def test_kill_9_of_vf_atlas_on_a_local_ray_instance_leaves_nothing_alive_after_5_s(tmp_path):
    """Ray's own node agents would linger up to 60 s (a report to the dead GCS); baselines._reaper kills them."""
    pytest.importorskip("ray")
    _kill_9_leaves_no_worker([sys.executable, "-m", "baselines.experiments.atlas", "--axis", "reference=relative,static",
                              "--seeds", "0", "--users", "2", "--duration", "20", "--backend", "ray", "--workers", "2",
                              "--out", str(tmp_path / "out"), "--no-progress", "--no-figures"],
                             processes=8)  # the driver, Ray's GCS, raylet, agents and two workers (and the watchdog)  # fmt: skip
