"""The robot's own file layouts: each loads to the positions it holds, and a malformed one is a one-line VFError.

Layouts (``vf_envs.curves.demonstration.LAYOUTS``): ``x`` / ``positions`` arrays (n, 3), (3, n); libfranka's
``O_T_EE`` (n, 16) column-major, its row-major and (16, n) forms, (n, 4, 4) poses as stored or transposed, in
``.npz`` and ``.npy``; MATLAB v5 files (variables, a struct array of recordings) and v7.3 (HDF5) files. Files are
dispatched on their extension, checked against their first bytes, and an unknown extension is refused unread.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from vf_envs.curves import load_demonstration
from vf_envs.curves.demonstration import LAYOUTS
from vf_envs.errors import VFError

N = 300
T = np.linspace(0.0, 3.0, N)
X = np.c_[0.5 + 0.1 * np.cos(T), 0.1 * np.sin(T), 0.3 + 0.01 * T]


def _poses() -> np.ndarray:
    """(n, 4, 4) homogeneous transforms: a rotation about z that turns along the path, the translation X."""
    c, s = np.cos(T), np.sin(T)
    m = np.zeros((N, 4, 4))
    m[:, 0, 0], m[:, 0, 1], m[:, 1, 0], m[:, 1, 1], m[:, 2, 2], m[:, 3, 3] = c, -s, s, c, 1.0, 1.0
    m[:, :3, 3] = X
    return m


O_T_EE = _poses().transpose(0, 2, 1).reshape(N, 16)  # libfranka: column-major, translation in elements 12-14


def _check(demo, layout_words=(), times=True):
    np.testing.assert_array_equal(demo.points, X)
    if times:
        np.testing.assert_array_equal(demo.times, T)
    else:
        assert demo.times is None
    for word in layout_words:
        assert word in demo.layout, demo.layout


def test_every_layout_has_a_line():
    assert set(LAYOUTS) >= {"csv", "npy", "positions", "xyz", "O_T_EE", "times", "mat", "rosbag"}
    assert all("\n" not in line for line in LAYOUTS.values())


@pytest.mark.parametrize(
    ("entries", "words", "times"),
    [
        ({"t": T, "x": X}, (), True),
        ({"time": T, "positions": X.T}, ("(3, n), read transposed",), True),
        ({"timestamps": T, "pos": X}, (), True),
        ({"O_T_EE": O_T_EE, "t": T}, ("'O_T_EE' (n, 16) poses, column-major",), True),
        ({"O_T_EE": _poses().reshape(N, 16)}, ("row-major",), False),
        ({"O_T_EE": O_T_EE.T, "times": T}, ("(16, n) poses, column-major",), True),
        ({"poses": _poses(), "t": T}, ("(n, 4, 4) poses, as stored",), True),
        ({"pose": _poses().transpose(0, 2, 1)}, ("(n, 4, 4) poses, transposed",), False),
        ({"q": np.zeros((N, 7)), "ee": X, "t": T}, (), True),  # field= below
    ],
    ids=["x", "positions-3xn", "pos", "O_T_EE", "O_T_EE-row-major", "O_T_EE-16xn", "poses", "poses-transposed",
         "field"],
)
def test_npz_layouts(tmp_path, entries, words, times):
    path = tmp_path / "log.npz"
    np.savez(path, **entries)
    _check(load_demonstration(path, field="ee" if "ee" in entries else None), words, times)


def test_npy_poses(tmp_path):
    np.save(tmp_path / "a.npy", O_T_EE)
    _check(load_demonstration(tmp_path / "a.npy"), ("(n, 16) poses, column-major",), times=False)
    np.save(tmp_path / "b.npy", _poses())
    _check(load_demonstration(tmp_path / "b.npy"), ("(n, 4, 4) poses",), times=False)


def test_mat_v5_variables_and_struct_arrays(tmp_path):
    scipy.io.savemat(tmp_path / "vars.mat", {"O_T_EE": O_T_EE, "t": T[:, None]})
    _check(load_demonstration(tmp_path / "vars.mat"), ("O_T_EE",))
    records = np.empty((1, 2), dtype=[("pos", "O"), ("F", "O")])
    for k in range(2):
        records["pos"][0, k] = X.T + k
        records["F"][0, k] = np.zeros((3, N))
    scipy.io.savemat(tmp_path / "rec.mat", {"data": records}, do_compression=True)
    demo = load_demonstration(tmp_path / "rec.mat", index=1, field="pos")
    np.testing.assert_array_equal(demo.points, X + 1)
    assert "data(2)" in demo.layout
    with pytest.raises(VFError, match="holds 2 recordings"):
        load_demonstration(tmp_path / "rec.mat")


def test_mat_v73_hdf5(tmp_path):
    h5py = pytest.importorskip("h5py")
    path = tmp_path / "v73.mat"
    with h5py.File(path, "w", userblock_size=512) as f:  # MATLAB stores a 3 x T matrix as a (T, 3) dataset
        f["pos"] = X
        f["t"] = T[None, :]
    with open(path, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, written by the test".ljust(128, b" "))
    _check(load_demonstration(path), ("(3, n), read transposed",))


# --------------------------------------------------------------- malformed, one of each
def _one_line_error(path, match, **kwargs):
    with pytest.raises(VFError, match=match) as info:
        load_demonstration(path, **kwargs)
    message = str(info.value)
    assert "\n" not in message and len(message) < 400 and str(path) in message
    return message


def _npz(tmp_path, **entries):
    path = tmp_path / "bad.npz"
    np.savez(path, **entries)
    return path


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda p: _npz(p, O_T_EE=O_T_EE * 2.0), "not homogeneous transforms"),
        (lambda p: _npz(p, O_T_EE=O_T_EE[:, :15]), r"has shape \(300, 15\)"),
        (lambda p: _npz(p, poses=np.zeros((N, 4, 4))), "not homogeneous transforms"),
        (lambda p: _npz(p, x=X, t=T[:-1]), "times 't' have shape"),
        (lambda p: _npz(p, positions=X.astype(complex)), "must hold real numbers"),
        (lambda p: _npz(p, joints=np.zeros((N, 7))), "no positions found"),
        (lambda p: _npz(p, x=np.c_[X[:, :2]], y=T), "beside an entry y"),
    ],
    ids=["O_T_EE-not-a-transform", "O_T_EE-15", "poses-zero", "times-length", "complex", "no-positions", "x-and-y"],
)
def test_malformed_npz(tmp_path, make, match):
    _one_line_error(make(tmp_path), match)


def test_malformed_mat_files(tmp_path):
    scipy.io.savemat(tmp_path / "none.mat", {"joints": np.zeros((N, 7))})
    _one_line_error(tmp_path / "none.mat", "no positions found")
    (tmp_path / "cut.mat").write_bytes((tmp_path / "none.mat").read_bytes()[:200])
    _one_line_error(tmp_path / "cut.mat", "not a readable MATLAB file")
    scipy.io.savemat(tmp_path / "ok.mat", {"pos": X})
    _one_line_error(tmp_path / "ok.mat", "no numeric variable or struct field 'nope'", field="nope")
    _one_line_error(tmp_path / "ok.mat", "index must be an integer", index=-1)


def test_files_are_dispatched_on_their_extension_and_first_bytes(tmp_path):
    secret = tmp_path / "passwd"
    secret.write_text("root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n")
    message = _one_line_error(secret, "not 'a file without an extension'")
    assert "root" not in message.replace(str(secret), "")
    (tmp_path / "log.bin").write_bytes(b"\x00" * 16)
    _one_line_error(tmp_path / "log.bin", "not '.bin'")
    scipy.io.savemat(tmp_path / "m.mat", {"pos": X})
    (tmp_path / "m.csv").write_bytes((tmp_path / "m.mat").read_bytes())
    _one_line_error(tmp_path / "m.csv", "named .csv but holds a .mat file")
    np.savez(tmp_path / "z.npz", x=X)
    (tmp_path / "z.mat").write_bytes((tmp_path / "z.npz").read_bytes())
    _one_line_error(tmp_path / "z.mat", r"not a readable \.mat file")
    (tmp_path / "passwd.csv").write_text(secret.read_text())
    message = _one_line_error(tmp_path / "passwd.csv", "non-numeric value in column 1 of line 2")
    assert "daemon" not in message and "root" not in message.replace(str(tmp_path), "")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX FIFOs")
def test_a_fifo_is_refused_unopened(tmp_path):
    os.mkfifo(tmp_path / "f.npz")
    _one_line_error(tmp_path / "f.npz", "not a regular file")


def test_a_declared_size_beyond_the_bound_is_refused_unread(tmp_path, monkeypatch):
    from vf_envs.curves import demonstration

    np.save(tmp_path / "big.npy", np.zeros((1000, 3)))
    header_only = (tmp_path / "big.npy").read_bytes()[:128]  # declares (1000, 3) float64, holds none of it
    (tmp_path / "big.npy").write_bytes(header_only)
    monkeypatch.setattr(demonstration, "MAX_DEMONSTRATION_BYTES", 10_000)
    _one_line_error(Path(tmp_path / "big.npy"), "declares 24000 bytes")


def test_a_pickled_npy_is_refused_unread(tmp_path):
    """The dataset also ships symbol_data.npy, a pickled object array: never unpickled, the .mat named instead."""
    records = np.empty(2, dtype=object)
    records[0], records[1] = {"pos": X.T}, {"pos": X.T}
    np.save(tmp_path / "symbol_data.npy", records, allow_pickle=True)
    _one_line_error(tmp_path / "symbol_data.npy", r"holds Python objects \(a pickle\).*\.mat file")
