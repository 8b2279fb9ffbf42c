"""One control tick of the fixture, compiled: reference, admittance, torques.

Composes, without leaving compiled code, the low-pass of ṡ and s̈ (relative
form), eq. 4 (μ, μ̇ = μ'ṡ, μ̈ = μ''ṡ² +
μ's̈ from the phase state), eq. 17 (:func:`~vf_envs.control.admittance.admittance_step`)
and the operational-space controller (:func:`~vf_envs.control.cartesian.osc_torque`).
The environment's tick loop and :meth:`FixtureController.tick
<vf_envs.control.FixtureController.tick>` both call it, once per control
tick; each piece is also usable and tested on its own. Under gravity
compensation it commands the robot's own bias torques.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs.control.admittance import admittance_step
from vf_envs.control.cartesian import osc_torque
from vf_envs.curves._kernels import eval_point
from vf_envs.sim.robot import robot_bias

__all__ = ["FixtureLoop", "fixture_tick"]


class FixtureLoop(NamedTuple):
    """A fixture controller's parameters and state, as :func:`fixture_tick` reads and writes them.

    Built by :meth:`FixtureController.loop_state <vf_envs.control.FixtureController.loop_state>`
    from the controller's own arrays, which the tick updates in place.
    """

    guides: bool  #: False under gravity compensation ("gc"): the tick commands the robot's bias torques only
    relative: bool  #: the relative admittance form (μ̇, μ̈ from the phase), else eq. 17 as printed
    filtered: bool  #: ṡ and s̈ are low-passed first (relative form; docs/design.md §7.3)
    alpha: float  #: the low-pass coefficient
    rates: np.ndarray  #: (2,) the low-pass's state: the filtered ṡ, s̈
    breaks: np.ndarray  #: the curve's Bézier segments (:attr:`vf_envs.curves.Curve.segments`)
    h0: np.ndarray
    h1: np.ndarray
    h2: np.ndarray
    ad: np.ndarray  #: :attr:`Admittance.matrices <vf_envs.control.admittance.Admittance.matrices>`
    bd: np.ndarray
    mbk: np.ndarray
    admittance: np.ndarray  #: (5, 3) :attr:`Admittance.state <vf_envs.control.admittance.Admittance.state>`
    mu: np.ndarray  #: (3,) receives μ(s)
    rotation: np.ndarray  #: (3, 3) the EE orientation held
    home: np.ndarray  #: (n,) the null-space posture [rad]
    gains: np.ndarray  #: :meth:`CartesianGains.as_array <vf_envs.control.CartesianGains.as_array>`
    tau_limit: np.ndarray  #: (n,) the joint torque limits [N m]
    tau: np.ndarray  #: (n,) receives the torques [N m]


@kernel
def fixture_tick(fx, phase, force, jac, jminv, qfrc_bias, jac_com, extra_weight, q, qd, x, rot):  # pragma: no cover
    """Torques ``fx.tau`` for one tick; ``fx.admittance``, ``fx.mu`` (μ) and ``fx.rates`` in place.

    Args:
        fx: the controller (:class:`FixtureLoop`). Without a fixture
            (``fx.guides`` False), ``tau`` is the robot's own bias torques,
            clipped to ``tau_limit``, and nothing else is touched. In the
            relative form with ``filtered``, ṡ and s̈ are low-passed first,
            ``rates`` += alpha (rate - ``rates``).
        phase: the updater's [s, ṡ, s̈].
        force: measured force F (3,) [N].
        qfrc_bias, jac_com, extra_weight: MuJoCo's bias forces and the
            correction J_comᵀ m_h g that removes the operator's hand from them
            (:func:`vf_envs.sim.robot.robot_bias`, :meth:`vf_envs.sim.robot.PandaSim.weight_correction`).
        jac, jminv, q, qd, x, rot: as in :func:`osc_torque`, which also compensates ``force``.
    """
    n = q.shape[0]
    bias = np.empty(n)
    robot_bias(qfrc_bias, jac_com, extra_weight, bias)
    tau, tau_limit = fx.tau, fx.tau_limit
    if not fx.guides:
        for j in range(n):
            tau[j] = min(max(bias[j], -tau_limit[j]), tau_limit[j])
        return
    relative, rates, alpha = fx.relative, fx.rates, fx.alpha
    sd, sdd = phase[1], phase[2]
    if relative and fx.filtered:
        rates[0] += alpha * (sd - rates[0])
        rates[1] += alpha * (sdd - rates[1])
        sd, sdd = rates[0], rates[1]
    ev = np.empty((3, 3))
    eval_point(fx.breaks, fx.h0, fx.h1, fx.h2, phase[0], ev)
    ref_d = np.zeros(3)
    ref_dd = np.zeros(3)
    if relative:
        for i in range(3):
            ref_d[i] = ev[1, i] * sd
            ref_dd[i] = ev[2, i] * sd * sd + ev[1, i] * sdd
    adm, mbk = fx.admittance, fx.mbk
    admittance_step(relative, fx.ad, fx.bd, mbk[0], mbk[1], mbk[2], adm, force, ev[0], ref_d, ref_dd)
    for i in range(3):
        fx.mu[i] = ev[0, i]
    osc_torque(jac, jminv, bias, q, qd, x, rot, adm[0], adm[1], adm[2], fx.rotation, fx.home, fx.gains, tau_limit,
               tau, force)  # fmt: skip
