"""The virtual-fixture curve μ(s) and its geometry (paper Sec. II).

A :class:`Curve` is built from a demonstration by spatial sampling (SS) and a
basis-function fit (eqs. 1-3). It is parametrised by the arc length of the
sampled polyline, s ∈ [0, L], so |μ'(s)| ≈ 1 (eq. 1: only approximately, the
fit does not enforce it). Everything here is vectorised over ``s``: a scalar
gives a (3,) vector, an array of shape S gives S + (3,).

Outside [0, L] the curve is extended linearly along its end tangents
(μ'' = 0 there); the polynomial pieces are never evaluated outside their
interval.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from vf_envs._io import atomic_write
from vf_envs._validation import choice, integer, points_array, positive_float, times_array, vector3
from vf_envs.curves import _kernels
from vf_envs.curves.bases import BezierSegments, fit_bernstein, fit_bspline
from vf_envs.curves.sampling import spatial_sampling
from vf_envs.errors import VFError

__all__ = ["BASES", "ClosestPoint", "Curve"]

#: Basis names accepted by :meth:`Curve.from_points`.
BASES = ("auto", "bernstein", "bspline")

#: Candidate global-Bernstein sizes tried by ``basis="auto"``, smallest first.
AUTO_BERNSTEIN_SIZES = (6, 8, 10, 12, 14, 16, 18, 20)

#: Coarsest knot interval tried by the B-spline rule [m].
DEFAULT_SEGMENT_LENGTH = 0.04

#: Curvature below which the normal and osculating centre are undefined [1/m].
FLAT_CURVATURE = 1e-9

_CSV_MAGIC = "# vf_envs curve v1"


@dataclass(frozen=True)
class ClosestPoint:
    """Result of :meth:`Curve.closest`: the global nearest point on [0, L].

    Attributes:
        s: arc-length coordinate s* of the nearest point [m].
        point: μ(s*) [m], shape (3,).
        distance: |x - μ(s*)| [m].
        ambiguous: True when another, distinct local minimum is as near
            within ``tie_tolerance`` -- x is at (or next to) a Euclidean
            distance singularity, and s* may jump under a small motion of x.
        candidates: the s of every near-tied minimum (s* first).
    """

    s: float
    point: np.ndarray
    distance: float
    ambiguous: bool
    candidates: tuple[float, ...]


class Curve:
    """A C² curve μ(s) in ℝ³ parametrised by arc length, s ∈ [0, L].

    Build one with :meth:`from_points` (a demonstration), :meth:`from_samples`
    (already spatially sampled points) or :meth:`from_csv`; the shapes of
    :mod:`vf_envs.curves.library` are built the same way.

    Attributes:
        length: L = (M - 1) Δ [m].
        spacing: Δ, the SS spacing [m].
        samples: (M, 3) spatially sampled points the basis was fitted to [m].
        sample_s: (M,) their coordinates k Δ [m].
        sample_times: (M,) their demonstration times [s], or None.
        basis: "bernstein" or "bspline".
        n_basis: number of basis functions N.
        degree: polynomial degree of each segment (N - 1 for Bernstein).
        fit_residual: max_k |μ(s_k) - r_k|, the largest fit error [m].
        segments: the Bézier representation used by the evaluators.
    """

    def __init__(
        self,
        segments: BezierSegments,
        samples: np.ndarray,
        sample_s: np.ndarray,
        spacing: float,
        basis: str,
        n_basis: int,
        degree: int,
        sample_times: np.ndarray | None = None,
    ) -> None:
        self.segments = segments
        self.samples = _readonly(samples)
        self.sample_s = _readonly(sample_s)
        self.sample_times = None if sample_times is None else _readonly(sample_times)
        self.spacing = float(spacing)
        self.basis = basis
        self.n_basis = int(n_basis)
        self.degree = int(degree)
        self.length = segments.length
        self.fit_residual = float(np.max(np.linalg.norm(self.position(self.sample_s) - samples, axis=1)))

    # ------------------------------------------------------------------ build
    @classmethod
    def from_points(
        cls,
        points: Any,
        spacing: float = 0.005,
        *,
        times: Any = None,
        basis: str = "auto",
        n_basis: int | None = None,
        degree: int = 5,
        tolerance: float = 5e-5,
    ) -> Curve:
        """Spatially sample a demonstration and fit a basis (eqs. 1-3).

        Args:
            points: (n, 3) or (n, 2) recorded positions [m] (2-D → z = 0).
            spacing: SS spacing Δ [m].
            times: optional (n,) time stamps [s], carried to the samples.
            basis: "bernstein" (global, eq. 2), "bspline" (piecewise) or
                "auto". The rule of "auto": the smallest global Bernstein
                basis in :data:`AUTO_BERNSTEIN_SIZES` whose largest fit error
                is <= ``tolerance``; if none is, a B-spline on uniform knots
                whose interval starts at :data:`DEFAULT_SEGMENT_LENGTH` and is
                halved until the fit meets ``tolerance`` (never below 2 Δ).
                Short smooth curves get the paper's basis, long or detailed
                ones the well-conditioned piecewise one. "bernstein" alone
                applies the first half of the rule, "bspline" the second.
            n_basis: number of basis functions; default by the rule above.
            degree: B-spline degree (3, 4 or 5); unused when a Bernstein fit is chosen. The
                default 5 (C⁴) keeps curvature errors ~1e-4 where a cubic
                (C², piecewise-linear μ'') errs by ~1 % on a 10 cm circle.
            tolerance: largest fit error the rule accepts [m]. Set it above
                the noise of the demonstration, or the fit will follow the
                noise (finer knots).
        """
        ss = spatial_sampling(points, spacing, times)
        return cls.from_samples(
            ss.points, spacing, times=ss.times, basis=basis, n_basis=n_basis, degree=degree, tolerance=tolerance
        )

    @classmethod
    def from_samples(
        cls,
        samples: Any,
        spacing: float,
        *,
        times: Any = None,
        basis: str = "auto",
        n_basis: int | None = None,
        degree: int = 5,
        tolerance: float = 5e-5,
    ) -> Curve:
        """Fit a basis to points that are already spatially sampled.

        Sample k is taken to sit at s_k = k Δ, as SS produces. Arguments as in
        :meth:`from_points`.
        """
        pts = points_array(samples, "samples")
        spacing = positive_float("spacing", spacing)
        basis = choice("basis", basis, BASES)
        tolerance = positive_float("tolerance", tolerance)
        degree = integer("degree", degree)
        if degree not in (3, 4, 5):
            raise VFError(f"degree must be 3, 4 or 5, got {degree}")
        if n_basis is not None:
            n_basis = integer("n_basis", n_basis)
        gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if (gaps <= 0.0).any() or (gaps > spacing * (1.0 + 1e-6)).any():
            raise VFError(
                f"consecutive samples must be distinct and at most spacing={spacing} m apart "
                f"(arc length k·spacing); got gaps from {gaps.min():.3g} to {gaps.max():.3g} m"
            )
        s = np.arange(pts.shape[0], dtype=np.float64) * spacing
        if times is not None:
            times = times_array(times, pts.shape[0])

        def make(kind: str, size: int) -> Curve:
            if kind == "bernstein":
                return cls(fit_bernstein(s, pts, size), pts, s, spacing, kind, size, size - 1, times)
            return cls(fit_bspline(s, pts, size, degree), pts, s, spacing, kind, size, degree, times)

        if n_basis is not None:
            if basis == "auto":
                basis = "bernstein" if n_basis <= max(AUTO_BERNSTEIN_SIZES) else "bspline"
            return make(basis, n_basis)
        if basis in ("auto", "bernstein"):
            curve = None
            for size in AUTO_BERNSTEIN_SIZES:
                if size > pts.shape[0]:
                    break
                curve = make("bernstein", size)
                if curve.fit_residual <= tolerance:
                    return curve
            if basis == "bernstein":
                if curve is None:
                    raise VFError(f"too few samples ({pts.shape[0]}) for a Bernstein basis of >= 6 functions")
                return curve
        # B-spline: halve the knot interval until the fit meets the tolerance,
        # never below two SS spacings (each segment keeps >= 2 samples).
        length = float(s[-1])
        interval = DEFAULT_SEGMENT_LENGTH
        while True:
            size = min(pts.shape[0], math.ceil(length / interval - 1e-9) + degree)
            curve = make("bspline", size)
            if curve.fit_residual <= tolerance or interval / 2 < 2 * spacing or size == pts.shape[0]:
                return curve
            interval /= 2

    # ------------------------------------------------------------- evaluation
    def evaluate(self, s: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(μ(s), μ'(s), μ''(s)) in one pass; each of shape shape(s) + (3,)."""
        s_arr = self._coords(s)
        flat = s_arr.reshape(-1)
        out = np.empty((flat.shape[0], 3, 3))
        seg = self.segments
        _kernels.eval_many(seg.breaks, seg.c0, seg.c1, seg.c2, flat, out)
        shape = s_arr.shape + (3,)
        return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)

    def position(self, s: Any) -> np.ndarray:
        """μ(s) [m]."""
        return self.evaluate(s)[0]

    def d1(self, s: Any) -> np.ndarray:
        """μ'(s) = dμ/ds [-] (unit length up to the fit error)."""
        return self.evaluate(s)[1]

    def d2(self, s: Any) -> np.ndarray:
        """μ''(s) = d²μ/ds² [1/m]."""
        return self.evaluate(s)[2]

    def d3(self, s: Any) -> np.ndarray:
        """μ'''(s) [1/m²]; zero outside [0, L] (linear extension)."""
        s_arr = self._coords(s)
        inside = np.clip(s_arr, 0.0, self.length)
        out = self.segments.reference(3)(inside)
        out[(s_arr < 0.0) | (s_arr > self.length)] = 0.0
        return out

    # --------------------------------------------------------------- geometry
    def tangent(self, s: Any) -> np.ndarray:
        """Unit tangent T = μ'/|μ'|."""
        d1 = self.d1(s)
        return d1 / np.linalg.norm(d1, axis=-1, keepdims=True)

    def curvature(self, s: Any) -> np.ndarray:
        """κ = |μ' × μ''| / |μ'|³ [1/m] (valid for any parametrisation)."""
        _, d1, d2 = self.evaluate(s)
        return np.linalg.norm(np.cross(d1, d2), axis=-1) / np.linalg.norm(d1, axis=-1) ** 3

    def radius(self, s: Any) -> np.ndarray:
        """Osculating radius r = 1/κ [m]; inf where the curve is straight."""
        kappa = self.curvature(s)
        with np.errstate(divide="ignore"):
            return np.where(kappa > FLAT_CURVATURE, 1.0 / np.maximum(kappa, FLAT_CURVATURE), np.inf)[()]

    def normal(self, s: Any) -> np.ndarray:
        """Principal normal n (towards the centre of curvature).

        The part of μ'' orthogonal to the tangent, normalised; zero where
        κ < :data:`FLAT_CURVATURE` (the normal is undefined on a straight piece).
        """
        _, d1, d2 = self.evaluate(s)
        t = d1 / np.linalg.norm(d1, axis=-1, keepdims=True)
        perp = d2 - np.sum(d2 * t, axis=-1, keepdims=True) * t
        norm = np.linalg.norm(perp, axis=-1, keepdims=True)
        kappa = np.linalg.norm(np.cross(d1, d2), axis=-1, keepdims=True) / np.linalg.norm(d1, axis=-1, keepdims=True) ** 3
        return np.where(kappa > FLAT_CURVATURE, perp / np.maximum(norm, 1e-300), 0.0)

    def osculating_center(self, s: Any) -> np.ndarray:
        """Centre of the osculating circle c = μ + n/κ [m]; NaN where κ ≈ 0."""
        mu = self.position(s)
        kappa = self.curvature(s)[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            centre = mu + self.normal(s) / kappa
        return np.where(kappa > FLAT_CURVATURE, centre, np.nan)

    def torsion(self, s: Any) -> np.ndarray:
        """Torsion τ = (μ' × μ'')·μ''' / |μ' × μ''|² [1/m]; 0 where κ ≈ 0."""
        _, d1, d2 = self.evaluate(s)
        cross = np.cross(d1, d2)
        denom = np.sum(cross * cross, axis=-1)
        num = np.sum(cross * self.d3(s), axis=-1)
        flat = denom <= (FLAT_CURVATURE**2) * np.linalg.norm(d1, axis=-1) ** 6
        return np.where(flat, 0.0, num / np.where(flat, 1.0, denom))[()]

    def eds_margin(self, s: Any, x: Any) -> np.ndarray:
        """EDS margin h(s, x) = |μ'(s)|² - (x - μ(s))ᵀ μ''(s) (eqs. 6b, 8).

        h is the second derivative of ½|x - μ(s)|² in s: the nearest-point
        problem (5) is locally convex at s iff h > 0, and h <= 0 on the
        tracked branch is the local Euclidean distance singularity (x at or
        beyond the centre of the osculating circle, eq. 9). ``x`` is (3,) or
        broadcasts against shape(s) + (3,).
        """
        mu, d1, d2 = self.evaluate(s)
        x_arr = np.asarray(x, dtype=np.float64)
        if x_arr.shape[-1:] != (3,):
            raise VFError(f"x must have a last axis of size 3, got shape {x_arr.shape}")
        return np.sum(d1 * d1, axis=-1) - np.sum((x_arr - mu) * d2, axis=-1)

    # ----------------------------------------------------------- closest point
    @cached_property
    def _grid(self) -> tuple[np.ndarray, np.ndarray]:
        n = max(65, math.ceil(self.length / (0.5 * self.spacing)) + 1)
        s = np.linspace(0.0, self.length, n)
        return s, self.position(s)

    def closest(self, x: Any, tie_tolerance: float = 1e-4) -> ClosestPoint:
        """Global nearest point s* = argmin_{s∈[0,L]} |x - μ(s)| (eq. 5).

        A dense grid (half the SS spacing) brackets every local minimum; each
        bracket near the best is refined by safeguarded Newton steps on
        ½|x - μ(s)|² (exact second derivative h, bisection fallback) to
        ~1e-13 L. This is the oracle used for initialisation, tests and the
        "exact" phase updater.

        Args:
            x: query point, shape (3,) [m].
            tie_tolerance: two distinct minima whose distances differ by less
                than this [m] make the result ``ambiguous``.
        """
        x = vector3("x", x)
        tie_tolerance = positive_float("tie_tolerance", tie_tolerance)
        s_grid, p_grid = self._grid
        dist = np.sqrt(np.sum((p_grid - x) ** 2, axis=1))
        padded = np.concatenate([[np.inf], dist, [np.inf]])
        is_min = (dist <= padded[:-2]) & (dist <= padded[2:])
        idx = np.flatnonzero(is_min)
        # The grid overestimates a minimum by at most max|h|·δ²/8 ≈ δ²/(8 d) + δ²/8.
        step = s_grid[1] - s_grid[0]
        slack = tie_tolerance + step * step * (1.0 + 1.0 / max(float(dist.min()), 1e-9))
        idx = idx[dist[idx] <= dist.min() + slack]
        cap = 16
        flat = idx.shape[0] > cap  # a near-continuum of minima (e.g. a circle's centre)
        idx = idx[np.argsort(dist[idx], kind="stable")[:cap]]
        refined: list[tuple[float, float]] = []
        for i in idx:
            lo = s_grid[max(i - 1, 0)]
            hi = s_grid[min(i + 1, s_grid.shape[0] - 1)]
            s_star = self._refine(x, float(s_grid[i]), float(lo), float(hi))
            refined.append((float(np.linalg.norm(x - self.position(s_star))), s_star))
        refined.sort()
        best_d, best_s = refined[0]
        ties = [best_s]
        for d, s_c in refined[1:]:
            if d - best_d <= tie_tolerance and all(abs(s_c - t) > 2.0 * step for t in ties):
                ties.append(s_c)
        return ClosestPoint(
            s=best_s,
            point=self.position(best_s),
            distance=best_d,
            ambiguous=flat or len(ties) > 1,
            candidates=tuple(ties),
        )

    def _refine(self, x: np.ndarray, s: float, lo: float, hi: float) -> float:
        seg = self.segments
        out = np.empty((3, 3))
        tol = 1e-13 * max(1.0, self.length)
        for _ in range(100):
            _kernels.eval_point(seg.breaks, seg.c0, seg.c1, seg.c2, s, out)
            e = x - out[0]
            grad = -float(out[1] @ e)  # d/ds ½|x - μ|²
            hess = float(out[1] @ out[1] - e @ out[2])
            if grad > 0.0:
                hi = s
            else:
                lo = s
            s_new = s - grad / hess if hess > 0.0 else math.nan
            if not lo <= s_new <= hi:
                s_new = 0.5 * (lo + hi)
            if abs(s_new - s) <= tol or hi - lo <= tol:
                return s_new
            s = s_new
        return s

    # --------------------------------------------------------------------- IO
    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the spatial samples and the fit settings, atomically.

        :meth:`from_csv` rebuilds the identical curve from the file.
        """
        header = f"spacing={self.spacing!r} basis={self.basis} n_basis={self.n_basis} degree={self.degree}"
        with atomic_write(path) as fh:
            fh.write(f"{_CSV_MAGIC}\n# {header}\n")
            writer = csv.writer(fh, lineterminator="\n")
            has_t = self.sample_times is not None
            writer.writerow(["s", "x", "y", "z"] + (["t"] if has_t else []))
            for k in range(self.samples.shape[0]):
                row = [self.sample_s[k], *self.samples[k]] + ([self.sample_times[k]] if has_t else [])
                writer.writerow([repr(float(v)) for v in row])

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], spacing: float | None = None, **fit: Any) -> Curve:
        """Load a curve written by :meth:`to_csv`, or a raw demonstration.

        A raw demonstration is a CSV with a header naming columns ``x, y[, z]
        [, t]`` (other columns are refused); it is spatially sampled with
        ``spacing`` (required) and fitted with the keyword arguments of
        :meth:`from_points`.
        """
        path = Path(path)
        if not path.is_file():
            raise VFError(f"no curve file at {str(path)!r}")
        lines = path.read_text().splitlines()
        if lines and lines[0].strip() == _CSV_MAGIC:
            if spacing is not None or fit:
                raise VFError("a saved curve carries its own spacing and fit; pass no other arguments")
            meta = dict(item.split("=", 1) for item in lines[1].lstrip("# ").split())
            cols, data = _read_table(lines[2:], path)
            samples = data[:, [cols.index(c) for c in "xyz"]]
            times = data[:, cols.index("t")] if "t" in cols else None
            return cls.from_samples(
                samples,
                float(meta["spacing"]),
                times=times,
                basis=meta["basis"],
                n_basis=int(meta["n_basis"]),
                degree=int(meta["degree"]) if meta["basis"] == "bspline" else 5,
            )
        if spacing is None:
            raise VFError(f"{str(path)!r} is a raw demonstration: pass spacing= to sample it")
        cols, data = _read_table(lines, path)
        allowed = {"x", "y", "z", "t"}
        if not {"x", "y"} <= set(cols) or set(cols) - allowed:
            raise VFError(f"{str(path)!r}: columns must be x, y[, z][, t]; got {', '.join(cols)}")
        xyz = [cols.index(c) for c in "xyz" if c in cols]
        times = data[:, cols.index("t")] if "t" in cols else None
        return cls.from_points(data[:, xyz], spacing, times=times, **fit)

    # ------------------------------------------------------------------ misc
    def _coords(self, s: Any) -> np.ndarray:
        s_arr = np.asarray(s, dtype=np.float64)
        if not np.isfinite(s_arr).all():
            raise VFError("s must be finite")
        return s_arr

    def __repr__(self) -> str:
        return (
            f"Curve(length={self.length:.4g} m, spacing={self.spacing:g} m, basis={self.basis!r}, "
            f"n_basis={self.n_basis}, fit_residual={self.fit_residual:.2g} m)"
        )


def _readonly(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


def _read_table(lines: list[str], path: Path) -> tuple[list[str], np.ndarray]:
    rows = [r for r in csv.reader(line for line in lines if line.strip() and not line.startswith("#"))]
    if len(rows) < 2:
        raise VFError(f"{str(path)!r} has no data rows")
    cols = [c.strip().lower() for c in rows[0]]
    for k, row in enumerate(rows[1:], start=2):
        if len(row) != len(cols):
            raise VFError(f"{str(path)!r}: every row must have {len(cols)} values (row {k} has {len(row)})")
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]], dtype=np.float64)
    except ValueError as exc:
        raise VFError(f"{str(path)!r}: non-numeric value ({exc})") from exc
    return cols, data
