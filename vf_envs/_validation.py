"""Small input checks shared by the package (internal).

They turn bad user input into a :class:`~vf_envs.errors.VFError` naming the
value and the allowed range, and return clean ``float64`` copies so that no
object keeps a reference to caller memory.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np

from vf_envs.errors import VFError

T = TypeVar("T")


def finite_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise VFError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise VFError(f"{name} must be finite, got {value!r}")
    return out


def positive_float(name: str, value: Any) -> float:
    """Return ``value`` as a float > 0, or raise naming ``name``."""
    out = finite_float(name, value)
    if out <= 0.0:
        raise VFError(f"{name} must be > 0, got {value!r}")
    return out


def bounded_float(name: str, value: Any, low: float, high: float, why: str, *, low_open: bool = False) -> float:
    """Return ``value`` as a float in [low, high] ((low, high] with ``low_open``), or raise.

    The error names ``name``, the range and ``why`` (what the bounds stand for).
    """
    out = finite_float(name, value)
    if out > high or out < low or (low_open and out == low):
        left = "(" if low_open else "["
        raise VFError(f"{name} must lie in {left}{low:g}, {high:g}], got {value!r} ({why})")
    return out


def nonnegative_float(name: str, value: Any) -> float:
    """Return ``value`` as a float >= 0, or raise naming ``name``."""
    out = finite_float(name, value)
    if out < 0.0:
        raise VFError(f"{name} must be >= 0, got {value!r}")
    return out


def integer(name: str, value: Any, minimum: int | None = None, maximum: int | None = None) -> int:
    """Return ``value`` as an int within ``[minimum, maximum]``, or raise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise VFError(f"{name} must be an integer, got {value!r}")
    out = int(value)
    if minimum is not None and out < minimum:
        raise VFError(f"{name} must be >= {minimum}, got {out}")
    if maximum is not None and out > maximum:
        raise VFError(f"{name} must be <= {maximum}, got {out}")
    return out


def boolean(name: str, value: Any) -> bool:
    """Return ``value`` if it is a bool (numpy's too), else raise: "no", "false" or 0 are not booleans."""
    if not isinstance(value, (bool, np.bool_)):
        raise VFError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def real_array(name: str, value: Any, what: str) -> np.ndarray:
    """A fresh float64 array of ``value``; refuses complex, boolean and non-numeric input (nothing is dropped)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise VFError(f"{name} must be {what} of numbers, got {value!r}") from exc
    if raw.dtype.kind not in "iuf" and not (raw.dtype.kind == "O" and raw.size == 0):
        if raw.dtype.kind == "O":  # ragged or mixed: let numpy try, then check what came out
            try:
                raw = np.array(value, dtype=np.float64)
            except (TypeError, ValueError) as exc:
                raise VFError(f"{name} must be {what} of numbers, got {value!r}") from exc
        else:
            kind = {"c": "complex", "b": "boolean"}.get(raw.dtype.kind, raw.dtype.name)
            raise VFError(f"{name} must be {what} of numbers (real ones), got {kind} values")
    return np.array(raw, dtype=np.float64)


def choice(name: str, value: Any, allowed: tuple[str, ...]) -> str:
    """Return ``value`` if it is one of ``allowed``, else raise listing them."""
    if not isinstance(value, str) or value not in allowed:
        raise VFError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {value!r}")
    return value


def vector3(name: str, value: Any) -> np.ndarray:
    """Return a fresh finite ``float64`` array of shape (3,), or raise."""
    arr = real_array(name, value, "a 3-vector")
    if arr.shape != (3,):
        raise VFError(f"{name} must have shape (3,), got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise VFError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def nonnegative_weights(name: str, value: Any) -> np.ndarray:
    """Return a per-axis weight as a fresh (3,) array: a scalar is broadcast."""
    arr = real_array(name, value, "a number or a 3-vector")
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise VFError(f"{name} must be a scalar or have shape (3,), got shape {arr.shape}")
    if not np.isfinite(arr).all() or (arr < 0).any():
        raise VFError(f"{name} must be finite and >= 0, got {arr.tolist()}")
    return arr


def times_array(times: Any, n: int) -> np.ndarray:
    """Validate time stamps of ``n`` samples: shape (n,), finite, non-decreasing (a fresh copy)."""
    arr = real_array("times", times, f"an ({n},) array")
    if arr.shape != (n,):
        raise VFError(f"times must have shape ({n},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise VFError("times contains NaN or inf")
    if (np.diff(arr) < 0).any():
        raise VFError(f"times must be non-decreasing (first decrease at index {int(np.argmax(np.diff(arr) < 0)) + 1})")
    return arr


def points_array(points: Any, name: str = "points") -> np.ndarray:
    """Validate a polyline: (n, 2) or (n, 3), finite; 2-D is lifted to z = 0.

    Returns a fresh ``float64`` array of shape (n, 3).
    """
    arr = real_array(name, points, "an (n, 2) or (n, 3) array")
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise VFError(f"{name} must have shape (n, 2) or (n, 3), got shape {arr.shape}")
    if arr.shape[0] < 2:
        raise VFError(f"{name} needs at least two points, got {arr.shape[0]}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        raise VFError(f"{name} contains NaN or inf (first at row {int(np.argmax(bad))})")
    if arr.shape[1] == 2:
        arr = np.column_stack([arr, np.zeros(arr.shape[0])])
    return arr


def build_config(config_cls: type[T], options: Mapping[str, Any], owner: str) -> T:
    """Instantiate the frozen dataclass ``config_cls`` from keyword options.

    Unknown keys raise a :class:`VFError` listing the accepted ones (instead of
    a ``TypeError`` or, worse, being silently ignored).
    """
    names = [f.name for f in dataclasses.fields(config_cls) if f.init]
    unknown = sorted(set(options) - set(names))
    if unknown:
        raise VFError(
            f"{owner} got unknown option(s) {', '.join(map(repr, unknown))}; "
            f"valid options are {', '.join(names)}"
        )
    return config_cls(**options)
