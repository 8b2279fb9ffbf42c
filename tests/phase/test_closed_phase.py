"""The phase on a closed curve: every updater laps it, s in [0, L) with no jump at the seam; the checker says so.

The EE runs round the library's closed circle (r = 10 cm) for three laps at 0.1 m/s; the updaters' phase,
unwrapped, follows it, and in steady state the largest change of ṡ in the ticks at the seam is no larger (to
rounding) than in the ticks around it. An updater of one's own that clamps at the seam fails the checker's
``wrapping`` property; an open curve keeps the end clamp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from vf_envs.curves import library
from vf_envs.phase import Diagnostics, PhaseUpdater, UpdaterConfig, make_updater
from vf_envs.phase.checker import check_updater
from vf_envs.phase.kernels import domain

SPEED = 0.1


@pytest.fixture(scope="module")
def circle():
    return library.circle()


def _lap(updater, curve, laps=3.0, start_before=0.1):
    start = curve.length - start_before
    updater.reset(curve, start)
    n = int(laps * curve.length / SPEED / updater.dt)
    along = start + SPEED * updater.dt * np.arange(1, n + 1)
    s, sdot = np.empty(n), np.empty(n)
    for k, a in enumerate(along):
        st = updater.update(curve.position(a), SPEED * curve.d1(a))
        s[k], sdot[k] = st.s, st.sdot
    return along, s, sdot


@pytest.mark.parametrize("name", ["gn", "lqt", "vm", "analytic", "exact"])
def test_every_updater_laps_a_closed_circle(circle, name):
    upd = make_updater(name)
    along, s, sdot = _lap(upd, circle)
    assert (s >= 0.0).all() and (s < circle.length).all()
    unwrapped = np.unwrap(s, period=circle.length)
    settled = np.arange(s.size) * upd.dt > 1.0
    assert np.abs(unwrapped - along)[settled].max() < 0.02  # the LQT lags by about 12 mm at 0.1 m/s
    crossings = np.flatnonzero(np.abs(np.diff(s)) > 0.5 * circle.length)
    assert crossings.size == 3  # the start is 10 cm before the seam: three crossings in three laps
    change = np.abs(np.diff(sdot))
    steady = settled[1:]
    at_seam = np.concatenate([change[c - 1 : c + 2] for c in crossings if steady[c]])
    elsewhere = change[steady & ~np.isin(np.arange(change.size), np.concatenate([crossings + d for d in (-1, 0, 1)]))]
    assert at_seam.max() <= elsewhere.max() + 1e-9, (at_seam.max(), elsewhere.max())


def test_the_kernels_domain_says_which_curve_wraps(circle):
    assert domain(circle) == -circle.length
    arc = library.arc()
    assert domain(arc) == arc.length


def test_the_end_clamp_stays_on_an_open_curve():
    arc = library.arc()
    upd = make_updater("gn")
    upd.reset(arc, arc.length - 0.01)
    beyond = arc.position(arc.length) + 0.05 * arc.d1(arc.length)
    for _ in range(500):
        st = upd.update(beyond, np.zeros(3))
    assert st.s == arc.length and st.sdot <= 0.0


@dataclass(frozen=True)
class _ClampingConfig(UpdaterConfig):
    dt: float = 0.001


class _Clamping(PhaseUpdater):
    """The nearest point by one Gauss-Newton step, clamped short of the seam: what a closed curve must not get."""

    Config = _ClampingConfig

    def prepare(self, curve, s0):
        pass

    def advance(self, x, xdot):
        st, curve = self._state, self._curve
        mu, d1 = curve.position(st.s), curve.d1(st.s)
        s = min(max(st.s + float(d1 @ (x - mu)) / float(d1 @ d1), 0.0), curve.length - 1e-6)
        sdot = (s - st.s) / self.dt
        self._diagnostics = Diagnostics(1, 0.0, True)
        return s, sdot, (sdot - st.sdot) / self.dt


def test_an_updater_that_clamps_at_the_seam_fails_the_checker():
    report = check_updater(_Clamping, properties=["wrapping"], raise_on_failure=False)
    (result,) = report.results
    assert result.passed is False and "did not follow the EE round the seam" in result.detail


@pytest.mark.parametrize("name", ["gn", "lqt", "vm", "analytic", "exact"])
def test_the_builtin_updaters_pass_the_wrapping_property(name):
    report = check_updater(name, properties=["wrapping"], raise_on_failure=False)
    assert report.ok, report
