"""Spatial sampling (SS) of a recorded demonstration (paper Sec. II-A, eq. 1).

The SS filter of Braglia, Tebaldi and Biagiotti (paper ref. [13]) keeps the
geometry of a demonstration and discards its timing. Eq. 1 asks that
consecutive samples be Δ apart, ‖r_Δ,k+1 - r_Δ,k‖ = Δ -- a *chord*. The
default method therefore places each new sample on the recorded polyline,
after the previous sample, at Euclidean distance Δ from it (the first point
where the polyline leaves the sphere of radius Δ around the last sample);
recorded points closer than Δ to the last sample are skipped. A dwell, jitter
smaller than Δ and the speed of the demonstration create no samples.

Measuring Δ *along* the raw polyline instead (``method="arclength"``) is
exact for noise-free input, but noise adds length to a polyline: 0.05 mm of
noise on a densely recorded 0.48 m half ellipse makes it 0.71 m long. It is
kept for noise-free polylines (waypoints, analytic shapes) where the
samples should keep the polyline's own arc length; docs/design.md §2.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from vf_envs._numba_cache import kernel
from vf_envs._validation import choice, points_array, positive_float, times_array
from vf_envs.errors import VFError

__all__ = ["MAX_SAMPLES", "SAMPLING_METHODS", "SpatialSamples", "spatial_sampling"]

#: Relative tolerance on Δ: a recorded point whose distance from the last
#: sample is Δ up to rounding counts as reached (so a straight recording of
#: length n Δ keeps its end point as the last sample).
LENGTH_RTOL = 1e-9

#: Largest number of samples one curve may have: 40 m at Δ = 2 mm, far
#: beyond any demonstration. A recording in millimetres read as metres would
#: otherwise ask for billions of samples; the fit's time grows as about
#: n^1.7 (2 000 samples: 1.4 s, 8 000: 7.7 s, 20 000: 37 s on one core).
MAX_SAMPLES = 20_000

#: Methods of :func:`spatial_sampling`.
SAMPLING_METHODS = ("chord", "arclength")


class SpatialSamples(NamedTuple):
    """Result of :func:`spatial_sampling`.

    Attributes:
        points: (M, 3) samples [m], each on the recorded polyline.
        s: (M,) curvilinear coordinates ``k * spacing`` [m] (eq. 1).
        times: (M,) times interpolated along the polyline [s], or ``None``
            when no times were given.
        index: (M,) fractional index of each sample in the recording
            (sample k lies between recorded points ``floor(index[k])`` and
            the next one).
    """

    points: np.ndarray
    s: np.ndarray
    times: np.ndarray | None
    index: np.ndarray


def spatial_sampling(points: Any, spacing: float, times: Any = None, *, method: str = "chord") -> SpatialSamples:
    """Spatially sample a recorded polyline (eq. 1).

    Args:
        points: (n, 3) or (n, 2) recorded positions [m]; 2-D is lifted to z = 0.
        spacing: Δ [m], > 0.
        times: optional (n,) non-decreasing time stamps [s] of ``points``.
            A sample exactly at a dwell gets the time of arrival; the
            motion after it is timed from the departure.
        method: ``"chord"`` (default, eq. 1: each sample at Euclidean
            distance Δ from the previous one, on the polyline after it) or
            ``"arclength"`` (every Δ of travel along the polyline; only for
            noise-free input).

    Returns:
        The samples, their coordinates s_k = kΔ, their times and their
        positions in the recording. The remainder shorter than Δ at the end
        of the recording is dropped, so L = (M - 1) Δ.

    Raises:
        VFError: on NaN/inf, a shape other than (n, 2)/(n, 3), fewer than two
            distinct points, a spacing that is not > 0 or leaves fewer than
            two samples, more than :data:`MAX_SAMPLES` samples, or bad
            ``times``.
    """
    pts = points_array(points)
    spacing = positive_float("spacing", spacing)
    method = choice("method", method, SAMPLING_METHODS)
    t = None if times is None else times_array(times, pts.shape[0])

    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if not (seg > 0.0).any():
        raise VFError("points must contain at least two distinct positions")
    total = float(seg.sum())
    if not math.isfinite(total):
        raise VFError("points are too large: the length of the recording overflows")
    bound = total / spacing * (1.0 + LENGTH_RTOL)  # chords are never longer than the arcs they span
    if bound > MAX_SAMPLES:
        raise VFError(
            f"the recording is {total:.6g} m long: at spacing {spacing} m that is up to "
            f"{math.floor(bound) + 1 if math.isfinite(bound) else 'infinitely many'} "
            f"samples, more than the limit of {MAX_SAMPLES} (positions must be in metres)"
        )
    if method == "chord":
        out = np.empty((int(bound) + 2, 3))
        index = np.empty(int(bound) + 2)
        m = _chord_samples(pts, spacing, LENGTH_RTOL, out, index)
        if m < 2:
            reach = float(np.max(np.linalg.norm(pts - pts[0], axis=1)))
            raise VFError(
                f"spacing {spacing} m is longer than the recording reaches: no recorded point is that far "
                f"from the first one (at most {reach:.6g} m; the polyline is {total:.6g} m long)"
            )
        samples, index = out[:m].copy(), index[:m].copy()
    else:
        if spacing > total * (1.0 + LENGTH_RTOL):
            raise VFError(f"spacing {spacing} m is longer than the polyline ({total:.6g} m)")
        samples, index = _arclength_samples(pts, seg, spacing, total)
    s = np.arange(samples.shape[0], dtype=np.float64) * spacing
    sample_times = None
    if t is not None:
        i = np.minimum(np.floor(index).astype(np.int64), pts.shape[0] - 2)
        sample_times = t[i] + (index - i) * (t[i + 1] - t[i])
    return SpatialSamples(samples, s, sample_times, index)


def _arclength_samples(pts: np.ndarray, seg: np.ndarray, spacing: float, total: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples every ``spacing`` of travel along the polyline; (points, fractional indices)."""
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    n_intervals = int(np.floor(total / spacing * (1.0 + LENGTH_RTOL)))
    query = np.minimum(np.arange(n_intervals + 1, dtype=np.float64) * spacing, total)
    # Segment k of positive length runs from point i_k to i_k + 1; a sample at
    # its end belongs to it, so a sample at a dwell gets the arrival time and
    # the next segment starts from the departure time.
    start = np.flatnonzero(seg > 0.0)
    k = np.minimum(np.searchsorted(cum[start + 1], query, side="left"), start.size - 1)
    i = start[k]
    frac = (query - cum[i]) / seg[i]
    return pts[i] + frac[:, None] * (pts[i + 1] - pts[i]), i + frac


@kernel
def _chord_samples(pts, spacing, rtol, out, index):  # pragma: no cover - compiled
    """Chord SS into ``out``/``index``; returns the number of samples M.

    The current sample p lies on recorded segment i (between points i and
    i + 1). The next one is where the polyline after p first leaves the
    sphere |r - p| = Δ: scan the recorded points j > i for the first with
    |r_j - p| >= Δ, then intersect the sphere with the segment that ends at
    r_j (starting at p itself when that segment is the one p lies on).
    """
    n = pts.shape[0]
    d2 = spacing * spacing
    reach2 = (spacing * (1.0 - rtol)) ** 2
    p0, p1, p2 = pts[0, 0], pts[0, 1], pts[0, 2]
    out[0, 0], out[0, 1], out[0, 2] = p0, p1, p2
    index[0] = 0.0
    m = 1
    i = 0
    while True:
        j = i + 1
        while j < n:
            e0, e1, e2 = pts[j, 0] - p0, pts[j, 1] - p1, pts[j, 2] - p2
            if e0 * e0 + e1 * e1 + e2 * e2 >= reach2:
                break
            j += 1
        if j >= n or m >= out.shape[0]:
            return m
        if j == i + 1:
            a0, a1, a2 = p0, p1, p2
            f0 = index[m - 1] - i  # where p sits on segment i
        else:
            a0, a1, a2 = pts[j - 1, 0], pts[j - 1, 1], pts[j - 1, 2]
            f0 = 0.0
        b0, b1, b2 = pts[j, 0], pts[j, 1], pts[j, 2]
        g0, g1, g2 = b0 - a0, b1 - a1, b2 - a2
        h0, h1, h2 = a0 - p0, a1 - p1, a2 - p2
        qa = g0 * g0 + g1 * g1 + g2 * g2
        qb = 2.0 * (h0 * g0 + h1 * g1 + h2 * g2)
        qc = h0 * h0 + h1 * h1 + h2 * h2 - d2
        if (b0 - p0) ** 2 + (b1 - p1) ** 2 + (b2 - p2) ** 2 <= d2:
            t = 1.0  # r_j is Δ away up to rounding: it is the sample
        else:
            # a is inside the sphere (qc < 0), b outside: one root in (0, 1].
            t = (-qb + np.sqrt(qb * qb - 4.0 * qa * qc)) / (2.0 * qa)
            if t > 1.0:
                t = 1.0
        p0, p1, p2 = a0 + t * g0, a1 + t * g1, a2 + t * g2
        out[m, 0], out[m, 1], out[m, 2] = p0, p1, p2
        index[m] = (j - 1) + f0 + t * (1.0 - f0)
        m += 1
        i = j - 1
