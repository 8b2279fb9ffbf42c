"""Fit the measurement model to recordings of a real Panda (docs/design.md §7.5).

The recordings are end-effector positions at the robot's 1 kHz, e.g. the
Panda Co-Manipulation Dataset (AutoLabModena, MIT licence: a Panda with the
paper's Schunk FT-AXIA sensor, guided by hand along printed symbols; its
``symbol_data.mat`` files hold ``pos``, ``vel`` and ``F``, 3 x T). What this
module measures in them, per window of ``WINDOW`` samples:

* the **high-frequency position noise**: the RMS of x high-passed at
  ``CUTOFF_HZ`` (zero-phase Butterworth), per axis;
* the **speed** of each axis (ẋ of x low-passed at 10 Hz, its RMS: the noise
  power of a jitter τ is τ² times the mean of ẋ²);
* the **time shift** each sample implies: the part of x off its smooth
  path, projected on the velocity, over the speed² (x(t + δ) ≈ x + ẋδ).

The noise grows linearly with each axis's own speed, and the time shifts
implied on different axes agree (correlated 0.89-0.98 where two axes move):
the growth is a jitter of the sampling instant, common to the three axes,
not a noise of each joint. :func:`fit` returns the floor at rest (the
encoders') and the jitter's std, which :class:`vf_envs.sim.sensors.SensorNoise`
takes as ``timing_jitter``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import optimize, signal

from vf_envs._io import check_regular_file
from vf_envs.errors import VFError

__all__ = ["CUTOFF_HZ", "WINDOW", "NoiseFit", "WindowStats", "fit", "load_recordings", "time_shifts", "window_stats"]

#: [Hz] The high-pass above which a guided hand's motion has no content: what is left is measurement noise.
CUTOFF_HZ = 55.0
#: Samples per window (0.2 s at 1 kHz).
WINDOW = 200
#: [m/s] Samples slower than this carry no time shift one can measure (their displacement is below the noise).
MOVING = 0.04
#: Largest recording file read [bytes] (the dataset's are 3.6 MB).
MAX_BYTES = 64 * 2**20


@dataclass(frozen=True)
class WindowStats:
    """Per window: ``speed`` (n, 3) [m/s] the RMS speed per axis, ``noise`` (n, 3) [m] the high-passed RMS per axis."""

    speed: np.ndarray
    noise: np.ndarray


@dataclass(frozen=True)
class NoiseFit:
    """The fitted model: noise² = floor² + (jitter · speed)² per axis.

    Attributes:
        floor: the noise at rest [m], per axis (3,).
        jitter: the std of the sampling instant [s] (from the time shifts of the moving samples).
        jitter_from_slope: the same, as the slope of the noise over the speed, per axis (3,) [s] (NaN where an
            axis never moves).
        shift_correlation: the correlation of the time shifts implied on x and on y where both move.
        n_windows: windows in the fit; ``n_moving``: moving samples in the jitter estimate.
    """

    floor: np.ndarray
    jitter: float
    jitter_from_slope: np.ndarray
    shift_correlation: float
    n_windows: int
    n_moving: int


def load_recordings(directory: str | os.PathLike[str]) -> list[np.ndarray]:
    """Every recording (T, 3) [m] in the ``symbol_data.mat`` files under ``directory`` (no code is run: scipy.io)."""
    from scipy.io import loadmat

    root = Path(directory)
    if not root.is_dir():
        raise VFError(f"{str(directory)!r} is not a directory (give the dataset's Panda_CoManipulation_Data)")
    out = []
    for path in sorted(root.rglob("symbol_data.mat")):
        check_regular_file(path, MAX_BYTES)
        data = loadmat(path, squeeze_me=True, struct_as_record=False)
        records = np.atleast_1d(data.get("symbol_data", []))
        for rec in records:
            pos = np.asarray(getattr(rec, "pos", None), dtype=np.float64)
            if pos.ndim != 2 or pos.shape[0] != 3 or pos.shape[1] < 4 * WINDOW or not np.isfinite(pos).all():
                raise VFError(f"{path}: a recording's pos is not a finite 3 x T array of at least {4 * WINDOW} samples")
            out.append(pos.T.copy())
    if not out:
        raise VFError(f"no symbol_data.mat under {str(directory)!r}")
    return out


def _filters(dt: float):
    nyquist = 0.5 / dt
    high = signal.butter(4, CUTOFF_HZ / nyquist, btype="highpass", output="sos")
    low = signal.butter(2, 10.0 / nyquist, output="sos")
    return high, low


def window_stats(recordings: list[np.ndarray], dt: float = 0.001) -> WindowStats:
    """The per-window speed and high-frequency noise of every recording (module docstring)."""
    high, low = _filters(dt)
    speeds, noises = [], []
    for x in recordings:
        noise = signal.sosfiltfilt(high, x, axis=0)
        velocity = signal.sosfiltfilt(low, np.gradient(x, dt, axis=0), axis=0)
        for start in range(WINDOW // 2, len(x) - WINDOW - WINDOW // 2, WINDOW):  # away from the filters' ends
            part = slice(start, start + WINDOW)
            speeds.append(np.sqrt((velocity[part] ** 2).mean(axis=0)))  # RMS: noise² = a² + τ² mean(v²)
            noises.append(np.sqrt((noise[part] ** 2).mean(axis=0)))
    return WindowStats(np.array(speeds), np.array(noises))


def time_shifts(x: np.ndarray, dt: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """(δ per moving sample [s], (n, 2) the shifts implied on the x and the y axis where both move faster than MOVING)."""
    smooth = signal.sosfiltfilt(signal.butter(2, 30.0 * 2 * dt, output="sos"), x, axis=0)
    velocity = np.gradient(smooth, dt, axis=0)
    off = x - smooth
    speed = np.linalg.norm(velocity, axis=1)
    moving = speed > MOVING
    shift = np.sum(off[moving] * velocity[moving], axis=1) / speed[moving] ** 2
    both = (np.abs(velocity[:, 0]) > MOVING / 2) & (np.abs(velocity[:, 1]) > MOVING / 2)
    per_axis = off[both, :2] / velocity[both, :2]
    return shift, per_axis


def fit(recordings: list[np.ndarray], dt: float = 0.001) -> NoiseFit:
    """The floor per axis and the sampling jitter of ``recordings`` (module docstring)."""
    stats = window_stats(recordings, dt)
    floor, slope = np.empty(3), np.full(3, math.nan)
    for axis in range(3):
        v, n = stats.speed[:, axis], stats.noise[:, axis]
        if np.ptp(v) > 0.02:  # the axis moves: noise² = a² + b² v², non-negative least squares
            coef, _ = optimize.nnls(np.c_[np.ones_like(v), v**2], n**2)
            floor[axis], slope[axis] = math.sqrt(coef[0]), math.sqrt(coef[1])
        else:
            floor[axis] = float(np.sqrt(np.mean(n**2)))
    shifts, pairs = zip(*(time_shifts(x, dt) for x in recordings))
    shift = np.concatenate(shifts)
    pair = np.concatenate(pairs)
    correlation = float(np.corrcoef(pair[:, 0], pair[:, 1])[0, 1]) if len(pair) > 2 else math.nan
    return NoiseFit(floor, float(shift.std()), slope, correlation, len(stats.speed), len(shift))
