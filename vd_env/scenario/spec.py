"""Scenario description: the arms, the task point and the planner settings.

A :class:`Scenario` is a fully resolved, validated description of one cooperative task
(built by :func:`vd_env.scenario.load_scenario` from YAML, or by code).  "Resolved" means
every arm has both its initial joint vector ``q0`` and its grasp offset ``grasp``
(``cX^i`` in the paper, the end-point pose in the task frame): whichever one the user gave,
the other was computed (inverse kinematics, or forward kinematics of ``q0``).

All angles are in radians, lengths in metres, poses are ``[x, y, phi]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

ContactType = Literal["rigid", "point", "relative"]
CONTACT_TYPES: tuple[ContactType, ...] = ("rigid", "point", "relative")
#: Number of force/moment components an arm transmits (``l_i``): rigid 3, point 2.
CONTACT_DOF = {"rigid": 3, "point": 2, "relative": 3}

ProfileType = Literal["bang-bang", "quintic"]
PROFILES: tuple[ProfileType, ...] = ("bang-bang", "quintic")

#: Where the arrival's feed-forward acts (design doc §11; :attr:`Scenario.arrival_feedforward`).
ArrivalFeedforward = Literal["task_point", "arms"]
ARRIVAL_FEEDFORWARD: tuple[ArrivalFeedforward, ...] = ("task_point", "arms")


@dataclass(frozen=True)
class RelativeMotion:
    """A motion of the end point in the task frame, ``cX^i(t)`` (eqs. 19, 23, 38).

    The end point moves from ``start`` to ``end`` (poses in the task frame) during
    ``[t0, t0 + duration]`` and rests at ``start`` before and at ``end`` after.

    ``profile``:
      * ``"bang-bang"``: constant acceleration for the first half, constant deceleration for
        the second (the paper's eq. 38: 0.2 m/s^2 for 1 s, then -0.2 m/s^2 for 1 s, over 0.2 m);
      * ``"quintic"``: minimum-jerk polynomial (zero velocity and acceleration at both ends).
    """

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    t0: float = 0.0
    duration: float = 2.0
    profile: ProfileType = "bang-bang"


@dataclass(frozen=True)
class ArmSpec:
    """One arm: a planar serial chain of revolute joints (one subsystem of the method).

    Attributes:
        name: agent name, e.g. ``"arm_0"``.
        base: pose ``[x, y, angle]`` of the first joint's frame in the world.
        links: link lengths ``L_1 .. L_m`` (m_i = ``len(links)`` joints).
        contact: ``"rigid"`` (eq. 12, l_i = 3), ``"point"`` (force only, l_i = 2) or
            ``"relative"`` (follows ``relative_motion`` in the task frame, eq. 19).
        grasp: end-point pose in the task frame at the start, ``cX^i(0)``.
        q0: initial joint angles (m_i).
        fixed_joints: indices of joints locked at their initial angle (Fig. 6a).
        K: position gain ``K^i`` (diagonal, 3 values), eq. 22.
        B: joint velocity gain ``B^i`` (diagonal, m_i values), eqs. 22-23.
        relative_motion: the prescribed motion, only for ``contact == "relative"``.
        start: ``"coupled"`` (holds the object from t = 0) or ``"free"`` (starts at ``q0`` away
            from the object and may later approach ``grasp`` and join; design doc §12).
        home: the retreat posture (m_i joint angles) a released arm's joint spring pulls it to;
            empty means ``q0``.
    """

    name: str
    base: tuple[float, float, float]
    links: tuple[float, ...]
    contact: ContactType
    grasp: tuple[float, float, float]
    q0: tuple[float, ...]
    fixed_joints: tuple[int, ...] = ()
    K: tuple[float, float, float] = (100.0, 100.0, 100.0)
    B: tuple[float, ...] = ()
    relative_motion: RelativeMotion | None = None
    start: str = "coupled"
    home: tuple[float, ...] = ()

    @property
    def home_posture(self) -> tuple[float, ...]:
        """``home``, or ``q0`` when none was given."""
        return self.home if self.home else self.q0

    @property
    def n_joints(self) -> int:
        return len(self.links)

    @property
    def holds_object(self) -> bool:
        """True for arms that transmit force to the task point (rigid and point contacts)."""
        return self.contact != "relative"


@dataclass(frozen=True)
class Stabilisation:
    """Baumgarte terms added to the transmitted acceleration so closed chains stay shut, when
    the planner runs without its projection (``Planner(projection=False)``, and the physics
    world's plans); the projection replaces them.

    ``Xddot_tr += kp * H (X_des - X^i) + kd * (Xdot_des - A qdot)`` (design doc §7,
    "Constraint drift").  Stiff values keep the end points on the object to ~1e-10 m with
    RK4 at dt = 0.01 s and leave the trajectory itself unchanged.
    """

    kp: float = 400.0
    kd: float = 40.0


@dataclass(frozen=True)
class Singularity:
    """Damped inverse of ``A A^T`` near singular postures.

    With ``s`` the smallest singular value of ``A = H J``, the planner inverts
    ``A A^T + mu^2 I`` with ``mu^2 = damping^2 * (1 - (s / threshold)^2)`` when
    ``s < threshold`` and ``mu = 0`` otherwise, so regular postures are solved exactly.
    """

    threshold: float = 0.02
    damping: float = 0.02


@dataclass(frozen=True)
class Avoidance:
    """Obstacles and the other arms as virtual forces (design doc §13): potentials added to the
    energy function ``H`` and one gyroscopic (workless) force, all zero outside their ranges.

    Each potential is ``U = k/2 (d0 - d)^2`` for a clearance ``d < d0`` (eq. 13.1), a spring
    that is C^1 at ``d0`` and bounded at contact (RK4-stable at the env's 0.05 s step).

    Attributes:
        object_gain, object_range: ``k_o`` (N/m), ``d0_o`` (m) of the box (at the task point,
            its exact outline) against each obstacle disc; its force reaches the object
            through every holding arm's ``tau^i`` as eq. 22's spring does (eq. 13.4).
        link_gain, link_range: ``k_l``, ``d0_l`` of each link's centre line against each
            obstacle disc (eq. 13.6).
        arm_gain, arm_range: ``k_a``, ``d0_a`` of each link against every link of the other arms
            (centre lines, eq. 13.7).
        gyro_gain, gyro_range: ``g_0`` (N s/m) and shell ``d_g`` (m) of the gyroscopic force
            ``F_g = g_0 (1 - d/d_g)^2 sigma J2 pdot_c`` on the task point (eq. 13.9): it turns the
            object around a post without doing work (``sigma``: the short way round).
        link_radius: half the physical thickness of a link (m): clearances are surfaces apart.
        detour_margin: ``m`` (m) of the reference's detour (eq. 13.11): while the straight way to
            the target passes an obstacle disc closer than the box's circumscribed disc plus ``m``,
            the springs pull along the tangent to that circle instead; 0 = no detour.
        arm_null_space: 1 = the arms' potential (eq. 13.7) acts in each holding arm's self-motion
            only (eq. 13.14: projected off its end point's motion, so it never pushes the object
            nor moves its rest pose), 0 = in full.
        energy_tank: with ``arm_null_space``, the energy tank's initial fill as a fraction of the
            energy function ``H + U`` at the episode's first step (design doc eqs. 13.15-13.18):
            the most the self-motion's term may raise ``H + U`` by over the episode.  A step that
            would raise it by more than the tank still holds is taken again with the arms' term in
            full, which is passive, so ``H + U + T`` never rises.  ``None`` = no tank (the term in
            the self-motion unchecked: ``H + U`` may rise); the paper's law only.
    """

    object_gain: float = 3000.0
    object_range: float = 0.015
    link_gain: float = 300.0
    link_range: float = 0.03
    arm_gain: float = 300.0
    arm_range: float = 0.08
    gyro_gain: float = 400.0
    gyro_range: float = 0.15
    link_radius: float = 0.02
    detour_margin: float = 0.03
    arm_null_space: float = 0.0
    energy_tank: float | None = None

    def as_array(self) -> tuple[float, ...]:
        """The kernel's order (:data:`vd_env.planner.obstacles.AVOID_FIELDS`); no energy tank is -1."""
        return (self.object_gain, self.object_range, self.link_gain, self.link_range, self.arm_gain, self.arm_range,
                self.gyro_gain, self.gyro_range, self.link_radius, self.detour_margin,
                self.arm_null_space, -1.0 if self.energy_tank is None else self.energy_tank)


@dataclass(frozen=True)
class Scenario:
    """A cooperative-manipulation scenario: the task point, its target, and the arms.

    Attributes:
        name: scenario name.
        arms: the arms (subsystems), in agent order.
        task_pose: initial task-point pose ``oX^c(0)`` in the world.
        target: target pose ``oX^c*``.
        inertia: diagonal of the task point's virtual inertia ``M_c`` (eq. 17).
        inertia_auto: ``inertia`` (and perhaps the arms' ``B``) was chosen by
            :func:`vd_env.scenario.tuning.tune_inertia` (``inertia: auto`` in YAML).
        object_size: width and height of the box centred on the task point.
        duration: default simulated time (s).
        dt: integration step (s).
        stabilisation: Baumgarte gains for closed-chain drift.
        singularity: damped-inverse settings.
        arrival_time: ``T`` (s): the task point reaches its target at ``T`` along a minimum-jerk
            reference with feed-forward (design doc §11, ``task_point.arrival_time``); ``None``
            = the paper's autonomous dynamics.
        arrival_feedforward: where the arrival's feed-forward ``F_ff`` acts (design doc §11):
            ``"task_point"`` on the task point itself (as released in 0.1.0), so that it is no
            arm's torque and moves the object even when the arms' torques are all zero; or
            ``"arms"``, realised through the holding arms' torques as the target spring is
            (eq. 22), so that it is part of every ``tau^i`` and absolute-mode actions must supply
            it.  The task point's motion is the same either way (to rounding, for rigid grasps).
            ``CarryOnTime``'s task version 3 sets ``"arms"`` (``vd_env.tasks.load.TASK_VERSIONS``).
        avoidance: obstacles and the other arms as virtual forces (:class:`Avoidance`, design
            doc §13, YAML ``avoidance:``); ``None`` = the paper's planner, bit for bit.
    """

    name: str
    arms: tuple[ArmSpec, ...]
    task_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (50.0, 50.0, 50.0)
    object_size: tuple[float, float] = (0.2, 0.2)
    duration: float = 10.0
    dt: float = 0.01
    stabilisation: Stabilisation = field(default_factory=Stabilisation)
    singularity: Singularity = field(default_factory=Singularity)
    inertia_auto: bool = False
    arrival_time: float | None = None
    arrival_feedforward: ArrivalFeedforward = "task_point"
    avoidance: Avoidance | None = None

    @property
    def n_arms(self) -> int:
        return len(self.arms)

    @property
    def max_joints(self) -> int:
        return max(arm.n_joints for arm in self.arms)

    @property
    def arm_names(self) -> tuple[str, ...]:
        return tuple(arm.name for arm in self.arms)

    def with_arms(self, arms: tuple[ArmSpec, ...]) -> Scenario:
        return replace(self, arms=tuple(arms))


#: ``|dt * rate|`` allowed for classical RK4.  Its stability region holds the left half-disc
#: of radius 2.62 (2.785 on the negative real axis); the bound of :func:`stiffest_rate` is a
#: linearisation and the modes interact (the paper's gains measure 21.2 1/s, not 20, and
#: diverge from dt = 0.12-0.13 s), so a margin is kept.
RK4_STABILITY_RADIUS = 2.0


def stiffest_rate(scenario: Scenario) -> tuple[float, str]:
    """The fastest eigenvalue magnitude (1/s) of the linearised virtual dynamics, and the
    config fields that set it (for error messages).

    Three families bound the spectrum (unit joint inertia, eqs. 15-22 and the design note):

    * the closed-chain error obeys ``e'' + kd e' + kp e = 0`` (Baumgarte terms): roots of
      ``s^2 + kd s + kp``, magnitude ``sqrt(kp)`` if complex, ``(kd + sqrt(kd^2 - 4 kp)) / 2``
      if real;
    * joint damping on unit inertia: ``B`` (its task-space image over the effective mass is no
      faster);
    * the task point's spring: ``sqrt(sum_holding K / M_c)`` per axis (the effective mass is at
      least ``M_c``).
    """
    kp, kd = scenario.stabilisation.kp, scenario.stabilisation.kd
    disc = kd * kd - 4.0 * kp
    rates = [(0.5 * (kd + math.sqrt(disc)) if disc >= 0 else math.sqrt(kp),
              f"stabilisation.kp = {kp:g}, stabilisation.kd = {kd:g}")]
    for i, arm in enumerate(scenario.arms):
        rates.append((max(arm.B), f"arms[{i}] ({arm.name}).B = {max(arm.B):g}"))
    if scenario.inertia_auto:
        # an inertia chosen by the tuning is far below the arms' own task-space inertia: use the
        # tuning's linearisation (design doc §10), effective mass M_c + M_a, as it did
        from .tuning import task_space_linearisation  # noqa: PLC0415 (tuning imports this module)

        M_a, D, K = task_space_linearisation(scenario)
        mass = np.asarray(scenario.inertia) + np.diag(M_a)
        for axis in range(3):
            rates.append(
                (
                    math.sqrt(max(K[axis, axis], 0.0) / mass[axis]),
                    f"the linearised task-point stiffness on axis {axis} over M_c + M_a = {mass[axis]:.3g} "
                    "(inertia: auto)",
                )
            )
            rates.append(
                (D[axis, axis] / mass[axis], f"the linearised task-point damping on axis {axis} (inertia: auto)")
            )
        return max(rates, key=lambda r: r[0])
    for axis in range(3):
        k_sum = sum(arm.K[axis] for arm in scenario.arms if arm.holds_object)
        rates.append(
            (
                math.sqrt(k_sum / scenario.inertia[axis]),
                f"the holding arms' K[{axis}] (sum {k_sum:g}) over "
                f"task_point.inertia[{axis}] = {scenario.inertia[axis]:g}",
            )
        )
    return max(rates, key=lambda r: r[0])


def stable_dt(scenario: Scenario) -> float:
    """The largest RK4 step (s) for which every mode of :func:`stiffest_rate` is stable:
    ``RK4_STABILITY_RADIUS / rate`` (0.1 s for the paper's gains: kp = 400, kd = 40).

    A linear estimate: a run far from its target with very stiff springs can still diverge
    through the nonlinear terms, which :class:`~vd_env.planner.PlannerDivergence` reports.
    It counts the Baumgarte terms even though the planner's default projection replaces them,
    so that a scenario runs either way."""
    rate, _ = stiffest_rate(scenario)
    return math.inf if rate == 0 else RK4_STABILITY_RADIUS / rate


def check_times(scenario: Scenario, step: float, step_name: str, source: str, *,
                error: type[Exception] = ValueError) -> None:
    """Refuse a scenario whose arrival time or relative motions are shorter than ``step``, the
    step that integrates them (a minimum-jerk reference over 1e-200 s divides by zero), or
    beyond :data:`~vd_env.validation.MAX_SECONDS`."""
    from ..validation import MAX_SECONDS, seconds

    if scenario.arrival_time is not None:
        seconds(scenario.arrival_time, f"{source}: task_point.arrival_time", at_least=step, step_name=step_name,
                error=error)
    for i, arm in enumerate(scenario.arms):
        motion = arm.relative_motion
        if motion is not None:
            where = f"{source}: arms[{i}] ({arm.name}).relative_motion"
            seconds(motion.duration, f"{where}.duration", at_least=step, step_name=step_name, error=error)
            seconds(motion.t0, f"{where}.t0", at_least=0.0, maximum=MAX_SECONDS, error=error)
