"""What the learned person perceives and how: the observation, its delay and noise, the person in the loop."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from baselines.ppo.config import _check_fields
from vf_envs import VFError
from vf_envs._validation import bounded_float
from vf_envs.envs.observation import OBS
from vf_envs.envs.tasks import make_task

#: Policy observation (all relative, so the policy does not depend on where on the curve it is):
#: seen error (target or sub-goal minus EE, delayed), seen target velocity, hand velocity (now),
#: force on the hand / max_force (now), hand displacement since the seen instant (now - seen).
OBS_DIM = 15
#: With ``HumanObservationConfig.efference_copy``: the previous action follows (the hand's own last command).
EFFERENCE_DIM = 3


def obs_dim(config: HumanObservationConfig) -> int:
    """Length of the policy observation perceived as ``config`` says."""
    return OBS_DIM + (EFFERENCE_DIM if config.efference_copy else 0)


@dataclass(frozen=True)
class HumanObservationConfig:
    """What the learned operator perceives, when no user profile sets it (:func:`observation_for`).

    Attributes:
        delay: visuo-motor delay of the seen target and EE [s] (0.15-0.25 s, [Mi93] in
            :mod:`baselines.profiles`).
        position_noise: std of the seen positions [m].
        subgoal_period: center reaching, seconds at each sub-goal (centre, curve).
        efference_copy: the observation ends with the previous action, the copy of its own motor
            command that the brain keeps (Wolpert, Ghahramani & Jordan, Science 1995, an internal
            model for sensorimotor integration): with the force felt, it tells a stiff arm from a compliant one.
    """

    delay: float = 0.2
    position_noise: float = 0.0005
    subgoal_period: float = 2.7
    efference_copy: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.efference_copy, bool):
            raise VFError(f"efference_copy must be true or false, got {self.efference_copy!r}")
        _check_fields(self, positive=("subgoal_period",), skip=("efference_copy",))
        for name, high, why in (("delay", 2.0, "s: a person's visuo-motor delay is 0.15-0.25 s"),
                                ("position_noise", 0.1, "m: a person sees the handle within centimetres"),
                                ("subgoal_period", 3600.0, "s: at most a run's length")):  # fmt: skip
            bounded_float(name, getattr(self, name), 0.0, high, why)


#: The tasks that train perceiving otherwise than :class:`HumanObservationConfig`'s defaults.
#: Target following sees its last command: the learned / scripted force ratio of arms >= 400 N/m with GC
#: went from 7.84 to 1.16-1.26 on seeds 0-2 (two trainings; docs/design.md §5.3). Center reaching keeps the
#: observation its shipped policy has.
TASK_OBSERVATION: dict[str, HumanObservationConfig] = {
    "target_following": HumanObservationConfig(efference_copy=True),
}


def default_observation(task: str) -> HumanObservationConfig:
    """What a task's operator perceives in training when nothing is given (:data:`TASK_OBSERVATION`)."""
    return TASK_OBSERVATION.get(task, HumanObservationConfig())


def observation_for(profile: Any, base: HumanObservationConfig | None = None) -> HumanObservationConfig:
    """What the user of ``profile`` (an :class:`~baselines.profiles.OperatorProfile`) perceives.

    The delay and the perception noise are the profile's; a center-reaching
    sub-goal lasts one reach and one hold (``reach_duration +
    hold_duration``), the cycle of the scripted operator. ``profile=None``
    gives ``base`` (default: :class:`HumanObservationConfig`).
    """
    if profile is None:
        return base or HumanObservationConfig()
    from baselines.profiles import OperatorProfile

    if not isinstance(profile, OperatorProfile):
        raise VFError(f"profile must be an OperatorProfile (baselines.profiles), got {type(profile).__name__}")
    return replace(base or HumanObservationConfig(), delay=float(profile.delay),
                   position_noise=float(profile.perception_noise),
                   subgoal_period=float(profile.reach_duration + profile.hold_duration))  # fmt: skip


@dataclass(frozen=True)
class HumanLoop:
    """Who the operator is during training: the population's users, drawn per episode (domain randomisation).

    Attributes:
        population: True: each training episode draws a user from
            :func:`~baselines.profiles.sample_population` and one of their hands; the
            env's arm (stiffness, damping, hand mass, tremor, signal-dependent noise,
            force-rate limit) and the observer's delay, perception noise and sub-goal
            period are that hand's (:func:`observation_for`). False: the default arm
            and :class:`HumanObservationConfig`.
        population_seed: the users of training come from ``sample_population(population_seed + k)``,
            k in [0, population_size) drawn per episode. vf-report's users are
            ``sample_population(seed)`` for its small seeds: a policy never meets them in training.
        population_size: how many population seeds training draws from.
    """

    population: bool = True
    population_seed: int = 1_000_000
    population_size: int = 1_000_000

    def __post_init__(self) -> None:
        if not isinstance(self.population, bool):
            raise VFError(f"population must be true or false, got {self.population!r}")
        for name in ("population_seed", "population_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < (1 if name == "population_size" else 0):
                raise VFError(f"{name} must be an integer >= {1 if name == 'population_size' else 0}, got {v!r}")

    def draw(self, rng: np.random.Generator) -> Any:
        """The profile of one hand of one user, drawn with ``rng`` (None without a population)."""
        from baselines.profiles import sample_population

        if not self.population:
            return None
        users = sample_population(self.population_seed + int(rng.integers(self.population_size)))
        user = users[int(rng.integers(len(users)))]
        return user.profile("dominant" if rng.random() < 0.5 else "non_dominant")


class HumanObserver:
    """Turns the env's observations into what the person perceives (one episode at a time)."""

    def __init__(self, task: str, config: HumanObservationConfig, agent_dt: float, max_force: float,
                 seed: int | np.random.SeedSequence | None = 0):  # fmt: skip
        self.task = task
        #: A fixed goal makes the instruction a cycle between the goal and the start (center reaching).
        self.cycle = not make_task(task).moving_target
        self.agent_dt, self.max_force = float(agent_dt), float(max_force)
        self._seed = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self.reset(config)

    def reseed(self, seed: int | np.random.SeedSequence | None) -> None:
        """Restart the noise streams from ``seed`` (the next :meth:`reset` draws the first of them)."""
        self._seed = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)

    def reset(self, config: HumanObservationConfig | None = None) -> None:
        """Start a new episode (a fresh noise stream from the seed sequence), perceiving as ``config`` says."""
        if config is not None:
            self.config = config
            self._lag = int(round(config.delay / self.agent_dt))  # the delay, rounded to whole agent steps
        self._rng = np.random.default_rng(self._seed.spawn(1)[0])
        self._seen: deque = deque(maxlen=self._lag + 6)
        self._steps = 0
        self.start: np.ndarray | None = None
        self.subgoal: np.ndarray | None = None
        self._last_action = np.zeros(EFFERENCE_DIM)

    def acted(self, action: np.ndarray) -> None:
        """Remember the action taken on the last observation (the efference copy of the next one)."""
        self._last_action = np.clip(np.asarray(action, dtype=np.float64).reshape(EFFERENCE_DIM), -1.0, 1.0)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Policy observation (:func:`obs_dim`,) float32 from one env observation."""
        obs = np.asarray(obs, dtype=np.float64)
        x, xd, goal, force = obs[OBS.ee_position], obs[OBS.ee_velocity], obs[OBS.target], obs[OBS.force]
        if self.start is None:
            self.start = x.copy()
        if self.cycle:
            cycle = int(self._steps * self.agent_dt // self.config.subgoal_period)
            self.subgoal = goal if cycle % 2 == 0 else self.start
        else:
            self.subgoal = goal
        noise = self.config.position_noise
        self._seen.append((self.subgoal + self._rng.normal(0, noise, 3), x + self._rng.normal(0, noise, 3)))
        k = max(0, len(self._seen) - 1 - self._lag)
        j = max(0, k - 5)
        span = max(k - j, 1) * self.agent_dt
        target_seen, x_seen = self._seen[k]
        target_velocity = (target_seen - self._seen[j][0]) / span
        self._steps += 1
        parts = [target_seen - x_seen, target_velocity, xd, force / self.max_force, x - x_seen]
        if self.config.efference_copy:
            parts.append(self._last_action)
        return np.concatenate(parts).astype(np.float32)
