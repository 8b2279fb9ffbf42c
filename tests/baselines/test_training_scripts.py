"""scripts/bench_training.py and scripts/eval_operators.py run and write what they say."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")

ROOT = Path(__file__).resolve().parents[2]


def test_bench_training_splits_the_time_into_env_forward_and_update(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_training.py"), "--steps", "1024",
                           "--variants", "dummy:2", "--updater", "gc", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(out.read_text())["rows"]
    assert [r["layout"] for r in rows] == ["dummy:2"]
    row = rows[0]
    assert row["env_fraction"] + row["forward_fraction"] + row["update_fraction"] == pytest.approx(1.0)
    assert min(row["env_fraction"], row["forward_fraction"], row["update_fraction"]) > 0
    assert row["rollout_env_steps_per_s"] > 0 and row["policy_forward_steps_per_s"] > row["rollout_env_steps_per_s"]


def test_bench_training_refuses_a_bad_layout():
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_training.py"), "--variants", "threads:2"],
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2 and "subproc:N or dummy:N" in proc.stderr


@pytest.mark.slow
def test_eval_operators_prints_and_records_the_calibration(tmp_path):
    out = tmp_path / "eval"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "eval_operators.py"), "--seeds", "0", "--out",
                           str(out), "--no-progress"], capture_output=True, text=True, timeout=1200)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    table = json.loads((out / "calibration.json").read_text())["table"]
    assert {t["statistic"] for t in table} == {"error_cm", "dsj_x", "dsj_x_jerk", "force_N", "reach_rate"}
    assert all(len(t["ratios"]) == 1 for t in table)
    assert "ratios within their targets" in proc.stdout
    assert "Are the learned operators human-like?" in (out / "seed_0" / "report.md").read_text()
