"""Damaged run files are found, moved aside and redone; an unfinished sweep's report says it is stale."""

import json
import logging

import numpy as np

from baselines.experiments import PROTOCOLS, load_results, run_sweep
from baselines.experiments.report import mark_stale, write_report
from baselines.experiments.runner import check_run
from baselines.profiles import sample_population

VOLATILE = ("wall_s", "checksum")


def _specs():
    protocol = PROTOCOLS["quick"].override(max_users=1, duration=0.4)
    return protocol.runs(sample_population(0), 0, updaters=("gn", "gc", "vm"))


def _numbers(rows):
    return {r["run_id"]: {k: v for k, v in r.items() if k not in VOLATILE} for r in rows}


def test_each_kind_of_damage_is_redone_to_the_same_numbers(tmp_path, caplog):
    specs = _specs()
    assert len(specs) >= 4
    clean = _numbers(run_sweep(specs, tmp_path, 0, workers=1, progress=False))
    clean_summary = write_report(list(load_results(tmp_path)), tmp_path, protocol="quick", seed=0, config={},
                                 figures=False)  # fmt: skip
    runs = tmp_path / "runs"
    ids = sorted(clean)
    # 1. a log truncated in the middle
    log = runs / f"{ids[0]}.npz"
    log.write_bytes(log.read_bytes()[: log.stat().st_size // 2])
    # 2. garbage in a row
    (runs / f"{ids[1]}.json").write_bytes(b"\x00\xff{not json")
    # 3. a row without the keys a row has
    (runs / f"{ids[2]}.json").write_text(json.dumps({"run_id": ids[2], "error_cm": 1.0}))
    # 4. a metric edited by hand: the numbers no longer match the log
    row = json.loads((runs / f"{ids[3]}.json").read_text())
    row["error_cm"] = 999.0
    (runs / f"{ids[3]}.json").write_text(json.dumps(row))
    for k, reason in zip(ids[:4], ("does not", "not readable", "lacks", "checksum")):
        assert reason in check_run(runs / f"{k}.json")[1]
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="baselines.experiments.runner"):
        healed = _numbers(run_sweep(specs, tmp_path, 0, workers=1, progress=False))
    notes = [r.getMessage() for r in caplog.records if r.name == "baselines.experiments.runner"]
    assert len(notes) == 4 and all("was damaged" in note and "redone" in note for note in notes), notes
    assert healed == clean
    for k in ids[:4]:
        assert (runs / f"{k}.json.corrupt").exists() or (runs / f"{k}.npz.corrupt").exists()
    summary = write_report(list(load_results(tmp_path)), tmp_path, protocol="quick", seed=0, config={},
                           figures=False)  # fmt: skip
    assert json.dumps(summary["target_following"], sort_keys=True) == json.dumps(clean_summary["target_following"],
                                                                                  sort_keys=True)  # fmt: skip


def test_a_report_left_by_an_unfinished_sweep_is_marked_stale(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({"protocol": "quick", "findings": []}))
    (tmp_path / "report.md").write_text("# Phase-updater comparison\n")
    mark_stale(tmp_path, "2026-12-16 12:00:00")
    mark_stale(tmp_path, "2026-12-16 12:00:00")  # idempotent
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["stale"].startswith("stale: a sweep into this directory started at 2026-12-16 12:00:00")
    text = (tmp_path / "report.md").read_text()
    assert text.startswith("> **stale") and text.count("stale: a sweep") == 1
    # The sweep's own report replaces them, with no mark.
    specs = [s for s in _specs() if s.task == "target_following"][:1]
    rows = run_sweep(specs, tmp_path, 0, workers=1, progress=False)
    fresh = write_report(rows, tmp_path, protocol="quick", seed=0, config={}, figures=False)
    assert "stale" not in fresh and "stale" not in json.loads((tmp_path / "summary.json").read_text())
    assert not (tmp_path / "report.md").read_text().startswith("> **stale")
    assert np.isfinite(fresh["target_following"][rows[0]["updater"]]["error_cm"]["mean"])


def test_an_interrupted_sweep_leaves_a_table_of_every_finished_run(tmp_path):
    """Ctrl-C after the first run: results.csv lists it (the table is otherwise rewritten at most every 5 s)."""
    import csv

    import pytest

    def stop(row):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(_specs(), tmp_path, 0, workers=1, progress=False, on_done=stop)
    with open(tmp_path / "results.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [r["run_id"] for r in table] == [r["run_id"] for r in load_results(tmp_path)] and len(table) == 1


def test_vf_report_shows_the_librarys_warning_with_its_name(tmp_path):
    """The library logs; the command-line tool puts its warnings on stderr as 'vf-report: ...'."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "baselines.experiments.cli", "--out", str(tmp_path), "--users", "1", "--duration",
           "0.5", "--workers", "1", "--no-progress", "--no-figures", "--tasks", "target_following",
           "--updaters", "gc"]  # fmt: skip
    assert subprocess.run(cmd, capture_output=True, text=True, timeout=300).returncode == 0
    (victim,) = (tmp_path / "runs").glob("*.json")
    victim.write_bytes(b"\x00")
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"vf-report: run {victim.stem} was damaged" in done.stderr


def test_runs_of_an_earlier_version_are_left_as_they_are(tmp_path, caplog):
    """A results directory from before -v1: its runs (ids without -v1, rows without safety_stop) are not ours."""
    runs = tmp_path / "runs"
    runs.mkdir()
    old = "target_following-gn-scripted-u00-dominant-r0-s1-50s"
    (runs / f"{old}.json").write_text(json.dumps({"run_id": old, "error_cm": 1.0}))
    (runs / f"{old}.npz").write_bytes(b"an earlier version's log")
    damaged = "target_following-gn-scripted-u00-dominant-r0-s1-50s-v1"
    (runs / f"{damaged}.json").write_text(json.dumps({"run_id": damaged}))
    with caplog.at_level(logging.WARNING, logger="baselines.experiments.runner"):
        assert load_results(tmp_path, heal=True) == []
    assert (runs / f"{old}.json").is_file() and (runs / f"{old}.npz").is_file()  # untouched
    assert (runs / f"{damaged}.json.corrupt").is_file()  # this version's damaged run is moved aside
    assert any("earlier version" in r.getMessage() for r in caplog.records)
