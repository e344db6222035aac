"""Behaviours from the seeds, one file each, and the registry.

Registering is one line at the bottom of a behaviour file:
``register(MyBehaviour)``. ``tests/behaviours/test_registry.py`` fails when
a file here defines a behaviour that is not registered.
"""

from __future__ import annotations

import importlib
import pkgutil

from app.behaviours.base import BaseBehaviour

_REGISTRY: dict[str, type[BaseBehaviour]] = {}
NOT_BEHAVIOURS = {"base"}


def register(cls: type[BaseBehaviour]) -> type[BaseBehaviour]:
    if cls.NAME in _REGISTRY and _REGISTRY[cls.NAME] is not cls:
        raise ValueError(f"behaviour name {cls.NAME!r} registered twice")
    _REGISTRY[cls.NAME] = cls
    return cls


def _load_all() -> None:
    for info in pkgutil.iter_modules(__path__):
        if info.name not in NOT_BEHAVIOURS:
            importlib.import_module(f"{__name__}.{info.name}")


def registry() -> dict[str, type[BaseBehaviour]]:
    _load_all()
    return dict(sorted(_REGISTRY.items()))


def get_behaviour(name: str) -> type[BaseBehaviour]:
    reg = registry()
    try:
        return reg[name]
    except KeyError:
        raise ValueError(f"unknown behaviour {name!r}; known: {', '.join(reg)}") from None
