"""Every library curve at its defaults is usable in both environments, or refused with a message that says why.

Open curves run; closed ones (circle, ellipse, figure-eight) are refused
because the phase does not wrap, and run with ``closed_curve="open"``; a
curve with no centre in reach (the staircase) is refused by center reaching,
which then takes it with ``goal="osculating"``.
"""

import gymnasium as gym
import numpy as np
import pytest

import vf_envs  # noqa: F401 - registers the ids
from baselines.profiles import sample_population
from baselines.scripted import make_scripted_operator
from vf_envs import VFError
from vf_envs.curves import library
from vf_envs.envs.tasks import CenterReachingTask
from vf_envs.envs.vf_env import CLOSED_GAP

IDS = {"center_reaching": "vf_envs/CenterReaching-v1", "target_following": "vf_envs/TargetFollowing-v1"}
CLOSED = {"circle", "ellipse", "figure_eight"}
NO_CENTRE = {"corner_path"}  # straight pieces and corners: its equidistant point is metres away


def _run(name, steps=100, **kwargs):
    """``steps`` agent steps of the task's scripted operator; the per-step tracking errors [m]."""
    env = gym.make(IDS[name], updater="lqt", **kwargs)  # kwargs may hold a Task object that replaces the id's
    operator = make_scripted_operator(name, sample_population(seed=0)[0].dominant, seed=0)
    obs, _ = env.reset(seed=0)
    errors = []
    for _ in range(steps):
        obs, _, terminated, _, info = env.step(operator.predict(obs)[0])
        assert not terminated, info.get("failure")
        errors.append(info["tracking_error"])
    env.close()
    return np.array(errors)


def test_the_library_is_the_one_listed_here():
    assert set(library.CURVES) == {"arc", "monitor_path"} | CLOSED | NO_CENTRE | {"helix"}


@pytest.mark.parametrize("task", sorted(IDS))
@pytest.mark.parametrize("name", library.available_curves())
def test_every_library_curve_in_both_envs(name, task):
    curve = library.make_curve(name)
    gap = np.linalg.norm(curve.position(curve.length) - curve.position(0.0))
    assert (gap < CLOSED_GAP) == (name in CLOSED) == curve.closed, gap  # the closed shapes are Curve.closed: they wrap
    kwargs = {"curve": name}
    if task == "center_reaching" and name in NO_CENTRE:
        with pytest.raises(VFError, match="no centre within reach.*goal='osculating'"):
            gym.make(IDS[task], curve=name)
        kwargs["task"] = CenterReachingTask(goal="osculating")
    errors = _run(task, **kwargs)
    if task == "target_following":  # the target starts where the EE does and moves at a few cm/s
        assert errors.max() < 0.03, errors.max()
    else:  # the operator heads for the goal: 1 cm nearer, or within the success radius if it starts nearer
        assert errors.min() < max(errors[0] - 0.01, CenterReachingTask.success_radius), (errors[0], errors.min())


def test_a_goal_out_of_the_arms_reach_is_refused():
    far = library.arc(radius=0.35, center=(0.05, 0.0, 0.3))  # the arc is in reach; its centre, over the base, is not
    with pytest.raises(VFError, match="goal"):
        gym.make(IDS["center_reaching"], curve=far)
