"""Every env id with every updater reproduces the stored reference rollouts (tests/data/rollouts.npz), on any machine.

The references were written by ``tests/data/make_rollout_references.py``; a change that is meant to alter the
simulation regenerates them and says so. Bit-identity is a fact of one machine and one BLAS build (the compiled
loop and the object API are held equal bit for bit there: ``tests/envs/test_tick_loop.py``); across machines:

* **over the predictable part** of each rollout (``horizon``: as long as six rollouts started 1e-12 rad away stay
  within a tenth of the tolerances), every sampled field within ``TOLERANCES``: positions and the phase to 1 µm,
  forces to 1 mN, ṡ to 1 mm/s;
* **over the whole rollout**, its length, mean hand force, mean distance from μ̂ and final phase within four times
  the largest deviation of those perturbed rollouts (at least ``SUMMARY``'s floor).

Where the loop amplifies a last-bit difference -- the LQT's iteration count in target following, the analytic
rate's cap -- the predictable part is short (0.58 s and 3.05 s here) and the statistics carry the rest: chaotic
divergence is a property of the closed loop, documented here, not a value to pin. Measured when the references
were re-recorded: the rollouts of the machine that recorded the previous references stayed within 0.002 of the
tolerances over these horizons and within a quarter of the statistics' tolerances.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1] / "data"
sys.path.insert(0, str(DATA))
import make_rollout_references as refs  # noqa: E402

REFERENCE = np.load(DATA / "rollouts.npz")
#: The statistics' tolerance in units of the perturbed rollouts' largest deviation.
SPREAD_FACTOR = 4.0


def _reference(env_id, updater):
    return {field: REFERENCE[refs.key(env_id, updater, field)] for field in refs.FIELDS}


@pytest.mark.parametrize(("env_id", "updater"), refs.cases())
def test_rollout_matches_the_reference(env_id, updater):
    got, expected = refs.rollout(env_id, updater), _reference(env_id, updater)
    horizon = int(REFERENCE[refs.key(env_id, updater, "horizon")])
    assert got["x_true"].shape[0] >= horizon, "the rollout ended inside its predictable part"
    for field, tol in refs.TOLERANCES.items():
        np.testing.assert_allclose(got[field][:horizon], expected[field][:horizon], rtol=0, atol=tol,
                                   err_msg=f"{field} within the first {horizon * refs.STRIDE} ms")  # fmt: skip
    stats, reference = refs.summary(got), REFERENCE[refs.key(env_id, updater, "summary")]
    spread = REFERENCE[refs.key(env_id, updater, "spread")]
    for (name, floor), value, expect, dev in zip(refs.SUMMARY.items(), stats.values(), reference, spread):
        tol = floor if np.isnan(dev) else max(floor, SPREAD_FACTOR * dev)
        np.testing.assert_allclose(value, expect, rtol=0, atol=tol, err_msg=name)


@pytest.mark.parametrize(
    "change",
    [{"admittance": {"damping": 15.15}}, {"admittance": {"stiffness": 202.0}}, {"operator_profile": {"stiffness": 303.0}}],
    ids=["fixture-damping", "fixture-stiffness", "hand-stiffness"],
)
@pytest.mark.parametrize(("env_id", "updater"), [("vf_envs/CenterReaching-v1", "gn"), ("vf_envs/TargetFollowing-v1", "lqt")])
def test_a_one_percent_change_of_a_term_leaves_the_tolerances(env_id, updater, change):
    """The tolerances see a change: one term of the fixture or the hand 1 % off moves a field beyond them, inside the
    predictable part (for the LQT in target following, its first 0.58 s)."""
    got = refs.rollout(env_id, updater, **change)
    horizon = int(REFERENCE[refs.key(env_id, updater, "horizon")])
    assert refs.deviation(got, _reference(env_id, updater))[:horizon].max() > 1.0
