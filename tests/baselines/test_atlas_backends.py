"""The atlas on both backends: the same rows bit for bit, and a killed sweep resumed on the other (slow marker)."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from baselines.experiments import atlas

pytest.importorskip("ray")
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("ray")]  # one local Ray instance at a time

#: Two cells x one run each: GN following the target for 2 s, relative and static admittance.
ARGS = ["--axis", "admittance_form=relative,static", "--seeds", "0", "--users", "1", "--duration", "2", "--tasks",
        "target_following", "--updaters", "gn", "--workers", "2", "--no-progress", "--no-figures"]  # fmt: skip


def _runs(out):
    """{run id: (row without its wall time and checksum, log arrays)}."""
    runs = {}
    for path in sorted((out / "runs").glob("*.json")):
        row = json.loads(path.read_text())
        row.pop("wall_s"), row.pop("checksum")
        with np.load(path.with_suffix(".npz")) as log:
            runs[path.stem] = (row, {k: log[k] for k in log.files})
    return runs


def test_local_and_ray_give_identical_runs_and_verdicts(tmp_path):
    assert atlas.main([*ARGS, "--out", str(tmp_path / "local")]) == 0
    assert atlas.main([*ARGS, "--out", str(tmp_path / "ray"), "--backend", "ray"]) == 0
    local, ray = _runs(tmp_path / "local"), _runs(tmp_path / "ray")
    assert len(local) == 2 and local.keys() == ray.keys()
    for run_id in local:
        assert local[run_id][0] == ray[run_id][0]
        for key, values in local[run_id][1].items():
            assert np.array_equal(values, ray[run_id][1][key], equal_nan=True), (run_id, key)
    cells = [json.loads((tmp_path / d / "atlas.json").read_text())["cells"] for d in ("local", "ray")]
    assert cells[0] == cells[1]


def test_a_killed_atlas_resumes_on_the_other_backend_without_redoing_runs(tmp_path):
    out = tmp_path / "atlas"
    args = ["--axis", "admittance_form=relative,static", "--seeds", "0,1", "--users", "2", "--duration", "3", "--tasks",
            "target_following", "--updaters", "gn,gc", "--workers", "1", "--no-progress", "--no-figures"]  # fmt: skip
    cmd = [sys.executable, "-m", "baselines.experiments.atlas", *args, "--out", str(out)]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 180
        while len(list((out / "runs").glob("*.json"))) < 3 and time.time() < deadline:
            time.sleep(0.1)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    kept = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert 3 <= len(kept) < 12 and not (out / "atlas.json").exists()
    assert atlas.main([*args, "--out", str(out), "--backend", "ray", "--workers", "2"]) == 0
    after = {p.name: p.read_bytes() for p in (out / "runs").glob("*.json")}
    assert len(after) == 12  # 2 seeds x 2 users x (GN in each of the 2 cells + GC, whose runs the forms share)
    assert all(after[name] == row for name, row in kept.items())  # finished runs were not redone
    assert json.loads((out / "atlas.json").read_text())["runs"] == 12
