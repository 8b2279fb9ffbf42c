"""The global nearest-point oracle as a phase updater (eq. 5 solved exactly).

Every tick s = argmin_{s∈[0,L]} |x - μ(s)| by :meth:`Curve.closest` (dense
grid + Newton), with ṡ and s̈ by backward differences. It is the reference
the other updaters approximate; across a Euclidean distance singularity it
jumps to the other branch in one tick, by design.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vf_envs._validation import positive_float
from vf_envs.curves import Curve
from vf_envs.phase.base import Diagnostics, PhaseUpdater, UpdaterConfig
from vf_envs.phase.registry import register_updater

__all__ = ["ExactConfig", "ExactUpdater"]


@dataclass(frozen=True)
class ExactConfig(UpdaterConfig):
    """Options of :class:`ExactUpdater`.

    Attributes:
        dt: period [s].
        tie_tolerance: distance difference under which two minima tie [m].
    """

    dt: float = 0.001
    tie_tolerance: float = 1e-4

    def __post_init__(self) -> None:
        super().__post_init__()
        positive_float("tie_tolerance", self.tie_tolerance)


@register_updater("exact")
class ExactUpdater(PhaseUpdater):
    """Global nearest point every tick.

    Diagnostics: ``residual`` is the distance |x - μ(s*)| [m]; ``converged``
    is False when the nearest point was ambiguous (near-tied minima).
    """

    Config = ExactConfig

    def prepare(self, curve: Curve, s0: float) -> None:
        pass

    def advance(self, x: np.ndarray, xdot: np.ndarray) -> tuple[float, float, float]:
        st, dt = self._state, self.config.dt
        hit = self._curve.closest(x, tie_tolerance=self.config.tie_tolerance)
        step = float(self._curve.phase_difference(hit.s, st.s))  # across a closed curve's seam: from L - ε to ε
        sdot = step / dt
        self._diagnostics = Diagnostics(1, hit.distance, not hit.ambiguous)
        return st.s + step, sdot, (sdot - st.sdot) / dt
