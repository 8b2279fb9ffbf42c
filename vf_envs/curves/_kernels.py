"""Compiled evaluation of piecewise-Bernstein curves (internal).

A curve is stored as Bézier segments: breakpoints ``breaks`` (m + 1,) and,
for each derivative order, control points ``c`` of shape (m, n, 3) in the
Bernstein basis of the local coordinate ``u = (s - breaks[j]) / h_j``. These
kernels evaluate μ, μ', μ'' at arc-length coordinates with the package's
extrapolation rule: outside [0, L] the curve continues along its end
tangent (μ'' = 0 there). They take the control points in Horner form,
``h0, h1, h2`` (:func:`horner_form`, :attr:`BezierSegments.h0
<vf_envs.curves.bases.BezierSegments>` ...). :class:`scipy.interpolate.BPoly`
evaluates the Bernstein representation and is the reference they are tested
against.
"""

from __future__ import annotations

import math

import numpy as np

from vf_envs._numba_cache import kernel

__all__ = ["NEAREST_CAP", "bernstein_into", "eval_many", "eval_point", "eval_point_inlined", "eval_point_near",
           "horner_form", "nearest_candidates", "nearest_many", "refine_nearest"]


def horner_form(coef: np.ndarray) -> np.ndarray:
    """The control points ``coef`` (m, n, 3) times their binomial coefficients C(n - 1, i): what the kernels take.

    Σ_i c_i C(n-1, i) u^i (1-u)^(n-1-i) = (1-u)^(n-1) Σ_i (c_i C(n-1, i)) t^i with t = u/(1-u): with the
    binomials folded into the coefficients once, each evaluation is a plain Horner scheme (no division in its
    chain). C(n-1, i) is an integer, exact in float64 (n <= 1000), so each product is rounded once.
    """
    coef = np.asarray(coef, dtype=np.float64)
    deg = coef.shape[1] - 1
    binom = np.array([math.comb(deg, i) for i in range(deg + 1)], dtype=np.float64)
    out = np.ascontiguousarray(coef * binom[None, :, None])
    out.setflags(write=False)
    return out


@kernel(inline="always")
def bernstein_into(hcoef, j, u, out, row):  # pragma: no cover - compiled
    """out[row, :] = Σ_i c[j, i] b_{i,n-1}(u), for u in [0, 1], from ``hcoef`` = :func:`horner_form` of c.

    The scaled Horner scheme on ``t = u/(1-u)`` (or its mirror for u > 1/2),
    as accurate as the direct Bernstein sum (every term is bounded by
    |c| b_i(u)), O(n) per coordinate; the three coordinates advance side by
    side and the scale (1-u)^(n-1) is built in the same pass.
    """
    n = hcoef.shape[1]
    deg = n - 1
    if deg == 0:
        for d in range(3):
            out[row, d] = hcoef[j, 0, d]
        return
    c = hcoef[j]
    v = 1.0 - u
    scale = 1.0
    if u <= 0.5:
        t = u / v
        a0, a1, a2 = c[deg, 0], c[deg, 1], c[deg, 2]
        for i in range(deg - 1, -1, -1):
            scale *= v
            a0 = a0 * t + c[i, 0]
            a1 = a1 * t + c[i, 1]
            a2 = a2 * t + c[i, 2]
    else:
        t = v / u
        a0, a1, a2 = c[0, 0], c[0, 1], c[0, 2]
        for i in range(1, deg + 1):
            scale *= u
            a0 = a0 * t + c[i, 0]
            a1 = a1 * t + c[i, 1]
            a2 = a2 * t + c[i, 2]
    out[row, 0] = a0 * scale
    out[row, 1] = a1 * scale
    out[row, 2] = a2 * scale


@kernel(inline="always")
def _local(breaks, s, j):  # pragma: no cover - compiled
    """(j, u): s's coordinate u in [0, 1] on segment j."""
    u = (s - breaks[j]) / (breaks[j + 1] - breaks[j])
    if u < 0.0:
        u = 0.0
    elif u > 1.0:
        u = 1.0
    return j, u


@kernel(inline="always")
def _locate(breaks, s):  # pragma: no cover - compiled
    m = breaks.shape[0] - 1
    j = np.searchsorted(breaks, s, side="right") - 1
    if j < 0:
        j = 0
    elif j > m - 1:
        j = m - 1
    return _local(breaks, s, j)


@kernel
def eval_point(breaks, h0, h1, h2, s, out):  # pragma: no cover - compiled
    """out[0], out[1], out[2] = μ(s), μ'(s), μ''(s) for a scalar s [m]."""
    eval_point_inlined(breaks, h0, h1, h2, s, out)


@kernel(inline="always")
def eval_point_inlined(breaks, h0, h1, h2, s, out):  # pragma: no cover - compiled
    """:func:`eval_point`, inlined into its caller: no call and no reference counting per point (the LQT's stages)."""
    lo = breaks[0]
    hi = breaks[breaks.shape[0] - 1]
    if s < lo or s > hi:
        edge = lo if s < lo else hi
        j, u = _locate(breaks, edge)
        bernstein_into(h0, j, u, out, 0)
        bernstein_into(h1, j, u, out, 1)
        for d in range(3):
            out[0, d] += out[1, d] * (s - edge)
            out[2, d] = 0.0
        return
    j, u = _locate(breaks, s)
    bernstein_into(h0, j, u, out, 0)
    bernstein_into(h1, j, u, out, 1)
    bernstein_into(h2, j, u, out, 2)


@kernel(inline="always")
def _locate_near(breaks, s, j):  # pragma: no cover - compiled
    """:func:`_locate` for s in [breaks[0], breaks[-1]], trying segment ``j`` and its neighbours before a search."""
    m = breaks.shape[0] - 1
    if not (0 <= j <= m - 1 and breaks[j] <= s < breaks[j + 1]):
        if 0 <= j < m - 1 and breaks[j + 1] <= s < breaks[j + 2]:
            j += 1
        elif 0 < j <= m - 1 and breaks[j - 1] <= s < breaks[j]:
            j -= 1
        else:
            return _locate(breaks, s)
    return _local(breaks, s, j)


@kernel(inline="always")
def eval_point_near(breaks, h0, h1, h2, s, out, j):  # pragma: no cover - compiled
    """:func:`eval_point_inlined` for a point near segment ``j`` (the previous point's): returns its segment.

    The same values as :func:`eval_point` (the same segment is found, only sooner), for a sequence of
    nearby points such as the LQT's window.
    """
    lo = breaks[0]
    hi = breaks[breaks.shape[0] - 1]
    if s < lo or s > hi:
        eval_point_inlined(breaks, h0, h1, h2, s, out)
        return j
    j, u = _locate_near(breaks, s, j)
    bernstein_into(h0, j, u, out, 0)
    bernstein_into(h1, j, u, out, 1)
    bernstein_into(h2, j, u, out, 2)
    return j


@kernel
def eval_many(breaks, h0, h1, h2, s, out):  # pragma: no cover - compiled
    """out[k] = (μ, μ', μ'')(s[k]) for a 1-D array s; out has shape (n, 3, 3)."""
    tmp = np.empty((3, 3))
    for k in range(s.shape[0]):
        eval_point(breaks, h0, h1, h2, s[k], tmp)
        for r in range(3):
            for d in range(3):
                out[k, r, d] = tmp[r, d]


@kernel
def refine_nearest(breaks, h0, h1, h2, x, s, lo, hi, tol):  # pragma: no cover - compiled
    """The local minimum of ½|x - μ(s)|² in [lo, hi] from ``s``: safeguarded Newton steps, bisection fallback.

    Newton on the exact second derivative h = μ'ᵀμ' - (x - μ)ᵀμ''; a step
    leaving the bracket (or h <= 0) bisects it instead. Stops when the step
    or the bracket is below ``tol``, or after 100 iterations.
    """
    out = np.empty((3, 3))
    for _ in range(100):
        eval_point(breaks, h0, h1, h2, s, out)
        e = x - out[0]
        grad = -np.dot(out[1], e)  # d/ds ½|x - μ|²
        hess = np.dot(out[1], out[1]) - np.dot(e, out[2])
        if grad > 0.0:
            hi = s
        else:
            lo = s
        s_new = s - grad / hess if hess > 0.0 else np.nan
        if not lo <= s_new <= hi:
            s_new = 0.5 * (lo + hi)
        if abs(s_new - s) <= tol or hi - lo <= tol:
            return s_new
        s = s_new
    return s


#: At most this many grid minima near the best are refined (more: a near-continuum, e.g. a circle's centre).
NEAREST_CAP = 16


@kernel
def nearest_candidates(breaks, h0, h1, h2, s_grid, p_grid, x, tie_tolerance, tol, out_s, out_d):  # pragma: no cover
    """The refined local minima of |x - μ(s)| near the global one, best first; (their count, flat).

    A grid (``s_grid``, its points ``p_grid``) brackets every local minimum;
    the grid minima within the grid's error bound (δ²(1 + 1/d)) plus
    ``tie_tolerance`` of the best are refined (:func:`refine_nearest`), at
    most :data:`NEAREST_CAP` of them, nearest on the grid first; ``flat``:
    there were more. ``out_s``, ``out_d`` (NEAREST_CAP,) receive the refined
    s and |x - μ(s)|, sorted by distance, then s.
    """
    m = s_grid.shape[0]
    dist = np.empty(m)
    for i in range(m):
        acc = 0.0
        for d in range(3):
            diff = p_grid[i, d] - x[d]
            acc += diff * diff
        dist[i] = np.sqrt(acc)
    best = dist.min()
    step = s_grid[1] - s_grid[0]
    # The grid overestimates a minimum by at most max|h|·δ²/8 ≈ δ²/(8 d) + δ²/8.
    slack = tie_tolerance + step * step * (1.0 + 1.0 / max(best, 1e-9))
    minima = np.empty(m, dtype=np.int64)
    n = 0
    for i in range(m):
        left = dist[i - 1] if i > 0 else np.inf
        right = dist[i + 1] if i < m - 1 else np.inf
        if dist[i] <= left and dist[i] <= right and dist[i] <= best + slack:
            minima[n] = i
            n += 1
    flat = n > NEAREST_CAP
    order = np.argsort(dist[minima[:n]], kind="mergesort")[:NEAREST_CAP]
    k = order.shape[0]
    ev = np.empty((3, 3))
    for j in range(k):
        i = minima[order[j]]
        lo = s_grid[max(i - 1, 0)]
        hi = s_grid[min(i + 1, m - 1)]
        s_star = refine_nearest(breaks, h0, h1, h2, x, s_grid[i], lo, hi, tol)
        eval_point(breaks, h0, h1, h2, s_star, ev)
        acc = 0.0
        for d in range(3):
            diff = x[d] - ev[0, d]
            acc += diff * diff
        out_s[j] = s_star
        out_d[j] = np.sqrt(acc)
    for j in range(1, k):  # insertion sort by (distance, s): k <= NEAREST_CAP
        sj, dj = out_s[j], out_d[j]
        i = j - 1
        while i >= 0 and (out_d[i] > dj or (out_d[i] == dj and out_s[i] > sj)):
            out_s[i + 1], out_d[i + 1] = out_s[i], out_d[i]
            i -= 1
        out_s[i + 1], out_d[i + 1] = sj, dj
    return k, flat


@kernel
def nearest_many(breaks, h0, h1, h2, s_grid, p_grid, xs, tie_tolerance, tol, out):  # pragma: no cover - compiled
    """out[k] = the global nearest s of xs[k] (:func:`nearest_candidates`' best) for every row of xs (n, 3)."""
    cand_s = np.empty(NEAREST_CAP)
    cand_d = np.empty(NEAREST_CAP)
    for k in range(xs.shape[0]):
        nearest_candidates(breaks, h0, h1, h2, s_grid, p_grid, xs[k], tie_tolerance, tol, cand_s, cand_d)
        out[k] = cand_s[0]
