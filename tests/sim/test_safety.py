"""The Panda's safety limits: every limit caught on the tick it is crossed, and what a stop does to a run."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401
from baselines.profiles import sample_population
from baselines.scripted import make_scripted_operator
from vf_envs import VFError
from vf_envs.control.admittance import AdmittanceConfig
from vf_envs.registration import ENV_IDS, LEGACY_ENV_IDS, V0_DEFAULTS
from vf_envs.sim.safety import LIMITS, SafetyLimits, check_limits, safety_limits, stop_from

DOCUMENTED = SafetyLimits.documented()


def _inputs():
    """A state well inside every limit: (steps, q, qd, qdd, qdd_last, tau, tau_last, v, w, force, jac_p)."""
    q = 0.5 * (np.array(DOCUMENTED.joint_position_min) + np.array(DOCUMENTED.joint_position_max))
    z = np.zeros(7)
    jac = np.zeros((3, 7))
    jac[0, :] = 0.5  # every joint 0.5 m from the EE along x: τ_ext = 0.5 F_x
    return {"steps": 5, "q": q, "qd": z.copy(), "qdd": z.copy(), "qdd_last": z.copy(), "tau": z.copy(),
            "tau_last": z.copy(), "v": np.zeros(3), "w": np.zeros(3), "force": np.zeros(3), "jac_p": jac}  # fmt: skip


def _check(limits, inputs, dt=0.001):
    out = np.zeros(4)
    a = inputs
    crossed = check_limits(limits.as_array(), a["steps"], a["q"], a["qd"], a["qdd"], a["qdd_last"], a["tau"],
                           a["tau_last"], a["v"], a["w"], a["force"], a["jac_p"], dt, dt, out)  # fmt: skip
    return crossed, out


def _beyond(limit, factor, joint=3):
    """Inputs with ``limit``'s quantity at ``factor`` times its threshold (on ``joint`` where it has joints)."""
    a, lim = _inputs(), DOCUMENTED
    if limit == "joint_position":
        a["q"][joint] = lim.joint_position_max[joint] + (factor - 1.0)
    elif limit == "joint_velocity":
        a["qd"][joint] = -factor * lim.joint_velocity[joint]
    elif limit == "joint_acceleration":
        a["qdd"][joint] = factor * lim.joint_acceleration[joint]
        a["qdd_last"][joint] = a["qdd"][joint]
    elif limit == "joint_jerk":
        a["qdd_last"][joint] = 1.0
        a["qdd"][joint] = 1.0 - factor * lim.joint_jerk[joint] * 0.001
    elif limit == "torque_rate":
        a["tau_last"][joint] = 5.0
        a["tau"][joint] = 5.0 + factor * lim.torque_rate[joint] * 0.001
    elif limit == "translational_velocity":
        a["v"][:] = factor * lim.translational_velocity / np.sqrt(3.0)
    elif limit == "rotational_velocity":
        a["w"][2] = factor * lim.rotational_velocity
    elif limit == "joint_collision":
        a["jac_p"][0, :] = 0.0
        a["jac_p"][0, joint] = 2.0  # a long lever: the joint's torque crosses its threshold, the force does not
        a["force"][0] = factor * lim.joint_collision[joint] / 2.0
    elif limit == "cartesian_collision":
        a["force"][1] = -factor * lim.cartesian_collision
    return a


@pytest.mark.parametrize("limit", LIMITS)
def test_each_limit_is_caught_just_beyond_it_and_not_just_inside(limit):
    crossed, out = _check(DOCUMENTED, _beyond(limit, 1.001))
    assert crossed and LIMITS[int(out[0])] == limit
    stop = stop_from(out, 1.0)
    assert stop.limit == limit and abs(stop.value) > stop.threshold
    if limit in ("translational_velocity", "rotational_velocity", "cartesian_collision"):
        assert stop.joint is None  # a quantity of the end effector
    else:
        assert stop.joint == 4  # joint index 3, named from 1 as Franka numbers them
    assert not _check(DOCUMENTED, _beyond(limit, 0.999))[0]


def test_a_joint_below_its_lower_limit_is_caught():
    a = _inputs()
    a["q"][5] = DOCUMENTED.joint_position_min[5] - 1e-4
    crossed, out = _check(DOCUMENTED, a)
    assert crossed and out[0] == 0 and out[1] == 5 and out[3] == DOCUMENTED.joint_position_min[5]


def test_the_panda_set_leaves_the_motion_generators_limits_unchecked():
    panda = SafetyLimits.panda()
    assert panda.checked == ("joint_position", "joint_velocity", "translational_velocity", "rotational_velocity",
                             "joint_collision", "cartesian_collision")  # fmt: skip
    for limit in ("joint_acceleration", "joint_jerk", "torque_rate"):
        assert not _check(panda, _beyond(limit, 10.0))[0]
    assert panda.joint_velocity == (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)  # Franka's Panda table
    assert panda.translational_velocity == 1.7 and panda.rotational_velocity == 2.5


def test_acceleration_jerk_and_torque_rate_wait_for_the_steps_they_need():
    """Right after a reset there is no integrated acceleration yet (one step), nor a jerk or a torque rate (two)."""
    for limit, needed in (("joint_acceleration", 1), ("joint_jerk", 2), ("torque_rate", 2)):
        a = _beyond(limit, 2.0)
        a["steps"] = needed - 1
        assert not _check(DOCUMENTED, a)[0]
        a["steps"] = needed
        assert _check(DOCUMENTED, a)[0]


@pytest.mark.parametrize(
    ("value", "message"),
    [("robot", "safety must be one of"), ({"joint_velocty": 2.0}, "unknown safety limit"),
     ({"joint_velocity": -1.0}, "joint_velocity must be a positive"), ({"joint_velocity": [1.0, 2.0]}, "7 of them"),
     ({"translational_velocity": np.nan}, "translational_velocity must be"), ({"cartesian_collision": True}, "must be"),
     ({"joint_position_min": None}, "both"), ({"joint_position_min": (0.0,) * 7, "joint_position_max": (0.0,) * 7}, "min < max")],
)  # fmt: skip
def test_bad_limits_are_refused(value, message):
    with pytest.raises(VFError, match=message):
        safety_limits(value)


def _gn_center_reaching(seconds, **kwargs):
    """User 0 of population 0 reaching with GN for ``seconds``: (last info, the recording)."""
    profile = sample_population(0)[0].profile("dominant")
    env = gym.make("vf_envs/CenterReaching-v1", updater="gn", operator_profile=profile.arm, record=True, **kwargs)
    operator = make_scripted_operator("center_reaching", profile)
    obs, info = env.reset(seed=0)
    for _ in range(round(seconds / 0.02)):
        obs, _, terminated, _, info = env.step(operator.predict(obs, deterministic=True)[0])
        if terminated:
            break
    return info, env.unwrapped.recording()


def test_gn_under_the_relative_form_ends_in_a_joint_velocity_stop_and_under_eq_17_it_does_not():
    """docs/design.md §7.2: inside the arc GN's phase runs away under the relative form; a Panda would stop."""
    info, rec = _gn_center_reaching(5.0, admittance_form="relative")
    stop = info["safety_stop"]
    assert stop["limit"] == "joint_velocity" and stop["joint"] in range(1, 8)
    assert abs(stop["value"]) > stop["threshold"] == SafetyLimits.panda().joint_velocity[stop["joint"] - 1]
    assert info["failure"].startswith("safety stop: joint velocity of joint")
    assert 1.0 < stop["time"] < 5.0
    assert rec["time"][-1] < stop["time"]  # the log ends at the tick before the stop: the metrics use data up to it
    info, rec = _gn_center_reaching(5.0)  # eq. 17 as printed, the default
    assert "failure" not in info and rec["time"][-1] == pytest.approx(5.0, abs=2e-3)


def test_without_the_limits_the_relative_run_goes_on_past_the_stop():
    info, _ = _gn_center_reaching(5.0, admittance_form="relative")
    stopped_at = info["safety_stop"]["time"]
    info, rec = _gn_center_reaching(5.0, admittance_form="relative", safety="off")
    assert "safety_stop" not in info and rec["time"][-1] > stopped_at


@pytest.mark.parametrize("tick", [0, 7, 13])
def test_a_one_tick_excursion_is_caught_on_its_tick(tick):
    """Agent steps of one physics tick: a joint velocity pushed past the limit before tick ``tick`` stops it there."""
    env = gym.make("vf_envs/TargetFollowing-v1", updater="vm", agent_dt=0.001, record=True)
    env.reset(seed=0)
    u = env.unwrapped
    for k in range(20):
        if k == tick:
            u.sim.data.qvel[2] = 1.0001 * u.safety.joint_velocity[2]
        _, _, terminated, _, info = env.step(np.zeros(3))
        if terminated:
            break
    assert k == tick and info["safety_stop"]["limit"] == "joint_velocity" and info["safety_stop"]["joint"] == 3
    assert info["safety_stop"]["time"] == pytest.approx(0.001 * tick, abs=1e-9)
    assert len(u.recording()["time"]) == tick  # the stopped tick is not in the log


def test_v1_is_eq_17_with_the_panda_limits_and_v0_keeps_the_earlier_defaults():
    assert V0_DEFAULTS == {"admittance_form": "relative", "safety": "off", "sensor_noise": {"timing_jitter": 0.0}}
    for current, legacy in zip(ENV_IDS, LEGACY_ENV_IDS):
        new, old = gym.make(current).unwrapped, gym.make(legacy).unwrapped
        assert new.admittance_config.admittance_form == "static" and new.safety == SafetyLimits.panda()
        assert old.admittance_config.admittance_form == "relative" and old.safety is None
        assert new.sensor_noise.timing_jitter > 0 and old.sensor_noise.timing_jitter == 0
        lqt_new, lqt_old = gym.make(current, updater="lqt").unwrapped, gym.make(legacy, updater="lqt").unwrapped
        assert lqt_new.updater.config.x_prediction == "hold"  # Algorithm 1 as printed
        assert lqt_old.updater.config.x_prediction == ("constant_velocity" if "Following" in legacy else "hold")
        assert gym.spec(current).max_episode_steps == gym.spec(legacy).max_episode_steps


def test_the_admittance_form_is_given_once():
    env = gym.make("vf_envs/TargetFollowing-v0", admittance={"damping": 20.0}).unwrapped  # v0's form fills it in
    assert env.admittance_config.admittance_form == "relative" and env.admittance_config.damping == (20.0,) * 3
    with pytest.raises(VFError, match="given twice"):
        gym.make("vf_envs/TargetFollowing-v1", admittance_form="relative", admittance={"admittance_form": "static"})
    named = gym.make("vf_envs/TargetFollowing-v1", admittance={"admittance_form": "relative"}).unwrapped  # it names its own
    assert named.admittance_config.admittance_form == "relative"
    with pytest.raises(VFError, match="unknown admittance field"):
        gym.make("vf_envs/TargetFollowing-v1", admittance={"bogus": 1})


def test_reference_is_the_former_name_of_admittance_form():
    with pytest.warns(DeprecationWarning, match="reference= is now called admittance_form="):
        env = gym.make("vf_envs/TargetFollowing-v1", reference="relative").unwrapped
    assert env.admittance_config.admittance_form == "relative"
    with pytest.warns(DeprecationWarning, match="overrides admittance_form='relative'"):  # v0's own form
        env = gym.make("vf_envs/TargetFollowing-v0", reference="static").unwrapped
    assert env.admittance_config.admittance_form == "static"
    with pytest.warns(DeprecationWarning, match="reference= is now called admittance_form="):
        env = gym.make("vf_envs/CenterReaching-v1", admittance={"reference": "relative", "damping": 20.0}).unwrapped
    assert env.admittance_config == AdmittanceConfig(damping=20.0, admittance_form="relative")


def test_other_collision_thresholds_are_a_mapping_away():
    env = gym.make("vf_envs/CenterReaching-v1", safety={"cartesian_collision": 5.0}).unwrapped
    assert env.safety == dataclasses.replace(SafetyLimits.panda(), cartesian_collision=5.0)
