"""Load and validate scenario YAML files into :class:`~vd_env.scenario.spec.Scenario`.

Every error is a :class:`ConfigError` whose message names the file, the arm and the field,
and says what would be accepted.  What would load but cannot run is refused too:

* ``dt`` must be within RK4's stability limit for the gains and inertia,
  ``dt <= 2 / rate`` (:func:`~vd_env.scenario.spec.stable_dt`), with ``rate`` the fastest of
  ``sqrt(kp)`` (or ``(kd + sqrt(kd^2 - 4 kp)) / 2`` when real), ``max B`` and
  ``sqrt(sum_holding K / M_c)``: 0.1 s for the defaults (kp = 400, kd = 40, B = 10); at
  dt = 0.01 s the stable ranges are kp <= 4e4 and kd <= 200, B <= 200, and the holding
  arms' K summed <= 4e4 x M_c per axis;
* the target must put every holding arm's grasp, and every relative arm's final pose,
  within reach of its base (the sum of its links).

Unknown keys are refused (a typo must not be silently ignored).  Numbers may be written as
plain numbers or as simple expressions of ``pi`` (``"pi/6"``, ``"4*pi/3"``, or ``"4pi/3"``: a
number directly before ``pi`` multiplies it).  Files are read by
:func:`vd_env.yamlio.read_yaml` (bounded size, alias expansion and nesting; repeated keys
refused); arms have at most :data:`MAX_JOINTS` links and a scenario at most
:data:`MAX_ARMS` arms.

Schema (angles in radians, lengths in metres)::

    name: paper-fig5
    duration: 10.0                 # s (default 10)
    dt: 0.01                       # s (default 0.01)
    task_point:
      pose: [0.0, 0.0, 0.0]        # initial task-point pose (default 0)
      target: [0.2, 0.25, 0.5236]  # required
      inertia: [50, 50, 50]        # M_c diagonal (default 50 each), or auto (scenario.tuning)
      arrival_time: 4.0            # s, optional: reach the target at this time along a
                                   # minimum-jerk reference (design doc §11); positive, finite,
                                   # may exceed duration; absent = the paper's dynamics
      arrival_feedforward: arms    # optional: task_point (default) or arms (design doc §11)
    object: {size: [0.2, 0.2]}     # box centred on the task point
    stabilisation: {kp: 400, kd: 40}             # Baumgarte gains (optional)
    singularity: {threshold: 0.02, damping: 0.02} # damped inverse (optional)
    arms:
      - name: arm_0                # default arm_<index>
        base: [-0.8, -0.4, 0.0]
        links: [0.4, 0.4, 0.4, 0.4]
        contact: rigid             # rigid | point | relative (default rigid)
        grasp: [-0.1, 0.0, 0.0]    # end-point pose in the task frame, solved by IK ...
        q_guess: [1.2, -0.6, -0.6, 0.0]   # ... nearest to this guess (default zeros)
        # q0: [...]                # or exact initial joints; the grasp is read off them
        fixed_joints: []           # locked at their q_guess (or q0) angle; IK moves the others
        K: [100, 100, 100]         # default 100 each
        B: [10, 10, 10, 10]        # default 10 each
        relative_motion:           # contact: relative only
          start: [-0.1, 0.1, 4.18879]
          end: [0.1, 0.1, 4.18879]
          t0: 0.0
          duration: 2.0
          profile: bang-bang       # bang-bang (eq. 38) | quintic
"""

from __future__ import annotations

import ast
import dataclasses
import math
import operator
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..geometry import grasp_to_world, wrap_angle
from ..kinematics import IKError, grasp_from_posture, solve_ik
from ..validation import MAX_LENGTH, MAX_PARAMETER, MIN_PARAMETER, MIN_STEP, choice, number, seconds, whole
from ..yamlio import brief, key_name, read_yaml
from .spec import (
    ARRIVAL_FEEDFORWARD,
    CONTACT_DOF,
    CONTACT_TYPES,
    PROFILES,
    RK4_STABILITY_RADIUS,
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
from .tuning import tune_inertia

#: Tolerance for "the relative arm starts at relative_motion.start" (m and rad).
START_TOLERANCE = 1e-6
#: Most links of one arm, and most arms of one scenario.
MAX_JOINTS = 32
MAX_ARMS = 16
#: Longest name (arm or scenario) and longest number expression, in characters.
MAX_NAME = 100
_MAX_EXPR = 64

_TOP_KEYS = {"name", "duration", "dt", "task_point", "object", "arms", "stabilisation", "singularity", "description",
             "avoidance"}
_AVOID_KEYS = {f.name for f in dataclasses.fields(Avoidance)}
_TASK_KEYS = {"pose", "target", "inertia", "arrival_time", "arrival_feedforward"}
_OBJECT_KEYS = {"size"}
_ARM_KEYS = {"name", "base", "links", "contact", "grasp", "q_guess", "q0", "fixed_joints", "K", "B", "relative_motion",
             "start", "home"}
#: How an arm starts: holding the object, or away from it (design doc §12).
_STARTS = ("coupled", "free")
_MOTION_KEYS = {"start", "end", "t0", "duration", "profile"}


class ConfigError(ValueError):
    """A scenario file or dictionary is invalid; the message says where and why."""


class _Ctx:
    """Builds error messages that name the source and the field."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, field: str, message: str) -> ConfigError:
        return ConfigError(f"{self.where(field)}: {message}")

    def where(self, field: str) -> str:
        """The field as :mod:`vd_env.validation` names it: ``"{source}: {field}"``."""
        return f"{self.source}: {field}"


# ----------------------------------------------------------------------------- numbers
_BIN_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


def _eval_expr(node: ast.AST) -> float:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id == "pi":
        return math.pi
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = _eval_expr(node.operand)
        return -value if isinstance(node.op, ast.USub) else value
    if isinstance(node, ast.BinOp) and type(node.op) in _BIN_OPS:
        return _BIN_OPS[type(node.op)](_eval_expr(node.left), _eval_expr(node.right))
    raise ValueError("not a number")


#: ``4pi``, ``0.5 pi``: a number written directly before ``pi`` multiplies it.
_IMPLICIT_PI = re.compile(r"(?<![\w.])(\d+(?:\.\d*)?|\.\d+)\s*(?=pi\b)")


def _number(ctx: _Ctx, field: str, value: Any, bound: float = MAX_PARAMETER) -> float:
    """A number (or an expression of pi) of magnitude at most ``bound``: the expression is this
    file format's own; the rules are :func:`vd_env.validation.number`'s."""
    if isinstance(value, str):
        try:
            if len(value) > _MAX_EXPR:
                raise ValueError("too long")
            value = _eval_expr(ast.parse(_IMPLICIT_PI.sub(r"\1*", value.strip()), mode="eval").body)
        except OverflowError:
            raise ctx.fail(field, f"is too large to be a number of this scenario, got {brief(value)}") from None
        except (SyntaxError, ValueError, ZeroDivisionError, RecursionError, MemoryError):
            raise ctx.fail(field, "must be a number or an expression of pi such as 'pi/6' or '4pi/3', "
                                  f"got {brief(value)}") from None
    return number(value, ctx.where(field), magnitude=bound, error=ConfigError)


def _positive(ctx: _Ctx, field: str, value: Any, bound: float = MAX_PARAMETER, minimum: float = 0.0) -> float:
    """A number in ``(0, bound]``, and at least ``minimum`` when that is given."""
    x = _number(ctx, field, value, bound)
    return number(x, ctx.where(field), positive=True, minimum=minimum or None, error=ConfigError)


def _pose(ctx: _Ctx, field: str, value: Any) -> tuple[float, float, float]:
    """A pose ``[x, y, phi]`` (m, m, rad), each entry at most :data:`MAX_LENGTH` in magnitude."""
    x, y, phi = _length(ctx, field, value, 3)
    return x, y, phi


def _as_pose(values: Any) -> tuple[float, float, float]:
    """Three numbers (a pose computed from a posture) as a tuple of floats."""
    x, y, phi = (float(v) for v in values)
    return x, y, phi


def _length(ctx: _Ctx, field: str, value: Any, n: int | None = None, *, positive: bool = False) -> tuple[float, ...]:
    """A pose, position or list of lengths: each entry at most :data:`MAX_LENGTH` in magnitude
    (metres; the angle of a pose too, in radians)."""
    return _vector(ctx, field, value, n, positive=positive, bound=MAX_LENGTH)


def _gains(ctx: _Ctx, field: str, value: Any, n: int, bound: float = math.inf) -> tuple[float, ...]:
    """Gains (or inertias, with ``bound``): each at least :data:`MIN_PARAMETER`.  A stiff gain
    is refused by RK4's stability limit (:func:`_check_runnable`), which names it."""
    return _vector(ctx, field, value, n, positive=True, minimum=MIN_PARAMETER, bound=bound)


def _vector(ctx: _Ctx, field: str, value: Any, length: int | None = None, *, positive: bool = False,
            max_length: int = MAX_JOINTS, bound: float = MAX_PARAMETER, minimum: float = 0.0) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)):
        raise ctx.fail(field, f"must be a list of numbers, got {brief(value)}")
    if length is not None and len(value) != length:
        raise ctx.fail(field, f"must have {length} entries, got {len(value)}")
    if len(value) > max_length:
        raise ctx.fail(field, f"has {len(value)} entries; at most {max_length} are allowed")
    if positive:
        return tuple(_positive(ctx, f"{field}[{k}]", v, bound, minimum) for k, v in enumerate(value))
    return tuple(_number(ctx, f"{field}[{k}]", v, bound) for k, v in enumerate(value))


def _mapping(ctx: _Ctx, field: str, value: Any, allowed: set[str]) -> dict:
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ctx.fail(field, f"must be a mapping, got {brief(value)}")
    unknown = sorted(set(map(str, value)) - allowed)
    if unknown:
        shown = ", ".join(key_name(k) for k in unknown[:5])
        raise ctx.fail(field, f"unknown key(s) {shown}; allowed: {', '.join(sorted(allowed))}")
    return value


# ----------------------------------------------------------------------------- arms
def _relative_motion(ctx: _Ctx, field: str, raw: Any) -> RelativeMotion:
    raw = _mapping(ctx, field, raw, _MOTION_KEYS)
    for key in ("start", "end"):
        if key not in raw:
            raise ctx.fail(f"{field}.{key}", "is required (a pose [x, y, phi] in the task frame)")
    profile = choice(raw.get("profile", "bang-bang"), ctx.where(f"{field}.profile"), PROFILES, error=ConfigError)
    t0 = _number(ctx, f"{field}.t0", raw.get("t0", 0.0))
    if t0 < 0:
        raise ctx.fail(f"{field}.t0", f"must be >= 0, got {t0:g}")
    return RelativeMotion(  # its times are checked against dt with the scenario's (check_times)
        start=_pose(ctx, f"{field}.start", raw["start"]),
        end=_pose(ctx, f"{field}.end", raw["end"]),
        t0=t0,
        duration=_positive(ctx, f"{field}.duration", raw.get("duration", 2.0)),
        profile=profile,
    )


def _arm(ctx: _Ctx, index: int, raw: Any, task_pose: tuple[float, float, float]) -> ArmSpec:
    name = raw.get("name", f"arm_{index}") if isinstance(raw, dict) else f"arm_{index}"
    where = f"arms[{index}] ({name if isinstance(name, str) and len(name) <= MAX_NAME else brief(name)})"
    raw = _mapping(ctx, where, raw, _ARM_KEYS)
    if not isinstance(name, str) or not name or len(name) > MAX_NAME:
        raise ctx.fail(
            f"{where}.name", f"must be a non-empty string of at most {MAX_NAME} characters, got {brief(name)}"
        )
    for key in ("base", "links"):
        if key not in raw:
            raise ctx.fail(f"{where}.{key}", "is required")
    base = _pose(ctx, f"{where}.base", raw["base"])
    links = _length(ctx, f"{where}.links", raw["links"], positive=True)
    m = len(links)
    if m == 0:
        raise ctx.fail(f"{where}.links", "must list at least one link length")
    contact = choice(raw.get("contact", "rigid"), ctx.where(f"{where}.contact"), CONTACT_TYPES, error=ConfigError)
    kx, ky, kphi = _gains(ctx, f"{where}.K", raw.get("K", [100.0] * 3), 3)
    B = _gains(ctx, f"{where}.B", raw.get("B", [10.0] * m), m)

    fixed_raw = raw.get("fixed_joints")
    fixed_raw = [] if fixed_raw is None else fixed_raw
    if not isinstance(fixed_raw, (list, tuple)):
        raise ctx.fail(f"{where}.fixed_joints",
                       f"must be a list of joint indices such as [0] (or []), got {brief(fixed_raw)}")
    fixed: list[int] = []
    for k, raw_index in enumerate(fixed_raw):
        j = whole(raw_index, ctx.where(f"{where}.fixed_joints[{k}]"), error=ConfigError)
        if not 0 <= j < m:
            raise ctx.fail(f"{where}.fixed_joints[{k}]",
                           f"joint index {j} is out of range for an arm with {m} joints (0..{m - 1})")
        if j in fixed:
            raise ctx.fail(f"{where}.fixed_joints", f"joint {j} is listed twice")
        fixed.append(j)
    n_active = m - len(fixed)
    need = CONTACT_DOF[contact]
    if n_active < need:
        raise ctx.fail(
            f"{where}.fixed_joints",
            f"a {contact} contact constrains {need} directions and needs at least {need} free joints; "
            f"this arm has {n_active} ({m} joints, {len(fixed)} fixed)",
        )

    motion = None
    if contact == "relative":
        if "relative_motion" not in raw:
            raise ctx.fail(f"{where}.relative_motion", "is required for contact: relative")
        motion = _relative_motion(ctx, f"{where}.relative_motion", raw["relative_motion"])
    elif "relative_motion" in raw:
        raise ctx.fail(f"{where}.relative_motion", f"is only allowed with contact: relative (this arm is {contact})")

    has_grasp, has_q0 = "grasp" in raw, "q0" in raw
    start = choice(raw.get("start", "coupled"), ctx.where(f"{where}.start"), _STARTS, error=ConfigError)
    home = _length(ctx, f"{where}.home", raw["home"], m) if "home" in raw else ()
    if start == "free":  # design doc §12: it starts at q0, away from the object, and will take grasp
        if contact == "relative" or not (has_grasp and has_q0):
            raise ctx.fail(f"{where}.start", "free needs contact rigid or point, grasp (the grasp it will take) "
                           "and q0 (its initial posture, away from the object)")
        if "q_guess" in raw:
            raise ctx.fail(f"{where}.q_guess", "is not used with start: free (q0 is the initial posture)")
    elif has_grasp and has_q0:
        raise ctx.fail(where, "give either grasp (with q_guess) or q0, not both")
    if has_q0 and "q_guess" in raw:
        raise ctx.fail(f"{where}.q_guess", "is only used with grasp; with q0 the initial posture is exact")
    if start == "free":
        q0 = np.array(_length(ctx, f"{where}.q0", raw["q0"], m))
        grasp = _pose(ctx, f"{where}.grasp", raw["grasp"])
    elif has_q0:
        q0 = np.array(_length(ctx, f"{where}.q0", raw["q0"], m))
        grasp = _as_pose(grasp_from_posture(base, links, q0, task_pose))
    else:
        if has_grasp:
            grasp = _pose(ctx, f"{where}.grasp", raw["grasp"])
        elif motion is not None:
            grasp = motion.start
        else:
            raise ctx.fail(where, "needs grasp (the end-point pose in the task frame) or q0 (initial joints)")
        q_guess = np.array(_length(ctx, f"{where}.q_guess", raw.get("q_guess", [0.0] * m), m))
        # a locked joint keeps the angle the config gives it: the IK moves the free joints only
        free = np.ones(m, dtype=bool)
        free[fixed] = False
        try:
            q0 = solve_ik(base, links, grasp_to_world(grasp, task_pose), q_guess, position_only=m < 3, free=free)
        except IKError as exc:
            hint = f"q_guess of the fixed joints {fixed}, " if fixed else ""
            raise ctx.fail(f"{where}.grasp", f"unreachable: {exc}; move the base, lengthen the links or change "
                                             f"{hint}q_guess") from None
        if m < 3:  # position-only IK: the orientation is whatever the posture gives
            grasp = _as_pose(grasp_from_posture(base, links, q0, task_pose))

    if motion is not None:
        dpos = math.hypot(grasp[0] - motion.start[0], grasp[1] - motion.start[1])
        dphi = abs(float(wrap_angle(grasp[2] - motion.start[2])))
        if dpos > START_TOLERANCE or dphi > START_TOLERANCE:
            raise ctx.fail(
                f"{where}.relative_motion.start",
                f"the arm's initial end point is at {_fmt(grasp)} in the task frame, not at start {_fmt(motion.start)} "
                f"(off by {dpos:.3g} m, {dphi:.3g} rad); set start to the initial grasp",
            )
    return ArmSpec(
        name=name,
        base=base,
        links=links,
        contact=contact,
        grasp=_as_pose(grasp),
        q0=tuple(float(v) for v in q0),
        fixed_joints=tuple(fixed),
        K=(kx, ky, kphi),
        B=B,
        relative_motion=motion,
        start=start,
        home=home,
    )


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


def avoidance_from_raw(ctx: _Ctx, raw: Any) -> Avoidance | None:
    """``avoidance:`` (design doc §13): ``null``/absent = off, ``true`` = the defaults of
    :class:`Avoidance`, or a mapping overriding some of its fields (gains >= 0, ranges > 0)."""
    if raw is None or raw is False:
        return None
    if raw is True:
        return Avoidance()
    raw = _mapping(ctx, "avoidance", raw, _AVOID_KEYS)
    values: dict[str, float] = {}
    for key, value in raw.items():
        if key == "energy_tank" and value is None:  # no tank, as when absent
            continue
        if key.endswith("_gain") or key in ("detour_margin", "arm_null_space", "energy_tank"):  # 0: off / empty
            values[key] = _number(ctx, f"avoidance.{key}", value)
            if values[key] < 0:
                raise ctx.fail(f"avoidance.{key}", f"must be >= 0, got {value}")
        else:
            values[key] = _positive(ctx, f"avoidance.{key}", value, MAX_LENGTH)
    if "energy_tank" in values and not values.get("arm_null_space"):
        raise ctx.fail("avoidance.energy_tank", "needs arm_null_space > 0: the tank pays for the arms' term in the "
                       "self-motion, and in full (arm_null_space 0) the term is passive; drop energy_tank or set "
                       "arm_null_space: 1")
    return Avoidance(**values)


# ----------------------------------------------------------------------------- scenario
def scenario_from_dict(raw: Any, source: str = "<config>") -> Scenario:
    """Validate a scenario mapping (as read from YAML) and resolve every arm's grasp and q0."""
    ctx = _Ctx(source)
    raw = _mapping(ctx, "top level", raw, _TOP_KEYS)
    if not raw:
        raise ctx.fail("top level", "is empty; a scenario needs at least task_point.target and arms")
    name = raw.get("name", Path(source).stem)
    if not isinstance(name, str) or not name.strip() or len(name) > MAX_NAME:
        raise ctx.fail("name", f"must be a non-empty string of at most {MAX_NAME} characters, got {brief(name)}")
    task = _mapping(ctx, "task_point", raw.get("task_point"), _TASK_KEYS)
    if "target" not in task:
        raise ctx.fail("task_point.target", "is required (the target pose [x, y, phi])")
    pose = _pose(ctx, "task_point.pose", task.get("pose", [0.0, 0.0, 0.0]))
    target = _pose(ctx, "task_point.target", task["target"])
    auto = task.get("inertia") == "auto"
    mx, my, mphi = (50.0,) * 3 if auto else _gains(ctx, "task_point.inertia", task.get("inertia", [50.0] * 3), 3,
                                                   MAX_PARAMETER)
    arrival = task.get("arrival_time")
    if arrival is not None:  # at least dt and at most MAX_SECONDS: check_times, below
        arrival = _positive(ctx, "task_point.arrival_time", arrival)
    feedforward = choice(task.get("arrival_feedforward", "task_point"), ctx.where("task_point.arrival_feedforward"),
                         ARRIVAL_FEEDFORWARD, error=ConfigError)
    obj = _mapping(ctx, "object", raw.get("object"), _OBJECT_KEYS)
    width, height = _length(ctx, "object.size", obj.get("size", [0.2, 0.2]), 2, positive=True)
    stab_raw = _mapping(ctx, "stabilisation", raw.get("stabilisation"), {"kp", "kd"})
    stab = Stabilisation(
        kp=_number(ctx, "stabilisation.kp", stab_raw.get("kp", Stabilisation.kp), math.inf),
        kd=_number(ctx, "stabilisation.kd", stab_raw.get("kd", Stabilisation.kd), math.inf),
    )
    if stab.kp < 0 or stab.kd < 0:
        raise ctx.fail("stabilisation", "kp and kd must be >= 0")
    sing_raw = _mapping(ctx, "singularity", raw.get("singularity"), {"threshold", "damping"})
    sing = Singularity(
        threshold=_positive(ctx, "singularity.threshold", sing_raw.get("threshold", Singularity.threshold), MAX_LENGTH),
        damping=_positive(ctx, "singularity.damping", sing_raw.get("damping", Singularity.damping), MAX_LENGTH),
    )
    arms_raw = raw.get("arms")
    if not isinstance(arms_raw, list) or not arms_raw:
        raise ctx.fail("arms", "must be a non-empty list of arms")
    if len(arms_raw) > MAX_ARMS:
        raise ctx.fail("arms", f"lists {len(arms_raw)} arms; at most {MAX_ARMS} are allowed")
    dt = seconds(_number(ctx, "dt", raw.get("dt", 0.01)), f"{source}: dt", at_least=MIN_STEP,
                 step_name="the shortest step accepted", error=ConfigError)
    duration = seconds(_number(ctx, "duration", raw.get("duration", 10.0)), f"{source}: duration", at_least=dt,
                       step_name="dt", error=ConfigError)
    arms = tuple(_arm(ctx, i, a, pose) for i, a in enumerate(arms_raw))
    names = [a.name for a in arms]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ctx.fail("arms", f"arm names must be unique; repeated: {', '.join(dupes)}")
    if not any(a.holds_object and a.start == "coupled" for a in arms):
        raise ctx.fail("arms", "at least one arm must hold the object (contact rigid or point)")
    scenario = Scenario(
        name=name,
        arms=arms,
        task_pose=pose,
        target=target,
        inertia=(mx, my, mphi),
        object_size=(width, height),
        duration=duration,
        dt=dt,
        stabilisation=stab,
        singularity=sing,
        arrival_time=arrival,
        arrival_feedforward=feedforward,
        avoidance=avoidance_from_raw(ctx, raw.get("avoidance")),
    )
    check_times(scenario, dt, "dt", source, error=ConfigError)
    if auto:
        try:
            scenario = tune_inertia(scenario)
        except ValueError as exc:
            raise ctx.fail("task_point.inertia", f"auto: {exc}") from None
    _check_runnable(ctx, scenario)
    return scenario


def _check_runnable(ctx: _Ctx, sc: Scenario) -> None:
    """Refuse a scenario that loads but would diverge: a step beyond RK4's stability limit,
    or a target out of every reach (its spring force would throw the arms off)."""
    limit = stable_dt(sc)
    if sc.dt > limit:
        rate, source = stiffest_rate(sc)
        raise ctx.fail(
            "dt",
            f"{sc.dt:g} s is beyond RK4's stability limit of {limit:.3g} s for these gains (the fastest mode, "
            f"{rate:.3g} 1/s, comes from {source}; dt <= {RK4_STABILITY_RADIUS} / rate); "
            f"set dt <= {limit:.3g} or lower those gains",
        )
    for i, arm in enumerate(sc.arms):
        final = arm.relative_motion.end if arm.relative_motion is not None else arm.grasp
        point = grasp_to_world(final, sc.target)[:2]
        dist = math.hypot(point[0] - arm.base[0], point[1] - arm.base[1])
        reach = sum(arm.links)
        if not dist <= reach + START_TOLERANCE:  # at full stretch is still within reach
            raise ctx.fail(
                "task_point.target",
                f"puts arms[{i}] ({arm.name})'s {'final pose' if arm.relative_motion else 'grasp'} {dist:.4g} m from "
                f"its base, beyond its reach of {reach:.4g} m; bring the target within reach",
            )


def load_scenario(path: str | Path) -> Scenario:
    """Read, validate and resolve a scenario YAML file."""
    path = Path(path)
    return scenario_from_dict(read_yaml(path, ConfigError), source=str(path))
