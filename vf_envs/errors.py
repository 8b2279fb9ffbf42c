"""The package's single exception root.

Every check of user input in :mod:`vf_envs` raises :class:`VFError`, a
:class:`ValueError` subclass, with a message that names the bad value and what
is allowed, so that ``except ValueError`` keeps working for callers that do not
know this package.
"""

from __future__ import annotations

__all__ = ["VFError", "VFWarning"]


class VFError(ValueError):
    """Invalid input or configuration given to a :mod:`vf_envs` object."""


class VFWarning(UserWarning):
    """Something :mod:`vf_envs` did that a caller asked for but should know of (e.g. ``strict=False``)."""
