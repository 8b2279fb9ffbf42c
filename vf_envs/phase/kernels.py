"""The phase arithmetic, written once (docs/design.md §1).

The end-of-curve rule, one Gauss-Newton step (eq. 7), one virtual-mechanism
step (eq. 20), one LQT solve and its committed step (Algorithm 1, in
:mod:`vf_envs.phase._lqt_kernel`) and the propagation of the state between updates (s̈ held, or
the LQT's jerk held) are compiled functions here. The object API calls them
(:meth:`PhaseUpdater.update <vf_envs.phase.PhaseUpdater.update>` and
``propagate``, :class:`~vf_envs.phase.GaussNewtonUpdater`,
:class:`~vf_envs.phase.VirtualMechanismUpdater`, the LQT's ``advance`` and
``propagate``)
and so does the env's tick loop (:mod:`vf_envs.envs._ticks`), so the two
paths are one implementation, not two kept equal by tests.

An updater class *declares* the compiled kernel of its ``advance`` and of its
``propagate`` (:attr:`PhaseUpdater.advance_kernel
<vf_envs.phase.PhaseUpdater.advance_kernel>`, ``propagate_kernel``); a
declaration holds for the class that makes it and for subclasses that do not
override the method (:func:`declared`), so a subclass that rewrites
``advance`` in Python runs its Python.

The phase layout (:data:`N_PHASE` float64 slots) is the updater's state
(s, ṡ, s̈), its held jerk, the phase in use after propagation, and the last
update's residual. An updater's kernels read their parameters from one
float64 array (:meth:`PhaseUpdater.kernel_parameters
<vf_envs.phase.PhaseUpdater.kernel_parameters>`, the ``K_*`` layout) and
keep what they carry from one update to the next in another, the updater's
work space (:meth:`~vf_envs.phase.PhaseUpdater.kernel_work`; the LQT's
warm start and solver arrays), shared by the object and the loop.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs.curves._kernels import eval_point
from vf_envs.phase._lqt_kernel import N_LQT_PARAMS, lqt_step

__all__ = ["ADVANCE_KERNELS", "K_EXACT_INPUT", "N_KERNEL_PARAMS", "N_PHASE", "PROPAGATE_KERNELS", "PhaseLoop", "advance",
           "declared", "end_rule", "gauss_newton_step", "propagate", "step"]  # fmt: skip

#: Compiled kernels of ``advance``: none (the updater's Python), Gauss-Newton (eq. 7),
#: virtual mechanism (eq. 20), no phase at all (the null updater "gc"), the LQT's solve (Algorithm 1).
ADVANCE_KERNELS = {"python": 0, "gn": 1, "vm": 2, "none": 3, "lqt": 4}
#: Compiled kernels of ``propagate``: s̈ held (the base class), the jerk held (the LQT), or the updater's Python.
PROPAGATE_KERNELS = {"acceleration": 0, "jerk": 1, "python": 2}

# The phase layout.
P_S, P_SD, P_SDD, P_JERK, P_CUR_S, P_CUR_SD, P_CUR_SDD, P_RESIDUAL = range(8)
N_PHASE = 8
# The kernel parameters (float64): VM's K and B diagonals, the LQT's input matrix (1: exact, 0: the paper's B),
# then the LQT's solve (vf_envs.phase._lqt_kernel, its L_* layout from K_LQT on).
K_STIFFNESS, K_DAMPING, K_EXACT_INPUT, K_LQT = 0, 3, 6, 7
N_KERNEL_PARAMS = K_LQT + N_LQT_PARAMS


class PhaseLoop(NamedTuple):
    """An updater in the env's compiled tick loop (:meth:`PhaseUpdater.loop_state <vf_envs.phase.PhaseUpdater.loop_state>`).

    ``phase`` is the updater's state in the layout above; the loop advances
    it with the declared kernels and the updater takes it back
    (:meth:`~vf_envs.phase.PhaseUpdater.load_compiled`).
    """

    advance: int  #: the kernel of ``advance`` (:data:`ADVANCE_KERNELS`)
    propagate: int  #: the kernel of ``propagate`` (:data:`PROPAGATE_KERNELS`)
    params: np.ndarray  #: (N_KERNEL_PARAMS,) the kernels' parameters
    work: np.ndarray  #: the updater's work space (:meth:`PhaseUpdater.kernel_work`), kept between updates
    dt: float  #: [s] the updater's period
    length: float  #: [m] the phase's domain: L for an open curve (clamped), -L for a closed one (wrapped mod L)
    breaks: np.ndarray  #: the curve's Bézier segments
    h0: np.ndarray
    h1: np.ndarray
    h2: np.ndarray
    phase: np.ndarray  #: (N_PHASE,) the state


def declared(cls: type, method: str, attribute: str) -> str:
    """The kernel ``attribute`` declared by the class that defines ``method`` in ``cls``'s MRO ("python" if none).

    A declaration is read from the defining class's own namespace, so it is
    not inherited by a subclass that overrides ``method``.
    """
    for klass in cls.__mro__:
        if method in vars(klass):
            return vars(klass).get(attribute, "python")
    return "python"


def domain(curve) -> float:
    """The phase's domain as the kernels take it (``length``): L for an open curve, -L for a closed one."""
    return -float(curve.length) if getattr(curve, "closed", False) else float(curve.length)


@kernel
def end_rule(phase, s, sdot, sddot, length, first):  # pragma: no cover - compiled
    """The end-of-curve rule into phase[first:first + 3]; False (phase unchanged) if not finite.

    ``length`` is the phase's domain (:func:`domain`). An open curve (L > 0): s is clamped to [0, L], and at an
    end the outward ṡ and s̈ are set to zero. A closed one (-L): s is taken mod L into [0, L), ṡ and s̈ kept --
    the phase laps the curve as the hand does.
    """
    if not (np.isfinite(s) and np.isfinite(sdot) and np.isfinite(sddot)):
        return False
    if length < 0.0:
        period = -length
        s = s - period * np.floor(s / period)
        if s >= period:  # s a rounding below a multiple of the period
            s = 0.0
    elif s <= 0.0:
        s, sdot, sddot = 0.0, max(sdot, 0.0), max(sddot, 0.0)
    elif s >= length:
        s, sdot, sddot = length, min(sdot, 0.0), min(sddot, 0.0)
    phase[first] = s
    phase[first + 1] = sdot
    phase[first + 2] = sddot
    return True


@kernel
def gauss_newton_step(breaks, h0, h1, h2, s, x):  # pragma: no cover - compiled
    """(Δs of eq. 7, tangential error |μ'ᵀ(x - μ)|/|μ'|) at phase ``s``."""
    ev = np.empty((3, 3))
    eval_point(breaks, h0, h1, h2, s, ev)
    grad = 0.0
    speed2 = 0.0
    for i in range(3):
        grad += ev[1, i] * (x[i] - ev[0, i])
        speed2 += ev[1, i] * ev[1, i]
    return grad / speed2, abs(grad) / np.sqrt(speed2)


@kernel
def step(kernel, breaks, h0, h1, h2, params, work, s, sd, sdd, x, xd, dt, length, out):  # pragma: no cover
    """(s, ṡ, s̈, the jerk held) after one update from (s, ṡ, s̈) into ``out`` (4,), before the end rule; the residual.

    GN (``kernel`` 1): s + Δs of eq. 7 clamped to [0, L] (not on a closed curve), ṡ and s̈ by
    backward differences; the residual is the tangential error [m] before
    the step. VM (2): ṡ of eq. 20 with K, B from ``params``, s by explicit
    Euler, s̈ by a backward difference; the residual is the tangential
    spring-damper force [N] after it. LQT (4): one solve of the window from
    (s, ṡ, s̈) with the warm start in ``work`` and the committed step z_1 =
    A z_0 + B u_0 (:func:`vf_envs.phase._lqt_kernel.lqt_step`); the
    residual is the last iteration's ‖Δu‖ [m/s³]. GN and VM hold no jerk.
    """
    out[3] = 0.0
    if kernel == 4:
        return lqt_step(breaks, h0, h1, h2, params[K_LQT:], work, s, sd, sdd, x, xd, out)
    if kernel == 1:  # Gauss-Newton
        delta, residual = gauss_newton_step(breaks, h0, h1, h2, s, x)
        s_new = s + delta if length < 0.0 else min(max(s + delta, 0.0), length)  # a closed curve: past the seam
        sdot = (s_new - s) / dt
    else:  # virtual mechanism
        ev = np.empty((3, 3))
        eval_point(breaks, h0, h1, h2, s, ev)
        mu, d1 = ev[0], ev[1]
        k, b = params[K_STIFFNESS : K_STIFFNESS + 3], params[K_DAMPING : K_DAMPING + 3]
        sdot = np.dot(d1, k * (x - mu) + b * xd) / np.dot(d1, b * d1)
        residual = abs(np.dot(d1, k * (x - mu) + b * (xd - d1 * sdot)))
        s_new = s + sdot * dt
    out[0] = s_new
    out[1] = sdot
    out[2] = (sdot - sd) / dt
    return residual


@kernel
def advance(kernel, breaks, h0, h1, h2, params, work, phase, x, xd, dt, length):  # pragma: no cover - compiled
    """One update of the state phase[0:3] by ``kernel`` (:func:`step`), the end rule applied; False if not finite.

    The residual goes to phase[P_RESIDUAL], the jerk held to phase[P_JERK].
    """
    out = np.empty(4)
    phase[P_RESIDUAL] = step(kernel, breaks, h0, h1, h2, params, work, phase[P_S], phase[P_SD], phase[P_SDD], x, xd,
                             dt, length, out)  # fmt: skip
    phase[P_JERK] = out[3]
    return end_rule(phase, out[0], out[1], out[2], length, P_S)


@kernel
def propagate(kernel, params, phase, tau, length):  # pragma: no cover - compiled
    """The state ``tau`` [s] after the last update into phase[P_CUR_S:P_CUR_S + 3], the end rule applied.

    ``kernel`` 0: s̈ held. 1: the jerk phase[P_JERK] held, with the exact
    triple integrator (params[K_EXACT_INPUT] = 1) or the paper's input
    matrix, under which s̈ alone steps by the jerk (0). False if not finite.
    """
    s, sd, sdd, j = phase[P_S], phase[P_SD], phase[P_SDD], phase[P_JERK]
    if kernel == 1 and params[K_EXACT_INPUT] != 0.0:
        s_new = s + tau * (sd + tau * (0.5 * sdd + tau * j / 6.0))
        sd_new = sd + tau * (sdd + 0.5 * tau * j)
        sdd_new = sdd + tau * j
    elif kernel == 1:
        s_new = s + tau * (sd + 0.5 * tau * sdd)
        sd_new = sd + tau * sdd
        sdd_new = sdd + tau * j
    else:
        s_new = s + sd * tau + 0.5 * sdd * tau * tau
        sd_new = sd + sdd * tau
        sdd_new = sdd
    return end_rule(phase, s_new, sd_new, sdd_new, length, P_CUR_S)
