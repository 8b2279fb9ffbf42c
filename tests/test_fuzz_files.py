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
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.test_fuzz import _call, anything, special
from vf_envs import VFError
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
     r"its speed .* not the arc-length parametrisation's"),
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
