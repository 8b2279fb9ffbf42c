"""check_updater's time limit per property: an updater that hangs fails the property it hangs in, and the checks go on."""

import signal
import threading
import time

import pytest

from vf_envs.errors import VFError
from vf_envs.phase import GaussNewtonUpdater
from vf_envs.phase.checker import PROPERTY_TIME_LIMIT, UpdaterCheckError, check_updater

LIMIT = 0.5  # [s]; the properties below take well under 0.1 s for GN
#: [s] what a check of two properties, one of them hanging, may take: the limit, the other property, the curves.
BOUND = 30.0


@pytest.fixture(autouse=True, scope="module")
def _compiled():
    """The base class's kernels compiled (or loaded from the cache) and the curves built, outside the limits."""
    check_updater("gn", properties=("construction", "diagnostics", "propagate"), time_limit=None)


class Spins(GaussNewtonUpdater):
    """Loops forever in pure Python at its first update."""

    def advance(self, x, xdot):
        while True:
            pass


class Sleeps(GaussNewtonUpdater):
    """Blocks in a sleep of a thousand seconds at its first update."""

    def advance(self, x, xdot):
        time.sleep(1000.0)
        return super().advance(x, xdot)


class SwallowsEverything(GaussNewtonUpdater):
    """Loops forever and catches every Exception: the interrupt is not one."""

    def advance(self, x, xdot):
        while True:
            try:
                sum(range(1000))
            except Exception:  # noqa: BLE001, S112 - the point of the test
                continue


@pytest.mark.parametrize("cls", [Spins, Sleeps, SwallowsEverything], ids=lambda c: c.__name__)
def test_an_updater_that_hangs_fails_that_property_by_name_and_the_others_run(cls):
    start = time.monotonic()
    report = check_updater(cls, properties=("construction", "diagnostics", "propagate"), time_limit=LIMIT,
                           raise_on_failure=False)  # fmt: skip
    took = time.monotonic() - start
    assert took < BOUND, took
    passed = {r.property: r.passed for r in report.results}
    assert passed == {"construction": True, "diagnostics": False, "propagate": False}, report
    for result in report.failures:
        assert f"property {result.property!r} did not finish within its time limit of 0.5 s" in result.detail
        assert f"in {cls.__name__}.advance" in result.detail, result.detail  # where it was stopped
        assert 0.4 < report.seconds[result.property] < 5.0, report.seconds


def test_the_raised_error_names_the_property_and_the_limit():
    with pytest.raises(UpdaterCheckError, match=r"- diagnostics: property 'diagnostics' did not finish within its "
                                                r"time limit of 0.5 s \(time_limit=\)"):  # fmt: skip
        check_updater(Spins, properties=("diagnostics",), time_limit=LIMIT)


def test_from_another_thread_the_hang_is_stopped_too():
    out = {}
    thread = threading.Thread(target=lambda: out.update(report=check_updater(
        Spins, properties=("diagnostics",), time_limit=LIMIT, raise_on_failure=False)))  # fmt: skip
    thread.start()
    thread.join(BOUND)
    assert not thread.is_alive(), "check_updater in a thread did not stop the hanging updater"
    (result,) = out["report"].results
    assert result.passed is False and "time limit of 0.5 s" in result.detail and "Spins.advance" in result.detail


def test_a_factory_that_hangs_is_named_with_the_limit():
    def hangs():
        while True:
            pass

    with pytest.raises(VFError, match=r"building .*hangs took longer than time_limit=0.5 s in .*hangs"):
        check_updater(hangs, time_limit=LIMIT)


def test_a_caller_s_alarm_is_kept_and_no_alarm_is_left_behind():
    fired = []
    previous = signal.signal(signal.SIGALRM, lambda *_: fired.append(True))
    try:
        signal.setitimer(signal.ITIMER_REAL, 60.0)
        check_updater(Spins, properties=("diagnostics",), time_limit=LIMIT, raise_on_failure=False)
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 30.0 < left < 60.0 and not fired  # the caller's, less the time the check took
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        check_updater("gn", properties=("diagnostics",), time_limit=LIMIT)  # no timer of the caller's
        assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
        assert not fired
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def test_a_fast_updater_passes_under_the_default_and_without_a_limit():
    assert PROPERTY_TIME_LIMIT == 120.0
    assert check_updater("gn", properties=("diagnostics", "propagate")).ok
    assert check_updater("gn", properties=("diagnostics",), time_limit=None).ok


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), "10", True])
def test_a_bad_time_limit_is_refused_in_one_line(bad):
    with pytest.raises(VFError, match=r"time_limit must be a number of seconds > 0, or None for no limit; got"):
        check_updater("gn", time_limit=bad)
