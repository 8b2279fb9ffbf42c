"""Compiled Gauss-Newton / Riccati solve of the LQT phase problem (internal).

One call runs up to ``max_iter`` Gauss-Newton iterations of eqs. 14-16 on
the control sequence ``u`` (in place), each solving the linearised problem
by a backward Riccati recursion and a forward pass -- O(T_W) instead of the
O(T_W³) of the condensed form (eq. 16). The numpy batch solver in
:mod:`vf_envs.phase.lqt` is the reference it is tested against.

Window: states z_0 (current, fixed) ... z_{T-1}, controls u_0 ... u_{T-2},
z_{k+1} = A z_k + B u_k. Cost Σ_k f_kᵀ Q f_k + R Σ_k u_k², with
f_k = [x_k - μ(s_k); ẋ - μ'(s_k) ṡ_k; s̈_k] and Q = diag(qp, qv, qa) (eq. 12),
x_k = x + k h ẋ the EE position predicted over the window (h = Δt for the
constant-velocity prediction, h = 0 to hold x, the literal reading).

:func:`lqt_step` is one update of the updater: the solve from the current
state with the warm start, the committed step z_1 = A z_0 + B u_0 and the
shift of u by one step. Its parameters are one float64 array (the ``L_*``
layout, :func:`lqt_parameters`) and everything it keeps between updates is
one work array (the ``W_*`` layout, :func:`work_size`): the LQT object and
the env's compiled loop run it on the same arrays.
"""

from __future__ import annotations

import math

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs.curves._kernels import eval_point_near
from vf_envs.errors import VFError

__all__ = ["N_LQT_PARAMS", "W_COST", "W_CONVERGED", "W_ITERATIONS", "W_JERK", "W_RESIDUAL", "W_U", "lqt_commit",
           "lqt_parameters", "lqt_riccati_solve", "lqt_step", "work_size", "work_views"]

# The parameters: A (3x3, row-major), B (3,), qp (3,), qv (3,), qa, r, I_MAX, Δ_min, the x prediction step h, T_W.
L_A, L_B, L_QP, L_QV, L_QA, L_R, L_MAX_IT, L_TOL, L_LEAD, L_HORIZON = 0, 9, 12, 15, 18, 19, 20, 21, 22, 23
N_LQT_PARAMS = 24
# The work array: the last solve's diagnostics and the jerk it committed, then u (T-1), Z (T, 3), Ws (T, 3, 3),
# ws (T, 3), K (T-1, 3), kff (T-1).
W_ITERATIONS, W_RESIDUAL, W_CONVERGED, W_COST, W_JERK = range(5)
_W_HEAD = 5
#: Where u starts in the work array.
W_U = _W_HEAD


def lqt_parameters(A, B, qp, qv, qa, r, max_iter, tol, lead, horizon) -> np.ndarray:
    """The parameter array of :func:`lqt_step` (the ``L_*`` layout)."""
    A = np.asarray(A, dtype=np.float64)
    if A.shape != (3, 3) or not (np.diag(A) == 1.0).all() or np.tril(A, -1).any():
        raise VFError(f"the LQT's A must be the triple integrator's, unit upper triangular (eq. 13), got {A.tolist()}")
    p = np.zeros(N_LQT_PARAMS)
    p[L_A : L_A + 9] = A.reshape(9)
    p[L_B : L_B + 3] = B
    p[L_QP : L_QP + 3] = qp
    p[L_QV : L_QV + 3] = qv
    p[L_QA], p[L_R], p[L_MAX_IT], p[L_TOL], p[L_LEAD], p[L_HORIZON] = qa, r, max_iter, tol, lead, horizon
    return p


def work_size(horizon: int) -> int:
    """The length of the work array for a window of ``horizon`` states."""
    return _W_HEAD + 20 * horizon - 5


@kernel
def work_views(work, T):  # pragma: no cover - compiled
    """(u, Z, Ws, ws, K, kff): views of ``work`` for a window of T states."""
    o = _W_HEAD
    u = work[o : o + T - 1]
    o += T - 1
    Z = work[o : o + 3 * T].reshape((T, 3))
    o += 3 * T
    Ws = work[o : o + 9 * T].reshape((T, 3, 3))
    o += 9 * T
    ws = work[o : o + 3 * T].reshape((T, 3))
    o += 3 * T
    K = work[o : o + 3 * (T - 1)].reshape((T - 1, 3))
    o += 3 * (T - 1)
    kff = work[o : o + T - 1]
    return u, Z, Ws, ws, K, kff


@kernel
def lqt_step(breaks, h0, h1, h2, params, work, s, sd, sdd, x, xd, out):  # pragma: no cover - compiled
    """One LQT update from z_0 = (s, ṡ, s̈): solve, commit z_1 = A z_0 + B u_0 into out[0:3] and u_0 into out[3].

    The solve (:func:`lqt_riccati_solve`) starts from the warm start u in
    ``work``; after it u is shifted by one step (the next solve's warm
    start) and the diagnostics and the committed jerk are stored in
    ``work[W_ITERATIONS:W_JERK + 1]``. Returns ‖Δu‖ of the last iteration.
    """
    T = int(params[L_HORIZON])
    u, Z, Ws, ws, K, kff = work_views(work, T)
    A = params[L_A : L_A + 9].reshape((3, 3))
    B = params[L_B : L_B + 3]
    z0 = np.empty(3)
    z0[0], z0[1], z0[2] = s, sd, sdd
    it, du_norm, converged, cost = lqt_riccati_solve(
        breaks, h0, h1, h2, z0, u, x, xd, params[L_LEAD], A, B, params[L_QP : L_QP + 3], params[L_QV : L_QV + 3],
        params[L_QA], params[L_R], int(params[L_MAX_IT]), params[L_TOL], Z, Ws, ws, K, kff,
    )  # fmt: skip
    lqt_commit(params, work, z0, it, du_norm, converged, cost, out)
    return du_norm


@kernel
def lqt_commit(params, work, z0, it, du_norm, converged, cost, out):  # pragma: no cover - compiled
    """Commit a solve of the warm start u in ``work``: z_1 = A z_0 + B u_0 into out[0:3], u_0 into out[3].

    Then u is shifted by one step (the next solve's warm start) and the
    solve's diagnostics and the jerk go into ``work``. Both solvers (Riccati,
    batch) commit with it.
    """
    T = int(params[L_HORIZON])
    u = work[W_U : W_U + T - 1]
    A = params[L_A : L_A + 9].reshape((3, 3))
    B = params[L_B : L_B + 3]
    jerk = u[0]
    for i in range(3):
        acc = B[i] * jerk
        for j in range(3):
            acc += A[i, j] * z0[j]
        out[i] = acc
    out[3] = jerk
    for k in range(T - 2):  # warm start: shift by one step
        u[k] = u[k + 1]
    work[W_ITERATIONS], work[W_RESIDUAL], work[W_CONVERGED], work[W_COST] = it, du_norm, converged, cost
    work[W_JERK] = jerk


@kernel
def _stage_terms(breaks, h0, h1, h2, z, x, xd, lead, qp, qv, qa, ev, W, w, seg):  # pragma: no cover
    """Fill W = JᵀQJ (3x3), w = JᵀQf (3,) at state z, x predicted ``lead`` s ahead; return (fᵀQf, μ's segment).

    ``seg``: the curve segment of the previous stage, where the search for this one's starts.
    """
    seg = eval_point_near(breaks, h0, h1, h2, z[0], ev, seg)
    sd = z[1]
    sdd = z[2]
    w00 = 0.0
    w01 = 0.0
    w11 = 0.0
    g0 = 0.0
    g1 = 0.0
    cost = qa * sdd * sdd
    for d in range(3):
        d1 = ev[1, d]
        a = ev[2, d] * sd  # ∂(μ'ṡ)/∂s
        e = x[d] + lead * xd[d] - ev[0, d]
        ev_ = xd[d] - d1 * sd
        w00 += qp[d] * d1 * d1 + qv[d] * a * a
        w01 += qv[d] * a * d1
        w11 += qv[d] * d1 * d1
        g0 -= qp[d] * d1 * e + qv[d] * a * ev_
        g1 -= qv[d] * d1 * ev_
        cost += qp[d] * e * e + qv[d] * ev_ * ev_
    W[0, 0] = w00
    W[0, 1] = w01
    W[1, 0] = w01
    W[1, 1] = w11
    W[0, 2] = 0.0
    W[2, 0] = 0.0
    W[1, 2] = 0.0
    W[2, 1] = 0.0
    W[2, 2] = qa
    w[0] = g0
    w[1] = g1
    w[2] = qa * sdd
    return cost, seg


@kernel
def lqt_riccati_solve(
    breaks, h0, h1, h2, z0, u, x, xd, h, A, B, qp, qv, qa, r, max_iter, tol, Z, Ws, ws, K, kff
):  # pragma: no cover - compiled
    """Gauss-Newton iterations on ``u`` (modified in place).

    ``h`` is the prediction step of x over the window: stage k sees
    x + k h ẋ (h = Δt: constant velocity; 0: x held).
    Work arrays (preallocated by the caller, T = len(u) + 1): Z (T, 3),
    Ws (T, 3, 3), ws (T, 3), K (T - 1, 3), kff (T - 1,).

    Returns:
        (iterations, ‖Δu‖ of the last iteration, converged, cost before it).
    """
    T = u.shape[0] + 1
    ev = np.empty((3, 3))
    a01, a02, a12 = A[0, 1], A[0, 2], A[1, 2]  # eq. 13's A: unit upper triangular (lqt_parameters checks it)
    b0, b1, b2 = B[0], B[1], B[2]
    du_norm = math.inf
    cost = 0.0
    it = 0
    converged = False
    while it < max_iter:
        it += 1
        # Roll out the linear dynamics (13) from the fixed current state.
        for i in range(3):
            Z[0, i] = z0[i]
        for k in range(T - 1):
            Z[k + 1, 0] = Z[k, 0] + a01 * Z[k, 1] + a02 * Z[k, 2] + b0 * u[k]
            Z[k + 1, 1] = Z[k, 1] + a12 * Z[k, 2] + b1 * u[k]
            Z[k + 1, 2] = Z[k, 2] + b2 * u[k]
        # Quadratic model of every stage (14).
        cost = 0.0
        seg = -1
        for k in range(T):
            c, seg = _stage_terms(breaks, h0, h1, h2, Z[k], x, xd, k * h, qp, qv, qa, ev, Ws[k], ws[k], seg)
            cost += c
        for k in range(T - 1):
            cost += r * u[k] * u[k]
        # Backward Riccati recursion of the linearised problem (15), on the structure of eq. 13's A (unit upper
        # triangular: a01 = a12 = Δt, a02 = Δt²/2) and of P (symmetric: its upper triangle).
        p0, p1, p2 = ws[T - 1, 0], ws[T - 1, 1], ws[T - 1, 2]
        p00, p01, p02 = Ws[T - 1, 0, 0], Ws[T - 1, 0, 1], Ws[T - 1, 0, 2]
        p11, p12, p22 = Ws[T - 1, 1, 1], Ws[T - 1, 1, 2], Ws[T - 1, 2, 2]
        for k in range(T - 2, -1, -1):
            pb0 = p00 * b0 + p01 * b1 + p02 * b2  # P B
            pb1 = p01 * b0 + p11 * b1 + p12 * b2
            pb2 = p02 * b0 + p12 * b1 + p22 * b2
            quu = r + b0 * pb0 + b1 * pb1 + b2 * pb2
            qu = r * u[k] + b0 * p0 + b1 * p1 + b2 * p2
            q0 = pb0  # Quz = Bᵀ P A = (Aᵀ P B)ᵀ
            q1 = a01 * pb0 + pb1
            q2 = a02 * pb0 + a12 * pb1 + pb2
            inv = 1.0 / quu
            K[k, 0] = -q0 * inv
            K[k, 1] = -q1 * inv
            K[k, 2] = -q2 * inv
            kff[k] = -qu * inv
            g = qu * inv
            n0 = ws[k, 0] + p0 - q0 * g  # p <- w + Aᵀ p - Quz qu / quu
            n1 = ws[k, 1] + a01 * p0 + p1 - q1 * g
            n2 = ws[k, 2] + a02 * p0 + a12 * p1 + p2 - q2 * g
            p0, p1, p2 = n0, n1, n2
            m01 = a01 * p00 + p01  # M = P A (its first column is P's)
            m02 = a02 * p00 + a12 * p01 + p02
            m11 = a01 * p01 + p11
            m12 = a02 * p01 + a12 * p11 + p12
            m22 = a02 * p02 + a12 * p12 + p22
            s11 = a01 * m01 + m11  # Aᵀ P A = Aᵀ M, symmetric
            s12 = a01 * m02 + m12
            s22 = a02 * m02 + a12 * m12 + m22
            # P <- W + Aᵀ P A - Quz Quzᵀ / quu
            p00, p01, p02 = (Ws[k, 0, 0] + p00 - q0 * q0 * inv, Ws[k, 0, 1] + m01 - q0 * q1 * inv,
                             Ws[k, 0, 2] + m02 - q0 * q2 * inv)
            p11, p12, p22 = (Ws[k, 1, 1] + s11 - q1 * q1 * inv, Ws[k, 1, 2] + s12 - q1 * q2 * inv,
                             Ws[k, 2, 2] + s22 - q2 * q2 * inv)
        # Forward pass: Δu_k = kff_k + K_k Δz_k, Δz_0 = 0 (the state is fixed).
        d0 = d1 = d2 = 0.0
        norm2 = 0.0
        for k in range(T - 1):
            du = kff[k] + K[k, 0] * d0 + K[k, 1] * d1 + K[k, 2] * d2
            u[k] += du
            norm2 += du * du
            d0, d1, d2 = d0 + a01 * d1 + a02 * d2 + b0 * du, d1 + a12 * d2 + b1 * du, d2 + b2 * du
        du_norm = math.sqrt(norm2)
        if du_norm < tol:
            converged = True
            break
    return it, du_norm, converged, cost
