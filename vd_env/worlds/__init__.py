"""Worlds the environment can run in: the planner's virtual dynamics, and pymunk physics."""

from .base import World, WorldSnapshot
from .virtual import VirtualWorld

__all__ = ["World", "WorldSnapshot", "VirtualWorld"]
