"""The documentation runs and stays true: README.md and every page of the site (docs/**/*.md).

* Every ```python block runs as pasted, each in a fresh interpreter (``sys.executable``,
  cwd a temporary directory, a timeout; stderr shown on failure). Test ids are
  ``file:section:index``. A block that is deliberately not runnable carries the marker
  ``<!-- not-run: reason -->`` on the line right before its fence: it is reported as
  skipped with its reason, and a marker without a reason, or not followed by a Python
  block, fails.
* Each environment page lists exactly the keys a real ``info`` dict has, when each is
  present, and every keyword argument of ``VirtualFixtureEnv`` with its default.
* The report and atlas page names every option of ``vf-report`` and ``vf-atlas``.
* The site builds with ``mkdocs build --strict`` (skipped without mkdocs, failed without
  it when ``CI`` is set).
"""

from __future__ import annotations

import ast
import inspect
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import vf_envs
from vf_envs.envs import VirtualFixtureEnv
from vf_envs.envs.observation import OBS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = (ROOT / "README.md", *sorted(DOCS.rglob("*.md")))
#: [s] per block; the slowest take about 7 s here.
TIMEOUT = 300

_FENCE = re.compile(r"^(?P<indent>\s*)(?P<fence>`{3,}|~{3,})\s*(?P<info>[^`\s]*)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_MARKER = re.compile(r"^\s*<!--\s*not-run\b(?P<colon>\s*:)?(?P<reason>.*?)-->\s*$")
_SNIPPET = re.compile(r'^\s*--8<--\s+"(?P<path>[^"]+)"\s*$')


@dataclass(frozen=True)
class Block:
    """A fenced Python block of a Markdown file."""

    path: Path
    section: str
    index: int  # within its section
    line: int  # of the opening fence, 1-based
    code: str
    not_run: str | None  # the marker's reason ("" if the marker gives none), None without a marker

    @property
    def id(self) -> str:
        return f"{self.path.relative_to(ROOT).as_posix()}:{_slug(self.section)}:{self.index}"


def _slug(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "top"


def _parse(path: Path) -> tuple[list[Block], list[tuple[int, str]]]:
    """(the Python blocks, every not-run marker as (line, error or "")) of one Markdown file."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    markers: dict[int, str] = {}  # 0-based line -> reason ("": none given)
    python_fences: set[int] = set()
    counts: dict[str, int] = {}
    section, i = "top", 0
    while i < len(lines):
        line = lines[i]
        fence = _FENCE.match(line)
        if fence:  # a code block: its body is code, not headings or markers
            indent, mark, info, opening = len(fence["indent"]), fence["fence"], fence["info"].lower(), i
            body, i = [], i + 1
            while i < len(lines) and not lines[i].strip().startswith(mark):
                body.append(lines[i][indent:] if not lines[i][:indent].strip() else lines[i])
                i += 1
            if info in ("python", "py"):
                python_fences.add(opening)
                before = next((k for k in range(opening - 1, -1, -1) if lines[k].strip()), None)
                n = counts.get(section, 0)
                counts[section] = n + 1
                reason = markers.get(before) if before is not None else None
                blocks.append(Block(path, section, n, opening + 1, "\n".join(body) + "\n", reason))
        elif heading := _HEADING.match(line):
            section = heading[2].strip("` ")
        elif marker := _MARKER.match(line):
            markers[i] = marker["reason"].strip() if marker["colon"] else ""
        i += 1
    checked = []
    for k, reason in markers.items():
        after = next((j for j in range(k + 1, len(lines)) if lines[j].strip()), None)
        if not reason:
            checked.append((k + 1, f"line {k + 1}: a not-run marker needs a reason (<!-- not-run: why -->)"))
        elif after not in python_fences:
            checked.append((k + 1, f"line {k + 1}: a not-run marker must be the line right before a ```python fence"))
        else:
            checked.append((k + 1, ""))
    return blocks, checked


def _all_blocks() -> list[Block]:
    return [block for page in PAGES for block in _parse(page)[0]]


BLOCKS = _all_blocks()


def test_every_page_was_read():
    assert any(b.path.name == "README.md" for b in BLOCKS), "README.md has no Python block"
    ids = [b.id for b in BLOCKS]
    assert len(ids) == len(set(ids)), "two blocks share an id"


def test_not_run_markers_have_reasons():
    """Every ``<!-- not-run: reason -->`` gives a reason and sits right before a Python block."""
    markers = [(page.relative_to(ROOT).as_posix(), line, error) for page in PAGES for line, error in _parse(page)[1]]
    errors = [f"{page}: {error}" for page, _, error in markers if error]
    assert not errors, "\n".join(errors)
    skipped = [b for b in BLOCKS if b.not_run is not None]
    assert len(skipped) == len(markers), (len(skipped), markers)
    print(f"{len(BLOCKS)} Python blocks, {len(skipped)} marked not-run: " + ", ".join(b.id for b in skipped))


def test_not_run_blocks_are_valid_python():
    """A block that cannot run here (a viewer window) is still compiled, so a typo shows."""
    for block in BLOCKS:
        if block.not_run is not None:
            compile(block.code, block.id, "exec")


RUNNABLE = [b for b in BLOCKS if b.not_run is None]


@pytest.mark.parametrize("block", RUNNABLE, ids=[b.id for b in RUNNABLE])
def test_example_runs(block: Block, tmp_path):
    """The block runs as pasted in a fresh interpreter, in an empty directory."""
    script = tmp_path / f"{_slug(block.path.stem)}_{_slug(block.section)}_{block.index}.py"
    script.write_text(block.code, encoding="utf-8")
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    env.setdefault("MUJOCO_GL", "egl")
    try:
        done = subprocess.run([sys.executable, script.name], cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=TIMEOUT)  # fmt: skip
    except subprocess.TimeoutExpired as exc:
        pytest.fail(f"{block.id} (line {block.line}) ran longer than {TIMEOUT} s\n--- stderr ---\n{exc.stderr or ''}")
    if done.returncode != 0:
        pytest.fail(f"{block.id} (line {block.line}) exited with {done.returncode}\n--- stderr ---\n{done.stderr}"
                    f"\n--- stdout ---\n{done.stdout[-2000:]}")  # fmt: skip


# ------------------------------------------------------------------ the environment pages
def _expanded(page: Path) -> list[str]:
    """The page's lines with pymdownx.snippets includes (``--8<-- "path"``, relative to the root) expanded."""
    out = []
    for line in page.read_text(encoding="utf-8").splitlines():
        include = _SNIPPET.match(line)
        out += _expanded(ROOT / include["path"]) if include else [line]
    return out


def _table(page: Path, heading: str) -> list[dict[str, str]]:
    """The rows of the Markdown table(s) under ``## heading`` of ``page`` (header names lower-cased)."""
    rows, header, inside = [], None, False
    for line in _expanded(page):
        h = _HEADING.match(line)
        if h:
            inside, header = h[2].strip() == heading, None
            continue
        if not inside or not line.lstrip().startswith("|"):
            header = None if not line.strip() else header
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header is None:
            header = [c.lower() for c in cells]
        elif not set("".join(cells)) <= set("-: "):
            rows.append(dict(zip(header, cells)))
    assert rows, f"{page.relative_to(ROOT)} has no table under '## {heading}'"
    return rows


def _name(cell: str) -> str:
    match = re.fullmatch(r"`([A-Za-z_][A-Za-z0-9_]*)`", cell)
    assert match, f"the first cell must be a `name`, got {cell!r}"
    return match[1]


def _env_page(env_id: str) -> Path:
    task = gym.spec(env_id).kwargs["task"]
    return DOCS / "envs" / f"{task.replace('_', '-')}.md"


#: When an info key is there: the words of the page's "present" column, and the scenarios they mean.
PRESENCE = {
    "always": {"reset", "step", "reset gc", "step gc", "failure", "safety stop"},
    "after a step": {"step", "step gc", "failure", "safety stop"},
    "with a fixture": {"reset", "step", "failure", "safety stop"},
    "after a step, with a fixture": {"step", "failure", "safety stop"},
    "on failure": {"failure", "safety stop"},
    "at a safety stop": {"safety stop"},
}


def _observed_infos(env_id: str) -> dict[str, set[str]]:
    """Info key -> the scenarios whose info has it (a fixture is the LQT; "gc" has none)."""
    seen: dict[str, set[str]] = {}

    def note(scenario, info):
        for key in info:
            seen.setdefault(key, set()).add(scenario)

    reach = 0.0  # the farthest the start or a fixed goal lies from the task origin
    for updater, suffix in (("lqt", ""), ("gc", " gc")):
        env = gym.make(env_id, updater=updater)
        obs, info = env.reset(seed=0)
        reach = max(reach, float(np.linalg.norm(obs[OBS.ee_position])), float(np.linalg.norm(obs[OBS.target])))
        note("reset" + suffix, info)
        note("step" + suffix, env.step(np.zeros(3))[4])
        env.close()
    # A failure: a small workspace, and the hand pushing the EE out of it.
    env = gym.make(env_id, updater="lqt", workspace_radius=reach + 0.005, action_mode="force", safety="off")
    obs, _ = env.reset(seed=0)
    outward = obs[OBS.ee_position] / np.linalg.norm(obs[OBS.ee_position])
    for _ in range(250):
        _, _, terminated, _, info = env.step(outward)
        if terminated:
            break
    assert terminated and "failure" in info, "pushing the EE out of a small workspace did not end the episode"
    note("failure", info)
    # A safety stop: a collision threshold of 1 N, and the hand pushing.
    env = gym.make(env_id, updater="lqt", safety={"cartesian_collision": 1.0}, action_mode="force")
    env.reset(seed=0)
    for _ in range(250):
        _, _, terminated, _, info = env.step(outward)
        if terminated:
            break
    assert terminated and info["safety_stop"]["limit"] == "cartesian_collision", info.get("failure")
    note("safety stop", info)
    env.close()
    return seen


@pytest.mark.parametrize("env_id", vf_envs.ENV_IDS)
def test_env_page_lists_exactly_the_info_keys(env_id):
    page = _env_page(env_id)
    assert page.exists(), f"{env_id} has no page {page.relative_to(ROOT)}"
    rows = _table(page, "Info")
    documented = {_name(next(iter(r.values()))): r for r in rows}
    observed = _observed_infos(env_id)
    assert set(documented) == set(observed), (
        f"{page.name}: documented but never returned {sorted(set(documented) - set(observed))}, "
        f"returned but not documented {sorted(set(observed) - set(documented))}"
    )
    for key, row in documented.items():
        assert row.get("unit"), f"{page.name}: info key {key!r} has no unit cell (write '-' for none)"
        when = row.get("present", "")
        assert when in PRESENCE, f"{page.name}: {key!r} present {when!r}; write one of {list(PRESENCE)}"
        assert PRESENCE[when] == observed[key], f"{page.name}: {key!r} is there in {sorted(observed[key])}, not {when!r}"


@pytest.mark.parametrize("env_id", vf_envs.ENV_IDS)
def test_env_page_lists_every_keyword_argument(env_id):
    page = _env_page(env_id)
    rows = _table(page, "Arguments")
    documented = {_name(next(iter(r.values()))): r for r in rows}
    params = {n: p for n, p in inspect.signature(VirtualFixtureEnv.__init__).parameters.items() if n != "self"}
    assert set(documented) == set(params), (
        f"{page.name}: documented but not arguments {sorted(set(documented) - set(params))}, "
        f"arguments not documented {sorted(set(params) - set(documented))}"
    )
    registered = gym.spec(env_id).kwargs
    for name, row in documented.items():
        default = registered.get(name, params[name].default)
        cell = row.get("default", "").strip("`")
        try:
            value = ast.literal_eval(cell)
        except (ValueError, SyntaxError):
            pytest.fail(f"{page.name}: the default of {name!r} must be a Python literal in backticks, got {cell!r}")
        assert value == default and type(value) is type(default), f"{page.name}: {name}'s default is {default!r}, not {cell}"


def test_every_registered_env_has_a_page():
    for env_id in vf_envs.ENV_IDS:
        assert _env_page(env_id).exists(), env_id


@pytest.mark.parametrize("module", ["baselines.experiments.cli", "baselines.experiments.atlas"])
def test_report_page_names_every_option(module):
    import importlib

    parser = importlib.import_module(module)._parser()
    text = (DOCS / "report.md").read_text(encoding="utf-8")
    options = [o for a in parser._actions for o in a.option_strings if o.startswith("--") and o != "--help"]
    missing = [o for o in options if f"`{o}" not in text]
    assert not missing, f"docs/report.md does not name {parser.prog}'s {missing}"


# ------------------------------------------------------------------ the site
def test_site_builds_strict(tmp_path):
    """``mkdocs build --strict``: no warning (broken links and anchors, missing images, API objects); about 5 s here."""
    try:
        import mkdocs  # noqa: F401
        import mkdocstrings  # noqa: F401
    except ImportError:
        if os.environ.get("CI"):
            pytest.fail("mkdocs is not installed (pip install -e .[docs]) and CI is set")
        pytest.skip("mkdocs is not installed (pip install -e .[docs])")
    start = time.perf_counter()
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}  # Material's banner about MkDocs 2, not a build warning
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file", str(ROOT / "mkdocs.yml"),
                           "--site-dir", str(tmp_path / "site")], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=600)  # fmt: skip
    assert done.returncode == 0, f"mkdocs build --strict failed:\n{done.stderr[-5000:]}"
    assert (tmp_path / "site" / "index.html").exists()
    print(f"mkdocs build --strict: {time.perf_counter() - start:.1f} s")
