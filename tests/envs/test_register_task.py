"""A task defined here, in a test file, runs through gym.make, the scripted-operator interface and the runner.

That is the whole of adding a task (docs/design.md §4): a Task subclass, its scripted operator, one register call.
"""

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest

import vf_envs
from baselines.experiments import PROTOCOLS, RunSpec, load_results, run_sweep
from baselines.experiments.report import write_report
from baselines.experiments.runner import execute_run, report_settings
from baselines.profiles import sample_population
from baselines.scripted import ScriptedOperator, make_scripted_operator
from vf_envs import VFError
from vf_envs.curves import Curve
from vf_envs.envs import Task
from vf_envs.envs.task_metrics import common_metrics


@dataclass(frozen=True)
class HoldTheMiddleTask(Task):
    """Keep the EE at the middle of the arc for two seconds (a fixed goal)."""

    name = "hold_the_middle"
    env_name = "HoldTheMiddle"
    moving_target = False
    default_curve_name = "arc"
    updaters = ("gn", "gc")
    operator = "tests.envs.test_register_task:HoldOperator"
    duration: float = 2.0

    def start_phase(self, curve: Curve) -> float:
        return 0.4 * curve.length

    def target(self, curve: Curve, t: float) -> np.ndarray:
        return curve.position(0.5 * curve.length)

    def is_success(self, mean_error: float, min_error: float) -> bool:
        return bool(mean_error <= 0.02)

    def metrics(self, log, curve, dt, goal):
        out = common_metrics(dict(log))
        out["final_error_mm"] = 1000 * float(np.linalg.norm(log["x"][-1] - goal))
        return out


class HoldOperator(ScriptedOperator):
    """Aims the hand at the (seen, predicted) goal."""

    task = "hold_the_middle"

    def _intent(self, mem, x_now, x_hat, p_hat, v_target):
        mem.intended_velocity = np.zeros(3)
        return self._clamp(p_hat, x_now)


@pytest.fixture(scope="module")
def registered():
    return vf_envs.register_task(HoldTheMiddleTask)


def test_register_task_makes_an_env_id_with_the_tasks_step_limit(registered):
    assert registered == "vf_envs/HoldTheMiddle-v1" == vf_envs.env_id("hold_the_middle")
    assert vf_envs.TASK_ENV_IDS["hold_the_middle"] == registered
    assert gym.spec(registered).max_episode_steps == 100  # 2 s at 20 ms
    assert vf_envs.register_task(HoldTheMiddleTask) == registered  # idempotent


def test_the_task_runs_through_gym_make_and_its_scripted_operator(registered):
    env = gym.make(registered, updater="gn")
    profile = sample_population(0)[0].dominant
    operator = make_scripted_operator("hold_the_middle", profile, seed=1)
    assert isinstance(operator, HoldOperator)
    obs, _ = env.reset(seed=0)
    start = np.linalg.norm(obs[0:3] - obs[6:9])
    steps = 0
    while True:
        obs, _, terminated, truncated, info = env.step(operator.predict(obs)[0])
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == 100  # the registered step limit ended it
    assert info["tracking_error"] < 0.5 * start  # the operator moved the EE towards the goal
    env.close()


def test_the_runner_and_the_report_take_the_task(registered, tmp_path):
    spec = RunSpec("hold_the_middle", "gn", 0, "dominant", 0, 7, 1.0)
    log, row = execute_run(spec, population_seed=0)
    assert row["task"] == "hold_the_middle" and "final_error_mm" in row and len(log["time"]) == 1000
    protocol = PROTOCOLS["quick"].override(max_users=1, duration=0.4, tasks=("hold_the_middle",))
    specs = protocol.runs(sample_population(0), 0)
    assert {s.updater for s in specs} == {"gn", "gc"}  # the task's own updaters
    rows = run_sweep(specs, tmp_path, 0, workers=1, progress=False)
    assert len(load_results(tmp_path)) == len(rows) == len(specs)
    config = {"settings": report_settings({}, ("hold_the_middle",))}
    summary = write_report(rows, tmp_path, protocol="quick", seed=0, config=config, figures=False)
    assert set(summary["tasks"]["hold_the_middle"]) == {"gn", "gc"}
    assert summary["tasks"]["hold_the_middle"]["gn"]["final_error_mm"]["mean"] > 0
    assert summary["findings"] == []  # none of the paper's claims concern this task
    assert "Hold the middle (a registered task)" in (tmp_path / "report.md").read_text()


def test_bad_tasks_are_refused():
    class Nameless(HoldTheMiddleTask):
        name = ""

    with pytest.raises(VFError, match="lower-case identifier"):
        vf_envs.register_task(Nameless)

    class Clash(HoldTheMiddleTask):
        name = "another_hold"
        env_name = "TargetFollowing"

    with pytest.raises(VFError, match="already used"):
        vf_envs.register_task(Clash)
    with pytest.raises(VFError, match="concrete Task subclass"):
        vf_envs.register_task(int)
    with pytest.raises(VFError, match="unknown task"):
        vf_envs.env_id("juggling")


def test_a_task_with_an_unknown_camera_is_refused_at_registration():
    from vf_envs.envs.tasks import TargetFollowingTask

    class Blurry(TargetFollowingTask):
        name = "blurry_following"
        env_name = "BlurryFollowing"
        camera = "fisheye"

    with pytest.raises(VFError, match="camera must be one of .*oblique.*fisheye"):
        vf_envs.register_task(Blurry)
