"""Registry of phase updaters by name.

>>> from vf_envs.phase import make_updater, available_updaters
>>> available_updaters()
('analytic', 'exact', 'gc', 'gn', 'lqt', 'vm')
>>> upd = make_updater("lqt", preset="center_reaching")
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any, TypeVar

from vf_envs.errors import VFError
from vf_envs.phase.base import PhaseUpdater

__all__ = ["available_updaters", "builtin_updaters", "get_updater_class", "make_updater", "register_updater"]

_REGISTRY: dict[str, type[PhaseUpdater]] = {}
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")

U = TypeVar("U", bound=type[PhaseUpdater])


def register_updater(name: str) -> Callable[[U], U]:
    """Class decorator: register a :class:`PhaseUpdater` subclass under ``name``.

    Names are lower-case identifiers; registering a taken name raises.
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise VFError(f"updater name must be a lower-case identifier, got {name!r}")

    def decorator(cls: U) -> U:
        if not (isinstance(cls, type) and issubclass(cls, PhaseUpdater)):
            raise VFError(f"register_updater({name!r}) needs a PhaseUpdater subclass, got {cls!r}")
        if name in _REGISTRY:
            raise VFError(f"updater name {name!r} is already registered to {_REGISTRY[name].__qualname__}")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return decorator


def available_updaters() -> tuple[str, ...]:
    """Names of all registered updaters, sorted."""
    return tuple(sorted(_REGISTRY))


def builtin_updaters() -> tuple[str, ...]:
    """Names of the updaters this package registers, sorted (those of one's own, defined elsewhere, left out)."""
    return tuple(name for name in available_updaters() if _REGISTRY[name].__module__.startswith("vf_envs."))


def get_updater_class(name: str) -> type[PhaseUpdater]:
    """The class registered under ``name``."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise VFError(
            f"unknown phase updater {name!r}; available: {', '.join(available_updaters())}"
        ) from None


def make_updater(name: str, **options: Any) -> PhaseUpdater:
    """Construct the updater ``name`` with keyword ``options`` (its Config fields)."""
    return get_updater_class(name)(**options)
