"""Atomic file writing (internal): a reader never sees a half-written file."""

from __future__ import annotations

import contextlib
import os
import tempfile
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import IO

__all__ = ["NPZ_ERRORS", "atomic_write", "check_regular_file", "json_safe", "make_shareable", "npz_declared_bytes",
           "read_npz", "read_text_lines"]

#: What reading the arrays of a damaged ``.npz`` (a zip archive) with ``np.load(allow_pickle=False)`` raises:
#: besides OSError, ValueError (pickled content) and BadZipFile, a changed byte gives zlib.error (a compressed
#: member), NotImplementedError (a compression method or zip version of its own: a RuntimeError) or RuntimeError
#: (the encryption flag), a cut one EOFError; KeyError: an entry missing.
NPZ_ERRORS = (OSError, ValueError, EOFError, KeyError, RuntimeError, zipfile.BadZipFile, zlib.error)


def make_shareable(path: str | os.PathLike[str]) -> None:
    """Give ``path`` the mode a new file gets (0666 minus the umask), not ``mkstemp``'s owner-only 0600."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w") -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success rename it over ``path``.

    On any exception the temporary file is removed and ``path`` is left as it
    was (absent or with its previous content).
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    make_shareable(tmp)  # mkstemp's 0600 would make shared results unreadable to others
    try:
        with os.fdopen(fd, mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def check_regular_file(path: str | os.PathLike[str], max_bytes: int) -> int:
    """The size of ``path`` if it is a regular file of at most ``max_bytes``; else a one-line ``VFError``.

    Checked with ``stat`` before anything is read: a FIFO, a device or a directory is refused without
    opening it (a FIFO would block the read, ``/dev/zero`` never end it).
    """
    import stat as stat_module

    from vf_envs.errors import VFError

    try:
        info = os.stat(path)
    except OSError as exc:
        raise VFError(f"cannot read {str(path)!r}: {exc.strerror or exc}") from exc
    if not stat_module.S_ISREG(info.st_mode):
        raise VFError(f"{str(path)!r} is not a regular file")
    if info.st_size > max_bytes:
        raise VFError(f"{str(path)!r} has {info.st_size} bytes, more than the {max_bytes} allowed")
    return info.st_size


def npz_declared_bytes(source) -> int:
    """The bytes the members of a zip (``.npz``) file or file object declare, read from its directory only.

    Nothing is inflated: a small archive that declares gigabytes is refused before it costs them.
    Raises ``OSError`` or ``zipfile.BadZipFile`` for what is not a zip file.
    """
    with zipfile.ZipFile(source) as archive:
        return sum(info.file_size for info in archive.infolist())


def read_npz(path: str | os.PathLike[str], max_bytes: int, what: str = "file") -> dict:
    """Every array of the ``.npz`` file ``path``, checked before it is read; else a one-line ``VFError``.

    A regular file of at most ``max_bytes`` (:func:`check_regular_file`) whose members declare at most
    ``max_bytes`` in all (:func:`npz_declared_bytes`); nothing is unpickled. The message names the file
    and the kind of problem, never its content.
    """
    import numpy as np

    from vf_envs.errors import VFError

    check_regular_file(path, max_bytes)
    try:
        declared = npz_declared_bytes(path)
    except NPZ_ERRORS as exc:
        raise VFError(f"{str(path)!r} is not a readable .npz file ({type(exc).__name__})") from None
    if declared > max_bytes:
        raise VFError(f"{str(path)!r} declares {declared} bytes of arrays, more than a {what} can have ({max_bytes})")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except NPZ_ERRORS as exc:
        raise VFError(f"{str(path)!r} is not a readable .npz file ({type(exc).__name__})") from None


#: [bytes] the largest text file read (a 1 kHz recording of an hour as CSV is about 150 MB).
MAX_TEXT_BYTES = 1 << 30


def read_text_lines(path: str | os.PathLike[str]) -> list[str]:
    """Lines of a UTF-8 text file; undecodable bytes raise a ``VFError`` naming the file and line.

    Checked first (:func:`check_regular_file`): a FIFO or a device is refused, not read until it ends.
    """
    from vf_envs.errors import VFError

    check_regular_file(path, MAX_TEXT_BYTES)
    raw = Path(path).read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise VFError(f"{str(path)!r} is not UTF-8 text (undecodable byte on line {line})") from exc
    return text.splitlines()


def json_safe(value):
    """``value`` with numpy scalars turned into Python ones and NaN/inf into None (strict JSON)."""
    import math

    import numpy as np

    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value
