"""vd-env: cooperative multi-arm manipulation by virtual dynamics (Tsuji et al.), as a benchmark.

The planner (:class:`Planner`) is exact, batched and planar; scenarios are YAML files
(:func:`load_scenario`).
"""

from .planner import Diagnostics, Planner, PlannerState
from .scenario import (
    ArmSpec,
    ConfigError,
    RelativeMotion,
    Scenario,
    load_scenario,
    scenario_from_dict,
    solve_initial_joints,
)

__version__ = "0.1.0"

__all__ = [
    "ArmSpec",
    "ConfigError",
    "Diagnostics",
    "Planner",
    "PlannerState",
    "RelativeMotion",
    "Scenario",
    "load_scenario",
    "scenario_from_dict",
    "solve_initial_joints",
]

from .env.registration import register_all as _register_all  # noqa: E402

_register_all()
