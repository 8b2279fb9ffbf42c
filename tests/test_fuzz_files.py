"""Fuzzing the readers of files and the command lines, round two: a correct result or a VFError, never another exception.

Each entry point starts from a real file -- a :meth:`Curve.save` output, a policy directory of ``vf-train``, a grid
of ``vf-atlas``, a ``vf-train --config`` file -- or ``vf-demo``'s real argument list, and Hypothesis mutates it:
dtypes, shapes, NaN / inf / huge / negative values, missing and extra entries, the JSON fields, truncated and flipped
bytes, files that are not files. The conventions of tests/test_fuzz.py: :func:`_call` (a result or a VFError, within
``LIMIT`` seconds), ``VF_FUZZ_EXAMPLES``. Every entry point has a default-tier test of a few dozen examples (the
default tier grows by about 30 s in all) and a slow-tier one (``@pytest.mark.slow``) of ``EXAMPLES`` (2 000 unless
``VF_FUZZ_EXAMPLES`` says otherwise). The command lines must exit with 0 or 2 (a one-line error) and no traceback.
"""

import copy
import io
import json
import os
import shutil
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from tests.test_fuzz import LIMIT, _call, anything, special
from vf_envs import VFError
from vf_envs._io import NPZ_ERRORS
from vf_envs.curves import Curve, library

EXAMPLES = int(os.environ.get("VF_FUZZ_EXAMPLES", "2000"))
_SETTINGS = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                                           HealthCheck.data_too_large])  # fmt: skip
#: The slow tier: EXAMPLES each.
DEEP = settings(_SETTINGS, max_examples=EXAMPLES)


def quick(n):
    """The default tier: ``n`` examples (fewer if VF_FUZZ_EXAMPLES asks for fewer)."""
    return settings(_SETTINGS, max_examples=min(n, EXAMPLES))


# ------------------------------------------------------------ mutations of arrays and JSON
odd_dtypes = st.sampled_from(["float32", "float16", "int64", "int8", "uint8", "complex128", "bool", "<U4", "S3", "object",
                              "datetime64[s]"])  # fmt: skip
odd_values = st.one_of(special, st.sampled_from([1e300, -1e300, 5e-324, -1.0, 0.0, 2.0**53]))
reshapes = st.sampled_from(["T", "flat", "newaxis", "empty", "head1", "head2", "drop_last", "repeat", "scalar", "reverse",
                            "cols2", "cols4"])  # fmt: skip


def _reshape(a, how):
    a = np.asarray(a)
    if how == "T":
        return a.T
    if how == "flat":
        return a.reshape(-1)
    if how == "newaxis":
        return a[None]
    if how == "scalar":
        return a.reshape(-1)[:1].reshape(()) if a.size else np.float64(0.0)
    if a.ndim == 0:
        return a
    if how == "empty":
        return a[:0]
    if how == "head1":
        return a[:1]
    if how == "head2":
        return a[:2]
    if how == "drop_last":
        return a[:-1]
    if how == "repeat":
        return np.concatenate([a, a])
    if how == "reverse":
        return a[::-1]
    if a.ndim < 2:
        return a
    if how == "cols2":
        return a[..., :2]
    return np.concatenate([a, a[..., :1]], axis=-1)  # cols4


def _retype(a, dtype):
    a = np.asarray(a)
    if dtype == "object":
        return a.astype(object)
    if dtype == "datetime64[s]":
        return np.zeros(a.shape, dtype=dtype)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            return a.astype(dtype)
        except (TypeError, ValueError):  # text that is no number
            return np.zeros(a.shape, dtype=dtype)


def _set_value(a, where, value):
    a = np.array(a)
    if a.size == 0 or a.dtype.kind not in "fc":
        return a
    a.reshape(-1)[min(int(where * a.size), a.size - 1)] = value
    return a


def _scale(a, factor):
    a = np.asarray(a)
    if a.dtype.kind not in "fc":
        return a
    with np.errstate(all="ignore"):
        return a * factor


def array_mutation(keys):
    """A function of an array dict: one of its entries retyped, reshaped, given an odd value, scaled, deleted or added."""
    key = st.sampled_from(keys)
    return st.one_of(
        st.tuples(st.just("dtype"), key, odd_dtypes),
        st.tuples(st.just("shape"), key, reshapes),
        st.tuples(st.just("value"), key, st.floats(0.0, 1.0), odd_values),
        st.tuples(st.just("scale"), key, st.sampled_from([-1.0, 0.0, 1e-9, 1.0 + 1e-9, 1.001, 2.0, 1e9])),
        st.tuples(st.just("delete"), key),
        st.tuples(st.just("extra"), st.sampled_from(["extra", "meta2", *keys]),
                  st.sampled_from([np.zeros(3), np.array("x"), np.ones((2, 2), bool), np.arange(5)])),
    )  # fmt: skip


def _apply_array_mutation(arrays, m):
    kind, key = m[0], m[1]
    if kind == "delete":
        arrays.pop(key, None)
    elif kind == "extra":
        arrays[key] = m[2]
    elif key in arrays:
        arrays[key] = {"dtype": _retype, "shape": _reshape, "scale": _scale}[kind](arrays[key], m[2]) if kind != "value" \
            else _set_value(arrays[key], m[2], m[3])  # fmt: skip


json_value = st.one_of(anything, st.sampled_from([10**30, -(10**30), 2**63, "", "x" * 300, [], {}, [[]], None, True]),
                       st.lists(st.integers(-5, 5000), max_size=9))  # fmt: skip


def json_mutation(paths):
    """A function of a JSON object: a field (``a.b`` nested) set to an odd value, deleted, or a bogus one added."""
    path = st.sampled_from(paths)
    return st.one_of(st.tuples(st.just("set"), path, json_value), st.tuples(st.just("delete"), path),
                     st.tuples(st.just("set"), path.map(lambda p: p.rsplit(".", 1)[0] + ".bogus" if "." in p else "bogus"),
                               json_value))  # fmt: skip


def _apply_json_mutation(obj, m):
    *parents, last = m[1].split(".")
    for p in parents:
        if not isinstance(obj, dict) or not isinstance(obj.get(p), dict):
            return
        obj = obj[p]
    if m[0] == "delete":
        obj.pop(last, None)
    else:
        obj[last] = m[2]


#: Texts that are not the JSON expected: malformed, other types, nesting and integers beyond Python's limits (by name:
#: Hypothesis shows the name of a failing one, not 200 kB of brackets).
RAW_JSON = {"empty": "", "open": "{", "list": "[]", "null": "null", "number": "1", "string": '"x"',
            "duplicate": '{"a": 1, "a": 2}', "deep": "[" * 100_000 + "]" * 100_000, "deep_object": '{"a": ' * 50_000 + "1"
            + "}" * 50_000, "huge_int": '{"a": ' + "9" * 5000 + "}", "nan": "NaN", "infinity": '{"x": Infinity}',
            "bom": "\ufeff{}", "object": "{}", "surrogate": '"\\ud800"'}  # fmt: skip
raw_json = st.sampled_from(sorted(RAW_JSON))
#: Damage to a file's bytes: cut at a fraction of its length, one byte changed, garbage appended, emptied.
byte_damage = st.one_of(st.tuples(st.just("truncate"), st.floats(0.0, 1.0)),
                        st.tuples(st.just("flip"), st.floats(0.0, 1.0), st.integers(1, 255)),
                        st.tuples(st.just("append"), st.binary(min_size=1, max_size=50)),
                        st.tuples(st.just("empty")))  # fmt: skip


def _damage(data, m):
    if m[0] == "truncate":
        return data[: int(m[1] * len(data))]
    if m[0] == "flip":
        if not data:
            return data
        k = min(int(m[1] * len(data)), len(data) - 1)
        return data[:k] + bytes([data[k] ^ m[2]]) + data[k + 1 :]
    if m[0] == "append":
        return data + m[1]
    return b""


def _npz_bytes(arrays, compressed):
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        (np.savez_compressed if compressed else np.savez)(buf, **arrays)
    return buf.getvalue()


def _no_warnings(fn, *args, **kwargs):
    """_call(fn, ...) with warnings as errors: a reader that converts complex or text values silently is wrong too."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        warnings.filterwarnings("ignore", category=FutureWarning)
        return _call(fn, *args, **kwargs)


# ----------------------------------------------------------------------------- Curve.load
def _times_curve():
    t = np.linspace(0.0, np.pi, 300)
    pts = np.c_[0.1 * np.cos(t), 0.1 * np.sin(t), 0.01 * t]
    return Curve.from_points(pts, 0.005, times=np.linspace(0.0, 3.0, 300), source="fuzz")


def _saved(curve):
    with np.load(io.BytesIO(_save_bytes(curve)), allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def _save_bytes(curve):
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        curve.save(Path(d) / "c.npz")
        return (Path(d) / "c.npz").read_bytes()


#: Saved curves: the Bernstein arc, the demonstrated arc and path (a 200-function B-spline), one with sample times.
BASES = {name: _saved(make()) for name, make in (("arc", library.arc),
                                                 ("demonstrated_arc", lambda: library.resolve_curve("demonstrated_arc")),
                                                 ("demonstrated_monitor_path",
                                                  lambda: library.resolve_curve("demonstrated_monitor_path")),
                                                 ("timed", _times_curve))}  # fmt: skip
CURVE_KEYS = ["meta", "breaks", "control_points", "samples", "sample_s", "sample_times"]
META_PATHS = ["format", "version", "vf_envs", "spacing", "basis", "n_basis", "degree", "source", "fit_report",
              *(f"fit_report.{k}" for k in ("criterion", "basis", "n_basis", "degree", "data", "n_points", "noise",
                                            "residual_rms", "residual_max", "length_before", "length", "speed_error",
                                            "final_n_basis", "scores"))]  # fmt: skip

curve_edit = st.one_of(array_mutation(CURVE_KEYS), st.tuples(st.just("meta"), json_mutation(META_PATHS)),
                       st.tuples(st.just("meta_raw"), raw_json))  # fmt: skip
curve_file = {"base": st.sampled_from(sorted(BASES)), "edits": st.lists(curve_edit, max_size=3),
              "compressed": st.booleans(), "damage": st.lists(byte_damage, max_size=1)}


def _curve_file(base, edits, compressed, damage):
    arrays = dict(BASES[base])
    meta = json.loads(str(arrays["meta"][()]))
    for m in edits:
        if m[0] == "meta":
            meta = copy.deepcopy(meta)
            _apply_json_mutation(meta, m[1]) if isinstance(meta, dict) else None
            arrays["meta"] = np.array(json.dumps(meta, default=repr))  # complex numbers as text
        elif m[0] == "meta_raw":
            arrays["meta"] = np.array(RAW_JSON[m[1]])
        else:
            _apply_array_mutation(arrays, m)
    data = _npz_bytes(arrays, compressed)
    for d in damage:
        data = _damage(data, d)
    return arrays, data


def _check_loaded(curve, arrays, where):
    """A loaded curve: what the file holds, as reals, and a usable curve (geometry, report, a save that loads back)."""
    for key in ("breaks", "control_points", "samples", "sample_s", "sample_times"):
        if key in arrays:
            assert np.asarray(arrays[key]).dtype.kind in "iuf", f"{key} of dtype {arrays[key].dtype} was accepted"
    assert np.isfinite(curve.length) and curve.length > 0
    s = np.linspace(0.0, curve.length, 9)
    assert np.isfinite(curve.position(s)).all() and np.isfinite(curve.curvature(s)).all()
    assert np.isfinite(curve.fit_residual)
    str(curve.fit_report), repr(curve)  # noqa: B018 - a report that prints
    curve.save(where)
    again = Curve.load(where)
    assert np.array_equal(again.segments.breaks, curve.segments.breaks)
    assert np.array_equal(again.samples, curve.samples)


def _curve_load(tmp_path_factory, base, edits, compressed, damage):
    arrays, data = _curve_file(base, edits, compressed, damage)
    path = tmp_path_factory.mktemp("curve") / "curve.npz"
    path.write_bytes(data)
    out = _no_warnings(Curve.load, path)
    if isinstance(out, Curve):
        _check_loaded(out, arrays, path.with_name("again.npz"))
        if not edits and not damage:
            assert np.array_equal(out.segments.c0, np.asarray(BASES[base]["control_points"]))


def test_an_unchanged_saved_curve_loads_as_saved(tmp_path):
    for base in BASES:
        (tmp_path / f"{base}.npz").write_bytes(_npz_bytes(BASES[base], True))
        curve = Curve.load(tmp_path / f"{base}.npz")
        assert np.array_equal(curve.samples, BASES[base]["samples"])


@quick(80)
@given(**curve_file)
def test_curve_load(tmp_path_factory, base, edits, compressed, damage):
    _curve_load(tmp_path_factory, base, edits, compressed, damage)


@pytest.mark.slow
@DEEP
@given(**curve_file)
def test_curve_load_in_depth(tmp_path_factory, base, edits, compressed, damage):
    _curve_load(tmp_path_factory, base, edits, compressed, damage)


def _encrypted_flag(data):
    """The zip's central directory says its first member is encrypted (one bit: zipfile raises RuntimeError)."""
    k = data.index(b"PK\x01\x02") + 8
    return data[:k] + bytes([data[k] | 1]) + data[k + 1 :]


def _unknown_zip_version(data):
    """The central directory's first entry needs zip version 10.9 (zipfile raises NotImplementedError)."""
    k = data.index(b"PK\x01\x02") + 6
    return data[:k] + bytes([109]) + data[k + 1 :]


@pytest.mark.parametrize("make, match", [
    (lambda: _curve_file("arc", [("meta_raw", "deep")], True, [])[1], "unreadable curve metadata .RecursionError"),
    (lambda: _curve_file("arc", [], True, [("flip", 0.125, 2)])[1], "not a readable .npz file"),  # zlib.error
    (lambda: _encrypted_flag(_curve_file("arc", [], False, [])[1]), r"not a readable .npz file \(RuntimeError\)"),
    (lambda: _unknown_zip_version(_curve_file("arc", [], False, [])[1]), r"not a readable .npz file \(NotImplementedError"),
    (lambda: _curve_file("arc", [("dtype", "control_points", "complex128")], False, [])[1], "holds complex128 values"),
    (lambda: _curve_file("arc", [("dtype", "breaks", "<U4")], False, [])[1], "holds <U4 values"),
    (lambda: _curve_file("arc", [("value", "control_points", 0.0, 1e300)], False, [])[1], r"1e\+300 m, beyond the 1e\+06"),
    (lambda: _curve_file("demonstrated_monitor_path", [("value", "breaks", 1.0, 1e300)], False, [])[1],
     r"1e\+300 m, beyond the 1e\+06"),
    (lambda: _curve_file("arc", [("dtype", "control_points", "int64"), ("dtype", "samples", "int64")], False, [])[1],
     r"its speed \|μ'\(s\)\| spans \[0, 0\], outside the \[0.1, 10\] of an arc-length parametrisation"),
    (lambda: _curve_file("arc", [("meta", ("set", "fit_report.residual_max", "abc"))], False, [])[1],
     "fit_report.residual_max must be a finite number or NaN, got abc"),
    (lambda: _curve_file("arc", [("meta", ("set", "fit_report.scores", [["bspline", float("inf"), 1.0]]))], False, [])[1],
     "damaged curve file .cannot convert float infinity"),
])  # fmt: skip
def test_found_by_the_fuzzer_a_damaged_curve_file_is_one_vferror(tmp_path, make, match):
    """Each was a traceback (RecursionError, zlib.error, RuntimeError, NotImplementedError, ValueError, OverflowError),
    a ComplexWarning, or a loaded curve of NaN curvature."""  # noqa: D205
    (tmp_path / "curve.npz").write_bytes(make())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(VFError, match=match) as info:
            Curve.load(tmp_path / "curve.npz")
    assert "\n" not in str(info.value)


def test_found_by_the_fuzzer_a_curve_without_a_noise_estimate_loads_with_a_report_that_prints(tmp_path):
    """NaN (not measured) is saved as JSON null; it came back as None, and printing the fit report raised TypeError."""
    arc = library.arc()
    curve = Curve(arc.segments, arc.samples, arc.sample_s, arc.spacing, arc.basis, arc.n_basis, arc.degree)
    assert np.isnan(curve.fit_report.noise)
    curve.save(tmp_path / "c.npz")
    again = Curve.load(tmp_path / "c.npz")
    assert np.isnan(again.fit_report.noise) and "noise nan mm" in str(again.fit_report)


# --------------------------------------------------------------------------- load_operator(path=...)
torch = pytest.importorskip("torch")

from baselines import load_operator  # noqa: E402
from baselines.ppo import shipped_policy_dir  # noqa: E402

POLICIES = ("target_following", "center_reaching")
CONFIG_PATHS = ["task", "agent_dt", "max_force", "policy", "policy.format", "policy.obs_dim", "policy.act_dim", "ppo",
                "ppo.net_arch", "ppo.log_std_init", "ppo.use_sde", "observation", "observation.delay",
                "observation.position_noise", "observation.subgoal_period", "observation.efference_copy", "costs",
                "costs.tracking_weight", "costs.jerk_scale", "costs.failure_penalty", "human_loop",
                "human_loop.population", "human_loop.population_seed", "human_loop.population_size", "calibration"]  # fmt: skip
NORMALIZATION_KEYS = ["obs_mean", "obs_var", "obs_count", "epsilon", "clip_obs", "norm_obs", "norm_reward", "gamma"]
arch_values = st.sampled_from([[64], [64, 64, 64], [8], [4096] * 2, [0], [-1], [64.0, 64], [True], "64", []])
weight_edit = st.one_of(
    st.tuples(st.just("nan"), st.integers(0, 20), odd_values),
    st.tuples(st.just("dtype"), st.integers(0, 20), st.sampled_from(["float64", "float16", "int64", "bool", "bfloat16",
                                                                     "complex64"])),
    st.tuples(st.just("shape"), st.integers(0, 20), st.sampled_from(["T", "flat", "head1", "newaxis", "empty"])),
    st.tuples(st.just("delete"), st.integers(0, 20)),
    st.tuples(st.just("extra"), st.sampled_from(["extra", "mlp_extractor.policy_net.4.weight"])),
    st.tuples(st.just("not_a_tensor"), st.integers(0, 20), st.sampled_from([1, "x", None, [1.0, 2.0], {"a": 1}])),
    st.tuples(st.just("whole"), st.sampled_from([[], 1, "weights", None, (1, 2)])),
)  # fmt: skip
policy_edit = st.one_of(
    st.tuples(st.just("config"), json_mutation(CONFIG_PATHS)),
    st.tuples(st.just("config"), st.tuples(st.just("set"), st.just("ppo.net_arch"), arch_values)),
    st.tuples(st.just("config_raw"), st.one_of(raw_json, st.just("latin-1"))),
    st.tuples(st.just("normalization"), array_mutation(NORMALIZATION_KEYS)),
    st.tuples(st.just("weights"), weight_edit),
    st.tuples(st.just("bytes"), st.sampled_from(["config.json", "policy.pt", "normalization.npz"]), byte_damage),
    st.tuples(st.just("not_a_file"), st.sampled_from(["config.json", "policy.pt", "normalization.npz"]),
              st.sampled_from(["missing", "directory", "fifo", "symlink_loop"])),
)  # fmt: skip
policy_args = {"base": st.sampled_from(POLICIES), "edits": st.lists(policy_edit, max_size=3),
               "seed": st.one_of(st.just(0), st.integers(-3, 2**64), st.none(), anything)}  # fmt: skip


def _edit_weights(path, m):
    state = torch.load(path, weights_only=True)
    names = list(state)
    kind = m[0]
    if kind == "whole":
        state = m[1]
    elif kind == "extra":
        state[m[1]] = torch.zeros(3)
    else:
        name = names[m[1] % len(names)]
        t = state[name]
        if kind == "nan":
            t = t.clone()
            t.view(-1)[0] = m[2]
        elif kind == "dtype":
            t = t.to(getattr(torch, m[2]))
        elif kind == "shape":
            t = torch.from_numpy(np.ascontiguousarray(_reshape(t.numpy(), m[2])))
        elif kind == "not_a_tensor":
            t = m[2]
        if kind == "delete":
            del state[name]
        else:
            state[name] = t
    torch.save(state, path)


def _policy_dir(root, base, edits):
    """A copy of a shipped policy with ``edits``; the mutated config.json (or None if it is not JSON any more)."""
    d = root / "policy"
    shutil.copytree(shipped_policy_dir(base), d)
    for m in edits:
        if m[0] == "config" and (d / "config.json").is_file():
            try:
                meta = json.loads((d / "config.json").read_text())
            except (ValueError, RecursionError):
                continue
            if isinstance(meta, dict):
                _apply_json_mutation(meta, m[1])
                (d / "config.json").write_text(json.dumps(meta, default=repr))
        elif m[0] == "config_raw" and (d / "config.json").is_file():
            (d / "config.json").write_bytes(b"{\"task\": \"\xe9\"}" if m[1] == "latin-1" else RAW_JSON[m[1]].encode())
        elif m[0] == "normalization" and (d / "normalization.npz").is_file():
            try:
                with np.load(d / "normalization.npz", allow_pickle=False) as data:
                    arrays = {k: data[k] for k in data.files}
            except NPZ_ERRORS:
                continue
            _apply_array_mutation(arrays, m[1])
            (d / "normalization.npz").write_bytes(_npz_bytes(arrays, False))
        elif m[0] == "weights" and (d / "policy.pt").is_file():
            try:
                _edit_weights(d / "policy.pt", m[1])
            except Exception:  # noqa: BLE001 - already damaged beyond torch.load: leave it so
                continue
        elif m[0] == "bytes" and (d / m[1]).is_file():
            (d / m[1]).write_bytes(_damage((d / m[1]).read_bytes(), m[2]))
        elif m[0] == "not_a_file":
            target = d / m[1]
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            elif target.exists() or target.is_symlink():
                target.unlink()
            if m[2] == "directory":
                target.mkdir()
            elif m[2] == "fifo":
                os.mkfifo(target)
            elif m[2] == "symlink_loop":
                target.symlink_to(target)
    return d


def _load_operator(root, base, edits, seed):
    d = _policy_dir(root, base, edits)
    op = _call(load_operator, path=d, seed=seed)
    if isinstance(op, VFError):
        assert "\n" not in str(op) and len(str(op)) < 1000, str(op)
        return
    assert isinstance(seed, int) and seed >= 0 or seed is None
    obs = np.zeros(op.meta["policy"]["obs_dim"])
    action, _ = _call(op.predict, obs)
    assert action.shape == (3,) and np.isfinite(action).all() and np.abs(action).max() <= 1.0


@quick(40)
@given(**policy_args)
def test_load_operator_from_a_damaged_policy_directory(tmp_path_factory, base, edits, seed):
    _load_operator(tmp_path_factory.mktemp("op"), base, edits, seed)


@pytest.mark.slow
@DEEP
@given(**policy_args)
def test_load_operator_from_a_damaged_policy_directory_in_depth(tmp_path_factory, base, edits, seed):
    _load_operator(tmp_path_factory.mktemp("op"), base, edits, seed)


def test_found_by_the_fuzzer_a_log_std_that_underflows_is_one_vferror(tmp_path):
    """A policy whose log_std held -1e12 loaded and failed at the first predict (torch: Normal's scale not > 0)."""
    d = tmp_path / "direct"
    shutil.copytree(shipped_policy_dir("target_following"), d)
    state = torch.load(d / "policy.pt", weights_only=True)
    state["log_std"] = torch.full_like(state["log_std"], -1e12)
    torch.save(state, d / "policy.pt")
    with pytest.raises(VFError, match="log_std must lie in"):
        load_operator(path=d, seed=0)


# ------------------------------------------------------------------------------- vf-atlas --grid
from baselines.experiments.atlas import AXES, MAX_GRID_BYTES, RENAMED_AXES, load_grid  # noqa: E402

axis_name = st.one_of(st.sampled_from([*AXES, *RENAMED_AXES]), st.sampled_from(["", "bogus", "axes", "Curve", "curve "]))
axis_value = st.one_of(st.sampled_from(sorted({v for _, values in AXES.values() for v in values})),
                       st.sampled_from(["", "bogus", "Static", " static"]), anything)  # fmt: skip
grid = st.dictionaries(axis_name, st.one_of(st.lists(axis_value, max_size=4), axis_value), max_size=5)
#: Grid texts no serializer writes: YAML aliases (an alias bomb), tags, duplicate keys, documents, odd scalars.
RAW_GRIDS = {
    "alias_bomb": "a: &a [x, x]\nb: &b [*a, *a]\nc: &c [*b, *b]\nd: [*c, *c]\n",
    "alias": "admittance_form: &v [relative]\nsafety: *v\n",
    "python_tag": "admittance_form: !!python/object/apply:os.system ['true']\n",
    "binary_tag": "admittance_form: !!binary aGVsbG8=\n",
    "set_tag": "admittance_form: !!set {relative: null}\n",
    "duplicate": "admittance_form: [relative]\nadmittance_form: [static]\n",
    "duplicate_json": '{"admittance_form": ["relative"], "admittance_form": ["static"]}',
    "two_documents": "admittance_form: [relative]\n---\nsafety: [off]\n",
    "huge_int": "admittance_form: [" + "9" * 5000 + "]\n",
    "deep": "[" * 5000 + "]" * 5000,
    "deep_json": "[" * 100_000 + "]" * 100_000,
    "tab": "admittance_form:\n\t- relative\n",
    "bool_key": "true: [relative]\n",
    "null_key": "~: [relative]\n",
    "list_key": "? [a, b]\n: [relative]\n",
    "merge": "base: &b {x: 1}\nadmittance_form:\n  <<: *b\n",
    "nan": "admittance_form: [.nan]\n",
    "timestamp": "admittance_form: [2001-12-14t21:59:43.10-05:00]\n",
    "too_big": "admittance_form: [relative]\n#" + "x" * MAX_GRID_BYTES,
    "empty": "",
    "nul": "admittance_form: [relative\x00]\n",
    "bom": "\ufeff{\"admittance_form\": [\"relative\"]}",
}  # fmt: skip
#: Grids of known axes and values (some repeated, some under the former name).
valid_grid = st.lists(st.sampled_from([*AXES, *RENAMED_AXES]), min_size=1, max_size=4, unique=True).flatmap(
    lambda names: st.fixed_dictionaries({n: st.lists(st.sampled_from(AXES[RENAMED_AXES.get(n, n)][1]), min_size=1,
                                                     max_size=3) for n in names}))  # fmt: skip
grid = st.one_of(valid_grid, grid)
grid_file = st.one_of(
    st.tuples(st.just("json"), grid, st.booleans()),
    st.tuples(st.just("yaml"), grid, st.booleans()),
    st.tuples(st.just("raw"), st.sampled_from(sorted(RAW_GRIDS))),
    st.tuples(st.just("bytes"), grid, byte_damage),
    st.tuples(st.just("not_utf8"), st.binary(max_size=40)),
)  # fmt: skip
grid_args = {"content": grid_file, "suffix": st.sampled_from([".json", ".yaml", ".yml", ".YAML", ".txt", ""])}


def _grid_text(content):
    import yaml

    kind = content[0]
    if kind in ("json", "yaml", "bytes"):
        data = {"axes": content[1]} if kind != "bytes" and content[2] else content[1]
        if kind == "yaml":
            return yaml.safe_dump(json.loads(json.dumps(data, default=repr))).encode()
        text = json.dumps(data, default=repr).encode()
        return _damage(text, content[2]) if kind == "bytes" else text
    if kind == "raw":
        return RAW_GRIDS[content[1]].encode()
    return content[1] + b"\xff\xfe"


def _load_grid(root, content, suffix):
    path = root / f"grid{suffix}"
    path.write_bytes(_grid_text(content))
    out = _call(load_grid, path)
    if isinstance(out, VFError):
        assert "\n" not in str(out) and len(str(out)) < 1000, str(out)
        return
    assert isinstance(out, dict) and out
    for name, values in out.items():
        assert name in AXES and isinstance(values, tuple) and values and len(set(values)) == len(values)
        assert all(isinstance(v, str) and v in AXES[name][1] for v in values)


@quick(100)
@given(**grid_args)
def test_atlas_grid_file(tmp_path_factory, content, suffix):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # a renamed axis
        _load_grid(tmp_path_factory.mktemp("grid"), content, suffix)


@pytest.mark.slow
@DEEP
@given(**grid_args)
def test_atlas_grid_file_in_depth(tmp_path_factory, content, suffix):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        _load_grid(tmp_path_factory.mktemp("grid"), content, suffix)


def test_found_by_the_fuzzer_a_yaml_grid_with_a_list_as_key_is_one_vferror(tmp_path):
    """``? [a, b]`` made a list key, and the duplicate-key check raised TypeError (unhashable type: 'list')."""
    (tmp_path / "grid.yaml").write_text(RAW_GRIDS["list_key"])
    with pytest.raises(VFError, match=r"grid.yaml: not valid YAML \(line 1: a key that is a list, not a name\)"):
        load_grid(tmp_path / "grid.yaml")


# --------------------------------------------------------------------------------- vf-train --config
from dataclasses import asdict, is_dataclass  # noqa: E402

from baselines.ppo import cli as train_cli  # noqa: E402
from baselines.ppo.config import PPO_DEFAULTS, ppo_config  # noqa: E402
from baselines.ppo.observation import HumanLoop, default_observation  # noqa: E402
from baselines.ppo.reward import default_costs  # noqa: E402


class _Reached(Exception):
    """Raised instead of training: the configuration was accepted."""


TRAIN_TASKS = ("target_following", "center_reaching")
TRAIN_CONFIG_PATHS = [*PPO_DEFAULTS, "observation", "costs", "human_loop", "bogus",
                      *(f"observation.{k}" for k in asdict(default_observation("target_following"))),
                      *(f"costs.{k}" for k in asdict(default_costs("target_following"))),
                      *(f"human_loop.{k}" for k in asdict(HumanLoop())), "observation.bogus", "costs.bogus"]  # fmt: skip
train_config = st.one_of(
    st.tuples(st.just("json"), st.lists(st.one_of(json_mutation(TRAIN_CONFIG_PATHS),
                                                  st.tuples(st.just("set"), st.just("net_arch"), arch_values)),
                                        max_size=4), st.booleans()),
    st.tuples(st.just("raw"), raw_json),
    st.tuples(st.just("bytes"), byte_damage),
    st.tuples(st.just("not_utf8"), st.binary(max_size=30)),
    st.tuples(st.just("not_a_file"), st.sampled_from(["missing", "directory", "fifo"])),
)  # fmt: skip
train_args = {"task": st.sampled_from(TRAIN_TASKS), "content": train_config}


def _base_config(task, full):
    """A configuration vf-train accepts: PPO options and the three sections (``full``), or a few options only."""
    if not full:
        return {"n_steps": 128, "net_arch": [32, 32]}
    return {**PPO_DEFAULTS, "observation": asdict(default_observation(task)), "costs": asdict(default_costs(task)),
            "human_loop": asdict(HumanLoop())}  # fmt: skip


def _write_config(path, task, content):
    kind = content[0]
    if kind == "json":
        config = copy.deepcopy(_base_config(task, content[2]))
        for m in content[1]:
            _apply_json_mutation(config, m)
        path.write_text(json.dumps(config, default=repr))
    elif kind == "raw":
        path.write_text(RAW_JSON[content[1]])
    elif kind == "bytes":
        path.write_bytes(_damage(json.dumps(_base_config(task, True)).encode(), content[1]))
    elif kind == "not_utf8":
        path.write_bytes(b'{"n_steps": 128, "x": "' + content[1] + b'\xff"}')
    elif content[1] == "directory":
        path.mkdir()
    elif content[1] == "fifo":
        os.mkfifo(path)


def _train_config(monkeypatch, capsys, root, task, content):
    received = {}

    def reached(*args, **kwargs):
        received.update(kwargs)
        raise _Reached

    monkeypatch.setattr(train_cli, "train", reached)
    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)  # vf-train installs its own
    path = root / "config.json"
    _write_config(path, task, content)
    argv = ["--task", task, "--timesteps", "1000", "--out", str(root / "out"), "--config", str(path), "--no-progress"]
    start = time.perf_counter()
    try:
        code = train_cli.main(argv)
    except _Reached:
        event("vf-train: accepted")
        ppo_config(received["config"])  # what train() gets is a valid configuration
        for key, cls in (("observation", "HumanObservationConfig"), ("costs", "MotorCosts"), ("loop", "HumanLoop")):
            assert received[key] is None or (is_dataclass(received[key]) and type(received[key]).__name__ == cls)
        return
    except SystemExit as exc:
        code = exc.code
    finally:
        assert time.perf_counter() - start < LIMIT
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    event("vf-train: exit 2")
    assert code == 2 and len(err) == 1 and err[0].startswith("vf-train: error: "), (code, err)


@quick(60)
@given(**train_args)
def test_vf_train_config_file(monkeypatch, capsys, tmp_path_factory, task, content):
    _train_config(monkeypatch, capsys, tmp_path_factory.mktemp("train"), task, content)


@pytest.mark.slow
@DEEP
@given(**train_args)
def test_vf_train_config_file_in_depth(monkeypatch, capsys, tmp_path_factory, task, content):
    _train_config(monkeypatch, capsys, tmp_path_factory.mktemp("train"), task, content)


@pytest.mark.parametrize("content, match", [
    (("not_utf8", b""), r"not a readable JSON file \(UnicodeDecodeError"),
    (("raw", "deep"), r"not a readable JSON file \(RecursionError"),
    (("raw", "huge_int"), r"not a readable JSON file \(ValueError: Exceeds the limit"),
])  # fmt: skip
def test_found_by_the_fuzzer_an_unreadable_vf_train_config_is_exit_2(monkeypatch, capsys, tmp_path, content, match):
    """Each was a traceback (UnicodeDecodeError, RecursionError, ValueError) out of vf-train."""
    monkeypatch.setattr(sys, "unraisablehook", sys.unraisablehook)
    _write_config(tmp_path / "config.json", "target_following", content)
    code = train_cli.main(["--task", "target_following", "--timesteps", "1000", "--out", str(tmp_path / "out"),
                           "--config", str(tmp_path / "config.json")])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and err.startswith("vf-train: error: --config: ")
    assert __import__("re").search(match, err), err


# ------------------------------------------------------------------------------------------- vf-demo
from baselines import demonstration as demo_cli  # noqa: E402
from vf_envs.curves import load_demonstration  # noqa: E402

#: Placeholders of --shape and --out, replaced by paths in the example's own directory.
SHAPE_FILES = ("<saved-curve>", "<damaged-curve>", "<directory>", "<fifo.csv>", "<csv-recording>", "<missing.npz>")
OUT_PATHS = ("<out>", "<a-file>", "<nested/out>", "<long-name>")
#: Values that keep a real demonstration short (a session of at most 20 s of simulation: 2 s on an idle core),
#: and values each option refuses; a slow, valid session (1 mm/s, a 600 s pause) is left out, not refused.
demo_flags = st.lists(st.one_of(
    st.tuples(st.just("--shape"), st.sampled_from(["arc", "arc", "helix", "corner_path", "circle", "demonstrated_arc",
                                                   "bogus", "", *SHAPE_FILES])),
    st.tuples(st.just("--out"), st.sampled_from(OUT_PATHS)),
    st.tuples(st.just("--name"), st.sampled_from(["x", "", ".", "..", "a/b", "x" * 300, "é", "-", "a\\b"])),
    st.tuples(st.just("--format"), st.sampled_from(["npz", "csv", "json"])),
    st.tuples(st.just("--user"), st.sampled_from(["0", "1", "-1", "1000000", "x", "1.5"])),
    st.tuples(st.just("--population-seed"), st.sampled_from(["0", "3", "-1", str(2**64)])),
    st.tuples(st.just("--hand"), st.sampled_from(["dominant", "non_dominant", "left", "right", "bogus"])),
    st.tuples(st.just("--seed"), st.sampled_from(["0", "1", "-1", str(2**32), str(2**64)])),
    st.tuples(st.just("--speed"), st.sampled_from(["0.1", "0.08", "0.3", "1", "0", "-0.1", "nan", "inf", "1e-4", "1.5",
                                                   "1e300", "x"])),
    st.tuples(st.just("--pause"), st.sampled_from(["0", "0.5", "-1", "nan", "inf", "601", "1e9"])),
    st.tuples(st.just("--spacing"), st.sampled_from(["0.005", "0.002", "0.02", "0", "-1", "nan", "inf", "1e-9", "10"])),
    st.tuples(st.just("--duration"), st.sampled_from(["1", "0", "-1", "nan"])),
    st.tuples(st.just("--recording"), st.sampled_from(["<csv-recording>", "<saved-curve>", "<fifo.csv>",
                                                       "<missing.npz>", "<directory>", "/etc/passwd"])),
    st.tuples(st.just("--field"), st.sampled_from(["pos", "x", "", "O_T_EE"])),
    st.tuples(st.just("--index"), st.sampled_from(["0", "-1", "x", "99"])),
    st.sampled_from([("--interactive",), ("--ship",), ("--bogus",), ("--help",), ("--no-strict",)]),
), max_size=6).map(lambda pairs: [a for pair in pairs for a in pair])  # fmt: skip
demo_args = {"argv": demo_flags}


@pytest.fixture(scope="module")
def demo_files(tmp_path_factory):
    """Files the placeholders name, made once: a saved curve, a damaged one, a recording."""
    root = tmp_path_factory.mktemp("demo_files")
    library.arc().save(root / "saved.npz")
    (root / "damaged.npz").write_bytes(_curve_file("arc", [("dtype", "breaks", "complex128")], False, [])[1])
    t = np.linspace(0.0, 1.0, 200)
    (root / "recording.csv").write_text("x,y,z\n" + "\n".join(f"{0.1 * v},{0.05 * v * v},0" for v in t))
    demo_cli.main(["--out", str(root / "warm"), "--speed", "0.1", "--pause", "0", "--no-progress"])  # compiled, cached
    return root


def _demo_argv(argv, files, root):
    paths = {"<saved-curve>": files / "saved.npz", "<damaged-curve>": files / "damaged.npz", "<directory>": root / "d.npz",
             "<fifo.csv>": root / "fifo.csv", "<csv-recording>": files / "recording.csv",
             "<missing.npz>": root / "missing.npz", "<out>": root / "out", "<a-file>": files / "saved.npz",
             "<nested/out>": root / "a" / "b", "<long-name>": root / ("d" * 300)}  # fmt: skip
    (root / "d.npz").mkdir()
    os.mkfifo(root / "fifo.csv")
    argv = [str(paths.get(a, a)) for a in argv]
    return argv if "--out" in argv else [*argv, "--out", str(root / "out")]


def _vf_demo(monkeypatch, capsys, files, root, argv):
    monkeypatch.setattr(demo_cli, "_ship", lambda progress: 0)  # never rewrites the package's curves
    for name in ("DISPLAY", "WAYLAND_DISPLAY"):  # --interactive: refused, never a window
        monkeypatch.delenv(name, raising=False)
    monkeypatch.chdir(root)  # the default --out demos/ lands here too
    argv = [*_demo_argv(argv, files, root), "--no-progress"]
    capsys.readouterr()
    start = time.perf_counter()
    try:
        code = demo_cli.main(argv)
    except SystemExit as exc:  # argparse: a usage error, or --help
        code = exc.code
    elapsed = time.perf_counter() - start
    out, err = capsys.readouterr()
    assert elapsed < LIMIT, f"vf-demo {argv} took {elapsed:.1f} s"
    assert "Traceback" not in err and code in (0, 2), (code, err)
    event(f"vf-demo: exit {code}")
    lines = [line for line in err.splitlines() if line.strip()]
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("vf-demo: "), lines
    elif "--help" not in argv and "--ship" not in argv:
        printed = {line.split(" -> ", 1)[0].split(":", 1)[0]: line.rsplit(" -> ", 1)[-1] for line in out.splitlines()
                   if " -> " in line}  # fmt: skip
        curve_path = Path(printed["curve"])
        written = Path(printed["plot of the fit"] if "--recording" in argv else printed["demonstration"])
        curve = Curve.load(curve_path)
        assert np.isfinite(curve.length) and curve.length > 0
        if "--recording" not in argv:
            assert len(load_demonstration(written)) >= 2
        assert root in curve_path.parents and root in written.parents and written.is_file()


@quick(15)
@given(**demo_args)
def test_vf_demo_argument_parsing(monkeypatch, capsys, tmp_path_factory, demo_files, argv):
    _vf_demo(monkeypatch, capsys, demo_files, tmp_path_factory.mktemp("demo"), argv)


@pytest.mark.slow
@DEEP
@given(**demo_args)
def test_vf_demo_argument_parsing_in_depth(monkeypatch, capsys, tmp_path_factory, demo_files, argv):
    _vf_demo(monkeypatch, capsys, demo_files, tmp_path_factory.mktemp("demo"), argv)


def _read_fifo(fn, path, after=2.0):
    """fn(path) on a FIFO: (the VFError or result, seconds); a writer ends a blocked read after ``after`` seconds."""
    import threading

    os.mkfifo(path)
    unblock = threading.Timer(after, lambda: open(path, "wb").close())  # noqa: SIM115 - opened to be closed
    unblock.start()
    start = time.perf_counter()
    try:
        out = fn(path)
    except VFError as exc:
        out = exc
    finally:
        elapsed = time.perf_counter() - start
        unblock.cancel()
    return out, elapsed


@pytest.mark.parametrize("fn", [load_demonstration, lambda p: Curve.from_csv(p, spacing=0.005)], ids=["demo", "curve"])
def test_found_by_the_fuzzer_a_fifo_csv_is_refused_not_read(tmp_path, fn):
    """load_demonstration read a FIFO named .csv until a writer closed it: vf-demo --shape fifo.csv hung."""
    out, elapsed = _read_fifo(fn, tmp_path / "fifo.csv")
    assert isinstance(out, VFError) and ("is not a regular file" in str(out) or "no curve file" in str(out))
    assert elapsed < 1.0


@pytest.mark.parametrize("name", ["fifo.npz", "fifo.npy"])
def test_a_fifo_npz_demonstration_is_refused_not_read(tmp_path, name):
    out, elapsed = _read_fifo(lambda p: library.resolve_curve(p), tmp_path / name)
    assert isinstance(out, VFError) and elapsed < 1.0


def test_found_by_the_fuzzer_vf_demo_with_a_negative_seed_is_exit_2(tmp_path, capsys):
    """``vf-demo --seed -1`` was a ValueError traceback (numpy's SeedSequence) out of the scripted operator."""
    code = demo_cli.main(["--seed", "-1", "--out", str(tmp_path), "--no-progress"])
    assert code == 2 and capsys.readouterr().err.strip() == "vf-demo: seed must be an integer >= 0 or None, got -1"


def test_a_curve_vf_demo_writes_loads_where_its_fit_left_the_speed_far_from_1(tmp_path, capsys):
    """User 0 of population 3 curls as the robot stops: the fit cannot hold |μ'| = 1 in the last millimetre.

    vf-demo refuses it naming the place; with --no-strict it writes it, and Curve.load reads it back (the load's
    own check takes |μ'| within [0.1, 10]: a curve vf-demo writes is not refused on reading).
    """
    assert demo_cli.main(["--population-seed", "3", "--out", str(tmp_path), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "|μ'| = " in err and "--no-strict" in err and len(err.strip().splitlines()) == 1
    assert demo_cli.main(["--population-seed", "3", "--out", str(tmp_path), "--no-progress", "--no-strict"]) == 0
    curve = Curve.load(tmp_path / "arc_curve.npz")
    assert curve.fit_report.speed_error > 5e-3 and curve.length > 0.3
