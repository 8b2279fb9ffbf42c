"""The command-line tools given hostile arguments: one line on stderr, exit 2, within 10 s, and nothing touched.

Each of vf-report, vf-atlas, vf-train and vf-demo is run in-process from a working directory that sits beside a
sibling directory, both holding files of their own; after a refused invocation neither tree has a file added,
removed or changed (names, sizes, modification times), and a file the arguments name as their output is as it
was. The cases are those of the reliability issue: an empty or unwritable --out, a name that is a path, repeated
tasks, a grid that is a system file, an existing training run, absurd numbers.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from baselines import demonstration
from baselines.experiments import atlas, cli

try:  # vf-train needs the rl extra
    from baselines import ppo
except ImportError:  # pragma: no cover - depends on the installed extras
    ppo = None

LIMIT = 10.0  # [s] per refused invocation


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(root.rglob("*"))}


@pytest.fixture
def places(tmp_path, monkeypatch):
    work, sibling = tmp_path / "work", tmp_path / "sibling"
    for d in (work, sibling):
        d.mkdir()
        (d / "notes.txt").write_text("mine\n")
        (d / "sub").mkdir()
        (d / "sub" / "data.csv").write_text("x,y\n1,2\n")
    (work / "a_file").write_text("not a directory\n")
    existing = work / "old_run"
    existing.mkdir()
    (existing / "config.json").write_text("{}\n")
    (existing / "policy.pt").write_bytes(b"weights")
    monkeypatch.chdir(work)
    return work, sibling


def _cases(work: Path, sibling: Path) -> list[tuple[str, object, list[str], str]]:
    cases = [
        ("vf-report empty out", cli.main, ["--out", "", "--no-progress"], "--out"),
        ("vf-report out under a file", cli.main, ["--out", str(work / "a_file" / "x"), "--no-progress"], "a_file"),
        ("vf-report repeated task", cli.main, ["--tasks", "target_following,target_following", "--out",
                                               str(sibling / "r"), "--no-progress"], "target_following"),
        ("vf-report bad limit", cli.main, ["--run-time-limit", "-5", "--out", str(sibling / "r"), "--no-progress"],
         "run-time-limit"),
        ("vf-atlas grid is a system file", atlas.main, ["--grid", "/etc/passwd", "--out", str(sibling / "a"),
                                                         "--no-progress"], "passwd"),
        ("vf-atlas unknown axis value", atlas.main, ["--axis", "curve=nowhere", "--out", str(sibling / "a"),
                                                      "--no-progress"], "curve"),
        ("vf-demo name is a path", demonstration.main, ["--name", "../sibling/x", "--out", str(work / "demos"),
                                                         "--no-progress"], "--name"),
        ("vf-demo absurd speed", demonstration.main, ["--speed", "1e9", "--out", str(work / "demos"), "--no-progress"],
         "speed"),
        ("vf-demo recording is a system file", demonstration.main, ["--recording", "/etc/passwd", "--out",
                                                                     str(work / "demos")], "passwd"),
        ("vf-demo recording of a .mat named .csv", demonstration.main, ["--recording", str(work / "sub" / "data.csv"),
                                                                         "--index", "0", "--out", str(work / "demos")],
         "index"),
    ]
    if ppo is not None:
        train = ["--task", "target_following", "--timesteps", "100"]
        cases += [
            ("vf-train over an existing run", ppo.main, [*train, "--out", str(work / "old_run")], "--overwrite"),
            ("vf-train absurd timesteps", ppo.main, [*train[:2], "--timesteps", "1000000000000000", "--out",
                                                     str(sibling / "t")], "timesteps"),
            ("vf-train negative seed", ppo.main, [*train, "--out", str(sibling / "t"), "--seed", "-1"], "seed"),
        ]
    return cases


def test_refused_invocations_touch_nothing(places, capsys):
    work, sibling = places
    for label, main, argv, word in _cases(work, sibling):
        before = (_tree(work), _tree(sibling))
        start = time.perf_counter()
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse's own refusals
            code = exc.code
        elapsed = time.perf_counter() - start
        err = capsys.readouterr().err.strip()
        assert code == 2, (label, code, err)
        assert len(err.splitlines()) == 1 and "Traceback" not in err, (label, err)
        assert word in err, (label, err)
        assert elapsed < LIMIT, (label, elapsed)
        assert (_tree(work), _tree(sibling)) == before, label
    assert (work / "a_file").read_text() == "not a directory\n"
    assert (work / "old_run" / "policy.pt").read_bytes() == b"weights"
    assert os.listdir(work / "old_run") == ["config.json", "policy.pt"] or sorted(os.listdir(work / "old_run")) == [
        "config.json", "policy.pt"]  # fmt: skip
