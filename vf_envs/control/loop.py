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

import numba as nb
import numpy as np

from vf_envs.control.admittance import admittance_step
from vf_envs.control.cartesian import osc_torque
from vf_envs.curves._kernels import eval_point
from vf_envs.sim.robot import robot_bias

__all__ = ["fixture_tick"]


@nb.njit(cache=True, nogil=True)
def fixture_tick(guides, moving, filtered, alpha, rates, breaks, c0, c1, c2, phase, force, ad, bd, mbk, adm, mu_out,
                 jac, jminv, qfrc_bias, jac_com, extra_weight, q, qd, x, rot, rot_des, q_home, gains, tau_limit,
                 tau):  # pragma: no cover  # fmt: skip
    """Torques ``tau`` for one tick; ``adm`` (:attr:`Admittance.state`), ``mu_out`` (μ) and ``rates`` in place.

    Args:
        guides: False under gravity compensation ("gc"): ``tau`` is the
            robot's own bias torques, clipped to ``tau_limit``, and nothing
            else is touched.
        moving: use the relative admittance form (μ̇, μ̈ from ``phase``).
        filtered, alpha, rates: in the relative form with ``filtered``, ṡ and
            s̈ are low-passed first, ``rates`` += alpha (rate - ``rates``)
            (the filter of docs/design.md §7.3; ``rates`` its state (2,)).
        breaks, c0, c1, c2: the curve's Bézier segments.
        phase: the updater's [s, ṡ, s̈].
        force: measured force F (3,) [N].
        ad, bd, mbk: :attr:`Admittance.matrices`.
        adm: admittance state (5, 3), updated.
        mu_out: (3,) receives μ(s).
        qfrc_bias, jac_com, extra_weight: MuJoCo's bias forces and the
            correction J_comᵀ m_h g that removes the operator's hand from them
            (:func:`vf_envs.sim.robot.robot_bias`, :meth:`vf_envs.sim.robot.PandaSim.weight_correction`).
        jac, jminv, q, qd, x, rot, rot_des, q_home, gains, tau_limit, tau:
            as in :func:`osc_torque`, which also compensates ``force``.
    """
    n = q.shape[0]
    bias = np.empty(n)
    robot_bias(qfrc_bias, jac_com, extra_weight, bias)
    if not guides:
        for j in range(n):
            tau[j] = min(max(bias[j], -tau_limit[j]), tau_limit[j])
        return
    sd, sdd = phase[1], phase[2]
    if moving and filtered:
        rates[0] += alpha * (sd - rates[0])
        rates[1] += alpha * (sdd - rates[1])
        sd, sdd = rates[0], rates[1]
    ev = np.empty((3, 3))
    eval_point(breaks, c0, c1, c2, phase[0], ev)
    ref_d = np.zeros(3)
    ref_dd = np.zeros(3)
    if moving:
        for i in range(3):
            ref_d[i] = ev[1, i] * sd
            ref_dd[i] = ev[2, i] * sd * sd + ev[1, i] * sdd
    admittance_step(moving, ad, bd, mbk[0], mbk[1], mbk[2], adm, force, ev[0], ref_d, ref_dd)
    for i in range(3):
        mu_out[i] = ev[0, i]
    osc_torque(jac, jminv, bias, q, qd, x, rot, adm[0], adm[1], adm[2], rot_des, q_home, gains, tau_limit, tau, force)
