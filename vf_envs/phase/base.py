"""The phase-updater extension point.

A phase updater decides where the reference point μ(s) sits on the curve:
at every tick of its own period ``dt`` it reads the measured end-effector
position x and velocity ẋ and returns the phase state (s, ṡ, s̈) (paper
Sec. II-B: s_t from eq. 5 by GN, eq. 7; Sec. III: LQT, eqs. 12-16; Sec. IV-C:
VM, eq. 20). The reference trajectory then follows from eq. 4.

To add an updater, subclass :class:`PhaseUpdater` in one new file, give it a
frozen ``Config`` dataclass (subclass of :class:`UpdaterConfig`), implement
:meth:`PhaseUpdater.prepare` and :meth:`PhaseUpdater.advance`, and decorate
it with :func:`vf_envs.phase.register_updater`. Input checks, the end-of-curve
rule and the state bookkeeping live here, once for all updaters;
:func:`vf_envs.phase.checker.check_updater` checks a new one against the contract.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from vf_envs._validation import build_config, finite_float, positive_float
from vf_envs.curves import Curve
from vf_envs.errors import VFError
from vf_envs.phase import kernels
from vf_envs.phase.kernels import declared

__all__ = ["Diagnostics", "PhaseState", "PhaseUpdater", "UpdaterConfig"]


@dataclass(frozen=True)
class PhaseState:
    """Phase s [m] (arc length on the curve), ṡ [m/s] and s̈ [m/s²]."""

    s: float
    sdot: float
    sddot: float

    def as_array(self) -> np.ndarray:
        """[s, ṡ, s̈] as a fresh (3,) array."""
        return np.array([self.s, self.sdot, self.sddot])


@dataclass(frozen=True)
class Diagnostics:
    """What the last :meth:`PhaseUpdater.update` did.

    Attributes:
        iterations: solver iterations used (1 for one-step updaters).
        residual: the updater's convergence measure (documented per updater).
        converged: whether that measure met the updater's tolerance.
    """

    iterations: int = 0
    residual: float = 0.0
    converged: bool = True


@dataclass(frozen=True)
class UpdaterConfig:
    """Options shared by every updater.

    Attributes:
        dt: the updater's own period [s]; one :meth:`PhaseUpdater.update`
            advances the phase by ``dt``.
    """

    dt: float = 0.001

    def __post_init__(self) -> None:
        positive_float("dt", self.dt)


class PhaseUpdater(abc.ABC):
    """Base class of all phase updaters (pure numpy; no simulator inside).

    Life cycle: ``reset(curve, s0)`` once per episode, then ``update(x, xdot)``
    once per tick of ``dt``. Between ticks, :meth:`propagate` extrapolates
    the state (used when the control loop runs faster than the updater).

    End of curve (for every updater): s is clamped to [0, L] and, at an end,
    the outward components of ṡ and s̈ are set to zero, so that no velocity
    winds up while s is stuck and the phase responds at once when the user
    turns back.
    """

    #: Registry name, set by :func:`~vf_envs.phase.register_updater`.
    name: ClassVar[str] = ""
    #: The frozen dataclass of options; subclasses extend :class:`UpdaterConfig`.
    Config: ClassVar[type[UpdaterConfig]] = UpdaterConfig
    #: Whether the phase guides the robot (a fixture); False for the null updater "gc"
    #: (:mod:`vf_envs.phase.null`), under which the robot only compensates gravity.
    guides: ClassVar[bool] = True
    #: The compiled kernel that computes this class's :meth:`advance` in the env's tick loop, a key of
    #: :data:`vf_envs.phase.kernels.ADVANCE_KERNELS`; it holds for the class that declares it and for
    #: subclasses that do not override ``advance`` ("python": the loop calls :meth:`advance`).
    advance_kernel: ClassVar[str] = "python"
    #: Likewise for :meth:`propagate` (:data:`vf_envs.phase.kernels.PROPAGATE_KERNELS`): the base class's s̈ held.
    propagate_kernel: ClassVar[str] = "acceleration"

    def __init__(self, **options: Any) -> None:
        self.config = build_config(self.Config, options, owner=f"updater {self.name or type(self).__name__!r}")
        self._curve: Curve | None = None
        self._state: PhaseState | None = None
        self._diagnostics = Diagnostics()
        self._loop: kernels.PhaseLoop | None = None
        self._compiled: tuple | None = None  # the declared compiled update, found at the first update after reset
        self._compiled_state: PhaseState | None = None  # the state that update left in its phase array
        self._pending_residual = 0.0  # the residual of a compiled update whose diagnostics are not made yet

    # ---------------------------------------------------------------- public
    @property
    def dt(self) -> float:
        """The updater's period [s]."""
        return self.config.dt

    @property
    def curve(self) -> Curve:
        """The curve given to the last :meth:`reset`."""
        self._require_reset()
        return self._curve

    @property
    def state(self) -> PhaseState:
        """The current phase state."""
        self._require_reset()
        return self._state

    @property
    def diagnostics(self) -> Diagnostics:
        """Iterations, residual and convergence of the last update."""
        if self._diagnostics is None:  # a compiled update's, made on first use
            self._diagnostics = self._kernel_diagnostics(float(self._pending_residual))
        return self._diagnostics

    def reset(self, curve: Curve, s0: float) -> PhaseState:
        """Start on ``curve`` at phase ``s0`` ∈ [0, L], at rest."""
        if not isinstance(curve, Curve):
            raise VFError(f"curve must be a vf_envs.curves.Curve, got {type(curve).__name__}")
        s0 = finite_float("s0", s0)
        if not 0.0 <= s0 <= curve.length:
            raise VFError(f"s0 must lie in [0, L] = [0, {curve.length:.6g}], got {s0}")
        self._curve = curve
        self._state = PhaseState(s0, 0.0, 0.0)
        self._diagnostics = Diagnostics()
        self._loop = None
        self._compiled = None
        self.prepare(curve, s0)
        return self._state

    def update(self, x: Any, xdot: Any) -> PhaseState:
        """Advance one period ``dt`` given the measured EE position and velocity.

        Args:
            x: end-effector position, shape (3,) [m].
            xdot: end-effector velocity, shape (3,) [m/s].

        Raises:
            VFError: for a wrong shape or a non-finite value (state unchanged).
        """
        self._require_reset()
        return self._update_trusted(_measurement("x", x), _measurement("xdot", xdot))

    def _update_trusted(self, x: np.ndarray, xdot: np.ndarray) -> PhaseState:
        """:meth:`update` without the input checks (x, ẋ: finite (3,) float arrays the caller will not modify).

        An updater whose :meth:`advance` is a declared compiled kernel is updated by that kernel with the end
        rule in one call, :func:`vf_envs.phase.kernels.advance`, as the env's loop updates it (``advance`` and
        :meth:`_clamped` compute the same in two calls); any other by :meth:`advance`, then the end rule.
        """
        compiled = self._compiled_update()
        if not compiled:
            s, sdot, sddot = self.advance(x, xdot)
            self._state = self._clamped(s, sdot, sddot)
            return self._state
        kernel, params, work, breaks, h0, h1, h2, phase, dt, length = compiled
        st = self._state
        if st is not self._compiled_state:  # the state changed since this path's last update (or there was none)
            phase[kernels.P_S], phase[kernels.P_SD], phase[kernels.P_SDD] = st.s, st.sdot, st.sddot
        finite = kernels.advance(kernel, breaks, h0, h1, h2, params, work, phase, x, xdot, dt, length)
        self._diagnostics = None  # made from the work array and the residual when asked for (below)
        self._pending_residual = phase[kernels.P_RESIDUAL]
        if not finite:
            self._compiled_state = None
            raise FloatingPointError(f"updater {self.name!r} produced a non-finite state from {st}")
        self._state = self._compiled_state = PhaseState(*phase[: kernels.P_SDD + 1].tolist())
        return self._state

    def _compiled_update(self) -> tuple:
        """(kernel, params, work, the curve's arrays, a phase array) of the declared compiled ``advance``, or ().

        Found once per :meth:`reset`: the declarations (:meth:`compiled_kernels`) and the parameters hold for
        the episode.
        """
        if self._compiled is None:
            try:
                advance = self.compiled_kernels()[0]
            except VFError:  # a declaration the loop refuses; update() still runs the Python
                advance = kernels.ADVANCE_KERNELS["python"]
            compiled: tuple = ()
            if advance not in (kernels.ADVANCE_KERNELS["python"], kernels.ADVANCE_KERNELS["none"]):
                seg = self._curve.kernel_segments
                compiled = (advance, self.kernel_parameters(), self.kernel_work(), seg.breaks, seg.h0, seg.h1, seg.h2,
                            np.zeros(kernels.N_PHASE), float(self.dt), kernels.domain(self._curve))  # fmt: skip
            self._compiled, self._compiled_state = compiled, None
        return self._compiled

    # ------------------------------------------------------- the env's loop
    def loop_state(self) -> kernels.PhaseLoop:
        """This updater in the env's compiled tick loop: its declared kernels and its state in their layout.

        ``phase`` holds the current state, its held jerk and, as the phase in
        use, the state itself; the loop advances it and
        :meth:`load_compiled` takes it back. Call it after :meth:`reset` and
        at the start of every run of the loop (the record is kept until the
        next reset; the state is reloaded).
        """
        self._require_reset()
        if self._loop is None:
            advance, propagate, params = self.compiled_kernels()
            seg = self._curve.kernel_segments
            self._loop = kernels.PhaseLoop(advance, propagate, params, self.kernel_work(), float(self.dt),
                                           kernels.domain(self._curve), seg.breaks, seg.h0, seg.h1, seg.h2,
                                           np.zeros(kernels.N_PHASE))  # fmt: skip
        self._store(self._loop.phase)
        return self._loop

    def loop_update(self, loop: kernels.PhaseLoop, x: np.ndarray, xdot: np.ndarray) -> None:
        """The loop's update in Python, for an updater without a compiled ``advance``.

        :meth:`update` from x, ẋ (finite (3,) arrays, not kept); the new
        state goes into ``loop.phase`` as the state and the phase in use.
        """
        self._update_trusted(x, xdot)
        self._store(loop.phase)

    def loop_propagate(self, loop: kernels.PhaseLoop, tau: float) -> None:
        """The loop's propagation in Python, for one it has no kernel for.

        :meth:`propagate` ``tau`` [s] after the last update, from the state
        the loop left in ``loop.phase``, into its phase in use.
        """
        if loop.advance != kernels.ADVANCE_KERNELS["python"]:
            self.load_compiled(loop.phase)
        st = self.propagate(tau)
        phase = loop.phase
        phase[kernels.P_CUR_S], phase[kernels.P_CUR_SD], phase[kernels.P_CUR_SDD] = st.s, st.sdot, st.sddot

    def _store(self, phase: np.ndarray) -> None:
        """The state, its held jerk and, as the phase in use, the state again into ``phase``."""
        st = self._state
        phase[kernels.P_S] = phase[kernels.P_CUR_S] = st.s
        phase[kernels.P_SD] = phase[kernels.P_CUR_SD] = st.sdot
        phase[kernels.P_SDD] = phase[kernels.P_CUR_SDD] = st.sddot
        phase[kernels.P_JERK] = self.held_jerk

    def propagate(self, tau: float) -> PhaseState:
        """State extrapolated ``tau`` seconds past the last update (not stored).

        The default holds s̈ constant; updaters with a richer model (LQT: the
        jerk held between solves) override it. The end rule applies.
        """
        return self._propagated("acceleration", tau)

    @property
    def held_jerk(self) -> float:
        """The jerk held between updates [m/s³] (0 unless the updater's model holds one, as the LQT's)."""
        return 0.0

    def kernel_parameters(self) -> np.ndarray:
        """The parameters of the declared compiled kernels, (:data:`~vf_envs.phase.kernels.N_KERNEL_PARAMS`,)."""
        return np.zeros(kernels.N_KERNEL_PARAMS)

    def kernel_work(self) -> np.ndarray:
        """What the declared compiled ``advance`` keeps between updates: a float64 array the updater owns.

        Empty for the stateless GN and VM; the env's loop advances the same array.
        """
        return _NO_WORK

    def compiled_kernels(self) -> tuple[int, int, np.ndarray]:
        """(advance kernel, propagate kernel, their parameters) for the env's tick loop.

        Read from the declarations :attr:`advance_kernel` and
        :attr:`propagate_kernel` of the classes that define :meth:`advance` and
        :meth:`propagate` (:func:`vf_envs.phase.kernels.declared`); "none"
        for an updater that does not guide.
        """
        cls = type(self)
        advance = declared(cls, "advance", "advance_kernel") if self.guides else "none"
        propagate = declared(cls, "propagate", "propagate_kernel")
        for kind, value, allowed in (("advance_kernel", advance, kernels.ADVANCE_KERNELS),
                                     ("propagate_kernel", propagate, kernels.PROPAGATE_KERNELS)):  # fmt: skip
            if value not in allowed:
                raise VFError(f"updater {self.name or cls.__name__!r}: {kind}={value!r} is not one of {sorted(allowed)}")
        return kernels.ADVANCE_KERNELS[advance], kernels.PROPAGATE_KERNELS[propagate], self.kernel_parameters()

    def load_compiled(self, phase: np.ndarray) -> None:
        """Take the state and the residual a compiled kernel left in ``phase`` (:mod:`vf_envs.phase.kernels` layout)."""
        self._require_reset()
        self._state = PhaseState(float(phase[kernels.P_S]), float(phase[kernels.P_SD]), float(phase[kernels.P_SDD]))
        self._diagnostics = self._kernel_diagnostics(float(phase[kernels.P_RESIDUAL]))

    # -------------------------------------------------------- extension point
    @abc.abstractmethod
    def prepare(self, curve: Curve, s0: float) -> None:
        """Per-episode set-up after :meth:`reset` stored ``curve`` and the state."""

    @abc.abstractmethod
    def advance(self, x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, float]:
        """Compute the next (s, ṡ, s̈) from validated (3,) x and ẋ.

        Read the current state from :attr:`state`; set ``self._diagnostics``.
        The base class applies the end-of-curve rule to what is returned.
        """

    # --------------------------------------------------------------- helpers
    def _clamped(self, s: float, sdot: float, sddot: float) -> PhaseState:
        """(s, ṡ, s̈) with the end rule (:func:`vf_envs.phase.kernels.end_rule`); FloatingPointError if not finite."""
        out = np.empty(3)
        if not kernels.end_rule(out, float(s), float(sdot), float(sddot), kernels.domain(self._curve), 0):
            raise FloatingPointError(f"updater {self.name!r} produced a non-finite state ({s}, {sdot}, {sddot})")
        return PhaseState(float(out[0]), float(out[1]), float(out[2]))

    def _propagated(self, kernel: str, tau: float) -> PhaseState:
        """The state ``tau`` after the last update by the compiled propagation ``kernel``, the end rule applied."""
        st = self.state
        phase = np.zeros(kernels.N_PHASE)
        phase[kernels.P_S], phase[kernels.P_SD], phase[kernels.P_SDD] = st.s, st.sdot, st.sddot
        phase[kernels.P_JERK] = self.held_jerk
        if not kernels.propagate(kernels.PROPAGATE_KERNELS[kernel], self.kernel_parameters(), phase, float(tau),
                                 kernels.domain(self._curve)):  # fmt: skip
            raise FloatingPointError(f"updater {self.name!r} propagated to a non-finite state from {st}")
        return PhaseState(*(float(v) for v in phase[kernels.P_CUR_S : kernels.P_CUR_S + 3]))

    def _advanced(self, kernel: str, x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, float]:
        """(s, ṡ, s̈) after one update by the compiled ``kernel`` (:func:`vf_envs.phase.kernels.step`), diagnostics set."""
        st, seg, out = self._state, self._curve.kernel_segments, np.empty(4)
        residual = kernels.step(kernels.ADVANCE_KERNELS[kernel], seg.breaks, seg.h0, seg.h1, seg.h2,
                                self.kernel_parameters(), self.kernel_work(), st.s, st.sdot, st.sddot, x, xdot,
                                self.dt, kernels.domain(self._curve), out)  # fmt: skip
        self._diagnostics = self._kernel_diagnostics(float(residual))
        return float(out[0]), float(out[1]), float(out[2])

    def _kernel_diagnostics(self, residual: float) -> Diagnostics:
        """The diagnostics of one compiled update with ``residual`` (converged unless a subclass says otherwise)."""
        return Diagnostics(1, residual, True)

    def _require_reset(self) -> None:
        if self._curve is None:
            raise VFError(f"updater {self.name!r}: call reset(curve, s0) before using it")

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.config})"


_NO_WORK = np.zeros(0)  # writeable, like an updater's own work array: one compiled signature


def _measurement(name: str, value: Any) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)  # a copy: never keep caller memory
    except (TypeError, ValueError) as exc:
        raise VFError(f"{name} must be a (3,) array of numbers, got {value!r}") from exc
    if arr.shape != (3,):
        raise VFError(f"{name} must have shape (3,), got shape {arr.shape}")
    # The sum is finite for any finite input but the huge; test exactly only then (Python floats: fast).
    a, b, c = arr.tolist()
    if not math.isfinite(a + b + c) and not np.isfinite(arr).all():
        raise VFError(f"{name} must be finite, got {arr.tolist()}")
    return arr
