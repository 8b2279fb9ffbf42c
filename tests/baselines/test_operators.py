"""Simulated users and scripted operators."""


import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401
from baselines.profiles import OperatorProfile, sample_population
from baselines.proportional import ProportionalOperator
from baselines.scripted import CenterReachingOperator, TargetFollowingOperator, make_scripted_operator
from vf_envs import VFError


def test_population_is_reproducible_and_has_the_requested_mix():
    a, b = sample_population(3), sample_population(3)
    assert a == b
    assert sum(u.expertise == "novice" for u in a) == 4
    assert sum(u.dominant_hand == "left" for u in a) == 1
    assert [u.user_id for u in a] == list(range(10))
    assert sample_population(4) != a
    small = sample_population(0, n=3, n_novice=2, n_left=0)
    assert len(small) == 3 and sum(u.expertise == "novice" for u in small) == 2
    for u in a:
        assert 0.15 <= u.dominant.delay <= 0.25 and 0.0 <= u.dominant.prediction_gain <= 1.0


@pytest.mark.parametrize("kwargs", [{"seed": 1.5}, {"seed": 0, "n": 0}, {"seed": 0, "n_novice": 11},
                                    {"seed": 0, "n_left": -1}, {"seed": 0, "n": 2, "n_left": 3}])  # fmt: skip
def test_population_bad_arguments(kwargs):
    with pytest.raises(VFError):
        sample_population(**kwargs)


def test_non_dominant_hand_is_slower_and_noisier():
    user = sample_population(0)[0]
    dom, other = user.profile("dominant"), user.profile("non_dominant")
    assert other.hand != dom.hand and user.profile(other.hand) == other
    assert other.delay > dom.delay and other.crossover < dom.crossover
    assert other.tremor > dom.tremor and other.force_noise > dom.force_noise


def test_presets_and_validation():
    expert, novice = OperatorProfile.expert(), OperatorProfile.novice()
    assert novice.stiffness > expert.stiffness and novice.delay > expert.delay
    assert expert.damping == pytest.approx(0.05 * expert.stiffness)
    arm = expert.arm
    assert arm.stiffness == expert.stiffness and arm.mass == expert.hand_mass and arm.tremor_amplitude == expert.tremor
    for bad in ({"stiffness": 0.0}, {"delay": -0.1}, {"prediction_gain": 1.5}, {"hand": "both"}, {"tremor": np.nan}):
        with pytest.raises(VFError):
            OperatorProfile(**bad)


def _episode(env_id, operator, seconds, seed=0):
    env = gym.make(env_id, updater="lqt", operator_profile=operator.profile.arm, record=True)
    obs, _ = env.reset(seed=seed)
    errors = []
    for _ in range(int(seconds / env.unwrapped.agent_dt)):
        action, state = operator.predict(obs)
        assert action.shape == (3,) and action.dtype == np.float32 and np.all(np.abs(action) <= 1)
        assert state is None
        obs, _, terminated, _, info = env.step(action)
        assert np.isfinite(obs).all()
        assert not terminated, info.get("failure")
        errors.append(info["tracking_error"])
    return env, np.array(errors)


def test_target_follower_tracks_the_target():
    prof = OperatorProfile.expert()
    env, errors = _episode("vf_envs/TargetFollowing-v1", TargetFollowingOperator(prof, seed=1), 10.0)
    assert errors[100:].mean() < 0.04  # a few centimetres, as the paper's users


def test_center_reacher_visits_the_centre():
    prof = OperatorProfile.expert()
    env, _ = _episode("vf_envs/CenterReaching-v1", CenterReachingOperator(prof, seed=1), 8.0)
    rec = env.unwrapped.recording()
    d = np.linalg.norm(rec["x"] - env.unwrapped.target, axis=1)
    assert d[0] > 0.09  # starts on the arc, 10 cm from the centre
    assert d.min() < 0.01  # closes the loop and gets to the centre against the fixture's spring


def test_same_seed_same_actions_and_batches():
    obs = np.zeros(12, dtype=np.float32)
    obs[6:9] = [0.05, 0.0, 0.0]
    runs = []
    for _ in range(2):
        op = make_scripted_operator("target_following", OperatorProfile.novice(), seed=5)
        runs.append([op.predict(obs + 0.001 * k)[0] for k in range(30)])
    assert np.array_equal(np.array(runs[0]), np.array(runs[1]))
    op = make_scripted_operator("center_reaching", OperatorProfile.expert(), seed=5)
    batch = np.stack([obs, obs])
    actions, _ = op.predict(batch, episode_start=np.array([True, True]))
    assert actions.shape == (2, 3)
    with pytest.raises(VFError):
        op.predict(np.zeros(5))
    with pytest.raises(VFError):
        make_scripted_operator("juggling", OperatorProfile.expert())


def test_proportional_operator():
    op = ProportionalOperator(gain=1.0, hand_reach=0.1)
    obs = np.zeros(12)
    obs[6:9] = [0.05, -0.5, 0.0]
    action, _ = op.predict(obs)
    assert np.allclose(action, [0.5, -1.0, 0.0])
