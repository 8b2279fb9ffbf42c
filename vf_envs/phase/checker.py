"""Conformance checks for phase updaters, your own included: :func:`check_updater`.

The updater counterpart of Gymnasium's ``check_env``. A phase updater is a
:class:`~vf_envs.phase.PhaseUpdater` subclass (README, "Adding an updater");
:func:`check_updater` runs on fresh instances of it the properties that every
built-in updater has (``tests/phase/test_conformance.py`` runs these same
functions over them) and returns an :class:`UpdaterReport`: each property,
whether it holds and what was measured. By default a failed property raises
:class:`UpdaterCheckError`, which lists every failed property with its
numbers. The properties, in the order they run, are the keys of
:data:`PROPERTIES`; each is also a function of this module (``check_<name>``)
that raises :class:`UpdaterCheckError` when it fails and returns what it
measured otherwise.

Example: a phase at the nearest point (eq. 5) to a low-passed hand position,
checked before it is registered or used in an env::

    from dataclasses import dataclass

    from vf_envs import VFError
    from vf_envs.phase import Diagnostics, PhaseUpdater, UpdaterConfig
    from vf_envs.phase.checker import check_updater


    @dataclass(frozen=True)
    class LowPassNearestConfig(UpdaterConfig):
        dt: float = 0.001                     # [s], the env's 1 kHz control tick
        time_constant: float = 0.02           # [s] of the low-pass on the hand position

        def __post_init__(self):
            super().__post_init__()
            if not self.time_constant > 0:
                raise VFError(f"time_constant must be > 0 s, got {self.time_constant!r}")


    class LowPassNearest(PhaseUpdater):
        # s = argmin |x_f - μ(s)| (eq. 5), x_f the hand position x low-passed

        Config = LowPassNearestConfig

        def prepare(self, curve, s0):         # per episode: the filter starts on the curve
            self._x_filtered = curve.position(s0)

        def advance(self, x, xdot):           # x, xdot: validated (3,) arrays
            st, dt = self.state, self.dt
            gain = dt / (self.config.time_constant + dt)
            self._x_filtered = self._x_filtered + gain * (x - self._x_filtered)
            hit = self.curve.closest(self._x_filtered)
            step = float(self.curve.phase_difference(hit.s, st.s))   # a closed curve's seam: the shorter way
            sdot = step / dt
            self._diagnostics = Diagnostics(iterations=1, residual=hit.distance, converged=not hit.ambiguous)
            return st.s + step, sdot, (sdot - st.sdot) / dt   # the base class applies the end rule (or wraps s)


    report = check_updater(LowPassNearest, time_constant=0.01)   # raises UpdaterCheckError if one fails
    print(report)                                                # a table: property, result, time, detail
    assert report.ok

``check_updater("gn")`` checks a registered updater by name; decorate your
class with :func:`vf_envs.phase.register_updater` to use it in the envs. The
checks need no simulator and take under a second for most built-in updaters
(2-4 s for the exact nearest point, whose every update is a global search),
after 0.5-1 s building their curves once per process. Each property has a
time limit (``time_limit``, :data:`PROPERTY_TIME_LIMIT` = 120 s by default):
an updater that hangs fails the property it hangs in, and the checks go on
(docs/design.md §9). Keyword arguments other than ``raise_on_failure``,
``properties``, ``skip`` and ``time_limit`` go to the updater's constructor: ``check_updater("lqt", dt=0.005, horizon=100)``
checks the LQT at 5 ms (a factory, e.g. ``functools.partial``, passes options
of those names).
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import inspect
import math
import pickle
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from vf_envs._time_limit import TimeLimitExpired, interrupt_after
from vf_envs._time_limit import where as _stopped_at
from vf_envs._validation import boolean
from vf_envs.curves import Curve, library
from vf_envs.errors import VFError
from vf_envs.phase.base import Diagnostics, PhaseState, PhaseUpdater, UpdaterConfig
from vf_envs.phase.comparison import time_updates
from vf_envs.phase.registry import get_updater_class, make_updater
from vf_envs.phase.replay import ReplayResult, replay
from vf_envs.phase.scenarios import Motion, arc_centre_pass

__all__ = [
    "PROPERTIES",
    "PROPERTY_TIME_LIMIT",
    "SPEED_FAIL_FRACTION",
    "SPEED_WARN_FRACTION",
    "PropertyResult",
    "UpdaterCheckError",
    "UpdaterReport",
    "check_construction",
    "check_convergence",
    "check_determinism",
    "check_diagnostics",
    "check_end_clamp",
    "check_near_eds",
    "check_no_aliasing",
    "check_propagate",
    "check_range",
    "check_rates",
    "check_rejected_updates",
    "check_speed",
    "check_updater",
]

#: ``speed`` fails when the median update takes longer than this fraction of the updater's own period.
SPEED_FAIL_FRACTION = 1.0
#: ``speed`` passes with a warning above this fraction of the period.
SPEED_WARN_FRACTION = 0.25
#: [s] :func:`check_updater`'s default time limit per property: 30 times the slowest built-in updater's slowest
#: property (the exact nearest point's, about 4 s), and room for a first run's numba compile on a cold cache.
PROPERTY_TIME_LIMIT = 120.0

_CIRCLE_RADIUS = 0.1  # [m]
_CIRCLE_CENTER = (0.0, 0.0, 0.0)  # [m]; given explicitly so that the checks do not follow the library's defaults
_STATE_FIELDS = ("s", "sdot", "sddot")
_REPLAY_FIELDS = ("s", "sdot", "sddot", "iterations", "residual", "converged")


# ------------------------------------------------------------------ results
class UpdaterCheckError(VFError, AssertionError):
    """An updater fails a conformance property.

    A :class:`~vf_envs.VFError` like every error of the package, and an
    :class:`AssertionError` like Gymnasium's ``check_env`` failures, so that a
    test runner reports it as a failed test.

    Attributes:
        property: the failed property's name (None for a whole report).
        report: the :class:`UpdaterReport` of :func:`check_updater` (None from
            a single ``check_<name>`` function).
    """

    def __init__(self, message: str, *, property: str | None = None, report: UpdaterReport | None = None) -> None:
        super().__init__(message)
        self.property = property
        self.report = report


class PropertyResult(NamedTuple):
    """One row of an :class:`UpdaterReport`.

    Attributes:
        property: the property's name (a key of :data:`PROPERTIES`).
        passed: True, False, or None when it does not apply (e.g. the end
            clamp for an updater that does not guide, ``guides = False``).
        detail: what was measured, or why it failed.
    """

    property: str
    passed: bool | None
    detail: str


@dataclass(frozen=True)
class UpdaterReport:
    """The outcome of :func:`check_updater`.

    Attributes:
        updater: what was checked, e.g. ``'gn'`` or ``LowPassNearest``.
        results: one :class:`PropertyResult` per property run, in order.
        seconds: wall time per property [s].
    """

    updater: str
    results: tuple[PropertyResult, ...]
    seconds: Mapping[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when no property failed (those that do not apply do not count)."""
        return not self.failures

    @property
    def failures(self) -> tuple[PropertyResult, ...]:
        """The failed properties."""
        return tuple(r for r in self.results if r.passed is False)

    @property
    def total_seconds(self) -> float:
        """Wall time of all the checks [s]."""
        return float(sum(self.seconds.values()))

    def summary(self) -> str:
        """One line: how many properties passed, failed and did not apply."""
        counts = [sum(r.passed is v for r in self.results) for v in (True, False, None)]
        parts = [f"{counts[0]} passed", f"{counts[1]} failed"] + ([f"{counts[2]} not applicable"] if counts[2] else [])
        n = len(self.results)
        what = f"{n} propert{'y' if n == 1 else 'ies'}, {', '.join(parts)}"
        return f"check_updater({self.updater}): {what} ({self.total_seconds:.1f} s)"

    def __str__(self) -> str:
        word = {True: "pass", False: "FAIL", None: "n/a"}
        width = max([len("property"), *(len(r.property) for r in self.results)])
        rows = [self.summary(), f"{'property':<{width}}  result  time [s]  detail"]
        for r in self.results:
            rows.append(f"{r.property:<{width}}  {word[r.passed]:<6}  {self.seconds.get(r.property, 0.0):8.2f}  {r.detail}")
        return "\n".join(rows)


class _NotApplicable(Exception):
    """Raised by a property that does not apply to the updater (the reason is the message)."""


def _fail(message: str) -> None:
    raise UpdaterCheckError(message)


def _require(condition: Any, message: str) -> None:
    if not condition:
        _fail(message)


# ------------------------------------------------------------------ subject
@dataclass(frozen=True)
class _Subject:
    """What is checked: a way to build fresh instances, and what is known about them."""

    make: Callable[[], PhaseUpdater]
    cls: type[PhaseUpdater]
    options: Mapping[str, Any] | None  # None: built by the caller's factory
    name: str | None  # the registered name asked for
    label: str
    guides: bool


def _subject(updater: Any, options: Mapping[str, Any]) -> _Subject:
    """Validate ``check_updater``'s first argument and options into a :class:`_Subject`."""
    if isinstance(updater, _Subject):
        return updater
    allowed = "a registered updater name, a PhaseUpdater subclass, or a zero-argument factory returning a new updater"
    name, known = None, dict(options)
    if isinstance(updater, str):
        get_updater_class(updater)  # an unknown name: VFError listing the registered ones
        name, label, make = updater, repr(updater), functools.partial(make_updater, updater, **options)
    elif isinstance(updater, type):
        if not issubclass(updater, PhaseUpdater):
            raise VFError(f"updater must be {allowed}; got the class {updater.__qualname__}, not a PhaseUpdater subclass")
        if inspect.isabstract(updater):
            missing = ", ".join(sorted(updater.__abstractmethods__))
            raise VFError(f"updater {updater.__qualname__} is abstract: implement {missing}")
        label, make = updater.__qualname__, functools.partial(updater, **options)
    elif isinstance(updater, PhaseUpdater):
        raise VFError(f"updater must be {allowed}; got an instance of {type(updater).__qualname__}: "
                      "pass its class (the checks need fresh instances)")  # fmt: skip
    elif callable(updater):
        if options:
            raise VFError(f"options ({', '.join(sorted(options))}) go to an updater's constructor; a factory takes "
                          "none (bind them in the factory, e.g. functools.partial)")  # fmt: skip
        label, make, known = f"factory {getattr(updater, '__qualname__', repr(updater))}", updater, None
    else:
        raise VFError(f"updater must be {allowed}; got {updater!r}")
    first, second = _construct(make, label), _construct(make, label)
    if first is second:
        raise VFError(f"{label} returned the same object twice; it must build a new updater at every call")
    if known is None:
        label = f"{label} -> {type(first).__qualname__}"
    return _Subject(make, type(first), known, name, label, bool(first.guides))


def _construct(make: Callable[[], Any], label: str) -> PhaseUpdater:
    try:
        upd = make()
    except VFError:
        raise  # a bad option: the message names it
    except Exception as exc:
        raise VFError(f"constructing {label} raised {type(exc).__name__}: {exc}") from exc
    if not isinstance(upd, PhaseUpdater):
        raise VFError(f"{label} built {type(upd).__qualname__}, not a PhaseUpdater")
    return upd


# --------------------------------------------------------- scenario helpers
@functools.lru_cache(maxsize=1)
def _curves() -> dict[str, Curve]:
    """The checks' curves, built once per process (about a second)."""
    return {
        "line": Curve.from_points([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]], spacing=0.005),  # 0.5 m along x
        "circle": library.circle(radius=_CIRCLE_RADIUS, center=_CIRCLE_CENTER),  # seam at -π/2, counter-clockwise
        "monitor": library.monitor_path(),  # 3.5 m, curvature up to 31 1/m
        "arc": library.arc(),  # the center-reaching arc, r = 10 cm
    }


def _circle_s(angle: float) -> float:
    """Arc length of the point at ``angle`` on the checks' circle (start -π/2, counter-clockwise)."""
    return _CIRCLE_RADIUS * ((angle + np.pi / 2) % (2 * np.pi))


@functools.lru_cache(maxsize=1)
def _env_tick() -> float:
    """The env's default control period [s]: ``control_dt``, which defaults to ``physics_dt`` (1 ms)."""
    from vf_envs.envs.vf_env import VirtualFixtureEnv

    params = inspect.signature(VirtualFixtureEnv).parameters
    control = params["control_dt"].default
    return float(params["physics_dt"].default if control is None else control)


def _ticks(upd: PhaseUpdater, seconds: float) -> int:
    return max(1, int(round(seconds / upd.dt)))


def _wobble(curve: Curve, n: int, dt: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """EE wandering along the curve at 7 cm/s with a smooth 1 cm offset and 1 cm/s velocity noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    s = np.clip(0.05 + 0.07 * t, 0, curve.length)
    xs = curve.position(s) + 0.01 * np.c_[np.sin(3 * t), np.cos(2 * t), 0.3 * np.sin(t)]
    xd = np.gradient(xs, dt, axis=0) + rng.normal(0.0, 0.01, xs.shape)
    return xs, xd


def _first_difference(a: ReplayResult, b: ReplayResult) -> str | None:
    """Where two replays first differ in any bit (None: nowhere)."""
    for name in _REPLAY_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if not np.array_equal(x, y, equal_nan=True):
            same = (x == y) | (np.isnan(x) & np.isnan(y)) if x.dtype.kind == "f" else x == y
            differ = ~same
            k = int(np.flatnonzero(differ)[0])
            return f"{name} first differs at update {k}: {x[k]!r} vs {y[k]!r}"
    return None


def _show(value: Any) -> str:
    return repr(value.tolist()) if isinstance(value, np.ndarray) else repr(value)


@contextlib.contextmanager
def _scenario(what: str) -> Iterator[None]:
    """An exception the updater raises inside fails the property, naming ``what`` was being done."""
    try:
        yield
    except (UpdaterCheckError, _NotApplicable):
        raise
    except Exception as exc:
        raise UpdaterCheckError(f"{what}: the updater raised {type(exc).__name__}: {exc}") from exc


def _guiding_only(subject: _Subject) -> None:
    if not subject.guides:
        raise _NotApplicable("the updater does not guide (guides = False): its phase need not follow the EE")


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except Exception:  # e.g. diagnostics holding arrays
        return a is b


# ---------------------------------------------------------------- registry
#: Property name -> its check function (``check_<name>``), in the order :func:`check_updater` runs them.
PROPERTIES: dict[str, Callable[..., str]] = {}
_IMPLEMENTATIONS: dict[str, Callable[[_Subject], str]] = {}


_COMMON_DOC = """

    Args:
        updater: what :func:`check_updater` takes: a registered name, a
            :class:`PhaseUpdater` subclass or a zero-argument factory.
        **options: the updater's constructor options (not with a factory).

    Returns:
        What was measured (or why the property does not apply).

    Raises:
        UpdaterCheckError: when the property fails, with the numbers.
        VFError: for a bad ``updater`` or option.
    """


def _property(name: str) -> Callable[[Callable[[_Subject], str]], Callable[..., str]]:
    """Register a property: ``impl(subject) -> detail`` becomes the public ``check_<name>(updater, **options)``."""

    def decorator(impl: Callable[[_Subject], str]) -> Callable[..., str]:
        def check(updater: Any, /, **options: Any) -> str:
            subject = _subject(updater, options)
            try:
                return impl(subject)
            except _NotApplicable as exc:
                return f"not applicable: {exc}"
            except UpdaterCheckError as exc:
                raise UpdaterCheckError(f"{subject.label} fails {name}: {exc}", property=name) from exc

        check.__name__ = check.__qualname__ = f"check_{name}"
        check.__module__ = impl.__module__
        check.__doc__ = (impl.__doc__ or "").rstrip() + _COMMON_DOC
        PROPERTIES[name] = check
        _IMPLEMENTATIONS[name] = impl
        return check

    return decorator


# --------------------------------------------------------------- properties
@_property("construction")
def check_construction(subject: _Subject) -> str:
    """Default construction and option checks.

    A fresh instance is a :class:`PhaseUpdater` with a frozen
    :class:`UpdaterConfig` (what the env's ``updater_kwargs`` build), its
    registered name when asked for by name, a period dt > 0 and no
    diagnostics before its first update. Bad options (dt of -0.01, 0, NaN or
    "fast", an unknown keyword) raise a :class:`VFError`; an unknown keyword's
    message lists the valid options (or names the keyword, for an updater
    that takes none). No paper equation: the contract of
    :mod:`vf_envs.phase.base`.
    """
    upd = subject.make()
    _require(isinstance(upd, PhaseUpdater), f"built {type(upd).__qualname__}, not a PhaseUpdater")
    if subject.name is not None:
        _require(upd.name == subject.name, f"made by the name {subject.name!r}, its name is {upd.name!r}")
    cfg = upd.config
    _require(isinstance(cfg, UpdaterConfig), f"config is a {type(cfg).__qualname__}, not an UpdaterConfig")
    params = getattr(type(cfg), "__dataclass_params__", None)
    _require(params is not None and params.frozen, f"config {type(cfg).__qualname__} is not a frozen dataclass")
    real = isinstance(upd.dt, (int, float, np.integer, np.floating)) and not isinstance(upd.dt, bool)
    _require(real and math.isfinite(upd.dt) and upd.dt > 0, f"dt = {upd.dt!r}; must be a number > 0 [s]")
    _require(upd.diagnostics.iterations == 0,
             f"diagnostics before any update report {upd.diagnostics.iterations} iterations; expected 0")  # fmt: skip
    if subject.options is None:
        return f"dt = {upd.dt:g} s, config {type(cfg).__name__}; bad options not checked (built by a factory)"
    for bad in ({"dt": -0.01}, {"dt": 0.0}, {"dt": float("nan")}, {"dt": "fast"}, {"no_such_option": 1}, {"bogus": 1}):
        try:
            subject.cls(**{**subject.options, **bad})
        except VFError as exc:
            message = str(exc)
            continue
        except Exception as exc:
            _fail(f"{subject.cls.__qualname__}(**{bad!r}) raised {type(exc).__name__} ({exc}), not a VFError")
        _fail(f"{subject.cls.__qualname__}(**{bad!r}) was accepted; a bad option must raise VFError")
    takes_options = _accepts_options(subject)
    if takes_options:  # the message of the last, {"bogus": 1}
        _require("valid options are dt" in message, f"an unknown keyword's message does not list the valid options: {message!r}")
    else:
        _require("bogus" in message, f"an unknown keyword's message does not name it: {message!r}")
    fields = ", ".join(f.name for f in dataclasses.fields(cfg) if f.init) if takes_options else "none"
    return f"dt = {upd.dt:g} s, config {type(cfg).__name__} (options: {fields}); 6 bad options refused with VFError"


def _accepts_options(subject: _Subject) -> bool:
    """Whether the class takes keyword options at all (the null updater "gc" takes none); options must be known."""
    try:
        subject.cls(**{**subject.options, "dt": subject.make().dt})
    except VFError:
        return False
    return True


@_property("range")
def check_range(subject: _Subject) -> str:
    """The phase stays in [0, L] and finite.

    Eq. 5 (and eq. 12) restricts s to [0, MΔ] = [0, L]. Checked on a 3 s
    wobble along the 3.5 m monitor path, and on the 0.5 m line with the EE
    going 15 cm out to 10 cm past each end and back at 0.2 m/s, where after
    every update the state the env reads between updates,
    ``propagate(dt/2)``, is checked too.
    """
    curves = _curves()
    monitor, line = curves["monitor"], curves["line"]
    upd = subject.make()
    xs, xd = _wobble(monitor, _ticks(upd, 3.0), upd.dt)
    with _scenario("wobble along the monitor path"):
        r = replay(upd, monitor, xs, xd, s0=0.05)
    for name in _STATE_FIELDS:
        values = getattr(r, name)
        if not np.isfinite(values).all():
            first = int(np.flatnonzero(~np.isfinite(values))[0])
            _fail(f"{name} not finite at update {first} of a wobble along the monitor path")
    out = (r.s < 0.0) | (r.s > monitor.length)
    if out.any():
        _fail(f"s = {r.s[out][0]!r} at update {int(np.flatnonzero(out)[0])} of a wobble along the monitor path, outside "
              f"[0, L] = [0, {monitor.length!r}]")  # fmt: skip
    for end, s0 in (("end", line.length - 0.05), ("start", 0.05)):
        outward = 1.0 if end == "end" else -1.0
        upd = subject.make()
        n = _ticks(upd, 0.75)
        times = np.r_[np.arange(n), np.arange(n, 0, -1)] * upd.dt  # out, then back
        with _scenario(f"EE going past the {end} of the line and back"):
            upd.reset(line, s0)
            for k, t in enumerate(times):
                x = np.array([s0 + outward * 0.2 * t, 0.01, 0.0])
                st = upd.update(x, np.array([outward * (0.2 if k < n else -0.2), 0.0, 0.0]))
                half = upd.propagate(0.5 * upd.dt)
                for label, state in (("update", st), ("propagate(dt/2)", half)):
                    if not np.isfinite(state.as_array()).all():
                        _fail(f"{label} gave a non-finite state {state} with the EE going past the {end} of the line")
                    if not 0.0 <= state.s <= line.length:
                        _fail(f"{label} gave s = {state.s!r}, outside [0, L] = [0, {line.length!r}], with the EE "
                              f"{abs(x[0] - s0):.3f} m on its way past the {end} of the line")  # fmt: skip
    return (f"s in [0, L] and finite over {r.s.size} updates on the monitor path, and on the line with the EE 10 cm past "
            "each end (updates and propagate(dt/2))")  # fmt: skip


@_property("end_clamp")
def check_end_clamp(subject: _Subject) -> str:
    """The end of the curve clamps the phase without wind-up.

    Eq. 5 constrains s to [0, L]; at an end, the outward ṡ and s̈ must be
    zero, or they reach the reference through eq. 4 (μ̇ = μ'ṡ,
    μ̈ = μ''ṡ² + μ's̈) while s cannot move, and an integrator inside the
    updater winds up. On the 0.5 m line: pushed 0.2 m past the end at
    0.1 m/s for 1 s, s = L exactly with ṡ ≤ 0 and s̈ ≤ 0; then, with the EE
    0.1 m back from the end and at rest, s leaves the end by 1 cm within
    0.4 s. The same at the start (pushed 0.3 m before it for 0.5 s: s = 0,
    ṡ ≥ 0, s̈ ≥ 0; then back at 0.1 m, s > 1 cm within 0.4 s).
    """
    _guiding_only(subject)
    line = _curves()["line"]
    length, limit = line.length, 0.4
    upd = subject.make()
    with _scenario("EE pushed past the end"):
        upd.reset(line, length - 0.05)
        beyond = np.array([length + 0.2, 0.01, 0.0])
        for _ in range(_ticks(upd, 1.0)):
            st = upd.update(beyond, np.array([0.1, 0.0, 0.0]))
    _require(st.s == length, f"after 1 s pushed 0.2 m past the end, s = {st.s!r}, not L = {length!r}")
    _require(st.sdot <= 0.0 and st.sddot <= 0.0, f"at the end ṡ = {st.sdot!r}, s̈ = {st.sddot!r}; the outward parts must be 0")
    end_left = _leave_time(upd, np.array([length - 0.1, 0.01, 0.0]), lambda s: s < length - 0.01, limit, "end")
    upd = subject.make()
    with _scenario("EE pushed before the start"):
        upd.reset(line, 0.02)
        for _ in range(_ticks(upd, 0.5)):
            st = upd.update(np.array([-0.3, 0.0, 0.0]), np.array([-0.1, 0.0, 0.0]))
    _require(st.s == 0.0, f"after 0.5 s pushed 0.3 m before the start, s = {st.s!r}, not 0")
    _require(st.sdot >= 0.0 and st.sddot >= 0.0, f"at the start ṡ = {st.sdot!r}, s̈ = {st.sddot!r}; the outward parts must be 0")
    start_left = _leave_time(upd, np.array([0.1, 0.01, 0.0]), lambda s: s > 0.01, limit, "start")
    return (f"s = L, and 0, with no outward rate; left the end in {1e3 * end_left:.0f} ms and the start in "
            f"{1e3 * start_left:.0f} ms after turning back (limit {1e3 * limit:.0f} ms)")


@_property("wrapping")
def check_wrapping(subject: _Subject) -> str:
    """On a closed curve the phase laps it: s wraps at the seam, with no jump in s or ṡ there.

    The checks' circle (r = 10 cm) is closed (:attr:`Curve.closed`): μ(s + L) = μ(s). The EE runs round it at
    0.1 m/s for 1.25 laps from 6 cm before the seam. Every s must lie in [0, L); the phase, unwrapped, must
    follow the EE round the seam (within 2 cm of it after the first 0.5 s), and its largest step and largest
    change of ṡ in the ticks at the seam may be at most twice the largest in the 0.1 s either side of them
    (plus 1e-9 m and 1e-9 m/s, the rounding). An updater that clamps at the seam stops there and fails.
    """
    _guiding_only(subject)
    circle = _curves()["circle"]
    length, speed = circle.length, 0.1
    upd = subject.make()
    start = length - 0.06
    with _scenario("the EE lapping the closed circle"):
        upd.reset(circle, start)
        n = _ticks(upd, 1.25 * length / speed)
        s = np.empty(n)
        sdot = np.empty(n)
        for k in range(n):
            along = start + speed * (k + 1) * upd.dt
            x = circle.position(along)
            st = upd.update(x, speed * circle.d1(along))
            s[k], sdot[k] = st.s, st.sdot
    _require(np.isfinite(s).all() and (s >= 0.0).all() and (s < length).all(),
             f"s left [0, L) on the closed circle: from {s.min()!r} to {s.max()!r} (L = {length!r})")  # fmt: skip
    unwrapped = np.unwrap(np.concatenate([[start], s]), period=length)[1:]
    travelled = start + speed * (np.arange(n) + 1) * upd.dt
    settled = np.arange(n) * upd.dt >= 0.5
    lag = float(np.max(np.abs(unwrapped - travelled)[settled]))
    _require(lag <= 0.02, f"the phase did not follow the EE round the seam: {1e2 * lag:.1f} cm behind or ahead "
                          f"(limit 2 cm); it ended at s = {s[-1]:.4f} m, the EE at {np.mod(travelled[-1], length):.4f} m")
    step = np.abs(np.diff(unwrapped))
    rate = np.abs(np.diff(sdot))
    crossings = np.flatnonzero(np.abs(np.diff(s)) > 0.5 * length)
    _require(crossings.size > 0, "the phase never crossed the seam")
    seam = np.zeros(n - 1, dtype=bool)
    seam[np.clip(np.concatenate([crossings - 1, crossings, crossings + 1]), 0, n - 2)] = True
    near = np.zeros(n - 1, dtype=bool)
    width = _ticks(upd, 0.1)
    for c in crossings:
        near[max(c - width, 0) : c + width + 1] = True
    inner = near & ~seam
    for what, values, floor in (("step of s", step, 1e-9), ("change of ṡ", rate, 1e-9)):
        at, elsewhere = float(values[seam].max()), float(values[inner].max())
        _require(at <= 2.0 * elsewhere + floor, f"the {what} at the seam is {at:.3g}, more than twice the largest "
                                                f"in the 0.1 s either side ({elsewhere:.3g})")  # fmt: skip
    return (f"1.25 laps: s in [0, L), {1e3 * lag:.2f} mm from the EE, the largest step at the seam {step[seam].max():.2e} m "
            f"(either side {step[inner].max():.2e} m)")


def _leave_time(upd: PhaseUpdater, x: np.ndarray, left: Callable[[float], bool], limit: float, end: str) -> float:
    """Time [s] from turning back to ``x`` (at rest) until ``left(s)``; fails unless it is under ``limit``.

    Watched for up to 5 s, so that a failure says how long it took.
    """
    watch = 5.0
    with _scenario(f"EE turned back from the {end}"):
        for k in range(_ticks(upd, watch)):
            if left(upd.update(x, np.zeros(3)).s):
                _require(k * upd.dt < limit, f"after turning back, s took {k * upd.dt:.3f} s to leave the {end} by 1 cm "
                         f"(limit {limit} s): wind-up")  # fmt: skip
                return k * upd.dt
    _fail(f"after turning back, s did not leave the {end} by 1 cm within {watch:g} s (limit {limit} s; s = {upd.state.s!r} "
          "then): wind-up")  # fmt: skip


@_property("convergence")
def check_convergence(subject: _Subject) -> str:
    """The phase converges to the nearest point s* of eq. 5 from a nearby start.

    With the EE held on the curve at s* = 0.25 m (the 0.5 m line and the
    r = 10 cm circle) and the phase started 2 cm before or after it, after
    2 s: |s - s*| < 1e-4 m and |ṡ| < 1e-2 m/s (where the first-order
    condition, eq. 6a, holds).
    """
    _guiding_only(subject)
    curves = _curves()
    s_target, worst_error, worst_rate = 0.25, 0.0, 0.0
    for which in ("line", "circle"):
        curve = curves[which]
        x = curve.position(s_target)
        for s0 in (s_target - 0.02, s_target + 0.02):
            upd = subject.make()
            with _scenario(f"EE held on the {which}"):
                upd.reset(curve, s0)
                for _ in range(_ticks(upd, 2.0)):
                    st = upd.update(x, np.zeros(3))
            error, rate = abs(st.s - s_target), abs(st.sdot)
            _require(error < 1e-4, f"on the {which} from s0 = {s0:g} m, after 2 s s = {st.s!r}, "
                     f"{error:.3g} m from s* = {s_target} m (limit 1e-4 m)")  # fmt: skip
            _require(rate < 1e-2, f"on the {which} from s0 = {s0:g} m, after 2 s ṡ = {st.sdot!r} (limit |ṡ| < 1e-2 m/s)")
            worst_error, worst_rate = max(worst_error, error), max(worst_rate, rate)
    return (f"from ±2 cm on the line and the circle: |s - s*| ≤ {worst_error:.1e} m (limit 1e-4), "
            f"|ṡ| ≤ {worst_rate:.1e} m/s (limit 1e-2) after 2 s")


@_property("near_eds")
def check_near_eds(subject: _Subject) -> str:
    """Finite phase where the nearest point degenerates (the EDS, eqs. 8-11).

    At a Euclidean distance singularity (eq. 11) eq. 5 has no unique
    solution and the nearest-point rate of eq. 10 divides by
    1 - (x - μ)ᵀμ'' → 0 (eq. 8). The phase must stay finite and in [0, L]
    with the EE held for 0.5 s exactly at the centre of the r = 10 cm
    circle (every point of it nearest), 10 m away (on the EDS of the
    circle's farthest point, beyond its osculating centre) and on the
    curve at rest, from s0 = 0, 0.3 m and L; and while the EE crosses the
    center-reaching arc at 5 cm/s on a chord 1 mm from its osculating
    centre (paper Fig. 1), where the nearest point swings across the arc at
    ṡ* ≈ r v/ε = 5 m/s. Reported: the peak |ṡ| of that pass.
    """
    curves = _curves()
    circle, arc = curves["circle"], curves["arc"]
    centre = np.array(_CIRCLE_CENTER)
    points = {"the circle's centre": centre, "10 m away": centre + [10.0, -3.0, 2.0], "on the circle": circle.position(0.3)}
    for where, x in points.items():
        for s0 in (0.0, 0.3, circle.length):
            upd = subject.make()
            with _scenario(f"EE held at {where} from s0 = {s0:g}"):
                upd.reset(circle, s0)
                for k in range(_ticks(upd, 0.5)):
                    st = upd.update(x, np.zeros(3))
                    if not (np.isfinite(st.as_array()).all() and 0.0 <= st.s <= circle.length):
                        _fail(f"EE held at {where} from s0 = {s0:g}: state {st} at update {k}, not finite in [0, L]")
    upd = subject.make()
    offset, speed = 0.001, 0.05
    chord = arc_centre_pass(arc, offset, speed, upd.dt)
    with _scenario("EE crossing the arc's centre"):
        r = replay(upd, arc, chord.x, chord.xdot, arc.closest(chord.x[0]).s)
    _require(np.isfinite(np.c_[r.s, r.sdot, r.sddot]).all(), "EE crossing the arc's centre: a state is not finite")
    _require(((r.s >= 0.0) & (r.s <= arc.length)).all(), "EE crossing the arc's centre: s outside [0, L]")
    radius = 1.0 / float(arc.curvature(arc.length / 2))
    return (f"finite in [0, L] at the circle's centre, 10 m away and at rest; crossing the arc {1e3 * offset:g} mm from "
            f"its centre: peak |ṡ| {np.abs(r.sdot).max():.3g} m/s, |s̈| {np.abs(r.sddot).max():.3g} m/s² "
            f"(eq. 10: r v/ε = {radius * speed / offset:.3g} m/s)")


@_property("rejected_updates")
def check_rejected_updates(subject: _Subject) -> str:
    """Bad input raises a VFError and leaves no trace.

    ``update`` before ``reset`` raises a VFError that says to call reset;
    ``reset`` with s0 outside [0, L] or NaN, or with something that is not
    a Curve, raises. After a good update, each of 5 bad measurements (NaN,
    inf, shape (2,) or (3, 1), a string) and 2 bad resets raises a VFError
    and leaves the state, the diagnostics and the curve as they were; the
    next good update gives what a deep copy taken before the bad calls
    gives (a copy, not a twin, so that an updater that is merely not
    deterministic fails ``determinism`` instead). No paper equation: the
    contract of :meth:`PhaseUpdater.update`.
    """
    circle = _curves()["circle"]
    upd = subject.make()
    try:
        upd.update(np.zeros(3), np.zeros(3))
    except VFError as exc:
        _require("reset" in str(exc), f"update before reset raised VFError({str(exc)!r}), which does not say to call reset")
    except Exception as exc:
        _fail(f"update before reset raised {type(exc).__name__} ({exc}), not a VFError")
    else:
        _fail("update before reset was accepted; it must raise VFError")
    for bad in (-0.01, circle.length + 0.01, float("nan")):
        _expect_vf_error(f"reset(curve, s0={bad!r})", upd.reset, circle, bad)
    _expect_vf_error("reset('circle', 0.0)", upd.reset, "circle", 0.0)
    x, xd = circle.position(0.12), np.array([0.0, 0.05, 0.0])
    with _scenario("a good update"):
        upd.reset(circle, 0.1)
        upd.update(x, xd)
    before, diagnostics, snapshot = upd.state, upd.diagnostics, copy.deepcopy(upd)
    bad_measurements = [([np.nan, 0, 0], xd), (x, [0, np.inf, 0]), (np.zeros(2), xd), (x, np.zeros((3, 1))), ("abc", xd)]
    bad_calls = [(f"update({_show(bx)}, {_show(bxd)})", "update", (bx, bxd)) for bx, bxd in bad_measurements]
    bad_calls += [("reset(curve, s0=-0.01)", "reset", (circle, -0.01)), ("reset('circle', 0.0)", "reset", ("circle", 0.0))]
    for what, method, args in bad_calls:
        _expect_vf_error(what, getattr(upd, method), *args)
        _require(upd.state == before, f"the rejected {what} changed the state from {before} to {upd.state}")
        _require(_same(upd.diagnostics, diagnostics),
                 f"the rejected {what} changed the diagnostics from {diagnostics} to {upd.diagnostics}")  # fmt: skip
        _require(upd.curve is circle, f"the rejected {what} changed the curve")
        with _scenario(f"a good update after the rejected {what}"):
            got = copy.deepcopy(upd).update(x, xd)
        want = copy.deepcopy(snapshot).update(x, xd)
        _require(got == want, f"the rejected {what} left a trace: the next update gives {got}, without it {want}")
    with _scenario("a good update after the rejected calls"):
        final = upd.update(x, xd)
    _require(final == snapshot.update(x, xd), "after the rejected calls the next update differs from a copy's taken before them")
    return (f"{len(bad_calls)} bad calls after an update and 5 before (update before reset, bad s0, a non-curve) raised "
            "VFError; the state, the diagnostics and the next update as without them")


def _expect_vf_error(what: str, call: Callable[..., Any], *args: Any) -> None:
    try:
        call(*args)
    except VFError:
        return
    except Exception as exc:
        _fail(f"{what} raised {type(exc).__name__} ({exc}), not a VFError")
    _fail(f"{what} was accepted; it must raise VFError")


@_property("determinism")
def check_determinism(subject: _Subject) -> str:
    """Same inputs, same bits: fresh instances, a reset, a pickle or a deep copy.

    Two fresh instances replaying the same 1 s wobble along the circle give
    identical s, ṡ, s̈, iterations, residuals and convergence flags, to the
    last bit; so does the first of them replayed again after its reset
    (no state kept across episodes, no global or unseeded random state),
    with an episode of another instance on the line before each.
    Halfway through a run on the monitor path, a pickle round trip and a
    deep copy have the same state and config and continue identically.
    No paper equation: rollouts are reproduced bit for bit
    (docs/design.md §1).
    """
    curves = _curves()
    circle, monitor = curves["circle"], curves["monitor"]
    first = subject.make()
    xs, xd = _wobble(circle, _ticks(first, 1.0), first.dt, seed=3)
    line = curves["line"]
    xs_other, xd_other = _wobble(line, 50, first.dt, seed=4)
    with _scenario("a wobble along the circle"):
        a = replay(first, circle, xs, xd, s0=0.05)
        replay(subject.make(), line, xs_other, xd_other, s0=0.05)  # another episode in between: shared state shows
        b = replay(subject.make(), circle, xs, xd, s0=0.05)
        diff = _first_difference(a, b)
        _require(diff is None, f"two fresh instances given the same {xs.shape[0]} inputs differ: {diff}")
        replay(subject.make(), line, xs_other, xd_other, s0=0.05)
        again = replay(first, circle, xs, xd, s0=0.05)
        diff = _first_difference(a, again)
        _require(diff is None, f"the same instance replayed after its reset differs from its first episode: {diff}")
    for how, clone in (("pickle round trip", _pickle_round_trip), ("deep copy", copy.deepcopy)):
        upd = subject.make()
        xs2, xd2 = _wobble(monitor, 60, upd.dt, seed=1)
        with _scenario(f"a wobble along the monitor path, and a {how} of the updater"):
            upd.reset(monitor, 0.05)
            for i in range(30):
                upd.update(xs2[i], xd2[i])
            other = clone(upd)
            _require(other.state == upd.state and other.config == upd.config, f"a {how} has another state or config")
            for i in range(30, 60):
                p, q = upd.update(xs2[i], xd2[i]), other.update(xs2[i], xd2[i])
                _require(p == q, f"a {how} taken after 30 updates continues differently at update {i}: {q} vs {p}")
    return (f"bit-identical over {xs.shape[0]} updates: two instances, and after a reset; a pickle and a deep copy "
            "continue identically")


def _pickle_round_trip(upd: PhaseUpdater) -> PhaseUpdater:
    return pickle.loads(pickle.dumps(upd))


@_property("no_aliasing")
def check_no_aliasing(subject: _Subject) -> str:
    """No memory shared with the caller.

    The replayed trajectories share no memory with the inputs; the updater
    keeps no reference to the x and ẋ it was given (changing them after the
    call changes nothing that follows, compared with a copy of the updater
    given copies of them); the state's array is a copy. No paper equation.
    """
    circle = _curves()["circle"]
    upd = subject.make()
    xs, xd = _wobble(circle, 20, upd.dt)
    with _scenario("a wobble along the circle"):
        r = replay(upd, circle, xs, xd, s0=0.05)
    for name in ("s", "sdot", "sddot", "residual"):
        arr = getattr(r, name)
        shared = np.shares_memory(arr, xs) or np.shares_memory(arr, xd)
        _require(not shared, f"the replayed {name} shares memory with the inputs")
    a = subject.make()
    x, xdot = circle.position(0.06) + 0.01, np.array([0.01, 0.02, 0.0])
    x2, xd2 = circle.position(0.07), np.zeros(3)
    with _scenario("two updates"):
        a.reset(circle, 0.05)
        b = copy.deepcopy(a)
        a.update(x, xdot)
        b.update(x.copy(), xdot.copy())
        x[:] = 99.0
        xdot[:] = -99.0
        got, want = a.update(x2, xd2), b.update(x2, xd2)
    _require(got == want, f"changing the caller's x and ẋ after an update changed the next one: {got} vs {want}")
    arr = a.state.as_array()
    arr[:] = 0.0
    _require(a.state != PhaseState(0.0, 0.0, 0.0), "state.as_array() is a view: writing to it changed the state")
    return "the outputs, the inputs it keeps and state.as_array() are copies"


@_property("propagate")
def check_propagate(subject: _Subject) -> str:
    """Between updates the state is extrapolated continuously and not stored.

    The env reads ``propagate(τ)`` at every control tick between two updates
    (the LQT holds its jerk, eq. 13; the reference follows by eq. 4). After
    5 updates on the circle: ``propagate(0)`` is the state,
    |propagate(dt/2).s - s| ≤ |ṡ| dt + |s̈| dt² + 1e-12 m, and the state is
    unchanged afterwards.
    """
    circle = _curves()["circle"]
    upd = subject.make()
    x = circle.position(_circle_s(0.8))
    with _scenario("EE held on the circle, then propagate"):
        upd.reset(circle, _circle_s(0.5))
        for _ in range(5):
            upd.update(x, np.zeros(3))
        st = upd.state
        zero, p = upd.propagate(0.0), upd.propagate(0.5 * upd.dt)
    _require(zero == st, f"propagate(0) = {zero}, not the state {st}")
    bound = abs(st.sdot) * upd.dt + abs(st.sddot) * upd.dt**2 + 1e-12
    moved = abs(p.s - st.s)
    _require(moved <= bound, f"propagate(dt/2) moved s by {moved:.3g} m from {st.s!r}; at most |ṡ| dt + |s̈| dt² = {bound:.3g} m")
    _require(upd.state == st, f"propagate stored its result: the state became {upd.state}, was {st}")
    return f"propagate(0) = state; propagate(dt/2) moved s by {moved:.2e} m (bound {bound:.2e} m); not stored"


@_property("diagnostics")
def check_diagnostics(subject: _Subject) -> str:
    """Diagnostics after an update: ≥ 1 iteration, a finite residual, a bool.

    After one update on the circle, :attr:`PhaseUpdater.diagnostics` is a
    :class:`Diagnostics` with iterations ≥ 1 (for an updater that guides),
    a finite residual and ``converged`` a Python bool (the env records them).
    No paper equation.
    """
    circle = _curves()["circle"]
    upd = subject.make()
    with _scenario("an update on the circle"):
        upd.reset(circle, 0.1)
        upd.update(circle.position(0.1), np.zeros(3))
    diag = upd.diagnostics
    _require(isinstance(diag, Diagnostics), f"diagnostics is a {type(diag).__qualname__}, not a Diagnostics")
    if subject.guides:
        _require(diag.iterations >= 1, f"diagnostics report {diag.iterations!r} iterations after an update; expected ≥ 1")
    finite = isinstance(diag.residual, (int, float, np.integer, np.floating)) and bool(np.isfinite(diag.residual))
    _require(finite, f"residual = {diag.residual!r}; must be a finite number")
    _require(isinstance(diag.converged, bool), f"converged = {diag.converged!r} ({type(diag.converged).__name__}), not a bool")
    return f"iterations {diag.iterations}, residual {diag.residual:.3g}, converged {diag.converged}"


@_property("rates")
def check_rates(subject: _Subject) -> str:
    """The updater runs at the rates the env runs it at.

    The env updates the phase every ``dt`` and reads it at every control
    tick (``control_dt``, 1 ms by default, a divisor of dt), propagating in
    between (eqs. 4 and 13: the reference at the sampling time Δt). So: dt
    is an integer multiple of the env's 1 ms tick (else the env refuses the
    updater); over a 1 s wobble along the circle, copies of one updater
    read every dt/2 and every tick (``propagate`` in between) give updates
    bit-identical to those of a copy read every dt, and every state read is
    finite and in [0, L]; and the option ``dt`` sets the period (the env
    passes ``updater_dt`` as ``dt=``), checked at 2·dt.
    To check the updater at another period, pass ``dt=`` to
    :func:`check_updater`.
    """
    circle = _curves()["circle"]
    tick = _env_tick()
    upd = subject.make()
    ratio = upd.dt / tick
    per_tick = round(ratio)
    if per_tick < 1 or not math.isclose(ratio, per_tick, rel_tol=1e-9, abs_tol=1e-12):
        _fail(f"dt = {upd.dt!r} s is not an integer multiple of the env's {tick:g} s control tick: the env refuses it")
    xs, xd = _wobble(circle, _ticks(upd, 1.0), upd.dt, seed=5)
    periods = sorted({1, 2, per_tick})  # read every dt, dt/2 and every env tick
    with _scenario("a wobble along the circle"):
        upd.reset(circle, 0.05)
        runs = {m: copy.deepcopy(upd) for m in periods}  # copies: a random updater draws alike in each
        for i in range(xs.shape[0]):
            states = {m: run.update(xs[i], xd[i]) for m, run in runs.items()}
            for m, state in states.items():
                if state != states[1]:
                    _fail(f"read every dt/{m} = {upd.dt / m:g} s (propagated in between), update {i} gives {state}; "
                          f"read every dt, {states[1]}")  # fmt: skip
                for j in range(1, m):
                    p = runs[m].propagate(j * upd.dt / m)
                    if not (np.isfinite(p.as_array()).all() and 0.0 <= p.s <= circle.length):
                        _fail(f"propagate({j * upd.dt / m:g} s) after update {i} gives {p}, not finite in [0, L]")
    read = [f"{1e3 * upd.dt / m:g} ms" for m in periods[1:]]
    if subject.options is None:
        honours = "updater_dt not checked (built by a factory)"
    elif not _accepts_options(subject):
        _require(not subject.guides, "it takes no options, so the env's updater_dt (passed as dt=) cannot set its period")
        honours = "takes no options (no updater_dt)"
    else:
        wanted = 2.0 * upd.dt
        with _scenario(f"constructing with dt={wanted!r}"):
            other = subject.cls(**{**subject.options, "dt": wanted})
        _require(other.dt == wanted, f"constructed with dt={wanted!r} (the env's updater_dt), its period is {other.dt!r}")
        honours = f"dt={1e3 * wanted:g} ms sets its period"
    return (f"dt = {1e3 * upd.dt:g} ms = {per_tick} env tick(s) of {1e3 * tick:g} ms; updates bit-identical when read every "
            f"{' and every '.join(read)}, propagated states in [0, L]; {honours}")


@_property("speed")
def check_speed(subject: _Subject) -> str:
    """Median wall time of one update, against the updater's period.

    300 updates following a wobble along the monitor path, after 50 of
    warm-up (:func:`vf_envs.phase.comparison.time_updates`). The env calls
    the updater once every dt/tick of its 1 ms ticks, so the budget is the
    updater's own period dt: it fails when the median exceeds
    :data:`SPEED_FAIL_FRACTION` (100 %) of dt (the updater alone could not
    keep a real-time loop), and passes with a warning above
    :data:`SPEED_WARN_FRACTION` (25 %). Generous on purpose: machines are
    shared and timings noisy (the built-in updaters take 0.2-10 % of it).
    No paper equation.
    """
    monitor = _curves()["monitor"]
    tick = _env_tick()
    upd = subject.make()
    n = 300
    xs, xd = _wobble(monitor, n, upd.dt, seed=2)
    with _scenario("timed updates along the monitor path"):
        micro = time_updates(upd, monitor, Motion(np.arange(n) * upd.dt, xs, xd), s0=0.05)
    median, p95 = float(np.median(micro)), float(np.percentile(micro, 95))
    share = median * 1e-6 / upd.dt
    detail = (f"median {median:.1f} µs per update (p95 {p95:.1f} µs) = {100 * share:.1f} % of its {1e3 * upd.dt:g} ms period "
              f"({upd.dt / tick:g} env tick(s), {median * tick / upd.dt:.1f} µs per tick); fails above "
              f"{100 * SPEED_FAIL_FRACTION:g} %, warns above {100 * SPEED_WARN_FRACTION:g} %")
    _require(share <= SPEED_FAIL_FRACTION, detail)
    if share > SPEED_WARN_FRACTION:
        warnings.warn(f"{subject.label}: {detail}", stacklevel=2)
    return detail


# ------------------------------------------------------------------ driver
def check_updater(
    updater: Any,
    /,
    *,
    raise_on_failure: bool = True,
    properties: Iterable[str] | None = None,
    skip: Iterable[str] = (),
    time_limit: float | None = PROPERTY_TIME_LIMIT,
    **options: Any,
) -> UpdaterReport:
    """Check a phase updater against the conformance properties.

    Every property runs on fresh instances, even after another has failed;
    an exception raised by the updater fails the property it happened in,
    and so does running past ``time_limit``.

    Args:
        updater: a registered name (``"gn"``), a :class:`PhaseUpdater`
            subclass, or a zero-argument factory returning a new instance at
            every call (``functools.partial(MyUpdater, dt=0.002)``).
        raise_on_failure: raise :class:`UpdaterCheckError` listing every
            failed property and its numbers (default); False returns the
            report either way.
        properties: names of the properties to run (default: all of
            :data:`PROPERTIES`, in that order).
        skip: names of properties not to run, e.g. ``("speed",)`` on a busy
            machine.
        time_limit: [s] the most one property may take (default
            :data:`PROPERTY_TIME_LIMIT`, 120 s; None: no limit). Past it the
            property fails, naming the limit and where the updater was, and
            the next one runs; building the updater before the first
            property has the same limit. Called from the main thread on
            POSIX, a ``SIGALRM`` timer interrupts the updater (a loop in
            Python, a ``sleep``); from another thread or on Windows, an
            exception raised in the checking thread (CPython), which waits
            for a blocking call to return. Compiled code that never returns
            to the interpreter (a numba kernel looping forever) cannot be
            stopped in this process: run the check in a process of its own
            to bound that (:mod:`vf_envs._time_limit`).
        **options: keyword options for the updater's constructor (its
            ``Config`` fields); not with a factory.

    Returns:
        The :class:`UpdaterReport`.

    Raises:
        VFError: for a bad ``updater``, option or property name.
        UpdaterCheckError: (a VFError and an AssertionError) when a property
            fails and ``raise_on_failure`` is True.
    """
    raise_on_failure = boolean("raise_on_failure", raise_on_failure)
    chosen = _names("properties", PROPERTIES if properties is None else properties)
    skipped = set(_names("skip", skip))
    if not [name for name in chosen if name not in skipped]:
        raise VFError(f"nothing to check: properties={list(chosen)!r} with skip={sorted(skipped)!r} leaves no property; "
                      f"available: {', '.join(PROPERTIES)}")  # fmt: skip
    limit = _time_limit(time_limit)
    try:
        with interrupt_after(limit):
            subject = _subject(updater, options)
    except TimeLimitExpired as exc:
        raise VFError(f"building {getattr(updater, '__qualname__', repr(updater))} took longer than time_limit={limit:g} "
                      f"s {_stopped_at(exc)}; it must return a new updater at once") from None  # fmt: skip
    results, seconds = [], {}
    for name in chosen:
        if name in skipped:
            continue
        t0 = time.perf_counter()
        try:
            with interrupt_after(limit):
                result = PropertyResult(name, True, _IMPLEMENTATIONS[name](subject))
        except TimeLimitExpired as exc:
            result = PropertyResult(name, False, f"property {name!r} did not finish within its time limit of {limit:g} s "
                                                 f"(time_limit=); stopped {_stopped_at(exc)}")  # fmt: skip
        except _NotApplicable as exc:
            result = PropertyResult(name, None, str(exc))
        except UpdaterCheckError as exc:
            result = PropertyResult(name, False, str(exc))
        except Exception as exc:  # the updater broke the check itself
            result = PropertyResult(name, False, f"raised {type(exc).__name__}: {exc}")
        seconds[name] = time.perf_counter() - t0
        results.append(result)
    report = UpdaterReport(subject.label, tuple(results), seconds)
    if raise_on_failure and not report.ok:
        lines = "\n".join(f"- {r.property}: {r.detail}" for r in report.failures)
        message = f"{subject.label} fails {len(report.failures)} of {len(results)} properties:\n{lines}\n\n{report}"
        raise UpdaterCheckError(message, report=report)
    return report


def _time_limit(value: Any) -> float | None:
    """``time_limit``: None, or a finite number of seconds > 0."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise VFError(f"time_limit must be a number of seconds > 0, or None for no limit; got {value!r}")
    return float(value)


def _names(argument: str, names: Iterable[str]) -> list[str]:
    if isinstance(names, str):
        raise VFError(f"{argument} must be a collection of property names, got the string {names!r}")
    out = list(names)
    unknown = [n for n in out if n not in PROPERTIES]
    if unknown:
        raise VFError(f"unknown propert{'y' if len(unknown) == 1 else 'ies'} {', '.join(map(repr, unknown))} in {argument}; "
                      f"available: {', '.join(PROPERTIES)}")  # fmt: skip
    return out
