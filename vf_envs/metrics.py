"""Smoothness and interaction metrics (paper Sec. IV, eq. 21).

Only numpy. Signals are arrays sampled at a constant period ``dt``, with
time along axis 0 (shape (n,) or (n, d)).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vf_envs._validation import choice, integer, positive_float
from vf_envs.errors import VFError

__all__ = ["dimensionless_squared_jerk", "jerk", "moving_average"]


def _signal(signal: Any, minimum: int) -> np.ndarray:
    arr = np.asarray(signal, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise VFError(f"signal must have shape (n,) or (n, d), got {arr.shape}")
    if arr.shape[0] < minimum:
        raise VFError(f"signal needs at least {minimum} samples, got {arr.shape[0]}")
    if not np.isfinite(arr).all():
        raise VFError("signal must be finite")
    return arr


def moving_average(signal: Any, window: int) -> np.ndarray:
    """Centred moving average over ``window`` samples ('valid' part only).

    Returns n - window + 1 samples, so no edge sample mixes in padding.
    """
    arr = _signal(signal, 1)
    window = integer("window", window, minimum=1)
    if window > arr.shape[0]:
        raise VFError(f"window {window} is longer than the signal ({arr.shape[0]} samples)")
    csum = np.cumsum(np.vstack([np.zeros((1, arr.shape[1])), arr]), axis=0)
    out = (csum[window:] - csum[:-window]) / window
    return out[:, 0] if np.ndim(signal) == 1 else out


def jerk(signal: Any, dt: float) -> np.ndarray:
    """Third time derivative by third-order forward differences, (n - 3, d)."""
    arr = _signal(signal, 4)
    dt = positive_float("dt", dt)
    return np.diff(arr, n=3, axis=0) / dt**3


def dimensionless_squared_jerk(
    signal: Any,
    dt: float,
    length: float,
    *,
    form: str = "integral",
    duration: float | None = None,
    smoothing_window: int | None = None,
) -> float:
    """Dimensionless squared jerk DSJ (paper eq. 21; Chen et al. 2024, ref. [30]).

    DSJ = τ Σ_t ‖x⃛_t‖² with τ = (T - t0)⁵ / L². The paper's eq. 21 prints a
    second derivative but names squared *jerk*, and its sum carries no Δt --
    which is why Table I shows values of 1e9-1e17. Two forms:

    * ``"sum"``: the paper's, τ Σ ‖x⃛‖²; it grows with the sample rate (as
      1/Δt), so state the rate with the number.
    * ``"integral"``: τ Σ ‖x⃛‖² Δt ≈ τ ∫ ‖x⃛‖² dt, rate-independent; exactly
      720 for a minimum-jerk point-to-point profile (Flash & Hogan 1985).

    Args:
        signal: (n,) or (n, d) positions sampled at ``dt`` (s or x).
        dt: sample period [s].
        length: path length L [m] (the paper: 3.5 m).
        form: "integral" or "sum".
        duration: T - t0 [s]; default (n - 1) dt.
        smoothing_window: moving-average window applied before
            differencing (the paper uses 20 for DSJ(ẍ)); None for none.
    """
    form = choice("form", form, ("integral", "sum"))
    dt = positive_float("dt", dt)
    length = positive_float("length", length)
    arr = _signal(signal, 4)
    if duration is None:
        duration = (arr.shape[0] - 1) * dt
    duration = positive_float("duration", duration)
    if smoothing_window is not None and smoothing_window > 1:
        arr = moving_average(arr, smoothing_window)
    j2 = np.sum(jerk(arr, dt) ** 2)
    dsj = duration**5 / length**2 * float(j2)
    return dsj * dt if form == "integral" else dsj
