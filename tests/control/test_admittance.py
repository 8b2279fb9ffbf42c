"""Admittance (eq. 17) in both forms against analytic responses."""

import numpy as np
import pytest

from vf_envs.control import Admittance, AdmittanceConfig
from vf_envs.errors import VFError


def second_order_step(t, force, m=1.5, b=15.0, k=200.0):
    """Analytic response of m x'' + b x' + k x = F (step at t = 0, rest)."""
    wn = np.sqrt(k / m)
    zeta = b / (2 * np.sqrt(k * m))
    wd = wn * np.sqrt(1 - zeta**2)
    return force / k * (1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t)))


def test_paper_parameters():
    cfg = AdmittanceConfig()
    assert np.allclose(cfg.natural_frequency, 11.547, atol=1e-3)
    assert np.allclose(cfg.damping_ratio, 0.433, atol=1e-3)


def second_order_step_rates(t, force, m=1.5, b=15.0, k=200.0):
    """First and second derivatives of :func:`second_order_step`, in closed form."""
    wn = np.sqrt(k / m)
    sigma = b / (2 * m)
    wd = np.sqrt(wn**2 - sigma**2)
    decay = np.exp(-sigma * t)
    vel = force / k * wn**2 / wd * decay * np.sin(wd * t)
    acc = force / k * wn**2 / wd * decay * (wd * np.cos(wd * t) - sigma * np.sin(wd * t))
    return vel, acc


@pytest.mark.parametrize("form", ["static", "relative"])
@pytest.mark.parametrize("dt", [0.001, 0.01, 0.05])
def test_discrete_admittance_is_exact_for_a_step(dt, form):
    """Position, velocity and acceleration of a force step, reference still: both forms are eq. 17."""
    adm = Admittance(dt=dt, admittance_form=form)
    adm.reset(np.zeros(3))
    force = np.array([10.0, -4.0, 0.0])
    n = int(round(2.0 / dt))
    out = np.array([np.array(adm.step(force, np.zeros(3), np.zeros(3), np.zeros(3))) for _ in range(n)])
    t = dt * np.arange(1, n + 1)
    for axis in (0, 1):
        vel, acc = second_order_step_rates(t, force[axis])
        assert np.abs(out[:, 0, axis] - second_order_step(t, force[axis])).max() < 1e-12
        assert np.abs(out[:, 1, axis] - vel).max() < 1e-11
        assert np.abs(out[:, 2, axis] - acc).max() < 1e-9
    assert out[-1, 0, 0] == pytest.approx(0.05, abs=1e-3)


@pytest.mark.parametrize("dt", [0.001, 0.01])
def test_relative_form_is_eq_17_on_the_deviation_from_an_accelerating_reference(dt):
    """μ = ½ a t² with μ̇, μ̈ given: μ̂ - μ, μ̂̇ - μ̇ and μ̂̈ - μ̈ are the step response of eq. 17 exactly."""
    adm = Admittance(dt=dt, admittance_form="relative")
    a = np.array([0.3, -0.2, 0.1])
    force = np.array([6.0, 2.0, -3.0])
    adm.reset(np.zeros(3), reference=np.zeros(3), reference_velocity=np.zeros(3))
    n = int(round(1.5 / dt))
    t = dt * np.arange(1, n + 1)
    out = np.array([np.array(adm.step(force, 0.5 * a * tk**2, a * tk, a)) for tk in t])
    for axis in range(3):
        vel, acc = second_order_step_rates(t, force[axis])
        assert np.abs(out[:, 0, axis] - 0.5 * a[axis] * t**2 - second_order_step(t, force[axis])).max() < 1e-12
        assert np.abs(out[:, 1, axis] - a[axis] * t - vel).max() < 1e-11
        assert np.abs(out[:, 2, axis] - a[axis] - acc).max() < 1e-9


def test_static_form_ignores_the_reference_rates():
    """Eq. 17 as printed: μ̇ and μ̈ do not enter; the same steps with and without them."""
    a, b = Admittance(dt=0.001, admittance_form="static"), Admittance(dt=0.001, admittance_form="static")
    for adm in (a, b):
        adm.reset(np.zeros(3))
    for k in range(1, 200):
        mu = np.array([1e-4 * k, 0.0, 0.0])
        pa = np.array(a.step(np.ones(3), mu))
        pb = np.array(b.step(np.ones(3), mu, np.array([0.1, 0, 0]), np.array([5.0, 0, 0])))
        assert np.array_equal(pa, pb)


def test_moving_is_the_former_name_of_the_relative_form():
    with pytest.warns(DeprecationWarning, match="now called 'relative'"):
        assert AdmittanceConfig(admittance_form="moving").admittance_form == "relative"
    assert AdmittanceConfig().admittance_form == "static"  # eq. 17 as printed, the default since the envs' v1


def test_reference_is_the_former_name_of_admittance_form():
    with pytest.warns(DeprecationWarning, match="reference= is now called admittance_form="):
        config = AdmittanceConfig(reference="relative")
    assert config.admittance_form == "relative" and config == AdmittanceConfig(admittance_form="relative")
    with pytest.warns(DeprecationWarning, match="now called admittance_form"):
        assert config.reference == "relative"
    with pytest.warns(DeprecationWarning, match=r"overrides admittance_form='relative'"):
        assert AdmittanceConfig(admittance_form="relative", reference="static").admittance_form == "static"
    # dataclasses.replace goes through the new name: no warning
    import dataclasses
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert dataclasses.replace(config, mass=2.0).admittance_form == "relative"


def test_relative_form_follows_a_moving_reference_without_force():
    adm = Admittance(dt=0.001, admittance_form="relative")
    v = np.array([0.1, 0.0, 0.0])
    adm.reset(np.zeros(3), v, reference=np.zeros(3), reference_velocity=v)
    for k in range(1, 1001):
        mu = np.array([0.1 * k * 0.001, 0.0, 0.0])
        pos, vel, acc = adm.step(np.zeros(3), mu, np.array([0.1, 0, 0]), np.zeros(3))
    assert np.allclose(pos, mu, atol=1e-12) and np.allclose(vel, [0.1, 0, 0], atol=1e-12)
    # The static form lags a moving reference by b v / k (up to the half step of
    # the reference held over each step).
    adm = Admittance(dt=0.001, admittance_form="static")
    adm.reset(np.zeros(3))
    for k in range(1, 3001):
        pos, _, _ = adm.step(np.zeros(3), np.array([0.1 * k * 0.001, 0, 0]))
    assert 0.1 * 3.0 - pos[0] == pytest.approx(15.0 * 0.1 / 200.0, abs=0.1 * 0.001)


def test_relative_form_keeps_a_deviation_present_at_reset():
    """Off the reference at reset, with a still reference, both forms are the same dynamics."""
    static, moving = Admittance(dt=0.001, admittance_form="static"), Admittance(dt=0.001, admittance_form="relative")
    for adm in (static, moving):
        adm.reset(np.array([0.01, 0.0, 0.0]), reference=np.zeros(3))
    for _ in range(50):
        a = static.step(np.zeros(3), np.zeros(3))[0].copy()
        b = moving.step(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))[0].copy()
        assert np.allclose(a, b, atol=1e-15)
    assert 0.0 < a[0] < 0.01


@pytest.mark.parametrize("bad", [{"mass": 0.0}, {"mass": -1.0}, {"damping": -1.0}, {"stiffness": (1, 2)},
                                 {"admittance_form": "sliding"}])  # fmt: skip
def test_admittance_bad_config(bad):
    with pytest.raises(VFError):
        AdmittanceConfig(**bad)
