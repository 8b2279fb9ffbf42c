"""Simulated operators for the vf_envs environments (scripted and learned).

Operators use only the public API of :mod:`vf_envs`; nothing in ``vf_envs``
imports this package.
"""
