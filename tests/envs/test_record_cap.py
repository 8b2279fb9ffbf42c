"""``record_seconds`` caps a recording at its most recent seconds; the recording is otherwise the same."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401
from vf_envs.errors import VFError


def _record(**kwargs):
    env = gym.make("vf_envs/TargetFollowing-v1", updater="gn", record=True, **kwargs)
    env.reset(seed=0)
    for _ in range(40):  # 0.8 s of simulated time
        env.step(np.zeros(3))
    out = env.unwrapped.recording()
    env.close()
    return out


def test_the_cap_keeps_the_most_recent_seconds_of_the_same_recording():
    whole, capped = _record(), _record(record_seconds=0.25)
    assert whole["time"].shape[0] == 800 and capped["time"].shape[0] == 250
    for key in whole:
        np.testing.assert_array_equal(capped[key], whole[key][-250:])


def test_the_cap_is_checked():
    with pytest.raises(VFError, match="record_seconds must lie in"):
        gym.make("vf_envs/TargetFollowing-v1", record=True, record_seconds=1e9)
    with pytest.raises(VFError, match="pass record=True"):
        gym.make("vf_envs/TargetFollowing-v1", record_seconds=1.0)
