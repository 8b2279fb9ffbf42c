"""Gauss-Newton phase update (paper eq. 7).

With the residual f(s) = x - μ(s) and J_f = -μ'(s), one GN step of eq. 7 is

    Δs = μ'(s)ᵀ (x - μ(s)) / (μ'(s)ᵀ μ'(s)),

taken once per tick, s_{t+1} = s_t + Δs, with ṡ and s̈ by backward
differences. GN drops the curvature term of the Hessian (eq. 6b): on a
line it is exact in one step; on a circle its error contracts per step by
the factor κd (d: offset of x along the normal, towards the centre), so its
convergence slows near the centre of curvature and it diverges (|κd| > 1)
more than one radius beyond the curve on the far side. Slow is relative:
at r = 1/κ - d from the centre the error shrinks by r/R per step, 4 % per
1 ms tick 5 mm from the centre of a 12 cm arc (a 25 ms time constant), so
on a human's time scale the phase does not stall there but follows the
nearest point as it swings across the arc (docs/design.md §7.6). It is kept faithful -- no
line search, no damping -- because its behaviour near a Euclidean distance
singularity is what the comparison is about.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vf_envs._validation import positive_float
from vf_envs.curves import Curve
from vf_envs.phase.base import Diagnostics, PhaseUpdater, UpdaterConfig
from vf_envs.phase.kernels import gauss_newton_step
from vf_envs.phase.registry import register_updater

__all__ = ["GaussNewtonConfig", "GaussNewtonUpdater", "gauss_newton_step"]


@dataclass(frozen=True)
class GaussNewtonConfig(UpdaterConfig):
    """Options of :class:`GaussNewtonUpdater`.

    Attributes:
        dt: period [s]; one GN step per period (default 1 ms, the control rate).
        tolerance: |tangential error| below which a step counts as converged [m].
    """

    dt: float = 0.001
    tolerance: float = 1e-6

    def __post_init__(self) -> None:
        super().__post_init__()
        positive_float("tolerance", self.tolerance)


@register_updater("gn")
class GaussNewtonUpdater(PhaseUpdater):
    """One Gauss-Newton step of eq. 7 per tick.

    Diagnostics: ``residual`` is the tangential error |μ'ᵀ(x - μ)|/|μ'| [m]
    before the step.
    """

    Config = GaussNewtonConfig
    advance_kernel = "gn"

    def prepare(self, curve: Curve, s0: float) -> None:
        pass

    def advance(self, x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, float]:
        """One step of eq. 7 (:func:`vf_envs.phase.kernels.advance`, the env's loop runs the same kernel)."""
        return self._advanced("gn", x, xdot)

    def _kernel_diagnostics(self, residual: float) -> Diagnostics:
        return Diagnostics(1, residual, residual <= self.config.tolerance)
