"""The physics ticks of one agent step, compiled: no return to Python per tick (docs/design.md §1).

:func:`run_ticks` runs ticks ``k .. n-1`` of an agent step. Each tick is, in
this order: ``mj_step1``; the EE Jacobian (``mj_jacSite``) and J M⁻¹
(``mj_solveM``); the safety check; the true and the measured EE position and
velocity (:mod:`vf_envs.sim.sensors`); at a control tick the F/T reading
with its noise, the phase (the updater's compiled kernel, or its model's
propagation between updates), the hand-weight correction
(``mj_jacBodyCom``) and the fixture controller's tick
(:func:`vf_envs.control.loop.fixture_tick`, which under "gc" commands the
bias torques); the operator's hand and its wrench on the handle
(:func:`vf_envs.control.hand.hand_tick`); ``mj_step2``; the record. MuJoCo's
C functions are called through :mod:`vf_envs.sim.mjc`.

Each component hands the loop one typed record of its own arrays, which the
loop updates in place: the simulator (:class:`~vf_envs.sim.robot.SimLoop`),
the measurements (:class:`~vf_envs.sim.sensors.SensorLoop`), the fixture
controller (:class:`~vf_envs.control.loop.FixtureLoop`), the hand
(:class:`~vf_envs.control.hand.HandLoop`), the updater
(:class:`~vf_envs.phase.kernels.PhaseLoop`) and the safety monitor
(:class:`~vf_envs.sim.safety.SafetyLoop`); the agent step's own inputs and
counters are a :class:`StepLoop`. :class:`TickLoop` builds them and runs one
agent step.

An updater without a compiled kernel (one of one's own, or the LQT's batch
solver) makes the loop return at its update ticks
with status :data:`NEEDS_UPDATE`, the tick's measurement done; the driver
calls the updater in Python and resumes the same tick (``resume=True``). An
updater whose ``propagate`` the loop does not know makes it return with
:data:`NEEDS_PROPAGATE` at every control tick between updates.

The phase (:mod:`vf_envs.phase.kernels`), the fixture's tick and the hand's
are the functions the object API calls (:class:`~vf_envs.phase.PhaseUpdater`,
:class:`~vf_envs.control.FixtureController`,
:class:`~vf_envs.control.HumanHand`); the sensors and the physics are written
operation for operation as :class:`~vf_envs.sim.robot.PandaSim` and
:class:`~vf_envs.sim.sensors.JointEncoders`, so a step equals the object API
bit for bit on one machine (``tests/envs/test_tick_loop.py``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs.control.fixture import FixtureController
from vf_envs.control.hand import HumanHand, hand_tick
from vf_envs.control.loop import fixture_tick
from vf_envs.phase import kernels as pk
from vf_envs.phase.base import Diagnostics, PhaseState, PhaseUpdater
from vf_envs.phase.kernels import P_CUR_S, P_S
from vf_envs.sim.mjc import mj_jacBodyCom, mj_jacSite, mj_solveM, mj_step1, mj_step2
from vf_envs.sim.robot import PandaSim, ft_force
from vf_envs.sim.safety import SafetyLimits, SafetyStop, check_limits, safety_loop
from vf_envs.sim.sensors import Measurements, measure

__all__ = ["DONE", "KERNELS", "NEEDS_PROPAGATE", "NEEDS_UPDATE", "NON_FINITE", "N_REC", "PROPAGATIONS", "REC_FIELDS",
           "SAFETY_STOP", "StepLoop", "TickLoop", "run_ticks"]

#: The phase kernels (:mod:`vf_envs.phase.kernels`): of ``advance``, of ``propagate``.
KERNELS, PROPAGATIONS = pk.ADVANCE_KERNELS, pk.PROPAGATE_KERNELS
_ADVANCE_PYTHON, _PROPAGATE_PYTHON = KERNELS["python"], PROPAGATIONS["python"]
#: Return status of :func:`run_ticks`.
DONE, NEEDS_UPDATE, NEEDS_PROPAGATE, NON_FINITE, SAFETY_STOP = 0, 1, 2, 3, 4

# Rows of the record ``rec[k, row]`` (3,) each; the phase goes in row REC_PHASE.
REC_X, REC_XDOT, REC_X_TRUE, REC_FORCE, REC_HAND, REC_MU, REC_MU_HAT, REC_MU_HAT_ACC, REC_TARGET, REC_PHASE = range(10)
N_REC = 10
#: The recorded signals and their rows (the phase's three components are row REC_PHASE).
REC_FIELDS = {"x": REC_X, "xdot": REC_XDOT, "x_true": REC_X_TRUE, "force": REC_FORCE, "hand_force": REC_HAND,
              "mu": REC_MU, "mu_hat": REC_MU_HAT, "mu_hat_acc": REC_MU_HAT_ACC, "target": REC_TARGET}  # fmt: skip
# Slots of StepLoop.counters.
C_SINCE, C_DONE = 0, 1


class StepLoop(NamedTuple):
    """One agent step's rates, inputs and counters (:class:`TickLoop` builds it)."""

    n_control: int  #: physics ticks per control tick
    n_updater: int  #: control ticks per update
    control_dt: float  #: [s]
    record: bool  #: keep every tick in ``rec``
    counters: np.ndarray  #: int64 (2,): control ticks since the last update, ticks done in this step
    target: np.ndarray  #: (3,) the step's target, for the record
    hand_noise: np.ndarray  #: (n, 6) the hand's standard-normal draws, one row per tick
    ft_noise: np.ndarray  #: (n_control_ticks, 3) the F/T noise [N], one row per control tick
    jitter: np.ndarray  #: (n,) [s] the sampling-time offset of each tick's position
    rec: np.ndarray  #: (n, N_REC, 3) the record (one row if not recording)


@kernel
def run_ticks(m, d, k, n, resume, step, sim, sensors, fixture, hand, updater, safety):  # noqa: C901  # pragma: no cover
    """Run ticks ``k .. n-1``; return (the tick it stopped at, status).

    ``m``, ``d``: the addresses of MjModel and MjData; ``step`` a
    :class:`StepLoop`, then the components' records (module docstring).
    ``resume``: tick ``k`` was stopped at with :data:`NEEDS_UPDATE` or
    :data:`NEEDS_PROPAGATE` and the driver has since set the phase in use
    (and, after an update, the state): continue it after its measurement.
    ``step.counters[C_DONE]`` counts the completed ticks of the step.
    ``step.jitter[k]`` [s]: the sampling-time offset of tick k's position as
    the phase updater receives it and the record keeps it, ``sampled`` =
    x_m + ẋ jitter[k] (the controller uses x_m; vf_envs.sim.sensors). With
    ``safety.on`` every tick first checks the state against the limits
    (:func:`vf_envs.sim.safety.check_limits`) and returns
    :data:`SAFETY_STOP` at the first one crossed, its report in
    ``safety.out``.
    """
    n_control, n_updater, counters = step.n_control, step.n_updater, step.counters
    guides = fixture.guides
    phase, length = updater.phase, updater.length
    truth, meas, sampled, force = sensors.truth, sensors.measured, sensors.sampled, sensors.force
    jac, qvel, site_x = sim.jac, sim.qvel, sim.site_x
    nq = fixture.home.shape[0]
    lever = np.empty(3)
    spin = np.empty(3)
    jacp_addr, jacr_addr = jac.ctypes.data, jac[3:].ctypes.data
    while k < n:
        control = k % n_control == 0
        if not resume:
            mj_step1(m, d)
            mj_jacSite(m, d, jacp_addr, jacr_addr, sim.ee)
            mj_solveM(m, d, sim.jminv.ctypes.data, jac.ctypes.data, 6)
            xd = jac[:3] @ qvel  # BLAS, as numpy computes it: the same bits as the object API
            total = site_x[0] + site_x[1] + site_x[2] + xd[0] + xd[1] + xd[2]
            if not np.isfinite(total):  # the last good tick's state stays in truth and meas
                return k, NON_FINITE
            for i in range(3):
                truth[0, i] = site_x[i]
                truth[1, i] = xd[i]
            if safety.on:
                for i in range(3):  # the EE's angular velocity
                    spin[i] = 0.0
                    for j in range(qvel.shape[0]):
                        spin[i] += jac[3 + i, j] * qvel[j]
                if check_limits(safety.limits, safety.steps[0], sim.qpos[:nq], qvel[:nq], sim.qacc[:nq],
                                safety.state[0], fixture.tau, safety.state[1], xd, spin, hand.state[3], jac[:3, :nq],
                                sim.dt, step.control_dt, safety.out):  # fmt: skip
                    return k, SAFETY_STOP
                for j in range(nq):
                    safety.state[0, j] = sim.qacc[j]
            if sensors.encoders:
                measure(sim.qpos[:nq], jac[:3, :nq], truth[0], sensors.resolution, sensors.alpha, sim.dt,
                        sensors.encoder_state, meas[0], meas[1])  # fmt: skip
            else:
                for i in range(3):
                    meas[0, i] = truth[0, i]
                    meas[1, i] = truth[1, i]
            for i in range(3):
                sampled[i] = meas[0, i] + truth[1, i] * step.jitter[k]
            if control and guides:
                since = counters[C_SINCE]
                if since == 0:
                    if updater.advance == _ADVANCE_PYTHON:
                        return k, NEEDS_UPDATE
                    if not pk.advance(updater.advance, updater.breaks, updater.h0, updater.h1, updater.h2,
                                      updater.params, updater.work, phase, sampled, meas[1], updater.dt,
                                      length):  # fmt: skip
                        return k, NON_FINITE
                    for i in range(3):
                        phase[P_CUR_S + i] = phase[P_S + i]
                else:
                    if updater.propagate == _PROPAGATE_PYTHON:
                        return k, NEEDS_PROPAGATE
                    if not pk.propagate(updater.propagate, updater.params, phase, since * step.control_dt, length):
                        return k, NON_FINITE
        resume = False
        if control:
            for j in range(nq):  # the command of the last control tick, for the torque rate
                safety.state[1, j] = fixture.tau[j]
            ft_force(sim.sensordata, sim.ft_adr, sim.ft_rot, sim.handle_weight, force)
            row = k // n_control
            for i in range(3):
                force[i] = force[i] + step.ft_noise[row, i]
            if guides:
                counters[C_SINCE] = (counters[C_SINCE] + 1) % n_updater
            if sim.extra_mass[0]:
                mj_jacBodyCom(m, d, sim.jac_com.ctypes.data, 0, sim.handle)
            fixture_tick(fixture, phase[P_CUR_S : P_CUR_S + 3], force, jac, sim.jminv, sim.qfrc_bias, sim.jac_com,
                         sim.extra_weight, sensors.q, sensors.qd, meas[0], sim.site_rot)  # fmt: skip
        for i in range(3):
            lever[i] = truth[0, i] - sim.xipos[i]
        hand_tick(hand, truth[0], truth[1], step.hand_noise[k], lever, sim.wrench)
        for j in range(nq):
            sim.ctrl[j] = fixture.tau[j]
        mj_step2(m, d)
        safety.steps[0] += 1
        if step.record:
            r = step.rec[k]
            for i in range(3):
                r[REC_X, i] = sampled[i]
                r[REC_XDOT, i] = meas[1, i]
                r[REC_X_TRUE, i] = truth[0, i]
                r[REC_FORCE, i] = force[i]
                r[REC_HAND, i] = hand.state[3, i]
                r[REC_TARGET, i] = step.target[i]
                r[REC_PHASE, i] = phase[P_CUR_S + i] if guides else np.nan
                r[REC_MU, i] = fixture.mu[i] if guides else np.nan
                r[REC_MU_HAT, i] = fixture.admittance[0, i] if guides else np.nan
                r[REC_MU_HAT_ACC, i] = fixture.admittance[2, i] if guides else np.nan
        counters[C_DONE] += 1
        k += 1
    return k, DONE


class TickLoop:
    """The compiled loop over one env's components: builds their records once and runs one agent step at a time.

    Args:
        sim, sensors, fixture, hand, updater: the components (the loop
            advances their own arrays, so the object API sees the state the
            loop leaves).
        safety: the limits a run is stopped at (None: none).
        n_control, n_updater: physics ticks per control tick, control ticks
            per update.
        control_dt: the control period [s].
        record: keep every tick (:meth:`run`'s ``rec``).

    The phase in use (:attr:`phase`), the control ticks since the last update
    and the safety monitor's state are the loop's, reset by :meth:`reset`;
    a loop holds views of the simulator's data, so it is rebuilt, not
    pickled (:meth:`state` and :meth:`restore` carry the rest).
    """

    def __init__(self, sim: PandaSim, sensors: Measurements, fixture: FixtureController, hand: HumanHand,
                 updater: PhaseUpdater, safety: SafetyLimits | None, n_control: int, n_updater: int,
                 control_dt: float, record: bool) -> None:  # fmt: skip
        self.sim, self.sensors, self.fixture, self.hand, self.updater = sim, sensors, fixture, hand, updater
        self._records = (sim.loop_state(), sensors.loop_state(sim.q, sim.qd), fixture.loop_state(), hand.loop_state())
        self._safety = safety_loop(safety)
        self._rates = (int(n_control), int(n_updater), float(control_dt), bool(record))
        self._counters = np.zeros(2, dtype=np.int64)
        self._no_record = np.zeros((1, N_REC, 3))
        self.phase: PhaseState | None = None
        self.diagnostics: Diagnostics | None = None

    def reset(self) -> None:
        """At the start of an episode, after the components' resets: the updater's state is the phase in use."""
        self._counters[:] = 0
        self._safety.reset()
        self.phase = self.updater.state
        self.diagnostics = None

    def state(self) -> dict:
        """The loop's own state (for pickling the env)."""
        return {"phase": self.phase, "diagnostics": self.diagnostics, "since": int(self._counters[C_SINCE]),
                "safety": (self._safety.state.copy(), self._safety.out.copy(), int(self._safety.steps[0]))}  # fmt: skip

    def restore(self, state: dict) -> None:
        """Take back :meth:`state`."""
        self.phase, self.diagnostics = state["phase"], state["diagnostics"]
        self._counters[C_SINCE] = state["since"]
        safety_state, out, steps = state["safety"]
        self._safety.state[:], self._safety.out[:], self._safety.steps[0] = safety_state, out, steps

    def safety_stop(self) -> SafetyStop:
        """The stop the last :data:`SAFETY_STOP` reported."""
        return self._safety.stop(self.sim.time)

    def run(self, n: int, target: np.ndarray, hand_noise: np.ndarray, ft_noise: np.ndarray, jitter: np.ndarray,
            rec: np.ndarray | None) -> tuple[int, int]:  # fmt: skip
        """Ticks ``0 .. n-1`` of one agent step; (ticks done, status).

        The status is :data:`DONE`, :data:`NON_FINITE` or :data:`SAFETY_STOP`.
        The hand's command is :attr:`HumanHand.command`; its stats are zeroed
        first. ``rec``: (n, N_REC, 3) for the record, or None.
        """
        sim, updater = self.sim, self.updater
        sim_rec, sensors, fixture, hand = self._records
        phase = updater.loop_state()  # the updater's state, reloaded
        if updater.guides:  # the phase in use, as the last step left it
            ph, buf = self.phase, phase.phase
            buf[P_CUR_S], buf[P_CUR_S + 1], buf[P_CUR_S + 2] = ph.s, ph.sdot, ph.sddot
        self.hand.stats[:] = 0.0
        counters = self._counters
        counters[C_DONE] = 0
        step = StepLoop(*self._rates, counters, target, hand_noise, ft_noise, jitter,
                        self._no_record if rec is None else rec)  # fmt: skip
        m, d = sim.model._address, sim.data._address
        k, resume = 0, False
        while True:
            k, status = run_ticks(m, d, k, n, resume, step, sim_rec, sensors, fixture, hand, phase, self._safety)
            if status == NEEDS_UPDATE:  # an updater without a compiled kernel (one's own)
                updater.loop_update(phase, sensors.sampled.copy(), sensors.measured[1].copy())
                self.diagnostics = updater.diagnostics
            elif status == NEEDS_PROPAGATE:  # a propagation the loop does not know
                updater.loop_propagate(phase, int(counters[C_SINCE]) * step.control_dt)
            else:
                break
            resume = True
        if updater.guides:
            buf = phase.phase
            self.phase = PhaseState(float(buf[P_CUR_S]), float(buf[P_CUR_S + 1]), float(buf[P_CUR_S + 2]))
            if phase.advance != _ADVANCE_PYTHON:  # the compiled kernel advanced the updater
                updater.load_compiled(buf)
                self.diagnostics = updater.diagnostics
        return int(counters[C_DONE]), status
