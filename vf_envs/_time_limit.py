"""Stopping Python code that runs past a time limit, in this process (internal): :func:`interrupt_after`.

Used by :func:`vf_envs.phase.checker.check_updater` (a limit per property)
and by the sweep's in-process runs (:mod:`baselines.experiments.runner`).
Two ways, chosen by where the caller runs (docs/design.md §9):

- the main thread on POSIX: a ``SIGALRM`` timer (``signal.setitimer``),
  whose handler raises :class:`TimeLimitExpired`. A signal handler runs
  between two bytecodes of the main thread, so a loop in Python
  (``while True: pass``) stops, and so does a ``time.sleep`` (the signal
  interrupts it). A timer the caller had set (pytest-timeout's, say) is put
  back afterwards with what was left of it.
- any other thread, or a platform without ``setitimer`` (Windows): a timer
  thread raises :class:`TimeLimitExpired` in the caller's thread with
  CPython's ``PyThreadState_SetAsyncExc``. That is checked between
  bytecodes too, but a blocking call (``time.sleep``, a lock) runs to its
  end first.

Neither stops compiled code that never returns to the interpreter (a numba
kernel or a C extension looping forever): only a separate process can be
killed whatever it runs, which is what the sweep's worker processes are for.
"""

from __future__ import annotations

import contextlib
import ctypes
import signal
import threading
import time
from collections.abc import Iterator

__all__ = ["TimeLimitExpired", "interrupt_after", "interrupt_method", "where"]


class TimeLimitExpired(BaseException):
    """Raised into code running past its time limit.

    A :class:`BaseException`, like :class:`KeyboardInterrupt`, so that the
    interrupted code's own ``except Exception`` does not swallow it.
    """


def interrupt_method() -> str:
    """How :func:`interrupt_after` stops code in the calling thread: ``"signal"`` or ``"thread"``."""
    on_main = threading.current_thread() is threading.main_thread()
    return "signal" if on_main and hasattr(signal, "setitimer") else "thread"


def _raise_expired(signum: int, frame: object) -> None:
    raise TimeLimitExpired


@contextlib.contextmanager
def interrupt_after(seconds: float | None) -> Iterator[None]:
    """Within the block, raise :class:`TimeLimitExpired` in this thread once ``seconds`` have passed (None: never)."""
    if seconds is None:
        yield
        return
    if interrupt_method() == "signal":
        with _by_signal(float(seconds)):
            yield
    else:
        with _by_thread(float(seconds)):
            yield


@contextlib.contextmanager
def _by_signal(seconds: float) -> Iterator[None]:
    previous = signal.signal(signal.SIGALRM, _raise_expired)
    left, interval = signal.setitimer(signal.ITIMER_REAL, max(seconds, 1e-6))  # the caller's timer, if any
    start = time.monotonic()
    try:
        yield
    finally:
        try:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
        finally:
            signal.signal(signal.SIGALRM, previous)
            if left > 0.0:  # the caller's timer, less the time spent here (due now: it fires at once)
                signal.setitimer(signal.ITIMER_REAL, max(left - (time.monotonic() - start), 1e-6), interval)


@contextlib.contextmanager
def _by_thread(seconds: float) -> Iterator[None]:
    target = ctypes.c_ulong(threading.get_ident())
    lock, state = threading.Lock(), {"active": True, "fired": False}

    def expire() -> None:
        with lock:
            if state["active"]:
                state["fired"] = True
                ctypes.pythonapi.PyThreadState_SetAsyncExc(target, ctypes.py_object(TimeLimitExpired))

    timer = threading.Timer(seconds, expire)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        with lock:
            state["active"] = False
            if state["fired"]:  # not delivered yet (the block ended first): it must not surface later
                ctypes.pythonapi.PyThreadState_SetAsyncExc(target, None)
        timer.cancel()


def where(exc: BaseException) -> str:
    """Where an interrupt found the code: "in <function> (<file>:<line>)", its innermost frame ("" if unknown)."""
    found, tb = "", exc.__traceback__
    while tb is not None:
        code = tb.tb_frame.f_code
        if code is not _raise_expired.__code__:  # not the signal handler's frame
            name = getattr(code, "co_qualname", code.co_name)
            found = f"in {name} ({code.co_filename.replace(chr(92), '/').rsplit('/', 1)[-1]}:{tb.tb_lineno})"
        tb = tb.tb_next
    return found
