"""A trained operator's files: what is written, what loading reads (nothing unpickled), the shipped ones."""

from __future__ import annotations

import hashlib
import json
import math
import os
import zipfile
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.ppo.config import _MAX_WIDTH
from baselines.ppo.observation import HumanLoop, HumanObservationConfig, obs_dim
from baselines.ppo.reward import MotorCosts
from vf_envs import VFError
from vf_envs._io import NPZ_ERRORS, atomic_write, check_regular_file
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


#: [bytes] the largest policy files read: config.json, normalization.npz (and what its arrays declare), policy.pt.
MAX_CONFIG_BYTES, MAX_NORMALIZATION_BYTES, MAX_WEIGHTS_BYTES = 1 << 20, 1 << 20, 64 << 20
#: The policy's log std: exp(-20) ~ 2e-9 underflows nothing, exp(20) ~ 5e8 is far beyond an action in [-1, 1]; out
#: of it a Normal's scale rounds to 0 or overflows and torch refuses the distribution at the first predict.
LOG_STD_RANGE = (-20.0, 20.0)
#: The most parameters a policy may have, counted from config.json before it is built (actor and critic; the
#: shipped [64, 64] ones have 11 000; 4096 x 8 would have 235 million, 1.5 GB and 104 s to build).
MAX_POLICY_PARAMETERS = 5_000_000


def _policy_parameters(obs: int, arch: list[int], act: int = 3) -> int:
    """Weights and biases of SB3's actor-critic MLP: two nets of ``arch`` (policy, value), the action and value heads."""
    total, width = 0, obs
    for w in arch:
        total += width * w + w
        width = w
    return 2 * total + (width * act + act) + (width + 1) + act  # + log_std


def _read_meta(directory: Path) -> dict[str, Any]:
    """config.json of a trained operator, checked (a VFError names what is wrong)."""
    path = directory / "config.json"
    check_regular_file(path, MAX_CONFIG_BYTES)
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise VFError(f"{path}: not a readable JSON file ({type(exc).__name__})") from None
    except (ValueError, RecursionError) as exc:  # an integer of thousands of digits, nesting without end
        raise VFError(f"{path}: not a readable JSON file ({type(exc).__name__}: {str(exc)[:80]})") from None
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
    for key, (low, high) in (("agent_dt", (1e-4, 1.0)), ("max_force", (0.1, 1000.0))):  # the env's ranges
        v = meta.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and low <= v <= high):
            raise VFError(f"{where}: {key} must be a number in [{low:g}, {high:g}], got {str(v)[:40]}")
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
    n = _policy_parameters(dim, arch)
    if n > MAX_POLICY_PARAMETERS:
        raise VFError(f"{where}: ppo.net_arch {arch} makes {n} parameters, more than the {MAX_POLICY_PARAMETERS} a "
                      "policy file of this package may have (refused before it is built)")  # fmt: skip
    return meta


def _read_normalization(path: Path, dim: int) -> tuple[np.ndarray, np.ndarray, float, bool]:
    """(mean, std, clip, normalised) of the ``dim`` observation statistics in ``normalization.npz``."""
    check_regular_file(path, MAX_NORMALIZATION_BYTES)
    try:
        with zipfile.ZipFile(path) as archive:  # what the arrays declare, before any is inflated
            declared = sum(info.file_size for info in archive.infolist())
        if declared > MAX_NORMALIZATION_BYTES:
            raise ValueError(f"its arrays declare {declared} bytes")
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in ("obs_mean", "obs_var", "epsilon", "clip_obs", "norm_obs")}
    except NPZ_ERRORS as exc:  # pickled content, damaged
        raise VFError(f"{path}: not a normalization file written by vf-train ({type(exc).__name__}: "
                      f"{str(exc)[:80]})") from None  # fmt: skip
    kinds = {"obs_mean": "f", "obs_var": "f", "epsilon": "f", "clip_obs": "f", "norm_obs": "b"}
    for key, kind in kinds.items():
        a = arrays[key]
        if a.dtype.kind != kind or (key not in ("obs_mean", "obs_var") and a.shape != ()):
            what = "real" if kind == "f" else "boolean"
            raise VFError(f"{path}: {key} must be a {what} {'array' if key.startswith('obs') else 'scalar'}, got "
                          f"dtype {a.dtype} shape {a.shape}")  # fmt: skip
    mean, var = arrays["obs_mean"].astype(np.float64), arrays["obs_var"].astype(np.float64)
    eps, clip, norm = float(arrays["epsilon"]), float(arrays["clip_obs"]), bool(arrays["norm_obs"])
    if mean.shape != (dim,) or var.shape != (dim,) or not (np.isfinite(mean).all() and np.isfinite(var).all()):
        raise VFError(f"{path}: obs_mean and obs_var must be finite ({dim},) arrays")
    if (var < 0).any() or not (0 < eps <= 1.0 and 0 < clip <= 1e6) or var.max() > 1e12:
        raise VFError(f"{path}: obs_var must lie in [0, 1e12], epsilon in (0, 1] and clip_obs in (0, 1e6]")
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
    check_regular_file(weights_path, MAX_WEIGHTS_BYTES)
    try:
        state = torch.load(weights_path, map_location="cpu", weights_only=True)
        if not isinstance(state, dict):
            raise TypeError(f"it holds a {type(state).__name__}, not a state dict")
        for name, tensor in state.items():
            if not isinstance(tensor, torch.Tensor) or tensor.dtype not in (torch.float32, torch.float64):
                raise TypeError(f"{str(name)[:60]} is {getattr(tensor, 'dtype', type(tensor).__name__)}, not floating "
                                "point")  # fmt: skip
            if not bool(torch.isfinite(tensor).all()):
                raise ValueError(f"{str(name)[:60]} holds a NaN or an infinity")
            if name == "log_std" and not bool(((tensor >= LOG_STD_RANGE[0]) & (tensor <= LOG_STD_RANGE[1])).all()):
                raise ValueError(f"log_std must lie in [{LOG_STD_RANGE[0]:g}, {LOG_STD_RANGE[1]:g}] (a std from "
                                 f"{math.exp(LOG_STD_RANGE[0]):.1e} to {math.exp(LOG_STD_RANGE[1]):.1e} of an action "
                                 "in [-1, 1])")  # fmt: skip
        policy.load_state_dict(state, strict=True)
    except Exception as exc:  # noqa: BLE001 - a file from outside: whatever torch refuses (UnpicklingError, ...)
        first = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
        raise VFError(f"{weights_path}: not the weights of a {meta['policy']['obs_dim']}-input {ppo['net_arch']} "
                      f"policy written by vf-train ({first})") from None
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
