"""Spatial sampling (SS) of a recorded demonstration (paper Sec. II-A).

The SS filter of Braglia et al. (paper ref. [13]) keeps the geometry of a
demonstration and discards its timing: samples are emitted every ``spacing``
metres of travel, so that the curvilinear coordinate of sample ``k`` is
``s_k = k * spacing`` and the length is ``L = (M - 1) * spacing`` (eq. 1).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from vf_envs._validation import points_array, positive_float, times_array
from vf_envs.errors import VFError

__all__ = ["SpatialSamples", "spatial_sampling"]

#: Relative tolerance on the polyline length when deciding whether a last
#: sample fits: a polyline whose length is ``n * spacing`` up to rounding gets
#: its ``n + 1``-th sample at the very end instead of losing it.
LENGTH_RTOL = 1e-9


class SpatialSamples(NamedTuple):
    """Result of :func:`spatial_sampling`.

    Attributes:
        points: (M, 3) samples [m], each on the recorded polyline.
        s: (M,) arc-length coordinates ``k * spacing`` [m].
        times: (M,) times interpolated along the polyline [s], or ``None``
            when no times were given.
    """

    points: np.ndarray
    s: np.ndarray
    times: np.ndarray | None


def spatial_sampling(points: Any, spacing: float, times: Any = None) -> SpatialSamples:
    """Sample a polyline exactly ``spacing`` apart along its length.

    The recorded points are joined by straight segments; a sample is placed
    wherever the distance travelled *along that polyline* (not the chord from
    the previous sample) reaches the next multiple of ``spacing``. Recorded
    points closer together than ``spacing`` are therefore skipped, repeated
    points (a dwell) add nothing, and the result does not depend on the time
    law of the demonstration. The remainder shorter than ``spacing`` at the
    end of the polyline is dropped, so ``L = (M - 1) * spacing``.

    Args:
        points: (n, 3) or (n, 2) recorded positions [m]; 2-D is lifted to z = 0.
        spacing: distance between consecutive samples Δ [m], > 0 and no longer
            than the polyline.
        times: optional (n,) non-decreasing time stamps [s] of ``points``.
            A sample exactly at a dwell gets the time of arrival; the
            motion after it is timed from the departure.

    Returns:
        The samples, their arc-length coordinates and their times.

    Raises:
        VFError: on NaN/inf, a shape other than (n, 2)/(n, 3), fewer than two
            distinct points, a non-positive spacing or one longer than the
            polyline, or bad ``times``.
    """
    pts = points_array(points)
    spacing = positive_float("spacing", spacing)
    t = None if times is None else times_array(times, pts.shape[0])

    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    moving = seg > 0.0  # zero-length segments are dwells: they add no length
    if not moving.any():
        raise VFError("points must contain at least two distinct positions")
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    if spacing > total * (1.0 + LENGTH_RTOL):
        raise VFError(f"spacing {spacing} m is longer than the polyline ({total:.6g} m)")

    n_intervals = int(np.floor(total / spacing * (1.0 + LENGTH_RTOL)))
    s = np.arange(n_intervals + 1, dtype=np.float64) * spacing
    # The last sample may exceed the length by rounding only: put it at the end.
    query = np.minimum(s, total)
    # Segment k of positive length runs from point i_k to i_k + 1; a sample at
    # its end belongs to it, so a sample at a dwell gets the arrival time and
    # the next segment starts from the departure time.
    start = np.flatnonzero(moving)
    k = np.minimum(np.searchsorted(cum[start + 1], query, side="left"), start.size - 1)
    i = start[k]
    frac = (query - cum[i]) / seg[i]
    samples = pts[i] + frac[:, None] * (pts[i + 1] - pts[i])
    sample_times = None if t is None else t[i] + frac * (t[i + 1] - t[i])
    return SpatialSamples(samples, s, sample_times)
