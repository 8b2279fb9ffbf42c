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
from vf_envs.errors import VFError
from vf_envs.phase import kernels
from vf_envs.phase.base import PhaseUpdater, UpdaterConfig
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
    advance_kernel = "vm"

    def __init__(self, **options) -> None:
        super().__init__(**options)
        self._params = np.zeros(kernels.N_KERNEL_PARAMS)
        self._params[kernels.K_STIFFNESS : kernels.K_STIFFNESS + 3] = self.config.stiffness
        self._params[kernels.K_DAMPING : kernels.K_DAMPING + 3] = self.config.damping

    def prepare(self, curve: Curve, s0: float) -> None:
        pass

    def kernel_parameters(self) -> np.ndarray:
        return self._params.copy()

    def advance(self, x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, float]:
        """One Euler step of eq. 20 (:func:`vf_envs.phase.kernels.advance`, the env's loop runs the same kernel)."""
        return self._advanced("vm", x, xdot)
