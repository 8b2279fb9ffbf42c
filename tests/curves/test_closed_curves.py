"""Closed curves: a periodic fit with a seam as smooth as the rest, s taken mod L, nearest points across the seam.

Analytic answers: the library's circle has L = 2πr, κ = 1/r everywhere and μ(s + L) = μ(s); a noisy recording of a
circle that overshoots its start fits to the circle within its noise; the derivatives up to μ''' agree across the
seam to the fit's rounding (a clamped or merely C⁰-joined seam would show a kink of order 1 in μ' or κ).
"""

from __future__ import annotations

import numpy as np
import pytest

from vf_envs.curves import Curve, library
from vf_envs.curves.bases import fit_periodic, periodic_tiling
from vf_envs.curves.fitting import _evaluate
from vf_envs.errors import VFError

R = 0.1
CENTRE = np.array([0.5, 0.0, 0.3])


def _noisy_circle(laps=1.05, noise=2e-4, n=8000, seed=0):
    t = np.linspace(0.0, 2 * np.pi * laps, n)
    rng = np.random.default_rng(seed)
    return CENTRE + np.c_[R * np.cos(t), R * np.sin(t), 0 * t] + rng.normal(0.0, noise, (n, 3)) * [1, 1, 0]


@pytest.fixture(scope="module")
def circle():
    return library.circle()


def test_the_library_circle_is_closed_and_exact(circle):
    assert circle.closed and circle.length == pytest.approx(2 * np.pi * R, rel=1e-5)
    s = np.linspace(0.0, circle.length, 4001)
    np.testing.assert_allclose(np.linalg.norm(circle.position(s) - CENTRE, axis=1), R, atol=1e-5)
    np.testing.assert_allclose(circle.curvature(s), 1.0 / R, rtol=2e-3)
    np.testing.assert_allclose(np.linalg.norm(circle.d1(s), axis=1), 1.0, atol=1e-4)


def test_s_is_taken_mod_L(circle):
    s = np.array([-0.3, -1e-9, 0.0, 0.2, circle.length, circle.length + 0.2, 5 * circle.length + 0.05])
    for got, ref in zip(circle.evaluate(s), circle.evaluate(np.mod(s, circle.length))):
        np.testing.assert_array_equal(got, ref)
    np.testing.assert_allclose(circle.position(s[1]), circle.position(0.0), atol=1e-8)


@pytest.mark.parametrize("order", [0, 1, 2, 3])
def test_the_seam_is_as_smooth_as_the_rest(circle, order):
    """Derivatives 0-3 from just below L and from 0 agree; so they do between the segments inside."""
    seg = circle.segments
    below = seg.reference(order)(np.array([seg.length]))
    above = seg.reference(order)(np.array([0.0]))
    scale = max(1.0, R ** -order)
    assert np.abs(below - above).max() <= 1e-9 * scale, (order, below, above)


def test_the_kernel_table_spans_three_periods(circle):
    seg = circle.kernel_segments
    assert seg.breaks[0] == pytest.approx(-circle.length) and seg.breaks[-1] == pytest.approx(2 * circle.length)
    s = np.linspace(0.0, circle.length, 301)
    for shift in (-circle.length, circle.length):  # the same values, to rounding (s = 2L is the table's last end)
        np.testing.assert_allclose(_evaluate(seg, s + shift), _evaluate(seg, s), rtol=0, atol=1e-9)


def test_the_nearest_point_is_found_across_the_seam(circle):
    start = circle.position(0.0)
    outward = (start - CENTRE) / np.linalg.norm(start - CENTRE)
    tangent = circle.d1(0.0)
    for ds in (-2e-3, -1e-6, 0.0, 1e-6, 2e-3):
        x = start + 0.02 * outward + ds * tangent
        got = circle.closest(x)
        expect = np.mod(ds * R / (R + 0.02), circle.length)  # the foot is at x's angle about the centre
        assert min(abs(got.s - expect), circle.length - abs(got.s - expect)) < 1e-5, (ds, got.s)
        assert 0.0 <= got.s < circle.length and not got.ambiguous
        assert got.distance == pytest.approx(np.hypot(R + 0.02, ds) - R, abs=1e-5)
    xs = start + 0.02 * outward + np.outer([-2e-3, 2e-3], tangent)
    feet = circle.nearest_s(xs)
    assert feet[0] > circle.length - 3e-3 and feet[1] < 3e-3


def test_the_centre_is_equidistant_from_every_point(circle):
    s = np.linspace(0.0, circle.length, 721)
    np.testing.assert_allclose(np.linalg.norm(circle.position(s) - CENTRE, axis=1), R, atol=1e-5)
    assert circle.closest(CENTRE).ambiguous


def test_a_noisy_recording_past_its_start_fits_the_circle():
    curve = Curve.from_points(_noisy_circle(), 0.005, closed=True)
    assert curve.closed
    assert curve.length == pytest.approx(2 * np.pi * R, rel=2e-3)
    s = np.linspace(0.0, curve.length, 4001)
    assert np.abs(np.linalg.norm(curve.position(s) - CENTRE, axis=1) - R).max() < 5e-4
    assert np.abs(np.linalg.norm(curve.d1(s), axis=1) - 1.0).max() <= 5e-3
    seg = curve.segments
    for order in (0, 1, 2):
        jump = np.abs(seg.reference(order)(np.array([seg.length])) - seg.reference(order)(np.array([0.0]))).max()
        assert jump <= 1e-8 * max(1.0, R ** -order)


def test_a_closed_curve_survives_save_and_load(tmp_path, circle):
    circle.save(tmp_path / "c.npz")
    back = Curve.load(tmp_path / "c.npz")
    assert back.closed and back.length == circle.length
    np.testing.assert_array_equal(back.position(-0.1), circle.position(-0.1))


def test_a_recording_that_does_not_close_is_refused():
    t = np.linspace(0.0, 1.5 * np.pi, 3000)
    with pytest.raises(VFError, match="does not come back to its start"):
        Curve.from_points(CENTRE + np.c_[R * np.cos(t), R * np.sin(t), 0 * t], 0.005, closed=True)
    with pytest.raises(VFError, match="periodic B-splines"):
        Curve.from_points(_noisy_circle(), 0.005, closed=True, basis="bernstein")
    with pytest.raises(VFError, match="closed must be True or False"):
        Curve.from_points(_noisy_circle(), 0.005, closed="yes")


def test_the_figure_eight_closes_at_its_start_not_at_its_crossing():
    """Its start is the crossing, passed crosswise halfway round: the lap must not end there."""
    curve = library.figure_eight()
    assert curve.closed and curve.length > 1.2


def test_fit_periodic_reproduces_a_periodic_spline():
    """A periodic quintic spline sampled densely is fitted back exactly (the basis wraps round the period)."""
    period = 1.0
    s = np.linspace(0.0, period, 500, endpoint=False)
    pts = np.c_[np.cos(2 * np.pi * s), np.sin(4 * np.pi * s), 0.1 * np.cos(6 * np.pi * s)]
    seg = fit_periodic(s, pts, 40, 5, period)
    tiled = periodic_tiling(seg)
    q = np.linspace(-0.2, 1.2, 777)
    truth = np.c_[np.cos(2 * np.pi * q), np.sin(4 * np.pi * q), 0.1 * np.cos(6 * np.pi * q)]
    assert np.abs(_evaluate(tiled, q)[:, 0] - truth).max() < 1e-5
