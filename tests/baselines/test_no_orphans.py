"""A killed sweep or trainer leaves no worker behind."""

import os
import signal
import subprocess
import sys
import time

import pytest

from baselines import _reaper
from tests.processes import command_line, live_group, spawned_workers

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _kill_9_leaves_no_worker(cmd, workers=2, helpers=0):
    """Start ``cmd`` in its own session; once its ``workers`` spawned workers run, kill -9 it: the group is empty in 5 s.

    The kill comes as soon as the workers exist (``tests.processes.spawned_workers``), whatever they are doing
    then -- importing, compiling, simulating -- plus two scans of the watchdog (``baselines._reaper.PERIOD``);
    ``helpers``: other processes to wait for first (a local Ray instance's).
    """
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while (len(spawned_workers(proc.pid)) < workers or len(live_group(proc.pid)) < helpers) and time.time() < deadline:
            time.sleep(0.05)
        assert len(spawned_workers(proc.pid)) >= workers, f"the workers never started: {live_group(proc.pid)}"
        time.sleep(2 * _reaper.PERIOD)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        deadline = time.time() + 5.0
        while live_group(proc.pid) and time.time() < deadline:
            time.sleep(0.1)
        assert live_group(proc.pid) == [], [command_line(pid)[:4] for pid in live_group(proc.pid)]
    finally:
        for pid in live_group(proc.pid):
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
@pytest.mark.xdist_group("ray")  # one local Ray instance at a time
def test_kill_9_of_vf_atlas_on_a_local_ray_instance_leaves_nothing_alive_after_5_s(tmp_path):
    """Ray's own node agents would linger up to 60 s (a report to the dead GCS); baselines._reaper kills them."""
    pytest.importorskip("ray")
    _kill_9_leaves_no_worker([sys.executable, "-m", "baselines.experiments.atlas", "--axis", "admittance_form=relative,static",
                              "--seeds", "0", "--users", "2", "--duration", "20", "--backend", "ray", "--workers", "2",
                              "--out", str(tmp_path / "out"), "--no-progress", "--no-figures"],
                             workers=0, helpers=8)  # the driver, GCS, raylet, agents, two workers, the watchdog  # fmt: skip
