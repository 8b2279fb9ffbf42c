"""The curve μ(s): basis fits, compiled evaluation, geometry, EDS margin, closest point, IO.

Analytic references throughout: exact polynomials for the fits, closed-form
curvature/torsion/evolutes for circle, ellipse, helix and twisted cubic.
Tolerances on library shapes reflect their fit errors (position tolerance
5e-5 m of the default ``Curve.from_points`` rule); the measured errors are
noted next to each bound.
"""

from __future__ import annotations

import copy
import os
import pickle

import numpy as np
import pytest

from vf_envs.curves import Curve, fit_bernstein, fit_bspline, library, spatial_sampling
from vf_envs.curves.bases import evaluate_reference
from vf_envs.errors import VFError, VFWarning

#: The analytic checks below place the shapes about the origin (the library's default is in the robot's workspace).
ORIGIN = (0.0, 0.0, 0.0)

# ------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def circle():
    return library.circle(radius=0.1, center=ORIGIN)


@pytest.fixture(scope="module")
def fine_circle():
    """A circle r = 0.1 fitted to 1e-6 m (Bernstein N = 12), for checks of the oracle itself."""
    t = np.linspace(-np.pi / 2, 1.5 * np.pi, 2514)
    return Curve.from_points(0.1 * np.c_[np.cos(t), np.sin(t)], 0.005, tolerance=1e-6)


@pytest.fixture(scope="module")
def ellipse():
    return library.ellipse(a=0.2, b=0.1, center=ORIGIN)


@pytest.fixture(scope="module")
def helix():
    return library.helix(radius=0.05, pitch=0.03, center=ORIGIN)


@pytest.fixture(scope="module")
def monitor():
    return library.monitor_path()


@pytest.fixture(scope="module")
def figure_eight():
    return library.figure_eight(center=ORIGIN)


LINE_START = np.array([0.1, 0.2, 0.3])
LINE_DIR = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])


@pytest.fixture(scope="module")
def line():
    return Curve.from_points(np.array([LINE_START, LINE_START + 0.4 * LINE_DIR]), 0.01)


def _wiggle_points():
    t = np.linspace(0.0, np.pi, 800)
    return np.c_[0.2 * np.cos(t), 0.1 * np.sin(t), 0.01 * t]


@pytest.fixture(scope="module")
def wiggle_curves():
    """A smooth 3-D curve with each basis (Bernstein, quintic and cubic B-spline)."""
    pts = _wiggle_points()
    return {
        "bernstein": Curve.from_points(pts, 0.005, basis="bernstein"),
        "bspline5": Curve.from_points(pts, 0.005, basis="bspline"),
        "bspline3": Curve.from_points(pts, 0.005, basis="bspline", degree=3),
    }


def _interior(curve, n=2001, margin=0.05):
    return np.linspace(margin * curve.length, (1.0 - margin) * curve.length, n)


# ---------------------------------------------------- exact polynomial fits

# A cubic in u = s/L: μ(u) = Σ_k A_k u^k (not arc-length parametrised on purpose).
CUBIC = np.array([[0.1, -0.2, 0.05], [0.3, 0.1, -0.2], [-0.4, 0.25, 0.1], [0.2, -0.15, 0.3]])
CUBIC_SPACING = 0.01
CUBIC_M = 41
CUBIC_L = (CUBIC_M - 1) * CUBIC_SPACING


def _cubic(s, order=0):
    u = np.asarray(s)[..., None] / CUBIC_L
    out = np.zeros(u.shape[:-1] + (3,))
    for k in range(order, 4):
        falling = np.prod(np.arange(k, k - order, -1)) if order else 1
        out += falling * CUBIC[k] * u ** (k - order)
    return out / CUBIC_L**order


def _cubic_samples():
    s = np.arange(CUBIC_M) * CUBIC_SPACING
    return s, _cubic(s)


def _fit_cubic(basis, n_basis, degree):
    """Fit the cubic at s_k = kΔ directly (its chords exceed Δ, so it is not
    an arc-length sampling and Curve.from_samples rightly refuses it)."""
    s, pts = _cubic_samples()
    if basis == "bernstein":
        seg, deg = fit_bernstein(s, pts, n_basis), n_basis - 1
    else:
        seg, deg = fit_bspline(s, pts, n_basis, degree), degree
    return Curve(seg, pts, s, CUBIC_SPACING, basis, n_basis, deg)


@pytest.mark.parametrize(
    "basis, n_basis, degree",
    [("bernstein", 4, None), ("bernstein", 6, None), ("bernstein", 10, None), ("bspline", 8, 3), ("bspline", 12, 5)],
)
def test_fit_of_a_cubic_is_exact(basis, n_basis, degree):
    curve = _fit_cubic(basis, n_basis, degree)
    assert curve.length == pytest.approx(CUBIC_L, rel=1e-15)
    s = np.linspace(0.0, CUBIC_L, 1001)
    np.testing.assert_allclose(curve.position(s), _cubic(s), rtol=0, atol=1e-12)
    assert curve.fit_residual <= 1e-12


@pytest.mark.parametrize(
    "basis, n_basis, degree",
    [("bernstein", 4, None), ("bernstein", 8, None), ("bspline", 8, 3), ("bspline", 12, 5)],
)
def test_derivatives_of_fitted_cubic_match_analytic(basis, n_basis, degree):
    curve = _fit_cubic(basis, n_basis, degree)
    s = np.linspace(0.0, CUBIC_L, 1001)
    _, d1, d2 = curve.evaluate(s)
    np.testing.assert_allclose(d1, _cubic(s, 1), rtol=0, atol=1e-11)
    np.testing.assert_allclose(d2, _cubic(s, 2), rtol=0, atol=1e-9)
    np.testing.assert_allclose(curve.d3(s), _cubic(s, 3), rtol=0, atol=1e-8)


def test_fit_bernstein_directly_reproduces_cubic():
    s, pts = _cubic_samples()
    seg = fit_bernstein(s, pts, 5)
    q = np.linspace(0.0, CUBIC_L, 333)
    mu, d1, d2 = evaluate_reference(seg, q)
    np.testing.assert_allclose(mu, _cubic(q), atol=1e-12)
    np.testing.assert_allclose(d1, _cubic(q, 1), atol=1e-11)
    np.testing.assert_allclose(d2, _cubic(q, 2), atol=1e-9)


def test_fit_bspline_directly_reproduces_cubic_on_uneven_s():
    """fit_bspline takes arbitrary increasing s (not only kΔ)."""
    rng = np.random.default_rng(4)
    s = np.sort(np.r_[0.0, CUBIC_L, rng.uniform(0.0, CUBIC_L, 60)])
    seg = fit_bspline(s, _cubic(s), 9, degree=4)
    q = np.linspace(0.0, CUBIC_L, 333)
    mu, d1, _ = evaluate_reference(seg, q)
    np.testing.assert_allclose(mu, _cubic(q), atol=1e-12)
    np.testing.assert_allclose(d1, _cubic(q, 1), atol=1e-11)


# ------------------------------------------- compiled kernel vs SciPy reference


def _coords_with_edges(curve, n=1501, pad=0.1):
    br = curve.segments.breaks
    return np.r_[
        np.linspace(-pad, curve.length + pad, n),
        br,
        np.nextafter(br, -np.inf),
        np.nextafter(br, np.inf),
        -1.0,
        curve.length + 2.0,
    ]


@pytest.mark.parametrize("name", ["bernstein", "bspline5", "bspline3"])
def test_compiled_evaluator_matches_scipy_reference(wiggle_curves, name):
    curve = wiggle_curves[name]
    s = _coords_with_edges(curve)
    seg = curve.segments
    for got, ref, control in zip(curve.evaluate(s), evaluate_reference(seg, s), (seg.c0, seg.c1, seg.c2)):
        # Both sums are rounded at about eps·n·Σ|c_i| b_i(u) <= eps·n·max|c_i|: a high-degree Bernstein fit
        # has control points far larger than the curve (alternating), and its values carry that error.
        scale = max(np.abs(ref).max(), np.abs(control).max())
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize(
    "make", [library.circle, library.monitor_path, library.helix], ids=["circle", "monitor", "helix"]
)
def test_compiled_evaluator_matches_reference_on_library_curves(make):
    curve = make()
    s = _coords_with_edges(curve, n=4001)
    seg = curve.segments
    for got, ref, control in zip(curve.evaluate(s), evaluate_reference(seg, curve.wrap(s)), (seg.c0, seg.c1, seg.c2)):
        # a closed curve is evaluated mod L; rounding as in test_compiled_evaluator_matches_scipy_reference
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * max(np.abs(ref).max(), np.abs(control).max()))


def test_compiled_evaluator_matches_reference_for_largest_bernstein_basis():
    """N = 30 has control points ~1e8 (ill-conditioned fit): agreement to rounding of the coefficients."""
    t = np.linspace(-np.pi / 2, 1.5 * np.pi, 2514)
    pts = 0.1 * np.c_[np.cos(t), np.sin(t), 0.3 * np.sin(3 * t)]
    with pytest.warns(VFWarning, match="μ'"):  # N = 30 cannot hold |μ'| = 1 here; only the evaluation is tested
        curve = Curve.from_points(pts, 0.005, basis="bernstein", n_basis=30, strict=False)
    s = _coords_with_edges(curve)
    seg = curve.segments
    for got, ref, coef in zip(curve.evaluate(s), evaluate_reference(seg, s), (seg.c0, seg.c1, seg.c2)):
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-13 * np.abs(coef).max())


@pytest.mark.parametrize("name", ["bernstein", "bspline5"])
def test_linear_extrapolation_outside_the_curve(wiggle_curves, name):
    curve = wiggle_curves[name]
    length = curve.length
    mu0, d10, _ = curve.evaluate(0.0)
    mul, d1l, _ = curve.evaluate(length)
    before = np.array([-1e-9, -0.01, -0.3, -5.0])
    after = length - before
    mu, d1, d2 = curve.evaluate(before)
    np.testing.assert_allclose(mu, mu0 + before[:, None] * d10, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(d1, np.broadcast_to(d10, d1.shape))
    np.testing.assert_array_equal(d2, 0.0)
    mu, d1, d2 = curve.evaluate(after)
    np.testing.assert_allclose(mu, mul + (after - length)[:, None] * d1l, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(d1, np.broadcast_to(d1l, d1.shape))
    np.testing.assert_array_equal(d2, 0.0)
    np.testing.assert_array_equal(curve.d3(np.r_[before, after]), 0.0)


def test_extrapolation_is_continuous_at_the_ends(wiggle_curves):
    curve = wiggle_curves["bernstein"]
    for edge, outside in ((0.0, -1e-12), (curve.length, curve.length + 1e-12)):
        np.testing.assert_allclose(curve.position(outside), curve.position(edge), atol=1e-11)
        np.testing.assert_allclose(curve.d1(outside), curve.d1(edge), atol=1e-12)


@pytest.mark.parametrize(
    "make", [library.circle, library.helix, library.monitor_path], ids=["circle", "helix", "monitor"]
)
def test_derivatives_match_central_finite_differences(make):
    curve = make()
    s = np.linspace(0.01, curve.length - 0.01, 500)
    h = 1e-4
    p0, pp, pm = curve.position(s), curve.position(s + h), curve.position(s - h)
    fd1 = (pp - pm) / (2 * h)
    fd2 = (pp - 2 * p0 + pm) / h**2
    # truncation h²/6 |μ'''| and rounding ~eps/h²: measured 2e-7 (circle) .. 8e-6 (monitor) on d1
    np.testing.assert_allclose(curve.d1(s), fd1, rtol=0, atol=5e-5)
    np.testing.assert_allclose(curve.d2(s), fd2, rtol=0, atol=5e-3)  # |μ''| up to 31


@pytest.mark.parametrize("name", ["bspline5", "bspline3"])
def test_bspline_fit_is_c2_across_breaks(wiggle_curves, name):
    curve = wiggle_curves[name]
    breaks = curve.segments.breaks[1:-1]
    assert breaks.size > 5
    left = curve.evaluate(np.nextafter(breaks, -np.inf))
    right = curve.evaluate(np.nextafter(breaks, np.inf))
    full = curve.evaluate(np.linspace(0.0, curve.length, 2000))
    for lo, hi, ref in zip(left, right, full):
        np.testing.assert_allclose(lo, hi, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_bspline_segments_join_with_equal_derivative_control_points(monitor):
    """C² exactly: last control point of segment j equals the first of j+1 for μ, μ', μ''."""
    seg = monitor.segments
    for c in (seg.c0, seg.c1, seg.c2):
        np.testing.assert_allclose(c[:-1, -1], c[1:, 0], rtol=0, atol=1e-9 * np.abs(c).max())


# ------------------------------------------------------------------ geometry


def test_circle_has_unit_speed(circle):
    s = _interior(circle)
    np.testing.assert_allclose(np.linalg.norm(circle.d1(s), axis=-1), 1.0, atol=1e-3)  # measured 1.5e-4


def test_circle_curvature_times_radius_is_one(circle):
    # Measured max |κr - 1| = 1.04e-3 at 5-8 % of L (global Bernstein N = 10 meeting the 5e-5 m
    # position tolerance), 3e-4 in the middle; 1.5e-3 bounds it.
    s = _interior(circle)
    np.testing.assert_allclose(circle.curvature(s) * 0.1, 1.0, atol=1.5e-3)
    np.testing.assert_allclose(circle.radius(s), 0.1, atol=1.5e-4)


def test_circle_osculating_center_is_the_centre(circle):
    s = _interior(circle)
    dist = np.linalg.norm(circle.osculating_center(s), axis=-1)
    assert dist.max() <= 1.5e-4  # measured 1.07e-4, consistent with the κ error above


def test_circle_normal_points_to_the_centre(circle):
    s = _interior(circle)
    p = circle.position(s)
    n = circle.normal(s)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(n, -p / np.linalg.norm(p, axis=-1, keepdims=True), atol=1e-3)
    np.testing.assert_allclose(np.sum(n * circle.tangent(s), axis=-1), 0.0, atol=1e-12)


def test_circle_is_planar_with_zero_torsion(circle):
    s = _interior(circle)
    np.testing.assert_allclose(circle.torsion(s), 0.0, atol=1e-12)


def test_tangent_is_unit_d1(circle):
    s = np.linspace(-0.1, circle.length + 0.1, 301)
    d1 = circle.d1(s)
    np.testing.assert_allclose(circle.tangent(s), d1 / np.linalg.norm(d1, axis=-1, keepdims=True), atol=1e-15)


def _ellipse_parameter(curve, s, a=0.2, b=0.1):
    p = curve.position(s)
    return np.arctan2(p[:, 1] / b, p[:, 0] / a)


def test_ellipse_curvature_matches_closed_form(ellipse):
    a, b = 0.2, 0.1
    s = _interior(ellipse, n=4001)
    t = _ellipse_parameter(ellipse, s)
    kappa = a * b / (a**2 * np.sin(t) ** 2 + b**2 * np.cos(t) ** 2) ** 1.5
    np.testing.assert_allclose(ellipse.curvature(s), kappa, rtol=1e-2)  # measured 0.56 % at the vertices


def test_ellipse_osculating_center_is_on_the_evolute(ellipse):
    a, b = 0.2, 0.1
    s = _interior(ellipse, n=4001)
    t = _ellipse_parameter(ellipse, s)
    evolute = np.c_[(a**2 - b**2) / a * np.cos(t) ** 3, (b**2 - a**2) / b * np.sin(t) ** 3, np.zeros_like(t)]
    dist = np.linalg.norm(ellipse.osculating_center(s) - evolute, axis=-1)
    assert dist.max() <= 1e-3  # measured 0.51 mm (radius 2 cm .. 40 cm)


HELIX_R = 0.05
HELIX_C = 0.03 / (2 * np.pi)


def test_helix_curvature_and_torsion_match_closed_form(helix):
    s = _interior(helix)
    denom = HELIX_R**2 + HELIX_C**2
    np.testing.assert_allclose(helix.curvature(s), HELIX_R / denom, rtol=1e-2)  # measured 1.0e-3
    np.testing.assert_allclose(helix.torsion(s), HELIX_C / denom, rtol=1e-2)  # measured 0.93 % (μ''' at 5 % of L)


def test_helix_osculating_center_is_one_over_kappa_along_the_normal(helix):
    s = _interior(helix)
    centre = helix.osculating_center(s)
    expected = helix.position(s) + helix.normal(s) / helix.curvature(s)[:, None]
    np.testing.assert_allclose(centre, expected, rtol=0, atol=1e-15)
    radius = np.linalg.norm(centre - helix.position(s), axis=-1)
    np.testing.assert_allclose(radius, 1.0 / helix.curvature(s), rtol=1e-12)


def test_helix_osculating_center_lies_beyond_the_axis_by_c2_over_r(helix):
    s = _interior(helix)
    centre = helix.osculating_center(s)
    p = helix.position(s)
    beyond = HELIX_C**2 / HELIX_R  # 0.456 mm
    # On the opposite side of the z axis from the point...
    assert (np.sum(centre[:, :2] * p[:, :2], axis=-1) < 0.0).all()
    # ...at c²/r from it: measured error 5e-5 m (the 1e-3 relative κ error times 1/κ = 5 cm).
    np.testing.assert_allclose(np.hypot(centre[:, 0], centre[:, 1]), beyond, rtol=0, atol=1e-4)
    # ...at the height of the point (the normal of a helix is horizontal).
    np.testing.assert_allclose(centre[:, 2], p[:, 2], atol=1e-4)


def _twisted_cubic_curve():
    """r(u) = (a u, b u², c u³), u = s/L, fitted exactly by a cubic Bernstein basis."""
    spacing, m = 0.005, 61
    length = (m - 1) * spacing
    abc = np.array([0.2, 0.15, 0.1])
    u = np.arange(m) * spacing / length
    s, pts = u * length, abc * np.c_[u, u**2, u**3]
    # Not an arc-length sampling (chords exceed Δ), so build the Curve from the fit directly.
    curve = Curve(fit_bernstein(s, pts, 4), pts, s, spacing, "bernstein", 4, 3)
    return curve, abc, length


def test_curvature_and_torsion_formulas_on_non_unit_speed_curve():
    """κ and τ are parametrisation-invariant: compare with the closed forms in u."""
    curve, (a, b, c), length = _twisted_cubic_curve()
    s = np.linspace(0.0, length, 301)
    u = s / length
    r1 = np.c_[np.full_like(u, a), 2 * b * u, 3 * c * u**2]
    r2 = np.c_[np.zeros_like(u), np.full_like(u, 2 * b), 6 * c * u]
    r3 = np.c_[np.zeros_like(u), np.zeros_like(u), np.full_like(u, 6 * c)]
    cross = np.cross(r1, r2)
    kappa = np.linalg.norm(cross, axis=-1) / np.linalg.norm(r1, axis=-1) ** 3
    tau = np.sum(cross * r3, axis=-1) / np.sum(cross * cross, axis=-1)
    assert np.abs(np.linalg.norm(curve.d1(s), axis=-1) - 1).max() > 0.1  # really not unit speed
    np.testing.assert_allclose(curve.curvature(s), kappa, rtol=1e-9)
    np.testing.assert_allclose(curve.torsion(s), tau, rtol=1e-8)
    # principal normal: the part of r'' orthogonal to r', normalised
    t_hat = r1 / np.linalg.norm(r1, axis=-1, keepdims=True)
    perp = r2 - np.sum(r2 * t_hat, axis=-1, keepdims=True) * t_hat
    n = perp / np.linalg.norm(perp, axis=-1, keepdims=True)
    np.testing.assert_allclose(curve.normal(s), n, atol=1e-9)
    np.testing.assert_allclose(curve.osculating_center(s), curve.position(s) + n / kappa[:, None], atol=1e-9)


def test_straight_line_has_no_curvature(line):
    s = np.linspace(-0.1, line.length + 0.1, 101)
    assert line.curvature(s).max() < 1e-9
    assert np.isinf(line.radius(s)).all()
    np.testing.assert_array_equal(line.normal(s), 0.0)
    assert np.isnan(line.osculating_center(s)).all()
    np.testing.assert_array_equal(line.torsion(s), 0.0)
    np.testing.assert_allclose(line.tangent(s), np.broadcast_to(LINE_DIR, (101, 3)), atol=1e-12)
    np.testing.assert_allclose(line.position(s), LINE_START + s[:, None] * LINE_DIR, atol=1e-12)


# ------------------------------------------------------------ vectorisation


@pytest.mark.parametrize("method", ["position", "d1", "d2", "d3", "tangent", "normal", "osculating_center"])
def test_vector_valued_shapes(circle, method):
    f = getattr(circle, method)
    assert np.shape(f(0.1)) == (3,)
    assert np.shape(f(np.full((4, 5), 0.1))) == (4, 5, 3)
    assert np.shape(f([0.1, 0.2])) == (2, 3)


@pytest.mark.parametrize("method", ["curvature", "radius", "torsion"])
def test_scalar_valued_shapes(circle, method):
    f = getattr(circle, method)
    assert np.shape(f(0.1)) == ()
    assert np.shape(f(np.full((4, 5), 0.1))) == (4, 5)


def test_evaluate_returns_three_arrays_of_the_input_shape(circle):
    for arr in circle.evaluate(np.zeros((2, 3, 4))):
        assert arr.shape == (2, 3, 4, 3)


def test_array_evaluation_equals_pointwise_evaluation(monitor):
    rng = np.random.default_rng(5)
    s = rng.uniform(-0.1, monitor.length + 0.1, size=(3, 7))
    mu, d1, d2 = monitor.evaluate(s)
    kappa = monitor.curvature(s)
    for idx in np.ndindex(s.shape):
        m1, a1, b1 = monitor.evaluate(s[idx])
        np.testing.assert_array_equal(mu[idx], m1)
        np.testing.assert_array_equal(d1[idx], a1)
        np.testing.assert_array_equal(d2[idx], b1)
        assert kappa[idx] == pytest.approx(monitor.curvature(s[idx]), rel=1e-15)  # np.cross: 1 ulp


def test_non_finite_s_raises(circle):
    for bad in (np.nan, np.inf, [0.1, np.nan]):
        with pytest.raises(VFError, match="finite"):
            circle.position(bad)


# ---------------------------------------------------------------- EDS margin


def test_eds_margin_is_the_second_derivative_of_half_squared_distance(monitor):
    rng = np.random.default_rng(6)
    s = rng.uniform(-0.05, monitor.length + 0.05, 200)
    x = rng.normal([0.55, 0.0, 0.4], 0.2, size=(200, 3))
    mu, d1, d2 = monitor.evaluate(s)
    expected = np.sum(d1 * d1, axis=-1) - np.sum((x - mu) * d2, axis=-1)
    np.testing.assert_allclose(monitor.eds_margin(s, x), expected, rtol=1e-14, atol=1e-13)
    # and it is d²/ds² of ½|x - μ(s)|² (central differences, interior points)
    inner = (s > 0.01) & (s < monitor.length - 0.01)
    h = 1e-4
    cost = [0.5 * np.sum((x[inner] - monitor.position(s[inner] + k * h)) ** 2, axis=-1) for k in (-1, 0, 1)]
    fd = (cost[0] - 2 * cost[1] + cost[2]) / h**2
    np.testing.assert_allclose(monitor.eds_margin(s[inner], x[inner]), fd, atol=1e-3 * np.abs(fd).max())


@pytest.mark.parametrize("offset", [-0.1, 0.0, 0.03, 0.05, 0.1, 0.15, 0.25])
def test_eds_margin_on_circle_is_one_minus_offset_over_radius(circle, offset):
    s = _interior(circle, n=101)
    x = circle.position(s) + offset * circle.normal(s)
    h = circle.eds_margin(s, x)
    # |μ'|² and κ are 1 and 10 up to ~1e-3 relative
    np.testing.assert_allclose(h, 1.0 - offset / 0.1, atol=1.5e-3 * (1 + abs(offset) / 0.1))


def test_eds_margin_sign_on_circle(circle):
    s = _interior(circle, n=101)
    mu, n = circle.position(s), circle.normal(s)
    assert (circle.eds_margin(s, mu) > 0.99).all()
    assert np.abs(circle.eds_margin(s, np.zeros(3))).max() < 2e-3  # centre: EDS, h ≈ 0
    assert (circle.eds_margin(s, mu + 0.15 * n) < -0.45).all()  # beyond the centre


def test_eds_margin_broadcasting(circle):
    x = np.array([0.01, 0.02, 0.0])
    s = np.linspace(0.0, circle.length, 5)
    h_vec = circle.eds_margin(s, x)
    assert h_vec.shape == (5,)
    for k in range(5):
        assert h_vec[k] == pytest.approx(float(circle.eds_margin(s[k], x)), rel=1e-15)
    assert np.shape(circle.eds_margin(0.1, x)) == ()
    xs = np.tile(x, (5, 1))
    np.testing.assert_array_equal(circle.eds_margin(s, xs), h_vec)
    assert circle.eds_margin(np.zeros((4, 5)), x).shape == (4, 5)
    with pytest.raises(VFError, match="last axis of size 3"):
        circle.eds_margin(s, [0.0, 0.0])


# ------------------------------------------------------------- closest point


def _random_points_around_circle(rng, n, rmin=0.03, rmax=0.3):
    """Points at angle a from the start (-π/2, ccw), away from the seam and the centre."""
    a = rng.uniform(0.1, 2 * np.pi - 0.1, n)
    rad = rng.uniform(rmin, rmax, n)
    z = rng.uniform(-0.05, 0.05, n)
    return a, np.c_[rad * np.sin(a), -rad * np.cos(a), z]


def test_closest_on_circle_is_stationary(circle):
    rng = np.random.default_rng(7)
    _, xs = _random_points_around_circle(rng, 40)
    for x in xs:
        res = circle.closest(x)
        mu, d1, _ = circle.evaluate(res.s)
        assert 0.0 < res.s < circle.length
        assert abs(d1 @ (x - mu)) <= 1e-10
        assert circle.eds_margin(res.s, x) > 0.0  # a minimum, not a maximum
        assert not res.ambiguous


def test_closest_on_circle_is_globally_optimal(circle):
    rng = np.random.default_rng(8)
    _, xs = _random_points_around_circle(rng, 40)
    grid = circle.position(np.linspace(0.0, circle.length, 20001))
    for x in xs:
        res = circle.closest(x)
        assert res.distance <= np.linalg.norm(grid - x, axis=1).min() + 1e-12


def test_closest_on_circle_matches_the_analytic_angle(fine_circle):
    """s* = r (angle + π/2); on a circle fitted to 1e-6 m the oracle is within 1e-5 m of it."""
    rng = np.random.default_rng(9)
    angles, xs = _random_points_around_circle(rng, 60)
    for a, x in zip(angles, xs):
        assert fine_circle.closest(x).s == pytest.approx(0.1 * a, abs=1e-5)  # measured 1e-6


def test_closest_returns_consistent_point_and_distance(monitor):
    rng = np.random.default_rng(10)
    for x in rng.normal([0.55, 0.0, 0.4], [0.05, 0.2, 0.15], size=(20, 3)):
        res = monitor.closest(x)
        np.testing.assert_array_equal(res.point, monitor.position(res.s))
        assert res.distance == pytest.approx(np.linalg.norm(x - res.point), rel=1e-15)
        assert res.candidates[0] == res.s
        assert 0.0 <= res.s <= monitor.length


def test_nearest_s_is_closest_for_every_row(monitor, circle):
    """The batch nearest point of a log equals closest(x).s bit for bit, far, near and at an EDS."""
    rng = np.random.default_rng(11)
    for curve in (monitor, circle):
        on = curve.position(rng.uniform(0.0, curve.length, 300))
        xs = np.vstack([on + rng.normal(0.0, 0.03, on.shape), curve.osculating_center(np.linspace(0, curve.length, 20)),
                        rng.normal(0.0, 0.5, (20, 3))])  # fmt: skip
        np.testing.assert_array_equal(curve.nearest_s(xs), [curve.closest(x).s for x in xs])
        single = xs.astype(np.float32)  # a log stored in float32 is read as float64, as closest reads it
        np.testing.assert_array_equal(curve.nearest_s(single), [curve.closest(x).s for x in single])
    assert curve.nearest_s(np.zeros((0, 3))).shape == (0,)


@pytest.mark.parametrize(("points", "match"), [(np.zeros(3), r"shape \(n, 3\), got shape \(3,\)"),
                                               (np.zeros((4, 2)), r"shape \(n, 3\), got shape \(4, 2\)"),
                                               ([[0.0, np.nan, 0.0]], "finite"), ([["a", "b", "c"]], "numbers")])  # fmt: skip
def test_nearest_s_refuses_what_is_not_points(circle, points, match):
    with pytest.raises(VFError, match=match):
        circle.nearest_s(points)


def test_closest_at_circle_centre_is_ambiguous(circle):
    res = circle.closest([0.0, 0.0, 0.0])
    assert res.ambiguous
    assert len(res.candidates) >= 2
    assert res.distance == pytest.approx(0.1, abs=1e-4)


def test_closest_just_off_the_circle_centre_is_not_ambiguous(circle):
    """1 mm off the centre, the near side wins by 2 mm > tie tolerance."""
    res = circle.closest([0.001, 0.0, 0.0])  # near side: angle 0, s = 0.1·π/2
    assert not res.ambiguous
    assert res.s == pytest.approx(0.1 * np.pi / 2, abs=1e-4)
    assert res.distance == pytest.approx(0.099, abs=1e-4)


def test_closest_at_figure_eight_crossing_is_ambiguous(figure_eight):
    res = figure_eight.closest([0.0, 0.0, 0.0])
    assert res.ambiguous
    assert len(res.candidates) >= 2
    pts = figure_eight.position(np.array(res.candidates))
    np.testing.assert_allclose(pts, 0.0, atol=1e-6)
    # two different branches of the curve, not two nearby s
    spread = max(res.candidates) - min(res.candidates)
    assert spread > 0.25 * figure_eight.length


def test_closest_at_ellipse_centre_finds_both_minor_axis_ends(ellipse):
    """Both ends of the minor axis are 0.1 m away. The seam (s = 0 and s = L, 3.8 mm apart
    since SS drops the remainder) sits at the lower end, so it may appear twice."""
    res = ellipse.closest([0.0, 0.0, 0.0])
    assert res.ambiguous
    assert res.distance == pytest.approx(0.1, abs=1e-5)
    pts = ellipse.position(np.array(res.candidates))
    near_top = np.linalg.norm(pts - [0.0, 0.1, 0.0], axis=1) < 5e-3
    near_bottom = np.linalg.norm(pts - [0.0, -0.1, 0.0], axis=1) < 5e-3
    assert (near_top | near_bottom).all()
    assert near_top.any() and near_bottom.any()


LINE_PERP = np.cross(LINE_DIR, [0.0, 0.0, 1.0]) / np.linalg.norm(np.cross(LINE_DIR, [0.0, 0.0, 1.0]))


@pytest.mark.parametrize("along, side", [(-0.1, 0.05), (-0.01, 0.2), (-0.3, 0.0), (0.45, 0.05), (0.41, 0.3)])
def test_closest_off_the_end_of_a_line_is_the_end(line, along, side):
    """x beyond an end (along < 0 or > L = 0.4 m) projects to that end."""
    x = LINE_START + along * LINE_DIR + side * LINE_PERP
    res = line.closest(x)
    expected = 0.0 if along < 0 else line.length
    assert res.s == pytest.approx(expected, abs=1e-12)
    assert not res.ambiguous
    assert res.candidates == (res.s,)
    assert res.distance == pytest.approx(np.hypot(min(abs(along), abs(along - 0.4)), side), rel=1e-9)


def test_closest_beside_a_line_is_the_projection(line):
    rng = np.random.default_rng(11)
    for _ in range(20):
        s_true = rng.uniform(0.0, line.length)
        offset = np.cross(LINE_DIR, rng.normal(size=3)) * 0.1
        x = LINE_START + s_true * LINE_DIR + offset
        res = line.closest(x)
        assert res.s == pytest.approx(s_true, abs=1e-12)
        assert res.distance == pytest.approx(np.linalg.norm(offset), rel=1e-9)


def test_closest_bad_input_raises(circle):
    with pytest.raises(VFError, match=r"shape \(3,\)"):
        circle.closest([0.0, 0.0])
    with pytest.raises(VFError, match="finite"):
        circle.closest([0.0, np.nan, 0.0])
    with pytest.raises(VFError, match="tie_tolerance"):
        circle.closest([0.0, 0.0, 0.0], tie_tolerance=0.0)


def test_closest_does_not_modify_its_input(circle):
    x = np.array([0.05, 0.02, 0.01])
    x_copy = x.copy()
    circle.closest(x)
    np.testing.assert_array_equal(x, x_copy)


# ---------------------------------------------------------------- bad input

CUBIC_S, CUBIC_PTS = _cubic_samples()
LINE_PTS = np.c_[np.arange(41) * CUBIC_SPACING, np.zeros(41), np.zeros(41)]  # arc-length samples


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: fit_bernstein(CUBIC_S, CUBIC_PTS, 2), "3 <= n_basis"),
        (lambda: fit_bernstein(CUBIC_S, CUBIC_PTS, 31), "3 <= n_basis"),
        (lambda: fit_bspline(CUBIC_S, CUBIC_PTS, 3), "n_basis >= 4"),
        (lambda: fit_bspline(CUBIC_S, CUBIC_PTS, 5, degree=5), "n_basis >= 6"),
        (lambda: fit_bspline(CUBIC_S, CUBIC_PTS, 10, degree=2), "degree must be 3, 4 or 5"),
        (lambda: fit_bspline(CUBIC_S, CUBIC_PTS, 10, degree=6), "degree must be 3, 4 or 5"),
        (lambda: fit_bernstein(CUBIC_S[:5], CUBIC_PTS[:5], 6), "n_basis=6 needs at least as many samples"),
        (lambda: fit_bspline(CUBIC_S[:5], CUBIC_PTS[:5], 6), "n_basis=6 needs at least as many samples"),
    ],
    ids=["bern-2", "bern-31", "bspl-3", "bspl-deg5-5", "bspl-deg2", "bspl-deg6", "bern-too-many", "bspl-too-many"],
)
def test_fit_functions_refuse_bad_sizes(call, match):
    with pytest.raises(VFError, match=match):
        call()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(basis="unknown"), "basis must be one of 'auto', 'bernstein', 'bspline'"),
        (dict(basis="bernstein", n_basis=2), "3 <= n_basis"),
        (dict(n_basis=2), "3 <= n_basis"),
        (dict(basis="bspline", n_basis=4, degree=5), "n_basis >= 6"),
        (dict(basis="bspline", degree=2), "degree must be 3, 4 or 5"),
        (dict(basis="bspline", n_basis=500), "n_basis=500 needs at least as many samples"),
        (dict(basis="bernstein", n_basis=25, spacing=0.3), "needs at least as many samples"),
        (dict(n_basis=2.5), "n_basis must be an integer"),
        (dict(tolerance=0.0), "tolerance must be > 0"),
    ],
    ids=["unknown", "bern-2", "auto-2", "bspl-small", "bspl-deg2", "bspl-too-many", "bern-too-many", "float-n",
         "tolerance"],
)
def test_from_points_refuses_bad_fit_options(kwargs, match):
    kwargs = dict(kwargs)
    spacing = kwargs.pop("spacing", 0.005)
    with pytest.raises(VFError, match=match):
        Curve.from_points(_wiggle_points(), spacing, **kwargs)


def test_from_samples_refuses_bad_times_shape():
    with pytest.raises(VFError, match=r"times must have shape \(41,\)"):
        Curve.from_samples(LINE_PTS, CUBIC_SPACING, times=np.arange(40.0))


def test_from_samples_refuses_nan_times():
    times = np.arange(41.0)
    times[7] = np.nan
    with pytest.raises(VFError, match="NaN"):
        Curve.from_samples(LINE_PTS, CUBIC_SPACING, times=times)


def test_from_samples_refuses_decreasing_times():
    with pytest.raises(VFError, match="non-decreasing"):
        Curve.from_samples(LINE_PTS, CUBIC_SPACING, times=-np.arange(41.0))


def test_from_samples_refuses_samples_farther_apart_than_the_spacing():
    """Chords of an arc-length sampling never exceed Δ; a wider gap is not one."""
    with pytest.raises(VFError, match="at most spacing"):
        Curve.from_samples(CUBIC_PTS, CUBIC_SPACING)


def test_from_samples_refuses_identical_samples():
    with pytest.raises(VFError, match="distinct"):
        Curve.from_samples(np.ones((10, 3)), 0.02)


def test_fit_inputs_are_not_modified():
    pts = _wiggle_points()
    times = np.linspace(0.0, 2.0, pts.shape[0])
    pts_copy, times_copy = pts.copy(), times.copy()
    curve = Curve.from_points(pts, 0.005, times=times)
    np.testing.assert_array_equal(pts, pts_copy)
    np.testing.assert_array_equal(times, times_copy)
    s, samples = _cubic_samples()
    s_copy, samples_copy = s.copy(), samples.copy()
    line_copy = LINE_PTS.copy()
    Curve.from_samples(LINE_PTS, CUBIC_SPACING, n_basis=5)
    np.testing.assert_array_equal(LINE_PTS, line_copy)
    fit_bernstein(s, samples, 5)
    fit_bspline(s, samples, 8)
    np.testing.assert_array_equal(s, s_copy)
    np.testing.assert_array_equal(samples, samples_copy)
    # the curve keeps no reference to caller memory
    before = curve.position(np.linspace(0.0, curve.length, 50))
    pts[:] = 0.0
    times[:] = 0.0
    np.testing.assert_array_equal(curve.position(np.linspace(0.0, curve.length, 50)), before)


def test_curve_arrays_are_read_only(circle):
    for arr in (circle.samples, circle.sample_s, circle.segments.c0, circle.segments.breaks):
        with pytest.raises(ValueError):
            arr[0] = 1.0


# ---------------------------------------------------------------------- CSV


def _assert_same_evaluations(a, b, extra=0.05):
    assert a.length == b.length
    s = np.linspace(-extra, a.length + extra, 777)
    for u, v in zip(a.evaluate(s), b.evaluate(s)):
        np.testing.assert_array_equal(u, v)


@pytest.mark.parametrize("basis, degree", [("bernstein", 5), ("bspline", 5), ("bspline", 3)])
@pytest.mark.parametrize("with_times", [False, True])
def test_csv_round_trip_of_a_curve_fitted_to_samples_is_bit_identical(tmp_path, basis, degree, with_times):
    pts = _wiggle_points()
    times = np.linspace(0.0, 3.0, pts.shape[0]) ** 1.3 if with_times else None
    ss = spatial_sampling(pts, 0.005, times)
    curve = Curve.from_samples(ss.points, 0.005, times=ss.times, basis=basis, degree=degree)
    path = tmp_path / "curve.csv"
    curve.to_csv(path)
    back = Curve.from_csv(path)
    _assert_same_evaluations(curve, back)
    assert (back.basis, back.n_basis, back.degree, back.spacing) == (curve.basis, curve.n_basis, curve.degree,
                                                                     curve.spacing)
    np.testing.assert_array_equal(back.samples, curve.samples)
    if with_times:
        np.testing.assert_array_equal(back.sample_times, curve.sample_times)
    else:
        assert back.sample_times is None


def test_csv_of_a_curve_fitted_to_a_recording_warns_and_comes_back_close(tmp_path):
    curve = Curve.from_points(_wiggle_points(), 0.005)
    path = tmp_path / "curve.csv"
    curve.to_csv(path)
    with pytest.warns(UserWarning, match="refitted from the samples only"):
        back = Curve.from_csv(path)
    s = np.linspace(0.0, min(curve.length, back.length), 301)
    np.testing.assert_allclose(back.position(s), curve.position(s), atol=5e-5)


def test_csv_write_is_atomic_and_leaves_no_temporary_files(tmp_path, circle):
    path = tmp_path / "c.csv"
    circle.to_csv(path)
    circle.to_csv(path)  # overwrite
    assert sorted(os.listdir(tmp_path)) == ["c.csv"]


def test_failed_csv_write_leaves_no_temporary_file(tmp_path, circle):
    (tmp_path / "target").mkdir()  # cannot replace a directory by a file
    with pytest.raises(OSError):
        circle.to_csv(tmp_path / "target")
    assert sorted(os.listdir(tmp_path)) == ["target"]


def test_saved_curve_refuses_extra_arguments(tmp_path, circle):
    path = tmp_path / "c.csv"
    circle.to_csv(path)
    with pytest.raises(VFError, match="carries its own spacing"):
        Curve.from_csv(path, spacing=0.01)


def _write_raw(path, header, data):
    np.savetxt(path, data, delimiter=",", header=header, comments="")


@pytest.mark.parametrize("with_times", [False, True])
def test_raw_demonstration_csv_equals_from_points(tmp_path, with_times):
    pts = _wiggle_points()
    times = np.linspace(0.0, 3.0, pts.shape[0]) ** 1.3
    path = tmp_path / "demo.csv"
    if with_times:
        _write_raw(path, "x,y,z,t", np.c_[pts, times])
    else:
        _write_raw(path, "x,y,z", pts)
    loaded = Curve.from_csv(path, spacing=0.005)
    direct = Curve.from_points(pts, 0.005, times=times if with_times else None)
    _assert_same_evaluations(loaded, direct)
    if with_times:
        np.testing.assert_array_equal(loaded.sample_times, direct.sample_times)
    else:
        assert loaded.sample_times is None


def test_raw_2d_csv_is_lifted_to_z0(tmp_path):
    pts = _wiggle_points()[:, :2]
    path = tmp_path / "demo2d.csv"
    _write_raw(path, "x,y", pts)
    loaded = Curve.from_csv(path, spacing=0.005)
    _assert_same_evaluations(loaded, Curve.from_points(pts, 0.005))
    np.testing.assert_array_equal(loaded.samples[:, 2], 0.0)


def test_raw_csv_passes_fit_options(tmp_path):
    path = tmp_path / "demo.csv"
    _write_raw(path, "x,y,z", _wiggle_points())
    loaded = Curve.from_csv(path, spacing=0.005, basis="bspline", degree=4)
    assert (loaded.basis, loaded.degree) == ("bspline", 4)


def test_raw_csv_requires_spacing(tmp_path):
    path = tmp_path / "demo.csv"
    _write_raw(path, "x,y,z", _wiggle_points())
    with pytest.raises(VFError, match="spacing"):
        Curve.from_csv(path)


def test_missing_csv_raises(tmp_path):
    with pytest.raises(VFError, match="no curve file"):
        Curve.from_csv(tmp_path / "missing.csv", spacing=0.01)


@pytest.mark.parametrize(
    "content, match",
    [
        ("x,y,z\n0,0,0\n1,a,0\n", "non-numeric"),
        ("a,b,c\n0,0,0\n1,1,0\n", "columns must be x, y"),
        ("x,y,z,w\n0,0,0,0\n1,1,0,0\n", "columns must be x, y"),
        ("y,z\n0,0\n1,1\n", "columns must be x, y"),
        ("x,y,z\n0,0\n1,1\n", "every row must have 3 values"),
        ("x,y,z\n", "no data rows"),
        ("", "no data rows"),
    ],
    ids=["non-numeric", "unknown-columns", "extra-column", "missing-x", "short-rows", "header-only", "empty"],
)
def test_bad_csv_raises(tmp_path, content, match):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(VFError, match=match):
        Curve.from_csv(path, spacing=0.1)


def test_ragged_csv_names_the_row_length_problem(tmp_path):
    path = tmp_path / "ragged.csv"
    path.write_text("x,y,z\n0,0,0\n1,1\n")
    with pytest.raises(VFError, match="every row must have 3 values"):
        Curve.from_csv(path, spacing=0.1)


# ------------------------------------------------------------ pickle / copy


@pytest.mark.parametrize("name", ["bernstein", "bspline5"])
@pytest.mark.parametrize("clone", [lambda c: pickle.loads(pickle.dumps(c)), copy.deepcopy], ids=["pickle", "deepcopy"])
def test_pickle_and_deepcopy_give_identical_evaluations(wiggle_curves, name, clone):
    curve = wiggle_curves[name]
    curve.closest([0.0, 0.0, 0.0])  # populate the cached grid first
    twin = clone(curve)
    assert twin is not curve
    _assert_same_evaluations(curve, twin)
    x = np.array([0.05, 0.03, 0.01])
    a, b = curve.closest(x), twin.closest(x)
    assert (a.s, a.distance, a.ambiguous, a.candidates) == (b.s, b.distance, b.ambiguous, b.candidates)
    s = np.linspace(0.0, curve.length, 101)
    np.testing.assert_array_equal(curve.curvature(s), twin.curvature(s))
    np.testing.assert_array_equal(curve.torsion(s), twin.torsion(s))


def test_from_samples_refuses_a_spacing_the_samples_were_not_taken_with():
    """Found by the fuzz test: 2 samples 0.4 m apart at spacing 1e12 m once tried to allocate 114 PiB."""
    pts = spatial_sampling(np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0628]]), 0.005).points
    with pytest.raises(VFError, match="apart .*not spacing"):
        Curve.from_samples(pts, 1e12)
    with pytest.raises(VFError, match="not spacing"):
        Curve.from_samples(pts, 0.02)  # samples 5 mm apart taken for 2 cm ones
    assert Curve.from_samples(pts, 0.005).length == pytest.approx(0.005 * (len(pts) - 1), rel=0.02)
