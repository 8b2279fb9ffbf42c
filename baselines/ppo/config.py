"""PPO's options and the training's defaults (stable-baselines3's names; ``vf-train --config``)."""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

from vf_envs import VFError
from vf_envs._validation import nonnegative_float, positive_float

#: PPO hyper-parameters (stable-baselines3 names), overridable by ``--config FILE`` (JSON).
PPO_DEFAULTS: dict[str, Any] = {
    "learning_rate": 3e-4,
    "n_steps": 256,  # per env: 2048 steps per rollout with the default 8 envs, as many as one env of 2048 gave
    "batch_size": 512,
    "n_epochs": 5,
    "gamma": 0.98,  # 50 steps (1 s) of horizon at 50 Hz
    "gae_lambda": 0.95,
    "clip_range": 0.2,
    "ent_coef": 0.0,
    "vf_coef": 0.5,
    "max_grad_norm": 0.5,
    "net_arch": [64, 64],
    "log_std_init": -1.0,
    "use_sde": False,  # generalised state-dependent exploration (Raffin et al., CoRL 2021): smooth exploration noise
    "sde_sample_freq": -1,  # with use_sde: steps between new noise matrices (-1: once per rollout)
    "episode_seconds": 20.0,  # training episodes (the tasks' own are 50-60 s)
    "eval_freq": 100000,  # env steps between evaluations (summed over envs)
    "eval_episodes": 2,
}

#: Envs of a training by default, and how they may run (stable-baselines3's DummyVecEnv or SubprocVecEnv).
#: In one process 4 envs gave 1272 env steps/s against 1018 in 4 subprocesses, and 8 envs 1620
#: (scripts/bench_training.py with n_steps 1024, BENCHMARKS.md): a step's inter-process round trip costs
#: about as much as the step, and one batched forward pass serves all 8.
DEFAULT_ENVS = 8
#: The updaters a policy trains with by default: the four it is compared on.
DEFAULT_UPDATERS = "lqt,gn,vm,gc"
VEC_ENVS = ("dummy", "subproc")

#: The widest hidden layer a policy may have (``net_arch``).
_MAX_WIDTH = 4096

#: Type and range of each PPO option: (type, minimum, maximum, minimum included).
_PPO_SCHEMA: dict[str, tuple[type, float, float, bool]] = {
    "learning_rate": (float, 0.0, 1.0, False),
    "n_steps": (int, 2, 1_000_000, True),
    "batch_size": (int, 2, 1_000_000, True),
    "n_epochs": (int, 1, 1000, True),
    "gamma": (float, 0.0, 1.0, False),
    "gae_lambda": (float, 0.0, 1.0, True),
    "clip_range": (float, 0.0, 1.0, False),
    "ent_coef": (float, 0.0, 1.0, True),
    "vf_coef": (float, 0.0, 10.0, True),
    "max_grad_norm": (float, 0.0, 1000.0, False),
    "log_std_init": (float, -20.0, 5.0, True),
    "use_sde": (bool, 0, 1, True),
    "sde_sample_freq": (int, -1, 1_000_000, True),
    "episode_seconds": (float, 0.2, 3600.0, True),
    "eval_freq": (int, 1000, 10**9, True),
    "eval_episodes": (int, 1, 1000, True),
}


def ppo_config(config: Any = None) -> dict[str, Any]:
    """PPO_DEFAULTS with ``config`` on top, every value checked (:data:`_PPO_SCHEMA`).

    An unknown key, a wrong type or a value out of range raises a VFError
    naming it and what is allowed. ``eval_freq`` is at least 1000 env steps (an evaluation runs whole episodes);
    ``batch_size`` <= ``n_steps`` x envs is checked by :func:`train`, which knows the envs.
    """
    if config is None:
        config = {}
    if not isinstance(config, dict):
        raise VFError(f"the PPO configuration must be a JSON object, got {type(config).__name__}")
    unknown = sorted(set(config) - set(PPO_DEFAULTS))
    if unknown:
        raise VFError(f"unknown PPO option(s) {', '.join(unknown)}; valid: {', '.join(PPO_DEFAULTS)}")
    cfg = {**PPO_DEFAULTS, **config}
    for name, (kind, low, high, closed) in _PPO_SCHEMA.items():
        value = cfg[name]
        if kind is bool:
            if not isinstance(value, bool):
                raise VFError(f"PPO option {name} must be true or false, got {value!r}")
            continue
        ok_type = (isinstance(value, int) if kind is int else isinstance(value, (int, float))) and not isinstance(value, bool)
        if not ok_type or (kind is float and not math.isfinite(value)):
            raise VFError(f"PPO option {name} must be {'an integer' if kind is int else 'a number'}, got {value!r}")
        if not ((low <= value if closed else low < value) and value <= high):
            raise VFError(f"PPO option {name} must lie in {'[' if closed else '('}{low:g}, {high:g}], got {value!r}")
    arch = cfg["net_arch"]
    if (not isinstance(arch, list) or not arch or len(arch) > 8
            or not all(isinstance(w, int) and not isinstance(w, bool) and 0 < w <= _MAX_WIDTH for w in arch)):
        raise VFError(f"PPO option net_arch must be 1-8 layer widths in 1..{_MAX_WIDTH}, got {arch!r}")  # fmt: skip
    return cfg


def _check_fields(obj: Any, positive: tuple[str, ...] = (), skip: tuple[str, ...] = ()) -> None:
    """Every field but ``skip`` a finite number >= 0 (those in ``positive`` > 0); a VFError names the first that is not."""
    for f in (f for f in fields(obj) if f.name not in skip):
        (positive_float if f.name in positive else nonnegative_float)(f.name, getattr(obj, f.name))
