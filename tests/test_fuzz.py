"""Fuzzing the public entry points: a generated input gives a correct result or a VFError, never another exception.

Hypothesis draws 200 inputs per entry point (``FUZZ``; set ``VF_FUZZ_EXAMPLES`` for a deeper run; the fits of
plausible recordings draw 40 in the default tier and 200 in the slow one). Each call
must also end within ``LIMIT`` seconds, a curve fit within ``CURVE_LIMIT`` (bounds against hangs, far above the
typical time, so that a busy machine does not fail them). Inputs mix valid values, edge cases (0, negative, NaN,
inf, huge, empty) and wrong types.
"""

import os
import time

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import vf_envs  # noqa: F401
from baselines.experiments import cli
from baselines.profiles import sample_population
from vf_envs import VFError
from vf_envs.curves import Curve, load_demonstration, spatial_sampling
from vf_envs.phase import PhaseState, available_updaters, make_updater

EXAMPLES = int(os.environ.get("VF_FUZZ_EXAMPLES", "200"))  # a deeper run: VF_FUZZ_EXAMPLES=2000
FUZZ = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                         HealthCheck.function_scoped_fixture])  # fmt: skip
LIMIT = 10.0  # [s] per call
#: [s] per curve fit: the largest generated curve (15.8 m at Δ = 2 mm, 7 900 samples) takes 7.7 s on an idle core
CURVE_LIMIT = 60.0

special = st.sampled_from([0.0, -0.0, 1e-300, -1.0, 1e12, -1e12, float("nan"), float("inf"), float("-inf")])
number = st.one_of(st.floats(-10.0, 10.0), special, st.integers(-5, 5))
anything = st.one_of(number, st.none(), st.booleans(), st.text(max_size=5), st.lists(number, max_size=4),
                     st.dictionaries(st.text(max_size=3), number, max_size=2), st.complex_numbers(max_magnitude=5))  # fmt: skip


def _call(fn, *args, limit=LIMIT, **kwargs):
    """fn(...) or the VFError it raises; anything else fails the test; so does taking longer than ``limit``."""
    start = time.perf_counter()
    try:
        out = fn(*args, **kwargs)
        event(f"{fn.__name__}: a result")  # the tally: pytest --hypothesis-show-statistics
        return out
    except VFError as exc:
        event(f"{fn.__name__}: VFError")
        return exc
    finally:
        assert time.perf_counter() - start < limit, f"{fn.__name__} took {time.perf_counter() - start:.1f} s"


def _smooth(n, scale, noise, seed):
    t = np.linspace(0.0, np.pi, n)
    rng = np.random.default_rng(seed)
    return scale * np.c_[np.cos(t), np.sin(t), 0.1 * t] + rng.normal(0.0, noise, (n, 3))


# Plausible recordings (a 3 cm to 16 m helix arc, 2-400 points, up to 1 mm noise) and anything else.
plausible = st.builds(_smooth, st.integers(2, 400), st.sampled_from([0.01, 0.2, 5.0]),
                      st.sampled_from([0.0, 1e-4, 1e-3]), st.integers(0, 3))  # fmt: skip
points = st.one_of(hnp.arrays(np.float64, st.tuples(st.integers(0, 40), st.integers(1, 4)),
                              elements=st.one_of(st.floats(-1.0, 1.0), special)),
                   st.builds(_smooth, st.integers(2, 50), st.just(1e-4), st.just(0.0), st.just(0)), plausible,
                   anything)  # fmt: skip
good_spacing = st.sampled_from([0.002, 0.005, 0.02])
spacing = st.one_of(good_spacing, number, anything)


def _check_curve(curve, recording, dx):
    """A curve from a recording: finite, and no longer than the recording's path (plus one spacing)."""
    assert np.isfinite(curve.length) and curve.length > 0
    s = np.linspace(0.0, curve.length, 7)
    assert np.isfinite(curve.position(s)).all() and np.isfinite(curve.curvature(s)).all()
    path = float(np.sum(np.linalg.norm(np.diff(np.asarray(recording, dtype=np.float64), axis=0), axis=1)))
    assert curve.length <= 1.01 * path + dx


def _plausible_recording(pts, dx):
    out = _call(Curve.from_points, pts, dx, limit=CURVE_LIMIT)
    if isinstance(out, Curve):
        _check_curve(out, pts, dx)


#: Plausible recordings in the default tier: each is a real fit (up to 8 s), so the full EXAMPLES run is slow-marked.
QUICK_EXAMPLES = min(EXAMPLES, 40)


@settings(FUZZ, max_examples=QUICK_EXAMPLES)
@given(plausible, good_spacing)
def test_curve_from_plausible_recordings(pts, dx):
    _plausible_recording(pts, dx)


@pytest.mark.slow
@FUZZ
@given(plausible, good_spacing)
def test_curve_from_plausible_recordings_in_depth(pts, dx):
    _plausible_recording(pts, dx)


@FUZZ
@given(points, spacing)
def test_curve_from_points(pts, dx):
    out = _call(Curve.from_points, pts, dx, limit=CURVE_LIMIT)
    if isinstance(out, Curve):
        _check_curve(out, np.asarray(pts, dtype=np.float64), dx)


@FUZZ
@given(st.one_of(plausible.map(lambda p: spatial_sampling(p, 0.005).points), points), st.one_of(st.just(0.005), spacing),
       st.one_of(st.none(), st.sampled_from(["auto", "bernstein", "bspline"]), anything))  # fmt: skip
def test_curve_from_samples(pts, dx, basis):
    out = _call(Curve.from_samples, pts, dx, basis=basis, limit=CURVE_LIMIT)
    if isinstance(out, Curve):
        _check_curve(out, pts, dx)


csv_cell = st.one_of(st.floats(-1.0, 1.0).map(lambda v: f"{v:.6g}"), st.sampled_from(["nan", "inf", "", "x", "1e400"]))
csv_text = st.one_of(
    st.lists(st.lists(csv_cell, min_size=1, max_size=5).map(",".join), max_size=30).map("\n".join),
    st.builds(lambda head, rows: head + "\n" + "\n".join(rows), st.sampled_from(["t,x,y,z", "x,y,z", "x,x,y", "a,b"]),
              st.lists(st.lists(csv_cell, min_size=3, max_size=4).map(",".join), max_size=30)),  # fmt: skip
    st.binary(max_size=200).map(lambda b: b.decode("latin-1")),
)


@FUZZ
@given(csv_text, st.booleans())
def test_load_demonstration_and_curve_from_csv(tmp_path_factory, text, broken_utf8):
    path = tmp_path_factory.mktemp("csv") / "demo.csv"
    data = text.encode("utf-8") + (b"\xff\xfe" if broken_utf8 else b"")
    path.write_bytes(data)
    demo = _call(load_demonstration, path)
    if not isinstance(demo, VFError):
        assert np.isfinite(demo.points).all() and len(demo.points) >= 2
    curve = _call(Curve.from_csv, path, limit=CURVE_LIMIT)
    assert isinstance(curve, (Curve, VFError))


updater_options = st.dictionaries(st.sampled_from(["dt", "horizon", "tolerance", "max_iterations", "stiffness",
                                                   "damping", "preset", "solver", "x_prediction", "cap", "bogus"]),
                                  anything, max_size=3)  # fmt: skip


@FUZZ
@given(st.sampled_from(available_updaters()), updater_options, st.lists(anything, min_size=2, max_size=2))
def test_make_updater_and_update(name, options, xs):
    upd = _call(make_updater, name, **options)
    if isinstance(upd, VFError):
        return
    curve = _ARC
    state = _call(upd.reset, curve, 0.1)
    assert isinstance(state, PhaseState)
    for x in xs:
        out = _call(upd.update, x, np.zeros(3))
        if isinstance(out, PhaseState):
            assert 0.0 <= out.s <= curve.length and np.isfinite([out.sdot, out.sddot]).all()


_ARC = vf_envs.curves.library.arc()
env_kwargs = st.dictionaries(
    st.sampled_from(["updater", "physics_dt", "control_dt", "agent_dt", "action_mode", "hand_reach", "max_force",
                     "reference", "reference_cutoff", "sensor_noise", "observe_phase", "record", "curve",
                     "tracking_weight", "workspace_radius", "updater_kwargs", "camera", "task", "gains"]),
    st.one_of(anything, st.sampled_from(["gn", "lqt", "gc", "relative", "static", "hand", "force", "arc"])),
    max_size=3,
)  # fmt: skip


@FUZZ
@given(st.sampled_from(vf_envs.ENV_IDS), env_kwargs)
def test_gym_make_kwargs(env_id, kwargs):
    env = _call(gym.make, env_id, **kwargs)
    if isinstance(env, VFError):
        return
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    env.close()


@pytest.fixture(scope="module")
def stepping_env():
    env = gym.make("vf_envs/TargetFollowing-v1", updater="gn")
    env.reset(seed=0)
    return env


actions = st.one_of(hnp.arrays(st.sampled_from([np.float64, np.float32]), st.integers(0, 4),
                               elements=st.one_of(st.floats(-5.0, 5.0, width=32), special.map(np.float32))),
                    hnp.arrays(np.int64, st.integers(0, 4), elements=st.integers(-3, 3)), anything)  # fmt: skip


@FUZZ
@given(actions)
def test_env_step(stepping_env, action):
    out = _call(stepping_env.step, action)
    if isinstance(out, VFError):
        if "reset()" in str(out):  # the episode had ended with a failure: start another
            stepping_env.reset(seed=1)
        return
    obs, reward, terminated, truncated, info = out
    assert np.isfinite(obs).all() and np.isfinite(reward)
    if terminated or truncated:
        stepping_env.reset(seed=1)


@FUZZ
@given(anything, st.one_of(st.integers(-3, 30), anything), st.one_of(st.integers(-1, 8), anything))
def test_sample_population(seed, n, n_novice):
    out = _call(sample_population, seed, n=n, n_novice=n_novice)
    if not isinstance(out, VFError):
        assert len(out) == n and sum(u.expertise == "novice" for u in out) == n_novice


class _Reached(Exception):
    """Raised instead of running the sweep: the arguments were accepted."""


flags = st.lists(st.one_of(
    st.sampled_from(["--protocol", "--seed", "--out", "--workers", "--updaters", "--operator", "--admittance-form",
                     "--curves", "--lqt-x-prediction", "--sensor-noise", "--reaching-goal", "--tasks", "--users",
                     "--duration", "--no-figures", "--no-progress", "--bogus"]),
    st.sampled_from(["paper", "quick", "0", "-5", "2", "1e9", "inf", "nan", "gn,lqt", "", "static", "hold", "off",
                     "osculating", "juggling", "scripted", "both", "x" * 300]),
), max_size=6)  # fmt: skip


@FUZZ
@given(flags)
def test_vf_report_argument_parsing(monkeypatch, tmp_path_factory, capsys, argv):
    def reached(*args, **kwargs):
        raise _Reached

    monkeypatch.setattr(cli, "run_sweep", reached)
    out = str(tmp_path_factory.mktemp("report"))
    # Whatever follows --out is replaced by a temporary directory: the sweep must not write where the test runs.
    argv = [out if k > 0 and argv[k - 1] == "--out" else a for k, a in enumerate(argv)]
    try:
        code = cli.main([*argv, "--out", out] if "--out" not in argv else argv)
    except _Reached:
        return
    except SystemExit as exc:  # argparse: a usage error
        code = exc.code
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert code == 2 and len(err) == 1 and "error" in err[0], err
