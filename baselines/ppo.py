"""Learned operators: PPO (stable-baselines3) agents that perform both tasks like people (docs/design.md §5).

The agent is a simulated person, so it sees the world as one
(:class:`HumanObserver`): its own hand -- position, velocity and the force
on it -- without delay (proprioception, touch), and the target or goal and
the EE as seen, with a visuo-motor delay and noise; in target following,
also the command it gave last (the efference copy,
:attr:`HumanObservationConfig.efference_copy`). It never sees the phase
s. It acts through the env's ``action_mode="hand"``: an intended hand
displacement, turned into force by the arm impedance.

Training puts a person in the loop (:class:`HumanTrainingWrapper`): each
episode draws a user's hand from the simulated population
(:class:`HumanLoop`: the env's arm with its tremor and signal-dependent
noise, the observer's delay and noise), and the reward adds a person's
motor costs to the task's error (:class:`MotorCosts`: effort, force rate
and the jerk of the intended hand trajectory, Flash & Hogan 1985). The 8
training envs run the four updaters in turn, so one policy per task serves
every user and every updater. How human the result is:
:mod:`baselines.experiments.calibration` and ``scripts/eval_operators.py``.

Center reaching is a cycle, as for the scripted operator: the observer
holds the instruction -- the sub-goal alternates between the arc's centre
(the env's goal) and the start point on the curve, one reach and one hold
of the user each -- and the training reward measures the distance to that
sub-goal. Target following uses the distance to the target.

``vf-train`` trains one operator; :func:`load_operator` loads a shipped one
(or one of your own, ``path=``). The delay, the noise and the observation
normalisation live inside the loaded operator, which therefore acts on the
observations of the env exactly as ``gym.make`` returns them; given the
run's user (``profile=``), it perceives with that user's delay and noise.

A trained operator is three files, and loading one never unpickles
(:data:`POLICY_FILES`): ``config.json`` (checked field by field),
``policy.pt`` (the policy's weights, read with
``torch.load(weights_only=True)`` into a policy rebuilt from the
configuration) and ``normalization.npz`` (the observation statistics,
``allow_pickle=False``). ``vf-train`` also writes stable-baselines3's
``model.zip`` beside them, for resuming training; the operator never reads it.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import math
import os
import sys
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines import _reaper
from baselines._common import (
    OneLineParser,
    cli_logging,
    deliver_ctrl_c_from_callbacks,
    die_with_parent,
    observation_batch,
    package_versions,
)
from vf_envs import VFError
from vf_envs._io import atomic_write
from vf_envs._validation import nonnegative_float, positive_float
from vf_envs.envs.observation import OBS
from vf_envs.envs.tasks import TASKS, make_task
from vf_envs.registration import env_id

__all__ = [
    "PPO_DEFAULTS",
    "HumanObservationConfig",
    "HumanLoop",
    "HumanObserver",
    "HumanTrainingWrapper",
    "MotorCosts",
    "POLICY_FILES",
    "PPOOperator",
    "SHIPPED_POLICIES",
    "intended_jerk",
    "make_training_env",
    "observation_for",
    "policy_digest",
    "ppo_config",
    "train",
]


def _module_env_id(task: str) -> str:
    """"module:id": a spawned worker imports the task's module (registering its id) before making the env."""
    module = type(make_task(task)).__module__
    return f"{'vf_envs' if module.startswith('vf_envs.') else module}:{env_id(task)}"


#: Policy observation (all relative, so the policy does not depend on where on the curve it is):
#: seen error (target or sub-goal minus EE, delayed), seen target velocity, hand velocity (now),
#: force on the hand / max_force (now), hand displacement since the seen instant (now - seen).
OBS_DIM = 15
#: With ``HumanObservationConfig.efference_copy``: the previous action follows (the hand's own last command).
EFFERENCE_DIM = 3


def obs_dim(config: HumanObservationConfig) -> int:
    """Length of the policy observation perceived as ``config`` says."""
    return OBS_DIM + (EFFERENCE_DIM if config.efference_copy else 0)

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
class MotorCosts:
    """The learned operator's reward: the task's error and a person's motor costs (docs/design.md §5.2).

    Per agent step of length Δt:

        r = - tracking_weight · ‖e‖
            - effort_weight · mean ‖F_h‖² / max_force²
            - force_rate_weight · mean ‖dF_h/dt‖ / max_force_rate
            - jerk_weight · log(1 + ‖j‖² / jerk_scale²)

    e is the EE's distance to the target (following) or to the current
    sub-goal (reaching) [m]; F_h the hand's force on the handle over the
    step's physics ticks (the env's own terms). j is the jerk of the
    intended hand trajectory, the third backward difference over Δt³ of
    p_k = x_k + hand_reach · a_k, where the hand means to be at step k (the
    env's ``info["hand_intent"]``, x_k the EE at the step's start):
    the smoothness cost of minimum-jerk theory (Flash & Hogan, J. Neurosci.
    1985). For ‖j‖ well below ``jerk_scale`` the term is that squared
    jerk, ‖j‖² / jerk_scale²; the logarithm bounds what a single jerky step
    costs (a policy whose steps all cost much more than a failure learns to
    fail: with the plain square, the exploration noise of an untrained policy
    cost about 40 per step, and the policies drove the arm into a physics
    failure within about 1 s to stop paying; docs/design.md §5.2). The
    trajectory starts at rest at the first EE position, so a jump of the
    intent at the start is paid for.

    Attributes:
        tracking_weight: per metre of error. The task: without it nothing is tracked.
            The lower, the less accurate: with 3 the learned users tracked better than
            the scripted ones (error ratio 0.42-0.49 on seeds 0-1 in one training), with
            2 less so (0.45-0.85 in two; docs/design.md §5.3).
        effort_weight: per (‖F_h‖ / max_force)². Effort: keeps the hand from pushing
            harder than the task needs; with the force-rate term it sets the mean ‖F‖.
            With 0.1, pushing 11 N cost less than 1 cm of error (0.008 against 0.03 per
            step), and the two stiffest arms of the report's seed 2 pushed 11-12 N without
            a fixture, against the scripted users' 1.3 N; with 1.0, 11 N costs 0.076 per
            step, as much as 3.8 cm of error at tracking_weight 2 (docs/design.md §5.3).
        force_rate_weight: per mean ‖dF_h/dt‖ / max_force_rate. Discourages fast force
            changes (the hand's force-rate limit, :class:`vf_envs.control.ArmImpedance`).
        jerk_weight: per log(1 + (‖j‖ / jerk_scale)²). Smoothness: the larger, the
            smoother and the slower the hand; it trades tracking error for DSJ(ẍ).
        jerk_scale: jerk counted as one unit [m/s³]. 1000 m/s³ is about what the
            scripted users' intent has (median 420-840 m/s³ over a run,
            docs/design.md §5.2): at 50 Hz the intent's small step-to-step
            corrections, not the reach itself (a 10 cm minimum-jerk reach in
            1 s peaks at 6 m/s³), set the jerk.
        jerk_warmup: fraction of a training's steps over which the smoothness weight
            rises linearly from 0 to ``jerk_weight`` (a curriculum: the jerk of the
            early, untrained policy would drown the tracking term; docs/design.md §5.2).
        failure_penalty: paid once when the episode ends in a failure (physics, workspace).
            It must outweigh the discounted cost of going on, Σ γᵏ c = c / (1 - γ) (50 c at
            γ = 0.98), or a policy whose steps cost c learns to end its episodes: with the
            env's default of 10, policies that paid 15 per step for jerk drove the arm into a
            physics failure within about 1 s.
    """

    tracking_weight: float = 2.0
    effort_weight: float = 1.0
    force_rate_weight: float = 0.05
    jerk_weight: float = 0.2
    jerk_scale: float = 1000.0
    jerk_warmup: float = 0.5
    failure_penalty: float = 1000.0

    def __post_init__(self) -> None:
        _check_fields(self, positive=("jerk_scale",))
        if self.jerk_warmup > 1:
            raise VFError(f"jerk_warmup must lie in [0, 1] (a fraction of the training), got {self.jerk_warmup!r}")

    def env_weights(self) -> dict[str, float]:
        """The env's own reward weights (``gym.make`` keyword arguments) for the task's terms."""
        return {"tracking_weight": self.tracking_weight, "effort_weight": self.effort_weight,
                "force_rate_weight": self.force_rate_weight, "failure_penalty": self.failure_penalty}  # fmt: skip

    def jerk_cost(self, jerk: np.ndarray) -> np.ndarray:
        """The smoothness term (>= 0, to be subtracted) of jerks ``jerk`` (..., 3) [m/s³]."""
        jerk = np.asarray(jerk, dtype=np.float64)
        return self.jerk_weight * np.log1p(np.sum(jerk * jerk, axis=-1) / self.jerk_scale**2)


#: Per-task costs where the defaults of :class:`MotorCosts` do not calibrate (docs/design.md §5.3): in center
#: reaching, tracking_weight 3 left the policy short of the goal (no reach within 1 cm); 6 is used there,
#: with the effort weight its shipped policy was trained with (0.1; 1.0 is untried there).
TASK_COSTS: dict[str, MotorCosts] = {
    "center_reaching": MotorCosts(tracking_weight=6.0, effort_weight=0.1, jerk_weight=0.15),
}


def default_costs(task: str) -> MotorCosts:
    """The motor costs a task trains with when none are given (:data:`TASK_COSTS`, else :class:`MotorCosts`)."""
    return TASK_COSTS.get(task, MotorCosts())


def intended_jerk(positions: np.ndarray, dt: float) -> np.ndarray:
    """Jerk (n, 3) [m/s³] of an intended hand trajectory ``positions`` (n, 3) sampled every ``dt``.

    The third backward difference over dt³, the trajectory taken at rest at
    ``positions[0]`` before it starts (so the first rows see a start from rest).
    """
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 1 or not np.isfinite(p).all():
        raise VFError(f"positions must be a finite (n, 3) array, got shape {p.shape}")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise VFError(f"dt must be a positive number of seconds, got {dt!r}")
    padded = np.vstack([np.repeat(p[:1], 3, axis=0), p])
    return np.diff(padded, n=3, axis=0) / dt**3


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


class HumanTrainingWrapper(gym.Wrapper):
    """Training wrapper: a user drawn per episode, human-like observations, the motor costs of the reward.

    At each ``reset`` the :class:`HumanLoop` draws a user's hand (from the
    wrapper's generator, seeded by ``seed``): the env's arm becomes theirs
    (``set_operator_profile``) and the observer perceives with their delay
    and noise. Each step's reward is :class:`MotorCosts`' (the center-reaching
    tracking term measured to the current sub-goal). ``info`` keeps the env's
    scalar entries (the error, the reward terms, a failure) and gains
    ``reward_jerk`` and, in center reaching, ``subgoal_error`` [m].
    """

    def __init__(self, env: gym.Env, task: str, config: HumanObservationConfig, costs: MotorCosts | None = None,
                 loop: HumanLoop | None = None, seed: int | None = 0) -> None:  # fmt: skip
        super().__init__(env)
        base = env.unwrapped
        self.base_config, self.costs, self.loop = config, costs or default_costs(task), loop or HumanLoop()
        self._seed = seed
        self._rng = np.random.default_rng(seed)
        self.observer = HumanObserver(task, config, base.agent_dt, base.max_force, seed)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim(config),), dtype=np.float32)
        self.profile: Any = None
        self.jerk_factor = 1.0  # the warm-up's share of the smoothness weight (set_jerk_factor)
        self._intent = np.zeros((4, 3))  # the last four intended hand positions, newest last
        self._dt3 = base.agent_dt**3

    def set_jerk_factor(self, factor: float) -> None:
        """Scale the smoothness term by ``factor`` in [0, 1] (the training's warm-up, :class:`MotorCosts`)."""
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not 0.0 <= factor <= 1.0:
            raise VFError(f"the jerk factor must be a number in [0, 1], got {factor!r}")
        self.jerk_factor = float(factor)

    def restart_users(self) -> None:
        """Draw the same users again from now on (the generator back at its seed): evaluations see the same users."""
        self._rng = np.random.default_rng(self._seed)

    def reset(self, *, seed: int | None = None, **kwargs):  # noqa: D102
        if seed is not None:  # Gymnasium's contract: a seeded reset restarts every generator, the users' too
            self._seed = seed
            self._rng = np.random.default_rng(seed)
            self.observer.reseed(seed)
        kwargs["seed"] = seed
        self.profile = self.loop.draw(self._rng)
        if self.profile is not None:
            self.env.unwrapped.set_operator_profile(self.profile.arm)
        obs, info = self.env.reset(**kwargs)
        self.observer.reset(observation_for(self.profile, self.base_config))
        self._intent[:] = info["hand_intent"]  # at rest, where the hand holds the handle
        return self.observer(obs), info

    def step(self, action):  # noqa: D102
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.observer.acted(action)
        policy_obs = self.observer(obs)
        self._intent = np.roll(self._intent, -1, axis=0)
        self._intent[-1] = info["hand_intent"]
        jerk = (self._intent[3] - 3 * self._intent[2] + 3 * self._intent[1] - self._intent[0]) / self._dt3
        jerk_term = -self.jerk_factor * float(self.costs.jerk_cost(jerk))
        reward += jerk_term
        # Only the scalars (error, reward terms, failure): vec envs deep-copy every info at every step.
        info = {k: v for k, v in info.items() if isinstance(v, (float, int, str))}
        info["reward_jerk"] = jerk_term
        if self.observer.cycle:
            error = float(np.linalg.norm(obs[OBS.ee_position] - self.observer.subgoal))
            reward += -self.costs.tracking_weight * error - info["reward_tracking"]
            info["subgoal_error"] = error
        return policy_obs, reward, terminated, truncated, info


def make_training_env(task: str, updater: str, seed: int, observation: HumanObservationConfig,
                      episode_seconds: float | None = None, monitor_dir: str | None = None,
                      agent_dt: float = 0.02, costs: MotorCosts | None = None,
                      loop: HumanLoop | None = None) -> gym.Env:  # fmt: skip
    """One training env: the task's env, a user per episode, human observations and costs, a Monitor."""
    from stable_baselines3.common.monitor import Monitor

    costs = costs or default_costs(task)
    kwargs: dict[str, Any] = {"updater": updater, "agent_dt": agent_dt, **costs.env_weights()}
    seconds = episode_seconds if episode_seconds is not None else make_task(task).duration
    kwargs["max_episode_steps"] = int(round(seconds / agent_dt))
    env = gym.make(_module_env_id(task), **kwargs)
    env = HumanTrainingWrapper(env, task, observation, costs, loop, seed=seed)
    keywords = ("tracking_error", "reward_jerk")
    return Monitor(env, monitor_dir, info_keywords=keywords) if monitor_dir else Monitor(env)


def _env_factory(task, updater, seed, observation, episode_seconds, monitor_dir, agent_dt=0.02, costs=None, loop=None):
    def make():
        import torch

        die_with_parent()  # in a SubprocVecEnv worker: exit with the trainer (no orphans after a kill -9)
        deliver_ctrl_c_from_callbacks()  # a Ctrl-C during numba's first compile is not lost
        torch.set_num_threads(1)
        env = make_training_env(task, updater, seed, observation, episode_seconds, monitor_dir, agent_dt, costs, loop)
        env.reset(seed=seed)
        return env

    return make


def _updater_list(updater: str | Sequence[str]) -> list[str]:
    """The updaters of ``updater`` ("lqt", "lqt,gn", or a sequence), each checked."""
    from vf_envs.phase import available_updaters

    names = [u.strip() for u in updater.split(",")] if isinstance(updater, str) else list(updater)
    known = available_updaters()
    bad = [u for u in names if not isinstance(u, str) or u not in known]
    if not names or bad:
        raise VFError(f"updater: unknown {', '.join(map(repr, bad)) or '(none given)'}; choose from {', '.join(known)}")
    return names


def _warmup_callback(costs: MotorCosts, timesteps: int, eval_env: Any = None) -> Any:
    """A callback that raises the smoothness weight from 0 to its value over ``costs.jerk_warmup`` of the training.

    At each rollout's start it sets the factor in the training envs and in ``eval_env``, and sends
    ``eval_env`` back to its first users, so that every evaluation scores the same users with the reward
    the training has at that point.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    span = costs.jerk_warmup * timesteps

    class JerkWarmup(BaseCallback):
        def _on_rollout_start(self) -> None:
            factor = 1.0 if span <= 0 else min(1.0, self.num_timesteps / span)
            self.training_env.env_method("set_jerk_factor", factor)
            if eval_env is not None:
                eval_env.env_method("set_jerk_factor", factor)
                eval_env.env_method("restart_users")
            self.logger.record("train/jerk_factor", factor)

        def _on_step(self) -> bool:
            return True

    return JerkWarmup()


def _timing_callbacks(model: Any) -> tuple[Any, dict[str, float]]:
    """A callback and the dict it fills: seconds spent collecting rollouts, in the policy's forward, in updates."""
    from stable_baselines3.common.callbacks import BaseCallback

    times = {"rollout_s": 0.0, "forward_s": 0.0, "update_s": 0.0, "forward_calls": 0.0}
    clock = {"forward": 0.0, "phase": time.perf_counter()}

    def before(*_):
        clock["forward"] = time.perf_counter()

    def after(*_):
        times["forward_s"] += time.perf_counter() - clock["forward"]
        times["forward_calls"] += 1

    # forward() runs only when a rollout picks actions (updates call evaluate_actions, predict calls _predict).
    model.policy.register_forward_pre_hook(before)
    model.policy.register_forward_hook(after)

    class Timing(BaseCallback):
        def _on_rollout_start(self) -> None:
            now = time.perf_counter()
            if self.num_timesteps > 0:
                times["update_s"] += now - clock["phase"]
            clock["phase"] = now

        def _on_rollout_end(self) -> None:
            now = time.perf_counter()
            times["rollout_s"] += now - clock["phase"]
            clock["phase"] = now

        def _on_training_end(self) -> None:
            times["update_s"] += time.perf_counter() - clock["phase"]

        def _on_step(self) -> bool:
            return True

    return Timing(), times


#: The longest training run accepted, in environment steps (2000-4000 steps/s here: about two months).
MAX_TIMESTEPS = 10**10


def train(task: str, updater: str | Sequence[str], timesteps: int, seed: int, out: str | os.PathLike[str], *,
          n_envs: int | None = None,
          config: dict[str, Any] | None = None, observation: HumanObservationConfig | None = None,
          costs: MotorCosts | None = None, loop: HumanLoop | None = None, progress_bar: bool = True,
          vec_env: str = "dummy", command: str | None = None) -> Path:  # fmt: skip
    """Train a PPO operator; returns the directory holding it (:data:`POLICY_FILES`, loadable by PPOOperator).

    Each env of training draws a user per episode (``loop``, :class:`HumanLoop`)
    and is rewarded with ``costs`` (default :func:`default_costs`);
    ``observation`` is what the operator perceives when no user's profile
    sets it (default :func:`default_observation`). ``updater``:
    one phase updater, or several (a sequence or "lqt,gn,vm,gc"): env i of
    the ``n_envs`` runs the (i mod k)-th, so that one policy learns to work
    with every fixture it will be compared on; the evaluation env runs the
    first.

    Writes under ``out``: ``policy.pt`` (the policy's weights),
    ``normalization.npz`` (observation and reward statistics),
    ``config.json`` (hyper-parameters, observer, costs, the human loop,
    versions, where the time went, the format), ``model.zip``
    (stable-baselines3's own, for resuming training; never read by the
    operator), ``tb/`` (TensorBoard), ``eval/evaluations.npz`` and
    ``best_model.zip`` (EvalCallback), ``checkpoints/`` (stable-baselines3's,
    with its pickled VecNormalize) and ``learning_curve.png``.
    """
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

    make_task(task)  # raises for an unknown name, listing the registered ones
    updaters = _updater_list(updater)
    for name, value in (("timesteps", timesteps), ("n_envs", DEFAULT_ENVS if n_envs is None else n_envs)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise VFError(f"{name} must be an integer >= 1, got {value!r}")
    if timesteps > MAX_TIMESTEPS:
        raise VFError(f"timesteps must be at most {MAX_TIMESTEPS:.0e}, got {timesteps!r} (months of training at this "
                      "package's speed: a typo?)")  # fmt: skip
    cfg = ppo_config(config)
    observation, costs, loop = observation or default_observation(task), costs or default_costs(task), loop or HumanLoop()
    n_envs = DEFAULT_ENVS if n_envs is None else int(n_envs)
    if vec_env not in VEC_ENVS:
        raise VFError(f"vec_env must be one of {', '.join(VEC_ENVS)}, got {vec_env!r}")
    if cfg["batch_size"] > cfg["n_steps"] * n_envs:
        raise VFError(f"PPO option batch_size ({cfg['batch_size']}) cannot exceed n_steps x envs "
                      f"({cfg['n_steps']} x {n_envs})")  # fmt: skip
    out = Path(out)
    (out / "monitor").mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    # One Monitor file per env (monitor/<i>.monitor.csv): envs sharing one file would interleave their lines.
    factories = [_env_factory(task, updaters[i % len(updaters)], seed + 1000 * i, observation, cfg["episode_seconds"],
                              str(out / "monitor" / str(i)), costs=costs, loop=loop) for i in range(n_envs)]  # fmt: skip
    venv_cls = SubprocVecEnv if (vec_env == "subproc" and n_envs > 1) else DummyVecEnv
    kwargs = {"start_method": "spawn"} if venv_cls is SubprocVecEnv else {}
    # A subprocess env whose trainer dies before the env armed its parent-death signal dies too (baselines._reaper).
    with _reaper.guarding(venv_cls is SubprocVecEnv):
        venv = VecNormalize(venv_cls(factories, **kwargs), norm_obs=True, norm_reward=True, gamma=cfg["gamma"])
        eval_env = VecNormalize(DummyVecEnv([_env_factory(task, updaters[0], seed + 999_999, observation, None, None,
                                                          costs=costs, loop=loop)]),
                                training=False, norm_reward=False)  # fmt: skip
        ppo_kwargs = {k: cfg[k] for k in ("learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda",
                                          "clip_range", "ent_coef", "vf_coef", "max_grad_norm", "use_sde",
                                          "sde_sample_freq")}  # fmt: skip
        model = PPO("MlpPolicy", venv, seed=seed, verbose=0, tensorboard_log=str(out / "tb"), device="cpu",
                    policy_kwargs={"net_arch": list(cfg["net_arch"]), "log_std_init": cfg["log_std_init"]},
                    **ppo_kwargs)  # fmt: skip
        eval_cb = EvalCallback(eval_env, n_eval_episodes=cfg["eval_episodes"],
                               eval_freq=max(cfg["eval_freq"] // n_envs, 1), log_path=str(out / "eval"),
                               best_model_save_path=str(out / "eval"), deterministic=True)  # fmt: skip
        ckpt_cb = CheckpointCallback(save_freq=max(100_000 // n_envs, 1), save_path=str(out / "checkpoints"),
                                     save_vecnormalize=True)  # fmt: skip
        timing_cb, times = _timing_callbacks(model)
        start = time.perf_counter()
        callbacks = [timing_cb, _warmup_callback(costs, int(timesteps), eval_env), eval_cb, ckpt_cb]
        model.learn(total_timesteps=int(timesteps), callback=callbacks, progress_bar=progress_bar)
        wall = time.perf_counter() - start
        with atomic_write(out / "model.zip", "wb") as fh:  # stable-baselines3's format, for resuming training
            model.save(fh)
        _save_policy(out, model, venv)
        base = eval_env.venv.envs[0].unwrapped
        steps = int(model.num_timesteps)
        env_s = max(times["rollout_s"] - times["forward_s"], 1e-9)  # rollouts: env steps (and evaluations), forwards
        meta = {
            "task": task, "updater": ",".join(updaters), "timesteps": int(timesteps), "seed": seed, "n_envs": n_envs,
            "vec_env": venv_cls.__name__, "env_updaters": [updaters[i % len(updaters)] for i in range(n_envs)],
            "ppo": cfg, "observation": asdict(observation), "costs": asdict(costs),
            "human_loop": asdict(loop), "agent_dt": base.agent_dt, "max_force": base.max_force,
            "wall_s": round(wall, 1), "env_steps_per_s": round(steps / wall, 1), "num_timesteps": steps,
            "timing": {
                "rollout_s": round(times["rollout_s"], 3), "policy_forward_s": round(times["forward_s"], 3),
                "update_s": round(times["update_s"], 3),
                "rollout_env_steps_per_s": round(steps / env_s, 1),
                "policy_forward_steps_per_s": round(steps / max(times["forward_s"], 1e-9), 1),
                "update_steps_per_s": round(steps / max(times["update_s"], 1e-9), 1),
                "note": "rollout_s includes the EvalCallback's episodes; env steps are summed over the envs",
            },
            "command": command,
            "versions": package_versions(("vf-envs", "stable-baselines3", "torch", "gymnasium", "mujoco", "numpy")),
            "policy": {"format": POLICY_FORMAT, "obs_dim": obs_dim(observation), "act_dim": 3},
        }  # fmt: skip
        with atomic_write(out / "config.json") as fh:
            json.dump(meta, fh, indent=2)
        venv.close()
        eval_env.close()
    _learning_curve(out)
    return out


def _learning_curve(out: Path) -> None:
    """learning_curve.png: (a) reward per step, evaluations and training episodes; (b) training episodes ended early.

    Training episodes are binned by env step (20 bins): the median reward per step of each bin (a failure's
    penalty would dwarf a mean) and the share of its episodes that ended before their step limit (a failure).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(2, 1, figsize=(6, 5), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
    files = sorted((out / "monitor").glob("*monitor.csv"))
    meta_path = out / "config.json"
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else None
    limit = round(meta["ppo"]["episode_seconds"] / meta["agent_dt"]) if meta else None  # the training episodes' limit
    steps, per_step, early = [], [], []
    for path in files:  # each env's episodes, placed at (its own steps) x (number of envs)
        rows = [line.split(",")[:2] for line in path.read_text().splitlines()[2:]]
        longest = limit or max((int(length) for _, length in rows), default=0)
        total = 0
        for r, length in rows:
            total += int(length)
            steps.append(total * len(files))
            per_step.append(float(r) / int(length))
            early.append(int(length) < longest)
    if per_step:
        order = np.argsort(steps)
        bins = np.array_split(order, min(20, len(order)))
        centre = [np.mean(np.asarray(steps)[b]) for b in bins]
        ax.plot(centre, [np.median(np.asarray(per_step)[b]) for b in bins], ".-", label="training episodes (median)")
        bx.plot(centre, [100 * np.mean(np.asarray(early)[b]) for b in bins], ".-", color="C3")
    evals = out / "eval" / "evaluations.npz"
    if evals.exists():
        with np.load(evals) as d:
            ax.plot(d["timesteps"], (d["results"] / d["ep_lengths"]).mean(axis=1), "o-", label="evaluation (deterministic)")
    ax.set_ylabel("reward per step")
    ax.set_title("(a) reward per agent step", fontsize=9, loc="left")
    bx.set_title("(b) training episodes ended by a failure", fontsize=9, loc="left")
    bx.set_ylabel("%")
    bx.set_xlabel("env steps (all envs)")
    if meta:
        fig.suptitle(f"PPO, {meta['task']} with {meta['updater'].upper().replace(',', ', ')}, "
                     f"{meta['wall_s'] / 60:.1f} min", fontsize=10)  # fmt: skip
    if per_step or evals.exists():
        ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_write(out / "learning_curve.png", "wb") as fh:
        fig.savefig(fh, format="png", dpi=110)
    plt.close(fig)


#: The files of a trained operator that loading reads (nothing in them is unpickled).
POLICY_FILES = ("config.json", "policy.pt", "normalization.npz")
#: Version of that layout, stored in ``config.json`` as ``policy.format``.
POLICY_FORMAT = 2  # 2: the observer's config without reward weights; costs and human_loop
_MAX_WIDTH = 4096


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


#: The tasks with a policy shipped in ``baselines/policies/<task>/``.
SHIPPED_POLICIES = ("center_reaching", "target_following")


def shipped_policy_dir(task: str) -> Path:
    """Directory of the policy shipped for ``task`` (inside the package); only the names of SHIPPED_POLICIES."""
    if not isinstance(task, str) or task not in SHIPPED_POLICIES:
        raise VFError(f"no policy is shipped for task {task!r}; shipped: {', '.join(SHIPPED_POLICIES)} "
                      "(load your own with load_operator(path=...))")  # fmt: skip
    return Path(str(resources.files("baselines").joinpath("policies", task)))


# -------------------------------------------------------------------- CLI
#: The objects of a ``--config`` file besides the PPO options: the dataclass each fills, and the task's
#: defaults that its fields override.
_CONFIG_SECTIONS = {
    "observation": (HumanObservationConfig, default_observation),
    "costs": (MotorCosts, default_costs),
    "human_loop": (HumanLoop, lambda task: HumanLoop()),
}


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``vf-train``."""
    p = OneLineParser(prog="vf-train", description="Train a PPO operator (stable-baselines3) on one task.")
    p.add_argument("--task", required=True, help=f"a registered task ({', '.join(sorted(TASKS))}, or one of your own "
                   "with --import)")  # fmt: skip
    p.add_argument("--import", dest="imports", action="append", default=[], metavar="MODULE",
                   help="import MODULE first (it registers tasks or updaters of your own); repeatable")  # fmt: skip
    p.add_argument("--updater", default=DEFAULT_UPDATERS,
                   help="phase updater of the envs (gn, lqt, vm, gc, ...), or a comma-separated list: env i runs the "
                   f"(i mod k)-th (default {DEFAULT_UPDATERS}: the policy serves every updater it is compared on)")  # fmt: skip
    p.add_argument("--timesteps", type=int, required=True, help="total env steps (all envs)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--n-envs", type=int, default=None, help=f"envs (default {DEFAULT_ENVS})")
    p.add_argument("--vec-env", default="dummy", choices=VEC_ENVS,
                   help="dummy: every env in this process, their actions from one batched forward pass (default; the "
                   "fastest here, BENCHMARKS.md); subproc: one process per env")  # fmt: skip
    p.add_argument("--config", type=Path, default=None,
                   help="JSON file: PPO_DEFAULTS keys, and the objects observation (HumanObservationConfig), costs "
                   "(MotorCosts, the reward's weights) and human_loop (HumanLoop, the users drawn per episode); an "
                   "object's fields override the task's defaults (TASK_OBSERVATION, TASK_COSTS)")  # fmt: skip
    p.add_argument("--ship", action="store_true", help="copy the result into baselines/policies/<task>/")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    deliver_ctrl_c_from_callbacks()
    cli_logging("vf-train")
    try:
        from vf_envs.phase import available_updaters

        for module in args.imports:
            try:
                importlib.import_module(module)
            except ImportError as exc:
                raise VFError(f"--import {module}: {exc}") from exc
        if args.task not in TASKS:
            raise VFError(f"--task: unknown {args.task!r}; registered: {', '.join(sorted(TASKS))}")
        bad = [u for u in args.updater.split(",") if u.strip() not in available_updaters()]
        if bad:
            raise VFError(f"--updater: unknown {', '.join(map(repr, bad))}; choose from {', '.join(available_updaters())}")
        if args.timesteps < 1:
            raise VFError(f"--timesteps must be >= 1, got {args.timesteps}")
        if args.n_envs is not None and args.n_envs < 1:
            raise VFError(f"--n-envs must be >= 1, got {args.n_envs}")
        config: dict[str, Any] = {}
        sections: dict[str, Any] = {}
        if args.config is not None:
            if not args.config.is_file():
                raise VFError(f"--config: no file {str(args.config)!r}")
            try:
                config = json.loads(args.config.read_text())
            except json.JSONDecodeError as exc:
                raise VFError(f"--config: not JSON ({exc})") from exc
            if not isinstance(config, dict):
                raise VFError("--config must hold a JSON object")
            for key, (cls, task_default) in _CONFIG_SECTIONS.items():
                if key in config:
                    options = config.pop(key)
                    if not isinstance(options, dict):
                        raise VFError(f"--config: {key} must be an object of {cls.__name__} fields, got {options!r}")
                    try:  # the task's own defaults stay where the file says nothing
                        sections[key] = replace(task_default(args.task), **options)
                    except TypeError as exc:
                        raise VFError(f"--config: {key}: {exc}") from exc
            ppo_config(config)  # checked before anything is built
        command = "vf-train " + " ".join(argv if argv is not None else sys.argv[1:])
        out = train(args.task, args.updater, args.timesteps, args.seed, args.out, n_envs=args.n_envs, config=config,
                    observation=sections.get("observation"), costs=sections.get("costs"),
                    loop=sections.get("human_loop"), progress_bar=not args.no_progress, vec_env=args.vec_env,
                    command=command)  # fmt: skip
        if args.ship:
            dest = Path(__file__).resolve().parent / "policies" / args.task
            dest.mkdir(parents=True, exist_ok=True)
            for name in (*POLICY_FILES, "learning_curve.png"):
                with atomic_write(dest / name, "wb") as fh:
                    fh.write((out / name).read_bytes())
    except (VFError, TypeError) as exc:
        print(f"vf-train: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # the output directory: not creatable, not writable, a file in the way
        print(f"vf-train: error: cannot write to {str(args.out)!r} ({exc.strerror or exc})", file=sys.stderr)
        return 2
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
