"""Spatial sampling (SS) of a demonstration: ``vf_envs.curves.spatial_sampling``.

Paper eq. 1: consecutive samples Δ apart as chords (the default ``"chord"``
method), s_k = kΔ, L = (M - 1)Δ, independent of the time law of the
demonstration, robust to dwells and jitter smaller than Δ; and the
``"arclength"`` method for noise-free polylines (Δ along the polyline).
"""

from __future__ import annotations

import numpy as np
import pytest

from vf_envs.curves import Curve, spatial_sampling
from vf_envs.errors import VFError


def _polyline_arclength(vertices: np.ndarray, point: np.ndarray) -> tuple[float, float]:
    """(distance from ``point`` to the polyline, arc length of its foot point)."""
    best = (np.inf, np.nan)
    travelled = 0.0
    for a, b in zip(vertices[:-1], vertices[1:]):
        seg = b - a
        seg_len = float(np.linalg.norm(seg))
        if seg_len == 0.0:
            continue
        u = float(np.clip((point - a) @ seg / seg_len**2, 0.0, 1.0))
        dist = float(np.linalg.norm(a + u * seg - point))
        if dist < best[0]:
            best = (dist, travelled + u * seg_len)
        travelled += seg_len
    return best


# --------------------------------------------------------------- straight line
@pytest.mark.parametrize("method", ["chord", "arclength"])
def test_straight_line_samples_are_exactly_spacing_apart(method):
    a = np.array([0.1, -0.2, 0.3])
    b = np.array([1.1, 0.3, 0.5])
    spacing = 0.01
    ss = spatial_sampling(np.array([a, b]), spacing, method=method)
    length = np.linalg.norm(b - a)
    m = ss.points.shape[0]
    assert m == int(np.floor(length / spacing)) + 1
    np.testing.assert_array_equal(ss.s, np.arange(m) * spacing)
    np.testing.assert_allclose(ss.s[-1], (m - 1) * spacing, rtol=0, atol=0)
    chords = np.linalg.norm(np.diff(ss.points, axis=0), axis=1)
    np.testing.assert_allclose(chords, spacing, rtol=1e-12, atol=0)


@pytest.mark.parametrize("method, atol", [("chord", 1e-14), ("arclength", 1e-15)])
def test_straight_line_samples_are_at_their_arc_length(method, atol):
    a = np.array([0.1, -0.2, 0.3])
    b = np.array([1.1, 0.3, 0.5])
    direction = (b - a) / np.linalg.norm(b - a)
    ss = spatial_sampling(np.array([a, b]), 0.01, method=method)
    np.testing.assert_allclose(ss.points, a + ss.s[:, None] * direction, rtol=0, atol=atol)


@pytest.mark.parametrize("method", ["chord", "arclength"])
def test_recorded_points_closer_than_spacing_are_skipped(method):
    """A densely recorded line gives the same number of samples as its two ends."""
    u = np.linspace(0.0, 1.0, 1001)  # 1 mm recording steps, 1 cm spacing
    pts = np.c_[u, 0.5 * u, np.zeros_like(u)]
    ss = spatial_sampling(pts, 0.01, method=method)
    length = np.hypot(1.0, 0.5)
    assert ss.points.shape[0] == int(np.floor(length / 0.01)) + 1


# ------------------------------------------------------------ along polyline
L_SHAPE = np.array([[0.0, 0.0, 0.0], [0.105, 0.0, 0.0], [0.105, 0.1, 0.0]])


def test_arclength_samples_lie_on_the_polyline_at_their_arc_length():
    ss = spatial_sampling(L_SHAPE, 0.01, method="arclength")
    assert ss.points.shape[0] == 21  # L = 0.205 m -> 20 intervals
    for point, s in zip(ss.points, ss.s):
        dist, arclength = _polyline_arclength(L_SHAPE, point)
        assert dist <= 1e-15
        assert arclength == pytest.approx(s, rel=0, abs=1e-15)


def test_arclength_sample_straddling_a_corner_is_spacing_apart_along_the_polyline_not_by_chord():
    spacing = 0.01
    ss = spatial_sampling(L_SHAPE, spacing, method="arclength")
    # Samples 10 and 11 are on either side of the corner at s = 0.105.
    np.testing.assert_allclose(ss.points[10], [0.10, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(ss.points[11], [0.105, 0.005, 0.0], atol=1e-15)
    chord = np.linalg.norm(ss.points[11] - ss.points[10])
    assert chord == pytest.approx(np.hypot(0.005, 0.005), rel=1e-12)
    assert chord < spacing * 0.75
    arc = _polyline_arclength(L_SHAPE, ss.points[11])[1] - _polyline_arclength(L_SHAPE, ss.points[10])[1]
    assert arc == pytest.approx(spacing, rel=1e-12)


# ------------------------------------------------------------------- chords
def test_chord_samples_are_spacing_apart_and_on_the_polyline():
    """Eq. 1: ‖r_k+1 - r_k‖ = Δ exactly, each sample on the polyline after the previous one."""
    ss = spatial_sampling(L_SHAPE, 0.01)
    chords = np.linalg.norm(np.diff(ss.points, axis=0), axis=1)
    np.testing.assert_allclose(chords, 0.01, rtol=1e-12, atol=0)
    arclength = [_polyline_arclength(L_SHAPE, p) for p in ss.points]
    assert max(d for d, _ in arclength) <= 1e-15
    assert (np.diff([a for _, a in arclength]) > 0).all()


def test_chord_sample_after_a_corner_is_the_sphere_crossing():
    """Sample 10 is at x = 0.1; the next is where |r - r_10| = Δ on the leg after the corner (0.105, y)."""
    spacing = 0.01
    ss = spatial_sampling(L_SHAPE, spacing)
    np.testing.assert_allclose(ss.points[10], [0.10, 0.0, 0.0], atol=1e-15)
    expected_y = np.sqrt(spacing**2 - 0.005**2)
    np.testing.assert_allclose(ss.points[11], [0.105, expected_y, 0.0], atol=1e-15)
    # It is shorter along the polyline than Δ: the chord cuts the corner.
    assert 0.005 + expected_y > spacing


def test_chord_sampling_ignores_jitter_smaller_than_spacing_at_the_start_and_end():
    """Back-and-forth within Δ around the first and the last point adds no samples and moves none."""
    rng = np.random.default_rng(4)
    line = np.c_[np.linspace(0.0, 0.3, 301), np.zeros(301), np.zeros(301)]
    start_jitter = rng.uniform(-0.004, 0.004, (200, 3)) * [1.0, 1.0, 0.0]
    end_jitter = line[-1] + rng.uniform(-0.004, 0.004, (200, 3)) * [1.0, 1.0, 0.0]
    start_jitter[0] = 0.0  # the recording starts at the line's start
    plain = spatial_sampling(line, 0.01)
    jittery = spatial_sampling(np.vstack([start_jitter, line, end_jitter]), 0.01)
    assert jittery.points.shape == plain.points.shape
    np.testing.assert_allclose(jittery.points, plain.points, atol=1e-12)


def test_chord_sampling_of_a_noisy_recording_keeps_the_length():
    """Noise adds length to a polyline, not to its chords: 0.3 mm noise on a densely recorded 0.48 m half ellipse.

    Along the polyline the noisy recording is several times too long; chords Δ apart
    give (M - 1)Δ within 1 % of the true length (the chords' sag and the noise
    both stay below Δ).
    """
    rng = np.random.default_rng(5)
    t = np.linspace(-np.pi / 2, np.pi / 2, 5000)
    pts = np.c_[0.2 * np.cos(t), 0.1 * np.sin(t)] + rng.normal(0.0, 3e-4, (t.size, 2))
    true_length = 0.48442  # quarter perimeter × 2 of a = 0.2, b = 0.1
    along = spatial_sampling(pts, 0.005, method="arclength")
    chord = spatial_sampling(pts, 0.005)
    assert along.s[-1] > 2.0 * true_length
    assert chord.s[-1] == pytest.approx(true_length, rel=0.015)


def test_fractional_index_locates_each_sample_in_the_recording():
    pts = _wiggly_path()
    ss = spatial_sampling(pts, 0.004)
    i = np.minimum(np.floor(ss.index).astype(int), pts.shape[0] - 2)
    frac = ss.index - i
    np.testing.assert_allclose(pts[i] + frac[:, None] * (pts[i + 1] - pts[i]), ss.points, atol=1e-15)
    assert (np.diff(ss.index) > 0).all()


def test_unknown_method_lists_the_methods():
    with pytest.raises(VFError, match="method must be one of 'chord', 'arclength'"):
        spatial_sampling(L_SHAPE, 0.01, method="along")


def test_a_recording_in_the_wrong_units_hits_the_sample_cap():
    """A 0.5 m path in millimetres read as metres asks for 10⁵ × more samples: refused with the numbers."""
    t = np.linspace(0.0, np.pi, 2000)
    pts_mm = 1000.0 * np.c_[0.1 * np.cos(t), 0.1 * np.sin(t), np.zeros_like(t)] * 1e4
    with pytest.raises(VFError, match=r"more than the limit of 20000 \(positions must be in metres\)"):
        spatial_sampling(pts_mm, 0.005)


def test_a_spacing_that_asks_for_infinitely_many_samples_is_refused_with_a_message():
    """L/Δ overflows to inf (a 1e12 m recording at 1e-300 m): the same refusal, not an OverflowError."""
    with pytest.raises(VFError, match=r"up to infinitely many samples, more than the limit"):
        spatial_sampling(np.array([[1e12, 0.0], [0.0, 0.0]]), 1e-300)


@pytest.mark.parametrize("method", ["chord", "arclength"])
def test_remainder_shorter_than_spacing_is_dropped(method):
    pts = np.array([[0.0, 0.0], [1.05, 0.0]])
    ss = spatial_sampling(pts, 0.1, method=method)
    assert ss.points.shape[0] == 11
    assert ss.s[-1] == pytest.approx(1.0, rel=1e-15)
    np.testing.assert_allclose(ss.points[-1], [1.0, 0.0, 0.0], atol=1e-15)


@pytest.mark.parametrize("method", ["chord", "arclength"])
def test_spacing_equal_to_length_gives_the_two_ends(method):
    pts = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0]])
    ss = spatial_sampling(pts, 0.5, method=method)
    np.testing.assert_array_equal(ss.s, [0.0, 0.5])
    np.testing.assert_allclose(ss.points, pts, atol=1e-16)


# ------------------------------------------------------- relative tolerance
def _ten_steps_along_x():
    x = np.arange(11) * 0.1  # 0.30000000000000004, ... : not exact multiples
    return np.c_[x, np.zeros(11), np.zeros(11)], 0.1, 10


def _float_sum_diagonal():
    d = np.array([1.0, 2.0, -0.5])
    d /= np.linalg.norm(d)
    steps = np.cumsum(np.r_[0.0, np.full(10, 0.1)])  # sums to 0.9999999999999999
    return steps[:, None] * d, 0.1, 10


def _zigzag_345(seed):
    rng = np.random.default_rng(seed)
    k = rng.integers(1, 6, size=8)
    steps = [np.array([0.03, 0.04 * (-1) ** i, 0.0]) * kk for i, kk in enumerate(k)]
    pts = np.cumsum(np.r_[[np.zeros(3)], steps], axis=0)
    return pts, 0.05, int(k.sum())


def _slightly_short():
    return np.array([[0.0, 0.0, 0.0], [1.0 - 1e-13, 0.0, 0.0]]), 0.1, 10


@pytest.mark.parametrize(
    "case",
    [_ten_steps_along_x, _float_sum_diagonal, _slightly_short] + [lambda s=s: _zigzag_345(s) for s in range(5)],
    ids=["10x0.1", "float-sum", "short-by-1e-13"] + [f"zigzag-345-{s}" for s in range(5)],
)
def test_length_multiple_of_spacing_up_to_rounding_keeps_last_sample_at_end(case):
    """Along the polyline (the zigzags' 3-4-5 legs are whole multiples of Δ = 5 cm)."""
    pts, spacing, n = case()
    ss = spatial_sampling(pts, spacing, method="arclength")
    assert ss.points.shape[0] == n + 1
    np.testing.assert_allclose(ss.points[-1], pts[-1], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(ss.s, np.arange(n + 1) * spacing)


# ---------------------------------------------------------- time invariance
def _wiggly_path(n=400):
    t = np.linspace(0.0, 2.0 * np.pi, n)
    return np.c_[0.2 * np.cos(t), 0.1 * np.sin(2 * t), 0.02 * t]


def test_retiming_gives_bit_identical_samples():
    pts = _wiggly_path()
    rng = np.random.default_rng(0)
    t_a = np.linspace(0.0, 4.0, pts.shape[0])
    t_b = np.cumsum(rng.uniform(0.0, 0.05, pts.shape[0]))
    a = spatial_sampling(pts, 0.004, t_a)
    b = spatial_sampling(pts, 0.004, t_b)
    c = spatial_sampling(pts, 0.004)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.points, c.points)
    np.testing.assert_array_equal(a.s, b.s)


def test_dwell_adds_no_samples():
    pts = _wiggly_path()
    times = np.linspace(0.0, 4.0, pts.shape[0])
    # Insert dwells: repeat points 0, 100 and 399 several times, times increasing.
    idx = np.sort(np.r_[np.arange(pts.shape[0]), [0, 0, 100, 100, 100, 399, 399]])
    dwell_times = np.cumsum(np.r_[0.0, np.full(idx.size - 1, 0.01)])
    plain = spatial_sampling(pts, 0.004, times)
    dwell = spatial_sampling(pts[idx], 0.004, dwell_times)
    assert dwell.points.shape == plain.points.shape
    np.testing.assert_array_equal(dwell.points, plain.points)
    np.testing.assert_array_equal(dwell.s, plain.s)


def test_recording_density_does_not_change_samples():
    """A line recorded with a non-uniform time law (uneven point density) gives the same samples."""
    rng = np.random.default_rng(1)
    a = np.array([0.1, -0.2, 0.3])
    b = np.array([0.7, 0.4, 0.1])
    uniform = np.linspace(0.0, 1.0, 50)
    uneven = np.sort(np.r_[0.0, 1.0, rng.uniform(0.0, 1.0, 3000)])
    s1 = spatial_sampling(a + uniform[:, None] * (b - a), 0.01)
    s2 = spatial_sampling(a + uneven[:, None] * (b - a), 0.01)
    assert s1.points.shape == s2.points.shape
    # Only the accumulated polyline length differs, by a few ulps.
    np.testing.assert_allclose(s1.points, s2.points, rtol=0, atol=1e-14)


# --------------------------------------------------------------------- times
def test_times_on_constant_speed_line_are_s_over_v():
    speed = 0.07
    x = np.sort(np.r_[0.0, 0.5, np.random.default_rng(2).uniform(0.0, 0.5, 37)])
    pts = np.c_[x, np.zeros_like(x), np.zeros_like(x)]
    times = 1.5 + x / speed
    ss = spatial_sampling(pts, 0.01, times)
    np.testing.assert_allclose(ss.times, 1.5 + ss.s / speed, rtol=1e-12, atol=0)


def test_times_are_none_without_times():
    assert spatial_sampling(L_SHAPE, 0.01).times is None


def test_times_are_non_decreasing():
    pts = _wiggly_path()
    rng = np.random.default_rng(3)
    steps = rng.uniform(0.0, 0.02, pts.shape[0])
    steps[rng.random(pts.shape[0]) < 0.2] = 0.0  # equal consecutive times allowed
    ss = spatial_sampling(pts, 0.003, np.cumsum(steps))
    assert ss.times.shape == ss.s.shape
    assert (np.diff(ss.times) >= 0.0).all()


def test_sample_at_a_dwell_gets_the_arrival_time():
    x = np.array([0.0, 0.1, 0.1, 0.2])
    pts = np.c_[x, np.zeros(4)]
    ss = spatial_sampling(pts, 0.05, [0.0, 1.0, 3.0, 4.0])
    assert ss.s[2] == pytest.approx(0.1)
    assert ss.times[2] == pytest.approx(1.0, abs=1e-12)
    assert ss.times[1] == pytest.approx(0.5, abs=1e-12)
    assert ss.times[4] == pytest.approx(4.0, abs=1e-12)


def test_times_after_a_dwell_are_interpolated_from_the_departure():
    """Constant 0.1 m/s with a 2 s stop at x = 0.1: the sample at x = 0.15 is reached at t = 3.5."""
    x = np.array([0.0, 0.1, 0.1, 0.2])
    pts = np.c_[x, np.zeros(4)]
    ss = spatial_sampling(pts, 0.05, [0.0, 1.0, 3.0, 4.0])
    assert ss.times[3] == pytest.approx(3.5, abs=1e-12)


# ---------------------------------------------------------------------- 2-D
def test_2d_input_is_lifted_to_z0():
    pts2 = _wiggly_path()[:, :2]
    ss2 = spatial_sampling(pts2, 0.004)
    ss3 = spatial_sampling(np.c_[pts2, np.zeros(len(pts2))], 0.004)
    assert ss2.points.shape[1] == 3
    np.testing.assert_array_equal(ss2.points[:, 2], 0.0)
    np.testing.assert_array_equal(ss2.points, ss3.points)


# ----------------------------------------------------------------- bad input
GOOD = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.5, 0.5, 0.0]])


@pytest.mark.parametrize(
    "points, match",
    [
        (np.array([[0.0, 0.0, 0.0], [np.nan, 1.0, 0.0], [1.0, 1.0, 0.0]]), "NaN or inf"),
        (np.array([[0.0, 0.0, 0.0], [1.0, np.inf, 0.0]]), "NaN or inf"),
        (np.array([[0.0, -np.inf], [1.0, 0.0]]), "NaN or inf"),
        (np.ones((5, 3)), "two distinct"),
        (np.array([[0.1, 0.2]]), "at least two points"),
        (np.zeros((5, 4)), r"shape \(n, 2\) or \(n, 3\)"),
        (np.zeros((5, 1)), r"shape \(n, 2\) or \(n, 3\)"),
        (np.zeros(5), r"shape \(n, 2\) or \(n, 3\)"),
        (np.zeros((4, 2, 3)), r"shape \(n, 2\) or \(n, 3\)"),
        ([[0.0, 0.0], [1.0, "a"]], "array of numbers"),
    ],
    ids=["nan", "inf", "-inf-2d", "all-same", "one-point", "n4", "n1", "1d", "3d", "non-numeric"],
)
def test_bad_points_raise(points, match):
    with pytest.raises(VFError, match=match):
        spatial_sampling(points, 0.01)


@pytest.mark.parametrize(
    "spacing, match",
    [(0.0, "> 0"), (-0.01, "> 0"), (np.nan, "finite"), (np.inf, "finite"), (1.01, "longer than the recording reaches"),
     (0.8, "at most 0.707107 m"), ("0.1", "real number"), (None, "real number")],
    ids=["zero", "negative", "nan", "inf", "too-long", "beyond-reach", "string", "none"],
)
def test_bad_spacing_raises(spacing, match):
    with pytest.raises(VFError, match=match):
        spatial_sampling(GOOD, spacing)  # polyline length 1.0 m, farthest point 0.707 m from the start


def test_arclength_spacing_longer_than_the_polyline_raises():
    with pytest.raises(VFError, match="longer than the polyline"):
        spatial_sampling(GOOD, 1.01, method="arclength")


@pytest.mark.parametrize(
    "times, match",
    [
        ([0.0, 1.0], r"times must have shape \(3,\)"),
        ([[0.0, 1.0, 2.0]], r"times must have shape \(3,\)"),
        ([0.0, np.nan, 2.0], "NaN or inf"),
        ([0.0, 1.0, np.inf], "NaN or inf"),
        ([0.0, 2.0, 1.0], "non-decreasing"),
    ],
    ids=["short", "2d", "nan", "inf", "decreasing"],
)
def test_bad_times_raise(times, match):
    with pytest.raises(VFError, match=match):
        spatial_sampling(GOOD, 0.1, times)


def test_vferror_is_a_value_error():
    with pytest.raises(ValueError):
        spatial_sampling(np.ones((3, 3)), 0.1)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(points=np.ones((4, 3)), spacing=0.1), "two distinct"),
        (dict(points=GOOD, spacing=-1.0), "> 0"),
        (dict(points=GOOD, spacing=0.1, times=[2.0, 1.0, 0.0]), "non-decreasing"),
        (dict(points=np.zeros((3, 4)), spacing=0.1), "shape"),
    ],
    ids=["all-same", "spacing", "times", "shape"],
)
def test_curve_from_points_reports_sampling_errors(kwargs, match):
    with pytest.raises(VFError, match=match):
        Curve.from_points(**kwargs)


def test_inputs_are_not_modified():
    pts = _wiggly_path()
    times = np.linspace(0.0, 3.0, pts.shape[0])
    pts_copy, times_copy = pts.copy(), times.copy()
    ss = spatial_sampling(pts, 0.004, times)
    np.testing.assert_array_equal(pts, pts_copy)
    np.testing.assert_array_equal(times, times_copy)
    # Outputs do not alias the inputs.
    assert not np.shares_memory(ss.points, pts)
    assert not np.shares_memory(ss.times, times)
