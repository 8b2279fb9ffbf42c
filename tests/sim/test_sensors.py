"""JointEncoders (vf_envs.sim.sensors) against analytic values, one tick at a time.

Quantisation q_m = round(q / r) r, x_m = x + J_p (q_m - q); q̇ the first-order low-passed finite difference of q_m.
"""

import math

import numpy as np
import pytest

from vf_envs.sim.sensors import JointEncoders, SensorNoise

R = 2 * math.pi / 2**19  # the default resolution
DT = 0.001


def _encoders(cutoff=100.0):
    enc = JointEncoders(SensorNoise(force=0.0, joint_resolution=R, velocity_cutoff=cutoff), DT, n_joints=4)
    enc.reset(np.zeros(4))
    return enc


def _measure(enc, q, jac):
    x, xd = np.empty(3), np.empty(3)
    enc.measure(np.asarray(q, dtype=float), jac, np.zeros(3), x, xd)
    return x, xd


def test_positions_are_rounded_to_the_nearest_multiple_of_the_resolution():
    """q = (0.37, 0.63, 1.49, -2.51) r -> q_m = (0, 1, 1, -3) r, exactly (no half resolution, no pass-through)."""
    enc = _encoders()
    jac = np.arange(12.0).reshape(3, 4) / 10.0
    q = np.array([0.37, 0.63, 1.49, -2.51]) * R
    x, _ = _measure(enc, q, jac)
    expected = np.array([0.0, 1.0, 1.0, -3.0]) * R
    assert enc.q == pytest.approx(expected, abs=1e-9 * R)
    # x_m = x_true + J_p (q_m - q), x_true = 0 here
    assert x == pytest.approx(jac @ (expected - q), abs=1e-9 * R)


def test_velocity_is_the_low_passed_difference_of_the_quantised_positions():
    """From rest at 0, q = 0.6 r then held: q̇ = α r/dt, then (1-α) α r/dt, with α = 1 - exp(-2π f_c dt).

    A motion below half a resolution step (0.4 r) is invisible: q̇ = 0.
    """
    enc = _encoders(cutoff=100.0)
    jac = np.eye(3, 4)
    alpha = 1.0 - math.exp(-2.0 * math.pi * 100.0 * DT)
    _, xd = _measure(enc, [0.4 * R, 0.0, 0.0, 0.0], jac)
    assert np.abs(enc.qdot).max() == 0.0 and np.abs(xd).max() == 0.0
    _measure(enc, [0.6 * R, 0.0, 0.0, 0.0], jac)
    assert enc.qdot[0] == pytest.approx(alpha * R / DT, rel=1e-12)
    _, xd = _measure(enc, [0.6 * R, 0.0, 0.0, 0.0], jac)
    assert enc.qdot[0] == pytest.approx((1.0 - alpha) * alpha * R / DT, rel=1e-12)
    assert xd[0] == pytest.approx(enc.qdot[0], rel=1e-12)  # ẋ_m = J_p q̇_m


# ---------------------------------------------------------------- the sampling jitter
def test_the_updaters_x_is_sampled_at_a_jittered_instant_common_to_the_three_axes():
    """x_rec = x_true + ẋ_true δ, one δ per tick for every axis, uniform with std timing_jitter (no other term on)."""
    import gymnasium as gym

    import vf_envs  # noqa: F401

    tau = 3e-4
    env = gym.make("vf_envs/TargetFollowing-v1", updater="gc", record=True, action_mode="force", safety="off",
                   sensor_noise={"force": 0.0, "joint_resolution": 0.0, "timing_jitter": tau})  # fmt: skip
    env.reset(seed=4)
    for k in range(100):  # the hand pushes back and forth: the EE swings without leaving the workspace
        env.step(0.3 * np.sin(2 * np.pi * k / 50) * np.array([1.0, 0.8, 0.5]))
    rec = env.unwrapped.recording()
    v = rec["xdot"]  # with exact encoders the measured ẋ is the true J q̇ of the tick
    moving = np.all(np.abs(v) > 0.02, axis=1)
    shift = (rec["x"] - rec["x_true"])[moving] / v[moving]
    assert moving.sum() > 500
    np.testing.assert_allclose(shift[:, 1], shift[:, 0], rtol=1e-9, atol=1e-12)  # one instant for every axis
    assert shift[:, 0].std() == pytest.approx(tau, rel=0.1)
    assert np.abs(shift).max() <= math.sqrt(3.0) * tau * 1.05  # uniform: within ±√3 std
    off = gym.make("vf_envs/TargetFollowing-v1", updater="gc", record=True, sensor_noise=SensorNoise.encoders())
    assert off.unwrapped.sensor_noise.timing_jitter == 0.0 and SensorNoise().timing_jitter == 2.2e-4


def test_the_fit_recovers_the_floor_and_the_jitter_of_a_synthetic_recording():
    """A hand-drawn figure at 1-15 cm/s, sampled 0.25 ms off at random, plus 2 µm of white noise per axis."""
    from vf_envs.sim.noise_fit import fit

    rng = np.random.default_rng(11)
    recordings = []
    for k in range(3):
        t = np.arange(0.0, 12.0, DT)
        jittered = t + rng.uniform(-0.5, 0.5, len(t)) * math.sqrt(12.0) * 2.5e-4
        phase = 0.6 * jittered + 0.4 * np.sin(0.5 * jittered + k)  # an uneven pace with pauses-to-slow stretches
        path = np.c_[0.1 * np.cos(phase), 0.06 * np.sin(2 * phase), np.zeros_like(phase)]
        recordings.append(path + rng.normal(0.0, 2e-6, path.shape))
    result = fit(recordings)
    assert result.jitter == pytest.approx(2.5e-4, rel=0.1)
    assert result.shift_correlation > 0.8
    assert result.jitter_from_slope[:2] == pytest.approx([2.5e-4, 2.5e-4], rel=0.25)
    # 2 µm of white noise, 89 % of whose power lies above 55 Hz at 1 kHz
    assert result.floor == pytest.approx(np.full(3, 2e-6 * math.sqrt(0.89)), rel=0.2)
    with pytest.raises(ValueError, match="not a directory"):
        from vf_envs.sim.noise_fit import load_recordings

        load_recordings("/nonexistent/dataset")
