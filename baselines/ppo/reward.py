"""A person's motor costs, the training reward beside the task's error (Flash & Hogan 1985)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from baselines.ppo.config import _check_fields
from vf_envs import VFError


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
