"""The environments' ``curve=`` argument and ``library.resolve_curve``.

What is tested:

* Without ``curve=``, the tasks use the shipped demonstrated curves
  (``demonstrated_arc`` for center reaching, ``demonstrated_monitor_path``
  for target following), not the exact shapes.
* ``curve=`` takes a Curve (that very object), a library name, a ``str``
  or ``pathlib.Path`` to a curve saved by ``Curve.save`` (the same curve to
  the bit) and a demonstration CSV (fitted as ``Curve.from_demonstration``
  would); each env then resets and steps.
* Anything else -- a name that is neither a curve nor a file, a damaged
  ``.npz``, an int -- raises ``VFError``, through ``gym.make`` and from
  ``resolve_curve`` directly.
"""

from __future__ import annotations

import functools
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401  (registers the env ids)
from vf_envs import VFError
from vf_envs.curves import Curve, library, load_demonstration
from vf_envs.curves.library import resolve_curve

REACHING, FOLLOWING = "vf_envs/CenterReaching-v1", "vf_envs/TargetFollowing-v1"
SPACING = 0.005


@functools.cache
def _small_arc() -> Curve:
    """A 8 cm arc about the default centre: a curve that is none of the defaults."""
    return library.arc(radius=0.08)


def _make(env_id: str = REACHING, **kwargs) -> gym.Env:
    return gym.make(env_id, updater="gn", **kwargs)


def _run_a_few_steps(env: gym.Env, n: int = 5) -> None:
    """Reset and ``n`` steps with the hand at rest: finite observations, no failure."""
    obs, _ = env.reset(seed=0)
    assert np.isfinite(obs).all()
    for _ in range(n):
        obs, reward, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
        assert np.isfinite(obs).all() and np.isfinite(reward)
        assert not terminated, info.get("failure")
    env.close()


def _same_curve(a: Curve, b: Curve) -> bool:
    """Bit-identical positions and first two derivatives on a fine grid (and the same length)."""
    if a.length != b.length:
        return False
    s = np.linspace(0.0, a.length, 301)
    return all(np.array_equal(x, y) for x, y in zip(a.evaluate(s), b.evaluate(s)))


def _write_noisy_arc_csv(path: Path, seed: int = 0) -> Path:
    """A 2 s recording of a 10 cm half circle at 1 kHz with 0.2 mm noise, as columns t,x,y,z."""
    rng = np.random.default_rng(seed)
    t = np.arange(2000) * 1e-3
    theta = np.pi * (t / t[-1] - 0.5)
    points = np.c_[0.5 + 0.1 * np.cos(theta), 0.1 * np.sin(theta), np.full_like(t, 0.3)]
    points += rng.normal(0.0, 2e-4, points.shape)
    np.savetxt(path, np.c_[t, points], delimiter=",", header="t,x,y,z", comments="", fmt="%.17g")
    return path


def _saved_curve(tmp_path: Path) -> Path:
    path = tmp_path / "my_arc.npz"
    _small_arc().save(path)
    return path


# ------------------------------------------------------------------ defaults
@pytest.mark.parametrize(("env_id", "name"), [(REACHING, "demonstrated_arc"), (FOLLOWING, "demonstrated_monitor_path")])
def test_default_curve_is_the_shipped_demonstration(env_id, name):
    env = _make(env_id)
    curve = env.unwrapped.curve
    shipped = library.make_curve(name)
    assert curve.length == shipped.length
    assert _same_curve(curve, shipped)
    exact = library.DEMONSTRATED[name][1]
    assert curve.source.startswith(f"vf-demo shape={exact} ")  # a recording of the shape, not the shape
    _run_a_few_steps(env)


# ------------------------------------------------------------------ accepted
def test_curve_object_is_used_as_given():
    curve = _small_arc()
    env = _make(curve=curve)
    assert env.unwrapped.curve is curve
    _run_a_few_steps(env)


@pytest.mark.parametrize("name", ["arc", "demonstrated_arc"])
def test_library_name(name):
    env = _make(curve=name)
    assert _same_curve(env.unwrapped.curve, library.make_curve(name))
    _run_a_few_steps(env)


@pytest.mark.parametrize("as_type", [str, Path], ids=["str", "Path"])
def test_saved_curve_file(tmp_path, as_type):
    path = _saved_curve(tmp_path)
    env = _make(curve=as_type(path))
    curve = env.unwrapped.curve
    assert curve is not _small_arc()
    assert _same_curve(curve, _small_arc()) and _same_curve(curve, Curve.load(path))
    assert curve.fit_report == _small_arc().fit_report
    _run_a_few_steps(env)


def test_demonstration_csv_is_fitted(tmp_path):
    path = _write_noisy_arc_csv(tmp_path / "my_demo.csv")
    demo = load_demonstration(path)
    assert demo.times is not None and len(demo) == 2000
    env = _make(curve=str(path))
    curve = env.unwrapped.curve
    assert curve.fit_report.data == "recording"
    assert _same_curve(curve, Curve.from_demonstration(demo, SPACING))
    assert curve.length == pytest.approx(np.pi * 0.1, rel=0.03)
    _run_a_few_steps(env)


def test_resolve_curve_accepts_the_same(tmp_path):
    curve = _small_arc()
    assert resolve_curve(curve) is curve
    assert _same_curve(resolve_curve("demonstrated_arc"), library.make_curve("demonstrated_arc"))
    saved = _saved_curve(tmp_path)
    assert _same_curve(resolve_curve(saved), curve) and _same_curve(resolve_curve(str(saved)), curve)
    csv = _write_noisy_arc_csv(tmp_path / "demo.csv", seed=1)
    assert _same_curve(resolve_curve(csv), Curve.from_demonstration(load_demonstration(csv), SPACING))
    coarse = resolve_curve(csv, spacing=0.01)
    assert coarse.spacing == 0.01 and _same_curve(coarse, Curve.from_demonstration(load_demonstration(csv), 0.01))


# ------------------------------------------------------------------ refused
def _garbage(tmp_path: Path) -> Path:
    path = tmp_path / "garbage.npz"
    path.write_bytes(b"this is not a zip archive\n" * 20)
    return path


def _truncated(tmp_path: Path) -> Path:
    data = _saved_curve(tmp_path).read_bytes()
    path = tmp_path / "truncated.npz"
    path.write_bytes(data[: len(data) // 2])
    return path


def _inconsistent(tmp_path: Path) -> Path:
    """A readable saved-curve archive whose control points do not match its breaks."""
    with np.load(_saved_curve(tmp_path), allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["control_points"] = arrays["control_points"][:-1]
    path = tmp_path / "inconsistent.npz"
    np.savez(path, **arrays)
    return path


DAMAGED = [_garbage, _truncated, _inconsistent]


@pytest.mark.parametrize("use_env", [False, True], ids=["resolve_curve", "gym.make"])
def test_unknown_name_lists_the_curves(tmp_path, monkeypatch, use_env):
    monkeypatch.chdir(tmp_path)  # the name is no file here either
    with pytest.raises(VFError, match="no_such_curve") as excinfo:
        _make(curve="no_such_curve") if use_env else resolve_curve("no_such_curve")
    message = str(excinfo.value)
    assert all(name in message for name in library.available_curves()), message


@pytest.mark.parametrize("use_env", [False, True], ids=["resolve_curve", "gym.make"])
@pytest.mark.parametrize("damage", DAMAGED, ids=lambda f: f.__name__.strip("_"))
def test_damaged_npz(tmp_path, damage, use_env):
    path = damage(tmp_path)
    with pytest.raises(VFError) as excinfo:
        _make(curve=path) if use_env else resolve_curve(path)
    assert path.name in str(excinfo.value)


@pytest.mark.parametrize("use_env", [False, True], ids=["resolve_curve", "gym.make"])
@pytest.mark.parametrize("spec", [3, 0.31, b"arc", ["arc"]], ids=repr)
def test_not_a_curve_specification(spec, use_env):
    with pytest.raises(VFError, match="curve must be"):
        _make(curve=spec) if use_env else resolve_curve(spec)
