"""A mutant of any shared phase kernel fails a test through the object API and a test through the env.

The phase kernels (vf_envs/phase/kernels.py, and the LQT's update in vf_envs/phase/_lqt_kernel.py) are the one
implementation of the end rule, GN's, VM's and the LQT's steps and both propagations. Each mutant below changes
one of them in a copy of the project (its tracked files);
each copy's phase tests (the object API: PhaseUpdater.update/propagate) and its rollout references (the env's
compiled loop) are run in a subprocess, and both must go red.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
KERNELS = Path("vf_envs/phase/kernels.py")
LQT = Path("vf_envs/phase/_lqt_kernel.py")

#: (name, file, the source as written, the mutant): one per kernel.
MUTANTS = [
    ("end_rule_winds_up", KERNELS, "s, sdot, sddot = length, min(sdot, 0.0), min(sddot, 0.0)",
     "s, sdot, sddot = length, sdot, sddot"),
    ("end_rule_clamps_a_closed_curve", KERNELS, "s = s - period * np.floor(s / period)",
     "s = min(max(s, 0.0), period * (1.0 - 1e-12))"),  # stuck just short of the seam
    ("gauss_newton_half_step", KERNELS, "return grad / speed2, abs(grad)", "return 0.5 * grad / speed2, abs(grad)"),
    ("vm_halves_the_damping_term", KERNELS, "sdot = np.dot(d1, k * (x - mu) + b * xd)",
     "sdot = np.dot(d1, k * (x - mu) + 0.5 * b * xd)"),
    ("acceleration_held_drops_a_half", KERNELS, "s_new = s + sd * tau + 0.5 * sdd * tau * tau",
     "s_new = s + sd * tau + sdd * tau * tau"),
    ("jerk_held_wrong_factorial", KERNELS, "tau * (0.5 * sdd + tau * j / 6.0)", "tau * (0.5 * sdd + tau * j / 2.0)"),
    ("lqt_commits_without_the_jerk", LQT, "acc = B[i] * jerk", "acc = 0.0 * jerk"),
    ("lqt_warm_start_not_shifted", LQT, "u[k] = u[k + 1]", "u[k] = u[k]"),
]  # fmt: skip

OBJECT_TESTS = ["tests/phase/test_closed_phase.py",  # first: the end rule's wrap (a mutant there fails in seconds)
                "tests/phase/test_gauss_newton.py", "tests/phase/test_virtual_mechanism.py",
                "tests/phase/test_lqt.py::test_propagate_holds_the_jerk",
                "tests/phase/test_lqt.py::test_riccati_and_batch_steps_agree",
                "tests/phase/test_lqt.py::test_the_commit_is_z1_and_the_shifted_warm_start",
                "tests/phase/test_conformance.py"]  # fmt: skip
ENV_TESTS = ["tests/envs/test_rollout_references.py", "tests/envs/test_fixture_physics.py",
             "tests/envs/test_closed_curve_env.py"]  # the last: a closed curve's phase through the env's loop
_FILES = {name: {t.split("::")[0] for t in tests} for name, tests in (("object", OBJECT_TESTS), ("env", ENV_TESTS))}


def _copy_project(dest: Path) -> None:
    """The tracked files of the project, as they are in the work tree, into ``dest``."""
    listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for name in listed.decode().split("\0"):
        if name and (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)


def _failures(project: Path) -> set[str]:
    """The test files with a failure when the copy at ``project`` runs the object-API tests, then the env tests.

    Each group stops at its first failure (one red test per path is the claim); the second group loads the
    kernels the first compiled (one cache directory per copy).
    """
    env = {**os.environ, "PYTHONPATH": str(project), "NUMBA_CACHE_DIR": str(project / ".numba"), "MPLBACKEND": "Agg"}
    env.pop("VF_NO_SKIPS", None)
    probe = subprocess.run([sys.executable, "-c", "import vf_envs; print(vf_envs.__file__)"], cwd=project, env=env,
                           capture_output=True, text=True)  # fmt: skip
    assert probe.stdout.strip().startswith(str(project)), probe.stdout + probe.stderr  # the copy, not the install
    failed = set()
    for group, tests in (("object", OBJECT_TESTS), ("env", ENV_TESTS)):
        junit = project / f"junit-{group}.xml"
        run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-n", "0", "-p", "no:cacheprovider", "-k", "not v0",
                              f"--junitxml={junit}", *tests], cwd=project, env=env, capture_output=True, text=True,
                             timeout=1800)  # fmt: skip
        assert run.returncode in (0, 1), (f"the {group} tests did not run (exit {run.returncode}): "
                                          f"{run.stdout[-2000:]}{run.stderr[-2000:]}")  # fmt: skip
        for case in ET.parse(junit).iter("testcase"):
            if case.find("failure") is not None or case.find("error") is not None:
                failed.add(case.get("classname", "").replace(".", "/") + ".py")
    return failed


@pytest.fixture(scope="module")
def mutant_failures(tmp_path_factory):
    """{mutant: the test files that failed on it}, the mutants run two at a time (each compiles its own kernels)."""
    if not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    projects = {}
    for name, path, original, mutant in MUTANTS:
        source = (ROOT / path).read_text()
        assert source.count(original) == 1, f"{name}: {path} no longer reads {original!r}"
        project = tmp_path_factory.mktemp(name) / "project"
        _copy_project(project)
        (project / path).write_text(source.replace(original, mutant))
        projects[name] = project
    with ThreadPoolExecutor(max_workers=max(1, min(2, os.cpu_count() or 1))) as pool:
        futures = {name: pool.submit(_failures, project) for name, project in projects.items()}
        return {name: future.result() for name, future in futures.items()}


@pytest.mark.slow
@pytest.mark.xdist_group("mutants")  # one worker runs the module's fixture (it runs two mutants at a time itself)
@pytest.mark.parametrize("name", [m[0] for m in MUTANTS])
def test_a_kernel_mutant_fails_through_both_paths(mutant_failures, name):
    failed = mutant_failures[name]
    assert failed & _FILES["object"], f"{name}: no object-API test failed ({sorted(failed)})"
    assert failed & _FILES["env"], f"{name}: no env test failed ({sorted(failed)})"
