"""Synthetic end-effector motions for replaying through phase updaters.

Recorded data is the main use of :func:`vf_envs.phase.replay`; these
generators give the reproducible motions used by the tests, the benchmark
and the updater comparison. Each returns positions (n, 3) [m] and
velocities (n, 3) [m/s] sampled at ``dt``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from vf_envs._validation import nonnegative_float, positive_float, vector3
from vf_envs.curves import Curve

__all__ = ["Motion", "arc_centre_pass", "chord_pass", "delayed_follow", "hold", "tracking_lag"]


class Motion(NamedTuple):
    """An EE motion: ``t`` (n,) [s], ``x`` (n, 3) [m], ``xdot`` (n, 3) [m/s]."""

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray


def chord_pass(
    center: np.ndarray, direction: np.ndarray, offset: np.ndarray, half_length: float, speed: float, dt: float
) -> Motion:
    """Straight constant-speed pass along ``direction``, ``offset`` from ``center``.

    The EE runs from ``center + offset - half_length·u`` to ``center + offset
    + half_length·u`` (u = unit ``direction``): with ``center`` the centre of
    a circle and a small offset, the pass grazes the Euclidean distance
    singularity at the centre (paper Fig. 1, red trajectory).
    """
    c, d, o = vector3("center", center), vector3("direction", direction), vector3("offset", offset)
    half_length = positive_float("half_length", half_length)
    speed, dt = positive_float("speed", speed), positive_float("dt", dt)
    u = d / np.linalg.norm(d)
    n = int(np.floor(2 * half_length / speed / dt)) + 1
    t = np.arange(n) * dt
    x = c + o + (speed * t - half_length)[:, None] * u
    return Motion(t, x, np.tile(speed * u, (n, 1)))


def arc_centre_pass(arc: Curve, offset: float = 0.001, speed: float = 0.05, dt: float = 0.001,
                    half_length: float = 0.06) -> Motion:  # fmt: skip
    """The EE crossing ``arc`` along y, ``offset`` [m] along x from its middle point's osculating centre.

    :func:`chord_pass` through the EDS of the center-reaching arc (paper
    Fig. 1): there the nearest point swings across the arc at about r v/ε
    (eq. 10). The updater comparison and :func:`vf_envs.phase.checker.check_near_eds`
    replay it.
    """
    centre = arc.osculating_center(arc.length / 2)
    return chord_pass(centre, [0.0, 1.0, 0.0], [offset, 0.0, 0.0], half_length, speed, dt)


def delayed_follow(
    curve: Curve,
    speed: float,
    dt: float,
    *,
    delay: float = 0.2,
    wobble: float = 0.01,
    noise: float = 0.0,
    seed: int = 0,
) -> Motion:
    """A hand following a target that moves along ``curve`` at ``speed``.

    The target runs from s = 0 to L in L/speed seconds (target following,
    paper IV-C); the EE lags it by ``delay`` seconds and wanders off the
    curve by a smooth quasi-periodic offset of amplitude ``wobble`` [m], plus
    optional white velocity noise of std ``noise`` [m/s] from
    ``np.random.default_rng(seed)``.
    """
    speed, dt = positive_float("speed", speed), positive_float("dt", dt)
    delay, wobble = nonnegative_float("delay", delay), nonnegative_float("wobble", wobble)
    noise = nonnegative_float("noise", noise)
    n = int(np.floor(curve.length / speed / dt)) + 1
    t = np.arange(n) * dt
    s = np.clip(speed * (t - delay), 0.0, curve.length)
    phase = np.c_[np.sin(2.1 * t), np.sin(1.3 * t + 1.0), np.sin(0.7 * t + 2.0)]
    dphase = np.c_[2.1 * np.cos(2.1 * t), 1.3 * np.cos(1.3 * t + 1.0), 0.7 * np.cos(0.7 * t + 2.0)]
    _, d1, _ = curve.evaluate(s)
    moving = ((t - delay) > 0) & (speed * (t - delay) < curve.length)
    x = curve.position(s) + wobble * phase
    xdot = d1 * (speed * moving)[:, None] + wobble * dphase
    if noise > 0:
        xdot = xdot + np.random.default_rng(seed).normal(0.0, noise, xdot.shape)
    return Motion(t, x, xdot)


def hold(point: np.ndarray, duration: float, dt: float) -> Motion:
    """The EE held still at ``point`` (a reaching goal, paper Fig. 3)."""
    p = vector3("point", point)
    duration, dt = positive_float("duration", duration), positive_float("dt", dt)
    n = int(np.floor(duration / dt)) + 1
    return Motion(np.arange(n) * dt, np.tile(p, (n, 1)), np.zeros((n, 3)))


def tracking_lag(updater, curve: Curve, speed: float, *, sample_dt: float | None = None,
                 start: float = 0.0) -> float:  # fmt: skip
    """Mean lag [m] of ``updater``'s phase behind a point moving along ``curve`` at ``speed``.

    The point runs along the curve from arc length ``start`` (exactly on it,
    velocity tangent) and is replayed through the updater
    (:func:`vf_envs.phase.replay`, at ``sample_dt``, default the updater's
    period); the lag is the mean of (true s - updater's s) over the middle
    half of the run, once the start transient has died out. Positive: the
    phase trails the point.
    """
    from vf_envs.phase.replay import replay

    speed = positive_float("speed", speed)
    dt = updater.dt if sample_dt is None else positive_float("sample_dt", sample_dt)
    start = nonnegative_float("start", start)
    n = int(np.floor((curve.length - start) / speed / dt)) + 1
    t = np.arange(n) * dt
    s_true = start + speed * t
    _, d1, _ = curve.evaluate(s_true)
    result = replay(updater, curve, curve.position(s_true), d1 * speed, s0=start, sample_dt=dt)
    middle = slice(n // 4, 3 * n // 4)
    return float(np.mean(s_true[middle] - result.s[middle]))
