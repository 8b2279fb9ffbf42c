"""Soak: a million agent steps with every fixture; nothing non-finite, no memory growth (slow marker).

Four environments (Gauss-Newton, LQT, virtual mechanism and the null fixture, alternating between the two tasks)
take turns, one episode each, until ``SOAK_STEPS`` agent steps are done in total. The operator is
:class:`baselines.random_hand.RandomHandOperator`: a smooth random hand with bang-bang bursts (a corner of the box
held for 10-100 steps), so that some episodes run to their time limit and others end in a physics failure
(Gauss-Newton under the default relative form diverges within a second of such a hand; docs/design.md §7.2).
Every observation, reward and numeric ``info`` value must be finite; the resident set size after the whole soak
may exceed the one after the warm-up by less than 5 %.

Run it alone with ``python -m pytest -m slow tests/test_soak.py -s`` (the figures are printed); ``VF_SOAK_STEPS``
changes the length.
"""

import os
import sys

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401
from baselines.random_hand import RandomHandOperator

SOAK_STEPS = int(os.environ.get("VF_SOAK_STEPS", "1000000"))
WARMUP = 0.05  # the first 5 % of the steps fill caches and allocators; RSS is compared from there
FIXTURES = (("gn", "vf_envs/TargetFollowing-v1"), ("lqt", "vf_envs/CenterReaching-v1"),
            ("vm", "vf_envs/TargetFollowing-v1"), ("gc", "vf_envs/CenterReaching-v1"))  # fmt: skip


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _finite_info(info: dict) -> bool:
    for value in info.values():
        if isinstance(value, (float, int, np.floating, np.ndarray)) and not np.isfinite(value).all():
            return False
    return True


def soak(n_steps: int, seed: int = 0) -> dict:
    """Run the soak; the figures (steps, episodes, failures, RSS after warm-up and at the end)."""
    rng = np.random.default_rng(seed)
    envs = [gym.make(env_id, updater=name) for name, env_id in FIXTURES]
    steps = episodes = failures = bang_steps = 0
    rss_warm = None
    try:
        while steps < n_steps:
            env = envs[episodes % len(envs)]
            obs, info = env.reset(seed=int(rng.integers(2**31)))
            assert np.isfinite(obs).all()
            hand = RandomHandOperator(env.action_space, int(rng.integers(2**31)), burst_rate=0.003)
            while steps < n_steps:
                obs, reward, terminated, truncated, info = env.step(hand.predict(obs)[0])
                steps += 1
                bang_steps += hand.bursting
                assert np.isfinite(obs).all() and np.isfinite(reward) and _finite_info(info), (steps, info)
                if rss_warm is None and steps >= WARMUP * n_steps:
                    rss_warm = _rss_bytes()
                if terminated or truncated:
                    failures += info.get("failure") is not None
                    break
            episodes += 1
    finally:
        for env in envs:
            env.close()
    rss_end = _rss_bytes()
    return dict(steps=steps, episodes=episodes, failures=failures, bang_steps=bang_steps,
                rss_warm_mb=rss_warm / 2**20, rss_end_mb=rss_end / 2**20, growth=rss_end / rss_warm - 1.0)  # fmt: skip


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the resident set size from /proc")
def test_million_step_soak():
    figures = soak(SOAK_STEPS)
    print("\nsoak:", ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in figures.items()))
    assert figures["steps"] == SOAK_STEPS
    assert figures["growth"] < 0.05, figures
