"""vf_envs.envs.benchmark.real_time_factor: the operator is told where each episode starts."""

import gymnasium as gym
import numpy as np

import vf_envs  # noqa: F401
from vf_envs.envs.benchmark import real_time_factor


class _Recorder:
    """An SB3-style operator that holds still and records the episode_start it is given."""

    def __init__(self):
        self.starts = []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.starts.append(bool(np.asarray(episode_start).item()))
        return np.zeros(3, dtype=np.float32), state


def test_each_episode_starts_with_episode_start_true():
    env = gym.make("vf_envs/TargetFollowing-v1", max_episode_steps=4)  # a TimeLimit ends each episode
    operator = _Recorder()
    rtf = real_time_factor(env, 10, operator=operator)
    assert rtf > 0
    assert operator.starts == [True, False, False, False] * 2 + [True, False]
