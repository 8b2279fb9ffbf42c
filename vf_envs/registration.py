"""Registration of the tasks' environment ids with Gymnasium (all in one place).

Every registered task (:data:`vf_envs.envs.tasks.TASKS`) gets the id
``vf_envs/<env_name>-v1``, its step limit from the task's duration:

=============================== ================= ============ ==================================
id                              task              length       default curve
=============================== ================= ============ ==================================
``vf_envs/CenterReaching-v1``   center reaching   3000 steps   ``demonstrated_arc`` (r ≈ 10 cm)
``vf_envs/TargetFollowing-v1``  target following  2500 steps   ``demonstrated_monitor_path`` (3.65 m)
=============================== ================= ============ ==================================

At the default agent step of 20 ms these are 60 s and 50 s, the run lengths
of the paper (Sec. IV-B, IV-C). :func:`register_task` adds a task of your own.

``-v0`` (Gymnasium's convention: a changed behaviour gets a new version, the
old one stays) is each id with its earlier defaults, :data:`V0_DEFAULTS`:
the admittance relative to the moving reference, no safety limits and the
measurement model without its sampling jitter; and the task's own
(``Task.v0_fields``: target following's LQT predicted x).
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from vf_envs.envs.tasks import TASKS, Task, add_task
from vf_envs.errors import VFError

__all__ = ["ENV_IDS", "ENV_VERSION", "LEGACY_ENV_IDS", "TASK_ENV_IDS", "V0_DEFAULTS", "env_id", "register_envs",
           "register_task"]  # fmt: skip

_ENTRY = "vf_envs.envs.vf_env:VirtualFixtureEnv"
#: The current version of every env id (``vf_envs/<env_name>-v<ENV_VERSION>``).
ENV_VERSION = 1
#: What ``-v0`` sets against the current defaults (docs/design.md §7.2; the envs' Version History).
V0_DEFAULTS = {"admittance_form": "relative", "safety": "off", "sensor_noise": {"timing_jitter": 0.0}}
#: The current Gymnasium id of each registered task (the one map; :func:`register_task` adds to it).
TASK_ENV_IDS: dict[str, str] = {}


def env_id(task: str, version: int = ENV_VERSION) -> str:
    """The Gymnasium id of a registered task, e.g. ``vf_envs/CenterReaching-v1`` (``version=0``: its ``-v0``)."""
    from vf_envs.envs.tasks import make_task  # validates the name

    if version not in (0, ENV_VERSION):
        raise VFError(f"env versions are 0 and {ENV_VERSION}, got {version!r}")
    return f"vf_envs/{type(make_task(task)).env_name}-v{version}"


def register_task(task: type[Task]) -> str:
    """Register a Task subclass and its env ids ``vf_envs/<env_name>-v1`` (and ``-v0``); return the first (idempotent).

    The id's step limit is the task's duration at the 20 ms agent step; the
    runner (``vf-report --tasks``), the report and ``vf-train`` take it by its
    :attr:`~vf_envs.envs.tasks.Task.name`.
    """
    add_task(task)
    steps = task().max_episode_steps()
    v0_task = task(**task.v0_fields) if task.v0_fields else task.name
    for version, kwargs in ((ENV_VERSION, {"task": task.name}), (0, {"task": v0_task, **V0_DEFAULTS})):
        gym_id = f"vf_envs/{task.env_name}-v{version}"
        if gym_id not in registry:
            register(id=gym_id, entry_point=_ENTRY, max_episode_steps=steps, kwargs=kwargs)
    TASK_ENV_IDS[task.name] = f"vf_envs/{task.env_name}-v{ENV_VERSION}"
    return TASK_ENV_IDS[task.name]


def register_envs() -> None:
    """Register the ids of every task in :data:`~vf_envs.envs.tasks.TASKS` (idempotent)."""
    for task in list(TASKS.values()):
        register_task(task)


register_envs()
#: The current ids of the built-in tasks (center reaching, target following).
ENV_IDS = tuple(TASK_ENV_IDS.values())
#: Their ``-v0`` ids (the earlier defaults, :data:`V0_DEFAULTS`).
LEGACY_ENV_IDS = tuple(i.replace(f"-v{ENV_VERSION}", "-v0") for i in ENV_IDS)
