"""Benchmark tasks: a scenario plus per-episode randomisation, success rule, reward and timing.

A task is a YAML file in ``configs/tasks/`` (see :data:`TASK_NAMES`)::

    name: Carry
    description: the paper's three-arm rigid grasp, random target
    scenario: ../paper_fig5.yaml        # relative to this file
    timing:    {control_period: 0.05, planner_dt: 0.05, max_cycles: 300}
    randomise:
      target:        {x: [0.05, 0.3], y: [0.05, 0.35], phi: [-0.3, 0.7]}   # absolute ranges
      initial_pose:  {x: [-0.05, 0.05], y: [-0.05, 0.05], phi: [-0.15, 0.15]}
      locked_joint: false                 # true: one random joint of a random arm locked
      joint_failure: null                 # {time: [t_min, t_max]}: a joint locks mid-episode
      collision_free: false               # true: the expert's path must not make arms collide
    success:   {position_tolerance: 0.01, orientation_tolerance: 0.03, hold_time: 0.5,
                max_constraint_error: 0.02, max_joint_speed: 10.0}
    reward:    {progress: 10.0, success_bonus: 10.0, effort: 0.01, failure_penalty: 10.0,
                position_scale: 0.1, orientation_scale: 0.5}
    action:    {residual_scale: 10.0, absolute_scale: 50.0}

:func:`sample_episode` draws one episode from a :class:`numpy.random.Generator` and checks by
inverse kinematics that it is feasible: every arm reaches its grasp at the initial pose and
(with any locked joint held) at the target.  Infeasible draws are redrawn.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .config import ConfigError, load_scenario
from .ik import ik_batch
from .kinematics import grasp_to_world
from .paths import CONFIG_DIR
from .scenario import Scenario, wrap_angle
from .worlds.virtual import substeps_for

TASK_DIR = CONFIG_DIR / "tasks"
#: The registered tasks, in the order the README lists them.
TASK_NAMES: tuple[str, ...] = (
    "Carry",
    "CarryLockedJoint",
    "CarryPointContact",
    "CarrySlide",
    "CarryJointFailure",
    "CarryTwoArm",
    "CarryFourArm",
    "CarryPhysics",
    "CarryHeavy",
    "CarryFriction",
    "CarryObstacle",
    "CarryDisturbance",
)
#: The tasks whose default world is pymunk contact physics.
PHYSICS_TASKS: tuple[str, ...] = ("CarryPhysics", "CarryHeavy", "CarryFriction", "CarryObstacle", "CarryDisturbance")
#: IK residual (m, rad) below which a pose counts as reached.
REACH_TOLERANCE = 1e-6
#: Draws tried per episode before giving up (each draw is cheap, compiled IK).
MAX_DRAWS = 200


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
    mode nothing else damps the virtual joints); in the physics world a grasp breaks."""

    position_tolerance: float = 0.01
    orientation_tolerance: float = 0.03
    hold_time: float = 0.5
    max_constraint_error: float = 0.02
    max_joint_speed: float = 10.0


@dataclass(frozen=True)
class Reward:
    """Weights of the shared reward (see :mod:`vd_env.env.core` for the formula)."""

    progress: float = 10.0
    success_bonus: float = 10.0
    effort: float = 0.01
    failure_penalty: float = 10.0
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
    ``offset`` (m, random side) so that the carried box's edge hits it (physics world only;
    the planner knows nothing of it)."""

    size: float = 0.06
    offset: float = 0.1
    along: tuple[float, float] = (0.35, 0.65)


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
    """The physics world's settings of a task: :class:`~vd_env.physics.params.PhysicsParams`
    fields (``params``), per-arm ``grasp_types`` overrides, an obstacle, disturbances."""

    params: tuple[tuple[str, Any], ...] = ()
    grasp_types: tuple[str | None, ...] | None = None
    obstacle: ObstacleSpec | None = None
    disturbance: DisturbanceSpec | None = None

    def physics_params(self):
        from .physics.params import PhysicsParams

        return PhysicsParams(**dict(self.params))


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
    world: str = "virtual"
    physics: PhysicsSpec = field(default_factory=PhysicsSpec)

    def with_overrides(self, **overrides: Any) -> "TaskSpec":
        """A copy with flat overrides, e.g. ``max_cycles=100, residual_scale=5.0``.

        Every field of :class:`Timing`, :class:`Success`, :class:`Reward`,
        :class:`ActionScale` and ``law`` may be overridden by name.
        """
        groups = {"timing": self.timing, "success": self.success, "reward": self.reward, "action": self.action}
        changes: dict[str, dict[str, Any]] = {g: {} for g in groups}
        top: dict[str, Any] = {}
        for key, value in overrides.items():
            owner = next((g for g, obj in groups.items() if key in {f.name for f in dataclasses.fields(obj)}), None)
            if owner is None and key == "law":
                top[key] = value
            elif owner is None:
                raise TypeError(f"unknown task override {key!r}; allowed: {', '.join(sorted(override_names()))}")
            else:
                changes[owner][key] = value
        new = {g: dataclasses.replace(obj, **changes[g]) if changes[g] else obj for g, obj in groups.items()}
        spec = dataclasses.replace(self, **new, **top)
        _validate(spec, f"{self.name} overrides")
        return spec


def override_names() -> set[str]:
    """Every name :meth:`TaskSpec.with_overrides` accepts."""
    names = {"law"}
    for cls in (Timing, Success, Reward, ActionScale):
        names |= {f.name for f in dataclasses.fields(cls)}
    return names


# ----------------------------------------------------------------------------- loading
_KEYS = {"name", "description", "scenario", "timing", "randomise", "success", "reward", "action", "law", "world", "physics"}


def _pair(source: str, field_name: str, raw: Any, default: tuple[float, float]) -> tuple[float, float]:
    if raw is None:
        return default
    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        raw = [raw, raw]
    if not isinstance(raw, (list, tuple)) or len(raw) != 2:
        raise ConfigError(f"{source}: {field_name}: must be [low, high], got {raw!r}")
    try:
        lo, hi = float(raw[0]), float(raw[1])
    except (TypeError, ValueError):
        raise ConfigError(f"{source}: {field_name}: must be numbers, got {raw!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo > hi or lo < 0:
        raise ConfigError(f"{source}: {field_name}: need finite 0 <= low <= high, got {raw!r}")
    return lo, hi


def _physics(source: str, raw: Any, scenario: Scenario) -> PhysicsSpec:
    if raw is None:
        return PhysicsSpec()
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: physics: must be a mapping")
    allowed = {"params", "grasp_types", "obstacle", "disturbance"}
    unknown = sorted(set(raw) - allowed)
    if unknown:
        raise ConfigError(f"{source}: physics.{unknown[0]}: unknown key; allowed: {', '.join(sorted(allowed))}")
    params = raw.get("params") or {}
    if not isinstance(params, dict):
        raise ConfigError(f"{source}: physics.params: must be a mapping of PhysicsParams fields")
    try:  # validate now, with PhysicsParams' own messages, when pymunk's module imports
        from .physics.params import PhysicsParams

        PhysicsParams(**params)
    except ImportError:  # pragma: no cover - checked when the physics world is built
        pass
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: physics.params: {exc}") from None
    kinds = raw.get("grasp_types")
    if kinds is not None:
        if not isinstance(kinds, list) or len(kinds) != scenario.n_arms:
            raise ConfigError(f"{source}: physics.grasp_types: must list one grasp type per arm ({scenario.n_arms})")
        kinds = tuple(kinds)
    obstacle = None
    if raw.get("obstacle") is not None:
        o = raw["obstacle"]
        if not isinstance(o, dict) or set(o) - {"size", "offset", "along"}:
            raise ConfigError(f"{source}: physics.obstacle: must map size, offset, along")
        obstacle = ObstacleSpec(
            size=float(o.get("size", ObstacleSpec.size)),
            offset=float(o.get("offset", ObstacleSpec.offset)),
            along=_pair(source, "physics.obstacle.along", o.get("along"), ObstacleSpec.along),
        )
        if not obstacle.size > 0:
            raise ConfigError(f"{source}: physics.obstacle.size: must be positive")
    disturbance = None
    if raw.get("disturbance") is not None:
        d = raw["disturbance"]
        if not isinstance(d, dict) or set(d) - {"force", "torque", "rate", "duration"}:
            raise ConfigError(f"{source}: physics.disturbance: must map force, torque, rate, duration")
        disturbance = DisturbanceSpec(
            force=_pair(source, "physics.disturbance.force", d.get("force"), DisturbanceSpec.force),
            torque=_pair(source, "physics.disturbance.torque", d.get("torque"), DisturbanceSpec.torque),
            rate=float(d.get("rate", DisturbanceSpec.rate)),
            duration=float(d.get("duration", DisturbanceSpec.duration)),
        )
        if not (disturbance.rate >= 0 and disturbance.duration > 0):
            raise ConfigError(f"{source}: physics.disturbance: need rate >= 0 and duration > 0")
    return PhysicsSpec(params=tuple(sorted(params.items())), grasp_types=kinds, obstacle=obstacle, disturbance=disturbance)


def _section(source: str, raw: dict, key: str, cls) -> Any:
    value = raw.get(key) or {}
    if not isinstance(value, dict):
        raise ConfigError(f"{source}: {key}: must be a mapping")
    allowed = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(value) - allowed)
    if unknown:
        raise ConfigError(f"{source}: {key}.{unknown[0]}: unknown key; allowed: {', '.join(sorted(allowed))}")
    out = {}
    for name, v in value.items():
        want = {f.name: f.type for f in dataclasses.fields(cls)}[name]
        try:
            out[name] = int(v) if "int" in str(want) else float(v)
        except (TypeError, ValueError):
            raise ConfigError(f"{source}: {key}.{name}: must be a number, got {v!r}") from None
    return cls(**out)


def _ranges(source: str, field_name: str, raw: Any, default) -> tuple[tuple[float, float], ...]:
    if raw is None:
        return default
    if not isinstance(raw, dict) or set(raw) - {"x", "y", "phi"}:
        raise ConfigError(f"{source}: {field_name}: must map x, y, phi to [low, high] ranges")
    out = []
    for i, axis in enumerate(("x", "y", "phi")):
        r = raw.get(axis, [default[i][0], default[i][1]])
        if isinstance(r, (int, float)):
            r = [r, r]
        if not isinstance(r, (list, tuple)) or len(r) != 2:
            raise ConfigError(f"{source}: {field_name}.{axis}: must be [low, high], got {r!r}")
        lo, hi = float(r[0]), float(r[1])
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
            raise ConfigError(f"{source}: {field_name}.{axis}: need finite low <= high, got {r!r}")
        out.append((lo, hi))
    return tuple(out)


def _validate(spec: TaskSpec, source: str) -> None:
    # every numeric field: a real, finite number (strings, bools, NaN and inf are refused here,
    # not deep inside a step)
    for group in ("timing", "success", "reward", "action"):
        obj = getattr(spec, group)
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v):
                raise ConfigError(f"{source}: {group}.{f.name}: must be a finite number, got {v!r}")
    t = spec.timing
    for name in ("control_period", "planner_dt"):
        if not (getattr(t, name) > 0 and math.isfinite(getattr(t, name))):
            raise ConfigError(f"{source}: timing.{name}: must be a positive number of seconds")
    try:  # the very check the worlds make when they are built
        substeps_for(t.control_period, t.planner_dt)
    except ValueError as exc:
        raise ConfigError(f"{source}: timing.{exc}") from None
    mc = t.max_cycles
    if (isinstance(mc, bool) or not isinstance(mc, (int, float, np.integer, np.floating)) or not math.isfinite(mc)
            or mc != int(mc) or mc < 1):
        raise ConfigError(f"{source}: timing.max_cycles: must be a whole number of steps, at least 1, got {mc!r}")
    for name in ("position_tolerance", "orientation_tolerance", "max_constraint_error", "max_joint_speed"):
        if not getattr(spec.success, name) > 0:
            raise ConfigError(f"{source}: success.{name}: must be positive")
    if not (spec.success.hold_time >= 0 and math.isfinite(spec.success.hold_time)):
        raise ConfigError(f"{source}: success.hold_time: must be a finite number >= 0")
    for name in ("residual_scale", "absolute_scale"):
        if not getattr(spec.action, name) > 0:
            raise ConfigError(f"{source}: action.{name}: must be positive")
    for name in ("progress", "success_bonus", "effort", "failure_penalty"):
        if getattr(spec.reward, name) < 0:
            raise ConfigError(f"{source}: reward.{name}: must be >= 0 (it is a weight; the sign is in the formula)")
    for name in ("position_scale", "orientation_scale"):
        if not getattr(spec.reward, name) > 0:
            raise ConfigError(f"{source}: reward.{name}: must be positive")
    if spec.world not in ("virtual", "pymunk"):
        raise ConfigError(f"{source}: world: must be 'virtual' or 'pymunk', got {spec.world!r}")
    if spec.law not in ("paper", "contact-spring"):
        raise ConfigError(f"{source}: law: must be 'paper' or 'contact-spring', got {spec.law!r}")


def load_task(name_or_path: str | Path) -> TaskSpec:
    """Load a task by name (``"Carry"``) or from a YAML path."""
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        if str(name_or_path) not in TASK_NAMES:
            raise ValueError(f"unknown task {name_or_path!r}; known tasks: {', '.join(TASK_NAMES)}")
        path = TASK_DIR / f"{name_or_path}.yaml"
    source = str(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f"{source}: cannot read the file ({exc.strerror})") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: top level: must be a mapping")
    unknown = sorted(set(raw) - _KEYS)
    if unknown:
        raise ConfigError(f"{source}: {unknown[0]}: unknown key; allowed: {', '.join(sorted(_KEYS))}")
    if "scenario" not in raw:
        raise ConfigError(f"{source}: scenario: required (path of a scenario YAML, relative to the task file)")
    scenario = load_scenario(path.parent / raw["scenario"])
    rnd = raw.get("randomise") or {}
    allowed = {"target", "initial_pose", "locked_joint", "joint_failure", "collision_free"}
    if set(rnd) - allowed:
        raise ConfigError(f"{source}: randomise.{sorted(set(rnd) - allowed)[0]}: unknown key; allowed: {', '.join(sorted(allowed))}")
    fixed_target = tuple((float(v), float(v)) for v in scenario.target)
    fixed_pose = tuple((float(v), float(v)) for v in scenario.task_pose)
    failure = rnd.get("joint_failure")
    failure_time = None
    if failure is not None:
        if not isinstance(failure, dict) or "time" not in failure or len(failure["time"]) != 2:
            raise ConfigError(f"{source}: randomise.joint_failure: must be {{time: [t_min, t_max]}}")
        failure_time = (float(failure["time"][0]), float(failure["time"][1]))
        if not 0 <= failure_time[0] <= failure_time[1]:
            raise ConfigError(f"{source}: randomise.joint_failure.time: need 0 <= t_min <= t_max")
    spec = TaskSpec(
        name=str(raw.get("name", path.stem)),
        description=str(raw.get("description", "")),
        scenario=scenario,
        timing=_section(source, raw, "timing", Timing),
        randomise=Randomise(
            target=_ranges(source, "randomise.target", rnd.get("target"), fixed_target),
            initial_pose=_ranges(source, "randomise.initial_pose", rnd.get("initial_pose"), fixed_pose),
            locked_joint=bool(rnd.get("locked_joint", False)),
            collision_free=bool(rnd.get("collision_free", False)),
            joint_failure_time=failure_time,
        ),
        success=_section(source, raw, "success", Success),
        reward=_section(source, raw, "reward", Reward),
        action=_section(source, raw, "action", ActionScale),
        law=str(raw.get("law", "paper")),
        world=str(raw.get("world", "virtual")),
        physics=_physics(source, raw.get("physics"), scenario),
    )
    _validate(spec, source)
    return spec


# ----------------------------------------------------------------------------- episodes
@dataclass
class Episode:
    """One drawn episode: where everything starts, the target, and any joint failure.

    Attributes:
        task_pose: initial task-point pose (3,).
        target: target pose (3,).
        q: initial joints (n, M), zero-padded.
        active: free-joint mask (n, M); a locked joint (``locked_joint`` tasks) is 0.
        failure_step: env step at which ``failure_joint`` locks (-1: never).
        failure_joint: (arm, joint) that fails, or (-1, -1).
        draws: how many draws it took to find a feasible episode.
        obstacles: static polygons (world frame) of the physics world, drawn from the task's
            ``physics.obstacle``.
    """

    task_pose: np.ndarray
    target: np.ndarray
    q: np.ndarray
    active: np.ndarray
    failure_step: int = -1
    failure_joint: tuple[int, int] = (-1, -1)
    draws: int = 1
    obstacles: list = field(default_factory=list)


def _uniform(rng: np.random.Generator, ranges) -> np.ndarray:
    lo = np.array([r[0] for r in ranges])
    hi = np.array([r[1] for r in ranges])
    return lo + (hi - lo) * rng.random(3)


def _end_pose_in_task(arm) -> tuple:
    """An arm's end pose in the task frame at the start and at rest after its motion."""
    if arm.relative_motion is not None:
        return arm.relative_motion.start, arm.relative_motion.end
    return arm.grasp, arm.grasp


def base_active(scenario: Scenario) -> np.ndarray:
    """The scenario's free-joint mask (n, M): its ``fixed_joints`` locked, padding 0."""
    n, M = scenario.n_arms, scenario.max_joints
    active = np.zeros((n, M))
    for i, arm in enumerate(scenario.arms):
        active[i, : arm.n_joints] = 1.0
        active[i, list(arm.fixed_joints)] = 0.0
    return active


def _reachable(spec: TaskSpec, q: np.ndarray, active: np.ndarray, target: np.ndarray) -> bool:
    """Every arm reaches its final end pose at ``target`` from ``q`` with locked joints held."""
    for i, arm in enumerate(spec.scenario.arms):
        m = arm.n_joints
        _, final = _end_pose_in_task(arm)
        want = grasp_to_world(final, target)
        _, res = ik_batch(arm, want, q[i, :m], free=active[i, :m])
        if res[0] > REACH_TOLERANCE:
            return False
    return True


def sample_episode(spec: TaskSpec, rng: np.random.Generator) -> Episode:
    """Draw a feasible episode of ``spec`` from ``rng`` (the only randomness used).

    Raises :class:`RuntimeError` if no feasible draw is found in :data:`MAX_DRAWS` tries
    (the task's ranges are then wrong).
    """
    sc = spec.scenario
    n, M = sc.n_arms, sc.max_joints
    rnd = spec.randomise
    q_nominal = np.zeros((n, M))
    for i, arm in enumerate(sc.arms):
        q_nominal[i, : arm.n_joints] = arm.q0
    for draw in range(1, MAX_DRAWS + 1):
        pose = _uniform(rng, rnd.initial_pose)
        target = _uniform(rng, rnd.target)
        active = base_active(sc)
        failure_step, failure_joint = -1, (-1, -1)
        if rnd.locked_joint or rnd.joint_failure_time is not None:
            arm_idx = int(rng.integers(n))
            free = np.flatnonzero(active[arm_idx])
            joint = int(free[rng.integers(len(free))])
            failure_joint = (arm_idx, joint)
        if rnd.joint_failure_time is not None:
            t = rnd.joint_failure_time[0] + (rnd.joint_failure_time[1] - rnd.joint_failure_time[0]) * rng.random()
            failure_step = int(round(t / spec.timing.control_period))
        # initial posture: each arm's joints nearest its nominal posture, reaching the grasp
        q = np.zeros((n, M))
        ok = True
        for i, arm in enumerate(sc.arms):
            m = arm.n_joints
            start, _ = _end_pose_in_task(arm)
            qi, res = ik_batch(arm, grasp_to_world(start, pose), q_nominal[i, :m], free=active[i, :m])
            if res[0] > REACH_TOLERANCE:
                ok = False
                break
            q[i, :m] = qi[0]
        if not ok:
            continue
        if rnd.locked_joint:
            active[failure_joint] = 0.0
        if not _reachable(spec, q, active, target):
            continue
        obstacles = []
        if spec.physics.obstacle is not None:
            poly = _place_obstacle(spec, rng, pose, target, q)
            if poly is None:
                continue
            obstacles.append(poly)
        return Episode(pose, target, q, active, failure_step, failure_joint, draw, obstacles)
    raise RuntimeError(f"task {spec.name}: no feasible episode in {MAX_DRAWS} draws; widen or fix its ranges")


def _place_obstacle(spec: TaskSpec, rng: np.random.Generator, pose, target, q) -> np.ndarray | None:
    """A square post beside the straight path from ``pose`` to ``target``, clear of the box at
    both ends and of every arm's initial posture; None if this draw cannot place one."""
    from .kinematics import joint_positions

    ob = spec.physics.obstacle
    start, goal = np.asarray(pose[:2]), np.asarray(target[:2])
    path = goal - start
    length = float(np.hypot(*path))
    if length < 1e-6:
        return None
    u = ob.along[0] + (ob.along[1] - ob.along[0]) * rng.random()
    side = 1.0 if rng.random() < 0.5 else -1.0
    normal = np.array([-path[1], path[0]]) / length
    centre = start + u * path + side * ob.offset * normal
    half = 0.5 * ob.size
    box_radius = 0.5 * math.hypot(*spec.scenario.object_size)
    for end in (start, goal):  # the box must be free of the post at the start and at the target
        if np.hypot(*(centre - end)) < box_radius + half * math.sqrt(2):
            return None
    for i, arm in enumerate(spec.scenario.arms):
        pts = joint_positions(arm.base, np.asarray(arm.links), q[i, : arm.n_joints])
        for a, b in zip(pts[:-1], pts[1:]):
            ab = b - a
            t = np.clip(np.dot(centre - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0)
            if np.hypot(*(a + t * ab - centre)) < half * math.sqrt(2) + 0.03:
                return None
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    return centre + corners


def failure_feasible(spec: TaskSpec, episode: Episode, q_at_failure: np.ndarray) -> bool:
    """Whether the target stays reachable once ``episode.failure_joint`` is locked at
    ``q_at_failure`` (n, M)."""
    active = episode.active.copy()
    active[episode.failure_joint] = 0.0
    return _reachable(spec, q_at_failure, active, episode.target)


def pose_errors(target: np.ndarray, pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and wrapped orientation (rad) errors, batch first."""
    d = np.asarray(target) - np.asarray(pose)
    return np.hypot(d[..., 0], d[..., 1]), np.abs(wrap_angle(d[..., 2]))
