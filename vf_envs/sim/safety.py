"""The Panda's safety limits, checked every physics tick: a run that crosses one ends in a *safety stop*.

A real Panda stops a motion (its "reflex") when the robot leaves the limits
Franka documents (Franka Emika, *Robot and interface specifications*,
"Limits for Panda", frankaemika/docs ``source/control_parameters.rst`` and
``control-parameters-joint-panda.csv``; the same numbers are libfranka's
``rate_limiting.h`` for the Panda, 0.8-0.9) or when the external torques or
forces it estimates pass the collision thresholds the user sets
(``franka::Robot::setCollisionBehavior``). The errors libfranka reports for
a motion under torque control (``franka::Errors``) name what stops it:

================================  ===========================================  =======================
limit                             value (Panda)                                libfranka error
================================  ===========================================  =======================
``joint_position``                q_min, q_max per joint [rad] (the table)     joint_position_limits_violation
``joint_velocity``                2.175 (joints 1-4), 2.61 (5-7) [rad/s]       joint_velocity_violation
``translational_velocity``        1.7 m/s of the EE                            cartesian_velocity_violation
``rotational_velocity``           2.5 rad/s of the EE                          cartesian_velocity_violation
``joint_collision``               |τ_ext| per joint [N m], user-set            joint_reflex
``cartesian_collision``           |F_ext| per axis [N], user-set               cartesian_reflex
``joint_acceleration``            15, 7.5, 10, 12.5, 15, 20, 20 [rad/s²]        (motion generators)
``joint_jerk``                    7500, 3750, 5000, 6250, 7500, 10⁴, 10⁴ [rad/s³]  (motion generators)
``torque_rate``                   1000 N m/s of the commanded torque           controller_torque_discontinuity
================================  ===========================================  =======================

:meth:`SafetyLimits.panda` (``safety="panda"``, the envs' default) checks
the first six. The collision thresholds are those libfranka's own
torque-controlled example (``examples/cartesian_impedance_control.cpp``)
sets, 100 N m per joint and 100 N per axis: a guiding hand is an external
force, and the 10-20 N of libfranka's motion examples would stop a person
pushing firmly. The last three are documented limits too, but not reflexes
of a robot under torque control: the acceleration and jerk limits are the
*necessary conditions of a commanded trajectory* of Franka's joint and
Cartesian motion generators (the paper's controller sends torques), and the
torque rate is a necessary condition of the torque interface that libfranka
enforces by rate limiting the command (``Robot::control(..., limit_rate)``,
on by default up to 0.9), not by stopping. Give them to
:class:`SafetyLimits` to check them anyway; ``docs/design.md`` §7.2 has the
values the simulated runs reach.

A limit is *crossed* when a value's magnitude exceeds it (joint positions:
when it leaves [q_min, q_max]). The check (:func:`check_limits`) runs in the
compiled tick loop at every physics tick, on the state at the start of the
tick: joint positions and velocities, the joint accelerations of the last
integration step (and their rate: jerk), the EE's linear and angular
velocity, the torques of the operator's force on the handle at the EE
(τ_ext = J_pᵀ F_h) and that force, and the commanded torques' rate.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs.errors import VFError

__all__ = ["LIMITS", "SAFETY_CHOICES", "SafetyLimits", "SafetyLoop", "SafetyStop", "check_limits", "safety_limits",
           "safety_loop", "stop_from"]

#: The checked quantities, in the order of the packed rows of :meth:`SafetyLimits.as_array` (the codes of a stop).
LIMITS = ("joint_position", "joint_velocity", "joint_acceleration", "joint_jerk", "torque_rate",
          "translational_velocity", "rotational_velocity", "joint_collision", "cartesian_collision")  # fmt: skip
_UNITS = {"joint_position": "rad", "joint_velocity": "rad/s", "joint_acceleration": "rad/s²", "joint_jerk": "rad/s³",
          "torque_rate": "N m/s", "translational_velocity": "m/s", "rotational_velocity": "rad/s",
          "joint_collision": "N m", "cartesian_collision": "N"}  # fmt: skip
#: ``safety=`` choices by name: Franka's Panda limits, or none (for research on what happens beyond them).
SAFETY_CHOICES = ("panda", "off")

_Q_MIN = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
_Q_MAX = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
_QD_MAX = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)
_QDD_MAX = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
_QDDD_MAX = (7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0)


def _joint_values(name: str, value: Any, allow_none: bool = True) -> tuple[float, ...] | None:
    if value is None and allow_none:
        return None
    arr = np.asarray(value, dtype=np.float64) if not isinstance(value, (str, bytes)) else np.array([np.nan])
    if arr.ndim == 0:
        arr = np.full(7, float(arr))
    if arr.shape != (7,) or not np.all(arr > 0) or not np.all(np.isfinite(arr)):
        raise VFError(f"{name} must be a positive finite number or 7 of them (one per joint), got {value!r}")
    return tuple(float(v) for v in arr)


def _scalar(name: str, value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not np.isfinite(value) \
            or value <= 0:  # fmt: skip
        raise VFError(f"{name} must be a positive finite number or None, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class SafetyLimits:
    """The limits a run is stopped at; None: not checked. Units: rad, s, m, N, N m (see the module docstring).

    Attributes:
        joint_position_min: q_min per joint [rad].
        joint_position_max: q_max per joint [rad].
        joint_velocity: |q̇| per joint [rad/s].
        joint_acceleration: |q̈| per joint [rad/s²] (not a reflex under torque control).
        joint_jerk: |q⃛| per joint [rad/s³] (likewise).
        torque_rate: |τ̇_d| of the commanded torques [N m/s] (libfranka rate-limits it instead).
        translational_velocity: the EE's speed [m/s].
        rotational_velocity: the EE's angular speed [rad/s].
        joint_collision: |τ_ext| per joint [N m] (the user's collision threshold).
        cartesian_collision: |F_ext| per axis at the EE [N] (likewise).
    """

    joint_position_min: tuple[float, ...] | None = _Q_MIN
    joint_position_max: tuple[float, ...] | None = _Q_MAX
    joint_velocity: tuple[float, ...] | float | None = _QD_MAX
    joint_acceleration: tuple[float, ...] | float | None = None
    joint_jerk: tuple[float, ...] | float | None = None
    torque_rate: tuple[float, ...] | float | None = None
    translational_velocity: float | None = 1.7
    rotational_velocity: float | None = 2.5
    joint_collision: tuple[float, ...] | float | None = 100.0
    cartesian_collision: float | None = 100.0

    def __post_init__(self) -> None:
        lo, hi = self.joint_position_min, self.joint_position_max
        if (lo is None) != (hi is None):
            raise VFError("give both joint_position_min and joint_position_max, or neither")
        if lo is not None:
            lo_a, hi_a = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
            if lo_a.shape != (7,) or hi_a.shape != (7,) or not np.all(np.isfinite(lo_a)) or not np.all(hi_a > lo_a):
                raise VFError(f"joint_position_min and joint_position_max must be 7 finite values each with min < max, "
                              f"got {lo!r} and {hi!r}")  # fmt: skip
            object.__setattr__(self, "joint_position_min", tuple(map(float, lo_a)))
            object.__setattr__(self, "joint_position_max", tuple(map(float, hi_a)))
        for name in ("joint_velocity", "joint_acceleration", "joint_jerk", "torque_rate", "joint_collision"):
            object.__setattr__(self, name, _joint_values(name, getattr(self, name)))
        for name in ("translational_velocity", "rotational_velocity", "cartesian_collision"):
            object.__setattr__(self, name, _scalar(name, getattr(self, name)))

    @classmethod
    def panda(cls) -> SafetyLimits:
        """The reflexes of a Panda under torque control (the module docstring's first six)."""
        return cls()

    @classmethod
    def documented(cls) -> SafetyLimits:
        """Every documented Panda limit, the motion generators' acceleration and jerk and the torque rate too."""
        return cls(joint_acceleration=_QDD_MAX, joint_jerk=_QDDD_MAX, torque_rate=1000.0)

    def as_array(self) -> np.ndarray:
        """(len(LIMITS) + 1, 7) float64: one row per limit of :data:`LIMITS` (+inf where unchecked), q_min last."""
        out = np.full((len(LIMITS) + 1, 7), np.inf)
        rows = {name: getattr(self, name) for name in LIMITS[1:]}
        if self.joint_position_max is not None:
            out[0], out[-1] = self.joint_position_max, self.joint_position_min
        else:
            out[-1] = -np.inf
        for i, name in enumerate(LIMITS[1:], start=1):
            value = rows[name]
            if value is not None:
                out[i] = value
        return out

    @property
    def checked(self) -> tuple[str, ...]:
        """The names of the limits that are checked."""
        return tuple(n for n in LIMITS if getattr(self, "joint_position_max" if n == "joint_position" else n) is not None)


@dataclass(frozen=True)
class SafetyStop:
    """What stopped a run: the limit, the joint (None for an EE quantity), the value, the threshold, the time."""

    limit: str
    joint: int | None
    value: float
    threshold: float
    time: float

    def as_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def __str__(self) -> str:
        where = f"joint {self.joint}" if self.joint is not None else "the end effector"
        unit = _UNITS[self.limit]
        return (f"safety stop: {self.limit.replace('_', ' ')} of {where} {self.value:.4g} {unit} beyond "
                f"{self.threshold:.4g} {unit} at t = {self.time:.3f} s")  # fmt: skip


def safety_limits(value: Any) -> SafetyLimits | None:
    """``safety=`` of an env: "panda", "off", a :class:`SafetyLimits` or a mapping of its fields; None for "off"."""
    if isinstance(value, SafetyLimits):
        return value
    if isinstance(value, str):
        if value == "panda":
            return SafetyLimits.panda()
        if value == "off":
            return None
    elif isinstance(value, Mapping):
        unknown = sorted(set(map(str, value)) - {f.name for f in dataclasses.fields(SafetyLimits)})
        if unknown:
            raise VFError(f"unknown safety limit(s) {', '.join(unknown)}; valid: "
                          f"{', '.join(f.name for f in dataclasses.fields(SafetyLimits))}")  # fmt: skip
        return SafetyLimits(**value)
    raise VFError(f"safety must be one of {', '.join(SAFETY_CHOICES)}, a SafetyLimits or a mapping of its fields, "
                  f"got {value!r}")  # fmt: skip


class SafetyLoop(NamedTuple):
    """The safety monitor's limits and state in the env's compiled tick loop (:func:`safety_loop`)."""

    on: bool  #: the limits are checked
    limits: np.ndarray  #: :meth:`SafetyLimits.as_array`
    state: np.ndarray  #: (2, 7) the last tick's joint accelerations and the last control tick's torques
    out: np.ndarray  #: (4,) the report of the limit crossed (:func:`stop_from`)
    steps: np.ndarray  #: (1,) int64: integration steps since the reset

    def reset(self) -> None:
        """At the start of an episode: no step taken, no acceleration or torque before."""
        self.state[:] = 0.0
        self.out[:] = 0.0
        self.steps[0] = 0

    def stop(self, time: float) -> SafetyStop:
        """The stop the last check reported (:func:`stop_from`)."""
        return stop_from(self.out, time)


def safety_loop(limits: SafetyLimits | None) -> SafetyLoop:
    """The monitor of ``limits`` (None: none) for the env's compiled tick loop."""
    table = limits.as_array() if limits is not None else np.zeros((len(LIMITS) + 1, 7))
    return SafetyLoop(limits is not None, table, np.zeros((2, 7)), np.zeros(4), np.zeros(1, dtype=np.int64))


def stop_from(out: np.ndarray, time: float) -> SafetyStop:
    """The :class:`SafetyStop` of :func:`check_limits`' output row ``out`` (code, joint or -1, value, threshold)."""
    code, joint = int(out[0]), int(out[1])
    return SafetyStop(LIMITS[code], joint + 1 if joint >= 0 else None, float(out[2]), float(out[3]), float(time))


@kernel
def _crossed(out, code, joint, value, threshold):  # pragma: no cover - compiled
    out[0], out[1], out[2], out[3] = code, joint, value, threshold
    return True


@kernel
def check_limits(limits, steps, q, qd, qdd, qdd_last, tau, tau_last, v, w, force, jac_p, dt, control_dt,
                 out):  # pragma: no cover - compiled  # fmt: skip
    """Check every limit; on the first one crossed write (code, joint or -1, value, threshold) to ``out``, return True.

    ``limits``: :meth:`SafetyLimits.as_array`; ``steps``: integration steps since the reset (the acceleration is
    checked after one, the jerk and the torque rate after two); ``q``, ``qd``, ``qdd``: the joints' state and the
    acceleration of the last step, ``qdd_last`` the one before (jerk = (qdd - qdd_last)/dt); ``tau``, ``tau_last``:
    the commanded torques of the last control tick and of the one before (their rate over ``control_dt``); ``v``,
    ``w``: the EE's linear and angular velocity; ``force``: the operator's force on the handle at the EE and
    ``jac_p`` (3, n) the EE's position Jacobian (τ_ext = J_pᵀ F).
    """
    n = q.shape[0]
    low = limits.shape[0] - 1
    for j in range(n):
        if q[j] > limits[0, j]:
            return _crossed(out, 0, j, q[j], limits[0, j])
        if q[j] < limits[low, j]:
            return _crossed(out, 0, j, q[j], limits[low, j])
    for j in range(n):
        if abs(qd[j]) > limits[1, j]:
            return _crossed(out, 1, j, qd[j], limits[1, j])
        if steps >= 1 and abs(qdd[j]) > limits[2, j]:
            return _crossed(out, 2, j, qdd[j], limits[2, j])
        if steps >= 2:
            jerk = (qdd[j] - qdd_last[j]) / dt
            if abs(jerk) > limits[3, j]:
                return _crossed(out, 3, j, jerk, limits[3, j])
            rate = (tau[j] - tau_last[j]) / control_dt
            if abs(rate) > limits[4, j]:
                return _crossed(out, 4, j, rate, limits[4, j])
    speed = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if speed > limits[5, 0]:
        return _crossed(out, 5, -1, speed, limits[5, 0])
    spin = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if spin > limits[6, 0]:
        return _crossed(out, 6, -1, spin, limits[6, 0])
    for j in range(n):
        tau_ext = jac_p[0, j] * force[0] + jac_p[1, j] * force[1] + jac_p[2, j] * force[2]
        if abs(tau_ext) > limits[7, j]:
            return _crossed(out, 7, j, tau_ext, limits[7, j])
    for i in range(3):
        if abs(force[i]) > limits[8, 0]:
            return _crossed(out, 8, -1, force[i], limits[8, 0])
    return False
