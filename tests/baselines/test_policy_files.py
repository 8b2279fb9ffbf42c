"""A trained operator's files are validated as they are loaded: what a hostile or damaged copy holds is one VFError."""

import json
import os
import shutil
import time

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from baselines import load_operator  # noqa: E402
from baselines.ppo import shipped_policy_dir  # noqa: E402
from vf_envs import VFError  # noqa: E402


@pytest.fixture
def policy(tmp_path):
    out = tmp_path / "policy"
    shutil.copytree(shipped_policy_dir("target_following"), out)
    return out


def _config(policy, change):
    meta = json.loads((policy / "config.json").read_text())
    change(meta)
    (policy / "config.json").write_text(json.dumps(meta))


def _weights(policy, change):
    state = torch.load(policy / "policy.pt", weights_only=True)
    change(state)
    torch.save(state, policy / "policy.pt")


def _normalization(policy, **arrays):
    with np.load(policy / "normalization.npz") as data:
        content = {k: data[k] for k in data.files}
    content.update(arrays)
    np.savez(policy / "normalization.npz", **content)


def test_the_shipped_copy_loads(policy):
    op = load_operator(path=policy)
    assert op.predict(np.zeros(op.meta["policy"]["obs_dim"]))[0].shape == (3,)


def _first_weight(state):
    return next(k for k in state if k.endswith("weight"))


@pytest.mark.parametrize("damage, match", [
    (lambda p: _weights(p, lambda s: s[_first_weight(s)].view(-1).__setitem__(0, float("nan"))), "holds a NaN or an inf"),
    (lambda p: _weights(p, lambda s: s.__setitem__(_first_weight(s), s[_first_weight(s)].to(torch.int64))),
     "torch.int64, not floating point"),
    (lambda p: _normalization(p, obs_mean=np.array(["a"] * 18)), "obs_mean must be a real array"),
    (lambda p: _normalization(p, obs_mean=np.zeros(18, complex)), "obs_mean must be a real array"),
    (lambda p: _normalization(p, obs_mean=np.zeros(18, bool)), "obs_mean must be a real array"),
    (lambda p: _normalization(p, epsilon=np.ones(3)), "epsilon must be a real scalar"),
    (lambda p: _normalization(p, obs_var=np.full(18, 1e308)), r"obs_var must lie in \[0, 1e12\]"),
    (lambda p: (p / "normalization.npz").write_bytes((p / "normalization.npz").read_bytes()[:200]),
     "not a normalization file written by vf-train"),
    (lambda p: (p / "config.json").write_text('{"a": ' * 100_000 + "1" + "}" * 100_000), "not a readable JSON file"),
    (lambda p: (p / "config.json").write_text('{"task": ' + "9" * 5000 + "}"), "not a readable JSON file"),
    (lambda p: _config(p, lambda m: m["ppo"].__setitem__("net_arch", [4096] * 8)),
     "makes 235.* parameters, more than the 5000000"),
    (lambda p: _config(p, lambda m: m["observation"].__setitem__("delay", 1e300)), r"delay must lie in \[0, 2\]"),
    (lambda p: _config(p, lambda m: m.__setitem__("agent_dt", 1e-300)), r"agent_dt must be a number in \[0.0001, 1\]"),
])
def test_a_damaged_policy_is_one_line_at_load(policy, damage, match):
    damage(policy)
    start = time.monotonic()
    with pytest.raises(VFError, match=match) as info:
        load_operator(path=policy)
    assert time.monotonic() - start < 10.0 and "\n" not in str(info.value) and len(str(info.value)) < 500


def test_policy_files_that_are_not_regular_files_are_refused_without_reading(policy):
    (policy / "config.json").unlink()
    os.mkfifo(policy / "config.json")  # a read would block
    with pytest.raises(VFError, match="is not a regular file|holds no trained operator"):
        load_operator(path=policy)


@pytest.mark.parametrize("kwargs, match", [({"path": 5}, "must be a path"), ({"seed": -1}, "seed must be an integer >= 0")])
def test_bad_arguments_to_load_operator(policy, kwargs, match):
    with pytest.raises(VFError, match=match):
        load_operator(**{"path": policy, **kwargs})
