"""Scenarios: what the planner plans for (the arms, the task point, the gains).

* :mod:`.spec`: the frozen dataclasses (:class:`Scenario`, :class:`ArmSpec`, ...);
* :mod:`.load`: YAML to :class:`Scenario`, with errors that name the file, arm and field;
* :mod:`.reach`: initial joints for a task pose, target shortfall with locked joints;
* :mod:`.generators`: rings of arms and random teams, for benchmarks and invariant tests.
"""

from .load import ConfigError, load_scenario, scenario_from_dict
from .reach import (
    REACH_TOLERANCE,
    check_posture,
    closest_approach,
    initial_sigma_min,
    relative_shortfall,
    solve_initial_joints,
    target_shortfall,
)
from .spec import (
    CONTACT_DOF,
    CONTACT_TYPES,
    PROFILES,
    ArmSpec,
    Avoidance,
    RelativeMotion,
    Scenario,
    Singularity,
    Stabilisation,
    check_times,
    stable_dt,
    stiffest_rate,
)

__all__ = [
    "CONTACT_DOF",
    "CONTACT_TYPES",
    "PROFILES",
    "ArmSpec",
    "ConfigError",
    "RelativeMotion",
    "Scenario",
    "Avoidance",
    "Singularity",
    "Stabilisation",
    "REACH_TOLERANCE",
    "check_posture",
    "check_times",
    "closest_approach",
    "initial_sigma_min",
    "relative_shortfall",
    "load_scenario",
    "scenario_from_dict",
    "solve_initial_joints",
    "stable_dt",
    "stiffest_rate",
    "target_shortfall",
]
