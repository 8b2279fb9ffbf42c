"""Kinesthetic teaching in simulation: the time law, the recordings, ``vf-demo`` and the shipped curves.

What is tested:

* ``TeachingTask``'s time law on the exact arc: it starts at the curve's
  start and ends at its end, never runs backwards along the curve (target
  positions mapped back to s with ``curve.closest``), stands still during
  the pause, and covers the curve at ``mean_speed`` on average while
  moving; bad arguments and a missing curve raise ``VFError``.
* ``record_demonstration`` on the exact arc at a fast setting: 1 kHz time
  stamps over the whole session, a path that starts at the arc's start and
  stays near it, reproducible per seed; ``teach`` fits that recording.
* The ``vf-demo`` command line, called in-process: the files it writes are
  read back, bad arguments give exit status 2 and one line on stderr.
* ``record_interactive`` without a display must raise ``VFError``.
* The shipped demonstrated curves of ``library.DEMONSTRATED``.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from baselines import demonstration
from baselines.demonstration import record_demonstration, teach
from vf_envs import VFError
from vf_envs.curves import Curve, Demonstration, library, load_demonstration
from vf_envs.curves.synthetic import demonstration_progress
from vf_envs.envs.tasks import TeachingTask

ROOT = Path(__file__).resolve().parents[2]

#: The fast setting of the recording tests (a 4.6 s session on the 0.31 m arc).
FAST = {"mean_speed": 0.1, "pause": 0.5}


@functools.cache
def _arc() -> Curve:
    """The exact 10 cm arc (built once)."""
    return library.arc()


@functools.cache
def _recording(seed: int = 0, **options) -> Demonstration:
    """A scripted user's demonstration of the exact arc at the fast setting (cached per seed)."""
    return record_demonstration("arc", seed=seed, **{**FAST, **options})


def _phases(curve: Curve, points: np.ndarray) -> np.ndarray:
    """Arc-length phase of the nearest curve point of each of ``points``."""
    return np.array([curve.closest(p).s for p in points])


def _distances(curve: Curve, points: np.ndarray) -> np.ndarray:
    """Distance of each of ``points`` from ``curve``."""
    return np.array([curve.closest(p).distance for p in points])


# ------------------------------------------------------------- TeachingTask
TASKS = [
    pytest.param(TeachingTask(**FAST), id="fast"),
    pytest.param(TeachingTask(), id="default"),
    pytest.param(TeachingTask(mean_speed=0.08, pause=0.3, pause_at=0.7, ripple=0.0, settle=0.4), id="late-pause-no-ripple"),
]


def _time_law(task: TeachingTask, curve: Curve, dt: float = 0.002) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, target positions, their phases) on a fine grid that holds the pause and the arrival."""
    moving = task.moving_time(curve)
    stop = task.pause_at * moving
    marks = [stop, stop + task.pause, moving + task.pause, task.total_time(curve)]
    times = np.union1d(np.arange(0.0, task.total_time(curve), dt), marks)
    targets = np.array([task.target(curve, t) for t in times])
    return times, targets, _phases(curve, targets)


@pytest.mark.parametrize("task", TASKS)
def test_time_law_runs_from_the_start_to_the_end_and_never_backwards(task):
    arc = _arc()
    np.testing.assert_allclose(task.target(arc, 0.0), arc.position(0.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(task.target(arc, task.total_time(arc)), arc.position(arc.length), rtol=0, atol=1e-12)
    np.testing.assert_allclose(task.target(arc, -1.0), arc.position(0.0), rtol=0, atol=1e-12)  # before the session
    times, targets, s = _time_law(task, arc)
    assert np.linalg.norm(targets - arc.position(s), axis=1).max() < 1e-9  # every target lies on the curve
    assert np.diff(s).min() >= -1e-12, f"the target runs backwards at t = {times[np.argmin(np.diff(s))]:.3f} s"
    assert s[-1] == pytest.approx(arc.length, abs=1e-9)


@pytest.mark.parametrize("task", TASKS)
def test_time_law_stands_still_during_the_pause_and_moves_around_it(task):
    arc = _arc()
    moving = task.moving_time(arc)
    stop = task.pause_at * moving
    during = np.linspace(stop, stop + task.pause, 41)[:-1]
    held = np.array([task.target(arc, t) for t in during])
    assert np.array_equal(held, np.broadcast_to(held[0], held.shape)), "the target moves during the pause"
    s_stop = arc.closest(held[0]).s
    # The pause comes after the fraction pause_at of the moving time of the person-like profile.
    expected = float(demonstration_progress(np.array([task.pause_at]), task.ripple)[0]) * arc.length
    assert s_stop == pytest.approx(expected, rel=1e-4)
    before = arc.closest(task.target(arc, stop - 0.05 * moving)).s
    after = arc.closest(task.target(arc, stop + task.pause + 0.05 * moving)).s
    assert before < s_stop - 1e-4 and after > s_stop + 1e-4, "the target does not move just before or after the pause"


@pytest.mark.parametrize("task", TASKS)
def test_time_law_moves_at_the_mean_speed(task):
    arc = _arc()
    assert task.moving_time(arc) == pytest.approx(arc.length / task.mean_speed, rel=1e-12)
    assert task.total_time(arc) == pytest.approx(task.moving_time(arc) + task.pause + task.settle, rel=1e-12)
    times, _, s = _time_law(task, arc)
    arrival = times[np.argmax(s >= arc.length - 1e-8)]  # first instant at the end
    assert arrival == pytest.approx(task.moving_time(arc) + task.pause, rel=0.01)
    assert arc.length / (arrival - task.pause) == pytest.approx(task.mean_speed, rel=0.01)
    assert np.all(np.abs(s[times >= arrival] - arc.length) < 1e-8)  # then it rests at the end


@pytest.mark.parametrize(
    "kwargs",
    [
        {"mean_speed": 0.0},
        {"mean_speed": -0.1},
        {"mean_speed": float("nan")},
        {"pause_at": 0.0},
        {"pause_at": 1.0},
        {"pause_at": 1.5},
        {"pause_at": -0.2},
        {"pause": -0.5},
        {"pause": float("inf")},
        {"pause_at": "0.5"},
        {"pause_at": None},
        {"mean_speed": 1e9},  # the hand demonstrated 0.089 m of the 0.305 m arc and it "succeeded"
        {"mean_speed": 1e-9},  # a demonstration that never ends
        {"pause": 1e9},
        {"settle": 1e9},
    ],
    ids=repr,
)
def test_teaching_task_bad_arguments(kwargs):
    with pytest.raises(VFError):
        TeachingTask(**kwargs)


def test_teaching_task_needs_a_curve():
    with pytest.raises(VFError, match="curve="):
        TeachingTask().default_curve()


# ------------------------------------------------------- record_demonstration
def test_recording_is_a_1khz_path_over_the_whole_session():
    demo, arc = _recording(), _arc()
    assert isinstance(demo, Demonstration) and demo.points.shape == (len(demo), 3) and demo.times is not None
    np.testing.assert_allclose(np.diff(demo.times), 0.001, rtol=0, atol=1e-9)
    total = TeachingTask(**FAST, settle=0.0).total_time(arc)  # record_demonstration stops as the point arrives
    assert demo.times[-1] - demo.times[0] == pytest.approx(total, abs=0.02)
    assert np.linalg.norm(demo.points[0] - arc.position(0.0)) < 1e-3
    assert np.isfinite(demo.points).all()


def test_recording_follows_the_arc_as_a_person_would():
    demo, arc = _recording(), _arc()
    d = _distances(arc, demo.points)
    assert d.max() < 0.03
    assert np.sqrt(np.mean(d**2)) < 0.015
    s = _phases(arc, demo.points)
    assert s[-1] == pytest.approx(arc.length, abs=0.005)  # the user got to the end
    assert d.max() > 1e-3  # a demonstration, not a replay of the exact shape


def test_recording_is_reproducible_per_seed():
    again = record_demonstration("arc", seed=0, **FAST)
    assert np.array_equal(again.points, _recording().points)
    assert np.array_equal(again.times, _recording().times)
    other = _recording(seed=1)
    assert other.points.shape == again.points.shape and not np.array_equal(other.points, again.points)


@pytest.mark.parametrize("user", [-1, 10, 1.5, True, "0"], ids=repr)
def test_recording_bad_user(user):
    with pytest.raises(VFError, match="user"):
        record_demonstration("arc", user=user, **FAST)


def test_teach_fits_the_recording():
    # The default setting (3 cm/s, 1 s pause): at the fast one the hand-robot loop's wobble alone makes the
    # recorded path some 15-25 % longer than the arc.
    demo, curve = teach("arc")
    assert isinstance(demo, Demonstration) and "shape=arc" in demo.source
    assert isinstance(curve, Curve)
    assert curve.fit_report.data == "recording"
    assert curve.length == pytest.approx(_arc().length, rel=0.2)
    s = np.linspace(0.0, curve.length, 201)
    assert np.array_equal(curve.position(s), Curve.from_demonstration(demo, 0.005).position(s))
    assert _distances(_arc(), curve.position(s)).max() < 0.03


# ------------------------------------------------------------------ vf-demo
def _cli(tmp_path, *extra: str) -> int:
    """Run ``vf-demo`` in-process on the exact arc (no pause, fast) writing into ``tmp_path``."""
    args = ["--shape", "arc", "--speed", "0.1", "--pause", "0", "--out", str(tmp_path), "--no-progress", *extra]
    return demonstration.main(args)


def test_cli_writes_a_demonstration_and_its_curve(tmp_path, capsys):
    assert _cli(tmp_path) == 0
    demo_path, curve_path = tmp_path / "arc_demonstration.npz", tmp_path / "arc_curve.npz"
    assert demo_path.is_file() and curve_path.is_file()
    demo, curve = load_demonstration(demo_path), Curve.load(curve_path)
    recorded = record_demonstration("arc", mean_speed=0.1, pause=0.0)
    assert np.array_equal(demo.points, recorded.points) and np.array_equal(demo.times, recorded.times)
    s = np.linspace(0.0, curve.length, 201)
    assert np.array_equal(curve.position(s), Curve.from_demonstration(recorded, 0.005).position(s))
    assert curve.fit_report.data == "recording"
    out = capsys.readouterr()
    assert str(curve_path) in out.out and out.err == ""


def test_cli_writes_csv(tmp_path):
    assert _cli(tmp_path, "--format", "csv") == 0
    demo = load_demonstration(tmp_path / "arc_demonstration.csv")
    assert demo.times is not None
    np.testing.assert_allclose(np.diff(demo.times), 0.001, rtol=0, atol=1e-9)
    assert np.array_equal(demo.points, record_demonstration("arc", mean_speed=0.1, pause=0.0).points)
    assert Curve.load(tmp_path / "arc_curve.npz").fit_report.data == "recording"


@pytest.mark.parametrize("name", ["../outside/x", "/abs/path", "..", "sub/x"])
def test_cli_writes_nothing_outside_out(tmp_path, capsys, name):
    out = tmp_path / "out"
    args = ["--shape", "arc", "--speed", "0.1", "--pause", "0", "--out", str(out), "--no-progress", "--name", name]
    assert demonstration.main(args) == 2
    err = capsys.readouterr().err
    assert "--name must be a file stem inside --out" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == []


@pytest.mark.parametrize("case", ["bad_shape", "negative_speed", "out_under_a_file"])
def test_cli_errors_are_one_line(tmp_path, capsys, case):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory\n")
    args = ["--shape", "arc", "--speed", "0.1", "--pause", "0", "--out", str(tmp_path / "out"), "--no-progress"]
    if case == "bad_shape":
        args[1] = "no_such_shape"
    elif case == "negative_speed":
        args[3] = "-1"
    else:
        args[7] = str(blocker / "out")
    assert demonstration.main(args) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("vf-demo:"), err
    assert "Traceback" not in err
    assert blocker.read_text() == "not a directory\n"


# ---------------------------------------------------- --recording: a robot's own file
RECORDING = Path(__file__).resolve().parents[1] / "data" / "panda_comanipulation" / "symbol_17.mat"


def test_cli_fits_a_recording_of_ones_own_robot(tmp_path, capsys):
    out = tmp_path / "out"
    assert demonstration.main(["--recording", str(RECORDING), "--index", "4", "--field", "pos", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["symbol_17_curve.npz", "symbol_17_fit.png"]
    curve = Curve.load(out / "symbol_17_curve.npz")
    expected = Curve.from_demonstration(load_demonstration(RECORDING, index=4), 0.005)
    assert curve.length == expected.length
    assert (out / "symbol_17_fit.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "symbol_data(5)" in printed and "read transposed" in printed and str(out / "symbol_17_curve.npz") in printed


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ([], "holds 6 recordings"),
        (["--index", "2", "--spacing", "0.0015"], "--no-strict"),
        (["--index", "0", "--field", "nope"], "no numeric variable or struct field 'nope'"),
        (["--index", "0", "--interactive"], "pass one of them"),
    ],
    ids=["no-index", "refused-fit", "bad-field", "interactive"],
)
def test_cli_recording_errors_are_one_line(tmp_path, capsys, extra, message):
    assert demonstration.main(["--recording", str(RECORDING), "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not (tmp_path / "out").exists()


def test_cli_recording_options_need_a_recording(tmp_path, capsys):
    assert demonstration.main(["--shape", "arc", "--field", "pos", "--out", str(tmp_path)]) == 2
    assert "apply to --recording" in capsys.readouterr().err


def test_cli_keeps_a_refused_fit_with_no_strict(tmp_path, capsys):
    args = ["--recording", str(RECORDING), "--index", "2", "--spacing", "0.0015", "--no-strict", "--out", str(tmp_path)]
    assert demonstration.main(args) == 0
    assert "used anyway" in capsys.readouterr().err
    assert Curve.load(tmp_path / "symbol_17_curve.npz").fit_report.speed_error > 5e-3


# --------------------------------------------------------- record_interactive
_INTERACTIVE = textwrap.dedent(
    """
    from baselines.demonstration import record_interactive
    from vf_envs import VFError
    try:
        record_interactive("arc", duration=0.2)
    except VFError as exc:
        print("VFError:", exc)
    except Exception as exc:
        print("OTHER:", type(exc).__name__, exc)
    else:
        print("LAUNCHED")
    """
)


def test_interactive_without_a_display_raises_vferror(monkeypatch, tmp_path):
    # In a child interpreter: the failure being tested kills the process that makes the call. It runs in
    # tmp_path, where MuJoCo leaves its MUJOCO_LOG.TXT.
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("MUJOCO_GL", "egl")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    run = subprocess.run([sys.executable, "-c", _INTERACTIVE], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    if "LAUNCHED" in run.stdout:
        pytest.skip("the viewer launched in this environment")
    assert run.returncode == 0, f"the process died (status {run.returncode}): {run.stderr.strip()[-300:]}"
    assert run.stdout.startswith("VFError:"), run.stdout
    assert "display" in run.stdout


# ---------------------------------------------------------- shipped curves
@pytest.mark.parametrize("name", list(library.DEMONSTRATED))
def test_shipped_curve_is_a_clean_demonstration_of_its_shape(name):
    curve = library.make_curve(name)
    assert isinstance(curve, Curve)
    assert curve.fit_report.data == "recording"
    assert np.isfinite(curve.length) and curve.length > 0
    assert np.isfinite(curve.segments.c0).all() and np.isfinite(curve.samples).all()
    s = np.linspace(0.0, curve.length, int(curve.length / 0.001) + 1)
    p, d1, d2 = curve.evaluate(s)
    assert np.isfinite(p).all() and np.isfinite(d1).all() and np.isfinite(d2).all()
    # |μ'| ≈ 1 (eq. 1) away from the ends; at the end of the path the robot curls as it stops (a 1 cm hook
    # the re-parametrisation cannot straighten), which fit_report.speed_error states.
    inner = (s > 0.005) & (s < curve.length - 0.005)
    np.testing.assert_allclose(np.linalg.norm(d1[inner], axis=1), 1.0, rtol=0, atol=0.01)
    assert np.max(np.abs(np.linalg.norm(d1, axis=1) - 1.0)) <= curve.fit_report.speed_error * (1 + 1e-9)
    exact = library.make_curve(library.DEMONSTRATED[name][1])
    assert _distances(exact, p[::2]).max() < 0.03
    assert _distances(curve, exact.position(np.linspace(0.0, exact.length, 501))).max() < 0.03  # all of it
    assert np.linalg.norm(p[0] - exact.position(0.0)) < 0.01  # the same direction


@pytest.mark.parametrize("name", list(library.DEMONSTRATED))
def test_shipped_curve_takes_no_arguments(name):
    with pytest.raises(VFError, match="no arguments"):
        library.make_curve(name, radius=0.2)


def test_available_curves_lists_exact_then_demonstrated():
    assert library.available_curves() == (*library.CURVES, *library.DEMONSTRATED)
    assert set(library.CURVES).isdisjoint(library.DEMONSTRATED)
    assert {shape for _, shape in library.DEMONSTRATED.values()} <= set(library.CURVES)
    with pytest.raises(VFError, match="demonstrated_arc"):
        library.make_curve("no_such_curve")


def test_a_demonstration_the_hand_cannot_keep_up_with_is_refused():
    """At 1 m/s along the 10 cm arc the simulated hand falls 18 cm behind: refused, not a demonstration of part of it."""
    with pytest.raises(VFError, match=r"ends .* cm from the end of the shape .*could not keep up at mean_speed=1.0"):
        record_demonstration("arc", mean_speed=1.0)
