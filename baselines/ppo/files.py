"""A trained operator's files: what is written, what loading reads (nothing unpickled), the shipped ones."""

from __future__ import annotations

import hashlib
import json
import math
import os
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.ppo.config import _MAX_WIDTH
from baselines.ppo.observation import HumanLoop, HumanObservationConfig, obs_dim
from baselines.ppo.reward import MotorCosts
from vf_envs import VFError
from vf_envs._io import atomic_write
from vf_envs.envs.tasks import TASKS

#: The files of a trained operator that loading reads (nothing in them is unpickled).
POLICY_FILES = ("config.json", "policy.pt", "normalization.npz")
#: Version of that layout, stored in ``config.json`` as ``policy.format``.
POLICY_FORMAT = 2  # 2: the observer's config without reward weights; costs and human_loop


def _save_policy(out: Path, model: Any, venv: Any) -> None:
    """policy.pt (weights only) and normalization.npz (numbers only) of a trained model."""
    import torch

    with atomic_write(out / "policy.pt", "wb") as fh:
        torch.save({k: v.detach().cpu() for k, v in model.policy.state_dict().items()}, fh)
    rms, ret = venv.obs_rms, venv.ret_rms
    with atomic_write(out / "normalization.npz", "wb") as fh:
        np.savez(fh, obs_mean=rms.mean, obs_var=rms.var, obs_count=np.float64(rms.count), ret_mean=ret.mean,
                 ret_var=ret.var, ret_count=np.float64(ret.count), clip_obs=np.float64(venv.clip_obs),
                 clip_reward=np.float64(venv.clip_reward), epsilon=np.float64(venv.epsilon),
                 gamma=np.float64(venv.gamma), norm_obs=np.bool_(venv.norm_obs),
                 norm_reward=np.bool_(venv.norm_reward))  # fmt: skip


def _read_meta(directory: Path) -> dict[str, Any]:
    """config.json of a trained operator, checked (a VFError names what is wrong)."""
    try:
        meta = json.loads((directory / "config.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise VFError(f"{directory / 'config.json'}: not a readable JSON file ({exc})") from exc
    if not isinstance(meta, dict):
        raise VFError(f"{directory / 'config.json'} must hold a JSON object")
    where = f"{directory / 'config.json'}"
    policy = meta.get("policy")
    if not isinstance(policy, dict) or policy.get("format") != POLICY_FORMAT:
        raise VFError(f"{where}: policy.format must be {POLICY_FORMAT} (written by this version's vf-train; "
                      f"retrain an older policy), got {policy!r}")
    task = meta.get("task")
    if not isinstance(task, str) or task not in TASKS:
        raise VFError(f"{where}: task must be a registered task ({', '.join(TASKS)}), got {task!r}")
    ppo = meta.get("ppo")
    arch = ppo.get("net_arch") if isinstance(ppo, dict) else None
    if (not isinstance(arch, list) or not arch or len(arch) > 8
            or not all(isinstance(w, int) and not isinstance(w, bool) and 0 < w <= _MAX_WIDTH for w in arch)):
        raise VFError(f"{where}: ppo.net_arch must be 1-8 layer widths in 1..{_MAX_WIDTH}, got {arch!r}")  # fmt: skip
    log_std = ppo.get("log_std_init", 0.0)
    if isinstance(log_std, bool) or not isinstance(log_std, (int, float)) or not math.isfinite(log_std):
        raise VFError(f"{where}: ppo.log_std_init must be a finite number, got {log_std!r}")
    for key in ("agent_dt", "max_force"):
        v = meta.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise VFError(f"{where}: {key} must be a positive number, got {v!r}")
    built = {}
    for key, cls in (("observation", HumanObservationConfig), ("costs", MotorCosts), ("human_loop", HumanLoop)):
        section = meta.get(key)
        if not isinstance(section, dict):
            raise VFError(f"{where}: {key} must be an object of {cls.__name__} fields, got {section!r}")
        try:
            built[key] = cls(**section)
        except (TypeError, VFError) as exc:
            raise VFError(f"{where}: {key}: {exc}") from exc
    dim = obs_dim(built["observation"])
    sizes = (policy.get("obs_dim"), policy.get("act_dim"))
    if sizes != (dim, 3) or not all(type(n) is int for n in sizes):  # 18.0 is not a size
        raise VFError(f"{where}: policy.obs_dim/act_dim must be {dim}/3 (its observation section), got {policy!r}")
    return meta


def _read_normalization(path: Path, dim: int) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """(mean, std, clip, normalised) of the ``dim`` observation statistics in ``normalization.npz``."""
    try:
        with np.load(path, allow_pickle=False) as data:
            mean, var = np.asarray(data["obs_mean"], dtype=np.float64), np.asarray(data["obs_var"], dtype=np.float64)
            eps, clip, norm = float(data["epsilon"]), float(data["clip_obs"]), bool(data["norm_obs"])
    except (OSError, ValueError, KeyError, EOFError) as exc:  # ValueError: pickled content, a damaged archive
        raise VFError(f"{path}: not a normalization file written by vf-train ({exc})") from exc
    if mean.shape != (dim,) or var.shape != (dim,) or not (np.isfinite(mean).all() and np.isfinite(var).all()):
        raise VFError(f"{path}: obs_mean and obs_var must be finite ({dim},) arrays")
    if (var < 0).any() or not (eps > 0 and clip > 0):
        raise VFError(f"{path}: obs_var must be >= 0, epsilon and clip_obs > 0")
    return mean, np.sqrt(var + eps), clip, norm


def _build_policy(meta: dict[str, Any], weights_path: Path) -> Any:
    """The actor-critic policy of ``meta``, its weights loaded from ``weights_path`` (weights only)."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    observation = gym.spaces.Box(-np.inf, np.inf, (meta["policy"]["obs_dim"],), dtype=np.float32)
    action = gym.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
    ppo = meta["ppo"]
    use_sde = ppo.get("use_sde", False)
    if not isinstance(use_sde, bool):
        raise VFError(f"{weights_path.parent / 'config.json'}: ppo.use_sde must be true or false, got {use_sde!r}")
    policy = ActorCriticPolicy(observation, action, lambda _: 0.0, net_arch=list(ppo["net_arch"]),
                               log_std_init=float(ppo.get("log_std_init", 0.0)), use_sde=use_sde)  # fmt: skip
    try:
        state = torch.load(weights_path, map_location="cpu", weights_only=True)
        policy.load_state_dict(state, strict=True)
    except Exception as exc:  # noqa: BLE001 - a file from outside: whatever torch refuses (UnpicklingError, ...)
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise VFError(f"{weights_path}: not the weights of a {meta['policy']['obs_dim']}-input {ppo['net_arch']} "
                      f"policy written by vf-train ({first})") from exc
    policy.set_training_mode(False)
    return policy


def _require_policy_files(directory: Path) -> None:
    """A VFError naming the :data:`POLICY_FILES` missing from ``directory``."""
    missing = [name for name in POLICY_FILES if not (directory / name).is_file()]
    if missing:
        raise VFError(f"{directory} holds no trained operator ({', '.join(missing)} missing; vf-train writes them)")


def policy_digest(directory: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of what a trained operator acts with: its weights, its statistics and its configuration.

    ``config.json`` counts without its ``calibration`` (measured after training, written by
    ``scripts/eval_operators.py --record``). A sweep stores the digest in each learned run's id, so a
    policy re-trained or re-shipped into the same place runs anew instead of reusing the old runs.
    """
    directory = Path(directory)
    _require_policy_files(directory)
    meta = _read_meta(directory)
    meta.pop("calibration", None)
    digest = hashlib.sha256(json.dumps(meta, sort_keys=True).encode())
    for name in POLICY_FILES[1:]:
        digest.update(b"\0" + name.encode() + b"\0" + (directory / name).read_bytes())
    return digest.hexdigest()


#: The tasks with a policy shipped in ``baselines/policies/<task>/``.
SHIPPED_POLICIES = ("center_reaching", "target_following")


def shipped_policy_dir(task: str) -> Path:
    """Directory of the policy shipped for ``task`` (inside the package); only the names of SHIPPED_POLICIES."""
    if not isinstance(task, str) or task not in SHIPPED_POLICIES:
        raise VFError(f"no policy is shipped for task {task!r}; shipped: {', '.join(SHIPPED_POLICIES)} "
                      "(load your own with load_operator(path=...))")  # fmt: skip
    return Path(str(resources.files("baselines").joinpath("policies", task)))
