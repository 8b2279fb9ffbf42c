"""Phase rate of the exact nearest point (paper eq. 10; Bischof et al. 2016).

Differentiating the stationarity condition g(s, x) = μ'(s)ᵀ(x - μ(s)) = 0
along a motion x(t) gives the rate of the nearest point

    ṡ* = μ'(s*)ᵀ ẋ / h(s*, x),   h = |μ'|² - (x - μ)ᵀ μ''           (eq. 10)

which blows up as x approaches the centre of the osculating circle (h → 0,
eq. 8). Integrating eq. 10 alone drifts, and never converges from a start
off the stationary point, so a correction drives g to zero at the rate
``correction_gain`` (ġ = -γ g exactly, since ∂g/∂s = -h):

    ṡ = (μ'ᵀ ẋ + γ μ'ᵀ(x - μ)) / h,

explicit Euler at the updater's period. Where |h| < ``min_margin`` h is
replaced by ±min_margin, and |ṡ| is capped at ``max_rate``: the cap is the
only thing that keeps this updater finite at an EDS, and it is reached
there -- that is the point of this baseline. Beyond the EDS (h < 0) the
formula follows the stationary point that is a distance maximum, as eq. 10
does literally.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vf_envs._validation import nonnegative_float, positive_float
from vf_envs.curves import Curve
from vf_envs.curves._kernels import eval_point
from vf_envs.phase.base import Diagnostics, PhaseUpdater, UpdaterConfig
from vf_envs.phase.registry import register_updater

__all__ = ["AnalyticRateConfig", "AnalyticRateUpdater"]


@dataclass(frozen=True)
class AnalyticRateConfig(UpdaterConfig):
    """Options of :class:`AnalyticRateUpdater`.

    Attributes:
        dt: integration period [s].
        correction_gain: γ, rate at which the stationarity error decays [1/s];
            keep γ·dt < 1 (default 50 1/s: a 20 ms time constant).
        max_rate: cap on |ṡ| [m/s] (default 2 m/s, well above hand speeds).
        min_margin: floor on |h| [-].
    """

    dt: float = 0.001
    correction_gain: float = 50.0
    max_rate: float = 2.0
    min_margin: float = 1e-6

    def __post_init__(self) -> None:
        super().__post_init__()
        nonnegative_float("correction_gain", self.correction_gain)
        positive_float("max_rate", self.max_rate)
        positive_float("min_margin", self.min_margin)


@register_updater("analytic")
class AnalyticRateUpdater(PhaseUpdater):
    """Eq. 10 with a stationarity correction and a documented rate cap.

    Diagnostics: ``residual`` is |g|/|μ'|, the tangential error [m];
    ``converged`` is False when the rate cap was hit.
    """

    Config = AnalyticRateConfig

    def prepare(self, curve: Curve, s0: float) -> None:
        self._buf = np.empty((3, 3))

    def advance(self, x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, float]:
        cfg, st, seg = self.config, self._state, self._curve.kernel_segments
        eval_point(seg.breaks, seg.h0, seg.h1, seg.h2, st.s, self._buf)
        mu, d1, d2 = self._buf
        e = x - mu
        g = float(d1 @ e)
        h = float(d1 @ d1 - e @ d2)
        if abs(h) < cfg.min_margin:
            h = math.copysign(cfg.min_margin, h)
        sdot = (float(d1 @ xdot) + cfg.correction_gain * g) / h
        capped = abs(sdot) > cfg.max_rate
        sdot = max(-cfg.max_rate, min(cfg.max_rate, sdot))
        self._diagnostics = Diagnostics(1, abs(g) / math.sqrt(float(d1 @ d1)), not capped)
        return st.s + sdot * cfg.dt, sdot, (sdot - st.sdot) / cfg.dt
