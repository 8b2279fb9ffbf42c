"""The random operator: seeded, inside the box, smooth, and bursting at the box's corners when asked."""

import gymnasium as gym
import numpy as np
import pytest

from baselines.random_hand import RandomHandOperator
from vf_envs import VFError

BOX = gym.spaces.Box(np.array([-1.0, -2.0, 0.0], np.float32), np.array([1.0, 2.0, 4.0], np.float32))


def _actions(op, n):
    return np.array([op.predict(None)[0] for _ in range(n)])


def test_same_seed_same_bits_and_inside_the_box():
    a = _actions(RandomHandOperator(BOX, 3, burst_rate=0.01), 2000)
    b = _actions(RandomHandOperator(BOX, 3, burst_rate=0.01), 2000)
    assert a.dtype == np.float32 and np.array_equal(a, b)
    assert not np.array_equal(a, _actions(RandomHandOperator(BOX, 4, burst_rate=0.01), 2000))
    assert (a >= BOX.low).all() and (a <= BOX.high).all()


def test_without_bursts_the_hand_is_an_ar1_process_with_the_stated_persistence():
    acts = _actions(RandomHandOperator(BOX, 0, persistence=0.9, step=0.05), 20000)
    z = acts[:, 0].astype(np.float64)  # axis 0: centre 0, half-width 1
    rho = np.corrcoef(z[:-1], z[1:])[0, 1]
    assert rho == pytest.approx(0.9, abs=0.02)
    assert np.std(z) == pytest.approx(0.05 / np.sqrt(1 - 0.81), rel=0.1)  # stationary std σ/√(1-ρ²), no clipping


def test_bursts_hold_corners_of_the_box():
    op = RandomHandOperator(BOX, 1, burst_rate=0.05)
    corners = []
    for _ in range(3000):
        action = op.predict(None)[0]
        if op.bursting:
            corners.append(action)
    corners = np.array(corners)
    assert len(corners) > 300
    assert np.all((corners == BOX.low) | (corners == BOX.high))


@pytest.mark.parametrize("kwargs", [{"persistence": 1.0}, {"step": -0.1}, {"burst_rate": 2.0}, {"seed": -1},
                                    {"persistence": float("nan")}])  # fmt: skip
def test_bad_arguments_are_refused(kwargs):
    with pytest.raises(VFError):
        RandomHandOperator(BOX, **kwargs)


def test_an_unbounded_box_is_refused():
    with pytest.raises(VFError, match="bounded Box"):
        RandomHandOperator(gym.spaces.Box(-np.inf, np.inf, (3,)))
