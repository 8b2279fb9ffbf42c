"""``observation="dict"``: the goal-conditioned form (Gymnasium-Robotics) and hindsight relabelling with SB3's HER."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import vf_envs  # noqa: F401 - registers the ids
from vf_envs import VFError
from vf_envs.envs.observation import OBS

IDS = ("vf_envs/CenterReaching-v1", "vf_envs/TargetFollowing-v1")


def _pair(env_id, **kwargs):
    return gym.make(env_id, observation="dict", **kwargs), gym.make(env_id, **kwargs)


@pytest.mark.parametrize("observe_phase", [False, True])
@pytest.mark.parametrize("env_id", IDS)
def test_the_dict_holds_the_vector_and_the_reward_is_recomputed_from_it(env_id, observe_phase):
    goal_env, flat_env = _pair(env_id, observe_phase=observe_phase, updater="lqt")
    (d, _), (v, _) = goal_env.reset(seed=3), flat_env.reset(seed=3)
    assert goal_env.observation_space.contains(d)
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform(-1, 1, 3).astype(np.float32)
        d, reward, *_, info = goal_env.step(action)
        v, flat_reward, *_ = flat_env.step(action)
        assert reward == flat_reward  # the same episode, bit for bit
        np.testing.assert_array_equal(d["achieved_goal"], v[OBS.ee_position])
        np.testing.assert_array_equal(d["desired_goal"], v[OBS.target])
        kept = [i for i in range(v.size) if i not in range(OBS.target.start, OBS.target.stop)]
        np.testing.assert_array_equal(d["observation"], v[kept])
        again = goal_env.unwrapped.compute_reward(d["achieved_goal"], d["desired_goal"], info)
        assert again == pytest.approx(reward, abs=1e-5)  # float32 goals
    goal = goal_env.unwrapped
    w = goal.weights["tracking"]
    shifted = d["desired_goal"] + np.array([0.03, -0.04, 0.0], dtype=np.float32)  # 5 cm away
    other = goal.compute_reward(d["achieved_goal"], shifted, info)
    expected = -w * np.linalg.norm(d["achieved_goal"].astype(float) - shifted) + info["reward_effort"] + info[
        "reward_force_rate"]  # fmt: skip
    assert other == pytest.approx(expected, rel=1e-12)


def test_compute_reward_is_vectorised_and_charges_failures():
    env = gym.make(IDS[1], observation="dict").unwrapped
    achieved = np.zeros((4, 3))
    desired = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]])
    infos = np.array([{"reward_effort": -0.01, "reward_force_rate": -0.02}] * 3 + [{"failure": "physics diverged"}])
    out = env.compute_reward(achieved, desired, infos)
    w = env.weights["tracking"]
    np.testing.assert_allclose(out, [-0.03, -w * 0.1 - 0.03, -w * 0.2 - 0.03, -w * 0.3 - env.failure_penalty])
    assert out.shape == (4,)
    for bad in ((np.zeros(3), np.zeros(2), {}), (np.zeros((2, 3)), np.zeros((2, 3)), [{}])):
        with pytest.raises(VFError):
            env.compute_reward(*bad)
    with pytest.raises(VFError, match="observation"):
        gym.make(IDS[0], observation="goal")


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_checker_passes_in_dict_mode(env_id):
    check_env(gym.make(env_id, observation="dict").unwrapped, skip_render_check=True)


def test_sb3_her_replay_buffer_trains_sac_on_it():
    """A short SAC + HER run: the buffer relabels goals through the env's compute_reward."""
    from stable_baselines3 import SAC, HerReplayBuffer
    from stable_baselines3.common.logger import Logger

    env = gym.make(IDS[0], observation="dict", max_episode_steps=50)
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
                learning_starts=100, batch_size=64, train_freq=8, gradient_steps=1, seed=0, device="cpu")  # fmt: skip
    model.set_logger(Logger(folder=None, output_formats=[]))  # SB3's default logger leaves a directory in /tmp
    model.learn(total_timesteps=300)
    buffer = model.replay_buffer
    assert buffer.size() >= 250  # stored transitions (the last, unfinished episode may be left out)
    sample = buffer.sample(64)
    # Relabelled goals are achieved goals of the same episode: some rewards carry a small tracking term.
    relabelled = sample.rewards.numpy().ravel()
    assert np.isfinite(relabelled).all() and relabelled.max() > -0.5
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action)


def test_the_vector_form_has_no_compute_reward():
    """Checkers take an env with a compute_reward for a goal-conditioned one (stable-baselines3's does)."""
    env = gym.make(IDS[0])
    assert not hasattr(env.unwrapped, "compute_reward")
    with pytest.raises(AttributeError, match="observation='dict'"):
        env.unwrapped.compute_reward  # noqa: B018 - the attribute access is the test
