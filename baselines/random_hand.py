"""A random operator: a smooth random hand with optional bang-bang bursts, for stress tests.

It ignores the task. Its action (one per agent step, in the env's action box)
is a discrete Ornstein-Uhlenbeck process a_{k+1} = clip(ρ a_k + σ ξ_k) (ξ_k
standard normal per axis); with ``burst_rate`` > 0 it also, at that rate per
step, holds a random corner of the box for 10-100 steps. Nothing in it is
human-like: it is the input under which the fixtures' stability and the
simulation's robustness are measured (docs/design.md §7.2, ``tests/test_soak.py``).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from vf_envs import VFError
from vf_envs._validation import finite_float, integer

__all__ = ["RandomHandOperator"]


class RandomHandOperator:
    """Seeded random actions for an env's action box (``predict(obs) -> (action, None)``, as SB3).

    Args:
        action_space: the env's ``action_space`` (a bounded Box).
        seed: seed of the generator (an int >= 0).
        persistence: ρ in [0, 1) (0.95 at 50 Hz: a correlation time of 0.4 s).
        step: σ, the innovation per step as a fraction of the box's half-width.
        burst_rate: probability per step of starting a bang-bang burst, in [0, 1].
    """

    def __init__(self, action_space: gym.spaces.Box, seed: int = 0, *, persistence: float = 0.95, step: float = 0.15,
                 burst_rate: float = 0.0) -> None:  # fmt: skip
        if not isinstance(action_space, gym.spaces.Box) or not action_space.is_bounded():
            raise VFError(f"action_space must be a bounded Box, got {action_space!r}")
        self.low, self.high = action_space.low.astype(np.float64), action_space.high.astype(np.float64)
        self.dtype = action_space.dtype
        self.persistence = finite_float("persistence", persistence)
        self.step = finite_float("step", step)
        self.burst_rate = finite_float("burst_rate", burst_rate)
        if not 0.0 <= self.persistence < 1.0 or self.step < 0.0 or not 0.0 <= self.burst_rate <= 1.0:
            raise VFError(f"persistence must be in [0, 1), step >= 0 and burst_rate in [0, 1]; got {persistence}, "
                          f"{step}, {burst_rate}")  # fmt: skip
        self.rng = np.random.default_rng(integer("seed", seed, minimum=0))
        self._centre, self._half = (self.high + self.low) / 2.0, (self.high - self.low) / 2.0
        self.reset()

    def reset(self) -> None:
        """Back to the box's centre, no burst."""
        self._state = np.zeros_like(self._centre)
        self._burst, self._corner = 0, self._centre
        self.bursting = False

    def predict(self, observation=None, deterministic: bool = False) -> tuple[np.ndarray, None]:
        """The next action (the observation is not used)."""
        self._state = np.clip(self.persistence * self._state + self.step * self.rng.normal(size=self._state.shape),
                              -1.0, 1.0)  # fmt: skip
        if self._burst == 0 and self.burst_rate > 0.0 and self.rng.random() < self.burst_rate:
            self._burst = int(self.rng.integers(10, 100))
            self._corner = np.where(self.rng.random(self._centre.shape) < 0.5, self.low, self.high)
        self.bursting = self._burst > 0
        if self.bursting:
            self._burst -= 1
            return self._corner.astype(self.dtype), None
        return (self._centre + self._half * self._state).astype(self.dtype), None
