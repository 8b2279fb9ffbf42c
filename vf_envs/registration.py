"""Registration of the tasks' environment ids with Gymnasium (all in one place).

Every registered task (:data:`vf_envs.envs.tasks.TASKS`) gets the id
``vf_envs/<env_name>-v0``, its step limit from the task's duration:

=============================== ================= ============ ==================================
id                              task              length       default curve
=============================== ================= ============ ==================================
``vf_envs/CenterReaching-v0``   center reaching   3000 steps   ``demonstrated_arc`` (r ≈ 10 cm)
``vf_envs/TargetFollowing-v0``  target following  2500 steps   ``demonstrated_monitor_path`` (3.65 m)
=============================== ================= ============ ==================================

At the default agent step of 20 ms these are 60 s and 50 s, the run lengths
of the paper (Sec. IV-B, IV-C). :func:`register_task` adds a task of your own.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from vf_envs.envs.tasks import TASKS, Task, add_task

__all__ = ["ENV_IDS", "TASK_ENV_IDS", "env_id", "register_envs", "register_task"]

_ENTRY = "vf_envs.envs.vf_env:VirtualFixtureEnv"
#: The Gymnasium id of each registered task (the one map; :func:`register_task` adds to it).
TASK_ENV_IDS: dict[str, str] = {}


def env_id(task: str) -> str:
    """The Gymnasium id of a registered task, e.g. ``vf_envs/CenterReaching-v0``."""
    from vf_envs.envs.tasks import make_task  # validates the name

    return f"vf_envs/{type(make_task(task)).env_name}-v0"


def register_task(task: type[Task]) -> str:
    """Register a Task subclass and its env id ``vf_envs/<env_name>-v0``; return the id (idempotent).

    The id's step limit is the task's duration at the 20 ms agent step; the
    runner (``vf-report --tasks``), the report and ``vf-train`` take it by its
    :attr:`~vf_envs.envs.tasks.Task.name`.
    """
    add_task(task)
    gym_id = f"vf_envs/{task.env_name}-v0"
    if gym_id not in registry:
        register(id=gym_id, entry_point=_ENTRY, max_episode_steps=task().max_episode_steps(),
                 kwargs={"task": task.name})  # fmt: skip
    TASK_ENV_IDS[task.name] = gym_id
    return gym_id


def register_envs() -> None:
    """Register the ids of every task in :data:`~vf_envs.envs.tasks.TASKS` (idempotent)."""
    for task in list(TASKS.values()):
        register_task(task)


register_envs()
#: The ids of the built-in tasks (center reaching, target following).
ENV_IDS = tuple(TASK_ENV_IDS.values())
