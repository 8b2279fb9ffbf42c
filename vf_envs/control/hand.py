"""The operator's hand as seen by the robot: arm impedance around an intent.

Every physics tick the intended hand position x_i (set by the operator's
action, held between actions) is smoothed into a hand trajectory x_h by a
critically damped second-order filter of bandwidth ``bandwidth`` -- the
arm cannot jump -- and the arm endpoint impedance couples it to the handle:

    F_h = K_h (x_h - x) + B_h (ẋ_h - ẋ)                         (docs/design.md §1)

saturated at ``max_force`` (norm) and rate-limited at ``max_force_rate``
(per axis), so the interaction force stays continuous at the physics rate
even though the operator acts at 50 Hz. (``bandwidth`` is the natural
frequency of that filter; its -3 dB point is ≈ 0.64 × bandwidth.) In ``"force"`` mode the action is a force,
first-order low-pass filtered at ``bandwidth``, then saturated and
rate-limited the same way.

Two physiological noises are added on top of the limited F_h (so the total
may exceed the limits by the noise), each per axis and driven by
white noise the caller supplies (so that it comes from the env's seeded
generator):

* physiological tremor, narrow-band around ``tremor_frequency`` (8-12 Hz),
  RMS ``tremor_amplitude`` (≈ 0.05-0.1 N; Elble 1996, docs/design.md §5) -- an AR(2)
  resonator of 4 Hz bandwidth;
* signal-dependent motor noise (Harris & Wolpert, Nature 1998): std
  ``force_noise`` · |F_h|, low-passed at ``bandwidth``.

Default impedance: K_h = 300 N/m (relaxed arm ≈ 135 N/m, van Beek et al.
2015; a grip holding a handle is stiffer), B_h = 0.05 K_h s (Selen et al.
2009). The hand mass is not applied here: the simulation adds it to the
handle body (its weight carried by the person, its inertia felt by the
robot through the F/T sensor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs._validation import nonnegative_float, positive_float

__all__ = ["NOISE_CHANNELS", "ArmImpedance", "HandLoop", "HumanHand", "hand_tick"]

#: White-noise inputs per tick: 3 for the tremor, 3 for the motor noise.
NOISE_CHANNELS = 6
_TREMOR_BANDWIDTH = 4.0  # [Hz], spread of 8-12 Hz tremor around its centre


@dataclass(frozen=True)
class ArmImpedance:
    """Physical parameters of the operator's arm at the handle.

    Attributes:
        stiffness: K_h [N/m], > 0.
        damping: B_h [N s/m]; default 0.05·K_h.
        mass: hand mass moving with the handle [kg], >= 0.
        bandwidth: smoothing of the intent (or of the force command) [Hz].
        max_force_rate: limit of |dF_h/dt| per axis [N/s].
        tremor_amplitude: RMS tremor force per axis [N], >= 0.
        tremor_frequency: centre frequency of the tremor [Hz].
        force_noise: signal-dependent noise, std as a fraction of |F_h|.

    The saturation of |F_h| belongs to the task set-up (the environment's
    ``max_force``) and is passed to :class:`HumanHand`.
    """

    stiffness: float = 300.0
    damping: float | None = None
    mass: float = 1.0
    bandwidth: float = 4.0
    max_force_rate: float = 400.0
    tremor_amplitude: float = 0.0
    tremor_frequency: float = 10.0
    force_noise: float = 0.0

    def __post_init__(self) -> None:
        positive_float("stiffness", self.stiffness)
        if self.damping is None:
            object.__setattr__(self, "damping", 0.05 * float(self.stiffness))
        nonnegative_float("damping", self.damping)
        nonnegative_float("mass", self.mass)
        positive_float("bandwidth", self.bandwidth)
        positive_float("max_force_rate", self.max_force_rate)
        nonnegative_float("tremor_amplitude", self.tremor_amplitude)
        positive_float("tremor_frequency", self.tremor_frequency)
        nonnegative_float("force_noise", self.force_noise)

    @property
    def noisy(self) -> bool:
        """Whether any noise channel is on."""
        return self.tremor_amplitude > 0.0 or self.force_noise > 0.0


class HandLoop(NamedTuple):
    """The hand's parameters and state in the env's compiled tick loop (:meth:`HumanHand.loop_state`)."""

    hand_mode: bool  #: the command is an intended position ("hand"), else a force ("force")
    omega: float  #: [rad/s] the intent filter's (or the force low-pass's) bandwidth
    dt: float  #: [s] the physics step
    stiffness: float  #: [N/m] the arm's impedance
    damping: float  #: [N s/m]
    max_force: float  #: [N] the force limit
    max_rate: float  #: [N/s] the force-rate limit
    noise: np.ndarray  #: (6,) the noise coefficients
    command: np.ndarray  #: (3,) :attr:`HumanHand.command`
    state: np.ndarray  #: (8, 3) :attr:`HumanHand.state`
    previous: np.ndarray  #: (3,) the last tick's noise-free force, for its rate
    support: np.ndarray  #: (3,) :attr:`HumanHand.support`
    stats: np.ndarray  #: (2,) :attr:`HumanHand.stats`


class HumanHand:
    """Hand state and force, advanced once per physics tick.

    ``gravity`` [m/s²]: the hand's weight on the handle, m_h g, is carried by
    the person (:attr:`support`).
    """

    def __init__(self, arm: ArmImpedance, dt: float, max_force: float = 40.0, mode: str = "hand",
                 gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)) -> None:  # fmt: skip
        self.arm = arm
        self.dt = positive_float("dt", dt)
        self.max_force = positive_float("max_force", max_force)
        self.mode = mode
        self._omega = 2.0 * np.pi * arm.bandwidth
        # AR(2) tremor resonator y_k = a1 y_{k-1} + a2 y_{k-2} + g ξ_k, scaled to RMS amplitude.
        r = math.exp(-math.pi * _TREMOR_BANDWIDTH * dt)
        a1, a2 = 2.0 * r * math.cos(2.0 * math.pi * arm.tremor_frequency * dt), -r * r
        var = (1.0 - a2) / ((1.0 + a2) * ((1.0 - a2) ** 2 - a1 * a1))  # stationary variance for g = 1
        a_sdn = math.exp(-2.0 * math.pi * arm.bandwidth * dt)
        #: [a1, a2, tremor gain, motor-noise pole, its input gain, coefficient of variation]
        self._noise = np.array([a1, a2, arm.tremor_amplitude / math.sqrt(var), a_sdn, math.sqrt(1 - a_sdn**2),
                                arm.force_noise])  # fmt: skip
        #: Rows: x_h, ẋ_h, filtered force command, F_h (with noise), tremor
        #: y_{k-1}, y_{k-2}, motor-noise state, F_h without noise.
        self.state = np.zeros((8, 3))
        self._previous = np.zeros(3)
        self._quiet = np.zeros(NOISE_CHANNELS)
        #: The command of the current agent step: intended position [m] or force [N].
        self.command = np.zeros(3)
        #: The force that carries the hand's weight, -m_h g [N].
        self.support = -arm.mass * np.asarray(gravity, dtype=np.float64)
        #: Accumulated [|F_h|², |dF_h/dt|] of the noise-free force since the caller zeroed it.
        self.stats = np.zeros(2)

    def loop_state(self) -> HandLoop:
        """The record of the env's compiled tick loop (:class:`HandLoop`): this hand's own arrays."""
        arm = self.arm
        return HandLoop(self.mode == "hand", self._omega, self.dt, arm.stiffness, arm.damping, self.max_force,
                        arm.max_force_rate, self._noise, self.command, self.state, self._previous, self.support,
                        self.stats)  # fmt: skip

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
        """F_h of the last step, noise included [N] (view)."""
        return self.state[3]

    def reset(self, position: np.ndarray) -> None:
        """Hand at ``position``, at rest, no force, noise states at zero."""
        self.state[:] = 0.0
        self.state[0] = position
        self._previous[:] = 0.0

    def step(self, command: np.ndarray, x: np.ndarray, xdot: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
        """Advance one tick; return the force on the handle F_h (3,) [N].

        Args:
            command: intended hand position [m] ("hand" mode) or force [N]
                ("force" mode).
            x: handle position [m].
            xdot: handle velocity [m/s].
            noise: (6,) standard-normal draws (tremor, motor noise); None: none.
        """
        arm = self.arm
        _step(self.mode == "hand", self._omega, self.dt, arm.stiffness, arm.damping, self.max_force,
              arm.max_force_rate, command, x, xdot, self.state, self._quiet if noise is None else noise,
              self._noise)  # fmt: skip
        return self.state[3]

    def step_applied(
        self,
        command: np.ndarray,
        x: np.ndarray,
        xdot: np.ndarray,
        noise: np.ndarray,
        support: np.ndarray,
        lever: np.ndarray,
        wrench: np.ndarray,
        stats: np.ndarray,
    ) -> None:
        """:meth:`step`, then the wrench on the handle body, in compiled code.

        ``wrench`` (6,) receives [F_h + support; lever × (F_h + support)], the
        body wrench of a force at ``lever`` from the body's centre of mass
        (``support``: the weight of the hand, carried by the person);
        ``stats`` accumulates [|F_h|², |ΔF_h|/dt] of the noise-free force (the
        part the operator controls; the rate of white-ish motor noise would
        grow as 1/√dt).
        """
        arm = self.arm
        _step(self.mode == "hand", self._omega, self.dt, arm.stiffness, arm.damping, self.max_force,
              arm.max_force_rate, command, x, xdot, self.state, noise, self._noise)  # fmt: skip
        _wrench(self.state[3], self.state[7], self._previous, support, lever, self.dt, wrench, stats)


@kernel
def hand_tick(hand, x, xdot, xi, lever, wrench):  # pragma: no cover - compiled
    """One tick of the hand of record ``hand`` (:class:`HandLoop`): :meth:`HumanHand.step_applied`.

    With the hand's own command, support and stats; ``xi`` the tick's
    standard-normal draws, ``lever`` the EE from the handle's centre of mass.
    """
    _step(hand.hand_mode, hand.omega, hand.dt, hand.stiffness, hand.damping, hand.max_force, hand.max_rate,
          hand.command, x, xdot, hand.state, xi, hand.noise)  # fmt: skip
    _wrench(hand.state[3], hand.state[7], hand.previous, hand.support, lever, hand.dt, wrench, hand.stats)


@kernel
def _step(hand_mode, w, dt, stiffness, damping, max_force, max_rate, command, x, xdot, state, xi, noise):  # pragma: no cover
    """In place: intent filter (or force low-pass), impedance, saturation, rate limit, noise."""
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
    # The noise-free force is rate-limited; the noises ride on top of it.
    smooth = state[7]
    for i in range(3):
        change = raw[i] * scale - smooth[i]
        if change > step:
            change = step
        elif change < -step:
            change = -step
        smooth[i] += change
    magnitude = np.sqrt(smooth[0] * smooth[0] + smooth[1] * smooth[1] + smooth[2] * smooth[2])
    for i in range(3):
        tremor = noise[0] * state[4, i] + noise[1] * state[5, i] + noise[2] * xi[i]
        state[5, i] = state[4, i]
        state[4, i] = tremor
        state[6, i] = noise[3] * state[6, i] + noise[4] * xi[3 + i]
        force[i] = smooth[i] + tremor + noise[5] * magnitude * state[6, i]


@kernel
def _wrench(force, smooth, previous, support, lever, dt, wrench, stats):  # pragma: no cover - compiled
    fx, fy, fz = force[0] + support[0], force[1] + support[1], force[2] + support[2]
    wrench[0], wrench[1], wrench[2] = fx, fy, fz
    wrench[3] = lever[1] * fz - lever[2] * fy
    wrench[4] = lever[2] * fx - lever[0] * fz
    wrench[5] = lever[0] * fy - lever[1] * fx
    d2 = 0.0
    f2 = 0.0
    for i in range(3):
        f2 += smooth[i] * smooth[i]
        d2 += (smooth[i] - previous[i]) ** 2
        previous[i] = smooth[i]
    stats[0] += f2
    stats[1] += np.sqrt(d2) / dt
