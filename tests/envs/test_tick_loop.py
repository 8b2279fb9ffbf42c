"""The compiled tick loop's hand-offs to Python: updaters without a kernel, propagations it does not know."""

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401
from vf_envs.envs import _ticks
from vf_envs.errors import VFError
from vf_envs.phase import GaussNewtonUpdater, PhaseState, builtin_updaters, make_updater, register_updater
from vf_envs.phase.kernels import K_EXACT_INPUT


@register_updater("test_gn_holding")
class HoldingGaussNewton(GaussNewtonUpdater):
    """GN's update, but between updates the phase holds still (a propagation the loop does not know)."""

    calls = 0

    def propagate(self, tau):
        type(self).calls += 1
        return self.state


def _loop_modes(updater):
    return updater.compiled_kernels()


def test_the_loop_modes_of_the_builtin_updaters():
    kernels, props = _ticks.KERNELS, _ticks.PROPAGATIONS
    assert _loop_modes(make_updater("gn"))[:2] == (kernels["gn"], props["acceleration"])
    assert _loop_modes(make_updater("vm"))[:2] == (kernels["vm"], props["acceleration"])
    assert _loop_modes(make_updater("gc"))[0] == kernels["none"]
    assert _loop_modes(make_updater("lqt"))[:2] == (kernels["lqt"], props["jerk"])
    assert _loop_modes(make_updater("lqt", solver="batch", horizon=20))[:2] == (kernels["python"], props["jerk"])
    assert _loop_modes(make_updater("lqt"))[2][K_EXACT_INPUT] == 1.0
    assert _loop_modes(make_updater("lqt", input_matrix="paper"))[2][K_EXACT_INPUT] == 0.0
    assert _loop_modes(make_updater("exact"))[:2] == (kernels["python"], props["acceleration"])
    assert _loop_modes(make_updater("test_gn_holding"))[:2] == (kernels["gn"], props["python"])


def test_an_unknown_propagation_is_asked_of_the_updater_between_updates():
    """Updates every 2 ms at a 1 ms control tick: every other tick the phase comes from the updater's propagate."""
    env = gym.make("vf_envs/TargetFollowing-v1", updater="test_gn_holding", updater_dt=0.002, record=True)
    env.reset(seed=0)
    HoldingGaussNewton.calls = 0
    for _ in range(5):
        env.step(np.array([0.3, 0.2, 0.0]))
    rec = env.unwrapped.recording()
    assert HoldingGaussNewton.calls == 5 * 20 // 2
    s = rec["s"]
    np.testing.assert_array_equal(s[1::2], s[0::2])  # held between updates
    assert np.abs(np.diff(s[0::2])).max() > 0  # and moving at the updates
    assert env.unwrapped.updater.state == PhaseState(float(s[-1]), float(rec["sdot"][-1]), float(rec["sddot"][-1]))


def _object_path_step(env, action):
    """One agent step written with the object API (PandaSim, JointEncoders, FixtureController, HumanHand)."""
    u = env.unwrapped
    sim, hand, fixture, enc, updater = u.sim, u._hand, u.fixture, u._sensors.encoders, u.updater
    a = np.clip(action, -1, 1)
    command = u._x_last + a * u.hand_reach if u.action_mode == "hand" else a * u.max_force
    noise = u._hand_noise(u._n_agent)  # the env's draws, in its order: the hand's, the F/T sensor's, the jitter
    ft_noise = u.np_random.normal(0.0, u.sensor_noise.force, (u._n_agent, 3)) if u.sensor_noise.force > 0 else None
    jitter = u._jitter(u._n_agent)
    support = -u.arm.mass * sim.model.opt.gravity
    stats, rows = np.zeros(2), []
    phase, since = getattr(u, "_object_path_phase", u._phase), getattr(u, "_object_path_since", 0)
    for k in range(u._n_agent):
        sim.step1()
        jac, jminv = sim.jacobians()
        x_true, xd_true = sim.ee_position(), jac[:3] @ sim.data.qvel
        if enc.active:
            x, xd = np.empty(3), np.empty(3)
            enc.measure(sim.data.qpos[:7], jac[:3, :7], x_true, x, xd)
            q, qd = enc.q, enc.qdot
        else:
            x, xd, q, qd = x_true.copy(), xd_true.copy(), sim.data.qpos[:7], sim.data.qvel[:7]
        sampled = x + xd_true * jitter[k]  # the position the updater receives and the log keeps
        force = sim.ft_force()
        if ft_noise is not None:
            force = force + ft_noise[k]
        if updater.guides:
            phase = updater.update(sampled, xd) if since == 0 else updater.propagate(since * u.control_dt)
            since = (since + 1) % u._n_updater
        jac_com, weight = sim.weight_correction()
        tau = fixture.tick(phase, force, x, jac, jminv, sim.data.qfrc_bias, jac_com, weight, q, qd, sim.ee_rotation())
        d = sim.data
        hand.step_applied(command, x_true, xd_true, noise[k], support, x_true - d.xipos[sim.handle_id],
                          d.xfrc_applied[sim.handle_id], stats)  # fmt: skip
        sim.set_torque(tau)
        sim.step2()
        s = phase.s if updater.guides else np.nan
        mu_hat = fixture.mu_hat if updater.guides else np.full(3, np.nan)
        rows.append(np.r_[x_true, sampled, force, hand.force, s, mu_hat])
    u._x_last, u._object_path_phase, u._object_path_since = x_true, phase, since
    return np.array(rows)


@pytest.mark.parametrize("noise", [True, False], ids=["noise", "exact"])
@pytest.mark.parametrize("action_mode", ["hand", "force"])
@pytest.mark.parametrize("form", ["relative", "static"])
@pytest.mark.parametrize("updater", builtin_updaters())
def test_the_compiled_loop_is_the_object_path(updater, form, action_mode, noise):
    """The env's step equals the same step written with the object API, bit for bit (one machine, one build).

    Every updater (compiled kernel, handed to Python, or no phase) in both admittance forms, both action modes,
    with the measurement model and without; three agent steps (60 physics ticks, three LQT solves at 10 ms).
    """
    kwargs = {"updater": updater, "admittance_form": form, "action_mode": action_mode, "sensor_noise": noise}
    compiled = gym.make("vf_envs/CenterReaching-v1", record=True, **kwargs)
    objects = gym.make("vf_envs/CenterReaching-v1", **kwargs)
    compiled.reset(seed=3)
    objects.reset(seed=3)
    actions = [np.array([0.4, -0.2, 0.1]), np.array([-0.3, 0.5, 0.2]), np.array([0.1, 0.1, -0.6])]
    expected = np.vstack([_object_path_step(objects, a) for a in actions])
    for a in actions:
        compiled.step(a)
    rec = compiled.unwrapped.recording()
    got = np.c_[rec["x_true"], rec["x"], rec["force"], rec["hand_force"], rec["s"], rec["mu_hat"]]
    assert np.ptp(got[:, 0:3], axis=0).max() > 1e-5  # the arm moved: the comparison is not of a robot at rest
    np.testing.assert_array_equal(got, expected)


@register_updater("test_gn_as_is")
class GaussNewtonAsIs(GaussNewtonUpdater):
    """GN under another name, overriding nothing: its advance is GN's, so its kernel is GN's."""


@register_updater("test_gn_counted")
class GaussNewtonCounted(GaussNewtonUpdater):
    """GN's advance, rewritten in Python (it counts its calls): the loop must call it."""

    calls = 0

    def advance(self, x, xdot):
        type(self).calls += 1
        return super().advance(x, xdot)


def _gn_rollout(updater):
    env = gym.make("vf_envs/TargetFollowing-v1", updater=updater, record=True)
    env.reset(seed=2)
    for a in ([0.3, 0.2, 0.0], [-0.1, 0.4, 0.1], [0.2, -0.3, 0.0]):
        env.step(np.array(a))
    rec = env.unwrapped.recording()
    return np.c_[rec["s"], rec["sdot"], rec["x_true"], rec["force"]]


def test_a_subclass_runs_the_kernel_of_the_advance_it_has():
    """Declared kernels follow the method: a subclass that overrides nothing runs GN's compiled kernel, one that
    overrides ``advance`` runs its Python at every update -- and both step exactly as GN does (one kernel)."""
    kernels = _ticks.KERNELS
    assert make_updater("test_gn_as_is").compiled_kernels()[0] == kernels["gn"]
    assert make_updater("test_gn_counted").compiled_kernels()[0] == kernels["python"]
    reference = _gn_rollout("gn")
    np.testing.assert_array_equal(_gn_rollout("test_gn_as_is"), reference)
    GaussNewtonCounted.calls = 0
    np.testing.assert_array_equal(_gn_rollout("test_gn_counted"), reference)
    assert GaussNewtonCounted.calls == 3 * 20  # one call per update, every 1 ms of the three 20 ms steps


def test_an_undeclared_kernel_name_is_refused():
    class Claims(GaussNewtonUpdater):
        advance_kernel = "newton"

        def advance(self, x, xdot):
            return super().advance(x, xdot)

    with pytest.raises(VFError, match=r"advance_kernel='newton' is not one of \['gn', 'lqt', 'none', 'python', 'vm'\]"):
        Claims().compiled_kernels()


def test_the_object_api_updates_by_the_same_kernel_or_by_the_python_advance():
    """update() of an updater with a declared compiled advance is one call of kernels.advance (the env's); one that
    overrides ``advance`` goes through it -- both give GN's states and diagnostics exactly."""
    from vf_envs.curves import library

    curve = library.make_curve("monitor_path")
    xs = curve.position(0.2 + 0.002 * np.arange(50)) + np.random.default_rng(4).normal(scale=0.005, size=(50, 3))
    runs = {}
    for name in ("gn", "test_gn_as_is", "test_gn_counted"):
        upd = make_updater(name)
        upd.reset(curve, 0.2)
        GaussNewtonCounted.calls = 0
        states = []
        for x in xs:
            states.append((*upd.update(x, np.full(3, 0.05)).as_array(), upd.diagnostics.residual))
        runs[name] = np.array(states)
        assert GaussNewtonCounted.calls == (50 if name == "test_gn_counted" else 0)
        assert bool(upd._compiled_update()) == (name != "test_gn_counted")
    np.testing.assert_array_equal(runs["test_gn_as_is"], runs["gn"])
    np.testing.assert_array_equal(runs["test_gn_counted"], runs["gn"])
    assert np.ptp(runs["gn"][:, 0]) > 0.05  # the phase moved along
