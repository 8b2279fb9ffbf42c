"""A saved curve is verified as it is loaded: what a hostile or damaged file holds is refused, in one line."""

import json
import os
import time

import numpy as np
import pytest

from vf_envs.curves import Curve, library
from vf_envs.errors import VFError


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    path = tmp_path_factory.mktemp("curve") / "arc.npz"
    library.make_curve("demonstrated_arc").save(path)
    with np.load(path, allow_pickle=False) as data:
        return path, {k: data[k] for k in data.files}


def _write(tmp_path, arrays, meta_change=None):
    arrays = dict(arrays)
    if meta_change:
        meta = json.loads(str(arrays["meta"][()]))
        meta.update(meta_change)
        arrays["meta"] = np.array(json.dumps(meta))
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    return path


def test_the_file_saved_loads_back(saved):
    path, _ = saved
    curve = Curve.load(path)
    assert curve.length == library.make_curve("demonstrated_arc").length


@pytest.mark.parametrize("change, match", [
    ({"basis": "__import__('os')"}, "basis must be 'bernstein' or 'bspline'"),
    ({"degree": 99}, r"degree must be an integer in \[1, 40\]"),
    ({"degree": 12}, "do not fit degree 12"),
    ({"n_basis": 10**12}, r"n_basis must be an integer in \[1, 20000\]"),
    ({"spacing": -1.0}, "spacing must be a finite length > 0"),
    ({"spacing": None}, "spacing must be a finite length > 0"),
    ({"spacing": "0.005"}, "spacing must be a finite length > 0"),
])
def test_settings_outside_what_a_fit_makes_are_refused(saved, tmp_path, change, match):
    _, arrays = saved
    with pytest.raises(VFError, match=match):
        Curve.load(_write(tmp_path, arrays, change))


def _moved_samples(a):
    a["samples"] = a["samples"] + np.array([59.0, 0.0, 0.0])


def _reversed_s(a):
    a["sample_s"] = a["sample_s"][::-1].copy()


def _stretched(a):
    breaks = a["breaks"].copy()
    breaks[-1] = 1e12
    a["breaks"] = breaks


def _shifted_start(a):
    a["breaks"] = a["breaks"] + 0.01


@pytest.mark.parametrize("damage, match", [
    (_moved_samples, r"a stored sample lies 59 m from the stored curve"),
    (_reversed_s, "sample_s must be finite and non-decreasing"),
    (_stretched, r"a length or coordinate of 1e\+12 m, beyond the 1e\+06 m"),  # not a 1.4 PiB allocation
    (_shifted_start, "must start at s = 0"),
])
def test_arrays_that_do_not_make_the_stored_curve_are_refused(saved, tmp_path, damage, match):
    _, arrays = saved
    arrays = dict(arrays)
    damage(arrays)
    start = time.monotonic()
    with pytest.raises(VFError, match=match):
        Curve.load(_write(tmp_path, arrays))
    assert time.monotonic() - start < 10.0


def test_a_path_that_is_not_a_regular_file_is_refused_without_reading_it(tmp_path):
    fifo = tmp_path / "curve.npz"
    os.mkfifo(fifo)  # a read would block
    for path in (fifo, "/dev/zero", tmp_path):
        with pytest.raises(VFError, match="is not a regular file"):
            Curve.load(path)
    with pytest.raises(VFError, match="no curve file"):
        Curve.load(tmp_path / "absent.npz")


def test_a_file_that_declares_more_than_a_curve_can_hold_is_not_inflated(saved, tmp_path):
    """A 90 kB file whose samples inflate to 96 MB (a zip bomb, at a small scale): refused from the zip's directory."""
    _, arrays = saved
    path = tmp_path / "bomb.npz"
    np.savez_compressed(path, **{**arrays, "samples": np.zeros((4_000_000, 3))})
    assert path.stat().st_size < 1 << 20
    with pytest.raises(VFError, match=r"declares \d+ bytes of arrays, more than a curve can have"):
        Curve.load(path)
