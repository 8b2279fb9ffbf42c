"""numba's on-disk cache for the package's kernels, invalidated when any kernel source changes.

numba checks a cached function against its own source file only. The
package's kernels call one another across files (the tick loop of
:mod:`vf_envs.envs._ticks` inlines the fixture controller, the hand, the
sensors, Gauss-Newton and the curve evaluation), so an edit of
``control/loop.py`` would leave a stale tick loop in the cache. This module
puts a cache locator first in numba's list (``numba.core.caching.CacheImpl``'s
locator classes, the extension point numba's own IPython and zip-file
locators use): for a function defined in this package it takes the location
numba would choose (next to the source, or the user-wide cache directory
when the package directory is not writable, or ``NUMBA_CACHE_DIR``) and adds
to the source stamp a digest of every file of the package that defines
compiled code. Imported first by :mod:`vf_envs`, before any kernel is
defined. docs/design.md §1 (first run).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from numba.core import caching

__all__ = ["PACKAGE_DIR", "kernel_digest"]

#: The package's directory: functions defined under it get the package-wide stamp.
PACKAGE_DIR = Path(__file__).resolve().parent


def kernel_digest(root: Path = PACKAGE_DIR) -> str:
    """SHA-256 over the path and contents of every ``.py`` file under ``root`` that uses ``njit``."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        data = path.read_bytes()
        if b"njit" in data:
            digest.update(path.relative_to(root).as_posix().encode() + b"\0" + data + b"\0")
    return digest.hexdigest()


_DIGEST = kernel_digest()


class PackageStampLocator(caching._CacheLocator):
    """numba's own locator for the function, with :func:`kernel_digest` added to its source stamp."""

    def __init__(self, inner: caching._CacheLocator) -> None:
        self._inner = inner

    def ensure_cache_path(self) -> None:
        self._inner.ensure_cache_path()

    def get_cache_path(self) -> str:
        return self._inner.get_cache_path()

    def get_source_stamp(self):
        return (self._inner.get_source_stamp(), _DIGEST)

    def get_disambiguator(self) -> str:
        return self._inner.get_disambiguator()

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            inside = Path(py_file).resolve().is_relative_to(PACKAGE_DIR)
        except (OSError, ValueError):
            inside = False
        if not inside:
            return None
        for other in caching.CacheImpl._locator_classes:
            if other is cls:
                continue
            inner = other.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner)
        return None


if PackageStampLocator not in caching.CacheImpl._locator_classes and not os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
    caching.CacheImpl._locator_classes.insert(0, PackageStampLocator)
