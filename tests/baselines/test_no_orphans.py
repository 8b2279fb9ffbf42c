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
    """Start ``cmd`` in its own session; once its ``workers`` spawned workers run, kill -9 it: the group empties at once.

    The kill comes as soon as the workers exist (``tests.processes.spawned_workers``), whatever they are doing
    then -- importing, compiling, simulating -- seen by the watchdog or not (``baselines._reaper``: it kills
    the driver's orphans too); ``helpers``: other processes to wait for first (a local Ray instance's). The
    group must then empty within the shutdown path's own time: the watchdog notices the death within one
    ``PERIOD`` and kills after one scan of /proc, timed here on this machine as it is loaded now
    (:func:`_shutdown_limit`).
    """
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300  # a start-up on a loaded machine; only a hang reaches it
        while (len(spawned_workers(proc.pid)) < workers or len(live_group(proc.pid)) < helpers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(spawned_workers(proc.pid)) >= workers, f"the workers never started: {live_group(proc.pid)}"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        limit = _shutdown_limit()
        killed = time.monotonic()
        while live_group(proc.pid) and time.monotonic() - killed < limit:
            time.sleep(0.02)
        left = [(pid, _state(pid), command_line(pid)[:4]) for pid in live_group(proc.pid)]
        assert left == [], f"alive {time.monotonic() - killed:.2f} s after the kill (limit {limit:.2f} s): {left}"
    finally:
        for pid in live_group(proc.pid):
            os.kill(pid, signal.SIGKILL)


def _shutdown_limit():
    """[s] how long a killed driver's processes may outlive it: the watchdog's ``PERIOD``, then its scan and kill.

    The scan's time is measured (``baselines._reaper.orphans`` over this machine's /proc, as loaded now); each
    step is allowed ten times its time, and a second for the kernel to end the processes killed.
    """
    start = time.monotonic()
    _reaper.orphans({}, "0", os.getpgid(0))
    scan = time.monotonic() - start
    return 10 * (_reaper.PERIOD + scan) + 1.0


def _state(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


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


#: A driver that starts the watchdog, then a worker just after the watchdog's scan, and kills itself before the next.
_UNSEEN_WORKER = """
import os, signal, subprocess, sys
from baselines import _reaper
_reaper.start()  # returns after the watchdog's first scan; the next comes PERIOD later
worker = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
print(worker.pid, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_the_watchdog_kills_a_worker_started_after_its_last_scan():
    proc = subprocess.Popen([sys.executable, "-c", _UNSEEN_WORKER], start_new_session=True, stdout=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})  # fmt: skip
    worker = int(proc.stdout.readline())
    try:
        proc.wait(timeout=300)
        limit = _shutdown_limit()
        killed = time.monotonic()
        while live_group(proc.pid) and time.monotonic() - killed < limit:
            time.sleep(0.02)
        assert live_group(proc.pid) == [], [command_line(pid) for pid in live_group(proc.pid)]
    finally:
        for pid in {worker, *live_group(proc.pid)}:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
