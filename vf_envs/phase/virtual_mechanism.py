"""Virtual-mechanism phase update (paper eqs. 18-20; Raiola et al., IROS 2015).

A spring-damper F = K(x - μ) + B(ẋ - μ̇) (eq. 18) joins the EE to a point
sliding on the curve; requiring that it does no work along the curve,
μ'ᵀF = 0 (eq. 19), gives the phase rate

    ṡ = (μ'ᵀ B μ')⁻¹ μ'ᵀ (K (x - μ) + B ẋ)                        (eq. 20)

integrated here by explicit Euler at the updater's period, with s̈ by a
backward difference of ṡ. K and B default to the admittance values of
eq. 17 (k = 200 N/m, b = 15 N s/m), as in the paper. The rate never divides
by the EDS margin, so it stays bounded near the centre of curvature.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vf_envs._validation import nonnegative_weights
from vf_envs.curves import Curve
from vf_envs.curves._kernels import eval_point
from vf_envs.errors import VFError
from vf_envs.phase.base import Diagnostics, PhaseUpdater, UpdaterConfig
from vf_envs.phase.registry import register_updater

__all__ = ["VirtualMechanismConfig", "VirtualMechanismUpdater"]


@dataclass(frozen=True)
class VirtualMechanismConfig(UpdaterConfig):
    """Options of :class:`VirtualMechanismUpdater`.

    Attributes:
        dt: integration period [s] (default 1 ms, the control rate).
        stiffness: diagonal of K [N/m], a scalar or 3 values, >= 0.
        damping: diagonal of B [N s/m], a scalar or 3 values, > 0.
    """

    dt: float = 0.001
    stiffness: float | tuple[float, float, float] = 200.0
    damping: float | tuple[float, float, float] = 15.0

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "stiffness", tuple(nonnegative_weights("stiffness", self.stiffness)))
        damping = nonnegative_weights("damping", self.damping)
        if (damping <= 0).any():
            raise VFError(f"damping must be > 0 on every axis, got {damping.tolist()}")
        object.__setattr__(self, "damping", tuple(damping))


@register_updater("vm")
class VirtualMechanismUpdater(PhaseUpdater):
    """Eq. 20 integrated at the updater's period.

    Diagnostics: ``residual`` is the tangential spring-damper force
    |μ'ᵀ(K(x - μ) + B(ẋ - μ'ṡ))| [N] after the step (zero by construction
    up to the Euler step).
    """

    Config = VirtualMechanismConfig

    def prepare(self, curve: Curve, s0: float) -> None:
        self._buf = np.empty((3, 3))
        self._k = np.array(self.config.stiffness)
        self._b = np.array(self.config.damping)

    def advance(self, x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, float]:
        st, seg, dt = self._state, self._curve.segments, self.config.dt
        eval_point(seg.breaks, seg.c0, seg.c1, seg.c2, st.s, self._buf)
        mu, d1 = self._buf[0], self._buf[1]
        sdot = float(d1 @ (self._k * (x - mu) + self._b * xdot)) / float(d1 @ (self._b * d1))
        residual = abs(float(d1 @ (self._k * (x - mu) + self._b * (xdot - d1 * sdot))))
        self._diagnostics = Diagnostics(1, residual, True)
        return st.s + sdot * dt, sdot, (sdot - st.sdot) / dt
