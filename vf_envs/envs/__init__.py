"""The environment class, its tasks, and the registration of the env ids."""

from vf_envs.envs.tasks import TASKS, CenterReachingTask, TargetFollowingTask, Task, make_task
from vf_envs.envs.vf_env import RECORD_FIELDS, VirtualFixtureEnv

__all__ = ["RECORD_FIELDS", "TASKS", "CenterReachingTask", "Task", "TargetFollowingTask", "VirtualFixtureEnv", "make_task"]
