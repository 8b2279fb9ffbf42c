"""Real-time factors of the environments and of raw MuJoCo stepping."""

from __future__ import annotations

import time

import mujoco
import numpy as np

from vf_envs.envs.vf_env import VirtualFixtureEnv

__all__ = ["raw_real_time_factor", "real_time_factor"]


def real_time_factor(env: VirtualFixtureEnv, steps: int, seed: int = 0) -> float:
    """Simulated seconds per wall second over ``steps`` agent steps.

    The action is a slow, smooth push (so every part of the loop is busy);
    the episode is reset when it ends. Time in ``reset`` is not counted.
    """
    env.reset(seed=seed)
    elapsed, simulated = 0.0, 0.0
    for k in range(steps):
        a = 0.5 * np.array([np.sin(0.05 * k), np.cos(0.03 * k), 0.3 * np.sin(0.02 * k)])
        t0 = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(a)
        elapsed += time.perf_counter() - t0
        simulated += env.agent_dt
        if terminated or truncated:
            env.reset()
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
