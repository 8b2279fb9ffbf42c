"""The env's numbers are bounded, each bound with what it stands for; a mapping of unknown fields is a VFError."""

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401
from vf_envs.envs.vf_env import HAND_REACH_RANGE, MAX_FORCE_RANGE, MAX_REWARD_WEIGHT
from vf_envs.errors import VFError

ENV = "vf_envs/CenterReaching-v1"


@pytest.mark.parametrize(
    ("name", "value", "message"),
    [
        ("hand_reach", 1e300, r"hand_reach must lie in \[0.0001, 1\], got 1e\+300 \(m: from what the encoders"),
        ("hand_reach", 1e-300, r"hand_reach must lie in \[0.0001, 1\]"),
        ("max_force", 1e300, r"max_force must lie in \[0.1, 1000\].*any person's push"),
        ("max_force", 1e-300, r"max_force must lie in \[0.1, 1000\]"),
        ("workspace_radius", 1e300, r"workspace_radius must lie in \(0, 2\].*observation's positions"),
        ("tracking_weight", 1e308, r"tracking_weight must lie in \[0, 1e\+06\].*float32"),
        ("failure_penalty", 1e308, r"failure_penalty must lie in \[0, 1e\+06\]"),
        ("reference_cutoff", 1e308, r"reference_cutoff must lie in \(0.001, 500\].*Nyquist"),
        ("reference_cutoff", 1e-300, r"reference_cutoff must lie in \(0.001, 500\]"),
    ],
)
def test_an_absurd_number_is_refused_with_its_range_and_reason(name, value, message):
    with pytest.raises(VFError, match=message):
        gym.make(ENV, updater="gn", **{name: value})


def test_the_bounds_themselves_are_accepted():
    for kwargs in ({"hand_reach": HAND_REACH_RANGE[1], "max_force": MAX_FORCE_RANGE[0]},
                   {"hand_reach": HAND_REACH_RANGE[0], "max_force": MAX_FORCE_RANGE[1], "workspace_radius": 2.0,
                    "tracking_weight": MAX_REWARD_WEIGHT}):  # fmt: skip
        env = gym.make(ENV, updater="gn", **kwargs)
        env.reset(seed=0)
        obs, reward, *_ = env.step(np.zeros(3))
        assert np.isfinite(obs).all() and np.isfinite(reward)


def test_an_operator_profile_with_an_unknown_field_is_a_vferror():
    with pytest.raises(VFError, match=r"operator_profile got unknown option\(s\) 'bogus'; valid options are .*stiffness"):
        gym.make(ENV, updater="gn", operator_profile={"bogus": 1})


def test_a_numpy_integer_seed_is_taken():
    env = gym.make(ENV, updater="gn")
    a, _ = env.reset(seed=np.int64(5))
    b, _ = env.reset(seed=5)
    np.testing.assert_array_equal(a, b)
