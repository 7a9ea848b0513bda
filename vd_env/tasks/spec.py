"""A benchmark task: a scenario plus per-episode randomisation, success rule, reward and timing.

The YAML form is in :mod:`vd_env.tasks.load`; how episodes are drawn in
:mod:`vd_env.tasks.episodes`.  Every numeric field is a keyword override of the envs
(:meth:`TaskSpec.with_overrides`), validated by :func:`validate_task` whether it comes from a
file or a keyword.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..planner import LAWS
from ..scenario import ConfigError, Scenario, check_times, stable_dt
from ..scenario.spec import ARRIVAL_FEEDFORWARD
from ..scenario.tuning import tune_inertia
from ..validation import (
    MAX_CONTROL_PERIOD,
    MAX_PARAMETER,
    MAX_SECONDS,
    MIN_PARAMETER,
    MIN_STEP,
    choice,
    flag,
    number,
    seconds,
    whole,
)
from ..worlds import DEFAULT_WORLD, substeps_for, world_names
from ..yamlio import brief


@dataclass(frozen=True)
class Timing:
    """``control_period``: seconds per env step; ``planner_dt``: RK4 step (divides it);
    ``max_cycles``: env steps before truncation."""

    control_period: float = 0.05
    planner_dt: float = 0.05
    max_cycles: int = 300


@dataclass(frozen=True)
class Randomise:
    """Ranges ``(low, high)`` per coordinate; a range with ``low == high`` is fixed.

    ``collision_free``: keep only episodes whose expert path (in the virtual world) keeps
    different arms' links apart and every link but the grasping one off the object, so that
    in the physics world a failure is the policy's doing, not the draw's."""

    target: tuple[tuple[float, float], ...] = ((0.2, 0.2), (0.25, 0.25), (math.pi / 6, math.pi / 6))
    initial_pose: tuple[tuple[float, float], ...] = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    locked_joint: bool = False
    joint_failure_time: tuple[float, float] | None = None
    collision_free: bool = False


@dataclass(frozen=True)
class Success:
    """Success: position error < ``position_tolerance`` (m) and orientation error <
    ``orientation_tolerance`` (rad), both held for ``hold_time`` seconds.

    Failure: the closed chain opens by more than ``max_constraint_error`` (m): an arm was
    pushed beyond what its subsystem can hold (out of reach, through a singularity); a
    joint turns faster than ``max_joint_speed`` (rad/s), the arms' speed limit (in absolute
    mode nothing else damps the virtual joints); in the physics world a grasp breaks.

    ``arrival_window``: ``(t_lo, t_hi)`` seconds of episode time, or ``None``.  When given, a
    hold counts as success only if it *begins* (the first step inside both tolerances of an
    unbroken run) within ``[t_lo, t_hi]``: arriving early or late is not success (the episode
    runs on to truncation unless a later hold begins inside the window).  For tasks whose
    scenario has an ``arrival_time`` (design doc §11), e.g. ``CarryOnTime``."""

    position_tolerance: float = 0.01
    orientation_tolerance: float = 0.03
    hold_time: float = 0.5
    max_constraint_error: float = 0.02
    max_joint_speed: float = 10.0
    arrival_window: tuple[float, float] | None = None


@dataclass(frozen=True)
class Reward:
    """Weights of the shared reward (see :mod:`vd_env.env.core` for the formula).

    ``failure_refund``: the fraction of the episode's progress reward taken back when it
    fails.  0 in version 0; 1 from version 1 on, so that a failed episode (a torn grasp, an
    opened chain) returns ``-failure_penalty`` minus effort however far it got: with 0, tearing
    a grasp on the way kept most of the progress (CarryPhysics: +23 to +31 per failed episode
    of a policy that pushes hard, against 0 for standing still), a local optimum PPO from
    scratch fell into.
    """

    progress: float = 10.0
    success_bonus: float = 10.0
    effort: float = 0.01
    failure_penalty: float = 10.0
    failure_refund: float = 0.0
    position_scale: float = 0.1
    orientation_scale: float = 0.5


@dataclass(frozen=True)
class ActionScale:
    """Torque per unit action: ``residual_scale`` in residual mode, ``absolute_scale`` in
    absolute mode (virtual torque units, N m)."""

    residual_scale: float = 10.0
    absolute_scale: float = 50.0


@dataclass(frozen=True)
class ObstacleSpec:
    """A static square post of side ``size`` (m) placed on the straight path: at a fraction
    drawn from ``along`` of the way from the start to the target, shifted sideways by
    ``offset`` (m, random side) so that the carried box's edge hits it (physics world; the
    planner sees it only where the scenario has ``avoidance``, design doc §13).

    ``passable``: only posts that no loop of two arms must pass to reach the planned target
    posture (the post's winding numbers about every pair's loop agree at the start and at the
    end of the expert's plan, design doc eq. 13.13); the drawer tries up to
    :data:`~vd_env.tasks.episodes.POST_TRIES` placements per planned path.  Without it most posts
    can only be passed through (``CarryObstacle`` v0/v1: 98 of the table's 100 episodes)."""

    size: float = 0.06
    offset: float = 0.1
    along: tuple[float, float] = (0.35, 0.65)
    passable: bool = False


@dataclass(frozen=True)
class DisturbanceSpec:
    """Random pushes on the object (physics world only): they start at ``rate`` per second
    (Poisson), last ``duration`` s, with a force of random direction and a magnitude drawn
    from ``force`` (N) and a moment drawn from ``torque`` (N m, random sign)."""

    force: tuple[float, float] = (2.0, 8.0)
    torque: tuple[float, float] = (0.0, 0.3)
    rate: float = 0.5
    duration: float = 0.3


@dataclass(frozen=True)
class PhysicsSpec:
    """What a task gives a world with bodies (:attr:`vd_env.worlds.World.has_bodies`): the
    world's parameters (``params``, checked and used by the world: for pymunk the fields of
    :class:`~vd_env.worlds.pymunk.PhysicsParams`), per-arm ``grasp_types`` overrides, an
    obstacle, disturbances."""

    params: tuple[tuple[str, Any], ...] = ()
    grasp_types: tuple[str | None, ...] | None = None
    obstacle: ObstacleSpec | None = None
    disturbance: DisturbanceSpec | None = None


@dataclass(frozen=True)
class HandoverSpec:
    """Arms that leave and join (design doc §12).  ``join``: ``(arm index, approach_at)``: the
    free arm starts its approach at ``approach_at`` s and joins the coupling when it arrives;
    ``leave``: ``(arm index, at)``: the coupled arm releases its grasp at ``at`` s, or, if the
    joining arm has not joined by then, at the step it joins (the object is never held by fewer
    arms than at the start).  Success needs the schedule done (joined and left)."""

    join: tuple[int, float] | None = None
    leave: tuple[int, float] | None = None


@dataclass(frozen=True)
class TaskSpec:
    """A benchmark task (see the module docstring for the YAML form)."""

    name: str
    description: str
    scenario: Scenario
    timing: Timing = field(default_factory=Timing)
    randomise: Randomise = field(default_factory=Randomise)
    success: Success = field(default_factory=Success)
    reward: Reward = field(default_factory=Reward)
    action: ActionScale = field(default_factory=ActionScale)
    law: str = "paper"
    world: str = DEFAULT_WORLD
    physics: PhysicsSpec = field(default_factory=PhysicsSpec)
    handover: HandoverSpec | None = None

    def with_overrides(self, **overrides: Any) -> TaskSpec:
        """A copy with flat overrides, e.g. ``max_cycles=100, residual_scale=5.0``.

        Every field of :class:`Timing`, :class:`Success`, :class:`Reward`,
        :class:`ActionScale`, ``law``, ``inertia`` (the planner's ``M_c``: three positive
        numbers, or ``"auto"`` for :func:`~vd_env.scenario.tuning.tune_inertia`), ``avoidance``,
        ``obstacle_passable`` (:attr:`ObstacleSpec.passable`), ``arrival_feedforward``
        (:attr:`~vd_env.scenario.Scenario.arrival_feedforward`), ``collision_free``
        (:attr:`Randomise.collision_free`) and ``scenario`` (a scenario
        file's name in ``configs/`` or a path, or a :class:`~vd_env.scenario.Scenario`; applied
        first) may be overridden by name.
        """
        groups: dict[str, Any] = {"timing": self.timing, "success": self.success, "reward": self.reward,
                                  "action": self.action}
        changes: dict[str, dict[str, Any]] = {g: {} for g in groups}
        top: dict[str, Any] = {}
        for key, value in overrides.items():
            owner = next((g for g, obj in groups.items() if key in {f.name for f in dataclasses.fields(obj)}), None)
            if owner is None and key in TOP_OVERRIDES:
                top[key] = value
            elif owner is None:
                # Python's own wording: wrappers that probe optional keywords (TorchRL's GymEnv
                # tries frameskip=) recognise it and retry without
                raise TypeError(f"unexpected keyword argument {key!r}: not a task override; "
                                f"allowed: {', '.join(sorted(override_names()))}")
            else:
                changes[owner][key] = value
        new = {g: dataclasses.replace(obj, **changes[g]) if changes[g] else obj for g, obj in groups.items()}
        if "scenario" in top:
            top["scenario"] = _scenario_override(top["scenario"], self.name)
        if "inertia" in top:
            top["scenario"] = _with_inertia(top.get("scenario", self.scenario), top.pop("inertia"),
                                            top.get("law", self.law), self.name)
        if "avoidance" in top:  # issue 21: true, false/null or a mapping of Avoidance fields (design doc §13)
            from ..scenario.load import _Ctx, avoidance_from_raw  # noqa: PLC0415 (kept local: one override)
            top["scenario"] = dataclasses.replace(top.get("scenario", self.scenario), avoidance=avoidance_from_raw(
                _Ctx(f"{self.name} overrides"), top.pop("avoidance")))
        if "arrival_feedforward" in top:  # where the arrival's feed-forward acts (design doc §11)
            where = choice(top.pop("arrival_feedforward"), f"{self.name} overrides: arrival_feedforward",
                           ARRIVAL_FEEDFORWARD, error=ConfigError)
            top["scenario"] = dataclasses.replace(top.get("scenario", self.scenario), arrival_feedforward=where)
        if "collision_free" in top:  # draws whose expert path keeps the arms apart (Randomise.collision_free)
            free = flag(top.pop("collision_free"), f"{self.name} overrides: collision_free", error=ConfigError)
            top["randomise"] = dataclasses.replace(self.randomise, collision_free=free)
        if "obstacle_passable" in top:  # only posts the arms can go around (ObstacleSpec.passable)
            passable = flag(top.pop("obstacle_passable"), f"{self.name} overrides: obstacle_passable",
                            error=ConfigError)
            if self.physics.obstacle is None and passable:
                raise ConfigError(f"{self.name} overrides: obstacle_passable: the task has no physics.obstacle")
            if self.physics.obstacle is not None:  # false on a task without a post: nothing to change
                top["physics"] = dataclasses.replace(
                    self.physics, obstacle=dataclasses.replace(self.physics.obstacle, passable=passable))
        spec = dataclasses.replace(self, **new, **top)
        validate_task(spec, f"{self.name} overrides")
        return spec


#: Overrides that are not a field of a :class:`TaskSpec` section (:meth:`TaskSpec.with_overrides`).
TOP_OVERRIDES = ("law", "inertia", "avoidance", "obstacle_passable", "scenario", "collision_free",
                 "arrival_feedforward")


def _scenario_override(value: Any, source: str) -> Scenario:
    """The ``scenario`` override: a :class:`Scenario`, or a scenario file's name or path."""
    if isinstance(value, Scenario):
        return value
    if not isinstance(value, (str, Path)):
        raise ConfigError(f"{source} overrides: scenario: must be a scenario file's name or path, or a Scenario; "
                          f"got a {type(value).__name__}")
    from ..resources import config_path  # noqa: PLC0415 (kept local: one override)
    from ..scenario import load_scenario  # noqa: PLC0415

    try:
        path = config_path(value)
    except FileNotFoundError as exc:
        raise ConfigError(f"{source} overrides: scenario: {exc}") from None
    return load_scenario(path)


def _with_inertia(scenario: Scenario, inertia: Any, law: str, source: str) -> Scenario:
    """The scenario with the planner's ``M_c`` replaced (``"auto"``: tuned for ``law``)."""
    if isinstance(inertia, str) and inertia == "auto":
        try:
            return tune_inertia(scenario, law if law in LAWS else "paper")
        except ValueError as exc:
            raise ConfigError(f"{source} overrides: inertia: auto: {exc}") from None
    field = f"{source} overrides: inertia"
    if isinstance(inertia, (str, bytes)) or not isinstance(inertia, (list, tuple, np.ndarray)) or len(inertia) != 3:
        raise ConfigError(f"{field}: must be 'auto' or three positive numbers, got {brief(inertia)}")
    mx, my, mphi = (number(v, f"{field}[{k}]", minimum=MIN_PARAMETER, maximum=MAX_PARAMETER, error=ConfigError)
                    for k, v in enumerate(inertia))
    return dataclasses.replace(scenario, inertia=(mx, my, mphi), inertia_auto=False)


def override_names() -> set[str]:
    """Every name :meth:`TaskSpec.with_overrides` accepts."""
    names = set(TOP_OVERRIDES)
    for cls in (Timing, Success, Reward, ActionScale):
        names |= {f.name for f in dataclasses.fields(cls)}
    return names


#: Largest magnitude of any numeric task field; the action and reward scales and weights
#: are bounded to :data:`SCALE_RANGE` so that every observation and reward stays finite in
#: float32 (``absolute_scale=1e-37`` divides the planner torque into inf; ``residual_scale=1e40``
#: is inf after one step).
MAX_FIELD = 1e9
SCALE_RANGE = (1e-6, 1e6)
def validate_task(spec: TaskSpec, source: str) -> None:
    """Refuse a spec that cannot run, with a :class:`ConfigError` naming ``source`` and the field."""
    # every numeric field: a real, finite number of ordinary size (strings, bools, NaN, inf and
    # 400-digit whole numbers are refused here, by name, not deep inside a step)
    for group in ("timing", "success", "reward", "action"):
        obj = getattr(spec, group)
        for f in dataclasses.fields(obj):
            if f.name == "arrival_window":  # a pair or None, checked below
                continue
            number(getattr(obj, f.name), f"{source}: {group}.{f.name}", minimum=-MAX_FIELD, maximum=MAX_FIELD,
                   error=ConfigError)
    t = spec.timing
    planner_dt = seconds(t.planner_dt, f"{source}: timing.planner_dt", at_least=MIN_STEP,
                         step_name="the shortest step accepted", error=ConfigError)
    seconds(t.control_period, f"{source}: timing.control_period", at_least=planner_dt, step_name="timing.planner_dt",
            maximum=MAX_CONTROL_PERIOD, error=ConfigError)
    try:  # the very check the worlds make when they are built
        substeps_for(t.control_period, t.planner_dt)
    except ValueError as exc:
        raise ConfigError(f"{source}: timing.{exc}") from None
    # the scenario's times are integrated by the env's planner step, not the scenario's dt
    check_times(spec.scenario, planner_dt, "timing.planner_dt", f"{source}: scenario", error=ConfigError)
    limit = stable_dt(spec.scenario)  # the planner refuses a step beyond RK4's stability limit
    if t.planner_dt > limit:
        raise ConfigError(f"{source}: timing.planner_dt: {t.planner_dt:g} s is beyond RK4's stability limit of "
                          f"{limit:.3g} s for the scenario's gains: the integration goes unstable and every episode "
                          f"fails within a few steps; set planner_dt <= {limit:.3g} (control_period may stay longer: "
                          f"it takes several steps)")
    whole(t.max_cycles, f"{source}: timing.max_cycles", minimum=1, error=ConfigError)
    for name in ("position_tolerance", "orientation_tolerance", "max_constraint_error", "max_joint_speed"):
        if not getattr(spec.success, name) > 0:
            raise ConfigError(f"{source}: success.{name}: must be positive")
    number(spec.success.hold_time, f"{source}: success.hold_time", minimum=0.0, maximum=MAX_SECONDS, error=ConfigError)
    window = spec.success.arrival_window
    if window is not None:
        if isinstance(window, (str, bytes)) or not isinstance(window, (list, tuple)) or len(window) != 2:
            raise ConfigError(f"{source}: success.arrival_window: must be [t_lo, t_hi] seconds, got {brief(window)}")
        lo, hi = (number(v, f"{source}: success.arrival_window[{k}]", minimum=0.0, maximum=MAX_SECONDS,
                         error=ConfigError) for k, v in enumerate(window))
        if not lo <= hi:
            raise ConfigError(f"{source}: success.arrival_window: must be [t_lo, t_hi] seconds with t_lo <= t_hi, "
                              f"got {brief(window)}")
    lo, hi = SCALE_RANGE
    for name in ("residual_scale", "absolute_scale"):
        v = getattr(spec.action, name)
        if not lo <= v <= hi:
            raise ConfigError(f"{source}: action.{name}: must be between {lo:g} and {hi:g} N m per unit action, "
                              f"got {v:g}")
    if not 0.0 <= spec.reward.failure_refund <= 1.0:
        raise ConfigError(f"{source}: reward.failure_refund: must be between 0 and 1, "
                          f"got {spec.reward.failure_refund!r}")
    for name in ("progress", "success_bonus", "effort", "failure_penalty"):
        v = getattr(spec.reward, name)
        if v < 0:
            raise ConfigError(f"{source}: reward.{name}: must be >= 0 (it is a weight; the sign is in the formula)")
        if v > hi:
            raise ConfigError(f"{source}: reward.{name}: must be at most {hi:g}, got {v:g}")
    for name in ("position_scale", "orientation_scale"):
        v = getattr(spec.reward, name)
        if not lo <= v <= hi:
            raise ConfigError(f"{source}: reward.{name}: must be between {lo:g} and {hi:g}, got {v:g}")
    if not isinstance(spec.world, str) or spec.world not in world_names():
        raise ConfigError(f"{source}: world: must be one of {', '.join(world_names())}, got {brief(spec.world)}")
    if not isinstance(spec.law, str) or spec.law not in LAWS:
        raise ConfigError(f"{source}: law: must be one of {', '.join(LAWS)}, got {brief(spec.law)}")
