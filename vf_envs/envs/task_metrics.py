"""What a run of each task is measured by (docs/design.md §6): the per-run metrics of the comparison.

Units in the names (cm, N, N/s, rad/s, s, mm). :meth:`vf_envs.envs.tasks.Task.metrics` composes them; a new
task returns :func:`common_metrics` and whatever it adds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vf_envs.metrics import acceleration_band_power, dimensionless_squared_jerk, force_rates, holding_force, rate_stats

__all__ = ["BEND_QUANTILE", "DSJ_WINDOW", "NEAR_EDS", "NEAR_RADII_MM", "REACHED", "VIBRATION_BAND", "bends",
           "common_metrics", "following_metrics", "reach_minima", "reaching_metrics"]  # fmt: skip

#: Radii of the center-reaching "time within" statistics [mm].
NEAR_RADII_MM = (5, 10, 20)
#: A reach "reached" the centre if it came this close [m].
REACHED = 0.01
#: The near-EDS window of the force-rate statistics: EE within this of the goal [m].
NEAR_EDS = 0.02
#: DSJ(ẍ): moving average before differencing (paper IV-C: w = 20).
DSJ_WINDOW = 20
#: [Hz] The vibration band of the EE's acceleration (docs/design.md §6): above the hand's physiological tremor
#: (8-12 Hz, Elble & Koller 1990, the band of the simulated hand's) and its voluntary motion, up to the 100 Hz
#: low-pass that libfranka applies to a Panda's commanded torques by default (``kDefaultCutoffFrequency``).
VIBRATION_BAND = (15.0, 100.0)
#: "Regions with high curvature" (Sec. IV-C): where κ is in the curve's top quarter, by arc length.
BEND_QUANTILE = 0.75


def bends(curve: Any, s: np.ndarray) -> np.ndarray:
    """Mask of the phases ``s`` [m] in the curve's bends: κ(s) at or above its :data:`BEND_QUANTILE` over arc length."""
    grid = np.linspace(0.0, curve.length, max(int(curve.length / 0.001), 100))
    threshold = float(np.quantile(curve.curvature(grid), BEND_QUANTILE))
    return curve.curvature(np.asarray(s, dtype=np.float64)) >= threshold


def common_metrics(log: dict[str, np.ndarray]) -> dict[str, float]:
    """‖e‖ to the target (mean, std) and the mean ‖F‖ of the measured force."""
    x = log["x"].astype(np.float64)
    error = np.linalg.norm(x - log["target"].astype(np.float64), axis=1)
    return {"error_cm": 100 * float(error.mean()), "error_std_cm": 100 * float(error.std()),
            "force_N": float(np.linalg.norm(log["force"].astype(np.float64), axis=1).mean())}  # fmt: skip


def following_metrics(log: dict[str, np.ndarray], curve: Any, dt: float) -> dict[str, float]:
    """Target following: DSJ(s), DSJ(ẍ) in four variants each, the holding force and the phase lag.

    Eq. 21 as printed (second derivatives; ``dsj_s``, ``dsj_x``) and squared
    jerk (``*_jerk``), each as the paper's sum and as the rate-independent
    integral (``*_integral``); x is smoothed with the paper's w = 20 moving
    average first; τ = T⁵/L² with T the simulated length of this run.
    """
    x = log["x"].astype(np.float64)
    force = log["force"].astype(np.float64)
    s = log["s"].astype(np.float64)
    has_phase = bool(np.isfinite(s).all())
    s_wrapped, s = s, curve.unwrap(s) if has_phase else s
    # DSJ's τ = T⁵/L² with L the path covered: the curve's length, or the laps' on a closed curve
    travel = max(curve.length, float(np.ptp(s))) if has_phase and curve.closed else curve.length
    out: dict[str, float] = {}
    for name, signal, window in (("s", s, None), ("x", x, DSJ_WINDOW)):
        for variant, derivative in (("", 2), ("_jerk", 3)):
            for suffix, form in (("", "sum"), ("_integral", "integral")):
                key = f"dsj_{name}{variant}{suffix}"
                if name == "s" and not has_phase:
                    out[key] = math.nan
                    continue
                out[key] = dimensionless_squared_jerk(signal, dt, travel, form=form, derivative=derivative,
                                                      smoothing_window=window)  # fmt: skip
    # Tangent of the fixture's own phase; for GC (no phase) the nearest point's. At 100 Hz.
    idx = np.arange(0, len(x), 10)
    s_near = curve.nearest_s(x[idx])
    s_use = s_wrapped[idx] if has_phase else s_near
    hold = holding_force(force[idx], curve.d1(s_use))
    out["holding_force_N"] = float(hold.mean())
    out["holding_force_std_N"] = float(hold.std())
    out["phase_lag_mm"] = 1000 * float(np.mean(curve.phase_difference(s_near, s_wrapped[idx]))) if has_phase else math.nan
    out.update(vibration_metrics(log, curve, dt, idx, s_near))
    return out


def vibration_metrics(log: dict[str, np.ndarray], curve: Any, dt: float, idx: np.ndarray,
                      s_near: np.ndarray) -> dict[str, float]:  # fmt: skip
    """The EE's vibration (:data:`VIBRATION_BAND` power of the true ẍ) where the EE is in a bend and elsewhere.

    The true EE position (``x_true``; a log without it, a real robot's, gives its measured ``x``): what the hand
    on the handle feels, which the encoders' quantisation would drown at these frequencies (docs/design.md §6).
    The regions follow the EE's place on the curve: ``s_near``, its nearest point at the samples ``idx``, held
    in between, in a bend or not (:func:`bends`); the same rule for every updater and for GC. [(m/s²)²];
    ``vibration_bend_ratio``: bends over straights.
    """
    x_true = log["x_true" if "x_true" in log else "x"].astype(np.float64)  # a robot's own log has the measured x only
    if len(x_true) < 64:
        return {"vibration_bends": math.nan, "vibration_straights": math.nan, "vibration_bend_ratio": math.nan}
    power = acceleration_band_power(x_true, dt, VIBRATION_BAND)
    inside = np.repeat(bends(curve, s_near), np.diff(np.r_[idx, len(x_true)]))
    bend = float(power[inside].mean()) if inside.any() else math.nan
    straight = float(power[~inside].mean()) if (~inside).any() else math.nan
    return {"vibration_bends": bend, "vibration_straights": straight,
            "vibration_bend_ratio": bend / straight if straight > 0 else math.nan}  # fmt: skip


def reaching_metrics(log: dict[str, np.ndarray], dt: float, goal: np.ndarray, curve: Any = None) -> dict[str, float]:
    """Center reaching: time near the goal, reaches, the phase's spread there, force rates whole and near the EDS.

    Time within 5, 10 and 20 mm of the goal; the reaches (:func:`reach_minima`)
    and how many came within 1 cm; the std of the phase while the EE is within
    1 cm of the goal; the force-rate statistics over the whole run and in the
    near-EDS window (EE within 2 cm of the goal).
    """
    x = log["x"].astype(np.float64)
    force = log["force"].astype(np.float64)
    s = log["s"].astype(np.float64)
    has_phase = bool(np.isfinite(s).all())
    out: dict[str, float] = {}
    d = np.linalg.norm(x - goal, axis=1)
    for radius in NEAR_RADII_MM:
        out[f"time_within_{radius}mm_s"] = float(np.sum(d < radius / 1000) * dt)
    out["min_distance_mm"] = 1000 * float(d.min())
    minima = reach_minima(d)
    out["reaches"] = len(minima)
    out["reaches_within_1cm"] = int(np.sum(minima < REACHED))
    close = d < REACHED
    s = curve.unwrap(s) if has_phase and curve is not None else s  # a closed curve's phase, unwrapped
    out["phase_spread_near_centre_mm"] = 1000 * float(np.std(s[close])) if has_phase and close.sum() > 1 else math.nan
    rates = force_rates(force, dt)
    near = d < NEAR_EDS
    for name, values in (("force_rate_abs", np.abs(rates.modulus)), ("force_rate_angle", rates.direction)):
        for window, mask in (("", slice(None)), ("_near_eds", near)):
            for stat, value in rate_stats(values[mask]).as_dict().items():
                out[f"{name}{window}_{stat}"] = value
    return out


def reach_minima(distance: np.ndarray) -> np.ndarray:
    """Closest approach [m] of each reach from the curve towards the goal.

    A center-reaching run starts on the curve, d0 from the goal. A reach
    starts when the distance falls below d0/2 and ends when it is back above
    3 d0/4 (on the way back to the curve): the hysteresis keeps an EE that
    hovers around d0/2 from counting as many reaches. Its minimum is how
    close the reach came.
    """
    d = np.asarray(distance, dtype=float)
    if d.size == 0:
        return np.empty(0)
    enter, leave = 0.5 * d[0], 0.75 * d[0]
    minima, inside, best = [], False, math.inf
    for value in d:
        if inside:
            best = min(best, value)
            if value > leave:
                minima.append(best)
                inside = False
        elif value < enter:
            inside, best = True, value
    if inside:
        minima.append(best)
    return np.array(minima)
