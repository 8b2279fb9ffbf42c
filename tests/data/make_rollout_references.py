"""Write ``rollouts.npz``: 5 s of every env id with every updater, and how far each is predictable.

Run it only when a change is *meant* to alter the simulation (and say so in the
change); ``tests/envs/test_rollout_references.py`` holds every later version of
the loop, on any machine, to these numbers.

    python tests/data/make_rollout_references.py

Bit-identity holds on one machine and one BLAS build only. On another, the
rounding of a dot product differs in the last bit, and where the closed loop
amplifies such differences (the LQT's iteration count, a clip that switches,
the approach to a physics failure) the rollouts part after a while. So each
case is also run ``len(PERTURBATIONS)`` more times with the joint positions at
the start moved by ``PERTURBATION`` rad in seeded random directions -- 10⁴
times a last-bit difference, and far below the encoders' resolution -- and the
reference stores, per case:

* the sampled fields of the unperturbed rollout (every ``STRIDE``-th tick);
* ``horizon``: how many samples every perturbed rollout stays within a tenth
  of ``TOLERANCES`` of it (the part a machine's rounding cannot move);
* ``SUMMARY`` statistics of the whole rollout and ``spread``, the largest
  deviation of a perturbed rollout's statistic from the unperturbed one.
"""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import vf_envs  # noqa: F401
from vf_envs._io import atomic_write
from vf_envs.phase import builtin_updaters
from vf_envs.registration import ENV_IDS, LEGACY_ENV_IDS

#: Agent steps per rollout (20 ms each: 5 s).
STEPS = 250
#: Every how many physics ticks a sample is kept.
STRIDE = 25
#: The compared fields and how close two rollouts of the same code must be [m, N, m, m/s]: positions to 1 µm
#: (a tenth of what one step of a joint's 19-bit encoder moves the EE), forces to 1 mN (a fiftieth of the F/T
#: sensor's noise), the phase to 1 µm and its rate to 1 mm/s (1 µm per 1 ms tick).
TOLERANCES = {"x_true": 1e-6, "x": 1e-6, "mu_hat": 1e-6, "force": 1e-3, "hand_force": 1e-3, "s": 1e-6, "sdot": 1e-3}
FIELDS = tuple(TOLERANCES)
#: [rad] How far each perturbed rollout moves the joints at the start.
PERTURBATION = 1e-12
#: Seeds of the perturbation directions.
PERTURBATIONS = (1, 2, 3, 4, 5, 6)
#: Statistics of a whole rollout, with the floor of their tolerance: its length [s], the mean hand force [N], the
#: mean distance of the EE from the fixture's command μ̂ [m] and the phase at the end [m].
SUMMARY = {"duration": STRIDE * 1e-3, "mean_hand_force": 1e-3, "mean_lag": 1e-6, "final_s": 1e-6}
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
    """(env id, updater) pairs: every registered env, ``-v0`` included, and every updater of the package, GC included.

    Updaters registered by other test modules (defined in ``tests``) have no reference.
    """
    return [(env_id, upd) for env_id in ENV_IDS + LEGACY_ENV_IDS for upd in builtin_updaters()]


def rollout(env_id: str, updater: str, seed: int = 0, perturbation: int | None = None,
            **env_kwargs) -> dict[str, np.ndarray]:  # fmt: skip
    """The sampled recording of one rollout (``FIELDS``, every ``STRIDE``-th tick).

    ``perturbation``: the seed of a random direction in which the joints start ``PERTURBATION`` rad away;
    ``env_kwargs``: further arguments of the env (the references use its defaults).
    """
    env = gym.make(env_id, updater=updater, record=True, **env_kwargs)
    env.reset(seed=seed)
    if perturbation is not None:
        sim = env.unwrapped.sim
        direction = np.random.default_rng(perturbation).normal(size=7)
        sim.data.qpos[:7] += PERTURBATION * direction / np.linalg.norm(direction)
        sim.forward()
    for action in actions(seed):
        _, _, terminated, _, info = env.step(action)
        if terminated:  # a failure is behaviour too: the record ends there
            break
    rec = env.unwrapped.recording()
    env.close()
    return {k: np.asarray(rec[k][::STRIDE], dtype=np.float64) for k in FIELDS}


def summary(run: dict[str, np.ndarray]) -> dict[str, float]:
    """``SUMMARY``'s statistics of a sampled rollout (NaN where the updater has no phase)."""
    n = run["x_true"].shape[0]
    return {
        "duration": n * STRIDE * 1e-3,
        "mean_hand_force": float(np.linalg.norm(run["hand_force"], axis=1).mean()),
        "mean_lag": float(np.linalg.norm(run["x_true"] - run["mu_hat"], axis=1).mean()),
        "final_s": float(run["s"][-1]),
    }


def deviation(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> np.ndarray:
    """Per sample of the shorter rollout, the largest |a - b| of any field in units of its tolerance (NaN = NaN)."""
    n = min(a["x_true"].shape[0], b["x_true"].shape[0])
    worst = np.zeros(n)
    for field, tol in TOLERANCES.items():
        diff = np.abs(a[field][:n] - b[field][:n]).reshape(n, -1)
        diff[np.isnan(a[field][:n]).reshape(n, -1) & np.isnan(b[field][:n]).reshape(n, -1)] = 0.0
        worst = np.maximum(worst, np.where(np.isnan(diff), np.inf, diff).max(axis=1) / tol)
    return worst


def predictable(run: dict[str, np.ndarray], others: list[dict[str, np.ndarray]]) -> int:
    """Samples of ``run`` before any of ``others`` leaves a tenth of the tolerances (or ends)."""
    horizon = run["x_true"].shape[0]
    for other in others:
        beyond = np.nonzero(deviation(run, other) > 0.1)[0]
        horizon = min(horizon, other["x_true"].shape[0], int(beyond[0]) if beyond.size else horizon)
    return horizon


def key(env_id: str, updater: str, field: str) -> str:
    return f"{env_id.split('/')[1]}:{updater}:{field}"


def main() -> int:
    arrays = {}
    for env_id, updater in cases():
        run = rollout(env_id, updater)
        perturbed = [rollout(env_id, updater, perturbation=p) for p in PERTURBATIONS]
        stats = summary(run)
        spread = {k: max(abs(summary(o)[k] - v) for o in perturbed) for k, v in stats.items()}
        for field, values in run.items():
            arrays[key(env_id, updater, field)] = values
        arrays[key(env_id, updater, "horizon")] = np.int64(predictable(run, perturbed))
        arrays[key(env_id, updater, "summary")] = np.array([stats[k] for k in SUMMARY])
        arrays[key(env_id, updater, "spread")] = np.array([spread[k] for k in SUMMARY])
        n = run["x_true"].shape[0]
        print(f"{env_id} {updater}: {n} samples, predictable for {arrays[key(env_id, updater, 'horizon')]}, "
              f"spread {', '.join(f'{k} {v:.2g}' for k, v in spread.items())}", flush=True)  # fmt: skip
    with atomic_write(PATH, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    print(f"wrote {PATH} ({PATH.stat().st_size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
