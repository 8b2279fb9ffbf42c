"""Helpers shared by the operators and the command-line tools (internal)."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence
from importlib import metadata
from typing import Any

import numpy as np

from vf_envs import VFError
from vf_envs.envs.observation import OBS

__all__ = ["OneLineParser", "cli_logging", "deliver_ctrl_c_from_callbacks", "die_with_parent", "observation_batch",
           "package_versions"]


def cli_logging(prog: str, level: int | None = None) -> None:
    """For a command-line tool: the library's log records (``logging``) on stderr as ``prog: message``.

    The library logs and never prints; the tools print their own output and
    show the library's warnings (and, with ``level=logging.INFO``, its notes).
    """
    import logging

    logging.basicConfig(level=logging.WARNING if level is None else level, format=f"{prog}: %(message)s",
                        stream=sys.stderr)  # fmt: skip


def _interrupt_main_soon() -> None:
    """Mark SIGINT pending in the main thread a few milliseconds from now, from a helper thread.

    Not at once: the pending signal is acted on at the next Python bytecode,
    which would still be inside the callback or this hook.
    """
    import _thread
    import threading
    import time

    def later() -> None:
        time.sleep(0.005)
        _thread.interrupt_main()

    threading.Thread(target=later, name="redeliver-ctrl-c", daemon=True).start()


def _redeliver_keyboard_interrupt(unraisable: Any) -> None:
    """``sys.unraisablehook``: a Ctrl-C dropped by a C callback is sent again; anything else is printed as usual."""
    try:
        if unraisable.exc_type is not None and issubclass(unraisable.exc_type, KeyboardInterrupt):
            _interrupt_main_soon()
            return
        sys.__unraisablehook__(unraisable)
    except KeyboardInterrupt:  # a second Ctrl-C while this hook runs: sent again too
        _interrupt_main_soon()


def deliver_ctrl_c_from_callbacks() -> None:
    """Make a Ctrl-C that arrives inside a C callback stop the process instead of being lost.

    CPython cannot propagate an exception out of a ``ctypes`` callback: it
    prints "Exception ignored on calling ctypes callback function" and goes on.
    Numba's compiler (llvmlite) calls back into Python while it compiles, so a
    Ctrl-C during a first-run compile used to be printed and dropped, and the
    sweep ran on. This hook re-raises the signal; the ``KeyboardInterrupt``
    then surfaces in the code that made the C call. Installed by the
    command-line tools and the sweep's worker processes.
    """
    sys.unraisablehook = _redeliver_keyboard_interrupt


def die_with_parent() -> None:
    """In a worker process: exit when the parent process dies (no orphans after a ``kill -9``).

    Linux: the kernel's parent-death signal (``prctl(PR_SET_PDEATHSIG, SIGTERM)``);
    elsewhere a daemon thread that exits when the parent is gone. Does nothing
    in a process that is not a ``multiprocessing`` child.
    """
    import multiprocessing
    import signal
    import threading
    import time

    parent_process = multiprocessing.parent_process()
    if parent_process is None:
        return
    parent = parent_process.pid
    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
        if os.getppid() != parent:  # the parent died before the signal was armed
            os._exit(1)
        return

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


class RenamedOption(argparse.Action):
    """An option with a former name (its option strings after the first): the former one still works and says so.

    ``add_argument("--admittance-form", "--reference", action=RenamedOption, ...)``: ``--reference relative``
    sets ``admittance_form`` and writes one line on stderr naming the new option.
    """

    def __call__(self, parser, namespace, values, option_string=None):  # noqa: D102
        if option_string is not None and option_string != self.option_strings[0]:
            sys.stderr.write(f"{parser.prog}: {option_string} is now called {self.option_strings[0]}; "
                             f"{option_string} will be removed\n")  # fmt: skip
        setattr(namespace, self.dest, values)


class OneLineParser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit status 2."""

    def error(self, message: str):  # noqa: D102
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def package_versions(names: Sequence[str]) -> dict[str, str]:
    """Installed version of each distribution ("not installed" if absent)."""
    out = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def observation_batch(
    observation: Any, episode_start: Any, slots: list, new_slot: Callable[[], Any]
) -> tuple[np.ndarray, bool]:
    """Validate one env observation (12+,) or a batch (n, 12+) for an SB3-style ``predict``.

    ``slots`` holds one per-episode state per env of the batch; it is grown
    as needed, and a slot is replaced by ``new_slot()`` where it is empty or
    ``episode_start`` is true. Returns the (n, 12+) float64 batch and whether
    the input was a single observation.
    """
    obs = np.asarray(observation, dtype=np.float64)
    single = obs.ndim == 1
    batch = obs[None] if single else obs
    if batch.ndim != 2 or batch.shape[1] < OBS.size() or not np.isfinite(batch).all():
        raise VFError(f"observation must be finite with shape (12+,) or (n, 12+), got {obs.shape}")
    starts = np.zeros(len(batch), dtype=bool) if episode_start is None else np.broadcast_to(episode_start, len(batch))
    while len(slots) < len(batch):
        slots.append(None)
    for i in range(len(batch)):
        if slots[i] is None or starts[i]:
            slots[i] = new_slot()
    return batch, single
