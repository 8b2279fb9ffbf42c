"""MuJoCo model of the Panda, its F/T sensor and handle, and the task scene."""

from vf_envs.sim.panda import EE_SITE, FT_SITE, HANDLE_BODY, HANDLE_MASS, JOINT_NAMES, build_scene, panda_data

__all__ = ["EE_SITE", "FT_SITE", "HANDLE_BODY", "HANDLE_MASS", "JOINT_NAMES", "build_scene", "panda_data"]
