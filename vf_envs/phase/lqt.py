"""Minimum-jerk LQT / MPC phase update (paper Sec. III, eqs. 12-16, Alg. 1).

The phase is the output of a chain of three integrators driven by the jerk
u (eq. 13): z = [s, ṡ, s̈], z_{t+1} = A z_t + B u_t. Over a window of T_W
states the updater minimises (eq. 12)

    Σ_k f_kᵀ Q f_k + R Σ_k u_k²,
    f_k = [x_k - μ(s_k);  ẋ - μ'(s_k) ṡ_k;  s̈_k],   Q = diag(c1·1₃, c2·1₃, c3),

by Gauss-Newton on the control sequence (eqs. 14-16) until ‖Δu‖ < Δ_min or
I_MAX iterations. x_k is the measured EE position as the window sees it
(``x_prediction``): "hold" keeps x_k = x, the literal f(x_t̄, s) of
Algorithm 1; "constant_velocity" predicts x_k = x + kΔt·ẋ. Holding x makes
the phase lag a moving EE by about ẋ times the window's effective delay
(8.7 mm at 7 cm/s and Δt = 10 ms, whatever T_W; BENCHMARKS.md), and the
spring K(μ̂ - μ) then resists the user along the tangent; the prediction
removes the lag (docs/design.md §7.1).

Reading of Algorithm 1 (the printed one is inconsistent: T_W vs T_W - 1
controls, and the state advanced inside the iteration loop): the standard
MPC reading is used -- iterate from the fixed current state, commit one step
with u_1, then shift u by one step as the warm start of the next solve.
Δu of the converged iteration is applied (the printed loop discards it).

Choices the paper leaves open (all configurable):

* ``dt`` (Δt) = 10 ms and ``horizon`` (T_W) = 50 states: the window spans
  0.49 s. It must span ≳ 0.3 s, or the jerk cost R dominates and the phase
  barely moves (Δt = 1 ms with T_W = 50 does not work). The solve runs once
  per ``dt`` (100 Hz); :meth:`LQTUpdater.propagate` holds the committed jerk
  in between.
* ``max_iterations`` (I_MAX) = 10 and ``tolerance`` (Δ_min) = 1e-2 m/s³;
  with the warm start most solves converge in one or two iterations.
* ``input_matrix``: "exact" (default) uses the zero-order-hold
  discretisation of the triple integrator, B = [Δt³/6, Δt²/2, Δt]ᵀ, so the
  jerk acts within the step and the held-jerk propagation between solves
  is exact; "paper" uses eq. 13 as printed, B = [0, 0, Δt]ᵀ. A is eq. 13's.
* ``solver``: "riccati" (default, O(T_W), compiled) or "batch" (eq. 16
  verbatim, O(T_W³), numpy); they agree to ~1e-12.

Weights (``preset``): "target_following" c1 = 400, c2 = 0.14, c3 = 0.01,
R = 1e-5 (Sec. IV-C); "center_reaching" c1 = 47.8, c2 = 0.02, c3 = 0.01,
R = 1e-5 (Sec. IV-B). Both hold x over the window (``x_prediction``),
as Algorithm 1 is printed (docs/design.md §7.1). Anything given
explicitly overrides the preset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl

from vf_envs._validation import choice, integer, nonnegative_float, nonnegative_weights, positive_float
from vf_envs.curves import Curve
from vf_envs.curves.bases import evaluate_reference
from vf_envs.errors import VFError
from vf_envs.phase import _lqt_kernel as lk
from vf_envs.phase import kernels
from vf_envs.phase.base import Diagnostics, PhaseState, PhaseUpdater, UpdaterConfig
from vf_envs.phase.registry import register_updater

__all__ = ["PRESETS", "X_PREDICTIONS", "LQTConfig", "LQTDiagnostics", "LQTUpdater", "discrete_system"]

#: The paper's weights (Q = diag(c1·1₃, c2·1₃, c3), R) per task, and x held over the window in both: Algorithm
#: 1's f(x_t̄, s), as printed (docs/design.md §7.1; "constant_velocity" is the option that removes the lag).
PRESETS: dict[str, dict[str, float | str]] = {
    "target_following": {
        "position_weight": 400.0,
        "velocity_weight": 0.14,
        "acceleration_weight": 0.01,
        "control_weight": 1e-5,
        "x_prediction": "hold",
    },
    "center_reaching": {
        "position_weight": 47.8,
        "velocity_weight": 0.02,
        "acceleration_weight": 0.01,
        "control_weight": 1e-5,
        "x_prediction": "hold",
    },
}

#: Largest window T_W (one Gauss-Newton iteration of the Riccati solver takes ≈ 15 ms there).
MAX_HORIZON = 10_000
#: Largest window of the batch solver (a dense (T_W-1)² system, O(T_W³): ≈ 55 ms per iteration at 400).
MAX_BATCH_HORIZON = 400

#: Values of ``x_prediction``.
X_PREDICTIONS = ("hold", "constant_velocity")

_PRESET_FIELDS = ("position_weight", "velocity_weight", "acceleration_weight", "control_weight", "x_prediction")


def discrete_system(dt: float, input_matrix: str = "exact") -> tuple[np.ndarray, np.ndarray]:
    """A (3x3) and B (3,) of the jerk-driven triple integrator over ``dt`` (eq. 13)."""
    a = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    if input_matrix == "exact":
        b = np.array([dt**3 / 6.0, 0.5 * dt * dt, dt])
    else:
        b = np.array([0.0, 0.0, dt])
    return a, b


@dataclass(frozen=True)
class LQTConfig(UpdaterConfig):
    """Options of :class:`LQTUpdater` (see the module docstring for the choices).

    Attributes:
        dt: Δt, the model step and the solve period [s].
        horizon: T_W, states in the window (including the current one), >= 3.
        max_iterations: I_MAX, Gauss-Newton iterations per solve, >= 1.
        tolerance: Δ_min, stop when ‖Δu‖ < tolerance [m/s³].
        preset: "target_following", "center_reaching" or None; supplies the
            weights not given explicitly.
        position_weight: c1 [1/m²], scalar or per axis, >= 0.
        velocity_weight: c2 [s²/m²], scalar or per axis, >= 0.
        acceleration_weight: c3 [s⁴/m²], >= 0.
        control_weight: R [s⁶/m²], > 0.
        solver: "riccati" or "batch".
        input_matrix: "exact" or "paper".
        x_prediction: "hold" (x constant over the window, Algorithm 1 as
            printed; both presets, and the default) or "constant_velocity"
            (x + kΔt·ẋ).
    """

    dt: float = 0.01
    horizon: int = 50
    max_iterations: int = 10
    tolerance: float = 1e-2
    preset: str | None = "target_following"
    position_weight: float | tuple[float, float, float] | None = None
    velocity_weight: float | tuple[float, float, float] | None = None
    acceleration_weight: float | None = None
    control_weight: float | None = None
    solver: str = "riccati"
    input_matrix: str = "exact"
    x_prediction: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        integer("horizon", self.horizon, minimum=3, maximum=MAX_HORIZON)
        if self.solver == "batch" and self.horizon > MAX_BATCH_HORIZON:
            raise VFError(f"horizon={self.horizon} with solver='batch' (eq. 16, O(T_W³) time and O(T_W²) memory): "
                          f"at most {MAX_BATCH_HORIZON}; solver='riccati' is O(T_W)")  # fmt: skip
        integer("max_iterations", self.max_iterations, minimum=1)
        positive_float("tolerance", self.tolerance)
        choice("solver", self.solver, ("riccati", "batch"))
        choice("input_matrix", self.input_matrix, ("exact", "paper"))
        defaults: dict[str, float | str] = {"x_prediction": "hold"}
        if self.preset is not None:
            defaults = PRESETS[choice("preset", self.preset, tuple(PRESETS))]
        for name in _PRESET_FIELDS:
            if getattr(self, name) is None:
                if name not in defaults:
                    raise VFError(f"{name} is required when preset is None")
                object.__setattr__(self, name, defaults[name])
        choice("x_prediction", self.x_prediction, X_PREDICTIONS)
        object.__setattr__(self, "position_weight", tuple(nonnegative_weights("position_weight", self.position_weight)))
        object.__setattr__(self, "velocity_weight", tuple(nonnegative_weights("velocity_weight", self.velocity_weight)))
        nonnegative_float("acceleration_weight", self.acceleration_weight)
        positive_float("control_weight", self.control_weight)


@dataclass(frozen=True)
class LQTDiagnostics(Diagnostics):
    """Diagnostics of one LQT solve.

    Attributes:
        residual: ‖Δu‖ of the last Gauss-Newton iteration [m/s³].
        cost: the window cost (12) at the start of that iteration.
    """

    cost: float = 0.0


@register_updater("lqt")
class LQTUpdater(PhaseUpdater):
    """Minimum-jerk phase by receding-horizon LQT (Algorithm 1, MPC reading)."""

    Config = LQTConfig
    advance_kernel = "lqt"  # the Riccati solver's; "batch" runs in Python (compiled_kernels)
    propagate_kernel = "jerk"

    def __init__(self, **options) -> None:
        super().__init__(**options)
        cfg = self.config
        self._A, self._B = discrete_system(cfg.dt, cfg.input_matrix)
        self._qp = np.array(cfg.position_weight)
        self._qv = np.array(cfg.velocity_weight)
        T = cfg.horizon
        #: Prediction step of x over the window [s]: stage k sees x + k h ẋ.
        self._lead_step = cfg.dt if cfg.x_prediction == "constant_velocity" else 0.0
        self._params = np.zeros(kernels.N_KERNEL_PARAMS)
        self._params[kernels.K_EXACT_INPUT] = 1.0 if cfg.input_matrix == "exact" else 0.0
        self._params[kernels.K_LQT :] = lk.lqt_parameters(
            self._A, self._B, self._qp, self._qv, float(cfg.acceleration_weight), float(cfg.control_weight),
            cfg.max_iterations, cfg.tolerance, self._lead_step, T,
        )  # fmt: skip
        # The solver's arrays, allocated once: the warm start u, the last solve's diagnostics and jerk, work space.
        self._work = np.zeros(lk.work_size(T))
        if cfg.solver == "batch":
            self._Ss, self._Su = self._transfer_matrices()

    @property
    def _u(self) -> np.ndarray:
        """The warm start u (T_W - 1,): a view of the work array, made on each use.

        A copy or an unpickled updater then views its own array, not a copy of the original's.
        """
        return self._work[lk.W_U : lk.W_U + self.config.horizon - 1]

    @property
    def controls(self) -> np.ndarray:
        """Copy of the warm-start jerk sequence u (T_W - 1,) [m/s³]."""
        return self._u.copy()

    def prepare(self, curve: Curve, s0: float) -> None:
        self._work[:] = 0.0  # no warm start, no jerk held

    def advance(self, x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, float]:
        """One solve and its committed step (:func:`vf_envs.phase._lqt_kernel.lqt_step`).

        The env's loop runs the same kernel on the same arrays; the batch
        solver (eq. 16) runs in numpy.
        """
        if self.config.solver == "riccati":
            return self._advanced("lqt", x, xdot)
        z0, z1 = self._state.as_array(), np.empty(4)
        it, du_norm, converged, cost = self._solve_batch(z0, x, xdot)
        lk.lqt_commit(self._params[kernels.K_LQT :], self._work, z0, it, du_norm, converged, cost, z1)
        self._diagnostics = self._kernel_diagnostics(float(du_norm))
        return float(z1[0]), float(z1[1]), float(z1[2])

    def propagate(self, tau: float) -> PhaseState:
        """State ``tau`` seconds after the last solve, with its jerk held.

        ``discrete_system(tau) @ z + B(tau) u``, written out
        (:func:`vf_envs.phase.kernels.propagate`): for "exact" the continuous
        triple integrator; for "paper" s̈ steps by u·tau.
        """
        return self._propagated("jerk", tau)

    @property
    def held_jerk(self) -> float:
        """The first jerk of the last solve [m/s³], held until the next."""
        return float(self._work[lk.W_JERK])

    def kernel_parameters(self) -> np.ndarray:
        return self._params

    def kernel_work(self) -> np.ndarray:
        return self._work

    def compiled_kernels(self) -> tuple[int, int, np.ndarray]:
        advance, propagate, params = super().compiled_kernels()
        if self.config.solver == "batch" and advance == kernels.ADVANCE_KERNELS["lqt"]:
            advance = kernels.ADVANCE_KERNELS["python"]  # eq. 16 verbatim is numpy
        return advance, propagate, params

    def _kernel_diagnostics(self, residual: float) -> LQTDiagnostics:
        work = self._work
        return LQTDiagnostics(int(work[lk.W_ITERATIONS]), residual, bool(work[lk.W_CONVERGED]), float(work[lk.W_COST]))

    # ---------------------------------------------------------- batch (eq. 16)
    def _transfer_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """S_s (3T x 3), S_u (3T x (T - 1)) with z = S_s z_0 + S_u u."""
        T, A, B = self.config.horizon, self._A, self._B
        Ss = np.zeros((3 * T, 3))
        Su = np.zeros((3 * T, T - 1))
        power = np.eye(3)
        for k in range(T):
            Ss[3 * k : 3 * k + 3] = power
            power = A @ power
        for k in range(1, T):
            for j in range(k):  # z_k depends on u_j through A^{k-1-j} B
                Su[3 * k : 3 * k + 3, j] = np.linalg.matrix_power(A, k - 1 - j) @ B
        return Ss, Su

    def _solve_batch(self, z0: np.ndarray, x: np.ndarray, xdot: np.ndarray) -> tuple[int, float, bool, float]:
        cfg, T = self.config, self.config.horizon
        qd = np.concatenate([self._qp, self._qv, [cfg.acceleration_weight]])
        r = float(cfg.control_weight)
        su3 = self._Su.reshape(T, 3, T - 1)
        u = self._u
        du_norm, cost = np.inf, 0.0
        for it in range(1, cfg.max_iterations + 1):
            z = (self._Ss @ z0 + self._Su @ u).reshape(T, 3)
            mu, d1, d2 = evaluate_reference(self._curve.kernel_segments, z[:, 0])
            sd = z[:, 1:2]
            x_window = x + (self._lead_step * np.arange(T))[:, None] * xdot  # x_k = x + k h ẋ
            f = np.concatenate([x_window - mu, xdot - d1 * sd, z[:, 2:3]], axis=1)  # (T, 7)
            jac = np.zeros((T, 7, 3))
            jac[:, 0:3, 0] = -d1
            jac[:, 3:6, 0] = -d2 * sd
            jac[:, 3:6, 1] = -d1
            jac[:, 6, 2] = 1.0
            js = np.einsum("kij,kjt->kit", jac, su3).reshape(7 * T, T - 1)
            qw = np.tile(qd, T)
            cost = float(np.sum(qd * f * f) + r * u @ u)
            hess = js.T @ (qw[:, None] * js) + r * np.eye(T - 1)
            grad = js.T @ (qw * f.reshape(-1)) + r * u
            du = -sl.solve(hess, grad, assume_a="pos")
            u += du
            du_norm = float(np.linalg.norm(du))
            if du_norm < cfg.tolerance:
                return it, du_norm, True, cost
        return cfg.max_iterations, du_norm, False, cost
