"""The closed circle on the atlas's curve axis: both tasks run on it, target following at its default target speed."""

from __future__ import annotations

import pytest

from baselines.experiments.atlas import parse_axis
from baselines.experiments.protocol import CURVE_SETS
from baselines.experiments.runner import _laps_for, task_curve
from vf_envs.curves import library
from vf_envs.envs.tasks import make_task


def test_the_curve_axis_takes_the_circle():
    assert "circle" in CURVE_SETS
    assert parse_axis("curve=circle,demonstrated") == ("curve", ("circle", "demonstrated"))
    assert task_curve("center_reaching", "circle") == task_curve("target_following", "circle") == "circle"


def test_target_following_laps_the_circle_at_its_default_target_speed():
    task = make_task("target_following")
    lapped = _laps_for(task, "circle")
    default_speed = library.make_curve(task.default_curve_name).length / task.duration
    assert lapped.laps * library.make_curve("circle").length / lapped.duration == pytest.approx(default_speed)
    assert _laps_for(task, "demonstrated") is task and _laps_for(make_task("center_reaching"), "circle").name == (
        "center_reaching")  # fmt: skip
