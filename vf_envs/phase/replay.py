"""Replay recorded end-effector data through a phase updater."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from vf_envs._validation import positive_float
from vf_envs.curves import Curve
from vf_envs.errors import VFError
from vf_envs.phase.base import PhaseUpdater

__all__ = ["ReplayResult", "replay"]


@dataclass(frozen=True)
class ReplayResult:
    """Phase trajectories from :func:`replay`, one row per input sample.

    Row i is the state after the sample i was taken into account (after the
    update that consumed it, or propagated to it between updates).

    Attributes:
        s, sdot, sddot: (n,) phase [m], rate [m/s], acceleration [m/s²].
        iterations: (n,) solver iterations of the update at that sample (0
            where the state was only propagated).
        residual: (n,) the updater's residual measure (NaN where propagated).
        converged: (n,) bool (True where propagated).
        dt: sample period of the rows [s].
    """

    s: np.ndarray
    sdot: np.ndarray
    sddot: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    converged: np.ndarray
    dt: float


def replay(
    updater: PhaseUpdater,
    curve: Curve,
    xs: Any,
    xdots: Any,
    s0: float,
    *,
    sample_dt: float | None = None,
) -> ReplayResult:
    """Reset ``updater`` on ``curve`` at ``s0`` and feed it recorded samples.

    Args:
        updater: any registered updater (it is reset).
        curve: the fixture curve.
        xs: (n, 3) end-effector positions [m].
        xdots: (n, 3) end-effector velocities [m/s].
        s0: initial phase [m].
        sample_dt: period of the samples [s]; default: the updater's ``dt``.
            The updater's period must be an integer multiple of it: the
            updater then runs on every k-th sample and its state is
            propagated (:meth:`PhaseUpdater.propagate`) in between, as in a
            control loop faster than the updater.

    Raises:
        VFError: on mismatched or non-finite inputs, or a non-integer rate ratio.
    """
    x = np.array(xs, dtype=np.float64)
    xd = np.array(xdots, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3 or xd.shape != x.shape:
        raise VFError(f"xs and xdots must both have shape (n, 3); got {x.shape} and {xd.shape}")
    if not (np.isfinite(x).all() and np.isfinite(xd).all()):
        raise VFError("xs and xdots must be finite")
    sample_dt = updater.dt if sample_dt is None else positive_float("sample_dt", sample_dt)
    ratio = updater.dt / sample_dt
    stride = round(ratio)
    if stride < 1 or not math.isclose(ratio, stride, rel_tol=1e-9):
        raise VFError(
            f"the updater period {updater.dt} s must be an integer multiple of sample_dt {sample_dt} s"
        )
    n = x.shape[0]
    out = np.empty((n, 3))
    iterations = np.zeros(n, dtype=np.int64)
    residual = np.full(n, np.nan)
    converged = np.ones(n, dtype=bool)
    updater.reset(curve, s0)
    for i in range(n):
        k = i % stride
        if k == 0:
            st = updater.update(x[i], xd[i])
            diag = updater.diagnostics
            iterations[i], residual[i], converged[i] = diag.iterations, diag.residual, diag.converged
        else:
            st = updater.propagate(k * sample_dt)
        out[i] = st.s, st.sdot, st.sddot
    return ReplayResult(out[:, 0].copy(), out[:, 1].copy(), out[:, 2].copy(), iterations, residual, converged, sample_dt)
