"""The learned operator: a trained policy acting on the env's observations as a person would."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from baselines._common import (
    observation_batch,
)
from baselines.ppo.files import _build_policy, _read_meta, _read_normalization, _require_policy_files
from baselines.ppo.observation import HumanObservationConfig, HumanObserver, observation_for
from vf_envs import VFError


class PPOOperator:
    """A trained policy as an operator acting on raw env observations (SB3 ``predict``).

    Holds the :class:`HumanObserver` (delay, noise, sub-goal cycle) and the
    saved observation statistics, so nothing else is needed. ``directory``
    holds :data:`POLICY_FILES`; they are validated, and nothing is unpickled.
    ``profile`` (an :class:`~baselines.profiles.OperatorProfile`): the
    operator perceives as that user does (:func:`observation_for`: their
    delay, perception noise and reach cycle), as in training; the arm is the
    env's (``operator_profile=profile.arm``). Without it: the observation
    configuration saved with the policy.
    """

    def __init__(self, directory: str | os.PathLike[str], seed: int | None = 0, profile: Any = None) -> None:
        if not isinstance(directory, (str, os.PathLike)):
            raise VFError(f"the policy's directory must be a path, got {directory!r}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise VFError(f"seed must be an integer >= 0 or None, got {seed!r}")
        directory = Path(directory)
        if not directory.is_dir():
            raise VFError(f"{directory} is not a directory of a trained operator")
        _require_policy_files(directory)
        meta = _read_meta(directory)
        self.task = meta["task"]
        self.meta = meta
        self.policy = _build_policy(meta, directory / "policy.pt")
        self._mean, self._std, self._clip, normalised = _read_normalization(directory / "normalization.npz",
                                                                            meta["policy"]["obs_dim"])
        if not normalised:
            self._mean, self._std = np.zeros_like(self._mean), np.ones_like(self._std)
        self.profile = profile
        self._observation = observation_for(profile, HumanObservationConfig(**meta["observation"]))
        self._seed = seed
        self.reset()

    def reset(self) -> None:
        """Forget the current episode(s); the noise streams restart from the seed."""
        self._seed_sequence = np.random.SeedSequence(self._seed)
        self._observers: list[HumanObserver | None] = []

    def _observer(self) -> HumanObserver:
        # One child seed per episode (and per env of a batch), drawn in order of first use.
        return HumanObserver(self.task, self._observation, self.meta["agent_dt"], self.meta["max_force"],
                             self._seed_sequence.spawn(1)[0])  # fmt: skip

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:  # fmt: skip
        """Action(s) for one env observation (12+,) or a batch (n, 12+)."""
        batch, single = observation_batch(observation, episode_start, self._observers, self._observer)
        rows = [observer(row) for observer, row in zip(self._observers, batch)]
        normed = np.clip((np.array(rows) - self._mean) / self._std, -self._clip, self._clip).astype(np.float32)
        actions, _ = self.policy.predict(normed, deterministic=deterministic)
        actions = np.clip(actions, -1.0, 1.0).astype(np.float32)
        for observer, action in zip(self._observers, actions):
            observer.acted(action)
        return (actions[0] if single else actions), state
