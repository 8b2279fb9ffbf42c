"""The fixture in the full simulation: settling, tangential pushes, and the relative form against eq. 4.

A straight 40 cm curve in front of the robot (exact measurements, ``action_mode="force"`` so that the
hand applies exactly the commanded force): each admittance form against what it predicts.
"""

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401
from vf_envs.control import Admittance
from vf_envs.curves import Curve
from vf_envs.phase import available_updaters, get_updater_class

MAX_FORCE = 40.0
#: The updaters that guide (all but "gc", which leaves the EE free).
GUIDING = sorted(name for name in available_updaters() if get_updater_class(name).guides)


@pytest.fixture(scope="module")
def line():
    return Curve.from_points(np.array([[0.55, -0.2, 0.4], [0.55, 0.2, 0.4]]), 0.005, tolerance=1e-6)


def _env(line, updater, form, **kwargs):
    env = gym.make("vf_envs/TargetFollowing-v1", updater=updater, curve=line, action_mode="force", sensor_noise=False,
                   admittance_form=form, max_force=MAX_FORCE, safety="off", **kwargs)  # the physics, not its stops  # fmt: skip
    env.reset(seed=0)
    return env


def _push(env, force, steps):
    obs = None
    for _ in range(steps):
        obs, _, terminated, _, info = env.step(np.asarray(force) / MAX_FORCE)
        assert not terminated, info.get("failure")
    return obs


@pytest.mark.parametrize("form", ["static", "relative"])
@pytest.mark.parametrize("updater", GUIDING)
def test_without_a_hand_force_the_ee_settles_back_onto_the_curve(line, updater, form):
    """A 5 N push off the curve for 0.4 s, then nothing: after 2 s the EE is within 1 mm of μ(s)."""
    env = _env(line, updater, form)
    _push(env, [5.0, 0.0, 0.0], 20)  # along +x, the normal of the curve
    u = env.unwrapped
    assert np.linalg.norm(u.sim.ee_position() - u.curve.position(u._phase.s)) > 0.01  # it was pushed off
    _push(env, [0.0, 0.0, 0.0], 100)
    assert np.linalg.norm(u.sim.ee_position() - u.curve.position(u._phase.s)) < 1e-3


@pytest.mark.parametrize("updater", ["gn", "vm", "lqt"])
def test_static_form_a_tangential_push_reaches_the_admittance_terminal_speed(line, updater):
    """Eq. 17 as printed, along a line: b v = F + k d in steady state, d the phase's lead over the EE's foot point.

    GN projects exactly on a line (d = 0: v = F/b); the VM's phase and the LQT's (x predicted) lead by a little.
    """
    env = _env(line, updater, "static", **({"updater_kwargs": {"x_prediction": "constant_velocity"}} if updater == "lqt"
                                           else {}))  # fmt: skip
    obs = _push(env, [0.0, 2.0, 0.0], 60)  # 1.2 s, the admittance's time constant m/b is 0.1 s
    u = env.unwrapped
    lead = u._phase.s - line.closest(u.sim.ee_position()).s
    if updater == "gn":
        assert abs(lead) < 1e-4
    assert obs[4] == pytest.approx((2.0 + 200.0 * lead) / 15.0, rel=0.03)


@pytest.mark.parametrize("updater", ["gn", "vm"])
def test_relative_form_offers_no_resistance_along_the_curve(line, updater):
    """Relative to a reference that follows the EE, the admittance sees only the phase's lag: no terminal speed."""
    env = _env(line, updater, "relative")
    speeds = [_push(env, [0.0, 2.0, 0.0], 10)[4] for _ in range(3)]  # at 0.2, 0.4, 0.6 s
    assert speeds[0] < speeds[1] < speeds[2]
    assert speeds[2] > 3 * 2.0 / 15.0


@pytest.fixture(scope="module")
def bend():
    """A 15 cm-radius arc in the vertical plane in front of the robot (μ'' ≠ 0)."""
    t = np.linspace(np.deg2rad(30), np.deg2rad(150), 2000)
    return Curve.from_points(np.c_[np.full_like(t, 0.55), 0.15 * np.cos(t), 0.25 + 0.15 * np.sin(t)], 0.005,
                             tolerance=1e-6)  # fmt: skip


def _replay(rec, curve, adm, x0, centripetal=True, sdot=None, sddot=None):
    """μ̂, μ̂̇, μ̂̈ of an Admittance fed the recorded F and μ(s), μ'ṡ, μ''ṡ² + μ's̈ (ṡ, s̈ recorded unless given)."""
    mu, d1, d2 = curve.evaluate(rec["s"])
    sd = (rec["sdot"] if sdot is None else sdot)[:, None]
    sdd = (rec["sddot"] if sddot is None else sddot)[:, None]
    acc = (d2 * sd**2 if centripetal else 0.0) + d1 * sdd
    adm.reset(x0, reference=curve.position(0.0))
    return np.array([np.array(adm.step(rec["force"][k], mu[k], d1[k] * sd[k], acc[k])) for k in range(len(mu))])


def test_relative_form_in_the_env_is_the_admittance_fed_mu_dot_and_mu_ddot_of_eq_4(bend):
    """μ̂ of the env equals an Admittance fed F, μ(s), μ'ṡ and μ''ṡ² + μ's̈ from the recorded phase."""
    env = _env(bend, "gn", "relative", record=True, reference_cutoff=None)
    u = env.unwrapped
    x0 = u.sim.ee_position()
    _push(env, [0.0, -3.0, 0.0], 40)  # along the arc, so that ṡ (and μ''ṡ²) is not small
    rec = u.recording()
    adm = Admittance(u.admittance_config, dt=u.control_dt)
    out = _replay(rec, bend, adm, x0)
    assert np.abs(out[:, 0] - rec["mu_hat"]).max() < 1e-10  # μ̂
    assert np.abs(out[:, 2] - rec["mu_hat_acc"]).max() < 1e-7  # μ̂̈, the controller's feed-forward
    # Without the centripetal term μ''ṡ² the acceleration command departs from the env's.
    wrong = _replay(rec, bend, adm, x0, centripetal=False)
    assert np.abs(wrong[:, 2] - rec["mu_hat_acc"]).max() > 1e-3


def _hold_at_radius(env, centre, radius_ratio, arc_radius, steps=150):
    """Press the EE towards (or away from) the arc's centre so that it rests at r = ratio·R; a 0.1 s tangential kick.

    Returns the EE speed over the last second.
    """
    u = env.unwrapped
    normal_force = u.admittance_config.stiffness[0] * arc_radius * (1.0 - radius_ratio)  # K (R - r), towards the centre
    speeds = []
    for i in range(steps):
        x = u.sim.ee_position()
        inward = centre - x
        inward[0] = 0.0
        inward /= np.linalg.norm(inward)
        tangent = np.array([0.0, -inward[2], inward[1]])
        force = normal_force * inward + (1.0 * tangent if 50 <= i < 55 else 0.0)
        _push(env, force, 1)
        speeds.append(np.linalg.norm(u.sim.ee_velocity()))
    return np.array(speeds[-50:])


@pytest.mark.parametrize("ratio", [0.5, 1.3])
@pytest.mark.parametrize("form", ["static", "relative"])
def test_relative_form_is_not_passive_on_the_concave_side_of_a_bend(bend, form, ratio):
    """GN on a 15 cm arc, the EE held at r = R/2 (or 1.3 R): its foot point moves R/r times as fast as the EE.

    R/r is eq. 10's 1/(|μ'|² - (x - μ)ᵀμ'') on a circle: the paper's warning (Sec. II-C) that near the EDS the
    references of eq. 4 "can compromise the contact with the robot and the human".

    The relative form feeds μ̇ = μ'ṡ back as the reference velocity, so the tangential dynamics become
    M(1 - R/r) ẍ_t + B(1 - R/r) ẋ_t = F_t: negative mass and damping for r < R. The kick never dies out
    (measured: 0.56-0.74 m/s after 2-3 s); eq. 17 as printed damps it within a second, and so does the
    relative form on the convex side (1 - R/r > 0). docs/design.md §7.
    """
    env = _env(bend, "gn", form)
    speeds = _hold_at_radius(env, np.array([0.55, 0.0, 0.25]), ratio, 0.15)
    if form == "static" or ratio > 1.0:
        assert speeds.max() < 0.01
    else:
        assert speeds.mean() > 0.1


def _low_pass(u, alpha):
    y, out = 0.0, np.empty_like(u)
    for k, v in enumerate(u):
        y += alpha * (v - y)
        out[k] = y
    return out


def test_relative_form_feeds_eq_4_the_low_passed_sdot_and_sddot(bend):
    """With the default 20 Hz ``reference_cutoff`` both ṡ and s̈ pass y_k = y_{k-1} + α(u_k - y_{k-1}) (y = 0 at reset)."""
    env = _env(bend, "gn", "relative", record=True, reference_cutoff=20.0)
    u = env.unwrapped
    x0 = u.sim.ee_position()
    _push(env, [0.0, -3.0, 0.0], 40)
    rec = u.recording()
    alpha = 1.0 - np.exp(-2.0 * np.pi * 20.0 * u.control_dt)
    sd_f, sdd_f = _low_pass(rec["sdot"], alpha), _low_pass(rec["sddot"], alpha)
    adm = Admittance(u.admittance_config, dt=u.control_dt)
    out = _replay(rec, bend, adm, x0, sdot=sd_f, sddot=sdd_f)
    assert np.abs(out[:, 0] - rec["mu_hat"]).max() < 1e-10
    assert np.abs(out[:, 2] - rec["mu_hat_acc"]).max() < 1e-7
    # s̈ unfiltered (ṡ filtered) gives a different acceleration command: the check can tell them apart.
    wrong = _replay(rec, bend, adm, x0, sdot=sd_f, sddot=rec["sddot"])
    assert np.abs(wrong[:, 2] - rec["mu_hat_acc"]).max() > 1e-3


@pytest.mark.parametrize("updater", ["gn", "lqt"])
def test_between_updates_the_env_extrapolates_with_the_updaters_model(updater):
    """Updates every 2 ms at a 1 ms control tick: the phase of each tick between is the last update's state
    extrapolated 1 ms, s̈ held (GN, eq. 7's updater) or the LQT's jerk held -- the kernels of vf_envs.phase.kernels
    checked through the env against their closed forms."""
    env = gym.make("vf_envs/TargetFollowing-v1", updater=updater, updater_dt=0.002, record=True)
    env.reset(seed=1)
    for a in [[0.3, 0.2, 0.0], [0.2, 0.4, 0.1], [0.1, -0.3, 0.0], [0.4, 0.1, 0.0]] * 4:
        env.step(np.array(a))
    rec = env.unwrapped.recording()
    s, sd, sdd = rec["s"], rec["sdot"], rec["sddot"]
    tau, length = 0.001, env.unwrapped.curve.length
    at, between = slice(0, -1, 2), slice(1, None, 2)  # the update ticks, the ticks 1 ms after them
    if updater == "gn":
        jerk = np.zeros_like(s[at])
    else:  # the held jerk is what moves s̈ across the millisecond
        jerk = (sdd[between] - sdd[at]) / tau
        assert np.abs(jerk).max() > 0.0
    inside = (s[between] > 0.0) & (s[between] < length)  # the end rule does not apply
    assert inside.mean() > 0.5 and np.abs(sd[at]).max() > 0.01  # the phase moves, off the ends
    expected_s = s[at] + tau * (sd[at] + tau * (0.5 * sdd[at] + tau * jerk / 6.0))
    expected_sd = sd[at] + tau * (sdd[at] + 0.5 * tau * jerk)
    np.testing.assert_allclose(s[between][inside], expected_s[inside], rtol=0, atol=1e-12)
    np.testing.assert_allclose(sd[between][inside], expected_sd[inside], rtol=0, atol=1e-9)
    if updater == "gn":
        np.testing.assert_array_equal(sdd[between], sdd[at])
