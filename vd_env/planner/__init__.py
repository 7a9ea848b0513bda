"""The virtual-dynamics planner: batched, exact, planar."""

from .planner import (
    APPROACHING,
    COUPLED,
    LAWS,
    RELEASED,
    TANK_UNFILLED,
    Diagnostics,
    Planner,
    PlannerDivergence,
    PlannerState,
    Sensing,
)

__all__ = ["APPROACHING", "COUPLED", "RELEASED", "TANK_UNFILLED", "LAWS", "Diagnostics", "Planner", "PlannerDivergence",
           "PlannerState", "Sensing"]
