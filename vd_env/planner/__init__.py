"""The virtual-dynamics planner: batched, exact, planar."""

from .planner import COUPLINGS, LAWS, Diagnostics, Planner, PlannerState

__all__ = ["COUPLINGS", "LAWS", "Diagnostics", "Planner", "PlannerState"]
