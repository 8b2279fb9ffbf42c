"""The Bernstein evaluation: the three coordinates' shared pass gives the per-coordinate scheme's values bit for bit,
and the scheme is the Bernstein polynomial."""

import numba
import numpy as np
import pytest
from scipy.interpolate import BPoly

from vf_envs.curves import _kernels


@numba.njit
def _per_coordinate(hcoef, u):
    """The scaled Horner scheme one coordinate at a time, its scale rebuilt for each (compiled alike)."""
    deg = hcoef.shape[0] - 1
    v = 1.0 - u
    out = np.empty(3)
    for d in range(3):
        scale = 1.0
        if u <= 0.5:
            t, acc = u / v, hcoef[deg, d]
            for i in range(deg - 1, -1, -1):
                scale *= v
                acc = acc * t + hcoef[i, d]
        else:
            t, acc = v / u, hcoef[0, d]
            for i in range(1, deg + 1):
                scale *= u
                acc = acc * t + hcoef[i, d]
        out[d] = acc * scale
    return out


@pytest.mark.parametrize("degree", [1, 2, 5, 13, 29, 70])
def test_the_shared_pass_equals_the_scheme_per_coordinate_bit_for_bit(degree):
    rng = np.random.default_rng(degree)
    coef = _kernels.horner_form(rng.normal(size=(2, degree + 1, 3)))
    out = np.empty((1, 3))
    for u in np.r_[0.0, 0.5, 1.0, rng.uniform(0.0, 1.0, 40)]:
        _kernels.bernstein_into(coef, 1, u, out, 0)
        np.testing.assert_array_equal(out[0], _per_coordinate(np.ascontiguousarray(coef[1]), u))


def test_the_horner_form_is_each_control_point_times_its_binomial_coefficient():
    coef = np.ones((2, 6, 3))
    np.testing.assert_array_equal(_kernels.horner_form(coef)[1, :, 0], [1, 5, 10, 10, 5, 1])
    assert not _kernels.horner_form(coef).flags.writeable


@pytest.mark.parametrize("degree", [3, 13, 40])
def test_the_evaluation_is_the_bernstein_polynomial(degree):
    """Against scipy's BPoly on one segment [0, 1]."""
    rng = np.random.default_rng(7)
    coef = rng.normal(size=(1, degree + 1, 3))
    poly = BPoly(coef.transpose(1, 0, 2), [0.0, 1.0])
    out = np.empty((1, 3))
    for u in rng.uniform(0.0, 1.0, 30):
        _kernels.bernstein_into(_kernels.horner_form(coef), 0, u, out, 0)
        np.testing.assert_allclose(out[0], poly(u), rtol=1e-9, atol=1e-9 * np.abs(coef).max())


def test_the_search_from_a_neighbouring_segment_finds_the_same_point():
    """eval_point_near (the LQT's window: each stage starts from the previous one's segment) = eval_point, whatever
    the hint -- the right segment, a neighbour, a far one, none -- and outside [0, L] (the tangent extension)."""
    import numba

    from vf_envs.curves import library

    @numba.njit
    def near(breaks, h0, h1, h2, s, j):
        out = np.empty((3, 3))
        j = _kernels.eval_point_near(breaks, h0, h1, h2, s, out, j)
        return out, j

    curve = library.make_curve("monitor_path")
    seg = curve.segments
    rng = np.random.default_rng(3)
    m = seg.breaks.shape[0] - 1
    s_all = np.r_[-0.01, 0.0, seg.breaks[1:4], curve.length, curve.length + 0.02, rng.uniform(0, curve.length, 200)]
    want = np.empty((3, 3))
    for s in s_all:
        _kernels.eval_point(seg.breaks, seg.h0, seg.h1, seg.h2, s, want)
        true_j = min(max(int(np.searchsorted(seg.breaks, s, side="right")) - 1, 0), m - 1)
        for hint in (-1, 0, true_j, true_j - 1, true_j + 1, m - 1, m + 5):
            got, j = near(seg.breaks, seg.h0, seg.h1, seg.h2, s, hint)
            np.testing.assert_array_equal(got, want)
            if 0.0 <= s <= curve.length:
                assert j == true_j
