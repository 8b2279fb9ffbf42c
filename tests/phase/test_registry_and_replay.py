"""Registry behaviour, a user-defined updater, and replay()."""

from dataclasses import dataclass

import numpy as np
import pytest

from vf_envs.errors import VFError
from vf_envs.phase import (
    Diagnostics,
    PhaseUpdater,
    UpdaterConfig,
    available_updaters,
    make_updater,
    register_updater,
    registry,
    replay,
)


def test_unknown_name_lists_the_valid_ones():
    with pytest.raises(VFError) as err:
        make_updater("newton")
    for name in available_updaters():
        assert name in str(err.value)


def test_duplicate_and_bad_names_are_refused():
    with pytest.raises(VFError, match="already registered"):

        @register_updater("gn")
        class Again(PhaseUpdater):  # pragma: no cover - never instantiated
            def prepare(self, curve, s0):
                pass

            def advance(self, x, xdot):
                return 0.0, 0.0, 0.0

    with pytest.raises(VFError):
        register_updater("Bad Name")
    with pytest.raises(VFError):
        register_updater("ok_name")(int)


def test_a_user_updater_plugs_in(line):
    @dataclass(frozen=True)
    class HoldConfig(UpdaterConfig):
        offset: float = 0.0

    @register_updater("test_hold")
    class Hold(PhaseUpdater):
        """Keeps s where it is plus a constant offset."""

        Config = HoldConfig

        def prepare(self, curve, s0):
            self.started = s0

        def advance(self, x, xdot):
            self._diagnostics = Diagnostics(1, 0.0, True)
            return self.state.s + self.config.offset, 0.0, 0.0

    try:
        assert "test_hold" in available_updaters()
        upd = make_updater("test_hold", offset=0.1)
        upd.reset(line, 0.2)
        assert upd.update(np.zeros(3), np.zeros(3)).s == pytest.approx(0.3)
        for _ in range(5):  # the base class clamps at the end for every updater
            st = upd.update(np.zeros(3), np.zeros(3))
        assert st.s == line.length
        with pytest.raises(VFError, match="offset"):
            make_updater("test_hold", ofset=0.1)
    finally:
        registry._REGISTRY.pop("test_hold", None)


def test_replay_at_a_faster_sample_rate_propagates_between_solves(line):
    n = 100
    t = np.arange(n) * 1e-3
    xs = line.position(0.1 + 0.05 * t)
    xd = np.tile([0.05, 0.0, 0.0], (n, 1))
    r = replay(make_updater("lqt"), line, xs, xd, s0=0.1, sample_dt=1e-3)
    assert r.dt == 1e-3 and r.s.shape == (n,)
    solved = r.iterations > 0
    assert np.array_equal(np.flatnonzero(solved), np.arange(0, n, 10))
    assert np.isnan(r.residual[~solved]).all()
    # Between solves the state moves smoothly (held jerk), never jumps back.
    assert np.all(np.abs(np.diff(r.s)) < 1e-3)


def test_replay_bad_inputs(line):
    upd = make_updater("gn")
    good = np.zeros((5, 3))
    with pytest.raises(VFError, match="integer multiple"):
        replay(upd, line, good, good, 0.0, sample_dt=0.0003)
    with pytest.raises(VFError):
        replay(upd, line, np.zeros((5, 2)), np.zeros((5, 2)), 0.0)
    with pytest.raises(VFError):
        replay(upd, line, good, np.zeros((4, 3)), 0.0)
    bad = good.copy()
    bad[2, 1] = np.nan
    with pytest.raises(VFError):
        replay(upd, line, bad, good, 0.0)


def test_replay_does_not_modify_its_inputs(line):
    xs = line.position(np.linspace(0.1, 0.2, 50))
    xd = np.full((50, 3), 0.01)
    xs0, xd0 = xs.copy(), xd.copy()
    replay(make_updater("vm"), line, xs, xd, s0=0.1)
    assert np.array_equal(xs, xs0) and np.array_equal(xd, xd0)
