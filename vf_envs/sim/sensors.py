"""What the robot measures: joint encoders, the velocity estimate and the F/T sensor.

A real Panda does not know its end-effector position exactly: x and ẋ come
from quantised joint positions through the kinematics, ẋ from a low-passed
numerical derivative, and the F/T sensor adds its own noise. The paper's
DSJ(ẍ) values (Table I: 7e15 to 1e17) are computed from such measurements;
a simulation that feeds the phase updaters the exact state makes GN's s̈
far smoother than on the robot (docs/design.md §7.5). Every term is here,
each can be switched off, and the environment uses these measurements for
the phase updater, the controller, the observation and the recording.

Model, per physics tick:

* joint positions quantised to ``joint_resolution`` (q_m = round(q / r) r);
* joint velocities: the finite difference of q_m, first-order low-passed at
  ``velocity_cutoff`` (the quantisation steps become velocity noise, as on
  the robot);
* x_m = x + J_p (q_m - q), ẋ_m = J_p q̇_m (first order in the tiny q_m - q);
* the F/T force plus white noise of std ``force`` per axis;
* the position the phase updater receives and the log records is sampled at
  a jittered instant: x_m + ẋ δ, δ uniform with std ``timing_jitter``, drawn
  every tick (the controller keeps the exactly timed x_m).

Values -- assumptions of this suite, stated as such: ``force`` 0.05 N, the
order of the resolution of a 6-axis F/T sensor of the size of the paper's
Schunk FT-AXIA; ``joint_resolution`` 2π/2¹⁹ rad (1.2e-5 rad, a 19-bit
absolute encoder) and ``velocity_cutoff`` 100 Hz: Franka publishes neither
the resolution of the Panda's link-side encoders nor the filter of its
velocity estimate, and no measurement of them was found to cite. At a 0.8 m lever the quantisation is
10 µm at the EE. ``timing_jitter`` 0.22 ms is fitted to recordings of a real Panda
(:mod:`vf_envs.sim.noise_fit`, the Panda Co-Manipulation Dataset of the paper's
lab, with its F/T sensor): their position noise above 55 Hz is 1.7-2.1 µm at
rest -- the level of the quantisation above -- and grows as 0.20-0.21 ms times
each axis's own speed, and the time shifts it implies on two moving axes agree
(correlation 0.90): the recordings are sampled at instants that scatter
uniformly within ±0.38 ms. In the paper's set-up the phase optimisation ran in
MATLAB and received x over ROS, and its DSJ(ẍ) was computed from such
recordings. ``vf-report --sensor-noise off`` shows what the model changes,
``encoders`` the model without the jitter (docs/design.md §7.5).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs._validation import nonnegative_float, positive_float
from vf_envs.errors import VFError

__all__ = ["MAX_JITTER", "JointEncoders", "Measurements", "SensorLoop", "SensorNoise", "measure", "sensor_noise_config"]

#: [s] The largest sampling jitter (a tick of the robot's 1 kHz loop).
MAX_JITTER = 1e-3


@dataclass(frozen=True)
class SensorNoise:
    """Measurement model of the robot (module docstring).

    Attributes:
        force: white noise of the F/T force, std per axis [N], >= 0.
        joint_resolution: quantisation step of the joint positions [rad],
            >= 0 (0: exact positions).
        velocity_cutoff: cut-off of the first-order low-pass on the finite
            difference of the measured joint positions [Hz], > 0 (used when
            ``joint_resolution`` > 0).
        timing_jitter: std of the sampling instant of the position the phase
            updater receives and the log records [s], >= 0, at most 1 ms.
    """

    force: float = 0.05
    joint_resolution: float = 2 * math.pi / 2**19
    velocity_cutoff: float = 100.0
    timing_jitter: float = 2.2e-4

    def __post_init__(self) -> None:
        nonnegative_float("force", self.force)
        nonnegative_float("joint_resolution", self.joint_resolution)
        positive_float("velocity_cutoff", self.velocity_cutoff)
        if nonnegative_float("timing_jitter", self.timing_jitter) > MAX_JITTER:
            raise VFError(f"timing_jitter={self.timing_jitter} s exceeds {MAX_JITTER} s (one tick of a 1 kHz robot)")

    @classmethod
    def off(cls) -> SensorNoise:
        """Exact measurements: no quantisation, exact velocities, no F/T noise, no jitter."""
        return cls(force=0.0, joint_resolution=0.0, timing_jitter=0.0)

    @classmethod
    def encoders(cls) -> SensorNoise:
        """The model without the sampling jitter (quantised encoders, the velocity estimate, F/T noise)."""
        return cls(timing_jitter=0.0)

    @property
    def enabled(self) -> bool:
        """Whether any term is on."""
        return self.force > 0.0 or self.joint_resolution > 0.0 or self.timing_jitter > 0.0

    def as_dict(self) -> dict[str, float]:
        """Fields (JSON-ready)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def sensor_noise_config(value: Any) -> SensorNoise:
    """A :class:`SensorNoise` from ``True`` (the defaults), ``False``/``None`` (off), a mapping or an instance."""
    if isinstance(value, SensorNoise):
        return value
    if value is True:
        return SensorNoise()
    if value is False or value is None:
        return SensorNoise.off()
    if isinstance(value, Mapping):
        names = {f.name for f in fields(SensorNoise)}
        unknown = sorted(set(value) - names)
        if unknown:
            raise VFError(f"sensor_noise got unknown field(s) {', '.join(unknown)}; valid: {', '.join(sorted(names))}")
        return SensorNoise(**value)
    raise VFError(
        f"sensor_noise must be True (the defaults), False (none), a SensorNoise or a mapping of its fields "
        f"(force, joint_resolution, velocity_cutoff, timing_jitter), got {value!r}"
    )


class JointEncoders:
    """Quantised joint positions and the low-passed velocity estimate, per physics tick."""

    def __init__(self, noise: SensorNoise, dt: float, n_joints: int = 7) -> None:
        self.resolution = float(noise.joint_resolution)
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * noise.velocity_cutoff * dt)
        self.dt = positive_float("dt", dt)
        #: Rows: measured q of the previous tick, filtered q̇, measured q, measured q̇ of this tick.
        self.state = np.zeros((4, n_joints))

    @property
    def active(self) -> bool:
        """Whether the positions are quantised (else measurements are exact)."""
        return self.resolution > 0.0

    def reset(self, q: np.ndarray) -> None:
        """At rest at ``q``."""
        self.state[:] = 0.0
        if self.active:
            self.state[0] = np.round(np.asarray(q) / self.resolution) * self.resolution
        else:
            self.state[0] = q
        self.state[2] = self.state[0]

    def measure(self, q: np.ndarray, jac_p: np.ndarray, x_true: np.ndarray, x_out: np.ndarray,
                xdot_out: np.ndarray) -> None:  # fmt: skip
        """Update from the true ``q`` (n,); write the measured x (3,) and ẋ (3,) (J_p (3, n) at q)."""
        measure(q, jac_p, x_true, self.resolution, self.alpha, self.dt, self.state, x_out, xdot_out)

    @property
    def q(self) -> np.ndarray:
        """Measured joint positions of the last tick [rad] (view)."""
        return self.state[2]

    @property
    def qdot(self) -> np.ndarray:
        """Estimated joint velocities of the last tick [rad/s] (view)."""
        return self.state[3]


class SensorLoop(NamedTuple):
    """The measurement chain's state in the env's compiled tick loop (:meth:`Measurements.loop_state`)."""

    encoders: bool  #: the joint positions are quantised (:attr:`JointEncoders.active`)
    resolution: float  #: [rad] the encoders' step
    alpha: float  #: the velocity estimate's low-pass coefficient
    encoder_state: np.ndarray  #: (4, n) :attr:`JointEncoders.state`
    q: np.ndarray  #: (n,) the joint positions the controller uses (the encoders', or the simulator's)
    qd: np.ndarray  #: (n,) the joint velocities the controller uses
    truth: np.ndarray  #: (2, 3) the true EE position and velocity
    measured: np.ndarray  #: (2, 3) the measured EE position and velocity
    sampled: np.ndarray  #: (3,) the measured position at its sampling instant: the updater's x
    force: np.ndarray  #: (3,) the F/T force, the handle's weight removed, its noise added [N]


class Measurements:
    """What the robot measures at a tick: the EE's position and velocity (true and measured), the F/T force.

    The joint encoders (:class:`JointEncoders`) turn the true joint state into
    the measured one; ``sampled`` is the measured position at the instant the
    updater receives it (the sampling jitter, ``SensorNoise.timing_jitter``).
    The env's tick loop writes these arrays in place (:class:`SensorLoop`).
    """

    def __init__(self, noise: SensorNoise, dt: float, n_joints: int = 7) -> None:
        self.noise = noise
        self.encoders = JointEncoders(noise, dt, n_joints)
        #: Rows: the true EE position [m] and velocity [m/s].
        self.truth = np.zeros((2, 3))
        #: Rows: the measured EE position [m] and velocity [m/s].
        self.measured = np.zeros((2, 3))
        #: The measured position at its sampling instant [m].
        self.sampled = np.zeros(3)
        #: The measured force on the handle [N].
        self.force = np.zeros(3)

    def reset(self, q: np.ndarray, x: np.ndarray) -> None:
        """At rest at joint positions ``q``, the EE at ``x``, no force."""
        self.encoders.reset(q)
        self.truth[:] = (x, np.zeros(3))
        self.measured[:] = (x, np.zeros(3))
        self.sampled[:] = x
        self.force[:] = 0.0

    def loop_state(self, q: np.ndarray, qd: np.ndarray) -> SensorLoop:
        """The record of the tick loop; ``q``, ``qd``: the simulator's joint state, used when the encoders are off."""
        enc = self.encoders
        q_used, qd_used = (enc.state[2], enc.state[3]) if enc.active else (q, qd)
        return SensorLoop(enc.active, enc.resolution, enc.alpha, enc.state, q_used, qd_used, self.truth,
                          self.measured, self.sampled, self.force)  # fmt: skip


@kernel
def measure(q, jac_p, x_true, res, alpha, dt, state, x_out, xdot_out):  # pragma: no cover - compiled
    """The encoders' tick: quantise ``q``, low-pass the velocity (``state`` in place), the measured x and ẋ out."""
    n = q.shape[0]
    for j in range(n):
        qm = np.floor(q[j] / res + 0.5) * res
        raw = (qm - state[0, j]) / dt
        state[1, j] += alpha * (raw - state[1, j])
        state[0, j] = qm
        state[2, j] = qm
        state[3, j] = state[1, j]
    for i in range(3):
        dx = 0.0
        v = 0.0
        for j in range(n):
            dx += jac_p[i, j] * (state[2, j] - q[j])
            v += jac_p[i, j] * state[3, j]
        x_out[i] = x_true[i] + dx
        xdot_out[i] = v
