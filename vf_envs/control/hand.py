"""The operator's hand as seen by the robot: arm impedance around an intent.

Every physics tick the intended hand position x_i (set by the operator's
action, held between actions) is smoothed into a hand trajectory x_h by a
critically damped second-order filter of bandwidth ``bandwidth`` -- the
arm cannot jump -- and the arm endpoint impedance couples it to the handle:

    F_h = K_h (x_h - x) + B_h (ẋ_h - ẋ)                         (DESIGN §1)

saturated at ``max_force`` (norm) and rate-limited at ``max_force_rate``,
so the interaction force stays continuous at the physics rate even though
the operator acts at 50 Hz. In ``"force"`` mode the action is a force,
first-order low-pass filtered at ``bandwidth``, then saturated and
rate-limited the same way.

Default impedance: K_h = 300 N/m (relaxed arm ≈ 135 N/m, van Beek et al.
2015; a grip holding a handle is stiffer), B_h = 0.05 K_h s (Selen et al.
2009). The hand mass is not here: it is added to the handle body in the
simulation (its weight carried by the person, its inertia felt by the
robot through the F/T sensor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from vf_envs._validation import nonnegative_float, positive_float

__all__ = ["ArmImpedance", "HumanHand"]


@dataclass(frozen=True)
class ArmImpedance:
    """Physical parameters of the operator's arm at the handle.

    Attributes:
        stiffness: K_h [N/m], > 0.
        damping: B_h [N s/m]; default 0.05·K_h.
        mass: hand mass moving with the handle [kg], >= 0.
        bandwidth: smoothing of the intent (or of the force command) [Hz].
        max_force_rate: limit of |dF_h/dt| per axis [N/s].

    The saturation of |F_h| belongs to the task set-up (the environment's
    ``max_force``) and is passed to :class:`HumanHand`.
    """

    stiffness: float = 300.0
    damping: float | None = None
    mass: float = 1.0
    bandwidth: float = 4.0
    max_force_rate: float = 400.0

    def __post_init__(self) -> None:
        positive_float("stiffness", self.stiffness)
        if self.damping is None:
            object.__setattr__(self, "damping", 0.05 * float(self.stiffness))
        nonnegative_float("damping", self.damping)
        nonnegative_float("mass", self.mass)
        positive_float("bandwidth", self.bandwidth)
        positive_float("max_force_rate", self.max_force_rate)


class HumanHand:
    """Hand state and force, advanced once per physics tick."""

    def __init__(self, arm: ArmImpedance, dt: float, max_force: float = 40.0, mode: str = "hand") -> None:
        self.arm = arm
        self.dt = positive_float("dt", dt)
        self.max_force = positive_float("max_force", max_force)
        self.mode = mode
        self._omega = 2.0 * np.pi * arm.bandwidth
        #: Rows: hand position x_h, velocity ẋ_h, filtered force command, force F_h.
        self.state = np.zeros((4, 3))
        self._previous = np.zeros(3)

    @property
    def position(self) -> np.ndarray:
        """x_h [m] (view)."""
        return self.state[0]

    @property
    def velocity(self) -> np.ndarray:
        """ẋ_h [m/s] (view)."""
        return self.state[1]

    @property
    def force(self) -> np.ndarray:
        """F_h of the last step [N] (view)."""
        return self.state[3]

    def reset(self, position: np.ndarray) -> None:
        """Hand at ``position``, at rest, no force."""
        self.state[:] = 0.0
        self.state[0] = position
        self._previous = np.zeros(3)

    def step(self, command: np.ndarray, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """Advance one tick; return the force on the handle F_h (3,) [N].

        Args:
            command: intended hand position [m] ("hand" mode) or force [N]
                ("force" mode).
            x, xdot: handle position and velocity [m, m/s].
        """
        arm = self.arm
        _step(self.mode == "hand", self._omega, self.dt, arm.stiffness, arm.damping, self.max_force,
              arm.max_force_rate, command, x, xdot, self.state)  # fmt: skip
        return self.state[3]

    def step_applied(
        self,
        command: np.ndarray,
        x: np.ndarray,
        xdot: np.ndarray,
        support: np.ndarray,
        lever: np.ndarray,
        wrench: np.ndarray,
        stats: np.ndarray,
    ) -> None:
        """:meth:`step`, then the wrench on the handle body, in one compiled call.

        ``wrench`` (6,) receives [F_h + support; lever × (F_h + support)], the
        body wrench of a force at ``lever`` from the body's centre of mass
        (``support``: the weight of the hand, carried by the person);
        ``stats`` accumulates [|F_h|², |ΔF_h|/dt].
        """
        arm = self.arm
        _step(self.mode == "hand", self._omega, self.dt, arm.stiffness, arm.damping, self.max_force,
              arm.max_force_rate, command, x, xdot, self.state)  # fmt: skip
        _wrench(self.state[3], self._previous, support, lever, self.dt, wrench, stats)


@nb.njit(cache=True, nogil=True)
def _step(hand_mode, w, dt, stiffness, damping, max_force, max_rate, command, x, xdot, state):  # pragma: no cover
    """In place: intent filter (or force low-pass), impedance, saturation, rate limit."""
    pos, vel, filt, force = state[0], state[1], state[2], state[3]
    raw = np.empty(3)
    if hand_mode:
        for i in range(3):
            acc = w * w * (command[i] - pos[i]) - 2.0 * w * vel[i]
            vel[i] += acc * dt
            pos[i] += vel[i] * dt
            raw[i] = stiffness * (pos[i] - x[i]) + damping * (vel[i] - xdot[i])
    else:
        alpha = 1.0 - np.exp(-w * dt)
        for i in range(3):
            filt[i] += alpha * (command[i] - filt[i])
            raw[i] = filt[i]
    norm = np.sqrt(raw[0] * raw[0] + raw[1] * raw[1] + raw[2] * raw[2])
    scale = max_force / norm if norm > max_force else 1.0
    step = max_rate * dt
    for i in range(3):
        change = raw[i] * scale - force[i]
        if change > step:
            change = step
        elif change < -step:
            change = -step
        force[i] += change


@nb.njit(cache=True, nogil=True)
def _wrench(force, previous, support, lever, dt, wrench, stats):  # pragma: no cover - compiled
    fx, fy, fz = force[0] + support[0], force[1] + support[1], force[2] + support[2]
    wrench[0], wrench[1], wrench[2] = fx, fy, fz
    wrench[3] = lever[1] * fz - lever[2] * fy
    wrench[4] = lever[2] * fx - lever[0] * fz
    wrench[5] = lever[0] * fy - lever[1] * fx
    d2 = 0.0
    f2 = 0.0
    for i in range(3):
        f2 += force[i] * force[i]
        d2 += (force[i] - previous[i]) ** 2
        previous[i] = force[i]
    stats[0] += f2
    stats[1] += np.sqrt(d2) / dt
