"""The robustness atlas: axes and their errors, findings' verdicts on rows with a known answer, the plan, a sweep."""

import json

import numpy as np
import pytest

from baselines.experiments import atlas
from baselines.experiments.atlas import AXES, cell_directory, load_grid, parse_axis, plan
from baselines.experiments.findings import FINDINGS, Finding, Link, RatioOfSums, RowMean, evaluate, find
from baselines.experiments.protocol import PROTOCOLS
from vf_envs import VFError

# ------------------------------------------------------------------ axes


def test_an_axis_is_parsed_and_checked():
    assert parse_axis("admittance_form=relative,static") == ("admittance_form", ("relative", "static"))
    assert parse_axis(" lqt_dt = 0.01 , 0.001 ") == ("lqt_dt", ("0.01", "0.001"))
    assert set(AXES) >= {"admittance_form", "lqt_x_prediction", "lqt_dt", "curve", "sensor_noise", "operator", "lqt_weights"}


@pytest.mark.parametrize("text, match", [("admittance_form", "name=value1"), ("bogus=1", "unknown axis 'bogus'; axes: "),
                                         ("admittance_form=relative,foo", "unknown value.*'foo'.*allowed: static, relative"),
                                         ("admittance_form=", "at least one value"),
                                         ("curve=exact,exact", "repeats")])  # fmt: skip
def test_bad_axes_name_what_is_allowed(text, match):
    with pytest.raises(VFError, match=match):
        parse_axis(text)


def test_a_grid_file(tmp_path):
    good = tmp_path / "grid.json"
    good.write_text(json.dumps({"axes": {"admittance_form": ["static"], "sensor_noise": ["on", "off"]}}))
    assert load_grid(good) == {"admittance_form": ("static",), "sensor_noise": ("on", "off")}
    for text, match in (("{", "not valid JSON"), ("[1]", "must map axis names"), ('{"x": ["1"]}', "unknown axis")):
        bad = tmp_path / "bad.json"
        bad.write_text(text)
        with pytest.raises(VFError, match=match):
            load_grid(bad)
    with pytest.raises(VFError, match="cannot read"):
        load_grid(tmp_path / "absent.json")


def test_too_many_cells_is_an_error():
    axes = {name: values for name, (_, values) in AXES.items()}  # 2*3*4*5*2*2*2*2 cells
    with pytest.raises(VFError, match="cells, more than"):
        atlas.cells_of(axes)


# -------------------------------------------------------------- findings
def _rows(values: dict[str, list[float]], key="dsj_s", task="target_following"):
    return [{"task": task, "updater": u, key: v} for u, vs in values.items() for v in vs]


LESS = Finding("t", "A < B", (Link("target_following", RowMean("dsj_s"), "a", "b", "less"),))
BAND = Finding("w", "A within 0.5-2 of B", (Link("target_following", RowMean("dsj_s"), "a", "b", "within"),))


def test_a_clear_difference_holds_with_its_ratio_inside_the_interval():
    rng = np.random.default_rng(0)
    rows = _rows({"a": list(1.0 + 0.05 * rng.standard_normal(10)), "b": list(3.0 + 0.05 * rng.standard_normal(10))})
    r = evaluate(LESS, rows, ".")
    assert r["holds"] is True and r["ci_low"] < r["effect"] < r["ci_high"] < 1.0
    assert r["effect"] == pytest.approx(1.0 / 3.0, rel=0.05) and r["n_runs"] == 20


def test_the_opposite_fails_and_an_overlap_is_undecided():
    rng = np.random.default_rng(1)
    rows = _rows({"a": list(3.0 + 0.05 * rng.standard_normal(10)), "b": list(1.0 + 0.05 * rng.standard_normal(10))})
    assert evaluate(LESS, rows, ".")["holds"] is False
    noisy = _rows({"a": list(1.0 + rng.standard_normal(6) ** 2), "b": list(1.05 + rng.standard_normal(6) ** 2)})
    r = evaluate(LESS, noisy, ".")
    assert r["holds"] is None and r["ci_low"] < 1.0 < r["ci_high"]


def test_a_band_rule_and_too_few_runs():
    rows = _rows({"a": [1.0, 1.1, 0.9, 1.05], "b": [1.0, 0.95, 1.1, 1.0]})
    assert evaluate(BAND, rows, ".")["holds"] is True
    assert evaluate(BAND, _rows({"a": [10.0, 11.0, 9.0], "b": [1.0, 1.1, 0.9]}), ".")["holds"] is False
    one = evaluate(LESS, _rows({"a": [1.0], "b": [3.0, 3.1]}), ".")
    assert one["holds"] is None and one["effect"] == pytest.approx(1.0 / 3.05) and one["ci_low"] is None
    assert evaluate(LESS, _rows({"b": [3.0, 3.1]}), ".")["effect"] is None  # a side without runs


def test_a_chain_is_as_strong_as_its_weakest_link():
    rows = _rows({"lqt": [1.0, 1.02, 0.98, 1.01], "vm": [1.6, 1.7, 1.5, 1.65], "gn": [4.0, 4.1, 3.9, 4.05]})
    r = evaluate(find("dsj_s"), rows, ".")
    assert r["holds"] is True and r["weakest_link"] == "LQT/VM dsj_s" and r["effect"] == pytest.approx(1.0 / 1.6, rel=0.03)
    swapped = [dict(row, dsj_s=row["dsj_s"] * (5.0 if row["updater"] == "vm" else 1.0)) for row in rows]
    r = evaluate(find("dsj_s"), swapped, ".")
    assert r["holds"] is False and r["weakest_link"] == "VM/GN dsj_s"


def test_reach_rates_pool_reaches_over_runs():
    finding = find("lqt_reaches_more")
    assert isinstance(finding.links[0].statistic, RatioOfSums)
    rows = [{"task": "center_reaching", "updater": "lqt", "reaches_within_1cm": w, "reaches": 4} for w in (3, 4, 3, 4)]
    rows += [{"task": "center_reaching", "updater": "gn", "reaches_within_1cm": w, "reaches": 4} for w in (1, 0, 1, 2)]
    rows += [{"task": "center_reaching", "updater": "gn", "reaches_within_1cm": 0, "reaches": 0}]  # no reach: no data
    r = evaluate(finding, rows, ".")
    assert r["effect"] == pytest.approx((14 / 16) / (4 / 16)) and r["holds"] is True and r["n_runs"] == 8


def test_same_seed_same_interval():
    rows = _rows({"a": [1.0, 1.3, 0.8, 1.1, 0.9], "b": [2.0, 2.5, 1.7, 2.2]})
    assert evaluate(LESS, rows, ".", seed=3) == evaluate(LESS, rows, ".", seed=3)
    assert [f.name for f in FINDINGS] == ["dsj_s", "dsj_x", "dsj_x_order", "eds_angle_spread", "eds_abs_similar",
                                          "error_vs_gc", "lqt_reaches_more", "gc_more_force", "holding_below_gc",
                                          "vm_vibration"]  # fmt: skip


# ------------------------------------------------------------------ plan
def test_cells_have_their_own_runs_and_share_the_same_simulation_once():
    protocol = PROTOCOLS["quick"].override(1, 1.0)
    cells, by_cell, specs = plan({"admittance_form": ("relative", "static"), "lqt_dt": ("0.01", "0.001")}, protocol, [0, 1])
    assert [c.id for c in cells] == ["admittance_form=relative,lqt_dt=0.01", "admittance_form=relative,lqt_dt=0.001",
                                     "admittance_form=static,lqt_dt=0.01", "admittance_form=static,lqt_dt=0.001"]  # fmt: skip
    per_cell = {cid: {s.run_id for s in v} for cid, v in by_cell.items()}
    a, b = per_cell["admittance_form=relative,lqt_dt=0.01"], per_cell["admittance_form=static,lqt_dt=0.01"]
    assert a & b == {r for r in a if "-gc-" in r}  # the admittance form changes every run with a fixture
    c = per_cell["admittance_form=relative,lqt_dt=0.001"]
    assert {r for r in a & c} == {r for r in a if "-lqt-" not in r}  # an LQT setting leaves the other runs alike
    assert len(specs) == len(set().union(*per_cell.values()))
    assert {s.seed // 100_000 for s in specs} == {0, 1}


# ----------------------------------------------------------------- sweep
def test_a_two_cell_sweep_writes_the_atlas(tmp_path):
    out = tmp_path / "atlas"
    code = atlas.main(["--axis", "admittance_form=relative,static", "--seeds", "0", "--users", "2", "--duration", "1",
                       "--tasks", "target_following", "--updaters", "lqt,vm,gc", "--out", str(out), "--workers", "1",
                       "--no-progress", "--reports"])  # fmt: skip
    assert code == 0
    data = json.loads((out / "atlas.json").read_text())
    assert [c["id"] for c in data["cells"]] == ["admittance_form=relative", "admittance_form=static"]
    assert all(c["n_runs"] == 6 for c in data["cells"])  # 3 updaters x 2 users
    for cell in data["cells"]:
        assert set(cell["findings"]) == {f.name for f in FINDINGS}
        assert cell["findings"]["eds_angle_spread"]["effect"] is None  # no center reaching in this sweep
        assert cell["findings"]["error_vs_gc"]["links"][1]["n_runs"] == [2, 2]
        error = cell["findings"]["error_vs_gc"]
        assert error["holds"] is None and error["effect"] is None and error["weakest_link"] == "GN/GC error_cm"
        stops = cell["safety_stops"]["target_following"]
        assert set(stops) == {"lqt", "vm", "gc"} and all(e["n_runs"] == 2 for e in stops.values())
    assert (out / "atlas.png").stat().st_size > 1000 and "| admittance_form=static |" in (out / "atlas.md").read_text()
    assert "Safety stops" in (out / "atlas.md").read_text()
    for name in ("admittance_form-relative", "admittance_form-static"):  # each cell's report, pooled over its seeds
        pooled = out / "reports" / name
        summary = json.loads((pooled / "summary.json").read_text())
        assert summary["seeds"] == [0] and set(summary["target_following"]) == {"lqt", "vm", "gc"}
        cell = next(c for c in data["cells"] if cell_directory(c["id"]) == name)
        for finding in summary["findings"]:  # the same verdicts as the atlas's
            assert finding["ci_low"] == cell["findings"][finding["name"]]["ci_low"]
        assert (pooled / "fig6_target_following.png").is_file() and "seed 0" in (pooled / "report.md").read_text()


def test_the_cli_reports_bad_input_in_one_line(capsys):
    assert atlas.main(["--axis", "admittance_form=foo"]) == 2
    assert atlas.main(["--seeds", "a,b"]) == 2
    assert atlas.main(["--axis", "admittance_form=static", "--axis", "admittance_form=relative"]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 3 and all(line.startswith("vf-atlas: error:") for line in err)


def test_a_side_that_never_reaches_is_decided_and_said_to_be_infinite():
    """GN's runs all reach, none within 1 cm: LQT/GN is infinite, and "more often" holds; the atlas says so."""
    finding = find("lqt_reaches_more")
    rows = [{"task": "center_reaching", "updater": "lqt", "reaches_within_1cm": w, "reaches": 4} for w in (3, 4, 3)]
    rows += [{"task": "center_reaching", "updater": "gn", "reaches_within_1cm": 0, "reaches": 1} for _ in range(3)]
    r = evaluate(finding, rows, ".")
    assert r["holds"] is True and r["effect"] is None
    cell = {"id": "admittance_form=relative", "n_runs": 6, "n_failed": 3, "findings": {finding.name: r}}
    text = atlas._markdown({"protocol": {"name": "paper"}, "seeds": [0], "backend": "local", "cells": [cell],
                            "findings": [{"name": finding.name, "claim": finding.claim}]})  # fmt: skip
    assert "holds, not finite" in text and "n/a" not in text


def test_reference_is_the_former_name_of_the_admittance_form_axis(tmp_path):
    with pytest.warns(FutureWarning, match="axis reference is now called admittance_form"):
        assert parse_axis("reference=relative") == ("admittance_form", ("relative",))
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps({"reference": ["static"], "admittance_form": ["relative"]}))
    with pytest.warns(FutureWarning), pytest.raises(VFError, match="axis admittance_form is given twice"):
        load_grid(grid)


YAML_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefgh", "bcdefghi"))


@pytest.mark.parametrize("name, text, match", [
    ("bomb.yaml", YAML_BOMB, r"not valid YAML \(line 2: an alias \(\*name\): aliases are not accepted\)"),
    ("dup.yaml", "admittance_form: [static]\nadmittance_form: [relative]\n", r"line 2: key 'admittance_form' is given twice"),
    ("dup.json", '{"admittance_form": ["static"], "admittance_form": ["relative"]}', "key 'admittance_form' is given twice"),
    ("digits.json", '{"admittance_form": [' + "9" * 5000 + "]}", "not a grid"),
    ("deep.json", "[" * 100_000 + "]" * 100_000, "more than the 65536 allowed"),
    ("deep2.json", "[" * 30_000 + "]" * 30_000, r"not a grid \(nested too deeply\)|must map axis names"),
    ("many.json", json.dumps({"admittance_form": [f"v{i}" for i in range(5000)]}), r"unknown value\(s\) .* and 4995 more"),
])
def test_a_hostile_grid_is_one_short_line(tmp_path, name, text, match):
    """Aliases, duplicate keys, huge numbers, deep nesting, 10⁴ values: a VFError of one bounded line, at once."""
    pytest.importorskip("yaml")
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(VFError, match=match) as info:
        load_grid(path)
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message


def test_a_grid_that_is_not_a_regular_file_is_refused_without_reading_it(tmp_path):
    import os

    fifo = tmp_path / "grid.json"
    os.mkfifo(fifo)  # a read would block for ever
    with pytest.raises(VFError, match="is not a regular file"):
        load_grid(fifo)
    with pytest.raises(VFError, match="is not a regular file"):
        load_grid("/dev/zero")  # a read would never end
    with pytest.raises(VFError, match="is not a regular file"):
        load_grid(tmp_path)
