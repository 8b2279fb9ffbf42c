"""Tasks: what the operator does on the curve, and everything the suite knows about it.

A task names its default curve, where an episode starts on it, the target
(or goal) point at each instant, when an episode counts as a success, its
duration (and so the registered step limit), the LQT weights it uses, the
updaters the comparison runs on it, the metrics the runner computes from a
run's log, and the scripted operator that performs it. Adding a task is one
file: subclass :class:`Task` and pass it to :func:`vf_envs.register_task`,
which registers ``vf_envs/<env_name>-v1`` with Gymnasium (docs/design.md §4).
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from vf_envs._validation import bounded_float, choice, finite_float, nonnegative_float, positive_float
from vf_envs.curves import Curve, library
from vf_envs.curves.geometry import equidistant_point
from vf_envs.curves.synthetic import demonstration_progress
from vf_envs.envs import task_metrics
from vf_envs.errors import VFError

__all__ = ["GOALS", "TASKS", "CenterReachingTask", "Task", "TargetFollowingTask", "TeachingTask", "add_task",
           "make_task"]  # fmt: skip


@dataclass(frozen=True)
class Task(abc.ABC):
    """What the operator has to do on the curve.

    Attributes:
        duration: nominal episode length [s] (the registered step limit at the default 20 ms agent step).
    """

    #: Registry name (lower case), e.g. "center_reaching".
    name: ClassVar[str] = ""
    #: The Gymnasium id is ``vf_envs/<env_name>-v1``.
    env_name: ClassVar[str] = ""
    #: Whether :meth:`target` depends on time (else it is computed once per episode).
    moving_target: ClassVar[bool] = True
    #: Name (:func:`vf_envs.curves.library.make_curve`) of the curve used when the env is given none.
    default_curve_name: ClassVar[str] = ""
    #: Options of the LQT updater on this task (its weights; :data:`vf_envs.phase.lqt.PRESETS`).
    lqt_options: ClassVar[Mapping[str, Any]] = {}
    #: The updaters the comparison (``vf-report``) runs on this task.
    updaters: ClassVar[tuple[str, ...]] = ("gn", "lqt", "vm", "gc")
    #: ``module:Class`` of the scripted operator that performs the task (``baselines.scripted``), or "".
    operator: ClassVar[str] = ""
    #: The camera the env renders from when given none (:data:`vf_envs.sim.panda.CAMERAS`): "face"
    #: looks at the curve's plane face-on, "oblique" 40° off it, beside the arm.
    camera: ClassVar[str] = "face"
    #: The fields the task's ``-v0`` env id sets: the task's earlier behaviour (:mod:`vf_envs.registration`).
    v0_fields: ClassVar[Mapping[str, Any]] = {}
    duration: float = 60.0
    #: The LQT's x over its window on this task, "hold" or "constant_velocity"; None: :attr:`lqt_options`'s.
    lqt_x_prediction: str | None = None

    def updater_options(self, updater: str) -> dict[str, Any]:
        """The options ``updater`` takes on this task: the LQT's weights and x prediction, nothing for the others."""
        if updater != "lqt":
            return {}
        extra = {} if self.lqt_x_prediction is None else {"x_prediction": self.lqt_x_prediction}
        return {**self.lqt_options, **extra}

    def default_curve(self) -> Curve:
        """The curve used when the environment is given none."""
        return library.make_curve(self.default_curve_name)

    def max_episode_steps(self, agent_dt: float = 0.02) -> int:
        """Agent steps of one episode of :attr:`duration`."""
        return max(1, round(self.duration / agent_dt))

    @abc.abstractmethod
    def start_phase(self, curve: Curve) -> float:
        """Phase s0 [m] at which the EE starts (on the curve)."""

    @abc.abstractmethod
    def target(self, curve: Curve, t: float) -> np.ndarray:
        """Target (or goal) position at time ``t`` [s] (3,) [m]."""

    @abc.abstractmethod
    def is_success(self, mean_error: float, min_error: float) -> bool:
        """Success from the mean and the smallest per-step tracking error so far [m] (NaN before the first step)."""

    def metrics(self, log: Mapping[str, np.ndarray], curve: Curve, dt: float, goal: np.ndarray) -> dict[str, float]:
        """Per-run metrics from a run's log (``x``, ``force``, ``target``, ``s``, ...; :mod:`.task_metrics`).

        The base gives ‖e‖ to the target and ‖F‖; tasks add their own.
        """
        return task_metrics.common_metrics(dict(log))


#: Values of ``CenterReachingTask.goal``.
GOALS = ("equidistant", "osculating")


@dataclass(frozen=True)
class CenterReachingTask(Task):
    """Move the EE from the curve to the centre of the arc and back (IV-B).

    The paper's goal is the centre of the osculating circle of a chosen point
    (``goal="osculating"``, at ``goal_fraction``·L). On a circular arc every
    point shares that centre, the most degenerate EDS there is; on a
    demonstrated arc the osculating centres spread along an evolute, and the
    chosen point's can lie centimetres from where the curve is equidistant
    (shipped ``demonstrated_arc``: the distances from its middle point's
    osculating centre to the curve span 31 mm, and the arc's nearest point
    to it is always an end). The default ``goal="equidistant"`` is the point
    of the arc's plane whose distances to the curve vary least
    (:func:`vf_envs.curves.geometry.equidistant_point`; 7 mm on the
    demonstrated arc, 4 mm from the centre of the arc that was
    demonstrated; identical to the osculating centre on a circle), so that
    the task probes the EDS whatever the curve (docs/design.md §7.6). The
    default curve is a demonstration of the 10 cm arc
    (``demonstrated_arc``), as in the paper. The episode starts on the curve
    at ``goal_fraction``·L. Success: the EE came within ``success_radius`` of
    the goal at least once.

    Attributes:
        goal: "equidistant" or "osculating".
        goal_fraction: the chosen point (start, and the osculating goal) along the curve, in (0, 1).
        success_radius: [m].
    """

    name = "center_reaching"
    env_name = "CenterReaching"
    moving_target = False
    default_curve_name = "demonstrated_arc"
    lqt_options = {"preset": "center_reaching"}
    updaters = ("gn", "lqt")
    operator = "baselines.scripted:CenterReachingOperator"
    camera = "oblique"  # face-on, the handle and the wrist above it would hide the goal and the arc
    duration: float = 60.0
    goal: str = "equidistant"
    goal_fraction: float = 0.5
    success_radius: float = 0.005

    def __post_init__(self) -> None:
        positive_float("duration", self.duration)
        choice("goal", self.goal, GOALS)
        if not 0.0 < finite_float("goal_fraction", self.goal_fraction) < 1.0:
            raise VFError(f"goal_fraction must lie in (0, 1), got {self.goal_fraction}")
        positive_float("success_radius", self.success_radius)

    def start_phase(self, curve: Curve) -> float:
        return self.goal_fraction * curve.length

    def target(self, curve: Curve, t: float) -> np.ndarray:
        if self.goal == "equidistant":
            return equidistant_point(curve).point.copy()
        centre = curve.osculating_center(self.goal_fraction * curve.length)
        if not np.isfinite(centre).all():
            raise VFError("center reaching needs a curved point: the chosen point of this curve is straight")
        return centre

    def is_success(self, mean_error: float, min_error: float) -> bool:
        return bool(min_error <= self.success_radius)

    def metrics(self, log: Mapping[str, np.ndarray], curve: Curve, dt: float, goal: np.ndarray) -> dict[str, float]:
        """‖e‖, ‖F‖ and :func:`~vf_envs.envs.task_metrics.reaching_metrics` (time near the goal, reaches, force rates)."""
        log = dict(log)
        return {**task_metrics.common_metrics(log), **task_metrics.reaching_metrics(log, dt, goal, curve)}


@dataclass(frozen=True)
class TargetFollowingTask(Task):
    """Keep the EE on a target moving along the curve at constant speed (IV-C).

    The target runs from s = 0 to L in ``duration`` seconds and stops at
    the end; on a closed curve (:attr:`Curve.closed`) it runs ``laps`` times
    round in that time. The default curve is a demonstration of the 3.5 m monitor path
    (``demonstrated_monitor_path``, 3.65 m: the user's path wobbles), so the
    target moves at 7.3 cm/s; on the exact ``monitor_path``, 7 cm/s. The episode starts at
    s = 0. Success: mean tracking error <= ``success_error``.

    Attributes:
        success_error: [m].
        laps: how many times the target goes round a closed curve in ``duration`` (1 on an open curve).
    """

    name = "target_following"
    env_name = "TargetFollowing"
    default_curve_name = "demonstrated_monitor_path"
    lqt_options = {"preset": "target_following"}
    v0_fields = {"lqt_x_prediction": "constant_velocity"}  # before v1 the task's LQT predicted x
    operator = "baselines.scripted:TargetFollowingOperator"
    camera = "face"  # the monitor path from the front
    duration: float = 50.0
    success_error: float = 0.04
    laps: float = 1.0

    def __post_init__(self) -> None:
        positive_float("duration", self.duration)
        positive_float("success_error", self.success_error)
        if not 0.0 < finite_float("laps", self.laps) <= MAX_LAPS:
            raise VFError(f"laps must lie in (0, {MAX_LAPS}], got {self.laps}")

    def start_phase(self, curve: Curve) -> float:
        return 0.0

    def target(self, curve: Curve, t: float) -> np.ndarray:
        if self.laps != 1.0 and not curve.closed:
            raise VFError(f"laps={self.laps:g} needs a closed curve (Curve.closed); this one is open: its target runs "
                          "once from s = 0 to L")  # fmt: skip
        return curve.position(min(max(t, 0.0) / self.duration, 1.0) * self.laps * curve.length)

    def is_success(self, mean_error: float, min_error: float) -> bool:
        return bool(mean_error <= self.success_error)

    def metrics(self, log: Mapping[str, np.ndarray], curve: Curve, dt: float, goal: np.ndarray) -> dict[str, float]:
        """‖e‖, ‖F‖ and :func:`~vf_envs.envs.task_metrics.following_metrics` (DSJ, holding force, phase lag)."""
        log = dict(log)
        return {**task_metrics.common_metrics(log), **task_metrics.following_metrics(log, curve, dt)}


#: The most laps target following's target may run round a closed curve in one episode.
MAX_LAPS = 1000.0

#: [m/s] the mean speeds of a demonstration (:class:`TeachingTask`); [s] its longest pause and rest at the end.
TEACHING_SPEED_RANGE = (1e-3, 1.0)
MAX_TEACHING_REST = 600.0


@dataclass(frozen=True)
class TeachingTask(Task):
    """Kinesthetic teaching: lead the handle along a shape with gravity compensation only (paper Sec. II-A).

    The paper obtains every fixture curve "by kinesthetic demonstration";
    this task is that session in simulation. The target runs along the
    curve from s = 0 to L as a person would demonstrate it
    (:func:`~vf_envs.curves.synthetic.demonstration_progress`: a smooth
    start and stop, a speed ripple, hesitations) at ``mean_speed`` on
    average, with a ``pause`` after the fraction ``pause_at`` of the moving
    time, then rests at the end for ``settle`` seconds. Use it with ``updater="gc"``; the recorded EE path is
    the demonstration (``baselines.demonstration.record_demonstration``).
    Success: mean tracking error <= ``success_error``.

    Attributes:
        mean_speed: average speed along the curve while moving [m/s].
        pause: the length of the stop [s].
        pause_at: when it happens, as a fraction of the moving time, in (0, 1).
        ripple: amplitude of the speed ripple (fraction of the path).
        settle: rest at the end [s].
        success_error: [m].
    """

    name = "teaching"
    updaters = ("gc",)
    duration: float = 0.0
    mean_speed: float = 0.05
    pause: float = 1.0
    pause_at: float = 0.35
    ripple: float = 0.03
    settle: float = 1.0
    success_error: float = 0.04

    def __post_init__(self) -> None:
        bounded_float("mean_speed", self.mean_speed, *TEACHING_SPEED_RANGE,
                      "m/s: from a slow, careful tracing to faster than a person leads a robot's handle")  # fmt: skip
        if not 0.0 < finite_float("pause_at", self.pause_at) < 1.0:
            raise VFError(f"pause_at must lie in (0, 1), got {self.pause_at}")
        for name in ("pause", "ripple", "settle", "duration"):
            nonnegative_float(name, getattr(self, name))
        for name in ("pause", "settle"):
            bounded_float(name, getattr(self, name), 0.0, MAX_TEACHING_REST, "s: a rest within a teaching session")
        positive_float("success_error", self.success_error)

    def default_curve(self) -> Curve:
        raise VFError("the teaching task needs the shape to demonstrate: pass curve=")

    def moving_time(self, curve: Curve) -> float:
        """Time spent moving along ``curve`` [s] (pause and settle excluded)."""
        return curve.length / self.mean_speed

    def total_time(self, curve: Curve) -> float:
        """The whole session on ``curve`` [s]."""
        return self.moving_time(curve) + self.pause + self.settle

    def start_phase(self, curve: Curve) -> float:
        return 0.0

    def target(self, curve: Curve, t: float) -> np.ndarray:
        moving = self.moving_time(curve)
        stop = self.pause_at * moving
        t = max(t, 0.0)
        t_move = t if t <= stop else max(stop, t - self.pause)
        tau = min(t_move / moving, 1.0)
        # Evaluate the profile on its own grid so that the running maximum is the same at every t.
        grid = np.linspace(0.0, 1.0, 2001)
        fraction = float(np.interp(tau, grid, demonstration_progress(grid, self.ripple)))
        return curve.position(fraction * curve.length)

    def is_success(self, mean_error: float, min_error: float) -> bool:
        return bool(mean_error <= self.success_error)


#: The registered tasks by name (:func:`vf_envs.register_task` adds to it).
TASKS: dict[str, type[Task]] = {}


def add_task(cls: type[Task]) -> type[Task]:
    """Put a Task subclass in :data:`TASKS` (checked); :func:`vf_envs.register_task` also registers its env id."""
    if not (isinstance(cls, type) and issubclass(cls, Task)) or getattr(cls, "__abstractmethods__", None):
        raise VFError(f"register_task needs a concrete Task subclass, got {cls!r}")
    if not cls.name or not cls.name.isidentifier() or cls.name != cls.name.lower():
        raise VFError(f"a task needs a lower-case identifier as its name, got {cls.name!r}")
    if not cls.env_name or not cls.env_name.isidentifier():
        raise VFError(f"task {cls.name!r} needs an env_name (the id is vf_envs/<env_name>-v1), got {cls.env_name!r}")
    from vf_envs.sim.panda import CAMERAS

    if cls.camera not in CAMERAS:
        raise VFError(f"task {cls.name!r}: camera must be one of {', '.join(CAMERAS)}, got {cls.camera!r}")
    if cls.name in TASKS and TASKS[cls.name] is not cls:
        raise VFError(f"task name {cls.name!r} is already registered to {TASKS[cls.name].__qualname__}")
    taken = {t.env_name: t for t in TASKS.values()}
    if cls.env_name in taken and taken[cls.env_name] is not cls:
        raise VFError(f"env_name {cls.env_name!r} is already used by task {taken[cls.env_name].name!r}")
    TASKS[cls.name] = cls
    return cls


for _builtin in (CenterReachingTask, TargetFollowingTask):
    add_task(_builtin)


def make_task(task: str | Task) -> Task:
    """A task instance from a registered name, or the instance itself."""
    if isinstance(task, Task):
        return task
    if not isinstance(task, str) or task not in TASKS:
        raise VFError(f"unknown task {task!r}; available: {', '.join(TASKS)}")
    return TASKS[task]()
