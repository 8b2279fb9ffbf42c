"""Conformance suite: every registered updater that guides honours the PhaseUpdater contract.

Each property is implemented once, in :mod:`vf_envs.phase.checker` (the public
``check_updater`` runs the same functions on anyone's updater); here they run
over every registered updater, one test per property. The null updater "gc"
(no fixture) has its own tests at the end.
"""

import numpy as np
import pytest

from vf_envs.errors import VFError
from vf_envs.phase import PhaseState, PhaseUpdater, available_updaters, get_updater_class, make_updater
from vf_envs.phase import checker as testing

UPDATERS = tuple(name for name in available_updaters() if get_updater_class(name).guides)


def test_registry_lists_the_builtin_updaters():
    assert {"gn", "lqt", "vm", "analytic", "exact"} <= set(UPDATERS)
    assert "gc" in available_updaters() and "gc" not in UPDATERS


def test_the_null_updater_holds_its_phase_and_takes_no_options(circle):
    gc = make_updater("gc")
    assert not gc.guides and isinstance(gc, PhaseUpdater)
    gc.reset(circle, 0.2)
    for x in (np.zeros(3), circle.position(0.4), np.array([10.0, 0.0, 0.0])):
        assert gc.update(x, np.ones(3)) == PhaseState(0.2, 0.0, 0.0)
    assert gc.propagate(0.5) == PhaseState(0.2, 0.0, 0.0)
    with pytest.raises(VFError, match="takes no options"):
        make_updater("gc", dt=0.01)


@pytest.mark.parametrize("name", UPDATERS)
def test_default_construction_and_bad_options(name):
    """A PhaseUpdater named ``name``, dt > 0, no diagnostics yet; dt of -0.01, 0, NaN, "fast" and unknown keys raise."""
    testing.check_construction(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_phase_stays_in_range_and_finite(name):
    testing.check_range(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_no_wind_up_at_either_end(name):
    """Pushing past an end clamps s with zero outward rate; turning back leaves it within 0.4 s."""
    testing.check_end_clamp(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_converges_from_a_nearby_start(name):
    """|s - s*| < 1e-4 m and |ṡ| < 1e-2 m/s after 2 s from ±2 cm, on the line and the circle."""
    testing.check_convergence(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_finite_near_the_eds(name):
    """No NaN/inf exactly at a circle's centre, 10 m away, at zero velocity, or crossing the arc's centre."""
    testing.check_near_eds(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_bad_reset_and_update_inputs_leave_no_trace(name):
    testing.check_rejected_updates(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_same_input_gives_identical_bits_and_copies_continue_identically(name):
    testing.check_determinism(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_outputs_do_not_alias_inputs(name):
    testing.check_no_aliasing(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_propagate_is_continuous_and_does_not_store(name):
    testing.check_propagate(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_diagnostics_after_update(name):
    testing.check_diagnostics(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_runs_at_the_env_rates(name):
    testing.check_rates(name)


@pytest.mark.parametrize("name", UPDATERS)
def test_an_update_fits_in_its_period(name):
    testing.check_speed(name)


def test_every_property_has_a_test_here():
    tested = {
        "construction", "range", "end_clamp", "wrapping", "convergence", "near_eds", "rejected_updates",
        "determinism", "no_aliasing", "propagate", "diagnostics", "rates", "speed",
    }  # fmt: skip  # wrapping: tests/phase/test_closed_phase.py
    assert set(testing.PROPERTIES) == tested
