"""Gauss-Newton (eq. 7): exact on a line, contraction κd on a circle."""

import numpy as np
import pytest

from vf_envs.phase import make_updater

from .conftest import circle_s


def test_exact_in_one_step_on_a_line(line):
    rng = np.random.default_rng(0)
    for _ in range(20):
        x = np.array([rng.uniform(0.05, 0.45), rng.normal(0, 0.05), rng.normal(0, 0.05)])
        upd = make_updater("gn")
        upd.reset(line, rng.uniform(0.0, line.length))
        st = upd.update(x, np.zeros(3))
        assert st.s == pytest.approx(x[0], abs=1e-12)


@pytest.mark.parametrize("rho", [0.02, 0.05, 0.08, 0.12, 0.15, 0.19])
def test_contracts_by_kappa_d_on_a_circle(circle, rho):
    """Error ratio of one step = κ d, d = r - ρ the offset towards the centre."""
    r, angle = 0.1, 0.9
    x = rho * np.array([np.cos(angle), np.sin(angle), 0.0])
    s_star = circle.closest(x).s
    # The fitted circle is off by microns; near the centre that moves s* by ~1e-5 m.
    assert s_star == pytest.approx(circle_s(angle), abs=1e-4)
    delta = 2e-4
    upd = make_updater("gn")
    upd.reset(circle, s_star + delta)
    st = upd.update(x, np.zeros(3))
    ratio = (st.s - s_star) / delta
    kappa_d = (r - rho) / r
    assert ratio == pytest.approx(kappa_d, abs=0.01)


def test_diverges_beyond_two_radii_on_the_far_side(circle):
    """|κd| > 1 outside 2r: the error grows (GN is kept faithful, no line search)."""
    angle = 0.9
    x = 0.25 * np.array([np.cos(angle), np.sin(angle), 0.0])
    s_star = circle.closest(x).s
    upd = make_updater("gn")
    upd.reset(circle, s_star + 1e-3)
    errs = [abs(upd.update(x, np.zeros(3)).s - s_star) for _ in range(5)]
    assert errs[0] > 1e-3 and all(b > a for a, b in zip(errs, errs[1:]))


def test_one_step_on_a_non_unit_speed_curve_is_normalised_by_the_speed():
    """Δs = μ'ᵀ(x - μ)/|μ'|² (eq. 7): on a curve with |μ'| far from 1 the normalisation matters."""
    from vf_envs.curves import Curve, fit_bernstein

    u = np.linspace(0.0, 0.4, 41)
    pts = np.c_[2.0 * u + 0.5 * u**2, 0.3 * u**3, 0.1 * u]  # |μ'| ≈ 2.0-2.4: not arc length
    curve = Curve(fit_bernstein(u, pts, 4), pts, u, 0.01, "bernstein", 4, 3)
    rng = np.random.default_rng(3)
    for _ in range(10):
        s0 = rng.uniform(0.05, 0.35)
        x = curve.position(s0) + rng.normal(0.0, 0.01, 3)
        mu, d1 = curve.position(s0), curve.d1(s0)
        assert np.linalg.norm(d1) > 1.9
        upd = make_updater("gn")
        upd.reset(curve, s0)
        assert upd.update(x, np.zeros(3)).s == pytest.approx(s0 + d1 @ (x - mu) / (d1 @ d1), abs=1e-12)


def test_rates_are_backward_differences(circle):
    upd = make_updater("gn", dt=0.002)
    s0 = circle_s(0.2)
    upd.reset(circle, s0)
    x = 0.09 * np.array([np.cos(0.3), np.sin(0.3), 0.0])
    a = upd.update(x, np.zeros(3))
    b = upd.update(x, np.zeros(3))
    assert a.sdot == pytest.approx((a.s - s0) / 0.002, rel=1e-12)
    assert b.sdot == pytest.approx((b.s - a.s) / 0.002, rel=1e-12)
    assert b.sddot == pytest.approx((b.sdot - a.sdot) / 0.002, rel=1e-9)


@pytest.mark.parametrize("name", ["gn", "vm"])
def test_propagate_holds_the_acceleration_and_stops_at_the_end(line, name):
    """The base class's model between updates (vf_envs.phase.kernels.propagate): s̈ held, the end rule applied."""
    upd = make_updater(name)
    upd.reset(line, 0.1)
    for x in (0.1005, 0.1015, 0.103):  # an accelerating hand along the line
        upd.update(np.array([x, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
    st = upd.state
    assert st.sdot > 0.1 and abs(st.sddot) > 1.0
    tau = 0.0007
    p = upd.propagate(tau)
    assert p.s == pytest.approx(st.s + st.sdot * tau + 0.5 * st.sddot * tau**2, rel=0, abs=1e-15)
    assert p.sdot == pytest.approx(st.sdot + st.sddot * tau, rel=0, abs=1e-13)
    assert p.sddot == st.sddot
    far = upd.propagate(10.0)  # long past the end of the line
    assert (far.s, far.sdot, far.sddot) == (line.length, min(st.sdot + st.sddot * 10.0, 0.0), min(st.sddot, 0.0))
    assert upd.state == st  # propagation is not stored
