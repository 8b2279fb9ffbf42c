"""Minimum-jerk LQT (eqs. 12-16): solvers agree, presets, Fig. 3 and the EDS pass."""

import copy
import pickle

import numpy as np
import pytest

from vf_envs.curves import library
from vf_envs.errors import VFError
from vf_envs.phase import PRESETS, make_updater, replay
from vf_envs.phase.lqt import discrete_system
from vf_envs.phase.scenarios import tracking_lag


@pytest.mark.parametrize("x_prediction", ["hold", "constant_velocity"])
@pytest.mark.parametrize("input_matrix", ["exact", "paper"])
@pytest.mark.parametrize("horizon", [5, 25, 50])
def test_riccati_and_batch_steps_agree(monitor, input_matrix, horizon, x_prediction):
    opts = dict(horizon=horizon, input_matrix=input_matrix, x_prediction=x_prediction)
    ric = make_updater("lqt", solver="riccati", **opts)
    bat = make_updater("lqt", solver="batch", **opts)
    rng = np.random.default_rng(horizon)
    for upd in (ric, bat):
        upd.reset(monitor, 0.3)
    for k in range(15):
        s = 0.3 + 0.0007 * k
        x = monitor.position(s) + rng.normal(0, 0.01, 3)
        xd = monitor.d1(s) * 0.07 + rng.normal(0, 0.02, 3)
        a, b = ric.update(x, xd), bat.update(x, xd)
        assert np.abs(a.as_array() - b.as_array()).max() < 1e-9
        assert np.abs(ric.controls - bat.controls).max() < 1e-9 * max(1.0, np.abs(bat.controls).max())
        assert ric.diagnostics.iterations == bat.diagnostics.iterations
        assert ric.diagnostics.cost == pytest.approx(bat.diagnostics.cost, rel=1e-9)


def test_predicted_x_removes_the_lag_behind_a_moving_point(monitor):
    """x + kΔt·ẋ over the window: the phase keeps up with a point at 8 cm/s (measured -0.68 mm)."""
    lqt = make_updater("lqt", preset="target_following", x_prediction="constant_velocity")
    assert abs(tracking_lag(lqt, monitor, 0.08, sample_dt=0.001)) < 0.002


def test_holding_x_over_the_window_lags_by_the_windows_delay(monitor):
    """Algorithm 1 as printed (x fixed over the window): 9.95 mm at 8 cm/s, about 0.124 s x speed."""
    lqt = make_updater("lqt", preset="target_following", x_prediction="hold")
    lag = tracking_lag(lqt, monitor, 0.08, sample_dt=0.001)
    assert 0.009 < lag < 0.011
    assert tracking_lag(lqt, monitor, 0.04, sample_dt=0.001) == pytest.approx(lag / 2, rel=0.05)  # ∝ speed


def test_x_prediction_comes_from_the_preset_and_can_be_overridden():
    assert make_updater("lqt", preset="target_following").config.x_prediction == PRESETS["target_following"]["x_prediction"]
    for preset in ("target_following", "center_reaching"):  # Algorithm 1 as printed, in both
        assert make_updater("lqt", preset=preset).config.x_prediction == "hold"
    assert make_updater("lqt", preset="center_reaching", x_prediction="constant_velocity").config.x_prediction == (
        "constant_velocity"
    )
    assert make_updater("lqt", preset=None, position_weight=1.0, velocity_weight=0.1, acceleration_weight=0.01,
                        control_weight=1e-5).config.x_prediction == "hold"  # fmt: skip
    with pytest.raises(VFError, match="x_prediction must be one of 'hold', 'constant_velocity'"):
        make_updater("lqt", x_prediction="linear")


def test_discrete_system_matrices():
    a, b = discrete_system(0.01, "exact")
    assert np.allclose(a, [[1, 0.01, 5e-5], [0, 1, 0.01], [0, 0, 1]])
    assert np.allclose(b, [0.01**3 / 6, 5e-5, 0.01])
    _, bp = discrete_system(0.01, "paper")
    assert np.array_equal(bp, [0.0, 0.0, 0.01])


def test_presets_carry_the_paper_weights():
    tf = make_updater("lqt").config
    assert tf.position_weight == (400.0,) * 3 and tf.velocity_weight == (0.14,) * 3
    assert (tf.acceleration_weight, tf.control_weight) == (0.01, 1e-5)
    cr = make_updater("lqt", preset="center_reaching").config
    assert cr.position_weight == (47.8,) * 3 and cr.velocity_weight == (0.02,) * 3
    assert PRESETS["center_reaching"]["control_weight"] == 1e-5
    override = make_updater("lqt", preset="center_reaching", velocity_weight=2.0).config
    assert override.velocity_weight == (2.0,) * 3 and override.position_weight == (47.8,) * 3


@pytest.mark.parametrize(
    "options",
    [
        {"horizon": 2},
        {"horizon": 10.5},
        {"max_iterations": 0},
        {"tolerance": 0.0},
        {"control_weight": 0.0},
        {"control_weight": -1e-5},
        {"position_weight": -1.0},
        {"velocity_weight": (1.0, -1.0, 1.0)},
        {"acceleration_weight": -0.01},
        {"preset": "dancing"},
        {"preset": None},
        {"solver": "cholesky"},
        {"input_matrix": "zoh"},
    ],
)
def test_bad_lqt_config(options):
    with pytest.raises(VFError):
        make_updater("lqt", **options)


def _reach(line, velocity_weight):
    """Closed-loop LQT reaching (Fig. 3): the EE waits at s = 0.3 m, s starts at 0."""
    upd = make_updater("lqt", preset="center_reaching", velocity_weight=velocity_weight)
    n = 300
    x = np.tile(line.position(0.3), (n, 1))
    return replay(upd, line, x, np.zeros((n, 3)), s0=0.0)


def test_reaching_is_bell_shaped_for_large_velocity_weight(line):
    r = _reach(line, 2.0)
    sd = r.sdot
    peak = int(np.argmax(sd))
    assert sd.min() >= -1e-6 * sd.max()  # no reversal
    assert np.all(np.diff(sd[: peak + 1]) >= -1e-9) and np.all(np.diff(sd[peak:]) <= 1e-9)  # unimodal
    assert 0 < peak < len(sd) - 1
    assert abs(r.s[-1] - 0.3) < 1e-4


def test_reaching_reverses_for_small_velocity_weight(line):
    r = _reach(line, 0.02)
    assert r.sdot.min() < -0.02 * r.sdot.max()  # the corrective movement of Fig. 3
    assert r.s.max() > 0.3 + 1e-3
    assert abs(r.s[-1] - 0.3) < 1e-4


def test_warm_start_shifts_the_controls(circle):
    upd = make_updater("lqt", max_iterations=1)
    upd.reset(circle, 0.1)
    upd.update(circle.position(0.15), np.zeros(3))
    u = upd.controls
    assert u[-1] == u[-2]  # last control repeated after the shift
    assert np.all(upd.controls == u)  # controls returns a copy


def test_propagate_holds_the_jerk(line):
    upd = make_updater("lqt")
    upd.reset(line, 0.1)
    upd.update(line.position(0.2), np.zeros(3))
    st, jerk = upd.state, None
    p1, p2 = upd.propagate(0.004), upd.propagate(0.008)
    # With the jerk held, s̈ is linear in τ.
    jerk = (p1.sddot - st.sddot) / 0.004
    assert p2.sddot - st.sddot == pytest.approx(2 * 0.004 * jerk, rel=1e-9)
    tau = 0.008
    assert p2.s == pytest.approx(st.s + st.sdot * tau + st.sddot * tau**2 / 2 + jerk * tau**3 / 6, rel=1e-12)


def _chord_pass_peak(name: str, eps: float, **options) -> float:
    """Peak |ṡ| while the EE crosses a r = 0.1 m circle on a chord ε from its centre."""
    circle = library.circle(radius=0.1, center=(0.0, 0.0, 0.0))
    upd = make_updater(name, **options)
    v, n = 0.05, int(3.2 / upd.dt)
    t = np.arange(n) * upd.dt
    xs = np.c_[-0.08 + v * t, np.full(n, eps), np.zeros(n)]
    xd = np.tile([v, 0.0, 0.0], (n, 1))
    r = replay(upd, circle, xs, xd, s0=circle.closest(xs[0]).s)
    return float(np.abs(r.sdot).max())


EPSILONS = (0.004, 0.002, 0.001, 0.0005)


def test_near_centre_pass_gn_peak_grows_as_the_offset_shrinks():
    peaks = [_chord_pass_peak("gn", eps) for eps in EPSILONS]
    assert all(b > a for a, b in zip(peaks, peaks[1:])), peaks
    assert peaks[-1] > 2.0 * peaks[0]


def test_near_centre_pass_lqt_peak_stays_bounded():
    peaks = [_chord_pass_peak("lqt", eps, preset="center_reaching") for eps in EPSILONS]
    assert max(peaks) / min(peaks) < 1.5, peaks


@pytest.mark.parametrize("copy_of", [copy.deepcopy, lambda u: pickle.loads(pickle.dumps(u))], ids=["deepcopy", "pickle"])
def test_a_copy_keeps_its_warm_start_with_its_solver(monitor, copy_of):
    """The warm start is a view of the solver's work array: a copy's controls follow its own solves."""
    rng = np.random.default_rng(4)
    upd = make_updater("lqt")
    upd.reset(monitor, 0.3)
    for k in range(5):
        upd.update(monitor.position(0.3 + 0.001 * k) + rng.normal(0, 0.005, 3), monitor.d1(0.3) * 0.07)
    twin = copy_of(upd)
    np.testing.assert_array_equal(twin.controls, upd.controls)
    x, xd = monitor.position(0.31), monitor.d1(0.31) * 0.07
    a, b = upd.update(x, xd), twin.update(x, xd)
    assert a == b and twin.held_jerk == upd.held_jerk
    np.testing.assert_array_equal(twin.controls, upd.controls)
    assert not np.array_equal(twin.controls, np.zeros_like(twin.controls))


@pytest.mark.parametrize("input_matrix", ["exact", "paper"])
def test_the_commit_is_z1_and_the_shifted_warm_start(input_matrix):
    """lqt_commit, which both solvers end with: z_1 = A z_0 + B u_0 (eq. 13), u shifted by one step (its last value
    kept), the diagnostics and the jerk stored."""
    from vf_envs.phase import _lqt_kernel as lk
    from vf_envs.phase import kernels

    upd = make_updater("lqt", horizon=6, input_matrix=input_matrix)
    params, work = upd.kernel_parameters()[kernels.K_LQT :], np.zeros(lk.work_size(6))
    u = np.array([3.0, -1.0, 2.0, 0.5, 4.0])
    work[lk.W_U : lk.W_U + 5] = u
    z0, out = np.array([0.2, 0.05, -0.3]), np.empty(4)
    lk.lqt_commit(params, work, z0, 4, 0.007, True, 1.5, out)
    a, b = discrete_system(0.01, input_matrix)
    np.testing.assert_allclose(out[:3], a @ z0 + b * u[0], rtol=1e-14, atol=1e-16)
    assert out[3] == u[0] == work[lk.W_JERK]
    np.testing.assert_array_equal(work[lk.W_U : lk.W_U + 5], [-1.0, 2.0, 0.5, 4.0, 4.0])
    assert (work[lk.W_ITERATIONS], work[lk.W_RESIDUAL], work[lk.W_CONVERGED], work[lk.W_COST]) == (4, 0.007, 1, 1.5)


def test_the_riccati_kernel_takes_only_the_triple_integrators_a():
    """Its recursion is written on eq. 13's structure (unit upper triangular A): another A is refused, not solved wrong."""
    from vf_envs.phase import _lqt_kernel as lk
    from vf_envs.phase.lqt import discrete_system

    A, B = discrete_system(0.01)
    args = (B, np.ones(3), np.ones(3), 0.01, 1e-5, 10, 1e-2, 0.0, 50)
    assert lk.lqt_parameters(A, *args)[lk.L_A : lk.L_A + 9].tolist() == A.ravel().tolist()
    for bad in (A + np.tril(np.full((3, 3), 1e-3), -1), 0.5 * A, np.eye(2)):
        with pytest.raises(VFError, match="unit upper triangular"):
            lk.lqt_parameters(bad, *args)
