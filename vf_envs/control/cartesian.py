"""Cartesian inverse-dynamics (operational-space) controller.

Tracks a position reference (μ̂, μ̂̇, μ̂̈) from the admittance with a fixed
orientation (paper Sec. IV-A: "inverse dynamics position control in
Cartesian space", orientation kept fixed; Siciliano et al., ref. [6],
Ch. 8; Khatib 1987):

    a   = [μ̂̈ + Kp (μ̂ - x) + Kd (μ̂̇ - ẋ);  Kr e_R - Dr ω]
    Λ   = (J M⁻¹ Jᵀ)⁻¹
    τ   = Jᵀ Λ a + h(q, q̇) - Jᵀ [F; 0] + (I - Jᵀ Λ J M⁻¹) τ₀,
    τ₀  = Kn (q_home - q) - Dn q̇

with h = ``qfrc_bias`` (gravity, Coriolis, centrifugal), e_R the
orientation error ½ Σ_i r_i × r_i,des, and τ₀ a joint-space posture
projected into the dynamically consistent null space (it needs only
M⁻¹Jᵀ, so M⁻¹ itself is never formed). The term -Jᵀ F cancels the
measured external force at the EE (Siciliano et al., Sec. 9.3, inverse
dynamics with contact-force compensation), so the EE follows the
admittance's μ̂ instead of yielding to the push; pass F = 0 to leave it
out. The J̇q̇ term of the task acceleration is neglected (it is small at
hand speeds; the feedback absorbs it). Torques are clipped to the limits.

Pure arrays in, torques out: MuJoCo is used only by the caller (which
supplies J from ``mj_jacSite`` and J M⁻¹ from ``mj_solveM``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs._validation import nonnegative_float, positive_float

__all__ = ["CartesianGains", "osc_torque"]


@dataclass(frozen=True)
class CartesianGains:
    """Gains of the operational-space controller.

    Attributes:
        stiffness: Kp, translational [1/s²] (acceleration per metre of error).
        damping: Kd [1/s]; default 2√Kp (critical).
        rotational_stiffness: Kr [1/s²].
        rotational_damping: Dr [1/s]; default 2√Kr.
        null_stiffness: Kn, posture [N m/rad].
        null_damping: Dn [N m s/rad].
        regularization: added to J M⁻¹ Jᵀ before inversion (near singular
            configurations) [m²/(kg)] -- tiny, not a tuning knob.
    """

    stiffness: float = 1600.0
    damping: float | None = None
    rotational_stiffness: float = 1600.0
    rotational_damping: float | None = None
    null_stiffness: float = 10.0
    null_damping: float = 2.0
    regularization: float = 1e-8

    def __post_init__(self) -> None:
        positive_float("stiffness", self.stiffness)
        positive_float("rotational_stiffness", self.rotational_stiffness)
        if self.damping is None:
            object.__setattr__(self, "damping", 2.0 * float(np.sqrt(self.stiffness)))
        if self.rotational_damping is None:
            object.__setattr__(self, "rotational_damping", 2.0 * float(np.sqrt(self.rotational_stiffness)))
        nonnegative_float("damping", self.damping)
        nonnegative_float("rotational_damping", self.rotational_damping)
        nonnegative_float("null_stiffness", self.null_stiffness)
        nonnegative_float("null_damping", self.null_damping)
        nonnegative_float("regularization", self.regularization)

    def as_array(self) -> np.ndarray:
        """[Kp, Kd, Kr, Dr, Kn, Dn, reg] for :func:`osc_torque`."""
        return np.array([self.stiffness, self.damping, self.rotational_stiffness, self.rotational_damping,
                         self.null_stiffness, self.null_damping, self.regularization])  # fmt: skip


@kernel
def osc_torque(jac, jminv, bias, q, qd, x, rot, x_des, xd_des, xdd_des, rot_des, q_home, gains, tau_limit, tau,
               force):  # pragma: no cover  # fmt: skip
    """Fill ``tau`` (n,) with the controller torque.

    Args:
        jac: (6, n) site Jacobian [linear; angular].
        jminv: (6, n) J M⁻¹ (rows M⁻¹ J_iᵀ, as ``mj_solveM`` returns them).
        bias: (n,) qfrc_bias.
        q, qd: (n,) joint positions and velocities.
        x: (3,) site position; rot: (3, 3) site rotation (columns = axes).
        x_des, xd_des, xdd_des: (3,) reference position, velocity, acceleration.
        rot_des: (3, 3) desired rotation.
        q_home: (n,) posture target.
        gains: CartesianGains.as_array().
        tau_limit: (n,) symmetric torque limits.
        tau: (n,) output.
        force: (3,) measured external force at the EE to compensate [N].
    """
    n = q.shape[0]
    kp, kd, kr, dr, kn, dn, reg = gains[0], gains[1], gains[2], gains[3], gains[4], gains[5], gains[6]
    v = np.zeros(6)
    for i in range(6):
        acc = 0.0
        for j in range(n):
            acc += jac[i, j] * qd[j]
        v[i] = acc
    a = np.empty(6)
    for i in range(3):
        a[i] = xdd_des[i] + kp * (x_des[i] - x[i]) + kd * (xd_des[i] - v[i])
    # e_R = ½ Σ_k r_k × r_k,des (columns of the rotation matrices)
    er = np.zeros(3)
    for k in range(3):
        r0, r1, r2 = rot[0, k], rot[1, k], rot[2, k]
        d0, d1, d2 = rot_des[0, k], rot_des[1, k], rot_des[2, k]
        er[0] += 0.5 * (r1 * d2 - r2 * d1)
        er[1] += 0.5 * (r2 * d0 - r0 * d2)
        er[2] += 0.5 * (r0 * d1 - r1 * d0)
    for i in range(3):
        a[3 + i] = kr * er[i] - dr * v[3 + i]
    # Λ⁻¹ = J M⁻¹ Jᵀ (symmetric positive definite): Cholesky once, two solves.
    chol = np.zeros((6, 6))
    for i in range(6):
        for j in range(i + 1):
            acc = reg if i == j else 0.0
            for k in range(n):
                acc += jminv[i, k] * jac[j, k]
            for k in range(j):
                acc -= chol[i, k] * chol[j, k]
            if i == j:
                chol[i, i] = np.sqrt(acc) if acc > 0.0 else 1e-12
            else:
                chol[i, j] = acc / chol[j, j]
    f = _chol_solve(chol, a)
    tau0 = np.empty(n)
    for j in range(n):
        tau0[j] = kn * (q_home[j] - q[j]) - dn * qd[j]
    # Null-space projection: τ₀ - Jᵀ Λ (J M⁻¹ τ₀)
    g = _chol_solve(chol, jminv @ tau0)
    for j in range(n):
        acc = bias[j] + tau0[j]
        for i in range(6):
            acc += jac[i, j] * (f[i] - g[i])
        for i in range(3):
            acc -= jac[i, j] * force[i]
        lim = tau_limit[j]
        if acc > lim:
            acc = lim
        elif acc < -lim:
            acc = -lim
        tau[j] = acc


@kernel
def _chol_solve(chol, b):  # pragma: no cover - compiled
    """Solve (L Lᵀ) y = b for a 6x6 lower-triangular L."""
    y = np.empty(6)
    for i in range(6):
        acc = b[i]
        for k in range(i):
            acc -= chol[i, k] * y[k]
        y[i] = acc / chol[i, i]
    for i in range(5, -1, -1):
        acc = y[i]
        for k in range(i + 1, 6):
            acc -= chol[k, i] * y[k]
        y[i] = acc / chol[i, i]
    return y
