"""The efference copy: a learned operator may perceive its own last command (HumanObservationConfig.efference_copy)."""

import json
import shutil
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import vf_envs  # noqa: E402, F401
from baselines.ppo import (  # noqa: E402
    EFFERENCE_DIM,
    OBS_DIM,
    POLICY_FILES,
    HumanObservationConfig,
    HumanObserver,
    HumanTrainingWrapper,
    PPOOperator,
    default_observation,
    obs_dim,
    observation_for,
    shipped_policy_dir,
)
from baselines.profiles import sample_population  # noqa: E402
from vf_envs import VFError  # noqa: E402

TF, CR = "target_following", "center_reaching"
WITH = HumanObservationConfig(efference_copy=True)


def _env_observation() -> np.ndarray:
    env = gym.make("vf_envs/TargetFollowing-v1")
    obs, _ = env.reset(seed=3)
    return obs


def test_the_observation_ends_with_the_last_action_clipped_to_the_action_space():
    obs = _env_observation()
    observer = HumanObserver(TF, WITH, 0.02, 40.0, seed=0)
    first = observer(obs)
    assert first.shape == (obs_dim(WITH),) == (OBS_DIM + EFFERENCE_DIM,)
    np.testing.assert_array_equal(first[-EFFERENCE_DIM:], 0.0)  # nothing done yet
    observer.acted(np.array([0.25, -2.0, 0.5]))
    np.testing.assert_allclose(observer(obs)[-EFFERENCE_DIM:], [0.25, -1.0, 0.5], rtol=0, atol=1e-7)
    observer.reset()
    np.testing.assert_array_equal(observer(obs)[-EFFERENCE_DIM:], 0.0)  # a new episode forgets it
    plain = HumanObserver(TF, HumanObservationConfig(), 0.02, 40.0, seed=0)
    plain.acted(np.ones(3))
    plain_obs = plain(obs)
    assert plain_obs.shape == (OBS_DIM,)
    # The first 15 entries do not depend on the option (same seed, same noise).
    np.testing.assert_array_equal(HumanObserver(TF, WITH, 0.02, 40.0, seed=0)(obs)[:OBS_DIM], plain_obs)


def test_a_user_profile_keeps_the_efference_copy_and_bad_values_are_refused():
    profile = sample_population(0)[0].dominant
    perceived = observation_for(profile, WITH)
    assert perceived.efference_copy and perceived.delay == pytest.approx(profile.delay)
    assert not observation_for(profile).efference_copy
    with pytest.raises(VFError, match="efference_copy"):
        HumanObservationConfig(efference_copy=1)


def test_the_training_wrapper_shows_the_policy_the_action_it_took():
    env = HumanTrainingWrapper(gym.make("vf_envs/TargetFollowing-v1"), TF, WITH, seed=0)
    assert env.observation_space.shape == (OBS_DIM + EFFERENCE_DIM,)
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs[-EFFERENCE_DIM:], 0.0)
    for action in (np.array([0.3, -0.2, 0.1], np.float32), np.array([-0.5, 0.0, 0.4], np.float32)):
        obs, *_ = env.step(action)
        np.testing.assert_allclose(obs[-EFFERENCE_DIM:], action, atol=1e-7)


def _padded_policy(tmp_path):
    """The shipped center-reaching policy (15 inputs) with 3 more, zero weights on them: an 18-input policy."""
    import torch

    dest = tmp_path / "ec"
    dest.mkdir()
    for file in POLICY_FILES:
        shutil.copy(shipped_policy_dir(CR) / file, dest / file)
    meta = json.loads((dest / "config.json").read_text())
    assert meta["policy"]["obs_dim"] == OBS_DIM
    meta["observation"]["efference_copy"] = True
    meta["policy"]["obs_dim"] = OBS_DIM + EFFERENCE_DIM
    (dest / "config.json").write_text(json.dumps(meta))
    state = torch.load(dest / "policy.pt", weights_only=True)
    for key, value in state.items():
        if value.ndim == 2 and value.shape[1] == OBS_DIM:  # the first layer of each network
            state[key] = torch.cat([value, torch.zeros(value.shape[0], EFFERENCE_DIM)], dim=1)
    torch.save(state, dest / "policy.pt")
    with np.load(dest / "normalization.npz", allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["obs_mean"] = np.concatenate([arrays["obs_mean"], np.zeros(EFFERENCE_DIM)])
    arrays["obs_var"] = np.concatenate([arrays["obs_var"], np.ones(EFFERENCE_DIM)])
    np.savez(dest / "normalization.npz", **arrays)
    return dest


def _inputs_seen(operator):
    seen = []
    predict = operator.policy.predict
    operator.policy.predict = lambda x, **kw: (seen.append(np.array(x)), predict(x, **kw))[1]
    return seen


def test_the_shipped_target_following_operator_sees_its_own_last_action():
    assert default_observation(TF).efference_copy and not default_observation(CR).efference_copy
    operator = PPOOperator(shipped_policy_dir(TF), seed=0)
    assert operator.meta["observation"]["efference_copy"] and operator.meta["policy"]["obs_dim"] == 18
    seen = _inputs_seen(operator)
    env = gym.make("vf_envs/TargetFollowing-v1")
    obs, _ = env.reset(seed=0)
    actions = []
    for _ in range(6):
        action, _ = operator.predict(obs)
        actions.append(action)
        obs, *_ = env.step(action)
    mean, std = operator._mean[-EFFERENCE_DIM:], operator._std[-EFFERENCE_DIM:]
    copies = [x[0, -EFFERENCE_DIM:] * std + mean for x in seen]  # undo the normalisation
    np.testing.assert_allclose(copies[0], 0.0, atol=1e-5)
    for k in range(1, 6):
        np.testing.assert_allclose(copies[k], actions[k - 1], atol=1e-5)
    assert np.ptp(np.array(actions), axis=0).max() > 1e-3  # the actions differ, so the check can fail


def test_zero_weights_on_the_copy_act_as_the_policy_without_it(tmp_path):
    operator, shipped = PPOOperator(_padded_policy(tmp_path), seed=0), PPOOperator(shipped_policy_dir(CR), seed=0)
    env = gym.make("vf_envs/CenterReaching-v1")
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        action, _ = operator.predict(obs)
        np.testing.assert_allclose(action, shipped.predict(obs)[0], atol=1e-6)
        obs, *_ = env.step(action)


def test_a_policy_whose_size_disagrees_with_its_observation_section_is_refused(tmp_path):
    directory = _padded_policy(tmp_path)
    meta = json.loads((directory / "config.json").read_text())
    meta["observation"]["efference_copy"] = False
    (directory / "config.json").write_text(json.dumps(meta))
    with pytest.raises(VFError, match="obs_dim"):
        PPOOperator(directory)
    meta["observation"]["efference_copy"] = True
    meta["policy"]["obs_dim"] = 18.0  # equal to 18, but not a size
    (directory / "config.json").write_text(json.dumps(meta))
    with pytest.raises(VFError, match="obs_dim"):
        PPOOperator(directory)


def test_weights_of_another_input_size_are_refused_naming_the_size(tmp_path):
    """15-input weights under a configuration that says 18 inputs: a VFError that says how many were expected."""
    directory = _padded_policy(tmp_path)
    shutil.copy(shipped_policy_dir(CR) / "policy.pt", directory / "policy.pt")
    with pytest.raises(VFError, match="18-input"):
        PPOOperator(directory)


def test_a_config_file_overrides_only_the_fields_it_names(tmp_path, monkeypatch):
    """vf-train --config: an object's fields go on top of the task's defaults (TASK_OBSERVATION, TASK_COSTS)."""
    import baselines.ppo as ppo
    import baselines.ppo.cli

    seen = {}
    monkeypatch.setattr(baselines.ppo.cli, "train", lambda task, *a, **kw: (seen.update(kw), tmp_path)[1])
    config = tmp_path / "c.json"
    config.write_text(json.dumps({"observation": {"delay": 0.25}, "costs": {"jerk_weight": 0.3}}))
    for task, tracking in ((TF, ppo.MotorCosts().tracking_weight), (CR, ppo.TASK_COSTS[CR].tracking_weight)):
        assert ppo.main(["--task", task, "--timesteps", "10", "--out", str(tmp_path), "--config", str(config)]) == 0
        assert seen["observation"] == replace(default_observation(task), delay=0.25)
        assert seen["observation"].efference_copy == (task == TF)
        assert seen["costs"].jerk_weight == 0.3 and seen["costs"].tracking_weight == tracking
    assert ppo.TASK_COSTS[CR].tracking_weight != ppo.MotorCosts().tracking_weight  # so the check can fail
