"""A watchdog that kills a process's descendants when the process dies (Linux): no orphans after a ``kill -9``.

The sweep's workers and the trainer's subprocess envs arm the kernel's
parent-death signal (:func:`baselines._common.die_with_parent`), but only once
their start-up has imported the package: a spawned worker whose parent was
killed during its imports (seconds on a loaded machine) ran on until they
ended. A
local Ray instance starts processes we do not control: after a ``kill -9`` of
the driver its raylet and workers exit at once, but its node agents report
the raylet's death to the (dead) GCS with a 60 s timeout before they exit.
This watchdog, started before such helpers (:func:`guarding`), records the
driver's descendants every ``PERIOD`` seconds and, once the driver is gone,
SIGKILLs those still alive (matched by PID and start time, so that a reused
PID is never hit), whatever they were doing.

    python -m baselines._reaper <driver pid>
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

#: [s] between two scans of the driver's descendants.
PERIOD = 0.5


def _processes() -> dict[int, tuple[int, str]]:
    """{pid: (parent pid, start time)} of every process (from /proc/<pid>/stat)."""
    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[int(stat.parent.name)] = (int(fields[1]), fields[19])  # ppid, starttime (fields 4 and 22 of stat)
    return out


def descendants(root: int, table: dict[int, tuple[int, str]] | None = None) -> dict[int, str]:
    """{pid: start time} of every descendant of ``root``."""
    table = _processes() if table is None else table
    children: dict[int, list[int]] = {}
    for pid, (ppid, _) in table.items():
        children.setdefault(ppid, []).append(pid)
    found, stack = {}, list(children.get(root, []))
    while stack:
        pid = stack.pop()
        if pid not in found:
            found[pid] = table[pid][1]
            stack += children.get(pid, [])
    return found


def watch(driver: int) -> None:
    """Record ``driver``'s descendants until it is gone, then kill the recorded ones that still live."""
    me = os.getpid()
    seen: dict[int, str] = {}
    while os.getppid() == driver:
        seen.update(descendants(driver))
        seen.pop(me, None)
        time.sleep(PERIOD)
    table = _processes()
    for pid, start in seen.items():
        if pid in table and table[pid][1] == start:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


def start() -> subprocess.Popen | None:
    """Start the watchdog for this process (Linux; None elsewhere). Stop it with ``.terminate()`` when done."""
    if not sys.platform.startswith("linux"):
        return None
    return subprocess.Popen([sys.executable, "-m", "baselines._reaper", str(os.getpid())],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip


@contextlib.contextmanager
def guarding(active: bool = True):
    """Within the block, the descendants this process starts die with it (:func:`start`; nothing if not ``active``)."""
    reaper = start() if active else None
    try:
        yield
    finally:
        if reaper is not None:
            reaper.terminate()
            reaper.wait()


if __name__ == "__main__":
    watch(int(sys.argv[1]))
