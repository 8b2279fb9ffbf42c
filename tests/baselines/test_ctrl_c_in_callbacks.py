"""A Ctrl-C that lands inside a C callback (numba's compiler calls back into Python) is not lost.

CPython prints an exception raised in a ``ctypes`` callback and drops it; a
sweep interrupted during a worker's first numba compile used to print
"Exception ignored on calling ctypes callback function" and run on. The
command-line tools and the sweep's workers install
:func:`baselines._common.deliver_ctrl_c_from_callbacks`.
"""

import os
import subprocess
import sys
import textwrap

import pytest

from tests.processes import as_from_a_terminal

pytestmark = pytest.mark.skipif(os.name != "posix", reason="calls libc's qsort through ctypes")

#: [s] a hang guard only: a child imports the package first (seconds idle, a minute or more on a loaded
#: machine); what the tests look at waits for its own condition (_PROGRAM).
HANG = 600

#: qsort with a Python comparator that receives a SIGINT on its first call, then ordinary Python until the
#: hook's re-delivery has happened: its helper thread (``redeliver-ctrl-c``, baselines._common) has run and
#: ended -- however long a loaded machine takes to schedule it -- and the pending interrupt had a hundred
#: bytecode boundaries to be acted on. Without the hook no such thread exists, and the program runs on at once.
_PROGRAM = textwrap.dedent(
    """
    import ctypes, signal, sys, threading, time
    {setup}
    CMP = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int))
    calls = []
    def compare(a, b):
        calls.append(1)
        if len(calls) == 1:
            signal.raise_signal(signal.SIGINT)
        return a[0] - b[0]
    def redelivering():
        return any(t.name == "redeliver-ctrl-c" for t in threading.enumerate())
    values = (ctypes.c_int * 6)(5, 1, 4, 2, 6, 3)
    try:
        ctypes.CDLL(None).qsort(values, 6, ctypes.sizeof(ctypes.c_int), CMP(compare))
        deadline = time.monotonic() + {hang}
        while redelivering() and time.monotonic() < deadline:
            time.sleep(0.001)
        for _ in range(100):
            time.sleep(0.0001)
        print("ran on")
    except KeyboardInterrupt:
        print("interrupted")
    """
)


def _run(setup):
    return subprocess.run([sys.executable, "-c", _PROGRAM.format(setup=setup, hang=HANG)], capture_output=True,
                          text=True, timeout=HANG, preexec_fn=as_from_a_terminal)  # fmt: skip


def test_without_the_hook_cpython_drops_the_ctrl_c():
    done = _run("")
    assert done.stdout.strip() == "ran on" and "Exception ignored" in done.stderr


@pytest.mark.parametrize(
    "setup",
    [
        "from baselines._common import deliver_ctrl_c_from_callbacks; deliver_ctrl_c_from_callbacks()",
        "from baselines.experiments.runner import _import_all; _import_all([])",  # the sweep's worker initializer
    ],
    ids=["hook", "sweep-worker"],
)
def test_with_the_hook_the_ctrl_c_stops_the_code_that_made_the_call_and_nothing_is_printed(setup):
    done = _run(setup)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "interrupted" and done.stderr == ""


def test_other_unraisable_exceptions_are_still_printed():
    setup = "from baselines._common import deliver_ctrl_c_from_callbacks; deliver_ctrl_c_from_callbacks()"
    program = setup + "\nclass Bad:\n    def __del__(self):\n        raise RuntimeError('from __del__')\nBad()\n"
    done = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, timeout=HANG)
    assert "Exception ignored" in done.stderr and "from __del__" in done.stderr
