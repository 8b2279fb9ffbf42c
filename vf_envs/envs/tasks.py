"""Tasks of the paper as small objects used by the one environment class.

A task names its default curve, where an episode starts on it, the target
(or goal) point at each instant, and when an episode counts as a success.
Adding a task is one new class here and one ``register`` call.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from vf_envs._validation import positive_float
from vf_envs.curves import Curve, library
from vf_envs.errors import VFError

__all__ = ["TASKS", "CenterReachingTask", "Task", "TargetFollowingTask", "make_task"]


@dataclass(frozen=True)
class Task(abc.ABC):
    """What the operator has to do on the curve.

    Attributes:
        duration: nominal episode length [s] (the registered step limit).
    """

    name = ""
    #: Whether :meth:`target` depends on time (else it is computed once per episode).
    moving_target = True
    duration: float = 60.0

    @abc.abstractmethod
    def default_curve(self) -> Curve:
        """The curve used when the environment is given none."""

    @abc.abstractmethod
    def start_phase(self, curve: Curve) -> float:
        """Phase s0 [m] at which the EE starts (on the curve)."""

    @abc.abstractmethod
    def target(self, curve: Curve, t: float) -> np.ndarray:
        """Target (or goal) position at time ``t`` [s] (3,) [m]."""

    @abc.abstractmethod
    def is_success(self, mean_error: float, min_error: float) -> bool:
        """Success from the mean and the smallest per-step tracking error so far [m] (NaN before the first step)."""


@dataclass(frozen=True)
class CenterReachingTask(Task):
    """Move the EE from the curve to the osculating centre of a chosen point (IV-B).

    The goal is the centre of the osculating circle at ``goal_fraction``·L
    (on the library arc: its centre, an exact EDS). The episode starts on
    the curve at that point. Success: the EE came within ``success_radius``
    of the goal at least once.

    Attributes:
        goal_fraction: position of the chosen point along the curve, in (0, 1).
        success_radius: [m].
    """

    name = "center_reaching"
    moving_target = False
    duration: float = 60.0
    goal_fraction: float = 0.5
    success_radius: float = 0.005

    def __post_init__(self) -> None:
        positive_float("duration", self.duration)
        if not 0.0 < self.goal_fraction < 1.0:
            raise VFError(f"goal_fraction must lie in (0, 1), got {self.goal_fraction}")
        positive_float("success_radius", self.success_radius)

    def default_curve(self) -> Curve:
        return library.arc()

    def start_phase(self, curve: Curve) -> float:
        return self.goal_fraction * curve.length

    def target(self, curve: Curve, t: float) -> np.ndarray:
        centre = curve.osculating_center(self.goal_fraction * curve.length)
        if not np.isfinite(centre).all():
            raise VFError("center reaching needs a curved point: the chosen point of this curve is straight")
        return centre

    def is_success(self, mean_error: float, min_error: float) -> bool:
        return bool(min_error <= self.success_radius)


@dataclass(frozen=True)
class TargetFollowingTask(Task):
    """Keep the EE on a target moving along the curve at constant speed (IV-C).

    The target runs from s = 0 to L in ``duration`` seconds (3.5 m in 50 s:
    7 cm/s on the default path) and stops at the end. The episode starts at
    s = 0. Success: mean tracking error <= ``success_error``.

    Attributes:
        success_error: [m].
    """

    name = "target_following"
    duration: float = 50.0
    success_error: float = 0.04

    def __post_init__(self) -> None:
        positive_float("duration", self.duration)
        positive_float("success_error", self.success_error)

    def default_curve(self) -> Curve:
        return library.monitor_path()

    def start_phase(self, curve: Curve) -> float:
        return 0.0

    def target(self, curve: Curve, t: float) -> np.ndarray:
        return curve.position(min(max(t, 0.0) / self.duration, 1.0) * curve.length)

    def is_success(self, mean_error: float, min_error: float) -> bool:
        return bool(mean_error <= self.success_error)


TASKS: dict[str, type[Task]] = {"center_reaching": CenterReachingTask, "target_following": TargetFollowingTask}


def make_task(task: str | Task) -> Task:
    """A task instance from a name or an instance."""
    if isinstance(task, Task):
        return task
    if task not in TASKS:
        raise VFError(f"unknown task {task!r}; available: {', '.join(TASKS)}")
    return TASKS[task]()
