"""Replay-based comparison of phase updaters, and their per-update cost.

Two reproducible scenarios, chosen to show the two findings of the paper
without a robot in the loop:

* **near-centre pass** (Sec. II-C, III; Fig. 1): the EE crosses the centre
  of the center-reaching arc on a straight chord ``offset`` away from the
  osculating centre. The exact nearest point swings across the arc at
  ṡ* = r v / ε (eq. 10); a phase updater should not pass such a rate on to
  the reference trajectory (eq. 4).
* **target following** (Sec. IV-C): a hand lagging a target that moves
  along the 3.5 m monitor path at 7 cm/s, with a smooth 1 cm offset and
  velocity noise. Reported: how far each phase lags the exact nearest
  point, and the smoothness of s (DSJ, eq. 21).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from vf_envs.curves import Curve, library
from vf_envs.metrics import dimensionless_squared_jerk
from vf_envs.phase.base import PhaseUpdater
from vf_envs.phase.registry import make_updater
from vf_envs.phase.replay import replay
from vf_envs.phase.scenarios import Motion, arc_centre_pass, delayed_follow

#: Sample period of both scenarios: the 1 kHz control rate [s].
SAMPLE_DT = 0.001

__all__ = [
    "SAMPLE_DT",
    "UpdaterSummary",
    "compare_updaters",
    "default_updater_options",
    "time_updates",
]


def default_updater_options(name: str, task: str) -> dict[str, Any]:
    """Options used for ``name`` on the registered task ``task``: the task's own (the LQT's weights).

    :meth:`vf_envs.envs.tasks.Task.updater_options` decides them.
    """
    from vf_envs.envs.tasks import make_task  # the task owns its updaters' options; the envs import the updaters

    return make_task(task).updater_options(name)


@dataclass(frozen=True)
class UpdaterSummary:
    """One updater's results on both scenarios (units in the field names)."""

    updater: str
    pass_peak_sdot_m_s: float
    pass_peak_sddot_m_s2: float
    pass_dsj_s_integral: float
    follow_rms_lag_mm: float
    follow_mean_lag_mm: float
    follow_peak_sdot_m_s: float
    follow_dsj_s_integral: float
    follow_dsj_s_sum_1khz: float
    follow_mean_iterations: float
    median_update_us: float

    def as_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON-ready)."""
        return asdict(self)


def time_updates(updater: PhaseUpdater, curve: Curve, motion: Motion, s0: float, warmup: int = 50) -> np.ndarray:
    """Wall time of every ``update`` over ``motion`` [µs], after ``warmup`` calls.

    The warm-up (on the first samples, then a fresh reset) compiles the
    kernels and fills the caches, so the timings are of the steady state.
    """
    updater.reset(curve, s0)
    for i in range(min(warmup, motion.x.shape[0])):
        updater.update(motion.x[i], motion.xdot[i])
    updater.reset(curve, s0)
    out = np.empty(motion.x.shape[0])
    clock = time.perf_counter_ns
    for i in range(motion.x.shape[0]):
        t0 = clock()
        updater.update(motion.x[i], motion.xdot[i])
        out[i] = (clock() - t0) * 1e-3
    return out


def compare_updaters(
    updaters: Sequence[str] = ("gn", "lqt", "vm", "analytic", "exact"),
    *,
    offset: float = 0.001,
    pass_speed: float = 0.05,
    follow_speed: float = 0.07,
    seed: int = 0,
) -> tuple[list[UpdaterSummary], dict[str, dict[str, np.ndarray]]]:
    """Run both scenarios for each updater, replayed at the 1 kHz control rate.

    Returns:
        The summaries, and per updater the traces of the near-centre pass
        (``t``, ``s``, ``sdot``, ``s_exact``) for plotting.
    """
    sample_dt = SAMPLE_DT
    arc = library.arc()
    path = library.monitor_path()
    chord = arc_centre_pass(arc, offset, pass_speed, sample_dt)
    follow = delayed_follow(path, follow_speed, sample_dt, delay=0.2, wobble=0.01, noise=0.005, seed=seed)
    follow_exact = np.array([path.closest(x).s for x in follow.x[::10]])
    chord_exact = np.array([arc.closest(x).s for x in chord.x])

    summaries, traces = [], {}
    for name in updaters:
        upd = make_updater(name, **default_updater_options(name, "center_reaching"))
        p = replay(upd, arc, chord.x, chord.xdot, arc.closest(chord.x[0]).s, sample_dt=sample_dt)
        traces[name] = {"t": chord.t, "s": p.s, "sdot": p.sdot, "s_exact": chord_exact}

        upd = make_updater(name, **default_updater_options(name, "target_following"))
        f = replay(upd, path, follow.x, follow.xdot, follow_exact[0], sample_dt=sample_dt)
        lag = follow_exact - f.s[::10]
        stride = round(upd.dt / sample_dt)
        timing = time_updates(upd, path, Motion(*(a[::stride] for a in follow)), follow_exact[0])
        summaries.append(
            UpdaterSummary(
                updater=name,
                pass_peak_sdot_m_s=float(np.abs(p.sdot).max()),
                pass_peak_sddot_m_s2=float(np.abs(p.sddot).max()),
                pass_dsj_s_integral=dimensionless_squared_jerk(p.s, sample_dt, arc.length),
                follow_rms_lag_mm=1e3 * float(np.sqrt(np.mean(lag**2))),
                follow_mean_lag_mm=1e3 * float(np.mean(lag)),
                follow_peak_sdot_m_s=float(np.abs(f.sdot).max()),
                follow_dsj_s_integral=dimensionless_squared_jerk(f.s, sample_dt, path.length),
                follow_dsj_s_sum_1khz=dimensionless_squared_jerk(f.s, sample_dt, path.length, form="sum"),
                follow_mean_iterations=(float(f.iterations[f.iterations > 0].mean()) if (f.iterations > 0).any()
                                        else math.nan),  # no iterations ("gc"): NaN, without numpy's warning
                median_update_us=float(np.median(timing)),
            )
        )
    return summaries, traces
