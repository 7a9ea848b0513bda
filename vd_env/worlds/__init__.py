"""Worlds the environment runs in: the planner's own virtual dynamics, and pymunk physics.

:data:`WORLDS` names every world once; :func:`world_class` imports one by name (pymunk loads
only when a pymunk world is asked for).  A new world is a :class:`World` subclass in a module
of its own and one entry here, or, from outside the package, one call of
:func:`register_world`: the tasks and the environment use only :class:`World`'s interface.
"""

from __future__ import annotations

import importlib

from .base import World, WorldSnapshot
from .virtual import VirtualWorld, substeps_for

#: World name -> "module:class" (imported on first use).
WORLDS: dict[str, str] = {
    "virtual": "vd_env.worlds.virtual:VirtualWorld",
    "pymunk": "vd_env.worlds.pymunk.world:PymunkWorld",
}
#: The worlds that ship with the package, in order.
WORLD_NAMES: tuple[str, ...] = tuple(WORLDS)
#: The world of a task file that names none.
DEFAULT_WORLD = "virtual"


def world_names() -> tuple[str, ...]:
    """Every world known now: the shipped ones and any :func:`register_world` added."""
    return tuple(WORLDS)


def register_world(name: str, target: str) -> None:
    """Make ``world=name`` (a task file's ``world:`` or the env's keyword) build the
    :class:`World` subclass at ``target`` (``"module:Class"``, imported on first use)."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"a world's name must be an identifier, got {name!r}")
    if not isinstance(target, str) or target.count(":") != 1:
        raise ValueError(f"a world's target must read 'module:Class', got {target!r}")
    WORLDS[name] = target


def world_class(name: str) -> type[World]:
    """The world class called ``name`` (one of :func:`world_names`)."""
    if name not in WORLDS:
        raise ValueError(f"world must be one of {', '.join(world_names())}, got {name!r}")
    module, cls = WORLDS[name].split(":")
    found = getattr(importlib.import_module(module), cls)
    if not (isinstance(found, type) and issubclass(found, World)):
        raise TypeError(f"world {name!r}: {WORLDS[name]} is not a vd_env.worlds.World subclass")
    return found


__all__ = ["DEFAULT_WORLD", "WORLDS", "WORLD_NAMES", "World", "WorldSnapshot", "VirtualWorld", "register_world",
           "substeps_for", "world_class", "world_names"]
