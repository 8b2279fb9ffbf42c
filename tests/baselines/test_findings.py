"""The findings of Sec. IV the report judges: each verdict on synthetic rows, and the statistics they rest on."""

import numpy as np
import pytest

from baselines.experiments.findings import FINDINGS, evaluate, find, interval_text
from vf_envs.curves import library
from vf_envs.envs.task_metrics import BEND_QUANTILE, VIBRATION_BAND, bends, vibration_metrics
from vf_envs.metrics import acceleration_band_power

TF = "target_following"


def _rows(per_updater, key):
    """Rows of ``key`` for each updater: {updater: (mean, relative spread)}, 8 runs each, seeded."""
    rng = np.random.default_rng(7)
    return [{"task": TF, "updater": u, key: m * (1.0 + spread * rng.standard_normal())}
            for u, (m, spread) in per_updater.items() for _ in range(8)]  # fmt: skip


def test_every_finding_quotes_the_paper_with_its_place():
    for finding in FINDINGS:
        assert finding.quote.startswith('"') and "(Sec. IV-" in finding.quote, finding.name


@pytest.mark.parametrize(("name", "key"), [("gc_more_force", "force_N"), ("holding_below_gc", "holding_force_N")])
def test_less_force_than_gc_holds_fails_or_is_undecided(name, key):
    finding = find(name)
    clear = _rows({"gn": (1.0, 0.05), "lqt": (0.9, 0.05), "vm": (1.1, 0.05), "gc": (2.0, 0.05)}, key)
    assert evaluate(finding, clear, ".")["holds"] is True
    reversed_ = _rows({"gn": (1.6, 0.05), "lqt": (1.5, 0.05), "vm": (1.5, 0.05), "gc": (1.0, 0.05)}, key)
    r = evaluate(finding, reversed_, ".")
    assert r["holds"] is False and r["effect"] > 1.0
    # The LQT's force within the runs' noise of GC's (3 % apart, 30 % spread): undecided -- not "holds".
    close = _rows({"gn": (1.0, 0.05), "lqt": (1.94, 0.3), "vm": (1.1, 0.05), "gc": (2.0, 0.3)}, key)
    r = evaluate(finding, close, ".")
    assert r["holds"] is None and r["ci_low"] < 1.0 < r["ci_high"] and r["weakest_link"].startswith("LQT/GC")


def test_an_interval_with_an_infinite_bound_is_kept_and_printed():
    """A side whose statistic is 0 in some resamples (one GC run of eight with force): the upper bound is infinite."""
    rows = _rows({"gn": (1.0, 0.05), "lqt": (0.9, 0.05), "vm": (1.1, 0.05)}, "force_N")
    rows += [{"task": TF, "updater": "gc", "force_N": 1.0 if k == 0 else 0.0} for k in range(8)]
    r = evaluate(find("gc_more_force"), rows, ".")
    assert r["ci_low"] is not None and r["ci_high"] is None and r["holds"] is not True
    assert interval_text(r["ci_low"], r["ci_high"]) == f"[{r['ci_low']:.3g}, ∞)"
    assert interval_text(0.5, 2.0) == "[0.5, 2]" and interval_text(None, None) == "–"


def test_table_i_order_needs_all_three_steps():
    finding = find("dsj_x_order")
    ordered = _rows({"lqt": (1e11, 0.1), "vm": (2e11, 0.1), "gn": (4e11, 0.1), "gc": (8e11, 0.1)}, "dsj_x")
    assert evaluate(finding, ordered, ".")["holds"] is True
    gc_smoothest = _rows({"lqt": (1e11, 0.1), "vm": (2e11, 0.1), "gn": (4e11, 0.1), "gc": (1e11, 0.1)}, "dsj_x")
    r = evaluate(finding, gc_smoothest, ".")
    assert r["holds"] is False and r["weakest_link"] == "GN/GC dsj_x"


def test_vm_vibration_needs_both_more_than_the_lqt_in_the_bends_and_a_bend_excess_over_gc():
    finding = find("vm_vibration")
    base = {"lqt": (1.0, 1.0), "vm": (3.0, 2.0), "gc": (1.0, 1.0)}  # (in the bends, bends/straights)

    def rows(spec):
        out = _rows({u: (v[0], 0.1) for u, v in spec.items()}, "vibration_bends")
        ratios = _rows({u: (v[1], 0.1) for u, v in spec.items()}, "vibration_bend_ratio")
        return [dict(a, vibration_bend_ratio=b["vibration_bend_ratio"]) for a, b in zip(out, ratios)]

    assert evaluate(finding, rows(base), ".")["holds"] is True
    straights = dict(base, vm=(3.0, 0.5))  # VM shakes more on the straights: not "especially" in the bends
    assert evaluate(finding, rows(straights), ".")["holds"] is False
    smooth = dict(base, vm=(0.5, 2.0))
    assert evaluate(finding, rows(smooth), ".")["holds"] is False


# ------------------------------------------------------------ the vibration statistic
def test_band_power_of_a_sine_is_its_acceleration_power_inside_the_band_and_nothing_outside():
    dt, t = 0.001, np.arange(0.0, 4.0, 0.001)
    amplitude = 1e-5
    inside = np.c_[amplitude * np.sin(2 * np.pi * 40.0 * t), np.zeros_like(t), np.zeros_like(t)]
    power = acceleration_band_power(inside, dt, VIBRATION_BAND)[500:-500].mean()  # away from the filter's ends
    assert power == pytest.approx((2 * np.pi * 40.0) ** 4 * amplitude**2 / 2, rel=0.03)
    slow = np.c_[1e-2 * np.sin(2 * np.pi * 2.0 * t), np.zeros((len(t), 2))]  # a 1 cm, 2 Hz hand motion
    assert acceleration_band_power(slow, dt, VIBRATION_BAND)[500:-500].mean() < 1e-4 * (2 * np.pi * 2.0) ** 4 * 1e-4 / 2
    with pytest.raises(ValueError, match="band"):
        acceleration_band_power(inside, dt, (100.0, 15.0))


def test_the_bends_are_the_most_curved_quarter_of_the_curve():
    curve = library.make_curve("monitor_path")
    s = np.linspace(0.0, curve.length, 20001)
    mask = bends(curve, s)
    assert mask.mean() == pytest.approx(1.0 - BEND_QUANTILE, abs=0.01)
    assert curve.curvature(s[mask]).min() >= curve.curvature(s[~mask]).max()


def test_vibration_in_the_bends_is_counted_in_the_bends():
    curve = library.make_curve("monitor_path")
    dt, n = 0.001, 60000
    t = np.arange(n) * dt
    target = curve.position(np.minimum(t / 60.0, 1.0) * curve.length)
    idx = np.arange(0, n, 10)
    in_bend = np.repeat(bends(curve, np.array([curve.closest(target[i]).s for i in idx])), 10)
    shake = np.where(in_bend, 1e-5, 1e-6)[:, None] * np.sin(2 * np.pi * 40.0 * t)[:, None] * np.array([1.0, 0.0, 0.0])
    log = {"x_true": target + shake, "target": target}
    out = vibration_metrics(log, curve, dt, idx, np.array([curve.closest(target[i]).s for i in idx]))
    per_amplitude = (2 * np.pi * 40.0) ** 4 / 2  # the band power of a 40 Hz sine, per unit of amplitude²
    assert out["vibration_bends"] == pytest.approx(per_amplitude * 1e-10, rel=0.05)
    # The straights' 1 µm plus what leaks across 116 boundaries in and out of the bends (and the path's own
    # motion): within twice the sine's power; the ratio is of the order of the (10x)² of the amplitudes.
    assert per_amplitude * 1e-12 < out["vibration_straights"] < 2 * per_amplitude * 1e-12
    assert 30.0 < out["vibration_bend_ratio"] < 100.0
