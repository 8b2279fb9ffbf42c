"""Metrics against analytic signals."""

import numpy as np
import pytest

from vf_envs.errors import VFError
from vf_envs.metrics import dimensionless_squared_jerk, jerk, moving_average


def minimum_jerk(distance, duration, dt):
    t = np.arange(0.0, duration + dt / 2, dt)
    tau = t / duration
    return distance * (10 * tau**3 - 15 * tau**4 + 6 * tau**5)


@pytest.mark.parametrize("distance,duration", [(0.3, 1.0), (1.0, 2.5), (0.05, 0.4)])
def test_integral_dsj_of_minimum_jerk_is_720(distance, duration):
    dt = duration / 20000
    x = minimum_jerk(distance, duration, dt)
    assert dimensionless_squared_jerk(x, dt, distance) == pytest.approx(720.0, rel=2e-3)


def test_sum_form_is_the_integral_without_dt():
    dt = 1e-3
    x = minimum_jerk(0.3, 1.0, dt)
    integral = dimensionless_squared_jerk(x, dt, 0.3)
    assert dimensionless_squared_jerk(x, dt, 0.3, form="sum") == pytest.approx(integral / dt, rel=1e-12)


def test_dsj_of_constant_velocity_is_zero_and_3d_norms_add():
    dt = 1e-3
    t = np.arange(1000) * dt
    assert dimensionless_squared_jerk(0.1 * t, dt, 0.1) == pytest.approx(0.0, abs=1e-9)
    x = minimum_jerk(0.3, 1.0, dt)
    xyz = np.c_[x, 0 * x, x]
    one = dimensionless_squared_jerk(x, dt, 0.3)
    assert dimensionless_squared_jerk(xyz, dt, 0.3) == pytest.approx(2 * one, rel=1e-12)


def test_jerk_of_a_cubic_is_constant():
    dt = 0.01
    t = np.arange(50) * dt
    j = jerk(2.0 * t**3 - t, dt)
    assert np.allclose(j, 12.0, rtol=1e-6)


def test_moving_average_valid_part():
    out = moving_average(np.arange(10.0), 4)
    assert np.allclose(out, np.arange(1.5, 8.0))
    with pytest.raises(VFError):
        moving_average(np.arange(3.0), 5)


@pytest.mark.parametrize(
    "kwargs", [{"form": "mean"}, {"dt": 0.0}, {"length": -1.0}, {"signal": np.zeros(3)}, {"signal": [0, 1, np.nan, 3]}]
)
def test_dsj_bad_input(kwargs):
    args = {"signal": np.arange(10.0), "dt": 0.01, "length": 1.0} | kwargs
    with pytest.raises(VFError):
        dimensionless_squared_jerk(**args)
