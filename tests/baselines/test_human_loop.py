"""The learned operators' human loop: motor costs, users drawn per episode, the calibration table."""

import json
import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import vf_envs  # noqa: E402, F401
from baselines.experiments.calibration import (  # noqa: E402
    CALIBRATION_TARGETS,
    STIFFNESS_EDGES,
    bin_by_stiffness,
    calibration,
    calibration_lines,
    ratios_with_stiffness,
)
from baselines.ppo import (  # noqa: E402
    HumanLoop,
    HumanObservationConfig,
    MotorCosts,
    intended_jerk,
    make_training_env,
    observation_for,
)
from baselines.profiles import sample_population  # noqa: E402
from vf_envs import VFError  # noqa: E402

DT = 0.02


def _min_jerk(distance: float, duration: float, dt: float = DT) -> np.ndarray:
    tau = np.arange(0.0, duration + dt / 2, dt) / duration
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    return np.outer(distance * s, [1.0, 0.0, 0.0])


def _bang_bang(distance: float, duration: float, dt: float = DT) -> np.ndarray:
    """Constant acceleration for half the time, constant deceleration for the other half."""
    t = np.arange(0.0, duration + dt / 2, dt)
    a = 4 * distance / duration**2
    half = duration / 2
    x = np.where(t <= half, 0.5 * a * t**2, distance - 0.5 * a * (duration - t) ** 2)
    return np.outer(x, [1.0, 0.0, 0.0])


# ----------------------------------------------------------------- the motor costs
def test_a_minimum_jerk_reach_costs_less_than_a_bang_bang_one_of_the_same_length():
    costs = MotorCosts()
    smooth, abrupt = _min_jerk(0.1, 1.0), _bang_bang(0.1, 1.0)
    assert smooth[-1, 0] == pytest.approx(abrupt[-1, 0]) == pytest.approx(0.1)  # the same reach
    c_smooth = costs.jerk_cost(intended_jerk(smooth, DT)).sum()
    c_abrupt = costs.jerk_cost(intended_jerk(abrupt, DT)).sum()
    assert c_smooth < 0.5 * c_abrupt  # at the agent's 50 Hz: 0.32x
    # The bang-bang reach's jerk is three impulses: its cost grows as the sampling refines, the smooth one's does not.
    fine = [costs.jerk_cost(intended_jerk(f(0.1, 1.0, 0.001), 0.001)).sum() * 0.001 / DT for f in (_min_jerk, _bang_bang)]
    assert fine[0] == pytest.approx(c_smooth, rel=0.2) and fine[0] < 0.05 * fine[1]


@pytest.mark.parametrize("distance,duration", [(0.1, 1.0), (0.05, 0.6), (0.2, 1.5)])
def test_the_minimum_jerk_reach_has_the_analytic_squared_jerk(distance, duration):
    """∫ j² dt of a quintic minimum-jerk reach is 720 D² / T⁵ (Flash & Hogan 1985); Δt = 1 ms."""
    dt = 0.001
    jerk = intended_jerk(_min_jerk(distance, duration, dt), dt)
    assert np.sum(jerk**2) * dt == pytest.approx(720 * distance**2 / duration**5, rel=0.02)


def test_intended_jerk_starts_from_rest_and_is_zero_at_rest_or_at_constant_velocity():
    still = np.tile([0.1, -0.2, 0.3], (20, 1))
    assert np.array_equal(intended_jerk(still, DT), np.zeros((20, 3)))
    ramp = np.outer(np.arange(20) * 0.001, [0.0, 1.0, 0.0])
    jerk = intended_jerk(ramp, DT)
    assert np.allclose(jerk[3:], 0.0, atol=1e-6)  # constant velocity: no jerk once under way
    assert abs(jerk[1, 1]) > 0  # starting to move from rest is a jerk
    with pytest.raises(VFError, match="positions"):
        intended_jerk(np.zeros((5, 2)), DT)
    with pytest.raises(VFError, match="dt"):
        intended_jerk(still, 0.0)


def test_the_jerk_cost_is_the_squared_jerk_over_scale_for_small_jerks_and_bounded_above():
    j = np.array([[3.0, 4.0, 0.0]])  # ‖j‖ = 5 m/s³
    costs = MotorCosts(jerk_weight=0.2, jerk_scale=1000.0)
    assert costs.jerk_cost(j)[0] == pytest.approx(0.2 * 25e-6, rel=1e-4)
    assert costs.jerk_cost(1000 * j)[0] == pytest.approx(0.2 * math.log(26.0))  # log(1 + 25): not 0.2 x 25
    assert costs.jerk_cost(1e6 * j)[0] < 0.2 * 30  # an impulse costs a bounded amount
    assert MotorCosts(jerk_weight=0.0).jerk_cost(j)[0] == 0.0


@pytest.mark.parametrize("bad", [{"jerk_scale": 0.0}, {"jerk_weight": -1.0}, {"tracking_weight": math.nan},
                                 {"effort_weight": True}, {"jerk_warmup": 1.5}, {"failure_penalty": -1.0}])  # fmt: skip
def test_motor_costs_refuse_bad_weights(bad):
    with pytest.raises(VFError, match=next(iter(bad))):
        MotorCosts(**bad)


# ------------------------------------------------------------ the training env's reward
def _roll(env, actions):
    """(intended hand position, reward, info) per step, the intent computed here from the true EE position."""
    rows = []
    env.reset(seed=0)
    base = env.unwrapped
    for a in actions:
        p = base._x_last - base.origin + base.hand_reach * np.clip(a, -1, 1)
        obs, reward, terminated, truncated, info = env.step(a)
        assert "hand_intent" not in info  # the training wrapper keeps only the scalars
        np.testing.assert_allclose(base._info(0.0, {})["hand_intent"], p, atol=1e-12)
        rows.append((p, reward, info))
        if terminated or truncated:
            break
    return rows


def test_the_training_reward_is_the_env_terms_plus_the_jerk_of_the_intended_hand():
    costs = MotorCosts(jerk_weight=0.3, jerk_scale=500.0, tracking_weight=7.0)
    env = make_training_env("target_following", "gc", 0, HumanObservationConfig(), 2.0, costs=costs,
                            loop=HumanLoop(population=False))  # fmt: skip
    rng = np.random.default_rng(1)
    _, info = env.reset(seed=0)
    rest = info["hand_intent"]
    assert np.allclose(rest, env.unwrapped._x_last - env.unwrapped.origin)
    rows = _roll(env, rng.uniform(-0.3, 0.3, (60, 3)))
    p = np.array([rest] + [r[0] for r in rows])  # the hand at rest at the EE, then its intents
    expected = -costs.jerk_cost(intended_jerk(p, env.unwrapped.agent_dt))[1:]
    got = np.array([r[2]["reward_jerk"] for r in rows])
    np.testing.assert_allclose(got, expected, rtol=1e-9)
    for _, reward, info in rows:
        assert info["reward_tracking"] == pytest.approx(-7.0 * info["tracking_error"])
        assert reward == pytest.approx(info["reward_tracking"] + info["reward_effort"] + info["reward_force_rate"]
                                       + info["reward_jerk"])  # fmt: skip


def test_the_training_env_takes_the_weights_and_the_failure_penalty_of_the_costs():
    costs = MotorCosts(tracking_weight=3.0, effort_weight=0.2, force_rate_weight=0.4, failure_penalty=250.0)
    env = make_training_env("target_following", "gc", 0, HumanObservationConfig(), 1.0, costs=costs)
    base = env.unwrapped
    assert base.weights == {"tracking": 3.0, "effort": 0.2, "force_rate": 0.4}
    assert base.failure_penalty == 250.0


def test_the_jerk_warm_up_scales_the_smoothness_term():
    env = make_training_env("target_following", "gc", 0, HumanObservationConfig(), 1.0,
                            loop=HumanLoop(population=False))  # fmt: skip
    full = [r[2]["reward_jerk"] for r in _roll(env, np.full((5, 3), 0.2))]
    env.env.set_jerk_factor(0.25)
    quarter = [r[2]["reward_jerk"] for r in _roll(env, np.full((5, 3), 0.2))]
    np.testing.assert_allclose(quarter, 0.25 * np.array(full), rtol=1e-6)
    assert full[0] < 0  # the jump of the intent at the start is paid for
    with pytest.raises(VFError, match="jerk factor"):
        env.env.set_jerk_factor(1.5)


def test_the_warm_up_sets_the_factor_in_the_training_and_evaluation_envs_and_restarts_the_evaluation_users():
    from baselines.ppo.train import _warmup_callback

    class Envs:
        def __init__(self):
            self.calls = []

        def env_method(self, name, *args):
            self.calls.append((name, *args))

    train_envs, eval_envs = Envs(), Envs()
    model = type("Model", (), {"get_env": lambda self: train_envs, "logger": type("Log", (), {"record": lambda *a: None})()})()
    cb = _warmup_callback(MotorCosts(jerk_warmup=0.5), 1000, eval_envs)
    cb.model = model
    for steps in (0, 250, 500, 900):
        cb.num_timesteps = steps
        cb._on_rollout_start()
    assert train_envs.calls == [("set_jerk_factor", f) for f in (0.0, 0.5, 1.0, 1.0)]
    assert eval_envs.calls[:2] == [("set_jerk_factor", 0.0), ("restart_users",)]
    assert [c for c in eval_envs.calls if c[0] == "set_jerk_factor"] == train_envs.calls
    no_warmup = _warmup_callback(MotorCosts(jerk_warmup=0.0), 1000)
    no_warmup.model, no_warmup.num_timesteps = model, 0
    no_warmup._on_rollout_start()
    assert train_envs.calls[-1] == ("set_jerk_factor", 1.0)


def test_restart_users_replays_the_evaluation_users():
    env = make_training_env("target_following", "gc", 3, HumanObservationConfig(), 0.2)
    wrapper = env.env
    arms = []
    for _ in range(2):
        wrapper.restart_users()
        arms.append([(env.reset(), env.unwrapped.arm)[1] for _ in range(3)])
    assert arms[0] == arms[1] and len(set(arms[0])) == 3


def test_center_reaching_measures_the_tracking_term_to_the_sub_goal():
    costs = MotorCosts(tracking_weight=5.0)
    env = make_training_env("center_reaching", "gc", 0, HumanObservationConfig(subgoal_period=0.2), 2.0,
                            costs=costs, loop=HumanLoop(population=False))  # fmt: skip
    rows = _roll(env, np.zeros((30, 3)))
    errors = [info["subgoal_error"] for _, _, info in rows]
    assert max(errors) > 0.02 and min(errors) < 0.005  # the sub-goal alternates between the goal and the start
    for _, reward, info in rows:
        assert reward == pytest.approx(-5.0 * info["subgoal_error"] + info["reward_effort"]
                                       + info["reward_force_rate"] + info["reward_jerk"])  # fmt: skip


# ----------------------------------------------------------------- the users, per episode
def _arms(seed, episodes=4):
    env = make_training_env("target_following", "gc", seed, HumanObservationConfig(), 0.2)
    out = []
    for _ in range(episodes):
        env.reset()
        wrapper = env.env
        out.append((env.unwrapped.arm, wrapper.observer.config, wrapper.profile))
    return out


def test_each_episode_draws_a_user_from_a_seeded_generator():
    first, again, other = _arms(0), _arms(0), _arms(1)
    assert [a for a, _, _ in first] == [a for a, _, _ in again]  # same seed, same users
    assert len({a.stiffness for a, _, _ in first}) == len(first)  # a different arm each episode
    assert [a for a, _, _ in first] != [a for a, _, _ in other]
    for arm, seen, profile in first:
        assert arm == profile.arm and arm.noisy  # tremor and signal-dependent noise on
        assert seen == observation_for(profile)
        assert 0.15 <= seen.delay <= 0.25 + 0.03  # the population's delays (the non-dominant hand adds 30 ms)


def test_training_users_come_from_population_seeds_the_reports_never_use(monkeypatch):
    import baselines.profiles as profiles

    seeds = []
    real = profiles.sample_population
    monkeypatch.setattr(profiles, "sample_population", lambda seed, *a, **k: seeds.append(seed) or real(seed, *a, **k))
    loop, rng = HumanLoop(), np.random.default_rng(0)
    drawn = [loop.draw(rng) for _ in range(200)]
    assert len(seeds) == 200 and min(seeds) >= loop.population_seed == 1_000_000
    assert max(seeds) < loop.population_seed + loop.population_size
    assert {p.hand for p in drawn} == {"right", "left"}  # both hands of the users are drawn
    assert HumanLoop(population=False).draw(rng) is None


def test_a_seeded_reset_draws_the_same_user_again():
    env = make_training_env("target_following", "gc", 0, HumanObservationConfig(), 0.2)
    env.reset(seed=7)
    first = (env.unwrapped.arm, env.env.observer.config)
    obs_a = [env.step(np.full(3, 0.1, dtype=np.float32))[0] for _ in range(3)]
    env.reset()
    assert env.unwrapped.arm != first[0]
    env.reset(seed=7)
    assert (env.unwrapped.arm, env.env.observer.config) == first
    obs_b = [env.step(np.full(3, 0.1, dtype=np.float32))[0] for _ in range(3)]
    np.testing.assert_array_equal(obs_a, obs_b)  # the perception noise restarts too


@pytest.mark.parametrize("bad", [{"population_seed": -1}, {"population_size": 0}, {"population": 1},
                                 {"population_seed": 1.5}])  # fmt: skip
def test_human_loop_refuses_bad_values(bad):
    with pytest.raises(VFError, match=next(iter(bad))):
        HumanLoop(**bad)


@pytest.mark.parametrize("updater", ["gn", "lqt"])  # a compiled kernel, and the LQT's Python update
def test_set_operator_profile_gives_the_same_episode_as_an_env_made_with_that_arm(updater):
    arm = sample_population(3)[2].dominant.arm
    a = gym.make("vf_envs/TargetFollowing-v1", updater=updater)
    a.reset(seed=0)
    a.step(np.full(3, 0.2, dtype=np.float32))
    a.unwrapped.set_operator_profile(arm)
    with pytest.raises(VFError, match="reset"):
        a.step(np.zeros(3, dtype=np.float32))  # the episode with the old arm is over
    b = gym.make("vf_envs/TargetFollowing-v1", updater=updater, operator_profile=arm)
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(40):
        act = rng.uniform(-0.5, 0.5, 3).astype(np.float32)
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
        assert np.array_equal(oa, ob) and ra == rb
    with pytest.raises(VFError, match="operator_profile"):
        a.unwrapped.set_operator_profile("strong")


def test_vf_train_refuses_a_bad_costs_section_with_one_line(tmp_path):
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"costs": {"jerk_weight": -1}}))
    proc = subprocess.run([sys.executable, "-m", "baselines.ppo", "--task", "target_following", "--timesteps", "10",
                           "--out", str(tmp_path / "o"), "--config", str(cfg)], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2 and len(lines) == 1 and "jerk_weight" in lines[0], proc.stderr


# ----------------------------------------------------------------- the calibration table
def _summary(error, dsj, force, reach, updaters=("gn", "lqt")):
    return {"target_following": {u: {"error_cm": {"mean": error}, "dsj_x": {"mean": dsj}, "dsj_x_jerk": {"mean": dsj},
                                     "force_N": {"mean": force}} for u in updaters},
            "center_reaching": {u: {"reach_rate": reach} for u in updaters}}  # fmt: skip


def test_calibration_ratios_and_their_verdicts():
    ops = {"scripted": _summary(2.0, 1e11, 1.0, 0.5), "ppo": _summary(0.9, 3.2e11, 1.9, 0.25, ("lqt", "vm"))}
    rows = calibration(ops)
    assert {r["updater"] for r in rows} == {"lqt"}  # only the updaters both kinds ran
    by = {r["statistic"]: r for r in rows}
    assert set(by) == {t.key for t in CALIBRATION_TARGETS}
    assert by["error_cm"]["ratio"] == pytest.approx(0.45) and not by["error_cm"]["within"]
    assert by["dsj_x"]["ratio"] == pytest.approx(3.2) and not by["dsj_x"]["within"]
    assert by["force_N"]["ratio"] == pytest.approx(1.9) and by["force_N"]["within"]
    assert by["reach_rate"]["ratio"] == pytest.approx(0.5) and by["reach_rate"]["within"]  # the bounds are inclusive
    text = "\n".join(calibration_lines(rows))
    assert "2 of 5 ratios within" in text and "**no**" in text
    assert calibration({"scripted": ops["scripted"]}) == []
    zero = calibration({"scripted": _summary(2.0, 1e11, 0.0, 0.5), "ppo": _summary(1.0, 1e11, 1.0, 0.5)})
    assert all(math.isnan(r["ratio"]) and not r["within"] for r in zero if r["statistic"] == "force_N")
    both = calibration({"scripted": _summary(2.0, 1e11, 1.0, 0.0), "ppo": _summary(1.0, 1e11, 1.0, 0.0)})
    assert all(r["ratio"] == 1.0 and r["within"] for r in both if r["statistic"] == "reach_rate")  # they agree
    missing = calibration({"scripted": _summary(None, True, 1.0, 0.5), "ppo": _summary(1.0, 1e11, 1.0, 0.5)})
    assert all(math.isnan(r["ratio"]) and not r["within"] for r in missing if r["statistic"] in ("error_cm", "dsj_x"))


def test_force_ratios_are_paired_per_user_and_binned_by_the_arms_stiffness():
    users = sample_population(0)
    stiff = {u.user_id: u.profile("dominant").stiffness for u in users}
    soft, hard = min(stiff, key=stiff.get), max(stiff, key=stiff.get)
    assert stiff[soft] < STIFFNESS_EDGES[0] and stiff[hard] >= STIFFNESS_EDGES[-1]

    def row(user, updater, operator, force):
        return {"task": "target_following", "updater": updater, "user": str(user), "hand": "dominant",
                "repetition": "0", "operator": operator, "force_N": str(force)}  # fmt: skip

    rows = [row(soft, "gn", "scripted", 1.0), row(soft, "gn", "ppo", 1.5),
            row(hard, "gn", "scripted", 1.0), row(hard, "gn", "ppo", 3.0),
            row(hard, "gc", "scripted", 2.0), row(hard, "gc", "ppo", 16.0),
            row(soft, "gc", "scripted", 0.0), row(soft, "gc", "ppo", 1.0),   # no ratio of a zero
            row(soft, "lqt", "ppo", 9.0)]  # fmt: skip  # no scripted run to pair with
    pairs = ratios_with_stiffness(rows, seed=0)
    assert sorted((p["user"], p["updater"], p["ratio"]) for p in pairs) == sorted(
        [(soft, "gn", 1.5), (hard, "gn", 3.0), (hard, "gc", 8.0)])  # fmt: skip
    assert {p["stiffness"] for p in pairs} == {stiff[soft], stiff[hard]}
    bins = bin_by_stiffness(pairs + [{**pairs[0], "ratio": 2.5}])
    fixture = [b for b in bins if b["fixture"]]
    assert [(b["low"], b["runs"], b["median"], b["max"]) for b in fixture] == [
        (0.0, 2, 2.0, 2.5), (STIFFNESS_EDGES[-1], 1, 3.0, 3.0)]  # fmt: skip
    assert [(b["fixture"], b["high"], b["median"]) for b in bins if not b["fixture"]] == [(False, math.inf, 8.0)]
