"""Demonstrations: recorded end-effector paths read from files.

A :class:`Demonstration` is what a kinesthetic teaching session leaves
behind -- positions [m] and, usually, their time stamps [s] -- and what
:meth:`vf_envs.curves.Curve.from_demonstration` turns into a fixture curve
(paper Sec. II-A). :func:`load_demonstration` dispatches on the file's
extension (checked against its first bytes; an unknown extension is refused
without reading the file) and reads these layouts (:data:`LAYOUTS`, one line
each in docs/guides/demonstration.md):

* **CSV** (``.csv``, ``.txt``), with or without a header line. With a
  header, the columns are chosen by name (default ``x, y, z`` and the time
  ``t`` when present); without one, by position (default ``t, x, y, z`` for
  four columns, ``x, y, z`` for three, ``x, y`` for two). ``columns=`` and
  ``time_column=`` take names or 0-based indices. Lines starting with ``#``
  are comments.
* **NumPy** ``.npy`` -- an (n, 2) or (n, 3) array of positions, (n, 4) with
  the time first, or poses (below) -- and ``.npz`` with positions under
  ``points``, ``positions``, ``position``, ``pos`` or ``x`` (an (n, 3) or
  (n, 2) array; (3, n) is read transposed and said so), or 1-D ``x, y[, z]``;
  or poses under ``O_T_EE``, ``pose``, ``poses`` or ``T``; times under
  ``times``, ``time``, ``t`` or ``timestamps``. ``field=`` names the entry.
  Nothing is unpickled.
* **Poses**: libfranka's ``O_T_EE``, 16 numbers per sample, a column-major
  4x4 homogeneous transform (translation in elements 12-14), or (n, 4, 4)
  matrices; the position is the translation. The layout (column- or
  row-major) is detected from where the (0, 0, 0, 1) row is, and stated in
  :attr:`Demonstration.layout`.
* **MATLAB** ``.mat`` (v4-v7 through ``scipy.io.loadmat``; v7.3, which is
  HDF5, through ``h5py``: ``pip install vf-envs[mat]``): the arrays are found
  by the same names, in struct fields too; a struct array of several
  recordings (the Panda Co-Manipulation Dataset's ``symbol_data(i).pos``,
  3 x T) takes ``index=``. ``field=`` names the variable or field
  (``"symbol_data.pos"``, or ``"pos"``).
* **ROS 2 bags** (a bag directory, or its ``.db3`` / ``.mcap`` file) through
  the optional ``rosbags`` package (``pip install vf-envs[ros]``): one topic
  of ``geometry_msgs`` ``PoseStamped``, ``TransformStamped``,
  ``PointStamped`` or ``Point``; times are the header stamps (the record
  time for ``Point``).

Every file is checked before it is read: a regular file (a FIFO, a device or
a directory other than a bag is refused without opening it) of at most
:data:`MAX_DEMONSTRATION_BYTES`, whose arrays declare no more than that
(zip members and MATLAB variables are sized before they are inflated).
Every problem raises a :class:`~vf_envs.errors.VFError` of one line that
names the file, the line, row or entry, and the kind of problem -- never the
file's content.
"""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vf_envs._io import check_regular_file, read_npz, read_text_lines
from vf_envs._validation import points_array, times_array
from vf_envs.errors import VFError

__all__ = ["LAYOUTS", "MAX_DEMONSTRATION_BYTES", "ROS_MESSAGE_TYPES", "Demonstration", "column_names",
           "load_demonstration", "read_csv_table"]

#: [bytes] the largest demonstration file read, and the most its arrays may declare: an hour at 1 kHz of
#: (t, x, y, z) is 115 MB as float64, about 220 MB as CSV text.
MAX_DEMONSTRATION_BYTES = 256 << 20

#: The file types :func:`load_demonstration` reads, by extension, with the first bytes each must start with
#: (None: text, which must not start with a binary type's bytes).
FILE_TYPES = {".csv": None, ".txt": None, ".npy": (b"\x93NUMPY",), ".npz": (b"PK\x03\x04", b"PK\x05\x06"),
              ".mat": (b"MATLAB",)}  # fmt: skip

#: Entry names of the array layouts, in the order they are looked for (case-insensitive).
POSITION_NAMES = ("points", "positions", "position", "pos", "x")
POSE_NAMES = ("o_t_ee", "pose", "poses", "transforms")
TIME_NAMES = ("times", "time", "t", "timestamps", "stamps")

#: One line per layout :func:`load_demonstration` recognises (docs/guides/demonstration.md lists them).
LAYOUTS = {
    "csv": "CSV with a header x, y[, z][, t] (or columns=), or 2-4 unnamed columns [t,] x, y[, z]",
    "npy": ".npy of shape (n, 2), (n, 3), (n, 4) = [t, x, y, z], (n, 16) or (n, 4, 4) poses",
    "positions": f"an (n, 3) / (n, 2) array (or (3, n), read transposed) named {', '.join(POSITION_NAMES)}",
    "xyz": "1-D arrays x, y[, z] of one length",
    "O_T_EE": "libfranka's O_T_EE: (n, 16) column-major 4x4 poses, translation in elements 12-14; or (n, 4, 4)",
    "times": f"optional 1-D times named {', '.join(TIME_NAMES)}, as long as the positions",
    "mat": "MATLAB .mat: the same names as variables or struct fields; a struct array of recordings takes index=",
    "rosbag": "ROS 2 bag: one topic of PoseStamped, TransformStamped, PointStamped or Point",
}

#: ROS message types :func:`load_demonstration` reads, with the field path of the position.
ROS_MESSAGE_TYPES = {
    "geometry_msgs/msg/PoseStamped": ("pose", "position"),
    "geometry_msgs/msg/TransformStamped": ("transform", "translation"),
    "geometry_msgs/msg/PointStamped": ("point",),
    "geometry_msgs/msg/Point": (),
}


@dataclass(frozen=True, eq=False)
class Demonstration:
    """A recorded path.

    Attributes:
        points: (n, 3) positions [m] (2-D input is lifted to z = 0), read-only.
        times: (n,) non-decreasing time stamps [s], read-only, or None.
        source: where it came from (a path, or a description).
        layout: what was read, when the file's layout had to be recognised
            (e.g. "O_T_EE (n, 16), column-major: translation of each pose").
    """

    points: np.ndarray
    times: np.ndarray | None = None
    source: str = ""
    layout: str = ""

    def __post_init__(self) -> None:
        pts = points_array(self.points)
        if not (np.linalg.norm(np.diff(pts, axis=0), axis=1) > 0.0).any():
            raise VFError(f"{self.source or 'the demonstration'}: fewer than two distinct positions")
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        if self.times is not None:
            t = times_array(self.times, pts.shape[0])
            t.setflags(write=False)
            object.__setattr__(self, "times", t)
        object.__setattr__(self, "source", str(self.source))
        object.__setattr__(self, "layout", str(self.layout))

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write atomically as ``.npz`` (``points``, ``times``) or ``.csv`` (``t,x,y,z``).

        :func:`load_demonstration` reads both back.
        """
        from vf_envs._io import atomic_write

        suffix = Path(path).suffix.lower()
        if suffix == ".npz":
            arrays = {"points": np.asarray(self.points)}
            if self.times is not None:
                arrays["times"] = np.asarray(self.times)
            with atomic_write(path, "wb") as fh:
                np.savez_compressed(fh, **arrays)
        elif suffix == ".csv":
            with atomic_write(path) as fh:
                fh.write(f"# {self.source}\n" if self.source else "")
                has_t = self.times is not None
                fh.write("t,x,y,z\n" if has_t else "x,y,z\n")
                rows = np.column_stack([self.times, self.points]) if has_t else self.points
                for row in rows:
                    fh.write(",".join(repr(float(v)) for v in row) + "\n")
        else:
            raise VFError(f"a demonstration is saved as .npz or .csv, not {suffix or 'a file without suffix'!r}")


def load_demonstration(
    path: str | os.PathLike[str],
    *,
    columns: Sequence[str | int] | None = None,
    time_column: str | int | bool | None = None,
    topic: str | None = None,
    field: str | None = None,
    index: int | None = None,
) -> Demonstration:
    """Read a recorded path from a CSV, ``.npy``/``.npz``, MATLAB ``.mat`` file or ROS 2 bag.

    Args:
        path: the file (or bag directory).
        columns: CSV only: the position columns (2 or 3), as header names or
            0-based indices; default as in the module docstring.
        time_column: CSV only: the time column (name or index), False for
            none; default ``t`` by name, or the first of four unnamed columns.
        topic: ROS 2 bags only: the topic; optional when the bag has exactly
            one topic of a supported type.
        field: ``.npz`` / ``.mat`` only: the entry holding the positions or
            poses (for ``.mat`` a variable, a struct field ``"pos"`` or a
            path ``"symbol_data.pos"``); default: the first of the names in
            the module docstring.
        index: ``.mat`` only: which recording of a struct array (0-based);
            required when the file holds several.

    Raises:
        VFError: see the module docstring.
    """
    p = Path(path)
    if not p.exists() and not p.is_symlink():
        raise VFError(f"no demonstration file at {str(p)!r}")
    suffix = p.suffix.lower()
    if p.is_dir() or suffix in (".db3", ".mcap"):
        _only(p, "ROS 2 bags", columns=columns, time_column=time_column, field=field, index=index)
        return _load_rosbag(p, topic)
    if suffix not in FILE_TYPES:
        raise VFError(f"{str(p)!r}: a demonstration is a {', '.join(FILE_TYPES)} file or a ROS 2 bag (.db3, .mcap, or "
                      f"its directory), not {suffix or 'a file without an extension'!r}")  # fmt: skip
    check_regular_file(p, MAX_DEMONSTRATION_BYTES)
    _check_magic(p, suffix)
    if suffix in (".npy", ".npz"):
        _only(p, "NumPy files", columns=columns, time_column=time_column, topic=topic, index=index)
        return _load_numpy(p, field)
    if suffix == ".mat":
        _only(p, "MATLAB files", columns=columns, time_column=time_column, topic=topic)
        return _load_mat(p, field, index)
    _only(p, "CSV files", topic=topic, field=field, index=index)
    return _load_csv(p, columns, time_column)


#: Which files each option of :func:`load_demonstration` applies to.
_OPTION_FILES = {"columns": "CSV files", "time_column": "CSV files", "topic": "ROS 2 bags",
                 "field": ".npz and .mat files", "index": ".mat files"}  # fmt: skip


def _only(p: Path, kind: str, **others: Any) -> None:
    """Refuse the options that do not apply to this kind of file."""
    for name, value in others.items():
        if value is not None:
            raise VFError(f"{name}= applies to {_OPTION_FILES[name]}; {str(p)!r} is one of the {kind}")


def _check_magic(p: Path, suffix: str) -> None:
    """The file's first bytes agree with its extension (a binary file is not read as text, nor the reverse)."""
    with open(p, "rb") as fh:
        head = fh.read(8)
    expected = FILE_TYPES[suffix]
    if expected is None:
        for other, magics in FILE_TYPES.items():
            if magics and head.startswith(magics):
                raise VFError(f"{str(p)!r} is named {suffix} but holds a {other} file: rename it")
        if head.startswith(b"\x89HDF"):
            raise VFError(f"{str(p)!r} is named {suffix} but holds an HDF5 file")
        return
    if head and not head.startswith(expected) and not (suffix == ".mat" and _is_v4_mat(head)):
        raise VFError(f"{str(p)!r} is not a readable {suffix} file (it does not start as one does)")


def _is_v4_mat(head: bytes) -> bool:
    """A MATLAB v4 file starts with its first variable's type code, a small int32 (either byte order)."""
    return len(head) >= 4 and (head[1:4] == b"\x00\x00\x00" or head[:2] == b"\x00\x00")


# ---------------------------------------------------------------------- CSV
def read_csv_table(
    lines: list[str], path: Path, first_line: int = 1, header: bool = True
) -> tuple[list[str], np.ndarray, list[int]]:
    """(column names, numeric rows, line number of each row) of a CSV text.

    Lines that are blank or start with ``#`` are skipped. With ``header`` the
    first remaining line names the columns (duplicates refused); without,
    the names are "0", "1", .... Errors name the file and the line.
    """
    numbered = [(k, line) for k, line in enumerate(lines, start=first_line) if line.strip() and not line.startswith("#")]
    if header:
        if len(numbered) < 2:
            raise VFError(f"{str(path)!r} has no data rows")
        header_line, text = numbered[0]
        cols = [c.strip().lower() for c in next(csv.reader([text]))]
        duplicates = sorted({c for c in cols if cols.count(c) > 1})
        if duplicates:
            raise VFError(f"{str(path)!r}: duplicate column name(s) {column_names(duplicates)} on line {header_line}")
        body = numbered[1:]
    else:
        if not numbered:
            raise VFError(f"{str(path)!r} has no data rows")
        body = numbered
        cols = [str(i) for i in range(len(next(csv.reader([body[0][1]]))))]
    data = np.empty((len(body), len(cols)))
    for row_index, (k, text) in enumerate(body):
        row = next(csv.reader([text]))
        if len(row) != len(cols):
            raise VFError(f"{str(path)!r}: every row must have {len(cols)} values (line {k} has {len(row)})")
        for j, v in enumerate(row):
            data[row_index, j] = _number(v, path, k, j)
    return cols, data, [k for k, _ in body]


#: A number as a CSV writer writes one: ASCII digits, sign, point, exponent (no "1_000", no other scripts' digits).
_NUMBER = re.compile(r"\s*[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\s*|\s*[+-]?(inf|infinity|nan)\s*", re.IGNORECASE)

#: A column name worth quoting back: short, of letters, digits and a few signs.
_NAME = re.compile(r"[\w .\-\[\]()/]{1,40}", re.ASCII)


def _number(text: str, path: Path, line: int, column: int) -> float:
    if not _NUMBER.fullmatch(text):
        raise VFError(f"{str(path)!r}: non-numeric value in column {column + 1} of line {line}")
    return float(text)


def _is_number(text: str) -> bool:
    return _NUMBER.fullmatch(text) is not None


def column_names(cols: Sequence[str]) -> str:
    """The header's names for a message, or a note that it holds none (a file's content is not quoted)."""
    if cols and all(_NAME.fullmatch(c) for c in cols) and len(cols) <= 32:
        return ", ".join(cols)
    return f"{len(cols)} column(s), not named as columns are"


def _load_csv(p: Path, columns: Sequence[str | int] | None, time_column: str | int | bool | None) -> Demonstration:
    lines = read_text_lines(p)
    first = next((line for line in lines if line.strip() and not line.startswith("#")), None)
    if first is None:
        raise VFError(f"{str(p)!r} has no data rows")
    has_header = not all(_is_number(v) for v in next(csv.reader([first])))
    cols, data, line_of = read_csv_table(lines, p, header=has_header)
    if columns is None:
        if has_header:
            columns = [c for c in ("x", "y", "z") if c in cols]
            if columns[:2] != ["x", "y"]:
                raise VFError(f"{str(p)!r}: no columns named x and y (columns: {column_names(cols)}); pass columns=")
        else:
            layouts = {4: [1, 2, 3], 3: [0, 1, 2], 2: [0, 1]}
            if len(cols) not in layouts:
                raise VFError(f"{str(p)!r} has {len(cols)} unnamed columns; pass columns= (2 or 3 indices)")
            columns = layouts[len(cols)]
    xyz = [_column(c, cols, p, has_header) for c in columns]
    if len(xyz) not in (2, 3):
        raise VFError(f"{str(p)!r}: columns must name 2 or 3 position columns, got {list(columns)!r}")
    if time_column is None:
        if has_header:
            time_column = "t" if "t" in cols else False
        else:  # the first of four unnamed columns, unless it holds a position
            time_column = 0 if len(cols) == 4 and 0 not in xyz else False
    times = None if time_column is False else data[:, _column(time_column, cols, p, has_header)]
    points = data[:, xyz]
    bad = ~np.isfinite(points).all(axis=1)
    if times is not None:
        bad |= ~np.isfinite(times)
    if bad.any():
        raise VFError(f"{str(p)!r}: NaN or inf on line {line_of[int(np.argmax(bad))]}")
    return _demonstration(points, times, p, line_of)


def _column(name: str | int | bool, cols: list[str], p: Path, has_header: bool) -> int:
    if isinstance(name, bool):
        raise VFError(f"{str(p)!r}: a column is a name or an index, got {name!r}")
    if isinstance(name, (int, np.integer)):
        if not 0 <= int(name) < len(cols):
            raise VFError(f"{str(p)!r} has {len(cols)} columns; column index {name} does not exist")
        return int(name)
    if not isinstance(name, str):
        raise VFError(f"{str(p)!r}: a column is a name or an index, got {name!r}")
    if not has_header:
        raise VFError(f"{str(p)!r} has no header line: give columns by index, not {name!r}")
    key = name.strip().lower()
    if key not in cols:
        raise VFError(f"{str(p)!r} has no column {name!r} (columns: {column_names(cols)})")
    return cols.index(key)


def _demonstration(points: np.ndarray, times: np.ndarray | None, p: Path, line_of: list[int] | None = None,
                   layout: str = "") -> Demonstration:  # fmt: skip
    """Build, re-raising validation errors with the file (and the line of the first bad time)."""
    if times is not None and (np.diff(times) < 0).any():
        k = int(np.argmax(np.diff(times) < 0)) + 1
        where = f"line {line_of[k]}" if line_of is not None else f"row {k}"
        raise VFError(f"{str(p)!r}: times must be non-decreasing (first decrease on {where})")
    try:
        return Demonstration(points, times, str(p), layout)
    except VFError as exc:
        message = str(exc)
        raise VFError(message if message.startswith(str(p)) else f"{str(p)!r}: {message}") from exc


# -------------------------------------------------------------------- NumPy
def _load_numpy(p: Path, field: str | None) -> Demonstration:
    if p.suffix.lower() == ".npy":
        if field is not None:
            raise VFError(f"field= applies to .npz and .mat files; {str(p)!r} holds one array")
        arr = _read_npy(p)
        _real(arr, "the array", p)
        if arr.ndim == 2 and arr.shape[1] == 4:
            arr = arr.astype(np.float64)
            return _finish(arr[:, 1:], arr[:, 0], p, "")
        points, layout = _positions(arr, "the array", p)
        return _finish(points, None, p, layout)
    entries = read_npz(p, MAX_DEMONSTRATION_BYTES, "demonstration")
    if "meta" in entries and "control_points" in entries:
        raise VFError(f"{str(p)!r} is a saved curve, not a demonstration: use Curve.load")
    return _from_entries(entries, p, field)


def _read_npy(p: Path) -> np.ndarray:
    """The array of a ``.npy`` file, its header checked (shape x dtype within the bound) before the data is read."""
    try:
        with open(p, "rb") as fh:
            version = np.lib.format.read_magic(fh)
            read_header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            shape, _, dtype = read_header(fh)  # the header only
    except (OSError, ValueError, EOFError) as exc:
        raise VFError(f"{str(p)!r} is not a readable .npy file ({type(exc).__name__})") from None
    if dtype.hasobject:  # e.g. the Panda Co-Manipulation Dataset's symbol_data.npy: a pickled array of structs
        raise VFError(f"{str(p)!r} holds Python objects (a pickle), which are never loaded: save the positions as "
                      "numbers, or read the recording's .mat file")  # fmt: skip
    declared = int(np.prod(shape, dtype=np.float64)) * dtype.itemsize if dtype.itemsize else 0
    if declared > MAX_DEMONSTRATION_BYTES:
        raise VFError(f"{str(p)!r} declares {declared} bytes of data, more than the {MAX_DEMONSTRATION_BYTES} allowed")
    try:
        return np.load(p, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise VFError(f"{str(p)!r} is not a readable .npy file ({type(exc).__name__})") from None


def _lookup(entries: dict[str, np.ndarray], names: Sequence[str]) -> str | None:
    """The first entry named one of ``names`` (case-insensitive; a struct field by its own name or its path)."""
    lower: dict[str, str] = {}
    for k in entries:
        lower.setdefault(k.split(".")[-1].lower(), k)
        lower.setdefault(k.lower(), k)
    return next((lower[n.lower()] for n in names if n.lower() in lower), None)


def _from_entries(entries: dict[str, np.ndarray], p: Path, field: str | None, recording: str = "") -> Demonstration:
    """Positions (and times) from named arrays: the layouts of :data:`LAYOUTS` (``recording``: which one of a file's)."""
    where = f" [{recording}]" if recording else ""
    listed = ", ".join(sorted(entries)[:20]) or "none"
    if field is not None:
        key = field if field in entries else _lookup(entries, (field,))
        if key is None:
            raise VFError(f"{str(p)!r}{where} has no entry {field!r} (entries: {listed})")
        points, layout = _positions(entries[key], repr(key), p)
    else:
        key = _lookup(entries, POSITION_NAMES)
        arr = entries.get(key) if key is not None else None
        if arr is not None and np.ndim(arr) != 1 and key.split(".")[-1].lower() == "x" and _lookup(entries, ("y",)):
            raise VFError(f"{str(p)!r}{where}: entry {key!r} has shape {np.shape(arr)} beside an entry y: either x "
                          "holds the positions (n, 3), or x, y[, z] are 1-D")  # fmt: skip
        separate = _lookup(entries, ("x",)) is not None and _lookup(entries, ("y",)) is not None and (
            arr is None or np.ndim(arr) == 1)  # fmt: skip
        if separate:
            names = [_lookup(entries, (n,)) for n in ("x", "y", "z")]
            names = [n for n in names if n is not None]
            for k in names:
                _real(entries[k], repr(k), p)
            shapes = {k: entries[k].shape for k in names}
            if any(len(shape) != 1 for shape in shapes.values()) or len(set(shapes.values())) != 1:
                got = ", ".join(f"{k} {shape}" for k, shape in shapes.items())
                raise VFError(f"{str(p)!r}{where}: entries {', '.join(names)} must be 1-D of one length; got {got}")
            points, layout = np.column_stack([entries[k] for k in names]).astype(np.float64), ""
        elif key is not None:
            points, layout = _positions(arr, repr(key), p)
        else:
            key = _lookup(entries, POSE_NAMES)
            if key is None:
                raise VFError(f"{str(p)!r}{where}: no positions found: expected an entry named "
                              f"{', '.join(POSITION_NAMES + POSE_NAMES)} or 1-D x, y[, z], or field= "
                              f"(entries: {listed})")  # fmt: skip
            points, layout = _positions(entries[key], repr(key), p)
    time_key = _lookup({k: v for k, v in entries.items() if k != key}, TIME_NAMES)
    times = None
    if time_key is not None:
        times = entries[time_key]
        _real(times, f"the times {time_key!r}", p)
        times = np.asarray(times, dtype=np.float64).reshape(-1) if times.size == points.shape[0] else times
        if times.shape != (points.shape[0],):
            raise VFError(f"{str(p)!r}{where}: the times {time_key!r} have shape {np.shape(times)}, the positions "
                          f"{points.shape[0]} rows")  # fmt: skip
    return _finish(points, times, p, "; ".join(x for x in (layout, f"recording {recording}" if recording else "") if x))


def _positions(arr: Any, what: str, p: Path) -> tuple[np.ndarray, str]:
    """(n, 2|3) positions from an array of positions or poses, and what was recognised (empty if nothing was)."""
    arr = np.asarray(arr)
    _real(arr, what, p)
    arr = arr.astype(np.float64)
    if arr.ndim == 3 and arr.shape[1:] == (4, 4):
        return _translation(arr, what, p, f"{what} (n, 4, 4) poses", ("as stored", "transposed"))
    flat = arr.T if arr.ndim == 2 and arr.shape[0] == 16 and arr.shape[1] != 16 else arr
    if flat.ndim == 2 and flat.shape[1] == 16:  # libfranka: column-major, the translation in elements 12-14
        name = f"{what} ({'16, n' if flat is not arr else 'n, 16'}) poses"
        return _translation(flat.reshape(-1, 4, 4).transpose(0, 2, 1), what, p, name, ("column-major", "row-major"))
    if arr.ndim == 2 and arr.shape[1] in (2, 3):
        return arr, ""
    if arr.ndim == 2 and arr.shape[0] in (2, 3) and arr.shape[1] > 3:
        return arr.T.copy(), f"{what} ({arr.shape[0]}, n), read transposed"
    raise VFError(f"{str(p)!r}: {what} has shape {arr.shape}; positions are (n, 3) or (n, 2) (or 3 x n), poses "
                  "(n, 16) or (n, 4, 4)")  # fmt: skip


def _translation(m: np.ndarray, what: str, p: Path, name: str, orders: tuple[str, str]) -> tuple[np.ndarray, str]:
    """Translations of (n, 4, 4) homogeneous transforms ``m``, or of their transposes: whichever has (0, 0, 0, 1) below."""
    bottom = np.array([0.0, 0.0, 0.0, 1.0])
    if m.shape[0] == 0:
        raise VFError(f"{str(p)!r}: {what} holds no poses")
    if np.allclose(m[:, 3, :], bottom, atol=1e-6):
        return m[:, :3, 3].copy(), f"{name}, {orders[0]}: the translation of each pose"
    if np.allclose(m[:, :, 3], bottom, atol=1e-6):
        return m[:, 3, :3].copy(), f"{name}, {orders[1]}: the translation of each pose"
    raise VFError(f"{str(p)!r}: {what} are not homogeneous transforms (no row or column is (0, 0, 0, 1))")


def _finish(points: np.ndarray, times: Any, p: Path, layout: str) -> Demonstration:
    points = np.asarray(points, dtype=np.float64)
    times = None if times is None else np.asarray(times, dtype=np.float64)
    if points.ndim == 2:
        bad = ~np.isfinite(points).all(axis=1)
        if times is not None and times.shape == bad.shape:
            bad |= ~np.isfinite(times)
        if bad.any():
            raise VFError(f"{str(p)!r}: NaN or inf in row {int(np.argmax(bad))}")
    return _demonstration(points, times, p, layout=layout)


def _real(arr: np.ndarray, what: str, p: Path) -> None:
    """Refuse anything but integer or floating arrays (complex would lose its imaginary part)."""
    arr = np.asarray(arr)
    if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)) or arr.dtype == np.bool_:
        raise VFError(f"{str(p)!r}: {what} must hold real numbers, got dtype {arr.dtype}")


# ------------------------------------------------------------------- MATLAB
def _load_mat(p: Path, field: str | None, index: int | None) -> Demonstration:
    """A ``.mat`` file: its variables (struct fields flattened to dotted paths), then :func:`_from_entries`."""
    if index is not None and (isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0):
        raise VFError(f"{str(p)!r}: index must be an integer >= 0 (which recording), got {str(index)[:40]}")
    records = _read_mat_hdf5(p) if _is_hdf5(p) else _read_mat_scipy(p)  # v7.3 is HDF5 behind a 512-byte header
    if field is not None:
        records = [r for r in records if field in r[1] or _lookup(r[1], (field,)) is not None]
        if not records:
            raise VFError(f"{str(p)!r} has no numeric variable or struct field {field!r}")
    else:
        records = [r for r in records if _has_positions(r[1])] or records
    if not records:
        raise VFError(f"{str(p)!r} holds no numeric arrays")
    if index is None:
        if len(records) > 1:
            raise VFError(f"{str(p)!r} holds {len(records)} recordings ({records[0][0]} ... {records[-1][0]}): "
                          f"pass index= 0 to {len(records) - 1}")  # fmt: skip
        index = 0
    if index >= len(records):
        raise VFError(f"{str(p)!r} holds {len(records)} recording(s); index={index} does not exist")
    name, entries = records[int(index)]
    return _from_entries(entries, p, field, recording=name)


def _has_positions(entries: dict[str, np.ndarray]) -> bool:
    return _lookup(entries, POSITION_NAMES + POSE_NAMES) is not None


def _is_hdf5(p: Path) -> bool:
    with open(p, "rb") as fh:
        fh.seek(512)
        return fh.read(8) == b"\x89HDF\r\n\x1a\n"


def _read_mat_scipy(p: Path) -> list[tuple[str, dict[str, np.ndarray]]]:
    """(record name, {field: array}) of a v4-v7 file: one record per variable, or per element of a struct array."""
    import scipy.io

    try:
        listing = scipy.io.whosmat(p)  # names, shapes and classes, from the headers only
    except Exception as exc:  # noqa: BLE001 - scipy raises several types for damaged or foreign files
        raise VFError(f"{str(p)!r} is not a readable MATLAB file ({type(exc).__name__})") from None
    declared = sum(int(np.prod(shape, dtype=np.float64)) * 8 for _, shape, _ in listing)
    if declared > MAX_DEMONSTRATION_BYTES:
        raise VFError(f"{str(p)!r} declares {declared} bytes of data, more than the {MAX_DEMONSTRATION_BYTES} allowed")
    try:
        data = scipy.io.loadmat(p, squeeze_me=False, struct_as_record=True, mat_dtype=False, chars_as_strings=True)
    except Exception as exc:  # noqa: BLE001
        raise VFError(f"{str(p)!r} is not a readable MATLAB file ({type(exc).__name__})") from None
    loose: dict[str, np.ndarray] = {}
    records: list[tuple[str, dict[str, np.ndarray]]] = []
    for name, value in data.items():
        if name.startswith("__"):
            continue
        if isinstance(value, np.ndarray) and value.dtype.names:  # a struct (array): one record per element
            for k, element in enumerate(value.reshape(-1, order="F")):
                fields = {f"{name}.{f}": np.asarray(element[f]) for f in value.dtype.names
                          if _numeric(np.asarray(element[f]))}  # fmt: skip
                records.append((f"{name}({k + 1})" if value.size > 1 else name, fields))
        elif isinstance(value, np.ndarray) and _numeric(value):
            loose[name] = value
    return ([("", loose)] if loose else []) + records


def _numeric(a: np.ndarray) -> bool:
    return a.dtype.kind in "iuf" and a.size > 0


def _read_mat_hdf5(p: Path) -> list[tuple[str, dict[str, np.ndarray]]]:
    """A v7.3 (HDF5) file through h5py: its numeric datasets by path (MATLAB stores them transposed)."""
    try:
        import h5py
    except ImportError:  # pragma: no cover - depends on the installed extras
        raise VFError(f"{str(p)!r} is a MATLAB v7.3 (HDF5) file: reading it needs h5py (pip install vf-envs[mat])") from None
    found: dict[str, np.ndarray] = {}
    total = 0
    try:
        with h5py.File(p, "r") as f:
            def visit(name: str, obj: Any) -> None:
                nonlocal total
                if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "iuf" and not name.startswith("#"):
                    total += int(np.prod(obj.shape, dtype=np.float64)) * obj.dtype.itemsize
                    if total > MAX_DEMONSTRATION_BYTES:
                        raise VFError(f"{str(p)!r} declares more than the {MAX_DEMONSTRATION_BYTES} bytes allowed")
                    found[name.replace("/", ".")] = np.asarray(obj[()]).T

            f.visititems(visit)
    except VFError:
        raise
    except Exception as exc:  # noqa: BLE001 - h5py raises several types for damaged files
        raise VFError(f"{str(p)!r} is not a readable MATLAB v7.3 file ({type(exc).__name__})") from None
    return [("", found)] if found else []


# ------------------------------------------------------------------ ROS 2
def _load_rosbag(p: Path, topic: str | None) -> Demonstration:
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as exc:  # pragma: no cover - depends on the installed extras
        raise VFError("reading ROS 2 bags needs the 'rosbags' package: pip install vf-envs[ros]") from exc
    bag = p.parent if p.is_file() else p
    try:
        with AnyReader([bag]) as reader:
            usable = {c.topic: c.msgtype for c in reader.connections if c.msgtype in ROS_MESSAGE_TYPES}
            if topic is None:
                if len(usable) != 1:
                    listed = ", ".join(f"{t} ({m})" for t, m in sorted(usable.items())) or "none"
                    raise VFError(f"{str(p)!r}: pass topic=; topics of a supported type: {listed}")
                topic = next(iter(usable))
            if topic not in usable:
                present = ", ".join(sorted(f"{c.topic} ({c.msgtype})" for c in reader.connections)) or "none"
                raise VFError(f"{str(p)!r} has no topic {topic!r} of a supported type "
                              f"({', '.join(ROS_MESSAGE_TYPES)}); topics: {present}")  # fmt: skip
            connections = [c for c in reader.connections if c.topic == topic]
            fields = ROS_MESSAGE_TYPES[usable[topic]]
            points, times = [], []
            for connection, timestamp, raw in reader.messages(connections=connections):
                msg = reader.deserialize(raw, connection.msgtype)
                header = getattr(msg, "header", None)
                for name in fields:
                    msg = getattr(msg, name)
                points.append((msg.x, msg.y, msg.z))
                stamp = header.stamp if header is not None else None
                times.append(stamp.sec + 1e-9 * stamp.nanosec if stamp is not None else 1e-9 * timestamp)
    except VFError:
        raise
    except Exception as exc:  # rosbags raises its own error types for damaged or foreign files
        raise VFError(f"{str(p)!r} is not a readable ROS 2 bag ({type(exc).__name__}: {exc})") from exc
    if len(points) < 2:
        raise VFError(f"{str(p)!r}: topic {topic!r} has {len(points)} message(s); a demonstration needs two or more")
    order = np.argsort(np.asarray(times), kind="stable")
    return _demonstration(np.asarray(points, dtype=np.float64)[order], np.asarray(times)[order], p)
