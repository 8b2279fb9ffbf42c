"""Scripted human operators for the two tasks (docs/design.md §5, paper IV-B and IV-C).

A scripted operator sees the environment as a person would: the positions
of the EE and of the target (or goal) reach it through a visuo-motor delay
and a little perception noise, and it partly compensates the delay by
extrapolating what it sees. It decides where its hand intends to be; the
environment's arm impedance turns that intent into the force on the
handle. Its own position is known without delay (proprioception: the hand
holds the handle), so the action -- the intended displacement from the
current EE position in units of ``hand_reach`` -- is computed from the
current observation.

Both operators use stable-baselines3's call signature,
``predict(observation, state=None, episode_start=None, deterministic=True)``,
so a scripted operator and a PPO policy are interchangeable. Their noises
(perception, drift of the intent) come from their own seeded generator:
the same seed gives the same actions; ``deterministic`` is accepted for
compatibility and does not switch the human noise off.
"""

from __future__ import annotations

import abc
import importlib
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from baselines._common import observation_batch
from baselines.profiles import OperatorProfile
from vf_envs import VFError
from vf_envs.envs.observation import OBS
from vf_envs.envs.tasks import make_task

__all__ = ["CenterReachingOperator", "ScriptedOperator", "TargetFollowingOperator", "TeachingOperator", "operator_class",
           "make_scripted_operator"]

_VELOCITY_WINDOW = 5  # samples over which seen velocities are estimated (0.1 s at 50 Hz)


@dataclass
class _Memory:
    """Per-episode state of one operator (one per environment of a batch)."""

    rng: np.random.Generator
    seen: deque = field(default_factory=deque)
    t: float = 0.0
    intent: np.ndarray | None = None
    integral: np.ndarray = field(default_factory=lambda: np.zeros(3))
    drift: np.ndarray = field(default_factory=lambda: np.zeros(3))
    start: np.ndarray | None = None
    phase: int = 0
    phase_end: float = 0.0
    plan: tuple | None = None
    next_replan: float = 0.0
    v_seen: np.ndarray = field(default_factory=lambda: np.zeros(3))
    intended_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))


class ScriptedOperator(abc.ABC):
    """Common machinery: delay line, prediction, drift, intent to action.

    Args:
        profile: the user's hand.
        agent_dt: the env's agent step [s].
        hand_reach: the env's ``hand_reach`` [m] (action unit).
        seed: seed of the operator's own generator.
    """

    task = ""

    def __init__(self, profile: OperatorProfile, *, agent_dt: float = 0.02, hand_reach: float = 0.1,
                 seed: int | None = 0) -> None:  # fmt: skip
        if not isinstance(profile, OperatorProfile):
            raise VFError(f"profile must be an OperatorProfile, got {type(profile).__name__}")
        if not agent_dt > 0 or not hand_reach > 0:
            raise VFError(f"agent_dt and hand_reach must be > 0, got {agent_dt} and {hand_reach}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise VFError(f"seed must be an integer >= 0 or None, got {seed!r}")  # SeedSequence(-1): a ValueError
        self.profile = profile
        self.agent_dt = float(agent_dt)
        self.hand_reach = float(hand_reach)
        self.seed = seed
        self._delay_steps = max(0, int(round(profile.delay / agent_dt)))
        self._memories: list[_Memory] = []
        self._seed_sequence = np.random.SeedSequence(seed)

    @classmethod
    def for_env(cls, env: Any, profile: OperatorProfile, seed: int | None = 0) -> ScriptedOperator:
        """An operator matched to ``env``'s agent step and hand reach."""
        base = env.unwrapped
        return cls(profile, agent_dt=base.agent_dt, hand_reach=base.hand_reach, seed=seed)

    def reset(self) -> None:
        """Forget every episode (the next call starts afresh, same seed stream)."""
        self._memories = []
        self._seed_sequence = np.random.SeedSequence(self.seed)

    # ------------------------------------------------------------- SB3 API
    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action(s) for one observation (12+,) or a batch (n, 12+)."""
        batch, single = observation_batch(observation, episode_start, self._memories, self._new_memory)
        actions = np.empty((len(batch), 3), dtype=np.float32)
        for i, row in enumerate(batch):
            actions[i] = self._act(self._memories[i], row)
        return (actions[0] if single else actions), state

    def _new_memory(self) -> _Memory:
        return _Memory(np.random.default_rng(self._seed_sequence.spawn(1)[0]))

    # ---------------------------------------------------------- the person
    def _act(self, mem: _Memory, obs: np.ndarray) -> np.ndarray:
        p, dt = self.profile, self.agent_dt
        x_now, target = obs[OBS.ee_position], obs[OBS.target]
        if mem.intent is None:
            mem.intent = x_now.copy()
            mem.start = x_now.copy()
        noise = p.perception_noise
        mem.seen.append((x_now + mem.rng.normal(0.0, noise, 3), target + mem.rng.normal(0.0, noise, 3)))
        while len(mem.seen) > self._delay_steps + _VELOCITY_WINDOW + 1:
            mem.seen.popleft()
        x_seen, p_seen, vx_seen, vp_seen = self._seen(mem)
        mem.v_seen = vx_seen
        lead = p.prediction_gain * p.delay  # the part of the delay the person anticipates
        intent = self._intent(mem, x_now, x_seen + lead * vx_seen, p_seen + lead * vp_seen, vp_seen)
        # Reflexes resist the hand's own motion beyond the intended one (proprioceptive, undelayed).
        intent = intent - p.reflex_damping * (obs[OBS.ee_velocity] - mem.intended_velocity)
        # Slow drift of the intent (Ornstein-Uhlenbeck, stationary std intent_drift).
        a = np.exp(-dt / p.drift_time)
        mem.drift = a * mem.drift + p.intent_drift * np.sqrt(1 - a * a) * mem.rng.standard_normal(3)
        mem.t += dt
        return np.clip((intent + mem.drift - x_now) / self.hand_reach, -1.0, 1.0)

    def _seen(self, mem: _Memory) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Delayed positions of EE and target and their velocities (finite differences)."""
        seen = mem.seen
        k = max(0, len(seen) - 1 - self._delay_steps)
        j = max(0, k - _VELOCITY_WINDOW)
        span = max(k - j, 1) * self.agent_dt
        (x_k, p_k), (x_j, p_j) = seen[k], seen[j]
        return x_k, p_k, (x_k - x_j) / span, (p_k - p_j) / span

    @abc.abstractmethod
    def _intent(self, mem: _Memory, x_now: np.ndarray, x_hat: np.ndarray, p_hat: np.ndarray,
                v_target: np.ndarray) -> np.ndarray:  # fmt: skip
        """Intended hand position (task frame) from the predicted EE and target."""

    def _clamp(self, intent: np.ndarray, x_now: np.ndarray) -> np.ndarray:
        """Keep the intent within one hand reach of the hand (no wind-up past it)."""
        offset = intent - x_now
        norm = float(np.linalg.norm(offset))
        return intent if norm <= self.hand_reach else x_now + offset * (self.hand_reach / norm)


class TargetFollowingOperator(ScriptedOperator):
    """Tracks a moving target (paper IV-C): delayed, partly predictive, crossover-like.

    The intended hand position integrates the predicted target velocity (the
    anticipated part of the motion) plus ω_c times the seen error between
    the predicted target and the predicted EE -- McRuer's crossover model,
    an integrator around the loop -- clamped to one hand reach from the hand.
    """

    task = "target_following"

    def _intent(self, mem, x_now, x_hat, p_hat, v_target):  # noqa: D102
        p = self.profile
        velocity = p.prediction_gain * v_target + p.crossover * (p_hat - x_hat)
        mem.intent = self._clamp(mem.intent + self.agent_dt * velocity, x_now)
        mem.intended_velocity = p.prediction_gain * v_target
        return mem.intent


class TeachingOperator(ScriptedOperator):
    """Leads the handle along a shape it knows: kinesthetic teaching (paper Sec. II-A).

    A person demonstrating a curve moves the hand along the path they see
    and plan rather than chasing an error: the intended hand position is the
    point to demonstrate as the person sees it (delayed, the delay partly
    compensated by extrapolation), and the arm impedance drags the
    gravity-compensated robot along. There is no error feedback: a slow
    integral of the seen EE error, tried first, made the robot's
    anisotropic inertia and friction ring (deviations from the shape of up
    to 19 mm on the 10 cm arc, against 5 mm without it). Tremor, motor
    noise, perception noise and the drift of the intent stay in the
    recording, as in a real demonstration.
    """

    task = "teaching"

    def _intent(self, mem, x_now, x_hat, p_hat, v_target):  # noqa: D102
        mem.intended_velocity = v_target
        return self._clamp(p_hat, x_now)


class CenterReachingOperator(ScriptedOperator):
    """Repeated reaches from the curve to the arc's centre (the env's goal) and back (paper IV-B).

    Cycle: hold on the curve, minimum-jerk reach to the goal (the centre
    shown in the observation), hold there, reach back to the start point;
    hold durations vary ±30 %. A reach is re-planned every
    ``replan_period`` from the predicted EE state to its end point over the
    remaining time (min-jerk with the current velocity, ending at rest).
    The person closes the loop on what it sees: an integral of the seen
    position error (gain ω_c) is added to the planned position, so the EE
    really reaches the centre against the fixture's spring -- an open-loop
    arm impedance would stop at the equilibrium and never visit the EDS.
    """

    task = "center_reaching"

    def _intent(self, mem, x_now, x_hat, p_hat, v_target):  # noqa: D102
        p, dt = self.profile, self.agent_dt
        goal, home = p_hat, mem.start
        if mem.t >= mem.phase_end:
            mem.phase = (mem.phase + 1) % 4 if mem.phase_end > 0 else 0
            reach = mem.phase in (1, 3)
            length = p.reach_duration if reach else p.hold_duration * mem.rng.uniform(0.7, 1.3)
            mem.phase_end = mem.t + (1.0 if mem.phase_end == 0 else length)
            mem.plan, mem.next_replan = None, mem.t
        end = goal if mem.phase in (1, 2) else home
        if mem.phase in (1, 3):
            if mem.t >= mem.next_replan:
                remaining = max(mem.phase_end - mem.t, p.replan_period)
                mem.plan = (mem.t, remaining, *_min_jerk_coefficients(x_hat, mem.v_seen, end, remaining))
                mem.next_replan = mem.t + p.replan_period
            desired = _min_jerk_eval(mem.plan, mem.t + dt)
            mem.intended_velocity = _min_jerk_velocity(mem.plan, mem.t + dt)
        else:
            desired = end
            mem.intended_velocity = np.zeros(3)
        mem.integral = mem.integral + dt * p.crossover * (desired - x_hat)
        norm = float(np.linalg.norm(mem.integral))
        if norm > self.hand_reach:  # anti-windup
            mem.integral *= self.hand_reach / norm
        return self._clamp(desired + mem.integral, x_now)


def _min_jerk_coefficients(x0: np.ndarray, v0: np.ndarray, x1: np.ndarray, duration: float) -> tuple:
    """Quintic from (x0, v0, a0 = 0) to (x1, 0, 0) in ``duration``: (x0, v0, c3, c4, c5)."""
    T = duration
    m = np.array([[T**3, T**4, T**5], [3 * T**2, 4 * T**3, 5 * T**4], [6 * T, 12 * T**2, 20 * T**3]])
    rhs = np.vstack([x1 - x0 - v0 * T, -v0, np.zeros(3)])
    c3, c4, c5 = np.linalg.solve(m, rhs)
    return x0.copy(), np.asarray(v0, dtype=float).copy(), c3, c4, c5


def _min_jerk_eval(plan: tuple, t: float) -> np.ndarray:
    t0, duration, x0, v0, c3, c4, c5 = plan
    tau = min(max(t - t0, 0.0), duration)
    return x0 + v0 * tau + c3 * tau**3 + c4 * tau**4 + c5 * tau**5


def _min_jerk_velocity(plan: tuple, t: float) -> np.ndarray:
    t0, duration, x0, v0, c3, c4, c5 = plan
    tau = min(max(t - t0, 0.0), duration)
    return v0 + 3 * c3 * tau**2 + 4 * c4 * tau**3 + 5 * c5 * tau**4


def operator_class(task: str) -> type[ScriptedOperator]:
    """The scripted operator class a registered task names (:attr:`vf_envs.envs.Task.operator`, ``module:Class``)."""
    spec = type(make_task(task)).operator
    if not spec:
        raise VFError(f"task {task!r} names no scripted operator (set its Task.operator to 'module:Class')")
    module, _, name = spec.partition(":")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as exc:
        raise VFError(f"task {task!r}: its operator {spec!r} cannot be imported ({exc})") from exc
    if not (isinstance(cls, type) and issubclass(cls, ScriptedOperator)):
        raise VFError(f"task {task!r}: its operator {spec!r} is not a ScriptedOperator subclass")
    return cls


def make_scripted_operator(task: str, profile: OperatorProfile, *, agent_dt: float = 0.02, hand_reach: float = 0.1,
                           seed: int | None = 0) -> ScriptedOperator:  # fmt: skip
    """The scripted operator that performs ``task`` (any registered task that names one)."""
    return operator_class(task)(profile, agent_dt=agent_dt, hand_reach=hand_reach, seed=seed)
