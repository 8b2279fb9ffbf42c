"""numba's on-disk cache for the package's kernels, in a directory named by a digest of every kernel file.

numba checks a cached function against its own source file only. The
package's kernels call one another across files (the tick loop of
:mod:`vf_envs.envs._ticks` inlines the fixture controller, the hand, the
sensors, the phase kernels and the curve evaluation), so an edit of
``control/loop.py`` would leave a stale tick loop in a per-file cache.
:func:`kernel` is ``numba.njit(cache=True, nogil=True)`` with numba's own
``NUMBA_CACHE_DIR`` setting (``numba.config.CACHE_DIR``) pointed, while the
function is decorated, at :data:`CACHE_DIR`: a directory named by
:func:`kernel_digest`, the SHA-256 of every file of the package that defines
compiled code. An edit of any of them names a new directory, so every
kernel compiles afresh; the two most recent other directories are kept
(processes still running an earlier version use them) and older ones
removed. No numba class is patched, and functions of one's own keep numba's
usual cache. docs/design.md §1 (first run).

Where: ``$NUMBA_CACHE_DIR/vf_envs-<digest>`` when the user sets it; else
``__pycache__/numba-<digest>`` next to the package's sources; else, when the
install is not writable, ``vf_envs/numba-<digest>`` in the user's cache
directory (``$XDG_CACHE_HOME``, or ``~/.cache``; ``%LOCALAPPDATA%`` on
Windows, ``~/Library/Caches`` on macOS).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

import numba
from numba.core import config

__all__ = ["CACHE_DIR", "PACKAGE_DIR", "cache_base", "kernel", "kernel_digest"]

#: The package's directory.
PACKAGE_DIR = Path(__file__).resolve().parent
#: Directories of earlier digests kept beside the current one.
KEEP_EARLIER = 2


def kernel_digest(root: Path = PACKAGE_DIR) -> str:
    """SHA-256 over the path and contents of every ``.py`` file under ``root`` that uses ``njit`` or :func:`kernel`."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        data = path.read_bytes()
        if b"njit" in data or b"@kernel" in data:
            digest.update(path.relative_to(root).as_posix().encode() + b"\0" + data + b"\0")
    return digest.hexdigest()


def _user_cache_home() -> Path:
    if sys.platform == "win32":
        return Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches"
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def cache_base() -> tuple[Path, str]:
    """(the directory that holds the digests' directories, their name prefix), by the rule of the module docstring."""
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR), "vf_envs-"
    local = PACKAGE_DIR / "__pycache__"
    if _writable(local):
        return local, "numba-"
    return _user_cache_home() / "vf_envs", "numba-"


def _prune(base: Path, prefix: str, current: Path) -> None:
    """Remove all but the :data:`KEEP_EARLIER` most recent other directories of ``prefix`` under ``base``."""
    try:
        others = [p for p in base.iterdir() if p.is_dir() and p.name.startswith(prefix) and p != current]
        others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
    except OSError:
        return
    for old in others[KEEP_EARLIER:]:
        shutil.rmtree(old, ignore_errors=True)


def _cache_dir() -> Path:
    base, prefix = cache_base()
    path = base / f"{prefix}{kernel_digest()[:20]}"
    if _writable(path):
        os.utime(path)  # the most recent digest in use
        _prune(base, prefix, path)
    return path


#: This version's kernel cache (numba falls back to its own locations if it cannot be written).
CACHE_DIR = _cache_dir()


@contextlib.contextmanager
def _cache_dir_set() -> Iterator[None]:
    saved = config.CACHE_DIR
    config.CACHE_DIR = str(CACHE_DIR)
    try:
        yield
    finally:
        config.CACHE_DIR = saved


def kernel(function: Callable | None = None, **options) -> Callable:
    """``numba.njit(cache=True, nogil=True, **options)``, cached in :data:`CACHE_DIR`.

    Use as ``@kernel`` or ``@kernel(fastmath=False)``.
    """

    def decorate(fn: Callable) -> Callable:
        with _cache_dir_set():
            return numba.njit(cache=True, nogil=True, **options)(fn)

    return decorate if function is None else decorate(function)
