"""A watchdog that kills a process's descendants when the process dies (Linux): no orphans after a ``kill -9``.

The sweep's workers and the trainer's subprocess envs arm the kernel's
parent-death signal (:func:`baselines._common.die_with_parent`), but only once
their start-up has imported the package: a spawned worker whose parent was
killed during its imports (seconds on a loaded machine) ran on until they
ended. A
local Ray instance starts processes we do not control: after a ``kill -9`` of
the driver its raylet and workers exit at once, but its node agents report
the raylet's death to the (dead) GCS with a 60 s timeout before they exit.
This watchdog, started before such helpers (:func:`guarding`; :func:`start`
returns once it has made its first scan), records the driver's descendants
every ``PERIOD`` seconds and, once the driver is gone, SIGKILLs those still
alive (matched by PID and start time, so that a reused PID is never hit),
whatever they were doing -- and those it had not seen yet (started less
than a scan before the kill, or while the watchdog waited for a busy CPU):
the processes of the driver's process group orphaned with the watchdog
(their parent now the watchdog's) that started after the driver.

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
from typing import Any

#: [s] between two scans of the driver's descendants.
PERIOD = 0.5


def _processes() -> dict[int, tuple[int, str, int]]:
    """{pid: (parent pid, start time, process group)} of every process (from /proc/<pid>/stat)."""
    out = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        # ppid, starttime, pgrp: fields 4, 22 and 5 of stat
        out[int(stat.parent.name)] = (int(fields[1]), fields[19], int(fields[2]))
    return out


def descendants(root: int, table: dict[int, tuple[int, str, int]] | None = None) -> dict[int, str]:
    """{pid: start time} of every descendant of ``root``."""
    table = _processes() if table is None else table
    children: dict[int, list[int]] = {}
    for pid, (ppid, *_) in table.items():
        children.setdefault(ppid, []).append(pid)
    found, stack = {}, list(children.get(root, []))
    while stack:
        pid = stack.pop()
        if pid not in found:
            found[pid] = table[pid][1]
            stack += children.get(pid, [])
    return found


def watch(driver: int, ready: Any = None) -> None:
    """Record ``driver``'s descendants until it is gone, then kill them (:func:`orphans`).

    ``ready``: a file object written and closed after the first scan (the driver waits for it, :func:`start`).
    """
    me = os.getpid()
    seen: dict[int, str] = {}
    table = _processes()
    driver_start, group = (table[driver][1], table[driver][2]) if driver in table else (None, None)
    while os.getppid() == driver:
        seen.update(descendants(driver))
        seen.pop(me, None)
        if ready is not None:
            with contextlib.suppress(OSError):  # the driver gone before it read the line: nobody waits for it
                ready.write("ready\n")
                ready.close()
            ready = None
        time.sleep(PERIOD)
    for pid in orphans(seen, driver_start, group):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


def orphans(seen: dict[int, str], driver_start: str | None, group: int | None) -> list[int]:
    """After the driver's death: the processes to kill, in this process's view of ``/proc``.

    Those recorded in ``seen`` ({pid: start time}) still alive with that start time, and those the scans had
    not seen yet: in the driver's process group ``group``, orphaned with this watchdog (their parent is now
    this process's parent, the subreaper or init that adopted the driver's children) and started no earlier
    than the driver (``driver_start``, a start time of /proc/<pid>/stat).
    """
    me, adopter, table = os.getpid(), os.getppid(), _processes()
    out = [pid for pid, start in seen.items() if pid in table and table[pid][1] == start]
    if driver_start is not None:
        out += [pid for pid, (ppid, start, pgrp) in table.items() if pid != me and pid not in out and pgrp == group
                and ppid == adopter and int(start) >= int(driver_start)]  # fmt: skip
    return out


def start() -> subprocess.Popen | None:
    """Start the watchdog for this process (Linux; None elsewhere); stop it with ``.terminate()`` when done.

    Returns once the watchdog has scanned this process's descendants (it writes a line on its stdout then), so
    that the processes started next are in its view (a busy machine may take seconds to start it).
    """
    if not sys.platform.startswith("linux"):
        return None
    proc = subprocess.Popen([sys.executable, "-m", "baselines._reaper", str(os.getpid())], stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)  # fmt: skip
    proc.stdout.readline()  # "ready", or "" if it died: the pipe closes either way
    proc.stdout.close()
    return proc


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
    watch(int(sys.argv[1]), ready=sys.stdout)
