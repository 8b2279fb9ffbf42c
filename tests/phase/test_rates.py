"""Eq. 10 (analytic nearest-point rate) and eq. 20 (virtual mechanism)."""

import numpy as np
import pytest

from vf_envs.phase import make_updater, replay
from vf_envs.phase.analytic import AnalyticRateUpdater

from .conftest import circle_s


def _inner_path(n, dt):
    """A smooth motion inside the r = 0.1 circle that stays clear of its centre."""
    t = np.arange(n) * dt
    xs = np.c_[0.06 * np.cos(0.8 * t) + 0.01 * np.sin(3 * t), 0.06 * np.sin(0.8 * t), np.zeros(n)]
    xd = np.c_[-0.048 * np.sin(0.8 * t) + 0.03 * np.cos(3 * t), 0.048 * np.cos(0.8 * t), np.zeros(n)]
    return t, xs, xd


def test_eq10_matches_finite_differences_of_the_oracle(circle):
    dt = 1e-3
    t, xs, xd = _inner_path(1500, dt)
    s_star = np.array([circle.closest(x).s for x in xs])
    fd = np.gradient(s_star, dt)
    mu, d1, d2 = circle.evaluate(s_star)
    h = circle.eds_margin(s_star, xs)
    eq10 = np.sum(d1 * xd, axis=1) / h
    inner = slice(5, -5)
    assert np.abs(fd[inner] - eq10[inner]).max() < 2e-3 * np.abs(eq10).max()


def test_analytic_updater_tracks_the_oracle_and_gives_r_v_over_rho(circle):
    upd = make_updater("analytic")
    t, xs, xd = _inner_path(3000, upd.dt)
    r = replay(upd, circle, xs, xd, s0=circle.closest(xs[0]).s)
    s_star = np.array([circle.closest(x).s for x in xs[::50]])
    assert np.abs(r.s[::50] - s_star).max() < 2e-4
    # Circle: ṡ* = r v_t / ρ with v_t the tangential speed about the centre.
    rho = np.linalg.norm(xs[:, :2], axis=1)
    v_t = (xs[:, 0] * xd[:, 1] - xs[:, 1] * xd[:, 0]) / rho
    expected = 0.1 * v_t / rho
    assert np.abs(r.sdot[500:] - expected[500:]).max() < 5e-3 * np.abs(expected).max()


def test_analytic_rate_is_capped_at_the_centre(circle):
    upd = make_updater("analytic", max_rate=0.7)
    assert isinstance(upd, AnalyticRateUpdater)
    upd.reset(circle, circle_s(0.0))
    st = upd.update(np.array([1e-9, 0.0, 0.0]), np.array([0.0, 0.3, 0.0]))
    assert abs(st.sdot) == pytest.approx(0.7)
    assert not upd.diagnostics.converged


def test_vm_rate_is_eq20(circle):
    k, b = np.array([200.0, 150.0, 100.0]), np.array([15.0, 20.0, 10.0])
    upd = make_updater("vm", stiffness=tuple(k), damping=tuple(b), dt=0.002)
    s0 = circle_s(1.0)
    upd.reset(circle, s0)
    x, xd = np.array([0.05, 0.07, 0.01]), np.array([-0.03, 0.02, 0.01])
    st = upd.update(x, xd)
    mu, d1 = circle.position(s0), circle.d1(s0)
    expected = d1 @ (k * (x - mu) + b * xd) / (d1 @ (b * d1))
    assert st.sdot == pytest.approx(expected, rel=1e-12)
    assert st.s == pytest.approx(s0 + 0.002 * expected, rel=1e-12)
    assert upd.diagnostics.residual < 1e-9


def test_vm_rate_on_the_curve_is_the_tangential_speed(line):
    upd = make_updater("vm")
    upd.reset(line, 0.2)
    st = upd.update(line.position(0.2), np.array([0.07, 0.03, -0.02]))
    assert st.sdot == pytest.approx(0.07, rel=1e-9)


@pytest.mark.parametrize("bad", [{"damping": 0.0}, {"damping": -1.0}, {"stiffness": -5.0}, {"stiffness": (1, 2)}])
def test_vm_bad_gains(bad):
    from vf_envs.errors import VFError

    with pytest.raises(VFError):
        make_updater("vm", **bad)
