"""One control tick of the fixture, compiled: reference, admittance, torques.

Composes, without leaving compiled code, eq. 4 (μ, μ̇ = μ'ṡ, μ̈ = μ''ṡ² +
μ's̈ from the phase state), eq. 17 (:func:`~vf_envs.control.admittance.admittance_step`)
and the operational-space controller (:func:`~vf_envs.control.cartesian.osc_torque`).
The environment calls it once per control tick; each piece is also usable
and tested on its own.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from vf_envs.control.admittance import admittance_step
from vf_envs.control.cartesian import osc_torque
from vf_envs.curves._kernels import eval_point

__all__ = ["fixture_tick"]


@nb.njit(cache=True, nogil=True)
def fixture_tick(moving, breaks, c0, c1, c2, phase, force, ad, bd, mbk, adm, mu_out,
                 jac, jminv, qfrc_bias, jac_com, extra_weight, q, qd, x, rot, rot_des, q_home, gains, tau_limit,
                 tau):  # pragma: no cover  # fmt: skip
    """Torques ``tau`` for one tick; ``adm`` (:attr:`Admittance.state`) and ``mu_out`` (μ) in place.

    Args:
        moving: use the relative admittance form (μ̇, μ̈ from ``phase``).
        breaks, c0, c1, c2: the curve's Bézier segments.
        phase: [s, ṡ, s̈] (ṡ, s̈ already filtered if wanted).
        force: measured force F (3,) [N].
        ad, bd, mbk: :attr:`Admittance.matrices`.
        adm: admittance state (5, 3), updated.
        mu_out: (3,) receives μ(s).
        qfrc_bias, jac_com, extra_weight: MuJoCo's bias forces and the
            correction J_comᵀ m_h g that removes the operator's hand from them
            (:meth:`vf_envs.sim.robot.PandaSim.weight_correction`).
        jac, jminv, q, qd, x, rot, rot_des, q_home, gains, tau_limit, tau:
            as in :func:`osc_torque`, which also compensates ``force``.
    """
    n = q.shape[0]
    bias = np.empty(n)
    for j in range(n):
        acc = qfrc_bias[j]
        for i in range(3):
            acc += jac_com[i, j] * extra_weight[i]
        bias[j] = acc
    ev = np.empty((3, 3))
    eval_point(breaks, c0, c1, c2, phase[0], ev)
    ref_d = np.zeros(3)
    ref_dd = np.zeros(3)
    if moving:
        sd, sdd = phase[1], phase[2]
        for i in range(3):
            ref_d[i] = ev[1, i] * sd
            ref_dd[i] = ev[2, i] * sd * sd + ev[1, i] * sdd
    admittance_step(moving, ad, bd, mbk[0], mbk[1], mbk[2], adm, force, ev[0], ref_d, ref_dd)
    for i in range(3):
        mu_out[i] = ev[0, i]
    osc_torque(jac, jminv, bias, q, qd, x, rot, adm[0], adm[1], adm[2], rot_des, q_home, gains, tau_limit, tau, force)
