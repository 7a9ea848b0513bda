"""The virtual-dynamics planner: batched, exact, planar."""

from .planner import (
    APPROACHING,
    COUPLED,
    LAWS,
    RELEASED,
    Diagnostics,
    Planner,
    PlannerDivergence,
    PlannerState,
    Sensing,
)

__all__ = ["APPROACHING", "COUPLED", "RELEASED", "LAWS", "Diagnostics", "Planner", "PlannerDivergence", "PlannerState",
           "Sensing"]
