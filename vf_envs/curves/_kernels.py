"""Compiled evaluation of piecewise-Bernstein curves (internal).

A curve is stored as Bézier segments: breakpoints ``breaks`` (m + 1,) and,
for each derivative order, control points ``c`` of shape (m, n, 3) in the
Bernstein basis of the local coordinate ``u = (s - breaks[j]) / h_j``. These
kernels evaluate μ, μ', μ'' at arc-length coordinates with the package's
extrapolation rule: outside [0, L] the curve continues along its end
tangent (μ'' = 0 there). :class:`scipy.interpolate.BPoly` evaluates the same
representation and is the reference they are tested against.
"""

from __future__ import annotations

import numba as nb
import numpy as np

__all__ = ["bernstein_into", "eval_point", "eval_many"]


@nb.njit(cache=True, nogil=True)
def bernstein_into(coef, j, u, out, row):  # pragma: no cover - compiled
    """out[row, :] = Σ_i coef[j, i] b_{i,n-1}(u), for u in [0, 1].

    Uses the scaled Horner scheme on ``t = u/(1-u)`` (or its mirror for
    u > 1/2), which is as accurate as the direct Bernstein sum (every term is
    bounded by |coef| b_i(u)) and costs O(n) per coordinate.
    """
    n = coef.shape[1]
    deg = n - 1
    if deg == 0:
        for d in range(3):
            out[row, d] = coef[j, 0, d]
        return
    v = 1.0 - u
    if u <= 0.5:
        t = u / v
        scale = v**deg
        for d in range(3):
            acc = coef[j, deg, d]
            binom = 1.0
            for i in range(deg - 1, -1, -1):
                # binomial C(deg, i) built downwards: C(deg, i) = C(deg, i+1) (i+1)/(deg-i)
                binom = binom * (i + 1) / (deg - i)
                acc = acc * t + coef[j, i, d] * binom
            out[row, d] = acc * scale
    else:
        t = v / u
        scale = u**deg
        for d in range(3):
            acc = coef[j, 0, d]
            binom = 1.0
            for i in range(1, deg + 1):
                binom = binom * (deg - i + 1) / i
                acc = acc * t + coef[j, i, d] * binom
            out[row, d] = acc * scale


@nb.njit(cache=True, nogil=True)
def _locate(breaks, s):  # pragma: no cover - compiled
    m = breaks.shape[0] - 1
    j = np.searchsorted(breaks, s, side="right") - 1
    if j < 0:
        j = 0
    elif j > m - 1:
        j = m - 1
    u = (s - breaks[j]) / (breaks[j + 1] - breaks[j])
    if u < 0.0:
        u = 0.0
    elif u > 1.0:
        u = 1.0
    return j, u


@nb.njit(cache=True, nogil=True)
def eval_point(breaks, c0, c1, c2, s, out):  # pragma: no cover - compiled
    """out[0], out[1], out[2] = μ(s), μ'(s), μ''(s) for a scalar s [m]."""
    lo = breaks[0]
    hi = breaks[breaks.shape[0] - 1]
    if s < lo or s > hi:
        edge = lo if s < lo else hi
        j, u = _locate(breaks, edge)
        bernstein_into(c0, j, u, out, 0)
        bernstein_into(c1, j, u, out, 1)
        for d in range(3):
            out[0, d] += out[1, d] * (s - edge)
            out[2, d] = 0.0
        return
    j, u = _locate(breaks, s)
    bernstein_into(c0, j, u, out, 0)
    bernstein_into(c1, j, u, out, 1)
    bernstein_into(c2, j, u, out, 2)


@nb.njit(cache=True, nogil=True)
def eval_many(breaks, c0, c1, c2, s, out):  # pragma: no cover - compiled
    """out[k] = (μ, μ', μ'')(s[k]) for a 1-D array s; out has shape (n, 3, 3)."""
    tmp = np.empty((3, 3))
    for k in range(s.shape[0]):
        eval_point(breaks, c0, c1, c2, s[k], tmp)
        for r in range(3):
            for d in range(3):
                out[k, r, d] = tmp[r, d]
