"""Contact physics (pymunk) as a world: the planner's plan meets masses, contacts and limits.

Each of the ``B`` copies is its own :class:`pymunk.Space`, rebuilt from scratch on every
reset (so a copy's future depends only on its reset and its torques: deterministic).

Bodies
    Every link is a dynamic rod (mass ``link_density * L``, moment ``m L^2 / 12``) with its
    body origin at the link's centre and its local x axis along the link, so the body angle
    *is* the planner's absolute link angle ``theta_k``.  Pivot joints join consecutive links
    and the first link to a static base body at the arm's base pose; the measured joint
    angles are ``q_k = angle_k - angle_{k-1}`` and ``q_1 = angle_1 - base angle``.  An arm's
    links never collide with each other (one shape-filter group per arm); different arms
    collide with each other and with the object, except the grasping end link with the
    object.  The object is a dynamic box of ``scenario.object_size`` centred on the task point.
    Joint damping is a passive torque ``-c qd`` in each joint (outside the actuator limit);
    locked joints are gear joints (ratio 1) holding their angle: at once for joints inactive
    at reset, after a brake has stopped them over ``lock_time`` for joints that fail while
    they move (``lock_joints``); optional joint limits are rotary limits.  Every constraint
    corrects its drift at ``constraint_correction_rate`` (a rate per second, the same at any
    ``dt``).

Grasps (:mod:`vd_env.worlds.pymunk.grasps`)
    rigid (weld: pivot + gear), point (pivot), relative (groove along the face with a light
    slider pivoted to the fingertip), friction (fingertip circle, Coulomb friction, no
    joint), by the scenario's contact or the constructor's ``grasp_types`` override; the
    first three break (their constraints are removed) when their constraint force
    (impulse / dt) exceeds ``grip_strength`` (or a weld's moment ``grip_torque``).

Control law (each control period ``T`` of a copy)
    1. Measure ``q, qd`` (link bodies) and the object pose and velocity; write them into the
       planner state (the measured object pose is the task point ``X_c``).
    2. Run the planner over ``T`` with the environment's torque exactly as the virtual
       world does (``torque_extra=torque, planner_torque=planner_torque``), keeping every
       planner step as a knot ``(q, qd, X_c, Xdot_c)``.  Cubic Hermite interpolation of the
       knots gives the reference ``q_ref(t), qd_ref(t), qdd_ref(t)`` and the reference
       object motion ``X_ref(t)``.
    3. At every physics substep (``params.dt``), per joint, computed torque::

           a   = qdd_ref + omega^2 (q_ref - q) + 2 zeta omega (qd_ref - qd)
           tau = ID_arm(q, qd, a, gravity; end wrench lam_ff) + c qd_ref

       ``ID_arm`` is the arm's own rigid-body inverse dynamics (recursive Newton-Euler of the
       rods), ``lam_ff`` the wrench the arm should apply on the object: the minimum-norm
       share ``G^T (G G^T)^-1 [m_o (a_ref - g); I_o alpha_ref]`` of the reference object's
       inverse dynamics over the holding grasps (grasp map ``G``; rigid grasps give force and
       moment, point and friction grasps force only), plus for friction grasps the internal
       squeeze ``(I - G^+ G) s``, ``s`` = ``squeeze`` newtons along each fingertip's inward
       face normal.  ``c`` is the joint damping (compensated), ``omega, zeta`` the
       ``tracking_frequency`` and ``tracking_damping``.  ``tau`` is zero at locked joints,
       clipped to ``torque_limit`` and applied as ``+tau_k`` on link k and ``-tau_k`` on
       link k-1 (the base is static), set on the bodies before every substep.  Gains: the
       arm's own mass matrix scales the PD term, so every joint's error obeys
       ``e'' + 2 zeta omega e' + omega^2 e = 0`` for the arm alone (omega dt = 0.12 at the
       defaults; the closed chain only adds inertia).

Time alignment
    pymunk's step moves the positions with the previous velocities, then updates the
    velocities: after a step the body angles lag the body velocities by half a step.  The
    reference is sampled accordingly (angle at ``t - dt/2``, velocity at ``t``, acceleration
    and feed-forward at ``t + dt/2`` for the substep starting at ``t``), and the measured
    state is reported at the node: ``q = (angle_k - angle_{k-1}) + dt/2 qd`` and likewise
    the object pose.  Without this the physics lags the virtual world by ``v dt / 2``.

Measured quantities in :meth:`PymunkWorld.snapshot`: ``q, qd`` from the link bodies as
above; ``task_pose, task_vel`` the object's; ``lam``, ``tau``, ``end_pose``,
``constraint_error`` and ``energy`` are the planner's (:meth:`Planner.sense`) evaluated at
the measured state; ``grasp_ok`` is False once an arm's grasp broke (or a friction grasp
slipped off); ``grip_load`` is the largest load over the last control period as a fraction
of the grasp's strength (constraint force / ``grip_strength``, or for friction grasps the
friction use ``|f_t| / (mu f_n)`` at the end of the period); ``failed`` latches when any
grasp is lost or the object is beyond every arm's reach.  What happened and when is in
``world.events[b]`` (dicts with ``t``, ``arm``, ``kind`` = "break" / "slip" / "lost",
``load``).  ``world.external_wrench`` (B, 3) applies a force and moment to each object at
every substep (disturbances); ``world.applied_torque`` holds the last actuator torques.

Under a slowly varying external load the grasp force carries a small sawtooth at the
control period (the plan is made without knowledge of the load and the tracking error
grows until the next replanning): about +10 % of the load with a 0.05 s period, +0.3 %
when replanning every physics step.

Substeps in compiled code
    A control period's substeps run in one numba call (:mod:`.period`), which calls
    Chipmunk's C functions through their cffi addresses (:mod:`.native`): read the link
    bodies, compute the tracker's torques, set them, step the space, read the grasps'
    impulses, with no Python call per substep; the same call then measures the copy (the
    object's pose through pymunk's batch reader, :class:`.native.BodyReader`).  A grasp that
    breaks returns to Python (its constraints are removed and the event logged) and the call
    goes on from the next substep; while a push acts its force is set from Python before each
    substep (a ``cpVect`` argument is not portable).  There is no second path in the package: the same
    substeps as a Python loop are the tests' oracle (``tests/oracles/pymunk_loop.py``), and the
    two give the same trajectories bit for bit (``tests/test_physics_compiled.py``).  A pymunk
    whose internals differ (:func:`.native.available` is False) is refused when the world is
    built, naming the pymunk release this world is written for.

Speed: ``vd-env bench --suite physics`` (the world against a bare pymunk loop over the same
space) and ``--suite peers`` (the PettingZoo env on ``CarryPhysics`` against gym-pusht).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, cast

import numpy as np
import pymunk

from ...entry import Bound
from ...kinematics import joint_positions
from ...planner import COUPLED, TANK_UNFILLED, Planner, PlannerState
from ...scenario import Scenario
from ...validation import MAX_PHYSICS_SUBSTEPS
from ..base import World
from ..virtual import substeps_for
from . import control, native, period
from .grasps import CAT_ALL, CAT_LINK, CAT_OBJECT, GRASP_TYPES, Grasp, friction_load, make_grasp
from .params import PhysicsParams
from .plan import APPROACH, NOT_FINITE, plan_period, plan_period_packed

if TYPE_CHECKING:
    from ...planner.planner import Law
    from ...tasks.spec import TaskSpec

#: collision category of static obstacles: they hit everything, grasping end links included
CAT_OBSTACLE = 0b1000


@dataclass
class _Copy:
    """One copy's space and bookkeeping."""

    space: pymunk.Space
    bases: list
    links: list                 # all link bodies, arms in order
    arm_links: list             # per arm, its link bodies
    obj: pymunk.Body
    obj_shape: pymunk.Shape
    grasps: list
    ptrs: _Pointers                             # the compiled substeps' C pointers
    locks: dict = field(default_factory=dict)   # (arm, joint) -> its gear, or its brake's motor
    brakes: dict = field(default_factory=dict)  # (arm, joint) -> _Brake, while it stops the joint
    lost: bool = False


@dataclass
class _Brake:
    """A failing joint's brake while it stops the joint (``PhysicsParams.lock_time``): a
    motor holding the joint's speed on a ramp from its speed at the lock down to zero over
    ``steps`` substeps (a constant deceleration); a gear then holds the joint where it stopped."""

    motor: pymunk.SimpleMotor
    speed: float       # the joint's relative angular velocity at the lock (rad/s)
    steps: int         # substeps of the ramp
    done: int = 0      # substeps taken

    def set_rate(self) -> None:
        """The joint's speed at the end of the coming substep (pymunk's motor drives
        ``w_b - w_a`` to ``-rate``)."""
        self.motor.rate = -self.speed * (1.0 - (self.done + 1) / self.steps)


@dataclass
class _Pointers:
    """One copy's C pointers for :mod:`.period`: its space, link bodies and object, and the
    grasp tables (built on first use, dropped when a grasp is made or removed)."""

    space: int
    links: np.ndarray
    obj: int
    cons: np.ndarray | None = None
    inv: np.ndarray | None = None


#: The parameters of a world built without ``params`` (frozen: one instance serves every world).
DEFAULT_PARAMS = PhysicsParams()

#: A joining arm's grasp is made once its physical end point is this close to it (m, rad, m/s).
JOIN_TOLERANCE = (0.002, 0.01, 0.02)
#: Its constraints correct their error no faster than this (m/s, rad/s): pymunk's ``max_bias``.
JOIN_MAX_BIAS = 0.02


@dataclass
class _History:
    """How one copy's space came to be since its reset: built from ``task_pose``, ``q``,
    ``active`` and ``obstacles``, then ``periods`` in order: a control period's inputs to
    :meth:`PymunkWorld._run_copy` (ref_q, ref_qd, ref_qdd, ref_lam, active, wrench), a
    joint lock ``(arm, joint)``, or a coupling event ``("join" | "release", arm)`` (design doc §12)."""

    task_pose: np.ndarray
    q: np.ndarray
    active: np.ndarray
    obstacles: list
    periods: list = field(default_factory=list)


def _resolve_grasp_types(scenario: Scenario, grasp_types) -> tuple[str, ...]:
    if grasp_types is None:
        return tuple(a.contact for a in scenario.arms)
    kinds = list(grasp_types)
    if len(kinds) != scenario.n_arms:
        raise ValueError(f"grasp_types must have one entry per arm ({scenario.n_arms}), got {len(kinds)}")
    out = []
    for arm, kind in zip(scenario.arms, kinds, strict=True):
        kind = arm.contact if kind is None else kind
        if kind not in GRASP_TYPES:
            raise ValueError(
                f"grasp_types: {arm.name}: unknown grasp type {kind!r}; expected one of {', '.join(GRASP_TYPES)}"
            )
        if (kind == "relative") != (arm.contact == "relative"):
            raise ValueError(
                f"grasp_types: {arm.name} has contact {arm.contact!r} in the scenario and cannot be {kind!r}: "
                "only relative arms may (and must) have relative grasps"
            )
        out.append(kind)
    return tuple(out)


def _require_native() -> None:
    """Refuse a pymunk whose internals the compiled substeps cannot reach (:mod:`.native`)."""
    if not native.available():
        raise RuntimeError(f"the pymunk world reaches Chipmunk through pymunk 7's cffi library, which pymunk "
                           f"{pymunk.version} does not expose alike; install pymunk 7: pip install 'pymunk>=7.0'")


class PymunkWorld(World):
    """``B`` copies of a scenario in pymunk contact physics, driven by the planner's plan.

    Args:
        scenario: the scenario.
        batch_size: number of copies ``B``.
        control_period: seconds per :meth:`step`; a whole multiple of ``params.dt`` and of
            ``planner_dt``.
        params: the physical parameters (:class:`~vd_env.worlds.pymunk.params.PhysicsParams`).
        planner_dt: the planner's RK4 step (its knots); default ``scenario.dt``.
        law: passed to :class:`~vd_env.planner.Planner`.
        grasp_types: optional per-arm physical grasp, overriding the scenario's contact
            (``None`` entries keep it): ``"rigid"``, ``"point"`` or ``"friction"`` for
            holding arms; relative arms stay ``"relative"``.  The planner still plans with
            the scenario's contact.
        num_threads: ceiling on the planner kernels' threads (:mod:`vd_env.threads`).
    """

    name = "pymunk"
    has_bodies = True
    #: one copy is a pymunk space with a body, shape and joints per link (measured as resident
    #: memory over 64 and 512 copies of CarryPhysics: ~140 KB), rounded up
    copy_bytes_fixed = 65536.0
    copy_bytes_per_joint = 8192.0
    #: every copy's object can be pushed (set in ``__init__``)
    external_wrench: np.ndarray

    @classmethod
    def check_task(cls, task: TaskSpec, *, own: bool) -> None:
        """The task's ``physics.params`` (every task's, as ``world="pymunk"`` may run any) and
        ``physics.grasp_types``; for a pymunk task also that its control period is a whole number
        of physics steps."""
        try:  # PhysicsParams' own messages
            params = PhysicsParams.from_task(task)
            params.torque_limits(task.scenario.max_joints)  # one per joint index, if a list
        except (TypeError, ValueError) as exc:
            text = str(exc)
            raise ValueError(f"physics.params: {text if len(text) <= 300 else text[:297] + '...'}") from None
        if task.physics.grasp_types is not None:
            try:
                _resolve_grasp_types(task.scenario, task.physics.grasp_types)
            except ValueError as exc:
                raise ValueError(f"physics.{exc}") from None
        if own:
            try:
                substeps_for(task.timing.control_period, params.dt, step_name="physics.params.dt",
                             limit=MAX_PHYSICS_SUBSTEPS)
            except ValueError as exc:
                raise ValueError(f"timing.{exc}") from None

    @classmethod
    def task_options(cls, task: TaskSpec) -> dict:
        """``params`` and ``grasp_types`` from the task's ``physics`` section."""
        return {"params": PhysicsParams.from_task(task), "grasp_types": task.physics.grasp_types}

    def __init__(self, scenario: Scenario, batch_size: int, control_period: float, *,
                 params: PhysicsParams = DEFAULT_PARAMS, planner_dt: float | None = None, law: str = "paper",
                 grasp_types: Sequence[str | None] | None = None,
                 num_threads: int | None = None):
        super().__init__(scenario, batch_size, control_period)
        _require_native()
        if not isinstance(params, PhysicsParams):
            raise TypeError(f"params must be a PhysicsParams, got {type(params).__name__}")
        self.params = params
        self.planner_dt = float(scenario.dt if planner_dt is None else planner_dt)
        self.planner_steps = substeps_for(self.control_period, self.planner_dt)
        self.substeps = substeps_for(self.control_period, params.dt, step_name="params.dt",
                                     limit=MAX_PHYSICS_SUBSTEPS)
        self.dt = self.control_period / self.substeps
        #: pymunk's error_bias: the fraction of a constraint's position error left after 1 s
        self._error_bias = params.error_bias
        self.grasp_types = _resolve_grasp_types(scenario, grasp_types)
        # no closed-chain projection: this planner restarts from the measured state every
        # step, so nothing drifts, and snapping its knots onto the object would hide a slip
        # law: a task's string; the Planner refuses one it does not know, naming the laws
        self.planner = Planner(scenario, law=cast("Law", law), dt=self.planner_dt, projection=False,
                               num_threads=num_threads)
        B, n, M = self.batch_size, self.n_arms, self.max_joints
        sc = scenario

        # ---- constant per-arm arrays for the compiled controller
        self._n_joints = np.array([a.n_joints for a in sc.arms], dtype=np.int64)
        self._offsets = np.concatenate([[0], np.cumsum(self._n_joints)[:-1]]).astype(np.int64)
        self._links = np.zeros((n, M))
        for i, a in enumerate(sc.arms):
            self._links[i, : a.n_joints] = a.links
        self._mass = params.link_density * self._links
        self._moment = self._mass * self._links**2 / 12.0
        self._base_angle = np.array([a.base[2] for a in sc.arms], dtype=float)
        self._grasp = np.array([a.grasp for a in sc.arms], dtype=float)
        self._limit = np.broadcast_to(np.array(params.torque_limits(M)), (n, M)).copy()
        self._gravity = np.array(params.gravity_vector, dtype=float)
        self._obj_mass = params.object_mass
        self._obj_moment = params.box_moment(sc.object_size)
        self._grip_torque = params.grip_torque_limit
        self._reach = np.array([float(np.sum(np.abs(a.links))) for a in sc.arms])
        self._half_diag = 0.5 * math.hypot(*sc.object_size)

        # ---- state
        self.state: PlannerState = self.planner.initial_state(B)   # the *measured* state
        self._plan = self.state.copy()                               # planner scratch
        self._initial_mode = self.state.mode[0].copy()  # arms that start free have no grasp yet
        P, S = self.planner_steps, self.substeps
        self._knot_q = np.zeros((B, P + 1, n, M))
        self._knot_qd = np.zeros((B, P + 1, n, M))
        self._knot_X = np.zeros((B, P + 1, 3))
        self._knot_V = np.zeros((B, P + 1, 3))
        self._ref_q = np.zeros((B, S, n, M))
        self._ref_qd = np.zeros((B, S, n, M))
        self._ref_qdd = np.zeros((B, S, n, M))
        self._ref_lam = np.zeros((B, S, n, 3))
        self._plan_kernel: Bound | None = None  # built at the first step (_planning)
        self._native: tuple[Bound, Bound] | None = None  # the period and measure kernels (_kernels)
        self._reader: native.BodyReader | None = None
        self._joint_torque = np.zeros((n, M))
        # scratch of the compiled substeps (every copy has L link bodies) and each copy's object
        # as last read (x, y, angle, vx, vy, w)
        L = int(self._n_joints.sum())
        self._sub_scratch = (np.empty(2 * L), np.zeros(L), np.arange(L), np.empty((6, M)))
        self._obj_raw = np.zeros((B, 6))
        # each period's share codes and squeeze forces of the holding grasps (control.reference_period)
        self._share = np.zeros((B, n), dtype=np.int64)
        self._squeeze = np.zeros((B, n, 2))
        # per-period scratch of the compiled substeps' grasp tables (every copy has n grasps)
        self._g_holding = np.zeros(n, dtype=bool)
        self._g_load = np.zeros(n)
        self._g_peak = np.zeros(n)
        self._g_broke = np.zeros(n, dtype=bool)
        # the object-lost test: each arm's base and its reach plus the box's half diagonal
        self._lost_bases = [(float(a.base[0]), float(a.base[1]), float(r) + self._half_diag)
                            for a, r in zip(sc.arms, self._reach, strict=True)]
        #: external wrench (fx, fy, torque) on each copy's object, world frame, applied at
        #: its centre at every substep (disturbances, tests); zero by default
        self.external_wrench = np.zeros((B, 3))
        #: joint torques applied at the last substep (B, n, M)
        self.applied_torque = np.zeros((B, n, M))
        #: per copy, what happened: dicts with t, arm, kind ("break", "slip", "lost"), load
        self.events: list[list[dict]] = [[] for _ in range(B)]
        self._failed = np.zeros(B, dtype=bool)
        self._copies: list[_Copy | None] = [None] * B
        #: per copy, how its space came to be (see :meth:`__getstate__`)
        self._history: list[_History | None] = [None] * B
        #: per copy, static obstacles (polygons, world frame, (p, 2) each) built into the
        #: space at its next reset (:meth:`set_obstacles`); the planner knows nothing of them
        self.obstacles_per_copy: list[list[np.ndarray]] = [[] for _ in range(B)]
        # build every copy at the scenario's initial state
        init = self.planner.initial_state(B)
        self.reset(np.arange(B), task_pose=init.task_pose, q=init.q, target=init.target, active=init.active,
                   rng=None)

    # ------------------------------------------------------------------ building
    def set_obstacles(self, index, obstacles: Sequence[Sequence[np.ndarray]]) -> None:
        """Static convex polygons (world frame) for the copies ``index``, built at their next
        :meth:`reset`.  They collide with the links and the object."""
        for b, polys in zip(np.atleast_1d(index), obstacles, strict=True):
            self.obstacles_per_copy[int(b)] = [np.asarray(poly, dtype=float).reshape(-1, 2) for poly in polys]
        self.planner.set_obstacles(index, obstacles)  # issue 21: seen where the scenario has avoidance

    def contact_points(self, b: int) -> np.ndarray:
        """World positions (c, 2) of copy ``b``'s current contacts on the object and the arms
        (for drawing)."""
        cp = self._copy(b)
        pts: list = []

        def collect(arbiter):
            for c in arbiter.contact_point_set.points:
                pts.append((c.point_a.x, c.point_a.y))

        cp.obj.each_arbiter(collect)
        for body in cp.links:
            body.each_arbiter(collect)
        return np.array(pts, dtype=float).reshape(-1, 2)

    def _build(self, task_pose, q, active, obstacles=()) -> _Copy:
        sc, p = self.scenario, self.params
        space = pymunk.Space()
        space.iterations = p.solver_iterations
        space.gravity = p.gravity_vector
        radius = 0.5 * p.link_width
        for poly in obstacles:
            shape = pymunk.Poly(space.static_body, [(float(v[0]), float(v[1])) for v in poly])
            shape.friction = p.object_friction
            shape.filter = pymunk.ShapeFilter(categories=CAT_OBSTACLE, mask=CAT_ALL)
            space.add(shape)

        obj = pymunk.Body(p.object_mass, self._obj_moment)
        obj.position = (float(task_pose[0]), float(task_pose[1]))
        obj.angle = float(task_pose[2])
        width, height = sc.object_size
        box = pymunk.Poly.create_box(obj, (width, height))
        box.friction = p.object_friction
        box.filter = pymunk.ShapeFilter(categories=CAT_OBJECT, mask=CAT_ALL)
        space.add(obj, box)

        bases, links, arm_links, grasps = [], [], [], []
        for i, arm in enumerate(sc.arms):
            m = arm.n_joints
            qi = np.asarray(q[i, :m], dtype=float)
            pts = joint_positions(arm.base, np.asarray(arm.links, dtype=float), qi)
            theta = arm.base[2] + np.cumsum(qi)
            base = pymunk.Body(body_type=pymunk.Body.STATIC)
            base.position = (float(arm.base[0]), float(arm.base[1]))
            base.angle = float(arm.base[2])
            space.add(base)
            bases.append(base)
            group = i + 1
            chain = []
            prev, prev_anchor = base, (0.0, 0.0)
            for k in range(m):
                L = float(arm.links[k])
                mass = p.link_density * L
                body = pymunk.Body(mass, mass * L * L / 12.0)
                body.position = (float(0.5 * (pts[k, 0] + pts[k + 1, 0])), float(0.5 * (pts[k, 1] + pts[k + 1, 1])))
                body.angle = float(theta[k])
                seg = pymunk.Segment(body, (-0.5 * L, 0.0), (0.5 * L, 0.0), radius)
                seg.friction = p.link_friction
                is_end = k == m - 1
                mask = CAT_ALL & ~CAT_OBJECT if is_end else CAT_ALL
                seg.filter = pymunk.ShapeFilter(group=group, categories=CAT_LINK, mask=mask)
                space.add(body, seg)
                pivot = pymunk.PivotJoint(prev, body, prev_anchor, (-0.5 * L, 0.0))
                pivot.collide_bodies = False
                space.add(pivot)
                if p.joint_limits is not None:
                    space.add(pymunk.RotaryLimitJoint(prev, body, p.joint_limits[0], p.joint_limits[1]))
                chain.append(body)
                links.append(body)
                prev, prev_anchor = body, (0.5 * L, 0.0)
            arm_links.append(chain)
            if self._initial_mode[i] != COUPLED:  # a free arm: its grasp is made when it joins (§12)
                grasps.append(Grasp(arm=i, kind=self.grasp_types[i]))
                continue
            grasps.append(make_grasp(
                space, i, self.grasp_types[i], obj, chain[-1], float(arm.links[-1]), arm.grasp, sc.object_size,
                relative_motion=arm.relative_motion, fingertip_radius=p.fingertip_radius, group=group,
            ))
        ptrs = _Pointers(native.space_pointer(space), np.array([native.body_pointer(body) for body in links],
                                                               dtype=np.uint64), native.body_pointer(obj))
        cp = _Copy(space=space, bases=bases, links=links, arm_links=arm_links, obj=obj, obj_shape=box, grasps=grasps,
                   ptrs=ptrs)
        for i, arm in enumerate(sc.arms):
            for k in range(arm.n_joints):
                if active[i, k] <= 0:
                    self._lock(cp, i, k, brake=False)  # at rest: held at once
        for con in space.constraints:
            con.error_bias = self._error_bias
        return cp

    def _grasp_tables(self, cp: _Copy) -> _Pointers:
        """The copy's pointers with its grasp tables (see :mod:`.period`) up to date."""
        ptrs = cp.ptrs
        if ptrs.cons is None:
            native.prepare(cp.space)  # a relative grasp's slider may have joined the bodies
            G = len(cp.grasps)
            cons, inv = np.zeros((G, 2), dtype=np.uint64), np.zeros((G, 2))
            inv_f, inv_t = 1.0 / (self.dt * self.params.grip_strength), 1.0 / (self.dt * self._grip_torque)
            for r, g in enumerate(cp.grasps):
                if not g.constraints:
                    continue
                cons[r, 0], inv[r, 0] = native.constraint_pointer(g.constraints[0]), inv_f
                if g.kind in ("rigid", "relative"):  # the weld's gear (a moment) or the slider's pivot
                    cons[r, 1] = native.constraint_pointer(g.constraints[1])
                    inv[r, 1] = inv_t if g.kind == "rigid" else inv_f
            ptrs.cons, ptrs.inv = cons, inv
        return ptrs

    def _couple(self, cp: _Copy, i: int) -> None:
        """Make arm ``i``'s grasp in ``cp`` (it joins): the weld or pin at its grasp point, the
        weld's angle the grasp's; its constraints pull in the arrival's last millimetres."""
        arm = self.scenario.arms[i]
        g = make_grasp(cp.space, i, self.grasp_types[i], cp.obj, cp.arm_links[i][-1], float(arm.links[-1]), arm.grasp,
                       self.scenario.object_size, relative_motion=arm.relative_motion,
                       fingertip_radius=self.params.fingertip_radius, group=i + 1)
        if g.kind == "rigid":
            g.constraints[1].phase = float(arm.grasp[2])
        for con in g.constraints:
            con.error_bias = self._error_bias
            con.max_bias = JOIN_MAX_BIAS  # close the last millimetres gently, not in one substep
        cp.grasps[i] = g
        cp.ptrs.cons = None  # the grasp tables are rebuilt before the next substeps

    def _uncouple(self, cp: _Copy, i: int) -> None:
        """Remove arm ``i``'s grasp from ``cp`` (it leaves); unlike a break, not a failure."""
        g = cp.grasps[i]
        for c in g.constraints:
            if c in cp.space.constraints:
                cp.space.remove(c)
        if g.fingertip is not None and g.fingertip in cp.space.shapes:
            cp.space.remove(g.fingertip)
        cp.grasps[i] = Grasp(arm=i, kind=g.kind, ok=g.ok)
        cp.ptrs.cons = None

    def coupling(self) -> np.ndarray:
        return self.state.mode.copy()

    def release(self, mask) -> None:
        done = self.planner.release(self.state, mask)
        for b, i in zip(*np.nonzero(done), strict=True):
            self._uncouple(self._copy(b), int(i))
            self._record(b).periods.append(("release", int(i)))

    def approach(self, mask) -> None:
        self.planner.approach(self.state, mask)

    def _lock(self, cp: _Copy, i: int, k: int, *, brake: bool) -> None:
        """Lock arm ``i``'s joint ``k`` in ``cp``: held by a gear at once, or with ``brake``
        (a joint failing while it moves) first stopped over ``params.lock_time`` by a brake.

        A gear on a moving joint stops it within one physics step: an impact, whose impulse
        the grasps carry in that step and read as a force of impulse / dt, so the same lock
        loads them about 1 / dt (seed 1 of CarryJointFailure: arm 0's weld at 1.2 of its grip
        at dt = 1/500, 2.3 at 1/1000, 21 at 1e-4; braked, 0.46, 0.51, 0.56).  A brake with a
        stopping time spreads the impulse over that time at any dt, and the physics stays
        continuous: the state the planner measures next is what the bodies do (right after a
        gear the bodies have not felt its impulse yet, and the plan made from them pulled
        against the welds)."""
        if (i, k) in cp.locks:
            return
        a = cp.bases[i] if k == 0 else cp.arm_links[i][k - 1]
        b = cp.arm_links[i][k]
        speed = b.angular_velocity - a.angular_velocity
        steps = int(round(self.params.lock_time / self.dt))
        if brake and steps > 0 and speed != 0.0:
            motor = pymunk.SimpleMotor(a, b, -speed)
            motor.collide_bodies = False
            cp.space.add(motor)
            cp.locks[(i, k)] = motor
            cp.brakes[(i, k)] = _Brake(motor, speed, steps)
            return
        self._hold(cp, i, k)

    def _hold(self, cp: _Copy, i: int, k: int) -> None:
        """A gear holding arm ``i``'s joint ``k`` at its present angle."""
        a = cp.bases[i] if k == 0 else cp.arm_links[i][k - 1]
        b = cp.arm_links[i][k]
        gear = pymunk.GearJoint(a, b, b.angle - a.angle, 1.0)
        gear.collide_bodies = False
        gear.error_bias = self._error_bias
        cp.space.add(gear)
        cp.locks[(i, k)] = gear

    @staticmethod
    def _brake_rates(cp: _Copy) -> None:
        """Set every braking joint's speed for the coming substep."""
        for br in cp.brakes.values():
            br.set_rate()

    def _brakes_stepped(self, cp: _Copy) -> None:
        """After a substep: a brake whose ramp is done gives way to a gear."""
        for key, br in list(cp.brakes.items()):
            br.done += 1
            if br.done >= br.steps:
                cp.space.remove(br.motor)
                del cp.brakes[key], cp.locks[key]
                self._hold(cp, *key)

    # ------------------------------------------------------------------ measuring
    def _measure(self, b: int) -> None:
        """Write copy b's measured state (body angles and velocities) into ``self.state``.

        pymunk moves positions with the previous step's velocity before it updates the
        velocities, so after a step the body angles and positions lag the velocities by half a
        step; advancing them by half a step gives a second-order estimate of the state at time t
        (what the planner's state means, and what the virtual world reports)."""
        ptrs = self._copy(b).ptrs
        self._kernels()[1](b, ptrs.links, ptrs.obj)  # period.measure

    def _end_point(self, cp: _Copy, i: int):
        body = cp.arm_links[i][-1]
        L = float(self.scenario.arms[i].links[-1])
        return body.local_to_world((0.5 * L, 0.0))

    def _check_grasps(self, b: int) -> None:
        """End-of-period checks: friction slip, friction load, object lost."""
        cp = self._copy(b)
        t = float(self.state.t[b])
        for g in cp.grasps:
            if g.kind != "friction" or not g.ok or g.fingertip is None:
                continue
            load, touching = friction_load(g, cp.obj_shape, self.params.object_friction)
            g.load = load
            g.peak = load
            want = cp.obj.local_to_world(tuple(self._grasp[g.arm, :2]))
            tip = self._end_point(cp, g.arm)
            dist = math.hypot(tip.x - want.x, tip.y - want.y)
            if dist > self.params.slip_tolerance:
                g.ok = False
                self.events[b].append({"t": t, "arm": g.arm, "kind": "slip", "load": load, "distance": dist})
        if not cp.lost:
            px, py = self._obj_raw[b, :2].tolist()  # the object's position as measured after the period
            far = True
            for bx, by, reach in self._lost_bases:
                if math.hypot(px - bx, py - by) <= reach:
                    far = False
                    break
            if far or not (math.isfinite(px) and math.isfinite(py)):
                cp.lost = True
                self.events[b].append({"t": t, "arm": -1, "kind": "lost", "load": 0.0})
        if cp.lost or not all(g.ok for g in cp.grasps):
            self._failed[b] = True

    # ------------------------------------------------------------------ World API
    def reset(self, index, *, task_pose, q, target, active, rng=None) -> None:
        index = np.atleast_1d(np.asarray(index, dtype=np.int64))
        task_pose = np.asarray(task_pose, dtype=float).reshape(len(index), 3)
        q = np.asarray(q, dtype=float).reshape(len(index), self.n_arms, self.max_joints)
        target = np.asarray(target, dtype=float).reshape(len(index), 3)
        active = np.asarray(active, dtype=float).reshape(len(index), self.n_arms, self.max_joints)
        s = self.state
        for r, b in enumerate(index):
            b = int(b)
            old = self._copies[b]
            self._copies[b] = self._build(task_pose[r], q[r], active[r], self.obstacles_per_copy[b])
            self._history[b] = _History(task_pose[r].copy(), q[r].copy(), active[r].copy(),
                                        [poly.copy() for poly in self.obstacles_per_copy[b]])
            del old
            s.t[b] = 0.0
            s.target[b] = target[r]
            s.start[b] = task_pose[r]   # the arrival reference's X_0 (design doc §11)
            s.active[b] = active[r]
            s.mode[b] = self._initial_mode
            s.tank[b] = TANK_UNFILLED
            self.events[b] = []
            self._failed[b] = False
            self.external_wrench[b] = 0.0
            self.applied_torque[b] = 0.0
            self._measure(b)

    def step(self, torque, *, planner_torque: bool) -> None:
        torque = np.asarray(torque, dtype=float)
        if torque.shape != self.state.q.shape or not torque.flags.c_contiguous:
            torque = np.ascontiguousarray(np.broadcast_to(torque, self.state.q.shape))
        B, P, S = self.batch_size, self.planner_steps, self.substeps
        s, plan = self.state, self._plan
        share, squeeze = self._share, self._squeeze
        share[:] = control.SHARE_NONE
        squeeze[:] = 0.0
        modes = s.mode.tolist()
        all_coupled = True  # nobody can join (the common case)
        for b, (cp, mode) in enumerate(zip(self._built(), modes, strict=True)):
            all_coupled = all_coupled and mode.count(COUPLED) == len(mode)
            for g in cp.grasps:
                if not g.ok or mode[g.arm] != COUPLED:  # a free arm only tracks its own motion
                    continue
                if g.kind == "rigid":
                    share[b, g.arm] = control.SHARE_RIGID
                elif g.kind in ("point", "friction"):
                    share[b, g.arm] = control.SHARE_POINT
                if g.kind == "friction":
                    squeeze[b, g.arm] = (self.params.squeeze * g.normal[0], self.params.squeeze * g.normal[1])
        # fresh arrays every period: a one-copy world records them in its history as they are
        n, M = self.n_arms, self.max_joints
        shape = (B, S, n, M)
        self._ref_q, self._ref_qd, self._ref_qdd = np.empty(shape), np.empty(shape), np.empty(shape)
        self._ref_lam = np.empty((B, S, n, 3))
        weight = 1.0 if planner_torque else 0.0
        # 1-2. plan from the measured state, keeping every planner step as a knot, and the reference
        status = self._planning()(self._ref_q, self._ref_qd, self._ref_qdd, self._ref_lam, torque, weight)
        if status == NOT_FINITE:  # checked before anything moved
            raise ValueError("torque contains NaN or inf")
        if status == APPROACH:
            # an arm approaches its grasp: it joins between planner steps (Planner.step), the same kernels
            plan.assign(slice(None), s)
            self._knot_q[:, 0], self._knot_qd[:, 0] = plan.q, plan.qd
            self._knot_X[:, 0], self._knot_V[:, 0] = plan.task_pose, plan.task_vel
            for k in range(P):
                self.planner.step(plan, 1, torque_extra=torque, planner_torque=bool(planner_torque))
                self._knot_q[:, k + 1], self._knot_qd[:, k + 1] = plan.q, plan.qd
                self._knot_X[:, k + 1], self._knot_V[:, k + 1] = plan.task_pose, plan.task_vel
            s.tank[:] = plan.tank  # the planner's energy tank carries on from period to period (eq. 13.16)
            control.reference_period(
                self._knot_q, self._knot_qd, self._knot_X, self._knot_V, self.planner_dt, self.dt, S, share,
                self._grasp, squeeze, self._obj_mass, self._obj_moment, self._gravity, self.params.feedforward,
                self._ref_q, self._ref_qd, self._ref_qdd, self._ref_lam,
            )
        # 3. physics substeps, copy by copy
        if all_coupled:
            any_joined = [False] * B
        else:
            joined = (plan.mode == COUPLED) & (s.mode != COUPLED)  # the plan's arm arrived: make its grasp (§12)
            any_joined = joined.any(axis=1).tolist()
        for b in range(B):
            measured = self._run_copy(b)
            s.t[b] += self.control_period
            if not measured:
                self._measure(b)
            if not any_joined[b]:
                self._check_grasps(b)
                continue
            # the physical end point must be on its grasp too: a pivot closing a centimetre at once
            # would tear the other grasps (the plan re-joins every period until then); copy b
            # alone is measured so far, and its selection is a batch of one (row 0)
            pos, ori, speed = (e[0] for e in self.planner.grasp_error(s.select(b)))
            for i in np.flatnonzero(joined[b] & (pos < JOIN_TOLERANCE[0]) & (ori < JOIN_TOLERANCE[1])
                                    & (speed < JOIN_TOLERANCE[2])):
                self._couple(self._copy(b), int(i))
                self._record(b).periods.append(("join", int(i)))
                s.mode[b, i] = COUPLED
            self._check_grasps(b)

    def _planning(self) -> Bound:
        """Steps 1-2 of the control law in one compiled call (:func:`.plan.plan_period`) through its
        entry point (:class:`vd_env.entry.Bound`): every argument after the reference, the torque and
        the planner's weight is a buffer of this world or its planner, bound once (again if the
        planner's parameters were replaced: a larger batch grows their obstacle table)."""
        kernel, params = self._plan_kernel, self.planner._params
        if kernel is not None and kernel.fixed[22] is params:
            return kernel
        st, pl, B = self.state, self._plan, self.batch_size
        self._plan_kernel = kernel = Bound(plan_period, (
            st.t, st.task_pose, st.task_vel, st.q, st.qd, st.target, st.active, st.mode, st.start, st.arrival, st.tank,
            pl.t, pl.task_pose, pl.task_vel, pl.q, pl.qd, pl.target, pl.active, pl.mode, pl.start, pl.arrival, pl.tank,
            params, self.planner._workspace(B), self.planner_steps, self.planner_dt, self._knot_q, self._knot_qd,
            self._knot_X, self._knot_V, self.dt, self.substeps, self._share, self._grasp, self._squeeze,
            float(self._obj_mass), float(self._obj_moment), self._gravity, bool(self.params.feedforward)),
            ((np.float64, 4),) * 4 + ((np.float64, 3), float), plan_period_packed)
        return kernel

    def _kernels(self) -> tuple[Bound, Bound]:
        """:func:`.period.run_period` and :func:`.period.measure` through their entry points, every
        argument after the copy's own bound to this world's buffers (built on first use in each
        process: Chipmunk's function addresses and the object reader are process-local)."""
        if self._native is not None:
            return self._native
        p, s = self.params, self.state
        reader = native.BodyReader()
        read = (reader.data, reader.count, reader.values, reader.order)
        fns, h = native.functions(), 0.5 * self.dt
        arms = (self._base_angle, self._offsets, self._n_joints)
        measured = (s.active, s.q, s.qd, s.task_pose, s.task_vel, self._obj_raw)
        run = Bound(period.run_period, (
            fns, self.dt, h, *arms, self._links, self._mass, self._moment, self._gravity, p.tracking_frequency,
            p.tracking_damping, p.joint_damping, self._limit, *read, *measured, self._g_holding, self._g_load,
            self._g_peak, self._g_broke, self._joint_torque, *self._sub_scratch),
            (int, int, (np.uint64, 1), int, int, int, bool, float, (np.float64, 3), (np.float64, 3), (np.float64, 3),
             (np.float64, 3), (np.float64, 2), (np.uint64, 2), (np.float64, 2), bool), period.run_period_packed)
        measure = Bound(period.measure, (fns, h, *arms, *read, *measured), (int, (np.uint64, 1), int),
                        period.measure_packed)
        self._native = (run, measure)
        self._reader = reader  # its buffers outlive the kernels' views of them
        return self._native

    def _run_copy(self, b: int, replay: tuple[_Copy, tuple] | None = None) -> bool:
        """Copy ``b``'s physics substeps over one control period; True if they measured the copy
        too (:meth:`_substeps`).  ``replay=(cp, inputs)`` reruns a recorded period on a rebuilt
        copy ``cp`` (no events, nothing recorded or measured)."""
        if replay is None:
            cp = self._copy(b)
            refs = (self._ref_q[b], self._ref_qd[b], self._ref_qdd[b], self._ref_lam[b])
            if self.batch_size > 1:  # a view would keep every copy's reference alive
                refs = tuple(r.copy() for r in refs)
            inputs = refs + (self.state.active[b].copy(), self.external_wrench[b].copy())
            self._record(b).periods.append(inputs)
            events = self.events[b]
        else:
            cp, inputs = replay
            events = []
        for g in cp.grasps:
            if g.constraints:
                g.peak = 0.0
        t0 = float(self.state.t[b])
        measured = self._substeps(cp, inputs, events, t0, measure=-1 if replay is not None else b)
        if replay is None:
            self.applied_torque[b] = self._joint_torque
        return measured

    def _substeps(self, cp: _Copy, inputs: tuple, events: list, t0: float, measure: int = -1) -> bool:
        """The period's substeps in compiled calls (:func:`.period.run_period`): one, plus one
        more after each substep in which a grasp broke; one per substep while a push acts or a
        brake stops a joint (its speed is set from Python before each substep).  With ``measure``
        (a copy index) the last call also measures copy ``measure`` when nothing is left to do
        in Python after the last substep (no brake): returns whether it did."""
        ptrs = self._grasp_tables(cp)
        ref_q, ref_qd, ref_qdd, ref_lam, active, wrench = inputs
        fx, fy, tz = wrench.tolist()
        push = fx != 0.0 or fy != 0.0 or tz != 0.0
        grasps = cp.grasps
        held = [g.ok and bool(g.constraints) for g in grasps]
        holding, load, peak, broke = self._g_holding, self._g_load, self._g_peak, self._g_broke
        holding[:] = held
        peak[:] = 0.0
        broke[:] = False
        run = self._kernels()[0]
        S, dt = self.substeps, self.dt
        measured = False
        j = 0
        while j < S:
            braking = bool(cp.brakes)
            end = j + 1 if push or braking else S
            if push:  # a cpVect argument cannot be passed portably from compiled code
                cp.obj.force = (fx, fy)
            if braking:
                self._brake_rates(cp)
            measure_after = measure >= 0 and end == S and not braking
            last = run(max(measure, 0), ptrs.space, ptrs.links, ptrs.obj, j, end, push, tz, ref_q, ref_qd, ref_qdd,
                       ref_lam, active, ptrs.cons, ptrs.inv, measure_after)
            if last < end:  # grasps broke in substep `last`: remove them, then go on
                for r in np.flatnonzero(broke).tolist():
                    g = grasps[r]
                    g.release(cp.space)
                    events.append({"t": t0 + (last + 1) * dt, "arm": g.arm, "kind": "break", "load": float(load[r])})
                broke[:] = False
                j = last + 1
            else:
                j = end
                measured = measure_after
            if braking:
                self._brakes_stepped(cp)
        for g, h, ld, pk in zip(grasps, held, load.tolist(), peak.tolist(), strict=True):
            if h:
                g.load, g.peak = ld, pk
        return measured

    def lock_joints(self, mask) -> None:
        mask = np.broadcast_to(np.asarray(mask, dtype=bool), self.state.q.shape)
        self.planner.lock_joints(self.state, mask)
        for b, cp in enumerate(self._built()):
            changed = False
            for i, arm in enumerate(self.scenario.arms):
                for k in range(arm.n_joints):
                    if mask[b, i, k]:
                        self._lock(cp, i, k, brake=True)
                        self._record(b).periods.append((i, k))
                        changed = True
            if changed:
                # a locked joint is measured without the half-step velocity correction of a
                # moving joint (its brake, then its gear, holds the body angles)
                self._measure(b)

    def grasp_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the world measures beside the planner's state: ``grasp_ok`` (B, n) bool,
        ``grip_load`` (B, n) (the period's peak, see :meth:`snapshot`) and ``failed`` (B,) bool."""
        B, n = self.batch_size, self.n_arms
        grasp_ok, grip_load, failed = np.empty((B, n), dtype=bool), np.empty((B, n)), np.empty(B, dtype=bool)
        self.grasp_state_into(grasp_ok, grip_load, failed)
        return grasp_ok, grip_load, failed

    def grasp_state_into(self, grasp_ok: np.ndarray, grip_load: np.ndarray, failed: np.ndarray) -> None:
        """:meth:`grasp_state` written into the arrays given (the env's buffers, at every step)."""
        for b, cp in enumerate(self._built()):
            for i, g in enumerate(cp.grasps):  # a copy's grasps are its arms', in order
                grasp_ok[b, i] = g.ok
                grip_load[b, i] = g.peak
        failed[:] = self._failed

    def close(self) -> None:
        self._copies = [None] * self.batch_size
        self._history = [None] * self.batch_size

    # ------------------------------------------------------------------ pickling
    # cloudpickle, copy.deepcopy, AsyncVectorEnv, SuperSuit and Ray workers pickle the env.
    # A pymunk space does pickle, but its copy does not step like the original: the
    # constraints' accumulated impulses (the solver's warm start) are not carried over, and
    # the broad phase (a bounding-box tree whose shape depends on the history of the
    # motion) comes back in another shape, so simultaneous contacts are solved in another
    # order.  Instead each copy is rebuilt exactly as it came to be: built at its reset,
    # then its recorded control periods (the reference motion, active joints and external
    # wrench the substeps used) and joint locks replayed.  Chipmunk is deterministic, so the
    # rebuilt space equals the original bit for bit; what the world keeps outside the space
    # (grasp flags and loads, the lost flag) is copied.  The record costs about
    # ``substeps * (3 n M + 3 n)`` floats per step and copy (9 KB for three 4-joint arms at
    # 25 substeps), dropped at the copy's next reset; unpickling replays the episode so far.
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_native"] = state["_reader"] = None  # process-local (Chipmunk's addresses, the reader's C buffers)
        state["_copies"] = [None if cp is None else
                            (cp.lost, [(g.ok, g.load, g.peak) for g in cp.grasps]) for cp in self._copies]
        return state

    def __setstate__(self, state: dict) -> None:
        flags = state.pop("_copies")
        self.__dict__.update(state)
        _require_native()  # this process's pymunk
        self._copies = [None] * self.batch_size
        for b, (hist, flag) in enumerate(zip(self._history, flags, strict=True)):
            if hist is None or flag is None:
                continue
            cp = self._build(hist.task_pose, hist.q, hist.active, hist.obstacles)
            for entry in hist.periods:
                if isinstance(entry[0], str):  # an arm joins or leaves
                    (self._couple if entry[0] == "join" else self._uncouple)(cp, entry[1])
                elif len(entry) == 2:  # a joint lock
                    self._lock(cp, *entry, brake=True)
                else:
                    self._run_copy(b, replay=(cp, entry))
            cp.lost = flag[0]
            for g, (ok, load, peak) in zip(cp.grasps, flag[1], strict=True):
                g.ok, g.load, g.peak = ok, load, peak
            self._copies[b] = cp

    # ------------------------------------------------------------------ helpers
    def _copy(self, b: int) -> _Copy:
        """Copy ``b``'s space and bookkeeping (built at its reset; gone after :meth:`close`)."""
        cp = self._copies[b]
        if cp is None:
            raise RuntimeError(f"copy {b} of the pymunk world is not built (closed); build a new world")
        return cp

    def _built(self) -> list[_Copy]:
        """Every copy (:meth:`_copy`), in order."""
        return [self._copy(b) for b in range(self.batch_size)]

    def _record(self, b: int) -> _History:
        """How copy ``b``'s space came to be since its reset (see :meth:`__getstate__`)."""
        hist = self._history[b]
        if hist is None:
            raise RuntimeError(f"copy {b} of the pymunk world is not built (closed); build a new world")
        return hist

    def spaces(self) -> list[pymunk.Space]:
        """The copies' pymunk spaces (for rendering and inspection; do not modify)."""
        return [cp.space for cp in self._built()]
