"""The virtual-fixture curve μ(s) and its geometry (paper Sec. II).

A :class:`Curve` is built from a demonstration by spatial sampling (SS), a
noise-aware basis-function fit and an arc-length re-parametrisation (eqs.
1-3; :mod:`vf_envs.curves.fitting`, docs/design.md §2). It is parametrised by
the arc length of the fitted curve, s ∈ [0, L], so |μ'(s)| ≈ 1 (eq. 1; the
remaining error is ``fit_report.speed_error``). Everything here is vectorised
over ``s``: a scalar gives a (3,) vector, an array of shape S gives S + (3,).

Outside [0, L] the curve is extended linearly along its end tangents
(μ'' = 0 there); the polynomial pieces are never evaluated outside their
interval.
"""

from __future__ import annotations

import csv
import json
import math
import os
import warnings
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from vf_envs._io import atomic_write, check_regular_file, json_safe, read_npz, read_text_lines
from vf_envs._validation import boolean, choice, integer, points_array, positive_float, real_array, times_array, vector3
from vf_envs.curves import _kernels
from vf_envs.curves.bases import BezierSegments, periodic_tiling
from vf_envs.curves.demonstration import MAX_DEMONSTRATION_BYTES, Demonstration, read_csv_table
from vf_envs.curves.fitting import FitReport, _project_on_curve, fit_points, recording_noise
from vf_envs.curves.sampling import MAX_SAMPLES, spatial_sampling
from vf_envs.errors import VFError

__all__ = ["BASES", "TIE_TOLERANCE", "ClosestPoint", "Curve"]

#: Two minima of |x - μ(s)| closer than this [m] make a nearest point ambiguous (:meth:`Curve.closest`).
TIE_TOLERANCE = 1e-4

#: Basis names accepted by :meth:`Curve.from_points`.
BASES = ("auto", "bernstein", "bspline")

#: Curvature below which the normal and osculating centre are undefined [1/m].
FLAT_CURVATURE = 1e-9

_CSV_MAGIC = "# vf_envs curve v1"
_NPZ_FORMAT = "vf_envs curve"
_NPZ_VERSION = 1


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


#: [bytes] the largest curve file read (a curve holds at most MAX_SAMPLES samples: a few MB).
MAX_CURVE_FILE_BYTES = 64 << 20
#: Largest polynomial degree of a stored segment (the Bernstein basis stops at 30 functions; splines are quintic).
MAX_STORED_DEGREE = 40
#: [m] a saved curve's samples lie on its geometry within three times its fit's largest residual (the fit's
#: points are bins of the recording; a sample, one recorded point, is noisier: 2.6x the residual on the log
#: of docs/guides/demonstration.md) plus its spacing Δ, the scale it resolves; each counted at most
#: MAX_FIT_RESIDUAL (a fit that far from its samples fitted nothing). Far looser than rounding, far tighter
#: than a file with another curve's samples or arrays.
MAX_FIT_RESIDUAL = 0.05
#: [m] how far outside [0, L] a stored sample's s may lie (rounding of the arc-length coordinates).
SAMPLE_TOLERANCE = 1e-4
#: [m] the largest coordinate, sample or length of a saved curve (a fixture spans a workspace of about a metre;
#: 1e300 overflowed the curve's derivatives and gave a loaded curve of NaN curvature).
MAX_STORED_COORDINATE = 1e6
#: The range of a saved curve's speed |μ'(s)|: about 1, an arc-length parametrisation (eq. 1; a fit's is within
#: 1e-3 to 1e-2 of it, and 0.36 at the end of a demonstrated arc), never near 0, so its tangent and curvature exist
#: everywhere (a file of zeros made a point of NaN curvature).
STORED_SPEED_RANGE = (0.1, 10.0)
#: [m] the shortest segment of a saved curve (a fit's are millimetres; 5e-324 overflowed its derivatives).
MIN_STORED_SEGMENT = 1e-9


def _check_stored_fit(spacing, basis, n_basis, degree, breaks, c0, samples, sample_s) -> None:
    """ValueError unless a saved curve's settings and arrays are those of a fit this package makes."""
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)) or not 0.0 < spacing < math.inf:
        raise ValueError(f"spacing must be a finite length > 0, got {spacing!r}")
    if basis not in ("bernstein", "bspline"):
        raise ValueError(f"basis must be 'bernstein' or 'bspline', got {str(basis)[:40]!r}")
    for name, value, high in (("n_basis", n_basis, MAX_SAMPLES), ("degree", degree, MAX_STORED_DEGREE)):
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= high:
            raise ValueError(f"{name} must be an integer in [1, {high}], got {str(value)[:40]}")
    if c0.shape[1] != degree + 1 or breaks.shape[0] > MAX_SAMPLES + 1 or samples.shape[0] > MAX_SAMPLES:
        raise ValueError(f"{c0.shape[0]} segments of {c0.shape[1]} control points and {samples.shape[0]} samples do "
                         f"not fit degree {degree} and at most {MAX_SAMPLES} samples")  # fmt: skip
    if breaks[0] != 0.0:
        raise ValueError(f"the curve must start at s = 0, not {breaks[0]:.6g}")
    length = float(breaks[-1])
    largest = max(length, float(np.abs(c0).max(initial=0.0)), float(np.abs(samples).max(initial=0.0)))
    if not largest <= MAX_STORED_COORDINATE:
        raise ValueError(f"a length or coordinate of {largest:.3g} m, beyond the {MAX_STORED_COORDINATE:g} m a curve spans")
    if breaks.shape[0] > 1 and float(np.diff(breaks).min()) < MIN_STORED_SEGMENT:
        raise ValueError(f"a segment of {float(np.diff(breaks).min()):.3g} m, shorter than {MIN_STORED_SEGMENT:g} m")
    if not (np.isfinite(sample_s).all() and (np.diff(sample_s) >= 0).all()):
        raise ValueError("sample_s must be finite and non-decreasing")
    if sample_s[0] < -SAMPLE_TOLERANCE or sample_s[-1] > length + SAMPLE_TOLERANCE:
        raise ValueError(f"sample_s spans [{sample_s[0]:.6g}, {sample_s[-1]:.6g}] m, outside the curve's [0, {length:.6g}]")


def _stored_reals(arrays: dict[str, np.ndarray], key: str) -> np.ndarray:
    """A saved curve's array ``key`` as float64; ValueError unless it holds real numbers (not text, complex, bool)."""
    a = np.asarray(arrays[key])
    if a.dtype.kind not in "iuf":
        raise ValueError(f"{key} holds {a.dtype} values, not real numbers")
    return a.astype(np.float64)


#: The fields of a stored FitReport by type (the scores are converted by FitReport.from_dict).
_REPORT_TEXT = ("criterion", "basis", "data")
_REPORT_COUNTS = ("n_basis", "degree", "n_points", "final_n_basis")
_REPORT_NUMBERS = ("noise", "residual_rms", "residual_max", "length_before", "length", "speed_error")


def _check_stored_report(report: FitReport) -> FitReport:
    """``report`` as saved; ValueError unless it holds text, counts and numbers where a fit writes them.

    A number not measured, NaN, is saved as null (JSON has no NaN) and comes back as NaN.
    """
    report = replace(report, **{k: math.nan for k in _REPORT_NUMBERS if getattr(report, k) is None})
    for name in _REPORT_TEXT:
        if not isinstance(getattr(report, name), str):
            raise ValueError(f"fit_report.{name} must be text, got {str(getattr(report, name))[:40]}")
    for name in _REPORT_COUNTS:
        v = getattr(report, name)
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= MAX_SAMPLES:
            raise ValueError(f"fit_report.{name} must be an integer in [0, {MAX_SAMPLES}], got {str(v)[:40]}")
    for name in _REPORT_NUMBERS:  # NaN: not measured (a curve built from samples has no noise estimate)
        v = getattr(report, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isinf(v):
            raise ValueError(f"fit_report.{name} must be a finite number or NaN, got {str(v)[:40]}")
    return report


class Curve:
    """A C² curve μ(s) in ℝ³ parametrised by arc length, s ∈ [0, L].

    Build one with :meth:`from_points` (a recording), :meth:`from_demonstration`
    (a :class:`~vf_envs.curves.Demonstration` read from a file),
    :meth:`from_samples` (points already spatially sampled), :meth:`load`
    (a curve saved by :meth:`save`) or :meth:`from_csv`; the shapes of
    :mod:`vf_envs.curves.library` are built the same way. The fit is
    re-parametrised by arc length, so |μ'(s)| ≈ 1 (eq. 1; the error is
    ``fit_report.speed_error``) and L is the length of the fitted curve.

    Attributes:
        length: L [m].
        spacing: Δ, the SS spacing [m].
        samples: (M, 3) spatially sampled points of the demonstration [m].
        sample_s: (M,) their coordinates on the curve (foot points) [m].
        sample_times: (M,) their demonstration times [s], or None.
        basis: "bernstein" or "bspline".
        n_basis: number of basis functions N of the representation (after
            the re-parametrisation; ``fit_report.n_basis`` is the fit's).
        degree: polynomial degree of each segment (N - 1 for Bernstein).
        fit_residual: largest distance of a sample from the curve [m].
        fit_report: :class:`~vf_envs.curves.FitReport`, what the fit did.
        source: where the curve came from (a file, a library name, ...).
        segments: the Bézier representation used by the evaluators.
        closed: a closed curve (``from_points(closed=True)``): μ(s + L) = μ(s),
            C⁴ across the seam at s = 0 = L; every method takes any s and
            evaluates it mod L, and :meth:`closest` finds points across the
            seam. ``kernel_segments`` is the table the compiled kernels get
            (three periods, so that a phase or an LQT window past the seam
            needs no wrapping inside them).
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
        *,
        fit_report: FitReport | None = None,
        source: str = "",
        closed: bool = False,
    ) -> None:
        self.segments = segments
        self.closed = bool(closed)
        self.samples = _readonly(samples)
        self.sample_s = _readonly(sample_s)
        self.sample_times = None if sample_times is None else _readonly(sample_times)
        self.spacing = float(spacing)
        self.basis = basis
        self.n_basis = int(n_basis)
        self.degree = int(degree)
        self.length = segments.length
        self.source = str(source)
        self.fit_residual = float(np.max(np.linalg.norm(self.position(self.sample_s) - samples, axis=1)))
        if fit_report is None:
            speed = np.linalg.norm(self.d1(np.linspace(0.0, self.length, 2001)), axis=1)
            fit_report = FitReport(criterion="n_basis", basis=basis, n_basis=self.n_basis, degree=self.degree,
                                   data="samples", n_points=int(self.samples.shape[0]), noise=math.nan,
                                   residual_rms=float(np.sqrt(np.mean(np.sum((self.position(self.sample_s)
                                                                              - samples) ** 2, axis=1)))),
                                   residual_max=self.fit_residual, length_before=self.length, length=self.length,
                                   speed_error=float(np.max(np.abs(speed - 1.0))), final_n_basis=self.n_basis)  # fmt: skip
        self.fit_report = fit_report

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
        tolerance: float | None = None,
        sampling: str = "chord",
        reparametrize: bool = True,
        strict: bool = True,
        closed: bool = False,
        source: str = "points",
    ) -> Curve:
        """Spatially sample a recorded path and fit a basis to it (eqs. 1-3).

        The pipeline (:mod:`vf_envs.curves.fitting`, docs/design.md §2):
        chord spatial sampling (eq. 1), spatial averaging of the whole
        recording along the sampled path, the basis and its size chosen by
        generalised cross-validation (or by ``tolerance`` / ``n_basis``),
        one parameter correction, and the arc-length re-parametrisation.

        Args:
            points: (n, 3) or (n, 2) recorded positions [m] (2-D → z = 0).
            spacing: SS spacing Δ [m]; also the resolution of the fit (knot
                intervals never below 2Δ).
            times: optional (n,) time stamps [s], carried to the samples.
            basis: "bernstein" (global, eq. 2, at most 30 functions),
                "bspline" (quintic by default, uniform knots) or "auto"
                (both families compete on the criterion).
            n_basis: number of basis functions; default by the criterion.
            degree: B-spline degree (3, 4 or 5); unused for Bernstein. The
                default 5 (C⁴) keeps curvature errors ~1e-4 where a cubic
                (C², piecewise-linear μ'') errs by ~1 % on a 10 cm circle.
            tolerance: None (default): the basis size minimising GCV, which
                does not follow noise that is independent from bin to bin.
                A number [m]: the smallest basis whose largest fit error
                meets it (Bernstein 6-20 functions, then B-splines with the
                knot interval halved from 4 cm, never below 2Δ) -- for
                noise-free input such as analytic shapes.
            sampling: "chord" (eq. 1) or "arclength" (noise-free input only);
                see :func:`~vf_envs.curves.spatial_sampling`.
            reparametrize: re-parametrise the fit by arc length (default);
                False keeps the chord coordinate (|μ'| ≈ 1 only roughly).
            strict: the re-parametrised curve must have ||μ'(s)| - 1| <=
                :data:`~vf_envs.curves.fitting.SPEED_LIMIT` (0.5 %) on all of
                [0, L] and a length within
                :func:`~vf_envs.curves.fitting.length_tolerance` of the
                chord-sampled (M - 1) Δ: should the chosen basis fail, the
                next candidates by GCV score are tried, and if none passes a
                ``VFError`` names the worst place (s and the value). False:
                the best of them is used with a ``VFWarning``.
            closed: the recording traces a closed path (it comes back to
                within ``CLOSE_TOLERANCE`` Δ of its start, possibly going on
                past it): the curve is a periodic B-spline, C⁴ across the
                seam, s taken mod L everywhere (:attr:`closed`). The samples
                end where the path returns to its start; the recording past
                that point is averaged in with the start.
            source: provenance recorded in the curve and its saved file.
        """
        pts = points_array(points)
        spacing = positive_float("spacing", spacing)
        opts = _fit_options(basis, n_basis, degree, tolerance, reparametrize, strict)
        closed = boolean("closed", closed)
        ss = spatial_sampling(pts, spacing, times, method=sampling)
        recording = (pts, np.arange(pts.shape[0], dtype=np.float64), ss.index, recording_noise(pts))
        samples, chord_s, sample_times, period = ss.points, ss.s, ss.times, None
        if closed:
            m, period = _one_lap(samples, spacing, source)
            samples, chord_s = samples[:m], chord_s[:m]
            sample_times = None if sample_times is None else sample_times[:m]
            recording = (pts, recording[1], ss.index[:m], recording[3])
        seg, report, _, _ = fit_points(chord_s, samples, spacing=spacing, recording=recording,
                                       arclength_samples=sampling == "arclength", period=period, **opts)  # fmt: skip
        return cls._assemble(seg, report, samples, chord_s, spacing, sample_times, source, closed=closed)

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
        tolerance: float | None = None,
        reparametrize: bool = True,
        strict: bool = True,
        source: str = "samples",
    ) -> Curve:
        """Fit a basis to points that are already spatially sampled.

        Sample k is taken to sit at s_k = k Δ, as SS produces; the fit uses
        the samples themselves (there is no recording to average). Arguments
        as in :meth:`from_points`.
        """
        pts = points_array(samples, "samples")
        if pts.shape[0] > MAX_SAMPLES:
            raise VFError(f"{pts.shape[0]} samples, more than the limit of {MAX_SAMPLES} for one curve")
        spacing = positive_float("spacing", spacing)
        opts = _fit_options(basis, n_basis, degree, tolerance, reparametrize, strict)
        gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if (gaps <= 0.0).any() or (gaps > spacing * (1.0 + 1e-6)).any():
            raise VFError(
                f"consecutive samples must be distinct and at most spacing={spacing} m apart "
                f"(arc length k·spacing); got gaps from {gaps.min():.3g} to {gaps.max():.3g} m"
            )
        if np.median(gaps) < 0.5 * spacing:  # SS's chords are spacing long (eq. 1), the last one at most
            raise VFError(f"the samples are {np.median(gaps):.3g} m apart (median), not spacing={spacing} m: pass the "
                          "spacing they were sampled with, or the recording to Curve.from_points")  # fmt: skip
        s = np.arange(pts.shape[0], dtype=np.float64) * spacing
        if times is not None:
            times = times_array(times, pts.shape[0])
        seg, report, _, _ = fit_points(s, pts, spacing=spacing, recording=None, **opts)
        return cls._assemble(seg, report, pts, s, spacing, times, source)

    @classmethod
    def from_demonstration(cls, demonstration: Demonstration, spacing: float = 0.005, **fit: Any) -> Curve:
        """:meth:`from_points` on a :class:`~vf_envs.curves.Demonstration` (its times carried).

        Keyword arguments are those of :meth:`from_points`; ``source``
        defaults to the demonstration's.
        """
        if not isinstance(demonstration, Demonstration):
            raise VFError(f"demonstration must be a Demonstration, got {type(demonstration).__name__}")
        fit.setdefault("source", demonstration.source)
        return cls.from_points(demonstration.points, spacing, times=demonstration.times, **fit)

    @classmethod
    def _assemble(cls, seg, report, samples, chord_s, spacing, times, source, closed=False) -> Curve:
        """The curve object: the samples placed at their foot points on the final fit."""
        guess = np.clip(chord_s * (report.length / max(report.length_before, 1e-300)), 0.0, seg.length)
        if closed:  # the feet round the seam, on three periods, kept within [0, L] in the samples' order
            foot = _project_on_curve(periodic_tiling(seg), samples, guess + seg.length, window=2.0 * spacing)
            foot = np.clip(foot - seg.length, 0.0, seg.length)
        else:
            foot = _project_on_curve(seg, samples, guess, window=2.0 * spacing)
        sample_s = np.maximum.accumulate(np.where(np.isfinite(foot), foot, guess))
        return cls(seg, samples, sample_s, spacing, report.basis, report.final_n_basis, report.degree, times,
                   fit_report=report, source=source, closed=closed)  # fmt: skip

    @cached_property
    def kernel_segments(self) -> BezierSegments:
        """The segments the compiled kernels evaluate: ``segments``, or for a closed curve three periods of them."""
        return periodic_tiling(self.segments) if self.closed else self.segments

    def wrap(self, s: Any) -> np.ndarray:
        """The phase taken mod L on a closed curve (into [0, L)); on an open one, s as given."""
        s_arr = self._coords(s)
        return np.mod(s_arr, self.length) if self.closed else s_arr

    def phase_difference(self, a: Any, b: Any) -> np.ndarray:
        """The phase difference a - b along the curve [m]; on a closed one the shorter way round."""
        d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
        return d - self.length * np.round(d / self.length) if self.closed else d

    def unwrap(self, s: Any) -> np.ndarray:
        """A sequence of phases without a closed curve's wraps (continuous across the seam); s itself if open."""
        s_arr = np.asarray(s, dtype=np.float64)
        return np.unwrap(s_arr, period=self.length) if self.closed else s_arr

    # ------------------------------------------------------------- evaluation
    def evaluate(self, s: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(μ(s), μ'(s), μ''(s)) in one pass; each of shape shape(s) + (3,)."""
        s_arr = self.wrap(s)
        flat = s_arr.reshape(-1)
        out = np.empty((flat.shape[0], 3, 3))
        seg = self.segments
        _kernels.eval_many(seg.breaks, seg.h0, seg.h1, seg.h2, flat, out)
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
        s_arr = self.wrap(s)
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
        x_arr = real_array("x", x, "an array (..., 3)")
        if x_arr.shape[-1:] != (3,):
            raise VFError(f"x must have a last axis of size 3, got shape {x_arr.shape}")
        if not np.isfinite(x_arr).all():
            raise VFError("x must be finite (NaN or inf would give a NaN margin)")
        return np.sum(d1 * d1, axis=-1) - np.sum((x_arr - mu) * d2, axis=-1)

    # ----------------------------------------------------------- closest point
    @cached_property
    def _grid(self) -> tuple[np.ndarray, np.ndarray]:
        n = max(65, math.ceil(self.length / (0.5 * self.spacing)) + 1)
        s = np.linspace(0.0, self.length, n)
        if self.closed:  # one step beyond each end, so that a minimum at the seam is bracketed from both sides
            step = s[1] - s[0]
            s = np.concatenate([[-step], s, [self.length + step]])
        return s, self.position(s)

    def closest(self, x: Any, tie_tolerance: float = TIE_TOLERANCE) -> ClosestPoint:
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
        seg, cand_s, cand_d = self.kernel_segments, np.empty(_kernels.NEAREST_CAP), np.empty(_kernels.NEAREST_CAP)
        k, flat = _kernels.nearest_candidates(seg.breaks, seg.h0, seg.h1, seg.h2, s_grid, p_grid, x, tie_tolerance,
                                              self._refine_tolerance, cand_s, cand_d)  # fmt: skip
        if self.closed:
            cand_s[:k] = np.mod(cand_s[:k], self.length)
        step = s_grid[1] - s_grid[0]
        best_s, best_d = float(cand_s[0]), float(cand_d[0])
        ties = [best_s]
        for d, s_c in zip(cand_d[1:k], cand_s[1:k]):
            if d - best_d <= tie_tolerance and all(abs(self.phase_difference(s_c, t)) > 2.0 * step for t in ties):
                ties.append(float(s_c))
        return ClosestPoint(
            s=best_s,
            point=self.position(best_s),
            distance=best_d,
            ambiguous=bool(flat) or len(ties) > 1,
            candidates=tuple(ties),
        )

    def nearest_s(self, points: Any) -> np.ndarray:
        """``closest(x).s`` for every row x of ``points`` (n, 3), in one compiled pass [m].

        The same grid, candidates and refinement as :meth:`closest` (its
        ``tie_tolerance`` at the default), without the per-point objects: for
        logs, e.g. the nearest point of every sample of a run.
        """
        pts = real_array("points", points, "an (n, 3) array")
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise VFError(f"points must have shape (n, 3), got shape {pts.shape}")
        if not np.isfinite(pts).all():
            raise VFError("points must be finite")
        s_grid, p_grid = self._grid
        seg, out = self.kernel_segments, np.empty(pts.shape[0])
        _kernels.nearest_many(seg.breaks, seg.h0, seg.h1, seg.h2, s_grid, p_grid, np.ascontiguousarray(pts), TIE_TOLERANCE,
                              self._refine_tolerance, out)  # fmt: skip
        return np.mod(out, self.length) if self.closed else out

    @property
    def _refine_tolerance(self) -> float:
        return 1e-13 * max(1.0, self.length)

    # --------------------------------------------------------------------- IO
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the curve to a versioned ``.npz`` file, atomically.

        The file holds the fitted Bézier segments (so :meth:`load` gives the
        same curve to the last bit, on any machine), the samples and their
        times, the spacing, the :class:`FitReport`, the source and the
        package version; no pickled objects.
        """
        seg = self.segments
        meta = {
            "format": _NPZ_FORMAT,
            "version": _NPZ_VERSION,
            "vf_envs": _package_version(),
            "spacing": self.spacing,
            "basis": self.basis,
            "n_basis": self.n_basis,
            "degree": self.degree,
            "source": self.source,
            "fit_report": self.fit_report.as_dict(),
            "closed": self.closed,
        }
        arrays = {
            "meta": np.array(json.dumps(json_safe(meta))),
            "breaks": np.asarray(seg.breaks),
            "control_points": np.asarray(seg.c0),
            "samples": np.asarray(self.samples),
            "sample_s": np.asarray(self.sample_s),
        }
        if self.sample_times is not None:
            arrays["sample_times"] = np.asarray(self.sample_times)
        with atomic_write(path, "wb") as fh:
            np.savez_compressed(fh, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Curve:
        """Read a curve written by :meth:`save` (never unpickles anything).

        Raises:
            VFError: the file does not exist, is not a saved curve, or is
                damaged (naming the file and what is wrong).
        """
        path = Path(path)
        if not path.exists() and not path.is_symlink():
            raise VFError(f"no curve file at {str(path)!r}")
        # a FIFO or a device is refused before it is opened, a declared size before anything is inflated
        return cls._from_arrays(read_npz(path, MAX_CURVE_FILE_BYTES, "curve"), str(path))

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], where: str) -> Curve:
        if "meta" not in arrays:
            raise VFError(f"{where!r} is not a saved vf_envs curve (no 'meta' entry); for a recording use "
                          "vf_envs.curves.load_demonstration")  # fmt: skip
        try:
            meta = json.loads(str(arrays["meta"][()]))
        except (ValueError, TypeError, RecursionError) as exc:  # RecursionError: JSON nested without end
            raise VFError(f"{where!r}: unreadable curve metadata ({type(exc).__name__}: {str(exc)[:80]})") from None
        if not isinstance(meta, dict) or meta.get("format") != _NPZ_FORMAT:
            raise VFError(f"{where!r} is not a saved vf_envs curve")
        if meta.get("version") != _NPZ_VERSION:
            raise VFError(f"{where!r}: curve file version {meta.get('version')!r}; this vf_envs reads version "
                          f"{_NPZ_VERSION}")  # fmt: skip
        missing = [k for k in ("breaks", "control_points", "samples", "sample_s") if k not in arrays]
        if missing:
            raise VFError(f"{where!r}: damaged curve file, missing {', '.join(missing)}")
        try:
            breaks, c0 = _stored_reals(arrays, "breaks"), _stored_reals(arrays, "control_points")
            if breaks.ndim != 1 or c0.ndim != 3 or c0.shape[0] != breaks.shape[0] - 1 or c0.shape[2] != 3:
                raise ValueError(f"breaks {breaks.shape} and control points {c0.shape} do not match")
            if not (np.isfinite(breaks).all() and np.isfinite(c0).all() and (np.diff(breaks) > 0).all()):
                raise ValueError("non-finite or non-increasing values")
            samples = points_array(_stored_reals(arrays, "samples"), "samples")
            sample_s = _stored_reals(arrays, "sample_s")
            if sample_s.shape != (samples.shape[0],):
                raise ValueError(f"sample_s has shape {sample_s.shape}, samples {samples.shape}")
            times = arrays.get("sample_times")
            times = None if times is None else times_array(_stored_reals(arrays, "sample_times"), samples.shape[0])
            report = FitReport.from_dict(meta["fit_report"])
            report = _check_stored_report(report)
            spacing, basis, n_basis, degree = meta["spacing"], meta["basis"], meta["n_basis"], meta["degree"]
            _check_stored_fit(spacing, basis, n_basis, degree, breaks, c0, samples, sample_s)
            seg = BezierSegments.from_control_points(breaks, c0)
            closed = meta.get("closed", False)  # files written before closed curves existed hold open ones
            if not isinstance(closed, bool):
                raise ValueError(f"closed must be true or false, got {str(closed)[:20]}")
            curve = cls(seg, samples, sample_s, float(spacing), basis, n_basis, degree, times, fit_report=report,
                        source=str(meta.get("source", "")), closed=closed)  # fmt: skip
        except (KeyError, TypeError, ValueError, OverflowError) as exc:  # OverflowError: an infinite N in the scores
            raise VFError(f"{where!r}: damaged curve file ({str(exc)[:200]})") from exc
        off = float(np.max(np.linalg.norm(curve.position(sample_s) - samples, axis=1)))
        allowed = 3.0 * min(float(report.residual_max), MAX_FIT_RESIDUAL) + min(curve.spacing, MAX_FIT_RESIDUAL)
        if not off <= allowed:
            raise VFError(f"{where!r}: damaged curve file (a stored sample lies {off:.3g} m from the stored curve at "
                          f"its s, more than the {allowed:.3g} m its fit allows)")  # fmt: skip
        speed = np.linalg.norm(curve.d1(np.linspace(0.0, curve.length, 2001)), axis=1)
        low, high = STORED_SPEED_RANGE
        if not (speed.min() >= low and speed.max() <= high):
            raise VFError(f"{where!r}: damaged curve file (its speed |μ'(s)| spans [{speed.min():.3g}, "
                          f"{speed.max():.3g}], outside the [{low:g}, {high:g}] of an arc-length parametrisation)")  # fmt: skip
        return curve

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Export the spatial samples and the fit settings as CSV, atomically.

        For other tools. :meth:`from_csv` refits the samples with the same
        basis, which gives the identical curve for curves built by
        :meth:`from_samples`; a curve fitted to a whole recording
        (:meth:`from_points`) comes back refitted from its samples only, and
        :meth:`from_csv` warns. :meth:`save` keeps any curve exactly.
        """
        header = (f"spacing={self.spacing!r} basis={self.basis} n_basis={self.n_basis} degree={self.degree} "
                  f"data={self.fit_report.data}")  # fmt: skip
        with atomic_write(path) as fh:
            fh.write(f"{_CSV_MAGIC}\n# {header}\n")
            writer = csv.writer(fh, lineterminator="\n")
            has_t = self.sample_times is not None
            writer.writerow(["s", "x", "y", "z"] + (["t"] if has_t else []))
            for k in range(self.samples.shape[0]):
                row = [self.spacing * k, *self.samples[k]] + ([self.sample_times[k]] if has_t else [])
                writer.writerow([repr(float(v)) for v in row])

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], spacing: float | None = None, **fit: Any) -> Curve:
        """Load a curve written by :meth:`to_csv`, or a raw demonstration.

        A raw demonstration is a CSV with a header naming columns ``x, y[, z]
        [, t]`` (other columns are refused); it is spatially sampled with
        ``spacing`` (required) and fitted with the keyword arguments of
        :meth:`from_points`. :func:`~vf_envs.curves.load_demonstration`
        reads more layouts.
        """
        path = Path(path)
        if not path.exists() and not path.is_symlink():
            raise VFError(f"no curve file at {str(path)!r}")
        check_regular_file(path, MAX_DEMONSTRATION_BYTES)
        lines = read_text_lines(path)
        if lines and lines[0].strip() == _CSV_MAGIC:
            if spacing is not None or fit:
                raise VFError("a saved curve carries its own spacing and fit; pass no other arguments")
            try:
                meta = dict(item.split("=", 1) for item in lines[1].lstrip("# ").split())
                spacing_saved, basis = float(meta["spacing"]), meta["basis"]
                n_basis, degree = int(meta["n_basis"]), int(meta["degree"]) if meta["basis"] == "bspline" else 5
            except (IndexError, KeyError, ValueError) as exc:
                raise VFError(f"{str(path)!r}: damaged curve header on line 2 ({exc})") from exc
            cols, data = _read_table(lines[2:], path, first_line=3)
            if not {"x", "y", "z"} <= set(cols):
                raise VFError(f"{str(path)!r}: a saved curve needs columns x, y, z; got {', '.join(cols)}")
            if meta.get("data") == "recording":
                warnings.warn(f"{str(path)!r} holds the samples of a curve fitted to a whole recording: it is "
                              "refitted from the samples only (Curve.save keeps the exact fit)", stacklevel=2)
            samples = data[:, [cols.index(c) for c in "xyz"]]
            times = data[:, cols.index("t")] if "t" in cols else None
            return cls.from_samples(samples, spacing_saved, times=times, basis=basis, n_basis=n_basis, degree=degree,
                                    source=str(path))  # fmt: skip
        if spacing is None:
            raise VFError(f"{str(path)!r} is a raw demonstration: pass spacing= to sample it")
        cols, data = _read_table(lines, path)
        allowed = {"x", "y", "z", "t"}
        if not {"x", "y"} <= set(cols) or set(cols) - allowed:
            raise VFError(f"{str(path)!r}: columns must be x, y[, z][, t]; got {', '.join(cols)}")
        xyz = [cols.index(c) for c in "xyz" if c in cols]
        times = data[:, cols.index("t")] if "t" in cols else None
        fit.setdefault("source", str(path))
        return cls.from_points(data[:, xyz], spacing, times=times, **fit)

    # ------------------------------------------------------------------ misc
    def _coords(self, s: Any) -> np.ndarray:
        s_arr = real_array("s", s, "a phase or an array")
        if not np.isfinite(s_arr).all():
            raise VFError("s must be finite")
        return s_arr

    def __repr__(self) -> str:
        return (
            f"Curve(length={self.length:.4g} m, spacing={self.spacing:g} m, basis={self.basis!r}, "
            f"n_basis={self.n_basis}, fit_residual={self.fit_residual:.2g} m{', closed' if self.closed else ''})"
        )


#: A closed recording must come back to within this many spacings Δ of its first sample.
CLOSE_TOLERANCE = 2.0


def _one_lap(samples: np.ndarray, spacing: float, source: str) -> tuple[int, float]:
    """(samples in one lap, the period: the last one's chord coordinate plus the closing chord) of a closed path.

    The lap ends where the path, having left its start by more than 3Δ, first comes back within Δ of it heading
    the way it started (within 60°: a figure-eight passes its start crosswise halfway), the samples from there on
    left out (a recording that goes on past the start); else at the last sample, which must be within
    :data:`CLOSE_TOLERANCE` Δ of the first.
    """
    gap = np.linalg.norm(samples - samples[0], axis=1)
    left = np.flatnonzero(gap > 3.0 * spacing)
    if left.size == 0 or samples.shape[0] < 4:
        raise VFError(f"{source or 'the recording'}: a closed curve must leave its start by more than 3Δ = "
                      f"{3 * spacing:.3g} m; it stays within {gap.max():.3g} m")  # fmt: skip
    steps = np.diff(samples, axis=0)
    heading = steps / np.maximum(np.linalg.norm(steps, axis=1, keepdims=True), 1e-300)
    along = np.concatenate([[0.0], heading @ heading[0]])  # the heading into each sample against the first
    back = np.flatnonzero((gap[left[0]:] <= spacing) & (along[left[0]:] > 0.5))
    m = int(left[0] + back[0]) if back.size else samples.shape[0]
    closing = float(gap[m - 1])
    if closing > CLOSE_TOLERANCE * spacing:
        raise VFError(f"{source or 'the recording'} does not come back to its start: it ends {closing:.3g} m from it "
                      f"(a closed curve needs {CLOSE_TOLERANCE:g} Δ = {CLOSE_TOLERANCE * spacing:.3g} m at most); "
                      "pass closed=False for an open curve")  # fmt: skip
    return m, float((m - 1) * spacing + closing)


def _readonly(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=np.float64)
    out.setflags(write=False)
    return out


def _read_table(lines: list[str], path: Path, first_line: int = 1) -> tuple[list[str], np.ndarray]:
    cols, data, _ = read_csv_table(lines, path, first_line)
    return cols, data


def _fit_options(basis: Any, n_basis: Any, degree: Any, tolerance: Any, reparametrize: Any,
                 strict: Any = True) -> dict[str, Any]:  # fmt: skip
    """Validated fit options for :func:`vf_envs.curves.fitting.fit_points`."""
    basis = choice("basis", basis, BASES)
    degree = integer("degree", degree)
    if degree not in (3, 4, 5):
        raise VFError(f"degree must be 3, 4 or 5, got {degree}")
    if n_basis is not None:
        n_basis = integer("n_basis", n_basis)
    if tolerance is not None:
        tolerance = positive_float("tolerance", tolerance)
    return {"basis": basis, "n_basis": n_basis, "degree": degree, "tolerance": tolerance,
            "reparametrize_fit": boolean("reparametrize", reparametrize), "strict": boolean("strict", strict)}  # fmt: skip


def _package_version() -> str:
    from vf_envs import __version__

    return __version__
