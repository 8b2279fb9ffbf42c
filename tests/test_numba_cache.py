"""The kernels are cached on disk, in a directory keyed on every kernel file (vf_envs._numba_cache)."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from numba.core.registry import CPUDispatcher

import vf_envs
from vf_envs import _numba_cache
from vf_envs.envs import _ticks, benchmark


def _dispatchers():
    import importlib
    import pkgutil

    for info in pkgutil.walk_packages(vf_envs.__path__, "vf_envs."):
        module = importlib.import_module(info.name)
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == info.name:
                yield f"{info.name}.{name}", value


def test_every_kernel_is_cached_in_the_directory_of_the_digest():
    found = dict(_dispatchers())
    assert "vf_envs.envs._ticks.run_ticks" in found and len(found) >= 15
    assert _numba_cache.CACHE_DIR.name.endswith(_numba_cache.kernel_digest()[:20])
    for name, dispatcher in found.items():
        assert dispatcher._cache is not None and hasattr(dispatcher._cache, "cache_path"), f"{name} is not cached"
        assert Path(dispatcher._cache.cache_path).is_relative_to(_numba_cache.CACHE_DIR), name


def test_a_function_of_ones_own_keeps_numbas_cache(tmp_path, monkeypatch):
    """The package sets numba's cache directory only while it decorates its own kernels."""
    import numba
    from numba.core import config

    assert config.CACHE_DIR == os.environ.get("NUMBA_CACHE_DIR", "")
    module = tmp_path / "own_kernel.py"
    module.write_text("import numba\n\n@numba.njit(cache=True)\ndef twice(x):\n    return 2 * x\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import own_kernel

    assert own_kernel.twice(3) == 6 and isinstance(own_kernel.twice, numba.core.registry.CPUDispatcher)
    assert not Path(own_kernel.twice._cache.cache_path).is_relative_to(_numba_cache.CACHE_DIR)


def test_earlier_digests_are_pruned(tmp_path):
    base = tmp_path / "cache"
    dirs = [base / f"numba-{i}" for i in range(5)]
    for i, d in enumerate(dirs):
        d.mkdir(parents=True)
        os.utime(d, (1000 + i, 1000 + i))
    (base / "unrelated").mkdir()
    _numba_cache._prune(base, "numba-", dirs[0])
    kept = sorted(p.name for p in base.iterdir())
    assert kept == ["numba-0", "numba-3", "numba-4", "unrelated"]  # the current one and the two most recent others


def test_the_digest_follows_the_kernel_files_only(tmp_path):
    root = tmp_path / "pkg"
    shutil.copytree(_numba_cache.PACKAGE_DIR, root, ignore=shutil.ignore_patterns("__pycache__", "data"))
    before = _numba_cache.kernel_digest(root)
    assert before == _numba_cache.kernel_digest(_numba_cache.PACKAGE_DIR)
    (root / "errors.py").write_text((root / "errors.py").read_text() + "\n# a comment\n")  # no kernel in it
    assert _numba_cache.kernel_digest(root) == before
    loop = root / "control" / "loop.py"  # called by the tick loop, defined elsewhere
    loop.write_text(loop.read_text() + "\n# a comment\n")
    assert _numba_cache.kernel_digest(root) != before


@pytest.mark.slow
def test_a_second_process_loads_the_tick_loop_from_the_cache(tmp_path):
    """In a fresh cache directory: the first process compiles and writes, the second only reads."""
    program = textwrap.dedent(
        """
        import gymnasium as gym, vf_envs
        from vf_envs.envs import _ticks
        env = gym.make("vf_envs/CenterReaching-v1", updater="gn")
        env.reset(seed=0)
        env.step(env.action_space.sample())
        print(sum(_ticks.run_ticks.stats.cache_hits.values()), sum(_ticks.run_ticks.stats.cache_misses.values()))
        """
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    runs = [subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, env=env, timeout=600)
            for _ in range(2)]  # fmt: skip
    (hits1, misses1), (hits2, misses2) = [tuple(map(int, r.stdout.split())) for r in runs]
    assert (hits1, misses1) == (0, 1) and (hits2, misses2) == (1, 0), [r.stderr[-2000:] for r in runs]
    assert any((tmp_path / "numba").rglob("_ticks.run_ticks-*.nbi"))


def test_the_tick_loops_call_mujoco_by_symbol_name():
    """No ctypes addresses in the compiled code: what makes it cacheable (vf_envs.sim.mjc)."""
    from numba import types

    from vf_envs.sim import mjc

    for name in ("mj_step1", "mj_step2", "mj_jacSite", "mj_jacBodyCom", "mj_solveM"):
        fn = getattr(mjc, name)
        assert isinstance(fn, types.ExternalFunction) and fn.symbol == name
    assert _ticks.run_ticks._cache is not None and benchmark is not None
