"""The virtual-dynamics planner: batched, exact, planar."""

from .planner import COUPLINGS, LAWS, Diagnostics, Planner, PlannerState, Sensing

__all__ = ["COUPLINGS", "LAWS", "Diagnostics", "Planner", "PlannerState", "Sensing"]
