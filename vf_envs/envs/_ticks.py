"""The physics ticks of one agent step, compiled: no return to Python per tick (docs/design.md §1).

:func:`run_ticks` runs ticks ``k .. n-1`` of an agent step. Each tick is, in
this order: ``mj_step1``; the EE Jacobian (``mj_jacSite``) and J M⁻¹
(``mj_solveM``); the true and the measured EE position and velocity
(:mod:`vf_envs.sim.sensors`); at a control tick the F/T reading with its
noise, the phase (the updater's compiled kernel, or its model's propagation
between updates), the hand-weight correction (``mj_jacBodyCom``) and the
fixture controller's tick (:func:`vf_envs.control.loop.fixture_tick`, which
under "gc" commands the bias torques); the operator's hand and its wrench on the handle;
``mj_step2``; the record. MuJoCo's C functions are called through
:mod:`vf_envs.sim.mjc`.

An updater without a compiled kernel (the LQT, whose solve is compiled on its
own, and any updater of one's own) makes the loop return at its update ticks
with status :data:`NEEDS_UPDATE`, the tick's measurement done; the env calls
the updater in Python and resumes the same tick (``resume=True``). An updater
whose ``propagate`` the loop does not know makes it return with
:data:`NEEDS_PROPAGATE` at every control tick between updates.

The phase (:mod:`vf_envs.phase.kernels`) and the fixture's tick
(:func:`~vf_envs.control.loop.fixture_tick`) are the functions the object API
calls (:class:`~vf_envs.phase.PhaseUpdater`,
:class:`~vf_envs.control.FixtureController`); the sensors, the hand and the
physics are written operation for operation as :class:`~vf_envs.sim.robot.PandaSim`
and its collaborators, so a step equals the object API bit for bit on one
machine (``tests/envs/test_tick_loop.py``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from vf_envs.control.hand import _step as hand_step
from vf_envs.control.hand import _wrench as hand_wrench
from vf_envs.control.loop import fixture_tick
from vf_envs.phase import kernels as pk
from vf_envs.phase.kernels import N_PHASE, P_CUR_S, P_CUR_SD, P_CUR_SDD, P_JERK, P_RESIDUAL, P_S, P_SD, P_SDD
from vf_envs.sim.mjc import mj_jacBodyCom, mj_jacSite, mj_solveM, mj_step1, mj_step2
from vf_envs.sim.robot import _ft_force
from vf_envs.sim.safety import check_limits
from vf_envs.sim.sensors import _measure

__all__ = ["DONE", "KERNELS", "NEEDS_PROPAGATE", "NEEDS_UPDATE", "NON_FINITE", "N_PHASE", "P_CUR_S", "P_CUR_SD",
           "P_CUR_SDD", "P_JERK", "P_RESIDUAL", "P_S", "P_SD", "P_SDD", "PROPAGATIONS", "SAFETY_STOP", "run_ticks"]

#: The phase kernels (:mod:`vf_envs.phase.kernels`): of ``advance``, of ``propagate``.
KERNELS, PROPAGATIONS = pk.ADVANCE_KERNELS, pk.PROPAGATE_KERNELS
_ADVANCE_PYTHON, _PROPAGATE_PYTHON = KERNELS["python"], PROPAGATIONS["python"]
#: Return status of :func:`run_ticks`.
DONE, NEEDS_UPDATE, NEEDS_PROPAGATE, NON_FINITE, SAFETY_STOP = 0, 1, 2, 3, 4

# Slots of ``ints`` (int64).
I_N_CONTROL, I_N_UPDATER, I_SINCE, I_KERNEL, I_PROPAGATION, I_GUIDES, I_RELATIVE, I_FILTER = range(8)
I_ENCODERS, I_EE, I_HANDLE, I_HAND_MODE, I_EXTRA_MASS, I_FT_ADR, I_RECORD, I_DONE = range(8, 16)
I_SAFETY, I_STEPS = range(16, 18)  # the safety monitor on; integration steps since the reset
N_INTS = 18
# Slots of ``reals`` (float64).
R_CONTROL_DT, R_UPDATER_DT, R_ALPHA, R_LENGTH, R_TOL, R_ENC_RES, R_ENC_ALPHA, R_PHYSICS_DT = range(8)
R_HAND_W, R_HAND_K, R_HAND_B, R_MAX_FORCE, R_MAX_RATE = range(8, 13)
N_REALS = 13
# ``phase`` (float64, N_PHASE): the layout of vf_envs.phase.kernels (P_S ... P_RESIDUAL).
# Rows of the record ``rec[k, row]`` (3,) each; the phase goes in row REC_PHASE.
REC_X, REC_XDOT, REC_X_TRUE, REC_FORCE, REC_HAND, REC_MU, REC_MU_HAT, REC_MU_HAT_ACC, REC_TARGET, REC_PHASE = range(10)
N_REC = 10


@nb.njit(cache=True, nogil=True)
def run_ticks(m, d, k, n, resume, ints, reals, phase, filt, kparams, breaks, c0, c1, c2,  # noqa: C901
              qpos, qvel, site_x, site_rot, xipos, qfrc_bias, sensordata, ft_rot, handle_weight, ctrl, wrench,
              jac, jminv, jac_com, extra_weight, truth, meas, enc_state, q_meas, qd_meas, force, ft_noise,
              ad, bd, mbk, adm, mu, rot_des, q_home, gains, tau_limit, tau,
              command, hand_state, hand_params, hand_previous, hand_noise, support, stats,
              target, rec, qacc, safety, safety_state, safety_out, jitter, sampled):  # pragma: no cover - compiled  # fmt: skip
    """Run ticks ``k .. n-1``; return (the tick it stopped at, status).

    ``resume``: tick ``k`` was stopped at with :data:`NEEDS_UPDATE` or
    :data:`NEEDS_PROPAGATE` and the env has since set phase[4:7] (and, after
    an update, phase[0:4]): continue it after its measurement. ``ints[I_DONE]``
    counts the completed ticks of the step. ``q_meas``, ``qd_meas``: the
    measured joint state the controller uses (the encoders' or the true one).
    ``jitter[k]`` [s]: the sampling-time offset of tick k's position as the
    phase updater receives it and the record keeps it, ``sampled`` = x_m + ẋ
    jitter[k] (the controller uses x_m; vf_envs.sim.sensors).
    With ``ints[I_SAFETY]`` every tick first checks the state against the
    limits ``safety`` (:func:`vf_envs.sim.safety.check_limits`; ``qacc`` the
    simulator's accelerations, ``safety_state`` the last tick's accelerations
    and the last control tick's torques) and returns :data:`SAFETY_STOP` at
    the first one crossed, its report in ``safety_out``.
    Every array is updated in place.
    """
    n_control, n_updater = ints[I_N_CONTROL], ints[I_N_UPDATER]
    kernel, propagation, guides = ints[I_KERNEL], ints[I_PROPAGATION], ints[I_GUIDES] != 0
    length = reals[R_LENGTH]
    nq = q_home.shape[0]
    lever = np.empty(3)
    spin = np.empty(3)
    jacp_addr, jacr_addr = jac.ctypes.data, jac[3:].ctypes.data
    while k < n:
        control = k % n_control == 0
        if not resume:
            mj_step1(m, d)
            mj_jacSite(m, d, jacp_addr, jacr_addr, ints[I_EE])
            mj_solveM(m, d, jminv.ctypes.data, jac.ctypes.data, 6)
            xd = jac[:3] @ qvel  # BLAS, as numpy computes it: the same bits as the per-tick Python loop
            total = site_x[0] + site_x[1] + site_x[2] + xd[0] + xd[1] + xd[2]
            if not np.isfinite(total):  # the last good tick's state stays in truth and meas
                return k, NON_FINITE
            for i in range(3):
                truth[0, i] = site_x[i]
                truth[1, i] = xd[i]
            if ints[I_SAFETY] != 0:
                for i in range(3):  # the EE's angular velocity
                    spin[i] = 0.0
                    for j in range(qvel.shape[0]):
                        spin[i] += jac[3 + i, j] * qvel[j]
                if check_limits(safety, ints[I_STEPS], qpos[:nq], qvel[:nq], qacc[:nq], safety_state[0], tau,
                                safety_state[1], xd, spin, hand_state[3], jac[:3, :nq], reals[R_PHYSICS_DT],
                                reals[R_CONTROL_DT], safety_out):  # fmt: skip
                    return k, SAFETY_STOP
                for j in range(nq):
                    safety_state[0, j] = qacc[j]
            if ints[I_ENCODERS] != 0:
                _measure(qpos[:nq], jac[:3, :nq], truth[0], reals[R_ENC_RES], reals[R_ENC_ALPHA], reals[R_PHYSICS_DT],
                         enc_state, meas[0], meas[1])  # fmt: skip
            else:
                for i in range(3):
                    meas[0, i] = truth[0, i]
                    meas[1, i] = truth[1, i]
            for i in range(3):
                sampled[i] = meas[0, i] + truth[1, i] * jitter[k]
            if control and guides:
                if ints[I_SINCE] == 0:
                    if kernel == _ADVANCE_PYTHON:
                        return k, NEEDS_UPDATE
                    if not pk.advance(kernel, breaks, c0, c1, c2, kparams, phase, sampled, meas[1],
                                      reals[R_UPDATER_DT], length):  # fmt: skip
                        return k, NON_FINITE
                    for i in range(3):
                        phase[P_CUR_S + i] = phase[P_S + i]
                else:
                    if propagation == _PROPAGATE_PYTHON:
                        return k, NEEDS_PROPAGATE
                    if not pk.propagate(propagation, kparams, phase, ints[I_SINCE] * reals[R_CONTROL_DT], length):
                        return k, NON_FINITE
        resume = False
        if control:
            for j in range(nq):  # the command of the last control tick, for the torque rate
                safety_state[1, j] = tau[j]
            _ft_force(sensordata, ints[I_FT_ADR], ft_rot, handle_weight, force)
            row = k // n_control
            for i in range(3):
                force[i] = force[i] + ft_noise[row, i]
            if guides:
                ints[I_SINCE] = (ints[I_SINCE] + 1) % n_updater
            if ints[I_EXTRA_MASS] != 0:
                mj_jacBodyCom(m, d, jac_com.ctypes.data, 0, ints[I_HANDLE])
            fixture_tick(guides, ints[I_RELATIVE] != 0, ints[I_FILTER] != 0, reals[R_ALPHA], filt, breaks, c0, c1, c2,
                         phase[P_CUR_S : P_CUR_S + 3], force, ad, bd, mbk, adm, mu, jac, jminv, qfrc_bias, jac_com,
                         extra_weight, q_meas, qd_meas, meas[0], site_rot, rot_des, q_home, gains, tau_limit,
                         tau)  # fmt: skip
        for i in range(3):
            lever[i] = truth[0, i] - xipos[i]
        hand_step(ints[I_HAND_MODE] != 0, reals[R_HAND_W], reals[R_PHYSICS_DT], reals[R_HAND_K], reals[R_HAND_B],
                  reals[R_MAX_FORCE], reals[R_MAX_RATE], command, truth[0], truth[1], hand_state, hand_noise[k],
                  hand_params)  # fmt: skip
        hand_wrench(hand_state[3], hand_state[7], hand_previous, support, lever, reals[R_PHYSICS_DT], wrench, stats)
        for j in range(nq):
            ctrl[j] = tau[j]
        mj_step2(m, d)
        ints[I_STEPS] += 1
        if ints[I_RECORD] != 0:
            r = rec[k]
            for i in range(3):
                r[REC_X, i] = sampled[i]
                r[REC_XDOT, i] = meas[1, i]
                r[REC_X_TRUE, i] = truth[0, i]
                r[REC_FORCE, i] = force[i]
                r[REC_HAND, i] = hand_state[3, i]
                r[REC_TARGET, i] = target[i]
                r[REC_PHASE, i] = phase[P_CUR_S + i] if guides else np.nan
                r[REC_MU, i] = mu[i] if guides else np.nan
                r[REC_MU_HAT, i] = adm[0, i] if guides else np.nan
                r[REC_MU_HAT_ACC, i] = adm[2, i] if guides else np.nan
        ints[I_DONE] += 1
        k += 1
    return k, DONE
