"""Task YAML files to :class:`~vd_env.tasks.spec.TaskSpec`, and the tasks the package ships.

A task is a YAML file; the shipped ones are ``configs/tasks/*.yaml`` (discovered, not listed
by hand: a new file is a new task, registered as ``vd_env/<Task>-v1`` (and ``-v0``)), and a path to a
user's own file is accepted wherever a task name is::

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
                max_constraint_error: 0.02, max_joint_speed: 10.0,
                arrival_window: null}     # [t_lo, t_hi] s: the hold must begin inside it
    arrival_time: null                    # s: sets the scenario's task_point.arrival_time
    reward:    {progress: 10.0, success_bonus: 10.0, effort: 0.01, failure_penalty: 10.0,
                position_scale: 0.1, orientation_scale: 0.5}
    action:    {residual_scale: 10.0, absolute_scale: 50.0}

``scenario`` is a scenario YAML (relative to the task file, or the name of a shipped one
such as ``paper_fig5``); every section but ``scenario`` is optional.  See the docs page
docs/custom-tasks.md ("Your own tasks") for a worked example.

Files are read by :func:`vd_env.yamlio.read_yaml` (bounded, repeated keys refused).  Numbers
must be numbers (``true`` is not 1), whole numbers where a count is meant (``max_cycles``),
booleans real booleans (``"false"`` is not false).  At load, the target range is checked by
inverse kinematics: at least one of its centre and corners must be reachable by every arm
from a reachable initial pose (the centre or a corner of ``initial_pose``).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..resources import TASK_DIR, config_path
from ..scenario import ConfigError, Scenario, load_scenario
from ..scenario.load import MAX_NAME, _Ctx, _number, avoidance_from_raw
from ..validation import flag, whole
from ..worlds import DEFAULT_WORLD, world_class, world_names
from ..yamlio import MAX_MESSAGE, brief, key_name, read_yaml, shorten
from .spec import (
    ActionScale,
    DisturbanceSpec,
    HandoverSpec,
    ObstacleSpec,
    PhysicsSpec,
    Randomise,
    Reward,
    Success,
    TaskSpec,
    Timing,
    validate_task,
)


def _discover() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(every shipped task, the physics ones): tasks of the default (virtual) world first, then
    those of a world with bodies, alphabetical within each.  Reads only each file's ``world`` key."""
    worlds = {}
    for path in sorted(TASK_DIR.glob("*.yaml")):
        raw = yaml.safe_load(path.read_text()) or {}
        worlds[path.stem] = str(raw.get("world", DEFAULT_WORLD)) if isinstance(raw, dict) else DEFAULT_WORLD
    names = tuple(sorted(worlds, key=lambda t: (worlds[t] != DEFAULT_WORLD, t)))
    return names, tuple(t for t in names if worlds[t] != DEFAULT_WORLD)


#: The shipped tasks (``configs/tasks/*.yaml``).
TASK_NAMES, PHYSICS_TASKS = _discover()

_KEYS = {"name", "description", "scenario", "timing", "randomise", "success", "reward", "action", "law", "world",
         "physics", "arrival_time", "handover", "avoidance"}


def _num(source: str, field_name: str, value: Any) -> float:
    """A finite number (or an expression of pi), or a ConfigError naming the field."""
    return _number(_Ctx(source), field_name, value)


def _whole(source: str, field_name: str, value: Any) -> int:
    """A whole number (``3.0`` is 3; ``1.7`` and ``true`` are refused), or a ConfigError naming the field."""
    return whole(value, f"{source}: {field_name}", error=ConfigError)


def _flag(source: str, field_name: str, value: Any) -> bool:
    """A real boolean (``"false"``, ``"no"`` and ``0`` are refused: YAML ``true``/``false``)."""
    return flag(value, f"{source}: {field_name}", error=ConfigError)


def _pair(source: str, field_name: str, raw: Any, default: tuple[float, float]) -> tuple[float, float]:
    if raw is None:
        return default
    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        raw = [raw, raw]
    if not isinstance(raw, (list, tuple)) or len(raw) != 2:
        raise ConfigError(f"{source}: {field_name}: must be [low, high], got {brief(raw)}")
    lo, hi = _num(source, f"{field_name}[0]", raw[0]), _num(source, f"{field_name}[1]", raw[1])
    if lo > hi or lo < 0:
        raise ConfigError(f"{source}: {field_name}: need 0 <= low <= high, got {brief(raw)}")
    return lo, hi


def _physics(source: str, raw: Any, scenario: Scenario) -> PhysicsSpec:
    if raw is None:
        return PhysicsSpec()
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: physics: must be a mapping, got {brief(raw)}")
    allowed = {"params", "grasp_types", "obstacle", "disturbance"}
    unknown = sorted(set(map(str, raw)) - allowed)
    if unknown:
        raise ConfigError(f"{source}: physics.{key_name(unknown[0])}: unknown key; "
                          f"allowed: {', '.join(sorted(allowed))}")
    params = raw.get("params")
    params = {} if params is None else params
    if not isinstance(params, dict) or not all(isinstance(k, str) for k in params):
        raise ConfigError(f"{source}: physics.params: must be a mapping of the physics world's parameters "
                          f"(pymunk: PhysicsParams fields)")
    kinds = raw.get("grasp_types")
    if kinds is not None:
        if (not isinstance(kinds, list) or len(kinds) != scenario.n_arms
                or not all(k is None or isinstance(k, str) for k in kinds)):
            raise ConfigError(f"{source}: physics.grasp_types: must list one grasp type (or null) per arm "
                              f"({scenario.n_arms}), got {brief(kinds)}")
        kinds = tuple(kinds)
    obstacle = None
    if raw.get("obstacle") is not None:
        o = raw["obstacle"]
        if not isinstance(o, dict) or set(o) - {"size", "offset", "along", "passable"}:
            raise ConfigError(f"{source}: physics.obstacle: must map size, offset, along (and passable)")
        obstacle = ObstacleSpec(
            size=_num(source, "physics.obstacle.size", o.get("size", ObstacleSpec.size)),
            offset=_num(source, "physics.obstacle.offset", o.get("offset", ObstacleSpec.offset)),
            along=_pair(source, "physics.obstacle.along", o.get("along"), ObstacleSpec.along),
            passable=_flag(source, "physics.obstacle.passable", o.get("passable", ObstacleSpec.passable)),
        )
        if not obstacle.size > 0:
            raise ConfigError(f"{source}: physics.obstacle.size: must be positive")
        if obstacle.along[1] > 1:
            raise ConfigError(f"{source}: physics.obstacle.along: fractions of the way from start to target, "
                              f"need 0 <= low <= high <= 1, got {brief(o.get('along'))}")
        reach = 0.5 * math.hypot(*scenario.object_size) + 0.5 * obstacle.size
        if not 0 <= obstacle.offset < reach:
            raise ConfigError(f"{source}: physics.obstacle.offset: must be >= 0 and below {reach:.3g} m "
                              f"(half the box's diagonal plus half the post), else the post is never in the box's "
                              f"way; got {obstacle.offset:g}")
    disturbance = None
    if raw.get("disturbance") is not None:
        d = raw["disturbance"]
        if not isinstance(d, dict) or set(d) - {"force", "torque", "rate", "duration"}:
            raise ConfigError(f"{source}: physics.disturbance: must map force, torque, rate, duration")
        disturbance = DisturbanceSpec(
            force=_pair(source, "physics.disturbance.force", d.get("force"), DisturbanceSpec.force),
            torque=_pair(source, "physics.disturbance.torque", d.get("torque"), DisturbanceSpec.torque),
            rate=_num(source, "physics.disturbance.rate", d.get("rate", DisturbanceSpec.rate)),
            duration=_num(source, "physics.disturbance.duration", d.get("duration", DisturbanceSpec.duration)),
        )
        if not (disturbance.rate >= 0 and disturbance.duration > 0):
            raise ConfigError(f"{source}: physics.disturbance: need rate >= 0 and duration > 0")
    return PhysicsSpec(params=tuple(sorted(params.items())), grasp_types=kinds, obstacle=obstacle,
                       disturbance=disturbance)


def _section(source: str, raw: dict, key: str, cls) -> Any:
    value = raw.get(key)
    value = {} if value is None else value
    if not isinstance(value, dict):
        raise ConfigError(f"{source}: {key}: must be a mapping, got {brief(value)}")
    allowed = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(map(str, value)) - allowed)
    if unknown:
        raise ConfigError(f"{source}: {key}.{key_name(unknown[0])}: unknown key; allowed: {', '.join(sorted(allowed))}")
    out: dict[str, Any] = {}
    for name, v in value.items():
        want = {f.name: f.type for f in dataclasses.fields(cls)}[name]
        if name == "arrival_window":  # [t_lo, t_hi] seconds (Success)
            if v is not None and (not isinstance(v, (list, tuple)) or len(v) != 2):
                raise ConfigError(f"{source}: {key}.{name}: must be [t_lo, t_hi] seconds, got {brief(v)}")
            out[name] = None if v is None else (_num(source, f"{key}.{name}[0]", v[0]),
                                                _num(source, f"{key}.{name}[1]", v[1]))
            continue
        out[name] = _whole(source, f"{key}.{name}", v) if "int" in str(want) else _num(source, f"{key}.{name}", v)
    return cls(**out)


def _ranges(source: str, field_name: str, raw: Any, default) -> tuple[tuple[float, float], ...]:
    if raw is None:
        return default
    if not isinstance(raw, dict) or set(raw) - {"x", "y", "phi"}:
        raise ConfigError(f"{source}: {field_name}: must map x, y, phi to [low, high] ranges, got {brief(raw)}")
    out = []
    for i, axis in enumerate(("x", "y", "phi")):
        r = raw.get(axis, [default[i][0], default[i][1]])
        if isinstance(r, (int, float, str)) and not isinstance(r, bool):
            r = [r, r]
        if not isinstance(r, (list, tuple)) or len(r) != 2:
            raise ConfigError(f"{source}: {field_name}.{axis}: must be [low, high], got {brief(r)}")
        lo = _num(source, f"{field_name}.{axis}[0]", r[0])
        hi = _num(source, f"{field_name}.{axis}[1]", r[1])
        if lo > hi:
            raise ConfigError(f"{source}: {field_name}.{axis}: need low <= high, got {brief(r)}")
        out.append((lo, hi))
    return tuple(out)


def _scenario_path(task_path: Path, value: Any) -> Path:
    """A task's ``scenario``: relative to the task file, else a shipped scenario's name."""
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{task_path}: scenario: must be the path of a scenario YAML (relative to the task file) "
                          f"or a shipped scenario's name, got {brief(value)}")
    near = task_path.parent / value
    if near.exists():
        return near
    try:
        return config_path(str(value))
    except FileNotFoundError:
        return near  # load_scenario reports the missing file by this name


def load_task(name_or_path: str | Path) -> TaskSpec:
    """Load a task by name (``"Carry"``) or from a YAML path."""
    if not isinstance(name_or_path, (str, Path)):
        raise TypeError(f"task: must be a task name ({', '.join(TASK_NAMES)}) or a path to a task YAML, "
                        f"got {type(name_or_path).__name__}")
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        if str(name_or_path) not in TASK_NAMES:
            raise ValueError(f"unknown task {brief(str(name_or_path))}; known tasks: {', '.join(TASK_NAMES)}")
        path = TASK_DIR / f"{name_or_path}.yaml"
    source = str(path)
    raw = read_yaml(path, ConfigError)
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}: top level: must be a mapping, got {brief(raw)}")
    unknown = sorted(set(map(str, raw)) - _KEYS)
    if unknown:
        raise ConfigError(f"{source}: {key_name(unknown[0])}: unknown key; allowed: {', '.join(sorted(_KEYS))}")
    for key in ("name", "description", "law", "world"):
        limit = 2000 if key == "description" else MAX_NAME
        if key in raw and (not isinstance(raw[key], str) or len(raw[key]) > limit):
            raise ConfigError(f"{source}: {key}: must be a string of at most {limit} characters, got {brief(raw[key])}")
    if "scenario" not in raw:
        raise ConfigError(f"{source}: scenario: required (path of a scenario YAML, relative to the task file)")
    scenario_path = _scenario_path(path, raw["scenario"])
    try:
        scenario = load_scenario(scenario_path)
    except ConfigError as exc:  # the scenario's own message, under the task's name
        raise ConfigError(shorten(f"{source}: scenario: {exc}", 2 * MAX_MESSAGE)) from None
    if raw.get("arrival_time") is not None:  # the scenario's task_point.arrival_time, set by the task
        arrival = _num(source, "arrival_time", raw["arrival_time"])
        if not arrival > 0:
            raise ConfigError(f"{source}: arrival_time: must be a positive number of seconds, got {arrival:g}")
        scenario = dataclasses.replace(scenario, arrival_time=arrival)
    if "avoidance" in raw:  # issue 21: the scenario's avoidance (design doc §13), set by the task
        scenario = dataclasses.replace(scenario, avoidance=avoidance_from_raw(_Ctx(source), raw["avoidance"]))
    rnd = raw.get("randomise")
    rnd = {} if rnd is None else rnd
    if not isinstance(rnd, dict):
        raise ConfigError(f"{source}: randomise: must be a mapping (target, initial_pose, ...), got {brief(rnd)}")
    allowed = {"target", "initial_pose", "locked_joint", "joint_failure", "collision_free"}
    if set(map(str, rnd)) - allowed:
        raise ConfigError(f"{source}: randomise.{key_name(sorted(set(map(str, rnd)) - allowed)[0])}: unknown key; "
                          f"allowed: {', '.join(sorted(allowed))}")
    fixed_target = tuple((float(v), float(v)) for v in scenario.target)
    fixed_pose = tuple((float(v), float(v)) for v in scenario.task_pose)
    failure = rnd.get("joint_failure")
    failure_time = None
    if failure is not None:
        if (not isinstance(failure, dict) or set(failure) != {"time"} or not isinstance(failure["time"], (list, tuple))
                or len(failure["time"]) != 2):
            raise ConfigError(f"{source}: randomise.joint_failure: must be {{time: [t_min, t_max]}}, "
                              f"got {brief(failure)}")
        failure_time = (_num(source, "randomise.joint_failure.time[0]", failure["time"][0]),
                        _num(source, "randomise.joint_failure.time[1]", failure["time"][1]))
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
            locked_joint=_flag(source, "randomise.locked_joint", rnd.get("locked_joint", False)),
            collision_free=_flag(source, "randomise.collision_free", rnd.get("collision_free", False)),
            joint_failure_time=failure_time,
        ),
        success=_section(source, raw, "success", Success),
        reward=_section(source, raw, "reward", Reward),
        action=_section(source, raw, "action", ActionScale),
        law=str(raw.get("law", "paper")),
        world=str(raw.get("world", DEFAULT_WORLD)),
        physics=_physics(source, raw.get("physics"), scenario),
        handover=_handover(source, raw.get("handover"), scenario),
    )
    validate_task(spec, source)
    if failure_time is not None:
        length = spec.timing.max_cycles * spec.timing.control_period
        if failure_time[0] >= length:
            raise ConfigError(f"{source}: randomise.joint_failure.time: t_min {failure_time[0]:g} s is past the end of "
                              f"an episode ({spec.timing.max_cycles} steps of {spec.timing.control_period:g} s = "
                              f"{length:g} s): the joint would never fail")
        if failure_time[1] > 1e6:
            raise ConfigError(f"{source}: randomise.joint_failure.time: t_max must be at most 1e6 s, "
                              f"got {failure_time[1]:g}")
    _check_worlds(spec, source)
    check_reach(spec, source)
    return spec


def _handover(source: str, raw: Any, scenario: Scenario) -> HandoverSpec | None:
    """``handover: {join: {arm: arm_3, approach_at: 0.5}, leave: {arm: arm_0, at: 3.0}}`` (design
    doc §12); either part may be left out.  The joining arm must start free, the leaving arm coupled."""
    if raw is None:
        return None
    if not isinstance(raw, dict) or not raw or set(map(str, raw)) - {"join", "leave"}:
        raise ConfigError(f"{source}: handover: must be a mapping with join and/or leave, got {brief(raw)}")
    names = list(scenario.arm_names)
    out: dict[str, Any] = {}
    for part, time_key, start in (("join", "approach_at", "free"), ("leave", "at", "coupled")):
        if part not in raw:
            continue
        entry = raw[part]
        if not isinstance(entry, dict) or set(map(str, entry)) != {"arm", time_key}:
            raise ConfigError(f"{source}: handover.{part}: must be {{arm: <arm name>, {time_key}: <seconds>}}, "
                              f"got {brief(entry)}")
        arm = entry["arm"]
        if not isinstance(arm, str) or arm not in names:
            raise ConfigError(f"{source}: handover.{part}.arm: must be one of the scenario's arms "
                              f"({', '.join(names)}), got {brief(arm)}")
        i = names.index(arm)
        if scenario.arms[i].start != start:
            raise ConfigError(f"{source}: handover.{part}.arm: {arm} must be an arm with start: {start} "
                              f"(it is {scenario.arms[i].start})")
        t = _num(source, f"handover.{part}.{time_key}", entry[time_key])
        if not 0 <= t <= 1e6:
            raise ConfigError(f"{source}: handover.{part}.{time_key}: must be between 0 and 1e6 s, got {t:g}")
        out[part] = (i, t)
    if "join" in out and "leave" in out and out["join"][0] == out["leave"][0]:
        raise ConfigError(f"{source}: handover.leave.arm: the joining arm cannot be the leaving one")
    return HandoverSpec(join=out.get("join"), leave=out.get("leave"))


def _check_worlds(spec: TaskSpec, source: str) -> None:
    """What a world would refuse when built from the task (:meth:`vd_env.worlds.World.check_task`):
    its own world in full, every other world what the file gives it (``world=`` may pick any)."""
    for name in world_names():
        try:
            world_class(name).check_task(spec, own=name == spec.world)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{source}: {exc}") from None


#: At load, episodes are drawn until :data:`_PROBE_EPISODES` are found; if that takes more than
#: :data:`_PROBE_DRAWS` draws, fewer than 1 draw in 20 is feasible and a reset could fail
#: (all :data:`~vd_env.tasks.episodes.MAX_DRAWS` draws infeasible) for some seeds: refused.
_PROBE_EPISODES = 8
_PROBE_DRAWS = 160


def _check_draw(spec: TaskSpec, source: str) -> None:
    """Episode draws at load (cheap: inverse kinematics, no expert rollout), so that a task
    whose ranges are mostly out of reach is refused now rather than at some reset."""
    from .episodes import MAX_DRAWS, sample_episode

    rng = np.random.default_rng(0)
    draws: float = 0  # inf once a draw gives up
    for found in range(1, _PROBE_EPISODES + 1):
        try:
            draws += sample_episode(spec, rng).draws
        except RuntimeError:
            draws = math.inf
        if draws > _PROBE_DRAWS:
            rate = "none" if draws == math.inf else f"about 1 in {draws / found:.0f}"
            room = " with room for the obstacle" if spec.physics.obstacle else ""
            raise ConfigError(
                f"{source}: randomise: too few draws are feasible ({rate} puts every arm within reach{room}; "
                f"a reset gives up after {MAX_DRAWS}); narrow the ranges or move them towards the arms") from None


def _box_points(ranges) -> list[tuple[str, np.ndarray]]:
    """The centre of a range box, then its distinct corners, each with a name."""
    lo = np.array([r[0] for r in ranges], dtype=float)
    hi = np.array([r[1] for r in ranges], dtype=float)
    points = [("centre", 0.5 * (lo + hi))]
    seen = {tuple(points[0][1])}
    for corner in itertools.product(*[(a, b) for a, b in zip(lo, hi, strict=True)]):
        if tuple(corner) not in seen:
            seen.add(tuple(corner))
            points.append(("corner " + _vec(corner), np.array(corner)))
    return points


def _vec(v) -> str:
    return "[" + ", ".join(f"{float(x):.4g}" for x in v) + "]"


def check_reach(spec: TaskSpec, source: str) -> None:
    """Refuse a task whose ranges no episode can be drawn from: by inverse kinematics, some
    point of ``initial_pose`` (its centre or a corner) must put every arm at its grasp, and
    from there some point of ``target`` (centre or corner) must be reachable with the
    scenario's fixed joints held.  (Episodes are still checked draw by draw; this catches a
    range that lies wholly out of reach at load instead of after :data:`MAX_DRAWS` draws.)"""
    from ..geometry import grasp_to_world
    from ..kinematics import ik_batch
    from .episodes import REACH_TOLERANCE, _end_pose_in_task, base_active

    sc = spec.scenario
    active = base_active(sc)

    def solve(poses: np.ndarray, final: bool, q_start, active=active) -> tuple[np.ndarray, list[str]]:
        """Joints (k, n, M) at ``poses`` (k, 3), and per pose the first arm that falls short ('' if none)."""
        k = len(poses)
        q = np.zeros((k, sc.n_arms, sc.max_joints))
        short = [""] * k
        for i, arm in enumerate(sc.arms):
            m = arm.n_joints
            pose_in_task = _end_pose_in_task(arm)[1 if final else 0]
            want = np.stack([grasp_to_world(pose_in_task, p) for p in poses])
            start = np.asarray(arm.q0, dtype=float) if q_start is None else q_start[:, i, :m]
            qi, res = ik_batch(arm, want, start, free=active[i, :m])
            q[:, i, :m] = qi
            if arm.start == "free" and not final:  # it starts at q0, away from the object
                q[:, i, :m] = arm.q0
                continue
            for j in range(k):
                if not short[j] and not res[j] <= REACH_TOLERANCE:
                    short[j] = arm.name
        return q, short

    starts = _box_points(spec.randomise.initial_pose)
    q_start, short = solve(np.stack([p for _, p in starts]), False, None)
    ok = [j for j, s in enumerate(short) if not s]
    if not ok:
        raise ConfigError(f"{source}: randomise.initial_pose: out of reach: {short[0]} cannot take its grasp at the "
                          f"range's centre {_vec(starts[0][1])}, nor at any of its corners")
    targets = _box_points(spec.randomise.target)
    masks = [active]
    if spec.randomise.locked_joint:  # each draw locks one random free joint: some choice must work
        masks = []
        for i, jj in zip(*np.nonzero(active), strict=True):
            mask = active.copy()
            mask[i, jj] = 0.0
            masks.append(mask)
    poses = np.stack([p for _, p in targets])
    for j in ok:
        for mask in masks:
            _, t_short = solve(poses, True, np.repeat(q_start[j:j + 1], len(poses), axis=0), mask)
            if any(not s for s in t_short):
                _check_draw(spec, source)
                return
    if spec.randomise.locked_joint:
        raise ConfigError(f"{source}: randomise.target: out of reach with a locked joint: whichever joint is locked, "
                          f"some arm cannot take its grasp with the task point at the range's centre "
                          f"{_vec(targets[0][1])} or at any of its {len(targets) - 1} corners")
    raise ConfigError(f"{source}: randomise.target: out of reach: from the initial pose {_vec(starts[ok[0]][1])}, "
                      f"{t_short[0]} cannot take its grasp with the task point at the range's centre "
                      f"{_vec(targets[0][1])}, nor at any of its {len(targets) - 1} corners; move the range "
                      f"towards the arms")


#: What each version of the tasks changes, as overrides applied before the user's own.
#: v0: the first release.  v1: a failed episode refunds its progress reward
#: (``reward.failure_refund = 1``), so tearing a grasp never pays.  v2 and v3: as v1, and the
#: changes of :data:`TASK_VERSIONS` (v2: ``CarryObstacle`` and ``CarryFourArm``; v3: ``Carry`` and
#: three of its variants).
VERSIONS: dict[int, dict[str, Any]] = {0: {"failure_refund": 0.0}, 1: {"failure_refund": 1.0},
                                       2: {"failure_refund": 1.0}, 3: {"failure_refund": 1.0}}
#: Per version, the tasks it changes beyond :data:`VERSIONS` and how (overrides by task name);
#: a version keeps every earlier version's changes (:func:`task_version_overrides`).
#: v2 ``CarryObstacle``: only posts the arms can go around (``obstacle_passable``: v1 draws one
#: the arms can only pass through in 98 of the table's 100 episodes, design doc eq. 13.13), and
#: the expert sees the post and the other arms (``avoidance``, design doc §13; with it every
#: agent observes the other arms' joints, the ``other_arms`` observation block).  v2
#: ``CarryFourArm``: arms 2 and 3 start 10 cm apart (``four_arm_apart.yaml``; in
#: ``four_arm.yaml`` their links cross 0.3-2 cm apart, overlapping in pymunk, which tears arm 2's
#: grasp within the first second in most of the episodes the expert fails).
#: v3 ``Carry``, ``CarryJointFailure``, ``CarryLockedJoint``, ``CarryOnTime``: the expert keeps
#: the arms apart (:data:`ARMS_APART`: the arms' potential in each holding arm's self-motion,
#: design doc eqs. 13.7 and 13.14; with it every agent observes the other arms, the
#: ``other_arms`` block).  Each of the six episodes ``Carry``'s pymunk expert failed under v2 on
#: seeds 10000+k was two arms' links crossing (their virtual paths came within 0.1-2.8 cm of each
#: other's centre lines; the links are 4 cm thick): 92-96% of 100 in pymunk on three sets of seeds, v3 96-100%
#: (``CarryJointFailure`` 91-97 -> 95-100, ``CarryLockedJoint`` 90-96 -> 92-99, ``CarryOnTime``
#: 93-94 -> 98-99).  Its price: ~60% of v2's vector-env throughput on ``Carry``.  The term's energy tank
#: (``energy_tank``, design doc eqs. 13.15-13.18) makes ``H + U + T`` never rise; with twice the initial
#: ``H + U`` it never had to refuse a step on the table's seeds (the same paths as without it).
#: (``collision_free=True``, the other fix weighed, took Carry's pymunk expert to 100% but halved it.)
#: v3 ``CarryOnTime`` also realises its arrival time's feed-forward through the arms' torques
#: (``arrival_feedforward: arms``, design doc §11): in v2 it pushed the task point itself, so zero
#: torques in absolute mode still arrived on time (100% of the table's episodes in the virtual
#: world, 93% in pymunk) and the task asked nothing of an absolute-mode agent.
ARMS_APART: dict[str, float] = {"arm_null_space": 1.0, "arm_range": 0.16, "arm_gain": 1000.0, "energy_tank": 2.0}
TASK_VERSIONS: dict[int, dict[str, dict[str, Any]]] = {
    2: {"CarryObstacle": {"obstacle_passable": True, "avoidance": True},
        "CarryFourArm": {"scenario": "four_arm_apart"}},
    3: {"Carry": {"avoidance": dict(ARMS_APART)}, "CarryJointFailure": {"avoidance": dict(ARMS_APART)},
        "CarryLockedJoint": {"avoidance": dict(ARMS_APART)},
        "CarryOnTime": {"avoidance": dict(ARMS_APART), "arrival_feedforward": "arms"}},
}
LATEST_VERSION = max(VERSIONS)


def task_version_overrides(task: str, version: int) -> dict[str, Any]:
    """The overrides :data:`TASK_VERSIONS` gives ``task`` at ``version``: every version's
    changes up to it, a later one's winning (v3's ``CarryObstacle`` is v2's)."""
    overrides: dict[str, Any] = {}
    for v in sorted(TASK_VERSIONS):
        if v <= version:
            overrides.update(TASK_VERSIONS[v].get(task, {}))
    return overrides


def make_task(task: str | Path | TaskSpec, *, max_cycles: int | None = None, version: int | None = None,
              **overrides: Any) -> TaskSpec:
    """The one way every entry point (envs, vector envs, demos, training) resolves a task:
    a shipped name (``"Carry"``), a path to a task YAML, or a :class:`TaskSpec`, with flat
    overrides (``max_cycles=100, residual_scale=5``; see :meth:`TaskSpec.with_overrides`).

    ``version`` (default :data:`LATEST_VERSION`) applies :data:`VERSIONS` to a task loaded by
    name or path; a :class:`TaskSpec` is taken as it is unless ``version`` is given."""
    if version is not None and (isinstance(version, bool) or version not in VERSIONS):
        raise ValueError(f"version: must be one of {sorted(VERSIONS)}, got {version!r}")
    if isinstance(task, TaskSpec):
        spec = task
    elif isinstance(task, (str, Path)):
        spec = load_task(task)
        version = LATEST_VERSION if version is None else version
    else:
        raise TypeError(f"task: must be a task name ({', '.join(TASK_NAMES)}), a path to a task YAML or a TaskSpec, "
                        f"got {type(task).__name__}")
    if version is not None:
        overrides = {**VERSIONS[version], **task_version_overrides(spec.name, version), **overrides}
    if max_cycles is not None:
        overrides["max_cycles"] = max_cycles
    return spec.with_overrides(**overrides) if overrides else spec
