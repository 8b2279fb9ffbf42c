"""Simulated operators for the vf_envs environments (scripted and learned).

Operators use only the public API of :mod:`vf_envs`; nothing in ``vf_envs``
imports this package.
"""

from typing import Any

__all__ = ["load_operator"]


def load_operator(task: str | None = None, kind: str = "ppo", *, path: Any = None, seed: int | None = 0,
                  profile: Any = None) -> Any:  # fmt: skip
    """An operator with stable-baselines3's ``predict`` signature.

    Args:
        task: a registered task. With ``kind="ppo"``: one whose policy is
            shipped in ``baselines/policies/<task>/``
            (:data:`baselines.ppo.SHIPPED_POLICIES`); it is never joined into
            a path as given.
        kind: "ppo" -- a trained policy (delay, noise and observation
            normalisation inside); or "scripted" -- the task's scripted
            operator (:mod:`baselines.scripted`) with ``profile`` (default:
            :meth:`OperatorProfile.expert`).
        path: a directory written by ``vf-train`` (your own policy), instead
            of ``task``; it is validated, and nothing in it is unpickled.
        seed: seed of the operator's own noise.
        profile: the user, an :class:`~baselines.profiles.OperatorProfile`: the scripted
            operator's whole model; a PPO operator perceives with its delay, perception noise and
            reach cycle (:func:`baselines.ppo.observation_for`). Give the env the same user's arm
            (``operator_profile=profile.arm``).
    """
    from vf_envs import VFError

    if kind == "ppo":
        from baselines.ppo import PPOOperator, shipped_policy_dir

        if path is not None:
            if task is not None:
                raise VFError("give either task (a shipped policy) or path (your own), not both")
            return PPOOperator(path, seed=seed, profile=profile)
        return PPOOperator(shipped_policy_dir(task), seed=seed, profile=profile)
    if kind == "scripted":
        from baselines.profiles import OperatorProfile
        from baselines.scripted import make_scripted_operator

        if path is not None:
            raise VFError("path= is for trained (kind='ppo') operators")
        return make_scripted_operator(task, profile or OperatorProfile.expert(), seed=seed)
    raise VFError(f"kind must be 'ppo' or 'scripted', got {kind!r}")
