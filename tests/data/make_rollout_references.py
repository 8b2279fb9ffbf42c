"""Write ``rollouts.npz``: 5 s of every env id with every updater, for the rollout-reference test.

Run it only when a change is *meant* to alter the simulation (and say so in the
change); the test ``tests/envs/test_rollout_references.py`` holds every later
version of the loop to these numbers (bit-identical where the arithmetic is
unchanged, else within 1e-9 relative).

    python tests/data/make_rollout_references.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import vf_envs  # noqa: F401
from vf_envs._io import atomic_write
from vf_envs.phase import builtin_updaters
from vf_envs.registration import ENV_IDS

#: Agent steps per rollout (20 ms each: 5 s).
STEPS = 250
#: Every how many physics ticks a sample is kept.
STRIDE = 25
FIELDS = ("x_true", "x", "force", "hand_force", "s", "sdot", "mu_hat")
PATH = Path(__file__).with_name("rollouts.npz")


def actions(seed: int, steps: int = STEPS) -> np.ndarray:
    """A smooth, seeded action sequence in [-1, 1]³ (low-passed noise): the hand wanders around the start."""
    rng = np.random.default_rng(seed)
    raw = rng.normal(0.0, 1.0, (steps, 3))
    out = np.empty_like(raw)
    state = np.zeros(3)
    for k in range(steps):
        state = 0.9 * state + 0.1 * raw[k]
        out[k] = state
    return np.clip(out, -1.0, 1.0)


def cases() -> list[tuple[str, str]]:
    """(env id, updater) pairs: every registered env and every updater of the package, GC included.

    Updaters registered by other test modules (defined in ``tests``) have no reference.
    """
    return [(env_id, upd) for env_id in ENV_IDS for upd in builtin_updaters()]


def rollout(env_id: str, updater: str, seed: int = 0) -> dict[str, np.ndarray]:
    """The sampled recording of one rollout (``FIELDS``, every ``STRIDE``-th tick)."""
    env = gym.make(env_id, updater=updater, record=True)
    env.reset(seed=seed)
    for action in actions(seed):
        _, _, terminated, _, info = env.step(action)
        if terminated:  # a failure is behaviour too: the record ends there
            break
    rec = env.unwrapped.recording()
    env.close()
    return {k: np.asarray(rec[k][::STRIDE], dtype=np.float64) for k in FIELDS}


def key(env_id: str, updater: str, field: str) -> str:
    return f"{env_id.split('/')[1]}:{updater}:{field}"


def main() -> int:
    arrays = {}
    for env_id, updater in cases():
        for field, values in rollout(env_id, updater).items():
            arrays[key(env_id, updater, field)] = values
        print(f"{env_id} {updater}: done", flush=True)
    with atomic_write(PATH, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    print(f"wrote {PATH} ({PATH.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
