"""The registered environments: API conformance, determinism, pickling, vector envs, rendering."""

import os
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest

import vf_envs
from vf_envs.envs import RECORD_FIELDS, VirtualFixtureEnv
from vf_envs.errors import VFError

IDS = vf_envs.ENV_IDS
UPDATERS = ("gn", "lqt", "vm", "gc")
CASES = [(i, u) for i in IDS for u in UPDATERS]


def _rollout(env, n, seed, action_seed=1):
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
        out.append(np.r_[obs, reward])
        if term or trunc:
            obs, _ = env.reset()
    return out


def test_ids_are_registered_with_step_limits():
    for env_id, steps in zip(IDS, (3000, 2500)):
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == steps
        assert spec.entry_point == "vf_envs.envs.vf_env:VirtualFixtureEnv"


@pytest.mark.parametrize("env_id,updater", CASES)
def test_gymnasium_check_env(env_id, updater):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, updater=updater)
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=UserWarning)
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id,updater", CASES)
def test_sb3_check_env(env_id, updater):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, updater=updater)
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=UserWarning)
        sb3_checker.check_env(env, warn=True, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_gives_bit_identical_rollouts(env_id):
    runs = []
    for _ in range(2):
        env = gym.make(env_id, updater="lqt", sensor_noise={"force": 0.2})
        runs.append(np.array(_rollout(env, 200, seed=7)[1:]))
        env.close()
    assert np.array_equal(runs[0], runs[1])
    env = gym.make(env_id, updater="lqt", sensor_noise={"force": 0.2})
    other = np.array(_rollout(env, 200, seed=8)[1:])
    assert not np.array_equal(runs[0], other)  # the seed does reach the noise


@pytest.mark.parametrize("updater", UPDATERS)
def test_pickle_round_trip_continues_identically(updater):
    env = gym.make("vf_envs/TargetFollowing-v1", updater=updater, sensor_noise={"force": 0.1}, record=True)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        env.step(rng.uniform(-1, 1, 3))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        a = rng.uniform(-1, 1, 3)
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = clone.step(a)
        assert np.array_equal(o1, o2) and r1 == r2
    rec1, rec2 = env.unwrapped.recording(), clone.unwrapped.recording()
    assert all(np.array_equal(rec1[k], rec2[k], equal_nan=True) for k in RECORD_FIELDS)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("observe_phase", [False, True])
def test_observations_in_space_float32_and_not_aliased(env_id, observe_phase):
    env = gym.make(env_id, updater="gn", observe_phase=observe_phase)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape == ((15,) if observe_phase else (12,))
    held = obs.copy()
    env.action_space.seed(0)
    for _ in range(30):
        obs2, _, terminated, _, _ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs2)
        if terminated:  # random bang-bang pushes can make GN's phase jump and the robot fail (info["failure"])
            env.reset(seed=1)
    assert np.array_equal(obs, held)  # the earlier observation was not overwritten
    u = env.unwrapped
    for arr in (u.sim.data.qpos, u.sim.data.site_xpos, u.sim.data.sensordata):
        assert not np.shares_memory(obs2, arr)


def test_info_keys():
    env = gym.make("vf_envs/TargetFollowing-v1", updater="lqt")
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(3))
    for key in ("tracking_error", "force", "phase", "reward_tracking", "reward_effort", "reward_force_rate",
                "diagnostics", "is_success"):  # fmt: skip
        assert key in info
    assert info["force"].shape == (3,)
    assert reward == pytest.approx(info["reward_tracking"] + info["reward_effort"] + info["reward_force_rate"])
    assert set(info["diagnostics"]) == {"iterations", "residual", "converged"}
    assert "diagnostics" not in env.reset(seed=1)[1]  # nothing left over from the last episode
    gc = gym.make("vf_envs/TargetFollowing-v1", updater="gc")
    gc.reset(seed=0)
    assert "phase" not in gc.step(np.zeros(3))[4]


def test_recording_has_every_physics_tick():
    env = gym.make("vf_envs/CenterReaching-v1", updater="gn", record=True)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.array([0.5, 0.0, 0.0]))
    rec = env.unwrapped.recording()
    assert set(rec) == set(RECORD_FIELDS)
    assert rec["time"].shape == (100,) and rec["x"].shape == (100, 3)
    assert np.allclose(np.diff(rec["time"]), 0.001)
    assert np.isfinite(rec["s"]).all() and np.isfinite(rec["mu_hat"]).all()
    env.reset(seed=0)
    assert env.unwrapped.recording()["x"].shape == (0, 3)


@pytest.mark.parametrize("vector", ["sync", "async"])
def test_vector_env_rollouts(vector):
    # "module:id" makes a spawned worker import vf_envs (which registers the ids) first.
    fns = [lambda: gym.make("vf_envs:vf_envs/TargetFollowing-v1", updater="gn") for _ in range(2)]
    if vector == "sync":
        envs = gym.vector.SyncVectorEnv(fns)
    else:
        envs = gym.vector.AsyncVectorEnv(fns, context="spawn")
    try:
        obs, _ = envs.reset(seed=0)
        assert obs.shape == (2, 12)
        for _ in range(10):
            obs, rew, term, trunc, info = envs.step(envs.action_space.sample())
        assert np.isfinite(obs).all() and rew.shape == (2,)
    finally:
        envs.close()


@pytest.mark.parametrize("mode", ["rgb_array", "depth_array"])
def test_render_arrays(mode, gl):
    env = gym.make("vf_envs/TargetFollowing-v1", updater="lqt", render_mode=mode, width=160, height=120)
    env.reset(seed=0)
    env.step(np.zeros(3))
    img = env.render()
    env.close()
    if mode == "rgb_array":
        assert img.shape == (120, 160, 3) and img.dtype == np.uint8
        assert img.std() > 10  # not blank
        blue = (img[..., 2].astype(int) - img[..., 0] > 80) & (img[..., 2] > 120)
        assert blue.sum() > 50  # the curve (drawn at render time) is in the picture
    else:
        assert img.shape == (120, 160) and np.isfinite(img).all() and img.std() > 0


def test_record_video_writes_a_readable_mp4(tmp_path, gl):
    """Gymnasium's RecordVideo (moviepy, the [video] extra) on a registered env; the file is readable by others."""
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = gym.make("vf_envs/TargetFollowing-v1", updater="gc", render_mode="rgb_array", width=160, height=120)
    env = RecordVideo(env, str(tmp_path / "video"), episode_trigger=lambda _: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(25):
        env.step(np.zeros(3, dtype=np.float32))
    env.close()
    files = list((tmp_path / "video").glob("*.mp4"))
    assert len(files) == 1 and files[0].stat().st_size > 1000
    assert files[0].stat().st_mode & 0o044 == 0o044  # group and others may read it


def test_record_video_script_writes_with_the_usual_permissions(tmp_path, gl):
    pytest.importorskip("imageio_ffmpeg")
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "v.mp4"
    script = Path(__file__).resolve().parents[2] / "scripts" / "record_video.py"
    proc = subprocess.run([sys.executable, str(script), "--seconds", "0.5", "--width", "160", "--height", "120",
                           "--out", str(out)], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask


@pytest.mark.parametrize("env_id,updater", CASES)
def test_thousand_random_steps_without_nan(env_id, updater):
    env = gym.make(env_id, updater=updater)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(1000):
        obs, reward, term, trunc, info = env.step(rng.uniform(-1, 1, 3))
        assert np.isfinite(obs).all() and np.isfinite(reward)
        if term or trunc:
            assert "failure" in info or trunc
            obs, _ = env.reset()
    env.close()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"updater": "newton"}, "unknown updater"),
        ({"curve": "spiral"}, "unknown curve"),
        ({"curve": 3.0}, "curve must be"),
        ({"render_mode": "ascii"}, "render_mode"),
        ({"action_mode": "velocity"}, "action_mode"),
        ({"agent_dt": 0.0205}, "integer multiple"),
        ({"physics_dt": 0.001, "control_dt": 0.0015}, "integer multiple"),
        ({"updater": "gn", "updater_dt": 0.0025}, "integer multiple"),
        ({"max_force": -5.0}, "max_force"),
        ({"sensor_noise": -0.1}, "sensor_noise must be True"),
        ({"operator_profile": {"stiffness": -100.0}}, "stiffness"),
        ({"operator_profile": 42}, "operator_profile"),
        ({"updater": "lqt", "updater_kwargs": {"horizon": 1}}, "horizon"),
        ({"updater": "gc", "updater_kwargs": {"dt": 0.01}}, "gc"),
        ({"gains": "stiff"}, "gains"),
        ({"camera": "ceiling"}, "unknown camera"),
        ({"width": 0}, "width"),
        ({"height": 100000}, "width x height"),
        ({"task": "juggling"}, "unknown task"),
    ],
)
def test_bad_constructor_arguments(kwargs, match):
    with pytest.raises(VFError, match=match):
        VirtualFixtureEnv(**kwargs)


def test_bad_actions():
    env = gym.make("vf_envs/TargetFollowing-v1", updater="gn")
    env.reset(seed=0)
    for bad in ([np.nan, 0, 0], np.zeros(2), np.zeros((3, 1)), "left"):
        with pytest.raises(VFError):
            env.step(bad)
    obs, *_ = env.step(np.array([5.0, -5.0, 0.0]))  # out of the Box: clipped, not an error
    assert np.isfinite(obs).all()
