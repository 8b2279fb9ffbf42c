"""Simulated operators for the vf_envs environments (scripted and learned).

Operators use only the public API of :mod:`vf_envs`; nothing in ``vf_envs``
imports this package.
"""

from typing import Any

__all__ = ["load_operator"]


def load_operator(task: str, kind: str = "ppo", *, seed: int | None = 0, profile: Any = None) -> Any:
    """An operator for ``task`` with stable-baselines3's ``predict`` signature.

    Args:
        task: "center_reaching" or "target_following".
        kind: "ppo" -- the policy shipped in ``baselines/policies/<task>/``
            (delay, noise and observation normalisation inside); or
            "scripted" -- :mod:`baselines.scripted` with ``profile``
            (default: :meth:`OperatorProfile.expert`).
        seed: seed of the operator's own noise.
        profile: the scripted operator's :class:`~baselines.profiles.OperatorProfile`.
    """
    from vf_envs import VFError

    if kind == "ppo":
        from baselines.ppo import PPOOperator, shipped_policy_dir

        return PPOOperator(shipped_policy_dir(task), seed=seed)
    if kind == "scripted":
        from baselines.profiles import OperatorProfile
        from baselines.scripted import make_scripted_operator

        return make_scripted_operator(task, profile or OperatorProfile.expert(), seed=seed)
    raise VFError(f"kind must be 'ppo' or 'scripted', got {kind!r}")
