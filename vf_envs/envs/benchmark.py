"""Real-time factors of the environments and of raw MuJoCo stepping, and the cost of each part of a tick."""

from __future__ import annotations

import time
from typing import Any

import mujoco
import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs.envs.vf_env import VirtualFixtureEnv
from vf_envs.sim.mjc import mj_jacSite, mj_solveM, mj_step1, mj_step2

__all__ = ["physics_tick_cost", "raw_real_time_factor", "real_time_factor"]


def real_time_factor(env: VirtualFixtureEnv, steps: int, seed: int = 0, operator: Any = None) -> float:
    """Simulated seconds per wall second over ``steps`` agent steps of ``env`` (or of a wrapper of one).

    The action is a slow, smooth push (so every part of the loop is busy),
    or ``operator.predict(obs)`` (an SB3-style operator, outside the timing);
    the episode is reset when it ends (and the operator told so,
    ``episode_start``). Time in ``reset`` is not counted.
    """
    obs, _ = env.reset(seed=seed)
    agent_dt = env.unwrapped.agent_dt  # the env itself, or wrapped (a TimeLimit ends its episodes)
    elapsed, simulated, start = 0.0, 0.0, True
    for k in range(steps):
        if operator is None:
            a = 0.5 * np.array([np.sin(0.05 * k), np.cos(0.03 * k), 0.3 * np.sin(0.02 * k)])
        else:
            a = operator.predict(obs, episode_start=np.array([start]))[0]
            start = False
        t0 = time.perf_counter()
        obs, _, terminated, truncated, _ = env.step(a)
        elapsed += time.perf_counter() - t0
        simulated += agent_dt
        if terminated or truncated:
            obs, _ = env.reset()
            start = True
    return simulated / elapsed


def raw_real_time_factor(env: VirtualFixtureEnv, steps: int) -> float:
    """``mj_step`` alone on a copy of the env's compiled model and state (zero torques)."""
    m = env.sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = env.sim.data.qpos
    d.ctrl[:] = env.sim.robot_bias()
    mujoco.mj_forward(m, d)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return steps * m.opt.timestep / (time.perf_counter() - t0)


@kernel
def _physics_ticks(m, d, n, jacobians, jac, jminv, site, ctrl, bias):  # pragma: no cover - compiled
    """``n`` physics ticks from compiled code: mj_step1, (the EE Jacobians,) bias torques, mj_step2."""
    for _ in range(n):
        mj_step1(m, d)
        if jacobians:
            mj_jacSite(m, d, jac.ctypes.data, jac[3:].ctypes.data, site)
            mj_solveM(m, d, jminv.ctypes.data, jac.ctypes.data, 6)
        for j in range(ctrl.shape[0]):
            ctrl[j] = bias[j]
        mj_step2(m, d)


def physics_tick_cost(env: VirtualFixtureEnv, ticks: int, jacobians: bool) -> float:
    """Seconds per physics tick of the bare loop (compiled, the arm held by its bias torques) on a copy of the state.

    ``jacobians``: also compute J and J M⁻¹ at the EE each tick, as the env's loop does.
    """
    m = env.sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = env.sim.data.qpos
    mujoco.mj_forward(m, d)
    jac, jminv = np.zeros((6, m.nv)), np.zeros((6, m.nv))
    _physics_ticks(m._address, d._address, 2, jacobians, jac, jminv, env.sim.ee_id, d.ctrl, d.qfrc_bias)  # compile
    t0 = time.perf_counter()
    _physics_ticks(m._address, d._address, ticks, jacobians, jac, jminv, env.sim.ee_id, d.ctrl, d.qfrc_bias)
    return (time.perf_counter() - t0) / ticks
