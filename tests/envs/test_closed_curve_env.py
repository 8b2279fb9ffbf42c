"""Closed curves in the envs: target following laps the library's circle, center reaching aims at its centre.

GN, LQT and VM each follow a target that goes round the closed circle three times (27 s at 7 cm/s, a scripted
user of the population): the phase wraps at the seam with no jump -- once the run has settled (after 3 s), the
largest change per tick of ṡ and of the handle force in the ticks at a seam crossing is no larger than the
largest elsewhere -- and the phase, unwrapped, makes the three laps. On the circle, center reaching's goal is the
circle's centre (the EDS of every point) and a run completes.
"""

from __future__ import annotations

from functools import cache

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401
from baselines.experiments.runner import run_metrics
from baselines.profiles import sample_population
from baselines.scripted import make_scripted_operator
from vf_envs.curves import Curve, library
from vf_envs.envs.tasks import CenterReachingTask, TargetFollowingTask
from vf_envs.errors import VFError

LAPS, SECONDS = 3.0, 27.0
SETTLED = 3000  # [ticks] 3 s at 1 kHz


@cache
def _run(task_name: str, updater: str):
    circle = library.circle()
    profile = sample_population(0)[0].profile("dominant")
    if task_name == "target_following":
        env_id, task = "vf_envs/TargetFollowing-v1", TargetFollowingTask(duration=SECONDS, laps=LAPS)
    else:
        env_id, task = "vf_envs/CenterReaching-v1", CenterReachingTask(duration=10.0)
    env = gym.make(env_id, task=task, updater=updater, curve=circle, record=True, operator_profile=profile.arm,
                   max_episode_steps=10**9)  # fmt: skip
    base = env.unwrapped
    operator = make_scripted_operator(task_name, profile, agent_dt=base.agent_dt, hand_reach=base.hand_reach, seed=1)
    obs, _ = env.reset(seed=0)
    terminated = False
    for _ in range(int(round(task.duration / base.agent_dt))):
        obs, _, terminated, _, _ = env.step(operator.predict(obs, deterministic=True)[0])
        if terminated:
            break
    record = {k: np.array(v) for k, v in base.recording().items()}
    metrics = run_metrics(task_name, record, base.curve, base.physics_dt, goal=base.target)
    target = np.array(base.target)
    env.close()
    return circle, record, metrics, terminated, target


@pytest.mark.parametrize("updater", ["gn", "lqt", "vm"])
def test_target_following_laps_the_circle_without_a_jump_at_the_seam(updater):
    circle, record, metrics, terminated, _ = _run("target_following", updater)
    assert not terminated
    s, sdot, force = record["s"], record["sdot"], record["force"]
    length = circle.length
    assert (s >= 0.0).all() and (s < length).all()
    assert np.ptp(np.unwrap(s, period=length)) / length == pytest.approx(LAPS, abs=0.05)
    crossings = np.flatnonzero(np.abs(np.diff(s)) > 0.5 * length)
    crossings = crossings[crossings > SETTLED]
    assert crossings.size >= 2  # at L and 2L (the third lap ends as the run does)
    at = np.zeros(s.size - 1, dtype=bool)
    for c in crossings:
        at[c - 2 : c + 3] = True
    elsewhere = ~at & (np.arange(s.size - 1) > SETTLED)
    for values in (np.abs(np.diff(sdot)), np.linalg.norm(np.diff(force, axis=0), axis=1)):
        assert values[at].max() <= values[elsewhere].max(), (values[at].max(), values[elsewhere].max())
    assert np.isfinite(metrics["dsj_s"]) and abs(metrics["phase_lag_mm"]) < 50.0  # the lag the shorter way round


def test_center_reaching_on_the_circle_aims_at_its_centre():
    circle, record, metrics, terminated, goal = _run("center_reaching", "lqt")
    np.testing.assert_allclose(goal, library.WORKSPACE_CENTER, atol=1e-4)
    assert not terminated and np.isfinite(metrics["min_distance_mm"])
    assert np.isfinite(record["s"]).all() and (record["s"] < circle.length).all()


def test_laps_need_a_closed_curve():
    env = gym.make("vf_envs/TargetFollowing-v1", task=TargetFollowingTask(laps=2.0), curve="arc")
    with pytest.raises(VFError, match="laps=2 needs a closed curve"):
        env.reset(seed=0)
    with pytest.raises(VFError, match="laps must lie in"):
        TargetFollowingTask(laps=0.0)


def test_an_open_fit_of_a_closed_path_is_still_refused_unless_its_seam_is_kept():
    t = np.linspace(-np.pi / 2, 1.5 * np.pi, 4000)
    pts = np.asarray(library.WORKSPACE_CENTER) + 0.1 * np.c_[np.cos(t), np.sin(t), 0 * t]
    open_fit = Curve.from_points(pts, 0.005)
    assert not open_fit.closed
    with pytest.raises(VFError, match=r"open fit of a closed path.*closed=True"):
        gym.make("vf_envs/TargetFollowing-v1", curve=open_fit)
    gym.make("vf_envs/TargetFollowing-v1", curve=open_fit, closed_curve="open").close()
    gym.make("vf_envs/TargetFollowing-v1", curve=Curve.from_points(pts, 0.005, closed=True)).close()
