"""vf_envs.phase.checker.check_updater: the built-in updaters pass, each deliberately broken one fails its property.

The broken updaters are small subclasses of the built-in ones that break one
property each; every one must fail exactly that property, by name, so that a
checker that misses the bug, or blames the wrong property, fails here.
"""

import functools
import re
import sys
import textwrap
import time
import types
import warnings
from typing import ClassVar

import numpy as np
import pytest

import vf_envs.phase.checker as vt
from vf_envs.errors import VFError
from vf_envs.phase import (
    GaussNewtonUpdater,
    PhaseState,
    VirtualMechanismUpdater,
    available_updaters,
    get_updater_class,
    make_updater,
)
from vf_envs.phase.checker import PROPERTIES, UpdaterCheckError, UpdaterReport, check_updater

NOT_GUIDING = {"end_clamp", "wrapping", "convergence"}  # what does not apply to an updater that does not guide ("gc")


# ----------------------------------------------------------------- broken updaters
class WindsUp(VirtualMechanismUpdater):
    """VM integrating its own copy of s, which the base class's end rule never clamps (integrator wind-up)."""

    def prepare(self, curve, s0):
        super().prepare(curve, s0)
        self._s = s0

    def advance(self, x, xdot):
        _, sdot, sddot = super().advance(x, xdot)
        self._s += sdot * self.dt
        return self._s, sdot, sddot


class MutatesBeforeRejecting(GaussNewtonUpdater):
    """Low-passes the raw measurement before the base class checks it: a NaN poisons the filter."""

    def __init__(self, **options):
        super().__init__(**options)
        self._x_filtered = np.zeros(3)

    def prepare(self, curve, s0):
        self._x_filtered = curve.position(s0)

    def update(self, x, xdot):
        self._x_filtered = 0.5 * self._x_filtered + 0.5 * np.asarray(x, dtype=np.float64)
        return super().update(self._x_filtered, xdot)


class UnseededDither(GaussNewtonUpdater):
    """Adds a tiny dither to ṡ from an unseeded generator (fresh OS entropy every episode)."""

    def prepare(self, curve, s0):
        self._rng = np.random.default_rng()

    def advance(self, x, xdot):
        s, sdot, sddot = super().advance(x, xdot)
        return s, sdot + self._rng.normal(0.0, 1e-9), sddot


class RemembersTheLastEpisode(GaussNewtonUpdater):
    """Starts its low-pass on x where the previous episode of any instance left it: global state."""

    _last: ClassVar[dict] = {}

    def prepare(self, curve, s0):
        self._x_filtered = type(self)._last.get("x", curve.position(s0))

    def advance(self, x, xdot):
        self._x_filtered = 0.5 * self._x_filtered + 0.5 * x
        type(self)._last["x"] = self._x_filtered
        return super().advance(self._x_filtered, xdot)


class LeavesTheRange(VirtualMechanismUpdater):
    """Extrapolates between updates with its own rate, from before the end rule zeroed it: s leaves [0, L]."""

    def prepare(self, curve, s0):
        super().prepare(curve, s0)
        self._rate = 0.0

    def advance(self, x, xdot):
        s, self._rate, sddot = super().advance(x, xdot)
        return s, self._rate, sddot

    def propagate(self, tau):
        st = self.state
        return PhaseState(st.s + self._rate * tau, st.sdot, st.sddot)


class BusyWaits(GaussNewtonUpdater):
    """Spends ``fraction`` of its period in every update."""

    fraction = 1.5

    def advance(self, x, xdot):
        end = time.perf_counter() + self.fraction * self.dt
        while time.perf_counter() < end:
            pass
        return super().advance(x, xdot)


BROKEN = {
    WindsUp: "end_clamp",
    MutatesBeforeRejecting: "rejected_updates",
    UnseededDither: "determinism",
    RemembersTheLastEpisode: "determinism",
    LeavesTheRange: "range",
}


# ----------------------------------------------------------------------- tests
@pytest.mark.parametrize("name", available_updaters())
def test_every_builtin_updater_passes(name):
    report = check_updater(name)
    assert isinstance(report, UpdaterReport) and report.ok
    assert [r.property for r in report.results] == list(PROPERTIES)
    expected_na = set() if get_updater_class(name).guides else NOT_GUIDING
    assert {r.property for r in report.results if r.passed is None} == expected_na
    assert all(r.passed for r in report.results if r.property not in expected_na)
    assert report.total_seconds < 30  # measured 0.2-4.3 s; generous for a shared machine
    text = str(report)
    assert all(p in text for p in PROPERTIES) and "FAIL" not in text


@pytest.mark.parametrize("broken", list(BROKEN), ids=lambda c: c.__name__)
def test_a_broken_updater_fails_exactly_its_property(broken):
    prop = BROKEN[broken]
    report = check_updater(broken, raise_on_failure=False, skip=("speed",))
    assert [r.property for r in report.failures] == [prop], str(report)
    assert not report.ok
    with pytest.raises(UpdaterCheckError) as err:
        check_updater(broken, properties=[prop])
    message = str(err.value)
    assert f"- {prop}: " in message and broken.__name__ in message
    assert isinstance(err.value, VFError) and isinstance(err.value, AssertionError)
    assert err.value.report.failures[0].property == prop
    with pytest.raises(UpdaterCheckError, match=f"fails {prop}: ") as single:  # the property's own function
        PROPERTIES[prop](broken)
    assert single.value.property == prop


def test_the_failure_messages_give_the_numbers():
    wind = check_updater(WindsUp, raise_on_failure=False, properties=["end_clamp"]).failures[0].detail
    assert re.search(r"took \d\.\d{3} s to leave the end by 1 cm \(limit 0.4 s\): wind-up", wind), wind
    mutated = check_updater(MutatesBeforeRejecting, raise_on_failure=False, properties=["rejected_updates"]).failures[0].detail
    assert "update([nan, 0, 0]" in mutated, mutated
    random = check_updater(UnseededDither, raise_on_failure=False, properties=["determinism"]).failures[0].detail
    assert "two fresh instances" in random and "sdot first differs at update 0" in random, random
    out = check_updater(LeavesTheRange, raise_on_failure=False, properties=["range"]).failures[0].detail
    assert "propagate(dt/2) gave s = " in out and "outside [0, L]" in out, out


def test_speed_fails_only_beyond_the_period_and_warns_above_a_quarter():
    with pytest.raises(UpdaterCheckError, match=r"speed: median \d+\.\d µs per update .* of its 1 ms period"):
        check_updater(BusyWaits, properties=["speed"])
    slow = type("QuarterBusy", (BusyWaits,), {"fraction": 0.4})
    with pytest.warns(UserWarning, match="warns above 25 %"):
        report = check_updater(slow, properties=["speed"])
    assert report.ok
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_updater("gn", properties=["speed"])


def test_properties_and_skip_select_what_runs():
    report = check_updater("gn", properties=["range", "construction"], skip=["construction"])
    assert [r.property for r in report.results] == ["range"]
    assert set(report.seconds) == {"range"}


def test_a_factory_and_options_are_passed_through():
    report = check_updater(functools.partial(make_updater, "vm", damping=20.0), skip=("speed",))
    assert report.ok and report.updater.startswith("factory") and report.updater.endswith("VirtualMechanismUpdater")
    assert "not checked (built by a factory)" in dict((r.property, r.detail) for r in report.results)["rates"]
    lqt = check_updater("lqt", properties=["rates"], dt=0.005, horizon=100)
    assert "dt = 5 ms = 5 env tick(s)" in lqt.results[0].detail


@pytest.mark.parametrize(
    ("updater", "options", "match"),
    [
        ("newton", {}, "unknown phase updater 'newton'; available: .*gn"),
        (int, {}, "not a PhaseUpdater subclass"),
        (make_updater("gn"), {}, "instance of GaussNewtonUpdater: pass its class"),
        (lambda: make_updater("gn"), {"dt": 0.002}, "a factory takes none"),
        (functools.partial(lambda u: u, make_updater("gn")), {}, "returned the same object twice"),
        (lambda: 3, {}, "built int, not a PhaseUpdater"),
        (42, {}, "got 42"),
        ("gn", {"bogus": 1}, "unknown option.*'bogus'.*valid options are dt"),
        (get_updater_class("gn").__mro__[1], {}, "abstract: implement advance, prepare"),
    ],
)
def test_bad_input_raises_a_vf_error_naming_it(updater, options, match):
    with pytest.raises(VFError, match=match):
        check_updater(updater, **options)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"properties": ["speed", "sped"]}, r"unknown property 'sped' in properties; available: construction, range"),
        ({"skip": "speed"}, "skip must be a collection of property names, got the string 'speed'"),
        ({"raise_on_failure": "yes"}, "raise_on_failure must be True or False"),
    ],
)
def test_bad_checker_arguments(kwargs, match):
    with pytest.raises(VFError, match=match):
        check_updater("gn", **kwargs)


def test_the_report_table():
    report = check_updater("gc", properties=["construction", "end_clamp"])
    lines = str(report).splitlines()
    assert lines[0] == f"check_updater('gc'): 2 properties, 1 passed, 0 failed, 1 not applicable ({report.total_seconds:.1f} s)"
    assert lines[1].split() == ["property", "result", "time", "[s]", "detail"]
    assert lines[2].split()[:2] == ["construction", "pass"] and lines[3].split()[:2] == ["end_clamp", "n/a"]
    assert PROPERTIES["end_clamp"]("gc").startswith("not applicable: the updater does not guide")


def test_the_module_docstring_example_runs(capsys):
    """The example of vf_envs.phase.checker (used by the docs) runs as written, in a module of its own."""
    match = re.search(r"::\n\n(.*?)\n\n(?=\S)", vt.__doc__, re.S)
    assert match, "no literal block in the checker's docstring"
    code = textwrap.dedent(match.group(1))
    module = types.ModuleType("testing_docstring_example")
    sys.modules[module.__name__] = module  # so that its classes pickle, as in a script
    try:
        exec(compile(code, "vf_envs.phase.checker docstring", "exec"), module.__dict__)
    finally:
        sys.modules.pop(module.__name__, None)
    out = capsys.readouterr().out
    assert out.startswith("check_updater(LowPassNearest): 13 properties, 13 passed, 0 failed")


def test_the_checker_keeps_its_first_name():
    """``vf_envs.testing`` is the checker module itself, not a copy of its names."""
    import vf_envs.testing
    from vf_envs.testing import check_updater as first_name

    assert vf_envs.testing is vt and first_name is check_updater


@pytest.mark.parametrize("kwargs", [{"properties": []}, {"properties": ["range"], "skip": ["range"]}])
def test_a_check_of_nothing_is_refused(kwargs):
    with pytest.raises(VFError, match="nothing to check"):
        check_updater("gn", **kwargs)
