"""A learned run names the policy it acts with: its digest is in the run id, so a changed policy runs anew."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import vf_envs  # noqa: E402, F401
from baselines.experiments import cli  # noqa: E402
from baselines.experiments.protocol import PROTOCOLS, RunSpec, learned_policy  # noqa: E402
from baselines.experiments.runner import execute_run  # noqa: E402
from baselines.ppo import POLICY_FILES, policy_digest, shipped_policy_dir  # noqa: E402
from baselines.profiles import sample_population  # noqa: E402
from vf_envs import VFError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
TF = "target_following"


def _copy(tmp_path: Path, task: str = TF, name: str = "mine") -> Path:
    dest = tmp_path / name
    dest.mkdir()
    for file in POLICY_FILES:
        shutil.copy(shipped_policy_dir(task) / file, dest / file)
    return dest


def _nudge(directory: Path) -> None:
    """Change what the policy acts with (its observation statistics), keeping the files valid."""
    with np.load(directory / "normalization.npz", allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["obs_mean"] = arrays["obs_mean"] + 1e-3
    np.savez(directory / "normalization.npz", **arrays)


def test_the_digest_covers_weights_statistics_and_configuration_but_not_the_calibration(tmp_path):
    mine = _copy(tmp_path)
    first = policy_digest(mine)
    assert first == policy_digest(shipped_policy_dir(TF)) and len(first) == 64
    meta = json.loads((mine / "config.json").read_text())
    meta["calibration"] = {"table": []}  # what eval_operators --record adds
    (mine / "config.json").write_text(json.dumps(meta))
    assert policy_digest(mine) == first
    meta["ppo"]["log_std_init"] = -2.0  # acts differently
    (mine / "config.json").write_text(json.dumps(meta))
    assert policy_digest(mine) != first
    other = _copy(tmp_path, name="other")
    _nudge(other)
    assert policy_digest(other) != first
    with open(other / "policy.pt", "ab") as fh:
        fh.write(b"\0")
    assert policy_digest(other) != policy_digest(_copy(tmp_path, name="third"))


def test_learned_run_ids_carry_the_policy_and_scripted_ones_do_not(tmp_path):
    population = sample_population(0)
    quick = PROTOCOLS["quick"].override(max_users=1, duration=1.0, tasks=(TF,))
    scripted = quick.runs(population, 0, ("gc",), operator="scripted")
    shipped = quick.runs(population, 0, ("gc",), operator="ppo")
    mine = _copy(tmp_path)
    _nudge(mine)
    own = quick.runs(population, 0, ("gc",), operator="ppo", policies={TF: str(mine)})
    digest = policy_digest(shipped_policy_dir(TF))
    assert scripted[0].policy == scripted[0].policy_digest == "" and "-pol" not in scripted[0].run_id
    assert shipped[0].policy == "" and shipped[0].policy_digest == digest
    assert shipped[0].run_id.endswith(f"-pol{digest[:12]}")
    assert own[0].policy == str(mine.resolve()) and own[0].policy_digest == policy_digest(mine)
    assert own[0].run_id != shipped[0].run_id
    # Scripted runs ignore the learned users' policies.
    assert quick.runs(population, 0, ("gc",), operator="scripted", policies={TF: str(mine)}) == scripted


@pytest.mark.parametrize("fields,match", [
    ({"operator": "scripted", "policy_digest": "0" * 64}, "learned"),
    ({"operator": "scripted", "policy": "/tmp/x"}, "learned"),
    ({"operator": "ppo", "policy_digest": "abc"}, "SHA-256"),
    ({"operator": "ppo", "policy": 3}, "string"),
])  # fmt: skip
def test_run_specs_refuse_policy_fields_that_do_not_fit(fields, match):
    with pytest.raises(VFError, match=match):
        RunSpec(TF, "gc", 0, "dominant", 0, 0, 1.0, **fields)


def test_learned_policy_refuses_what_is_not_a_policy_for_the_task(tmp_path):
    with pytest.raises(VFError, match="not a directory"):
        learned_policy(TF, tmp_path / "absent")
    with pytest.raises(VFError, match="holds no trained operator"):
        learned_policy(TF, tmp_path)
    reaching = _copy(tmp_path, task="center_reaching", name="reaching")
    with pytest.raises(VFError, match="trained for center_reaching"):
        learned_policy(TF, reaching)
    with pytest.raises(VFError, match="--policy teaching=DIR"):
        learned_policy("teaching")
    with pytest.raises(VFError, match="does not run"):
        PROTOCOLS["quick"].override(tasks=(TF,)).runs(sample_population(0), 0, operator="ppo",
                                                      policies={"center_reaching": str(reaching)})  # fmt: skip


def test_a_run_refuses_a_policy_that_changed_after_it_was_planned(tmp_path):
    mine = _copy(tmp_path)
    spec = PROTOCOLS["quick"].override(max_users=1, duration=0.2, tasks=(TF,)).runs(
        sample_population(0), 0, ("gc",), operator="ppo", policies={TF: str(mine)})[0]  # fmt: skip
    _, row = execute_run(spec, 0)
    assert row["policy"] == str(mine.resolve()) and row["policy_digest"] == spec.policy_digest
    _nudge(mine)
    with pytest.raises(VFError, match="changed after the sweep was planned"):
        execute_run(spec, 0)


def _report(out: Path, *extra: str) -> int:
    return cli.main(["--operator", "ppo", "--tasks", TF, "--updaters", "gc", "--users", "1", "--duration", "0.4",
                     "--workers", "1", "--no-figures", "--no-progress", "--out", str(out), *extra])  # fmt: skip


def test_a_resumed_report_runs_a_changed_policy_anew(tmp_path):
    mine = _copy(tmp_path)
    out = tmp_path / "report"
    assert _report(out, "--policy", f"{TF}={mine}") == 0
    first = json.loads((out / "summary.json").read_text())
    runs = sorted(p.name for p in (out / "runs").glob("*.json"))
    assert len(runs) == 1 and policy_digest(mine)[:12] in runs[0]
    assert first["policies"] == {TF: {"directory": str(mine.resolve()), "digest": policy_digest(mine)}}
    assert f"{mine.resolve()} ({policy_digest(mine)[:12]})" in (out / "report.md").read_text()
    _nudge(mine)  # re-trained, or re-shipped, into the same place
    assert _report(out, "--policy", f"{TF}={mine}") == 0
    again = sorted(p.name for p in (out / "runs").glob("*.json"))
    assert len(again) == 2 and policy_digest(mine)[:12] in (set(again) - set(runs)).pop()
    assert json.loads((out / "summary.json").read_text())["policies"][TF]["digest"] == policy_digest(mine)


@pytest.mark.parametrize("args,match", [
    (["--policy", "target_following"], "TASK=DIR"),
    (["--policy", "nope=/tmp"], "unknown task"),
    (["--policy", "target_following=/a", "--policy", "target_following=/b"], "twice"),
    (["--operator", "scripted", "--policy", "target_following=/a"], "--operator ppo"),
])  # fmt: skip
def test_vf_report_refuses_a_bad_policy_option_with_one_line(args, match, tmp_path, capsys):
    argv = ["--out", str(tmp_path / "r"), "--no-progress", *args]
    if "--operator" not in args:
        argv = ["--operator", "both", *argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err


def test_eval_operators_records_the_calibration_in_the_policy_it_evaluated(tmp_path):
    mine = _copy(tmp_path)
    shipped_before = (shipped_policy_dir(TF) / "config.json").read_bytes()
    digest = policy_digest(mine)
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "eval_operators.py"), "--tasks", TF, "--users", "1",
                           "--duration", "0.4", "--workers", "1", "--policy", f"{TF}={mine}", "--record",
                           "--out", str(tmp_path / "eval"), "--no-progress"],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    recorded = json.loads((mine / "config.json").read_text())["calibration"]
    assert recorded["policy_digest"] == digest == policy_digest(mine)  # recording leaves the policy's runs valid
    assert {row["statistic"] for row in recorded["table"]} == {"error_cm", "dsj_x", "dsj_x_jerk", "force_N"}
    assert (shipped_policy_dir(TF) / "config.json").read_bytes() == shipped_before
    result = json.loads((tmp_path / "eval" / "calibration.json").read_text())
    assert result["policies"] == {TF: {"directory": str(mine.resolve()), "digest": digest}}
    # One user, four updaters: three runs with a fixture and one without, each paired with its scripted run.
    assert sorted(p["updater"] for p in result["force_ratios"]) == ["gc", "gn", "lqt", "vm"]
    assert sum(b["runs"] for b in result["force_by_stiffness"]) == 4 and "by the user's arm stiffness" in proc.stdout


def test_eval_operators_does_not_record_into_a_policy_changed_after_its_evaluation(tmp_path, monkeypatch, capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location("eval_operators", ROOT / "scripts" / "eval_operators.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    mine = _copy(tmp_path)
    before = (mine / "config.json").read_bytes()
    monkeypatch.setattr(script, "policy_digest", lambda directory: "0" * 64)  # what a re-trained policy would give
    status = script.main(["--tasks", TF, "--users", "1", "--duration", "0.4", "--workers", "1", "--policy",
                          f"{TF}={mine}", "--record", "--out", str(tmp_path / "eval"), "--no-progress"])  # fmt: skip
    assert status == 1 and "changed after it was evaluated" in capsys.readouterr().err
    assert (mine / "config.json").read_bytes() == before
    # The sweep's own digest, not a new hash, is what calibration.json names.
    assert json.loads((tmp_path / "eval" / "calibration.json").read_text())["policies"][TF]["digest"] == policy_digest(mine)
