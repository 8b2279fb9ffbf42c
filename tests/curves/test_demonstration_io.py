"""Demonstrations and fixture curves on disk.

What is tested:

* ``load_demonstration`` round trips of a noisy 3-D helix and a noisy 2-D
  half ellipse (2000+ points with times) through CSV (with and without a
  header, columns chosen by name or index), ``.npy``, ``.npz`` and ROS 2 bags
  written here with ``rosbags`` (``PoseStamped``, ``TransformStamped``,
  ``PointStamped``, ``Point``): the points and times come back unchanged, and
  ``Curve.from_demonstration`` is bit-identical to ``Curve.from_points`` on
  them.
* ``Curve.save`` / ``Curve.load``: the same curve to the last bit, a file
  that ``np.load(..., allow_pickle=False)`` reads, atomic writes.
* Bad files raise a ``VFError`` that names the file and, where there is one,
  the line; object arrays in ``.npz`` files are refused and never unpickled.
"""

from __future__ import annotations

import functools
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vf_envs.curves import Curve, Demonstration, library, load_demonstration
from vf_envs.errors import VFError

try:
    from rosbags import rosbag2, typesys
except ImportError:  # pragma: no cover - the optional [ros] extra
    rosbag2 = typesys = None

needs_rosbags = pytest.mark.skipif(rosbag2 is None, reason="needs the optional rosbags package (vf-envs[ros])")

SPACING = 0.005


# ---------------------------------------------------------------- recordings
@functools.cache
def _recording(name: str) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 3), times (n,)) of a noisy recorded path, read-only."""
    if name == "helix":
        rng = np.random.default_rng(0)
        n = 2400
        theta = np.linspace(0.0, 3.0 * np.pi, n) + 0.05 * np.sin(np.linspace(0.0, 7.0, n))  # uneven speed
        pts = np.c_[0.05 * np.cos(theta), 0.05 * np.sin(theta), 0.03 * theta / (2.0 * np.pi)]
        pts = pts + rng.normal(0.0, 2e-4, pts.shape)
        times = np.cumsum(rng.uniform(0.004, 0.006, n))
    elif name == "half_ellipse":
        rng = np.random.default_rng(1)
        n = 2000
        u = np.linspace(0.0, np.pi, n)
        pts = np.c_[0.2 * np.cos(u), 0.1 * np.sin(u), np.zeros(n)]
        pts[:, :2] += rng.normal(0.0, 2e-4, (n, 2))
        times = 3.0 + np.cumsum(rng.uniform(0.008, 0.012, n))
    else:  # pragma: no cover - a typo in a test
        raise KeyError(name)
    pts.setflags(write=False)
    times.setflags(write=False)
    return pts, times


@functools.cache
def _reference(name: str, with_times: bool) -> Curve:
    """``Curve.from_points`` on a recording: what every loader must reproduce."""
    pts, times = _recording(name)
    return Curve.from_points(pts, SPACING, times=times if with_times else None)


RECORDINGS = ["helix", "half_ellipse"]


# ------------------------------------------------------------------ helpers
def _fmt(v: float) -> str:
    return repr(float(v))  # shortest text that reads back to the same float


def _write_csv(path: Path, columns: list[np.ndarray], header: str | None = None, newline: str = "\n") -> Path:
    lines = [] if header is None else [header]
    lines += [",".join(_fmt(v) for v in row) for row in np.column_stack(columns)]
    path.write_text(newline.join(lines) + newline, encoding="utf-8", newline="")
    return path


def _npz(d: Path, **entries) -> Path:
    np.savez(d / "data.npz", **entries)
    return d / "data.npz"


def _npy(d: Path, arr) -> Path:
    np.save(d / "data.npy", np.asarray(arr))
    return d / "data.npy"


def _raw(path: Path, content: bytes) -> Path:
    path.write_bytes(content)
    return path


def _assert_demonstration(demo: Demonstration, points: np.ndarray, times: np.ndarray | None) -> None:
    assert isinstance(demo, Demonstration)
    np.testing.assert_array_equal(demo.points, points)
    if times is None:
        assert demo.times is None
    else:
        np.testing.assert_array_equal(demo.times, times)


def _assert_same_fit(curve: Curve, reference: Curve, times_rtol: float = 0.0) -> None:
    """Same length, positions at 50 s (bit-identical), samples and sample times."""
    assert curve.length == reference.length
    s = np.linspace(0.0, reference.length, 50)
    np.testing.assert_array_equal(curve.position(s), reference.position(s))
    np.testing.assert_array_equal(curve.samples, reference.samples)
    if reference.sample_times is None:
        assert curve.sample_times is None
    elif times_rtol == 0.0:
        np.testing.assert_array_equal(curve.sample_times, reference.sample_times)
    else:
        np.testing.assert_allclose(curve.sample_times, reference.sample_times, rtol=times_rtol, atol=0.0)


def _raises_naming(path: Path, func, *args, line: int | None = None, contains: tuple[str, ...] = (), **kwargs) -> str:
    """Call ``func``; it must raise a VFError naming ``path`` (and ``line``, and every ``contains``)."""
    with pytest.raises(VFError) as info:
        func(*args, **kwargs)
    message = str(info.value)
    assert path.name in message, message
    if line is not None:
        assert re.search(rf"\bline {line}\b", message), message
    for fragment in contains:
        assert fragment in message, message
    return message


# ---------------------------------------------- CSV / NumPy round trips
# Each layout: (writer(dir, points, times) -> path, load_demonstration kwargs, carries times).
def _csv_header_txyz(d, p, t):
    return _write_csv(d / "demo.csv", [t, p[:, 0], p[:, 1], p[:, 2]], "t,x,y,z")


def _csv_header_reordered(d, p, t):
    return _write_csv(d / "demo.csv", [p[:, 2], t, p[:, 1], p[:, 0]], " Z , T , Y , X ")  # names are case/space blind


def _csv_header_xyz(d, p, t):
    return _write_csv(d / "demo.csv", [p[:, 0], p[:, 1], p[:, 2]], "x,y,z")


def _csv_comments_crlf(d, p, t):
    return _write_csv(d / "demo.csv", [t, p[:, 0], p[:, 1], p[:, 2]], "# recorded by a test\r\n\r\nt,x,y,z", "\r\n")


def _csv_plain_txyz(d, p, t):
    return _write_csv(d / "demo.csv", [t, p[:, 0], p[:, 1], p[:, 2]])


def _csv_plain_xyz(d, p, t):
    return _write_csv(d / "demo.csv", [p[:, 0], p[:, 1], p[:, 2]])


def _csv_plain_xyzt(d, p, t):
    return _write_csv(d / "demo.csv", [p[:, 0], p[:, 1], p[:, 2], t])


def _csv_named(d, p, t):
    return _write_csv(d / "demo.csv", [t, p[:, 0], p[:, 1], p[:, 2], np.ones_like(t)], "stamp,px,py,pz,qw")


def _npz_compressed(d, p, t):
    np.savez_compressed(d / "data.npz", points=p)
    return d / "data.npz"


def _demonstration_save(d, p, t):
    Demonstration(p, t, "test").save(d / "demo.npz")
    return d / "demo.npz"


LAYOUTS = {
    "csv-header-t,x,y,z": (_csv_header_txyz, {}, True),
    "csv-header-reordered": (_csv_header_reordered, {}, True),
    "csv-header-x,y,z": (_csv_header_xyz, {}, False),
    "csv-comments-crlf": (_csv_comments_crlf, {}, True),
    "csv-no-header-4-columns": (_csv_plain_txyz, {}, True),
    "csv-no-header-3-columns": (_csv_plain_xyz, {}, False),
    "csv-no-header-by-index": (_csv_plain_xyzt, {"columns": [0, 1, 2], "time_column": 3}, True),
    "csv-by-name": (_csv_named, {"columns": ["px", "py", "pz"], "time_column": "stamp"}, True),
    "csv-by-index": (_csv_named, {"columns": [1, 2, 3], "time_column": 0}, True),
    "csv-by-name-no-time": (_csv_named, {"columns": ["px", "py", "pz"], "time_column": False}, False),
    "npy-(n,3)": (lambda d, p, t: _npy(d, p), {}, False),
    "npy-(n,4)": (lambda d, p, t: _npy(d, np.c_[t, p]), {}, True),
    "npz-points-times": (lambda d, p, t: _npz(d, points=p, times=t), {}, True),
    "npz-points-compressed": (_npz_compressed, {}, False),
    "npz-x,y,z,t": (lambda d, p, t: _npz(d, x=p[:, 0], y=p[:, 1], z=p[:, 2], t=t), {}, True),
    "Demonstration.save": (_demonstration_save, {}, True),
}


@pytest.mark.parametrize("layout", list(LAYOUTS))
@pytest.mark.parametrize("name", RECORDINGS)
def test_file_round_trip_gives_the_recording_and_the_same_curve(tmp_path, name, layout):
    writer, kwargs, has_times = LAYOUTS[layout]
    points, times = _recording(name)
    path = writer(tmp_path, points, times)
    demo = load_demonstration(path, **kwargs)
    _assert_demonstration(demo, points, times if has_times else None)
    assert demo.source == str(path)
    curve = Curve.from_demonstration(demo, spacing=SPACING)
    _assert_same_fit(curve, _reference(name, has_times))
    assert curve.source == str(path)


# 2-D layouts of the half ellipse: lifted to z = 0.
LAYOUTS_2D = {
    "csv-header-t,x,y": (lambda d, p, t: _write_csv(d / "demo.csv", [t, p[:, 0], p[:, 1]], "t,x,y"), True),
    "csv-no-header-2-columns": (lambda d, p, t: _write_csv(d / "demo.csv", [p[:, 0], p[:, 1]]), False),
    "npy-(n,2)": (lambda d, p, t: _npy(d, p[:, :2]), False),
    "npz-points-(n,2)": (lambda d, p, t: _npz(d, points=p[:, :2], times=t), True),
    "npz-x,y,t": (lambda d, p, t: _npz(d, x=p[:, 0], y=p[:, 1], t=t), True),
}


@pytest.mark.parametrize("layout", list(LAYOUTS_2D))
def test_2d_file_round_trip_is_lifted_to_z0(tmp_path, layout):
    writer, has_times = LAYOUTS_2D[layout]
    points, times = _recording("half_ellipse")
    demo = load_demonstration(writer(tmp_path, points, times))
    _assert_demonstration(demo, points, times if has_times else None)
    np.testing.assert_array_equal(demo.points[:, 2], 0.0)
    _assert_same_fit(Curve.from_demonstration(demo, spacing=SPACING), _reference("half_ellipse", has_times))


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    rows=st.lists(st.tuples(finite, finite, finite), min_size=2, max_size=12),
    steps=st.lists(st.floats(min_value=0.0, max_value=10.0), min_size=12, max_size=12),
    start=finite,
)
def test_any_finite_csv_round_trips_exactly(tmp_path, rows, steps, start):
    points = np.array(rows, dtype=np.float64)
    if not (np.linalg.norm(np.diff(points, axis=0), axis=1) > 0.0).any():
        return  # one position only: refused, tested below
    times = start + np.cumsum(steps[: len(rows)])
    demo = load_demonstration(_write_csv(tmp_path / "h.csv", [times, *points.T], "t,x,y,z"))
    _assert_demonstration(demo, points, times)
    demo = load_demonstration(_write_csv(tmp_path / "p.csv", [times, *points.T]))
    _assert_demonstration(demo, points, times)


# ------------------------------------------------------------------ ROS 2 bags
STAMP_BASE_NS = 100 * 10**9  # header stamps start at t = 100 s, so sec and nanosec both matter
RECORD_LAG_NS = 250_000_000  # record time = stamp + 0.25 s for stamped messages (they must use the stamp)


@functools.cache
def _typestore():
    return typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)


def _ros_message(msgtype: str, xyz: np.ndarray, stamp_ns: int):
    types = _typestore().types
    point = types["geometry_msgs/msg/Point"](x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))
    if msgtype == "geometry_msgs/msg/Point":
        return point
    sec, nanosec = divmod(int(stamp_ns), 10**9)
    header = types["std_msgs/msg/Header"](stamp=types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
                                          frame_id="world")  # fmt: skip
    rotation = types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return types[msgtype](header=header, pose=types["geometry_msgs/msg/Pose"](position=point, orientation=rotation))
    if msgtype == "geometry_msgs/msg/TransformStamped":
        translation = types["geometry_msgs/msg/Vector3"](x=point.x, y=point.y, z=point.z)
        transform = types["geometry_msgs/msg/Transform"](translation=translation, rotation=rotation)
        return types[msgtype](header=header, child_frame_id="tool", transform=transform)
    if msgtype == "geometry_msgs/msg/PointStamped":
        return types[msgtype](header=header, point=point)
    raise KeyError(msgtype)  # pragma: no cover


def _stamps_ns(times: np.ndarray) -> np.ndarray:
    return STAMP_BASE_NS + np.round(np.asarray(times) * 1e9).astype(np.int64)


def _write_bag(path: Path, topics: dict, *, version: int = 9, storage=None) -> Path:
    """A ROS 2 bag at ``path``; ``topics`` maps a topic to (msgtype, points, times) or ("std_msgs/msg/String", n)."""
    storage = rosbag2.StoragePlugin.SQLITE3 if storage is None else storage
    store = _typestore()
    with rosbag2.Writer(path, version=version, storage_plugin=storage) as writer:
        for topic, (msgtype, *data) in topics.items():
            connection = writer.add_connection(topic, msgtype, typestore=store)
            if msgtype == "std_msgs/msg/String":
                for k in range(data[0]):
                    msg = store.types[msgtype](data=f"hello {k}")
                    writer.write(connection, STAMP_BASE_NS + k, store.serialize_cdr(msg, msgtype))
                continue
            points, times = data
            lag = 0 if msgtype == "geometry_msgs/msg/Point" else RECORD_LAG_NS
            for xyz, stamp in zip(points, _stamps_ns(times)):
                raw = store.serialize_cdr(_ros_message(msgtype, xyz, stamp), msgtype)
                writer.write(connection, int(stamp) + lag, raw)
    return path


def _bag_times(times: np.ndarray) -> np.ndarray:
    """The times [s] a bag written by :func:`_write_bag` holds (stamps, or record times for Point)."""
    return _stamps_ns(times) / 1e9


MSG_TYPES = [
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/TransformStamped",
    "geometry_msgs/msg/PointStamped",
    "geometry_msgs/msg/Point",
]


@needs_rosbags
@pytest.mark.parametrize("version", [8, 9])
@pytest.mark.parametrize("msgtype", MSG_TYPES, ids=lambda m: m.rsplit("/", 1)[-1])
def test_rosbag_round_trip_gives_the_recording_and_the_same_curve(tmp_path, msgtype, version):
    points, times = _recording("helix")
    bag = _write_bag(tmp_path / "bag", {"/demo": (msgtype, points, times)}, version=version)
    demo = load_demonstration(bag)
    np.testing.assert_array_equal(demo.points, points)
    expected_times = _bag_times(times)
    np.testing.assert_allclose(demo.times, expected_times, rtol=1e-15, atol=0.0)
    curve = Curve.from_demonstration(demo, spacing=SPACING)
    _assert_same_fit(curve, Curve.from_points(points, SPACING, times=expected_times), times_rtol=1e-15)
    assert curve.source == str(bag)


@needs_rosbags
@pytest.mark.parametrize("storage, suffix", [("SQLITE3", ".db3"), ("MCAP", ".mcap")])
def test_rosbag_storage_file_path_reads_its_bag(tmp_path, storage, suffix):
    points, times = _recording("half_ellipse")
    bag = _write_bag(tmp_path / "bag", {"/pose": ("geometry_msgs/msg/PoseStamped", points, times)},
                     storage=rosbag2.StoragePlugin[storage])  # fmt: skip
    (storage_file,) = bag.glob(f"*{suffix}")
    demo = load_demonstration(storage_file)
    np.testing.assert_array_equal(demo.points, points)
    np.testing.assert_allclose(demo.times, _bag_times(times), rtol=1e-15, atol=0.0)


@pytest.fixture(scope="module")
def two_pose_bag(tmp_path_factory):
    helix, helix_t = _recording("helix")
    ellipse, ellipse_t = _recording("half_ellipse")
    topics = {
        "/arm/pose": ("geometry_msgs/msg/PoseStamped", helix, helix_t),
        "/tool/pose": ("geometry_msgs/msg/PoseStamped", ellipse, ellipse_t),
        "/chatter": ("std_msgs/msg/String", 3),
    }
    return _write_bag(tmp_path_factory.mktemp("bags") / "two_poses", topics)


@needs_rosbags
def test_rosbag_with_two_pose_topics_needs_topic(two_pose_bag):
    _raises_naming(two_pose_bag, load_demonstration, two_pose_bag, contains=("topic=", "/arm/pose", "/tool/pose"))


@needs_rosbags
@pytest.mark.parametrize("topic, name", [("/arm/pose", "helix"), ("/tool/pose", "half_ellipse")])
def test_rosbag_topic_selects_the_topic(two_pose_bag, topic, name):
    points, times = _recording(name)
    demo = load_demonstration(two_pose_bag, topic=topic)
    np.testing.assert_array_equal(demo.points, points)
    np.testing.assert_allclose(demo.times, _bag_times(times), rtol=1e-15, atol=0.0)


@needs_rosbags
@pytest.mark.parametrize("topic", ["/missing", "/chatter"])
def test_rosbag_unknown_or_unsupported_topic_lists_the_topics(two_pose_bag, topic):
    _raises_naming(two_pose_bag, load_demonstration, two_pose_bag, topic=topic,
                   contains=(topic, "/arm/pose", "/tool/pose", "/chatter"))  # fmt: skip


@needs_rosbags
@pytest.mark.parametrize("option", [{"columns": ["x", "y", "z"]}, {"columns": [0, 1]}, {"time_column": "t"}])
def test_rosbag_refuses_csv_options(two_pose_bag, option):
    _raises_naming(two_pose_bag, load_demonstration, two_pose_bag, topic="/arm/pose", contains=("CSV files",), **option)


# ------------------------------------------------------------ Curve.save/load
CURVES = {
    "from_points-with-times": lambda: _reference("helix", True),
    "from_points-no-times": lambda: _reference("half_ellipse", False),
    "library-arc": library.arc,
}


@pytest.fixture(scope="module", params=list(CURVES))
def curve(request):
    return CURVES[request.param]()


def _evaluation_points(curve: Curve) -> np.ndarray:
    length = curve.length
    inside = np.linspace(0.0, length, 1001)
    outside = np.array([-0.2, -1e-3, -1e-12, length + 1e-12, length + 1e-3, length + 0.2])
    return np.concatenate([inside, outside, curve.segments.breaks, curve.sample_s])


def test_save_load_is_bit_identical(tmp_path, curve):
    path = tmp_path / "curve.npz"
    curve.save(path)
    loaded = Curve.load(path)
    s = _evaluation_points(curve)
    for a, b in zip(curve.evaluate(s), loaded.evaluate(s)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(loaded.d3(s), curve.d3(s))
    assert loaded.length == curve.length
    np.testing.assert_array_equal(loaded.samples, curve.samples)
    np.testing.assert_array_equal(loaded.sample_s, curve.sample_s)
    if curve.sample_times is None:
        assert loaded.sample_times is None
    else:
        np.testing.assert_array_equal(loaded.sample_times, curve.sample_times)
    assert loaded.fit_report == curve.fit_report
    assert (loaded.spacing, loaded.basis, loaded.n_basis, loaded.degree) == (
        curve.spacing, curve.basis, curve.n_basis, curve.degree)  # fmt: skip
    assert loaded.fit_residual == curve.fit_residual
    assert loaded.source == curve.source != ""
    x = curve.position(0.3 * curve.length) + np.array([0.01, -0.02, 0.005])
    assert loaded.closest(x).s == curve.closest(x).s


def test_saved_curve_is_plain_numpy(tmp_path, curve):
    path = tmp_path / "curve.npz"
    curve.save(path)
    with np.load(path, allow_pickle=False) as data:
        entries = {k: data[k] for k in data.files}
    assert {"meta", "breaks", "control_points", "samples", "sample_s"} <= set(entries)
    assert ("sample_times" in entries) == (curve.sample_times is not None)
    assert all(arr.dtype != object for arr in entries.values())
    meta = json.loads(str(entries["meta"][()]))
    assert meta["format"] == "vf_envs curve" and meta["version"] == 1
    assert meta["source"] == curve.source


def test_save_is_atomic(tmp_path):
    arc = library.arc()
    path = tmp_path / "arc.npz"
    arc.save(path)
    first = path.read_bytes()
    arc.save(path)  # overwrite
    assert sorted(os.listdir(tmp_path)) == ["arc.npz"]
    assert path.read_bytes() == first
    (tmp_path / "target").mkdir()
    with pytest.raises(OSError):
        arc.save(tmp_path / "target")
    assert sorted(os.listdir(tmp_path)) == ["arc.npz", "target"]
    assert os.listdir(tmp_path / "target") == []


def _rewrite_meta(path: Path, **changes) -> None:
    with np.load(path, allow_pickle=False) as data:
        entries = {k: data[k] for k in data.files}
    meta = json.loads(str(entries["meta"][()]))
    meta.update(changes)
    entries["meta"] = np.array(json.dumps(meta))
    np.savez(path, **entries)


@pytest.mark.parametrize("changes, fragment", [({"version": 2}, "version 2"), ({"format": "other"}, "not a saved")])
def test_load_refuses_other_versions_and_formats(tmp_path, changes, fragment):
    path = tmp_path / "arc.npz"
    library.arc().save(path)
    _rewrite_meta(path, **changes)
    _raises_naming(path, Curve.load, path, contains=(fragment,))


# ------------------------------------------------------------------ bad files
BAD_CSV = {
    # name: (content, line named in the message or None, fragments)
    "empty": (b"", None, ("no data rows",)),
    "comments-only": (b"# nothing\n\n", None, ("no data rows",)),
    "header-only": (b"t,x,y,z\n", None, ("no data rows",)),
    "ragged": (b"t,x,y,z\n0,0,0,0\n1,1,1,1\n2,2,2\n3,3,3,3\n", 4, ("4 values",)),
    "ragged-no-header": (b"0,0,0,0\n1,1,1,1\n2,2,2\n3,3,3,3\n", 3, ("4 values",)),
    "long-row": (b"x,y\n0,0\n1,1,1\n", 3, ()),
    "non-numeric": (b"t,x,y,z\n0,0,0,0\n1,1,1,1\n2,2,abc,2\n", 4, ("non-numeric",)),
    "empty-value": (b"t,x,y,z\n0,0,0,0\n1,1,,1\n", 3, ("non-numeric",)),
    "nan-position": (b"t,x,y,z\n0,0,0,0\n1,1,1,1\n2,2,nan,2\n3,3,3,3\n", 4, ("NaN",)),
    "nan-time": (b"t,x,y,z\n0,0,0,0\n1,1,1,1\nnan,2,2,2\n", 4, ("NaN",)),
    "inf-no-header": (b"0,0,0\n1,inf,1\n2,2,2\n", 2, ()),
    "duplicate-columns": (b"t,x,y,X\n0,0,0,0\n1,1,1,1\n", 1, ("duplicate", "x")),
    "not-utf8": (b"t,x,y,z\n0,0,0,0\n\xff\xfe,1,1,1\n", 3, ("UTF-8",)),
    "one-position": (b"t,x,y,z\n0,1,2,3\n1,1,2,3\n2,1,2,3\n", None, ("fewer than two distinct positions",)),
    "one-row": (b"x,y\n0,0\n", None, ("two",)),
    "times-decrease": (b"t,x,y,z\n0,0,0,0\n1,1,1,1\n0.5,2,2,2\n3,3,3,3\n", 4, ("non-decreasing",)),
    "times-decrease-after-comments": (b"# c\nt,x,y,z\n\n0,0,0,0\n# c\n1,1,1,1\n0.5,2,2,2\n", 7, ("non-decreasing",)),
    "no-x-y-columns": (b"a,b,c\n0,0,0\n1,1,1\n", None, ("columns=",)),
    "five-unnamed-columns": (b"0,0,0,0,0\n1,1,1,1,1\n", None, ("columns=",)),
}


@pytest.mark.parametrize("case", list(BAD_CSV))
def test_bad_csv_names_file_and_line(tmp_path, case):
    content, line, fragments = BAD_CSV[case]
    path = tmp_path / f"{case}.csv"
    path.write_bytes(content)
    _raises_naming(path, load_demonstration, path, line=line, contains=fragments)


GOOD_CSV = b"t,x,y,z\n0,0,0,0\n1,1,1,1\n2,2,2,3\n"

BAD_CSV_OPTIONS = {
    "missing-column-by-name": ({"columns": ["px", "py", "pz"]}, ("'px'", "t, x, y, z")),
    "missing-time-column": ({"time_column": "stamp"}, ("'stamp'",)),
    "column-index-out-of-range": ({"columns": [1, 2, 9]}, ("index 9",)),
    "time-index-out-of-range": ({"time_column": -1}, ("index -1",)),
    "topic-for-csv": ({"topic": "/pose"}, ("topic=",)),
}


@pytest.mark.parametrize("case", list(BAD_CSV_OPTIONS))
def test_bad_csv_options_name_the_file(tmp_path, case):
    options, fragments = BAD_CSV_OPTIONS[case]
    path = tmp_path / "demo.csv"
    path.write_bytes(GOOD_CSV)
    _raises_naming(path, load_demonstration, path, contains=fragments, **options)


def test_names_on_a_headerless_csv_are_refused(tmp_path):
    path = _write_csv(tmp_path / "plain.csv", [np.arange(3.0), np.arange(3.0)])
    _raises_naming(path, load_demonstration, path, columns=["x", "y"], contains=("header",))


@pytest.mark.parametrize("loader", [load_demonstration, Curve.load], ids=["load_demonstration", "Curve.load"])
def test_missing_file_is_named(tmp_path, loader):
    _raises_naming(tmp_path / "nowhere.npz", loader, tmp_path / "nowhere.npz")


def _saved_arc(d: Path) -> Path:
    library.arc().save(d / "arc.npz")
    return d / "arc.npz"


def _truncated(d: Path) -> Path:
    raw = _saved_arc(d).read_bytes()
    (d / "half.npz").write_bytes(raw[: len(raw) // 2])
    return d / "half.npz"


BAD_NUMPY = {
    # name: (writer(dir) -> path, load_demonstration kwargs, fragments)
    "npz-without-usable-entries": (lambda d: _npz(d, foo=np.zeros(3), bar=np.ones(2)), {}, ("points", "bar, foo")),
    "npz-empty": (lambda d: _npz(d), {}, ("none",)),
    "npz-damaged": (_truncated, {}, ("not a readable",)),
    "npz-not-a-zip": (lambda d: _raw(d / "data.npz", b"hello"), {}, ("not a readable",)),
    "npz-saved-curve": (_saved_arc, {}, ("Curve.load",)),
    "npz-1d-points": (lambda d: _npz(d, points=np.arange(10.0)), {}, ("shape",)),
    "npz-nan-row": (lambda d: _npz(d, points=np.r_[np.eye(3), [[np.nan, 0, 0]]]), {}, ("NaN", "row 3")),
    "npz-times-wrong-length": (lambda d: _npz(d, points=np.eye(3), times=np.arange(2.0)), {}, ("times",)),
    "npz-times-decrease": (lambda d: _npz(d, points=np.eye(3), times=[0.0, 2.0, 1.0]), {}, ("row 2",)),
    "npz-text": (lambda d: _npz(d, points=np.array([["a", "b"], ["c", "d"]])), {}, ("must hold real numbers",)),
    "npz-columns-option": (lambda d: _npz(d, points=np.eye(3)), {"columns": [0, 1]}, ("CSV",)),
    "npz-topic-option": (lambda d: _npz(d, points=np.eye(3)), {"topic": "/pose"}, ("topic=",)),
    "npy-(10,5)": (lambda d: _npy(d, np.zeros((10, 5))), {}, ("(10, 5)",)),
    "npy-1d": (lambda d: _npy(d, np.arange(4.0)), {}, ("(4,)",)),
    "npy-bool": (lambda d: _npy(d, np.ones((4, 3), dtype=bool)), {}, ("bool",)),
    "npy-one-position": (lambda d: _npy(d, np.ones((5, 3))), {}, ("fewer than two distinct positions",)),
    "npy-damaged": (lambda d: _raw(d / "data.npy", b"\x93NUMPY\x01\x00"), {}, ("not a readable",)),
}


@pytest.mark.parametrize("case", list(BAD_NUMPY))
def test_bad_numpy_file_names_the_file(tmp_path, case):
    writer, options, fragments = BAD_NUMPY[case]
    path = writer(tmp_path)
    _raises_naming(path, load_demonstration, path, contains=fragments, **options)


BAD_CURVE_FILES = {
    "damaged": (_truncated, ("not a readable",)),
    "demonstration-npz": (lambda d: _npz(d, points=np.eye(3), times=np.arange(3.0)), ("load_demonstration",)),
    "no-meta": (lambda d: _npz(d, breaks=np.arange(3.0)), ("meta",)),
    "csv": (lambda d: _write_csv(d / "demo.csv", [np.arange(3.0), np.arange(3.0)], "x,y"), ("not a readable",)),
}


@pytest.mark.parametrize("case", list(BAD_CURVE_FILES))
def test_curve_load_of_bad_file_names_the_file(tmp_path, case):
    writer, fragments = BAD_CURVE_FILES[case]
    path = writer(tmp_path)
    _raises_naming(path, Curve.load, path, contains=fragments)


# ---------------------------------------------------------- no unpickling
_UNPICKLED: list[str] = []


def _tripwire_called(tag: str) -> str:
    _UNPICKLED.append(tag)
    return tag


class _Tripwire:
    """Unpickling one records it (loading this file with allow_pickle=True would)."""

    def __reduce__(self):
        return (_tripwire_called, ("unpickled",))


def _object_array(tripwire: bool) -> np.ndarray:
    return np.array([_Tripwire() if tripwire else object()], dtype=object)


MALICIOUS = {
    "points": lambda obj: {"points": obj},
    "times": lambda obj: {"points": np.eye(3), "times": obj},
    "x": lambda obj: {"x": obj, "y": np.arange(3.0)},
    "meta": lambda obj: {"meta": obj, "control_points": np.zeros((1, 2, 3))},
    "curve-entry": lambda obj: {"meta": np.array("{}"), "breaks": obj},
}


@pytest.mark.parametrize("tripwire", [False, True], ids=["object()", "tripwire"])
@pytest.mark.parametrize("layout", list(MALICIOUS))
@pytest.mark.parametrize("loader", [load_demonstration, Curve.load], ids=["load_demonstration", "Curve.load"])
def test_object_arrays_are_refused_not_unpickled(tmp_path, loader, layout, tripwire):
    path = tmp_path / "evil.npz"
    np.savez(path, **MALICIOUS[layout](_object_array(tripwire)))
    if tripwire:  # the file really is a pickle bomb
        with np.load(path, allow_pickle=True) as data:
            assert all(isinstance(data[k], np.ndarray) for k in data.files)
        assert _UNPICKLED == ["unpickled"]
        _UNPICKLED.clear()
    _raises_naming(path, loader, path)
    assert _UNPICKLED == []


def test_object_npy_is_refused_not_unpickled(tmp_path):
    path = tmp_path / "evil.npy"
    np.save(path, np.array([[_Tripwire()] * 3] * 3, dtype=object))
    _raises_naming(path, load_demonstration, path)
    assert _UNPICKLED == []


# ------------------------------------------------------- known library bugs
def test_npz_xyz_entries_of_different_lengths_name_the_file(tmp_path):
    path = _npz(tmp_path, x=np.arange(10.0), y=np.arange(10.0), z=np.arange(9.0))
    _raises_naming(path, load_demonstration, path)


def test_npz_2d_x_entry_is_refused(tmp_path):
    path = _npz(tmp_path, x=np.c_[np.arange(10.0), np.arange(10.0)], y=np.arange(10.0))
    _raises_naming(path, load_demonstration, path)


@pytest.mark.filterwarnings("ignore::numpy.exceptions.ComplexWarning")
@pytest.mark.parametrize("suffix", [".npy", ".npz"])
def test_complex_arrays_are_refused(tmp_path, suffix):
    arr = np.c_[np.arange(5.0), np.arange(5.0), np.zeros(5)] * (1 + 1j)
    path = _npy(tmp_path, arr) if suffix == ".npy" else _npz(tmp_path, points=arr)
    _raises_naming(path, load_demonstration, path)


def test_headerless_four_columns_keep_their_time_when_columns_are_given(tmp_path):
    points, times = _recording("half_ellipse")
    path = _csv_plain_txyz(tmp_path, points, times)
    _assert_demonstration(load_demonstration(path, columns=[1, 2, 3]), points, times)
