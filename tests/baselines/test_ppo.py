"""Learned operators: tiny training, save/load, the shipped policies, vf-train's arguments."""

import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import vf_envs  # noqa: E402, F401
from baselines import load_operator  # noqa: E402
from baselines.ppo import HumanObservationConfig, HumanObserver, PPOOperator, shipped_policy_dir, train  # noqa: E402

TASKS = ("target_following", "center_reaching")
TINY = {"n_steps": 128, "batch_size": 64, "n_epochs": 1, "eval_freq": 10**9, "episode_seconds": 2.0}


@pytest.fixture(scope="module", params=TASKS)
def tiny_run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param)
    train(request.param, "lqt", 256, 0, out, n_envs=1, config=TINY, progress_bar=False, vec_env="dummy")
    return request.param, out


def test_tiny_training_writes_the_model_and_its_statistics(tiny_run):
    task, out = tiny_run
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "learning_curve.png"):
        assert (out / name).is_file()
    assert (out / "tb").is_dir()


def test_save_then_load_gives_identical_deterministic_actions(tiny_run):
    from stable_baselines3 import PPO

    task, out = tiny_run
    env = gym.make(f"vf_envs/{'CenterReaching' if task == 'center_reaching' else 'TargetFollowing'}-v0", updater="lqt")
    a, b = PPOOperator(out, seed=3), PPOOperator(out, seed=3)
    model = PPO.load(out / "model.zip", device="cpu")
    with open(out / "vecnormalize.pkl", "rb") as fh:
        stats = pickle.load(fh)
    # The operator's first episode draws its noise from the first child of SeedSequence(seed).
    observer = HumanObserver(task, HumanObservationConfig(**a.meta["observation"]), 0.02, 40.0,
                             seed=np.random.SeedSequence(3).spawn(1)[0])  # fmt: skip
    obs, _ = env.reset(seed=0)
    for _ in range(40):
        act_a, _ = a.predict(obs)
        act_b, _ = b.predict(obs)
        direct, _ = model.predict(stats.normalize_obs(observer(obs)[None]), deterministic=True)
        assert np.array_equal(act_a, act_b)
        assert np.allclose(act_a, np.clip(direct[0], -1, 1), atol=1e-6)
        obs, *_ = env.step(act_a)


@pytest.mark.parametrize("task", TASKS)
def test_shipped_policy_completes_an_episode(task):
    if not (shipped_policy_dir(task) / "model.zip").is_file():
        pytest.fail(f"no shipped policy for {task} in {shipped_policy_dir(task)}")
    op = load_operator(task, kind="ppo")
    env_id = "vf_envs/CenterReaching-v0" if task == "center_reaching" else "vf_envs/TargetFollowing-v0"
    env = gym.make(env_id, updater="lqt")
    obs, _ = env.reset(seed=0)
    steps = 0
    while True:
        action, _ = op.predict(obs, deterministic=True)
        assert np.isfinite(action).all() and np.all(np.abs(action) <= 1)
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.isfinite(obs).all() and np.isfinite(reward)
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated, info.get("failure")
    assert steps == env.spec.max_episode_steps


def test_load_operator_kinds():
    assert load_operator("target_following", kind="scripted").task == "target_following"
    with pytest.raises(ValueError):
        load_operator("target_following", kind="oracle")


@pytest.mark.parametrize(
    "args",
    [["--task", "juggling", "--timesteps", "10"], ["--task", "target_following", "--timesteps", "0"],
     ["--task", "target_following", "--timesteps", "10", "--n-envs", "0"],
     ["--task", "target_following", "--timesteps", "10", "--updater", "newton"],
     ["--task", "target_following", "--timesteps", "10", "--config", "/no/such.json"],
     ["--timesteps", "10"]],  # fmt: skip
)
def test_vf_train_rejects_bad_arguments_with_one_line(args, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "baselines.ppo", "--out", str(tmp_path / "o"), *args],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode != 0
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "error" in lines[0], proc.stderr
