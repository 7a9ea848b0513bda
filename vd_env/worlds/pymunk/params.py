"""Physical parameters of :class:`~vd_env.worlds.pymunk.world.PymunkWorld`.

Everything the planner does not know about: masses, collision shapes, grip strength,
actuator limits, the tracking controller and the physics step.  Units are SI (m, kg, s,
N, N m, rad).  The defaults describe light arms (2 kg/m rods: 0.8 kg per 0.4 m link)
carrying a 1 kg box in a horizontal plane (no gravity, as in the paper), driven by
torque-limited joints (30 N m, enough to hold these arms against gravity in a vertical
plane too).  With them the expert (the planner alone) follows the virtual world's
task-point path on the four paper cases to within 0.2 mm at the default ``dt`` of 1/500 s
and runs at well over 1000 control steps per second (``vd-env bench --suite physics``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ...validation import MIN_STEP, number
from ...yamlio import brief

#: Smallest object mass (kg) and link density (kg/m): a gram, a thousandth of the defaults.
MIN_MASS = 1e-3

#: Largest ``constraint_correction_rate`` (1/s): ``exp(-rate)`` stays a normal float (> 1e-304).
MAX_CORRECTION_RATE = 700.0


@dataclass(frozen=True)
class PhysicsParams:
    """Physical parameters of a :class:`~vd_env.worlds.pymunk.world.PymunkWorld` (frozen, validated).

    Every field is checked on construction; a bad value raises :class:`ValueError` naming
    the field.

    Bodies and shapes:
        link_density: mass per metre of every link (kg/m); a link of length ``L`` is a
            uniform rod of mass ``density * L`` and moment ``m L^2 / 12`` about its centre.
            Default 2.0.
        link_width: thickness of a link's collision segment (m).  Default 0.04.
        link_friction: Coulomb friction coefficient of link shapes.  Default 0.5.
        object_mass: mass of the box (kg).  Default 1.0.
        object_moment: its moment about its centre (kg m^2); ``None`` (default) for a uniform
            box of ``scenario.object_size``: ``m (w^2 + h^2) / 12``.
        object_friction: Coulomb friction coefficient of the box.  Pymunk multiplies the two
            shapes' coefficients; fingertips have coefficient 1, so this is the
            fingertip-object coefficient of ``friction`` grasps.  Default 0.8.
        fingertip_radius: radius of a ``friction`` grasp's fingertip circle (m).  Default 0.01.

    Grasps:
        grip_strength: largest force (N) a ``rigid``/``point``/``relative`` grasp
            constraint transmits (constraint impulse / dt, checked after every physics
            step); past it the grasp breaks: its constraints are removed.  Default 50
            (the expert loads the paper's grasps to about 1-3 % of it).
        grip_torque: largest moment (N m) a ``rigid`` grasp transmits; ``None`` (default)
            for ``grip_strength * 0.1 m`` (5 N m).
        slip_tolerance: a ``friction`` grasp counts as lost (``grasp_ok`` False) once its
            fingertip is this far (m) from its grasp point on the object.  Default 0.02.
        squeeze: inward normal force (N) each ``friction`` fingertip presses with, made
            internal (projected on the null space of the grasp map) so that it does not
            move the object.  0 disables it (a friction grasp then slips).  Default 15.

    Actuators and joints:
        torque_limit: actuator torque limit (N m): one value for every joint, or one per
            joint index (``scenario.max_joints`` values).  Default 30.
        joint_limits: ``(low, high)`` limits (rad) on every relative joint angle ``q``
            (pymunk rotary limits), or ``None`` (default) for none.
        joint_damping: passive viscous friction in every joint (N m s/rad), outside the
            actuator's limit; the controller compensates it along the reference.  Default 0.2.
        lock_time: a joint that fails while it moves (``lock_joints``, task
            ``CarryJointFailure``) is stopped by a brake at constant deceleration over this
            time (s), then held by a gear where it stopped.  0 stops it within one physics
            step (a gear at once): an impact, whose load on the grasps (impulse / dt) grows as
            ``1 / dt``; with it the expert tore a grasp at the lock in 10 of 100
            CarryJointFailure episodes at dt = 1/500 and 53 of 100 at 1e-4, with 0.02 in none
            at either.  In [0, 1].  Default 0.02.

    Environment and integration:
        gravity: ``None`` (default, the paper's horizontal plane) or a vector ``(gx, gy)``
            (m/s^2) for a vertical plane.
        dt: physics step (s); the control period must be a whole multiple of it.  Default
            1/500.  The error against the virtual world falls about as ``dt`` (fig5: 0.002 mm
            at 1e-4, 0.015 mm at 1/1000, 0.03 mm at 1/500, 0.1 mm at 1/200); 1/100 is
            unstable on fig6a.  On the tasks the expert's success and its sim-to-sim gap do
            not move from 1e-4 to 1/200 (``tools/physics_dt_sweep.py``).
        solver_iterations: pymunk constraint-solver iterations per step.  Default 20.
        constraint_correction_rate: how fast (1/s) every joint and grasp constraint
            corrects its position error (drift): left to itself an error ``e`` decays as
            ``e exp(-rate t)`` at any ``dt`` (pymunk's ``error_bias``, the fraction left after
            1 s, is ``exp(-rate)``; each step corrects ``1 - exp(-rate dt)`` of it).  A rate,
            not a fraction per step: a fixed fraction per step is a rate growing as ``1 / dt``,
            and it underflowed ``error_bias`` to 0 below dt = 3e-4 s (a full correction every
            step), which tore the expert's grasps at dt = 1e-4.  pymunk's own default (about 6.3 /s)
            lets joints open by tenths of a millimetre under load.  In (0, 700] (beyond,
            ``exp(-rate)`` underflows).  Default ``500 ln 1.25`` (about 111.6 /s): 20 % per
            step at the default 1/500 s.

    Tracking controller (see :mod:`vd_env.worlds.pymunk.world` for the law):
        tracking_frequency: natural frequency ``omega`` (rad/s) of the joint tracking error.
            Default 60.
        tracking_damping: damping ratio ``zeta`` of the joint tracking error.  Default 1.
        feedforward: include the object's share of the reference inverse dynamics in the
            feed-forward (the arms' own inverse dynamics are always used).  Default True.
    """

    link_density: float = 2.0
    link_width: float = 0.04
    link_friction: float = 0.5
    object_mass: float = 1.0
    object_moment: float | None = None
    object_friction: float = 0.8
    fingertip_radius: float = 0.01
    grip_strength: float = 50.0
    grip_torque: float | None = None
    slip_tolerance: float = 0.02
    squeeze: float = 15.0
    torque_limit: float | tuple[float, ...] = 30.0
    joint_limits: tuple[float, float] | None = None
    joint_damping: float = 0.2
    lock_time: float = 0.02
    gravity: tuple[float, float] | None = None
    dt: float = 1.0 / 500.0
    solver_iterations: int = 20
    constraint_correction_rate: float = 500.0 * math.log(1.25)
    tracking_frequency: float = 60.0
    tracking_damping: float = 1.0
    feedforward: bool = True

    def __post_init__(self):
        positive = ("link_density", "link_width", "object_mass", "fingertip_radius", "grip_strength",
                    "slip_tolerance", "dt", "tracking_frequency")
        non_negative = ("link_friction", "object_friction", "squeeze", "joint_damping", "tracking_damping")
        for name in positive:
            _set(self, name, _number(name, getattr(self, name), minimum=0.0, strict=True))
        for name in non_negative:
            _set(self, name, _number(name, getattr(self, name), minimum=0.0, strict=False))
        for name in ("object_moment", "grip_torque"):
            if getattr(self, name) is not None:
                _set(self, name, _number(name, getattr(self, name), minimum=0.0, strict=True))
        # masses far below the arms' (0.8 kg per link) leave the solver a mass ratio it cannot
        # resolve: the object would be thrown about by rounding, not by physics
        for name, least, unit in (("object_mass", MIN_MASS, "kg"), ("link_density", MIN_MASS, "kg/m"),
                                  ("dt", MIN_STEP, "s")):
            if getattr(self, name) < least:
                raise ValueError(f"{name} must be at least {least:g} {unit}, got {brief(getattr(self, name))}")
        rate = _number("constraint_correction_rate", self.constraint_correction_rate)
        if not 0.0 < rate <= MAX_CORRECTION_RATE:
            raise ValueError(f"constraint_correction_rate must be in (0, {MAX_CORRECTION_RATE:g}] per second "
                             f"(pymunk's error_bias = exp(-rate) underflows beyond), got "
                             f"{brief(self.constraint_correction_rate)}")
        _set(self, "constraint_correction_rate", rate)
        lt = _number("lock_time", self.lock_time, minimum=0.0)
        if lt > 1.0:
            raise ValueError(f"lock_time must be at most 1 s, got {brief(self.lock_time)}")
        _set(self, "lock_time", lt)
        if self.dt > 0.05:
            raise ValueError(f"dt must be at most 0.05 s (a physics step, not a control period), got {brief(self.dt)}")
        it = self.solver_iterations
        if isinstance(it, bool) or not isinstance(it, int) or not 1 <= it <= 1000:
            raise ValueError(f"solver_iterations must be an integer from 1 to 1000, got {brief(it)}")
        if not isinstance(self.feedforward, bool):
            raise ValueError(f"feedforward must be True or False, got {brief(self.feedforward)}")
        # torque limit: a number or a tuple of numbers
        tl = self.torque_limit
        if isinstance(tl, (list, tuple)):
            if not 1 <= len(tl) <= 64:
                raise ValueError("torque_limit must be a positive number or a list of 1 to 64 of them "
                                 "(one per joint index)")
            _set(self, "torque_limit", tuple(_number(f"torque_limit[{k}]", v, minimum=0.0, strict=True)
                                             for k, v in enumerate(tl)))
        else:
            _set(self, "torque_limit", _number("torque_limit", tl, minimum=0.0, strict=True))
        if self.joint_limits is not None:
            jl = self.joint_limits
            if not isinstance(jl, (list, tuple)) or len(jl) != 2:
                raise ValueError(f"joint_limits must be None or a pair (low, high) in radians, got {brief(jl)}")
            lo = _number("joint_limits[0]", jl[0])
            hi = _number("joint_limits[1]", jl[1])
            if not lo < hi:
                raise ValueError(f"joint_limits must have low < high, got {brief(jl)}")
            _set(self, "joint_limits", (lo, hi))
        if self.gravity is not None:
            g = self.gravity
            if not isinstance(g, (list, tuple)) or len(g) != 2:
                raise ValueError(f"gravity must be None or a vector (gx, gy) in m/s^2, got {brief(g)}")
            _set(self, "gravity", (_number("gravity[0]", g[0]), _number("gravity[1]", g[1])))

    # ------------------------------------------------------------------ derived
    @property
    def gravity_vector(self) -> tuple[float, float]:
        return (0.0, 0.0) if self.gravity is None else self.gravity  # a tuple once validated

    @property
    def error_bias(self) -> float:
        """pymunk's ``error_bias`` of every constraint: the fraction of its error left after 1 s."""
        return math.exp(-self.constraint_correction_rate)

    @property
    def grip_torque_limit(self) -> float:
        return self.grip_strength * 0.1 if self.grip_torque is None else float(self.grip_torque)

    def box_moment(self, size) -> float:
        """The object's moment: ``object_moment`` or that of a uniform box of ``size``."""
        if self.object_moment is not None:
            return float(self.object_moment)
        w, h = float(size[0]), float(size[1])
        return self.object_mass * (w * w + h * h) / 12.0

    def torque_limits(self, max_joints: int) -> tuple[float, ...]:
        """One torque limit per joint index (``max_joints`` values)."""
        tl = self.torque_limit
        if isinstance(tl, tuple):
            if len(tl) != max_joints:
                raise ValueError(
                    f"torque_limit has {len(tl)} values but the scenario's arms have up to {max_joints} joints"
                )
            return tl
        return (float(tl),) * max_joints

    @classmethod
    def from_task(cls, task) -> PhysicsParams:
        """The parameters a task's ``physics.params`` give (defaults for the rest)."""
        return cls(**dict(task.physics.params))

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _set(obj, name, value) -> None:
    object.__setattr__(obj, name, value)


def _number(name: str, value, *, minimum: float | None = None, strict: bool = False) -> float:
    """A finite number of magnitude at most 1e12 (:func:`vd_env.validation.number`); ``strict``:
    above ``minimum``, else at least it."""
    x = number(value, name, magnitude=1e12)
    if minimum is not None and strict and not x > minimum:
        raise ValueError(f"{name}: must be {'positive' if minimum == 0 else f'above {minimum:g}'}, got {x:g}")
    return number(x, name, minimum=None if strict else minimum)
