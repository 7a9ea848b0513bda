"""The batched virtual-dynamics planner.

A :class:`Planner` advances a batch of independent copies of one :class:`Scenario`
(different initial states, targets or locked joints) with classical RK4, all copies in
one compiled call.  One scenario is a batch of one.

Example::

    from vd_env import load_scenario, Planner
    planner = Planner(load_scenario("configs/paper_fig5.yaml"))
    state = planner.initial_state()
    planner.step(state, n_steps=1000)          # 10 s at dt = 0.01
    diag = planner.diagnostics(state)
    print(state.task_pose[0], diag.energy[0])
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Literal

import numpy as np

from .. import threads
from ..geometry import wrap_angle
from ..scenario import PROFILES, Scenario, check_times, stable_dt
from ..validation import MIN_STEP, seconds
from . import kernel
from .obstacles import (
    AVOID_FIELDS,
    MAX_OBSTACLES,
    PHYSICAL_LINK_RADIUS,
    avoidance_potential,
    copy_clearances,
    polygon_disc,
    smallest_clearance,
)

Law = Literal["paper", "contact-spring"]
LAWS: tuple[str, ...] = ("paper", "contact-spring")
#: What every kernel entry point takes first, in order (:meth:`Planner._kernel_args`): the state's
#: ``t, X, V, q, qd, tank, target, active, mode``, the extra torque, the planner's weight (1 or 0),
#: ``start``, ``arrival``, the parameters and the workspace
KernelArgs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                   np.ndarray, np.ndarray, float, np.ndarray, np.ndarray, kernel.PlannerParams, tuple]
_CONTACT_CODE = {"rigid": kernel.RIGID, "point": kernel.POINT, "relative": kernel.RELATIVE}

#: Coupling states of :attr:`PlannerState.mode` (design doc §12).
COUPLED, RELEASED, APPROACHING = kernel.COUPLED, kernel.RELEASED, kernel.APPROACHING
#: :attr:`PlannerState.tank` after a reset: the first step fills the energy tank (design doc eq. 13.16).
TANK_UNFILLED = kernel.TANK_UNFILLED


@dataclass
class PlannerState:
    """State of a batch of ``B`` copies, batch dimension first (arrays are modified in place).

    Attributes:
        t: time of each copy (B,); relative motions are functions of it.
        task_pose: task-point pose ``oX^c`` (B, 3); the angle is not wrapped.
        task_vel: ``oXdot^c`` (B, 3).
        q, qd: joint angles and velocities (B, n_arms, max_joints), zero beyond an arm's joints.
        target: target pose ``oX^c*`` of each copy (B, 3).
        active: 1.0 for a free joint, 0.0 for a locked one or padding (B, n_arms, max_joints).
        start: each copy's task pose at reset ``X_0`` (B, 3), where the arrival reference starts.
        arrival: arrival time ``T`` of each copy (B,) (design doc §11; the scenario's
            ``arrival_time``); 0 = none, the paper's autonomous dynamics.
        mode: each arm's coupling state (B, n_arms), int64 (design doc §12):
            :data:`COUPLED` (0, holds the object: today's subsystem), :data:`RELEASED` (1, out of
            the reduce, a joint spring pulls it to its home posture) or :data:`APPROACHING` (2,
            out of the reduce, a task-space spring-damper pulls it to its grasp on the moving
            object; it joins when it arrives, see :meth:`Planner.step`).
        tank: each copy's energy tank ``T`` (B,), J (design doc eqs. 13.15-13.18): what the arms'
            term in the self-motion may still raise ``H + U`` by; :data:`TANK_UNFILLED` (-1) after a
            reset, until the first step fills it.  Used only with ``avoidance.energy_tank``.
    """

    t: np.ndarray
    task_pose: np.ndarray
    task_vel: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    target: np.ndarray
    active: np.ndarray
    start: np.ndarray
    arrival: np.ndarray
    mode: np.ndarray
    tank: np.ndarray

    @property
    def batch_size(self) -> int:
        return self.task_pose.shape[0]

    def copy(self) -> PlannerState:
        return PlannerState(**{f.name: getattr(self, f.name).copy() for f in fields(self)})

    def select(self, index) -> PlannerState:
        """The copies at ``index`` (an int, slice or index array) as a new state."""
        idx = np.atleast_1d(np.arange(self.batch_size)[index])
        return PlannerState(**{f.name: getattr(self, f.name)[idx].copy() for f in fields(self)})

    def restart(self, index, *, task_pose, q, target, active, mode) -> None:
        """Start the copies at ``index`` at rest at time 0: pose ``task_pose`` (also the arrival
        reference's ``X_0``), joints ``q``, ``target``, ``active`` and the arms' coupling ``mode``."""
        self.t[index] = 0.0
        self.task_pose[index] = task_pose
        self.start[index] = task_pose
        self.task_vel[index] = 0.0
        self.q[index] = q
        self.qd[index] = 0.0
        self.target[index] = target
        self.active[index] = active
        self.mode[index] = mode
        self.tank[index] = TANK_UNFILLED

    def assign(self, index, other: PlannerState) -> None:
        """Overwrite the copies at ``index`` with those of ``other`` (e.g. on reset)."""
        for name in _STATE_FIELDS:  # not dataclasses.fields(): this runs at every physics step
            getattr(self, name)[index] = getattr(other, name)


_STATE_FIELDS = tuple(f.name for f in fields(PlannerState))


@dataclass
class Sensing:
    """The per-step subset of :class:`Diagnostics` (see :meth:`Planner.sense`)."""

    lam: np.ndarray
    tau: np.ndarray
    end_pose: np.ndarray
    pose_error: np.ndarray
    constraint_error: np.ndarray
    energy: np.ndarray


@dataclass
class Diagnostics:
    """What the planner reports at a state, batch dimension first.

    Attributes:
        task_acc: ``oXddot^c`` (B, 3).
        qdd: joint accelerations (B, n, M).
        lam: ``lambda^i`` (B, n, 3), the force/moment on arm i's end point from the object;
            zero third entry for point contacts.
        tau: virtual joint torques ``tau^i`` (B, n, M) (eq. 22/23, plus any extra torque).
        energy: the active law's energy function (B,): the paper's ``H`` (eqs. 24-28) for the
            paper law, the contact-spring potential plus the same kinetic terms otherwise; with
            ``avoidance`` plus ``U`` (design doc eq. 13.10), and with its energy tank plus ``T``
            (eq. 13.15; an unfilled tank counted as its fill).
        paper_energy: the paper's ``H`` whatever the law (B,).
        constraint_error: largest distance (m) between an arm's end point and where the
            object says it should be (B,); position only.
        orientation_error: the same for the orientations of rigid and relative arms (rad) (B,).
        internal_force: the part of the holding arms' ``lambda`` in the null space of the
            grasp map (squeeze forces, which the method leaves uncontrolled) (B, n, 3).
        internal_force_norm: its Euclidean norm over the arms (B,).
        sigma_min: smallest singular value of ``H J`` per arm (B, n).
        condition: condition number of ``A A^T`` per arm (B, n); inf when singular.
        damping: the ``mu^2`` added to ``A A^T`` per arm (B, n); 0 in regular postures.
        end_pose: each end point's world pose (B, n, 3).
        pose_error: ``X_c* - X_c`` with the angle wrapped (B, 3).
        avoidance_energy: the avoidance potential ``U`` (B,) (design doc §13), included in
            ``energy`` where the scenario has ``avoidance``; 0 without.
    """

    task_acc: np.ndarray
    qdd: np.ndarray
    lam: np.ndarray
    tau: np.ndarray
    energy: np.ndarray
    paper_energy: np.ndarray
    constraint_error: np.ndarray
    orientation_error: np.ndarray
    internal_force: np.ndarray
    internal_force_norm: np.ndarray
    sigma_min: np.ndarray
    condition: np.ndarray
    damping: np.ndarray
    end_pose: np.ndarray
    pose_error: np.ndarray
    avoidance_energy: np.ndarray


class PlannerDivergence(ValueError):
    """The integration left the finite numbers; the message names the time, the copy and the arm."""


def _check_choice(name: str, value: str, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(repr(c) for c in choices)}, got {value!r}")
    return value


class Planner:
    """Batched virtual-dynamics planner for one scenario.

    Args:
        scenario: the scenario (geometry, contacts, gains).
        law: ``"paper"`` (eq. 22) or ``"contact-spring"`` (design doc §9: the exact gradient
            ``tau = A^T K (p*^i - p^i) - B qdot``, monotone energy for every contact type).
        dt: integration step; defaults to ``scenario.dt``.  It must be below
            :func:`~vd_env.scenario.stable_dt` of the scenario (RK4's stability limit).
        projection: end every step with :func:`~vd_env.planner.kernel.project_copy`, which
            puts the arms and the object back on the closed chains (positions and
            velocities).  It replaces the Baumgarte terms (``scenario.stabilisation`` is used
            only with ``projection=False``): at dt = 0.05 s the Baumgarte-only chains drift to
            ~1e-4 m per episode, and Baumgarte terms under the projection only add their stiff
            mode (the object's path 20x further from a dt = 0.001 s run than either alone).

    The arms and the task point are always coupled exactly (design doc §5's one reduce,
    3x3 solve and broadcast per evaluation).

    Arms that leave and join (design doc §12): :meth:`release`, :meth:`approach`, :meth:`join`;
    an approaching arm joins by itself at the end of the first step where it has arrived
    (:meth:`arrived`).  The free-arm gains:

    Args:
        approach_gain: ``K_a`` (3,), the approaching arm's task-space spring to its grasp.
        approach_damping: ``D_a`` (3,), its damper on the velocity relative to the grasp.
        retreat_gain: ``K_q``, a released arm's joint spring to its home posture.
        join_tolerance: ``(metres, radians, metres per second)``: the pose error and relative
            end-point speed below which an approaching arm has arrived.
    """

    def __init__(self, scenario: Scenario, *, law: Law = "paper", dt: float | None = None, projection: bool = True,
                 approach_gain=(100.0, 100.0, 30.0), approach_damping=(5.0, 5.0, 1.0), retreat_gain: float = 20.0,
                 join_tolerance=(0.01, 0.05, 0.05), num_threads: int | None = None):
        self.scenario = scenario
        #: ceiling on the kernels' threads (None: :func:`vd_env.threads.get_num_threads`)
        self.num_threads = threads.check_num_threads(num_threads)
        self.law = _check_choice("law", law, LAWS)
        self.dt = seconds(scenario.dt if dt is None else dt, "dt", at_least=MIN_STEP,
                          step_name="the shortest step accepted")
        # the reference's and the relative motions' times span at least one step (a minimum-jerk
        # reference over 1e-200 s divides by zero in the kernel)
        check_times(scenario, self.dt, "the planner's dt", f"scenario {scenario.name!r}")
        limit = stable_dt(scenario)
        if self.dt > limit:
            raise ValueError(
                f"dt = {self.dt:g} s is beyond RK4's stability limit of {limit:.3g} s for scenario "
                f"{scenario.name!r} (set by its gains and inertia); use dt <= {limit:.3g} s"
            )
        self.projection = bool(projection)
        avoid = scenario.avoidance
        #: the energy tank keeps the books of the arms' term in the self-motion (design doc eqs. 13.15-13.18)
        self.energy_tank = bool(avoid is not None and avoid.arm_null_space > 0 and avoid.energy_tank is not None)
        if self.energy_tank and self.law != "paper":
            raise ValueError(f"avoidance.energy_tank keeps the books of the paper law's H, not of law {self.law!r}: "
                             "use law 'paper' or drop energy_tank")
        self._free_gain = np.concatenate([np.broadcast_to(np.asarray(approach_gain, float), (3,)),
                                          np.broadcast_to(np.asarray(approach_damping, float), (3,)),
                                          [float(retreat_gain)]])
        if not (np.isfinite(self._free_gain).all() and (self._free_gain >= 0).all()):
            raise ValueError("approach_gain, approach_damping and retreat_gain must be finite and >= 0")
        self.join_tolerance = tuple(float(v) for v in join_tolerance)
        self.n_arms = scenario.n_arms
        self.max_joints = scenario.max_joints
        self._params = self._pack(scenario)
        self._workspaces: dict[int, tuple] = {}
        self._sense_buffers: dict[int, tuple] = {}
        holding = np.array([a.holds_object for a in scenario.arms])
        gains = np.array([a.K for a in scenario.arms], dtype=float)
        self._inertia = np.asarray(scenario.inertia, dtype=float)
        #: sum of K^i over the holding arms (the paper's H potential, eq. 24)
        self._holding_gain = gains[holding].sum(axis=0)
        #: K^i of holding arms, zero for relative arms (contact-spring potential)
        self._holding_gain_per_arm = gains * holding[:, None]

    # ------------------------------------------------------------------ packing
    def _pack(self, sc: Scenario) -> kernel.PlannerParams:
        n, M = sc.n_arms, sc.max_joints
        n_joints = np.array([a.n_joints for a in sc.arms], dtype=np.int64)
        links = np.zeros((n, M))
        gain_b = np.zeros((n, M))
        for i, arm in enumerate(sc.arms):
            links[i, : arm.n_joints] = arm.links
            gain_b[i, : arm.n_joints] = arm.B
        rel_start = np.zeros((n, 3))
        rel_end = np.zeros((n, 3))
        rel_t0 = np.zeros(n)
        rel_duration = np.ones(n)
        rel_profile = np.zeros(n, dtype=np.int64)
        for i, arm in enumerate(sc.arms):
            if arm.relative_motion is not None:
                rm = arm.relative_motion
                rel_start[i] = rm.start
                rel_end[i] = rm.end
                rel_t0[i] = rm.t0
                rel_duration[i] = rm.duration
                rel_profile[i] = PROFILES.index(rm.profile)
        home = np.zeros((n, M))
        for i, arm in enumerate(sc.arms):
            home[i, : arm.n_joints] = arm.home_posture
        law_code = kernel.LAW_PAPER if self.law == "paper" else kernel.LAW_CONTACT_SPRING
        avoid = sc.avoidance
        return kernel.PlannerParams(
            n_joints,
            links,
            np.array([a.base for a in sc.arms], dtype=float),
            np.array([a.K for a in sc.arms], dtype=float),
            gain_b,
            np.array([_CONTACT_CODE[a.contact] for a in sc.arms], dtype=np.int64),
            np.array([a.grasp for a in sc.arms], dtype=float),
            rel_start,
            rel_end,
            rel_t0,
            rel_duration,
            rel_profile,
            np.array(sc.inertia, dtype=float),
            law_code,
            0.0 if self.projection else float(sc.stabilisation.kp),  # the projection replaces them
            0.0 if self.projection else float(sc.stabilisation.kd),
            float(sc.singularity.threshold),
            float(sc.singularity.damping),
            home,
            np.tile(self._free_gain, (n, 1)),
            0.5 * np.array(sc.object_size, dtype=float),
            0 if avoid is None else 1,
            np.zeros(len(AVOID_FIELDS)) if avoid is None else np.array(avoid.as_array(), dtype=float),
            np.zeros((1, MAX_OBSTACLES, 3)),  # rows for the copies come with initial_state (set_obstacles)
            1 if sc.arrival_feedforward == "arms" else 0,
        )

    def _workspace(self, batch: int) -> tuple:
        ws = self._workspaces.get(batch)
        if ws is None:
            ws = kernel.make_workspace(batch, self.n_arms, self.max_joints)
            self._workspaces = {batch: ws}  # keep only the latest size
        return ws

    # ------------------------------------------------------------------ state
    def initial_state(
        self,
        batch_size: int = 1,
        *,
        task_pose=None,
        target=None,
        q=None,
    ) -> PlannerState:
        """A batch of copies at rest.

        Args:
            batch_size: number of copies ``B``.
            task_pose: initial task-point pose, (3,) or (B, 3); default the scenario's.
            target: target pose, (3,) or (B, 3); default the scenario's.
            q: initial joints (n, M) or (B, n, M); default each arm's ``q0``.  When you
                move ``task_pose`` you must pass matching joints (see
                :func:`vd_env.scenario.solve_initial_joints`).
        """
        sc = self.scenario
        B, n, M = int(batch_size), self.n_arms, self.max_joints
        if B < 1:
            raise ValueError(f"batch_size must be at least 1, got {batch_size}")
        self._reserve_obstacle_rows(B)
        pose = np.broadcast_to(np.asarray(sc.task_pose if task_pose is None else task_pose, dtype=float), (B, 3)).copy()
        tgt = np.broadcast_to(np.asarray(sc.target if target is None else target, dtype=float), (B, 3)).copy()
        if q is None:
            q0 = np.zeros((n, M))
            for i, arm in enumerate(sc.arms):
                q0[i, : arm.n_joints] = arm.q0
            q = q0
        q = np.broadcast_to(np.asarray(q, dtype=float), (B, n, M)).copy()
        active = np.zeros((B, n, M))
        for i, arm in enumerate(sc.arms):
            active[:, i, : arm.n_joints] = 1.0
            active[:, i, list(arm.fixed_joints)] = 0.0
        q = q * (np.arange(M)[None, None, :] < np.array([a.n_joints for a in sc.arms])[None, :, None])
        return PlannerState(
            t=np.zeros(B),
            task_pose=pose,
            task_vel=np.zeros((B, 3)),
            q=q,
            qd=np.zeros((B, n, M)),
            target=tgt,
            active=active,
            start=pose.copy(),
            arrival=np.full(B, float(sc.arrival_time or 0.0)),
            mode=np.broadcast_to(
                np.array([RELEASED if a.start == "free" else COUPLED for a in sc.arms], dtype=np.int64), (B, n)).copy(),
            tank=np.full(B, TANK_UNFILLED),
        )

    # ------------------------------------------------------------------ obstacles (design doc §13)
    def _reserve_obstacle_rows(self, batch: int) -> None:
        """Room in the parameters' obstacle table for ``batch`` copies, plus the empty last row
        that every copy beyond the table reads (the table only grows; its rows keep their discs)."""
        table = self._params.obstacles
        if table.shape[0] >= batch + 1:
            return
        grown = np.zeros((batch + 1, MAX_OBSTACLES, 3))
        grown[: table.shape[0] - 1] = table[:-1]
        self._params = self._params._replace(obstacles=grown)

    def set_obstacles(self, index, obstacles) -> None:
        """The obstacles of the copies ``index``: per copy a list of convex polygons ((p, 2)
        vertices, world frame), each seen by the planner as its circumscribed disc
        (:func:`~vd_env.planner.obstacles.polygon_disc`), or of discs ``(x, y, r)``.  They act only
        where the scenario has ``avoidance`` (design doc §13).  Copies beyond the largest batch of
        :meth:`initial_state` so far cannot hold obstacles (ValueError)."""
        index = np.atleast_1d(np.asarray(index, dtype=np.int64))
        obstacles = list(obstacles)
        if len(obstacles) != len(index):
            raise ValueError(f"set_obstacles: {len(index)} copies but {len(obstacles)} obstacle lists")
        table = self._params.obstacles
        for b, items in zip(index.tolist(), obstacles, strict=True):
            if not 0 <= b < table.shape[0] - 1:
                raise ValueError(f"set_obstacles: copy {b} is beyond the {table.shape[0] - 1} copies of the largest "
                                 f"initial_state so far; call initial_state(batch_size) first")
            items = list(items)
            if len(items) > MAX_OBSTACLES:
                raise ValueError(f"set_obstacles: copy {b} has {len(items)} obstacles; at most {MAX_OBSTACLES}")
            table[b] = 0.0
            for o, item in enumerate(items):
                item = np.asarray(item, dtype=float)
                disc = tuple(item) if item.shape == (3,) else polygon_disc(item)
                if not (np.isfinite(disc).all() and disc[2] > 0):
                    raise ValueError(f"set_obstacles: copy {b}, obstacle {o}: need a finite disc of positive radius, "
                                     f"got {disc}")
                table[b, o] = disc

    def obstacle_discs(self, b: int) -> np.ndarray:
        """Copy ``b``'s obstacle discs (k, 3): ``x, y, r``."""
        table = self._params.obstacles
        row = table[min(int(b), table.shape[0] - 1)]
        return row[row[:, 2] > 0].copy()

    def avoidance_energy(self, state: PlannerState) -> np.ndarray:
        """The avoidance potential ``U`` of each copy (B,) (eqs. 13.2, 13.5); 0 without ``avoidance``."""
        avoid = self.scenario.avoidance
        if avoid is None:
            return np.zeros(state.batch_size)
        return np.array([avoidance_potential(self.scenario, avoid, state.task_pose[b], state.q[b],
                                             self.obstacle_discs(b))
                         for b in range(state.batch_size)])

    def clearances(self, state: PlannerState) -> dict[str, np.ndarray]:
        """Each copy's clearances (m, surfaces apart; ``inf`` where nothing is measured), (B,)
        each: ``object`` (the box to the nearest obstacle), ``links`` (any link to an obstacle),
        ``arms`` (two links of different arms but two grasping end links), and ``min`` of the
        three.  Links are ``avoidance.link_radius`` thick (0.02 m without avoidance, the physics
        world's links).  In numpy, written apart from the compiled :meth:`smallest_clearance`."""
        avoid = self.scenario.avoidance
        radius = PHYSICAL_LINK_RADIUS if avoid is None else avoid.link_radius
        rows = [copy_clearances(self.scenario, state.task_pose[b], state.q[b], self.obstacle_discs(b), radius)
                for b in range(state.batch_size)]
        out = {key: np.array([r[key] for r in rows]) for key in ("object", "links", "arms")}
        out["min"] = np.minimum(np.minimum(out["object"], out["links"]), out["arms"])
        return out

    def smallest_clearance(self, state: PlannerState) -> np.ndarray:
        """Each copy's smallest clearance now (B,), m: what the env's ``min_clearance`` info takes
        the minimum of over an episode (compiled; :meth:`clearances`' ``min`` to rounding)."""
        P = self._params
        avoid = self.scenario.avoidance
        radius = PHYSICAL_LINK_RADIUS if avoid is None else avoid.link_radius
        pts = np.zeros((self.n_arms, self.max_joints + 1, 2))
        return np.array([smallest_clearance(state.task_pose[b], state.q[b], P.n_joints, P.base, P.links, P.contact,
                                            P.object_half[0], P.object_half[1], radius, self.obstacle_discs_row(b), pts)
                         for b in range(state.batch_size)])

    def obstacle_discs_row(self, b: int) -> np.ndarray:
        """Copy ``b``'s row of the obstacle table (MAX_OBSTACLES, 3), empty discs included."""
        table = self._params.obstacles
        return table[min(int(b), table.shape[0] - 1)]

    def lock_joints(self, state: PlannerState, mask) -> None:
        """Lock joints (``mask`` True, shape (B, n, M) or (n, M)) from now on: their
        velocity is set to zero and they never move again (a joint failure).

        Stopping a joint instantly is an impulse: the arm's other joints must change speed at
        the same instant, or its end point leaves the object (a 1.3 cm gap on
        CarryJointFailure).  So the velocities are projected back onto the closed chain,
        ``qd <- qd - A^+ (A qd - H S^T Xdot_c)`` over the arm's free joints, the object taking
        its share of the impulse by its inertia (:func:`~vd_env.planner.kernel.project_copy`).
        """
        mask = np.broadcast_to(np.asarray(mask, dtype=bool), state.active.shape)
        state.active[mask] = 0.0
        state.qd[mask] = 0.0
        copies = np.flatnonzero(mask.any(axis=(1, 2)))  # only these: the others stay bit for bit
        if self.projection and len(copies):  # twice: the second pass is linearised at the corrected posture
            for _ in range(2):
                kernel.project_batch(copies, state.t, state.task_pose, state.task_vel, state.q, state.qd, state.active,
                                     state.mode, self._params, self._workspace(state.batch_size))

    # ------------------------------------------------------------------ arms that leave and join (§12)
    def release(self, state: PlannerState, mask) -> np.ndarray:
        """Release the coupled arms where ``mask`` ((B, n) or (n,)) is True: from now on their
        ``lambda^i`` is zero, they leave the reduce (the others' sums simply lose one term) and
        a joint spring ``tau = K_q (q_home - q) - B qdot`` takes them to their home posture.
        Positions and velocities are continuous (no projection is needed: the other chains are
        untouched).  Returns the arms released (B, n)."""
        mask = np.broadcast_to(np.asarray(mask, dtype=bool), state.mode.shape) & (state.mode == COUPLED)
        state.mode[mask] = RELEASED
        return mask

    def approach(self, state: PlannerState, mask) -> np.ndarray:
        """Start free (released) arms where ``mask`` is True on their way to their grasp
        (``ArmSpec.grasp``) on the moving object, ``tau = J^T (K_a (X_g - X^i) + D_a (Xdot_g -
        Xdot^i)) - B qdot``; they join by themselves when they arrive.  Returns the arms set."""
        mask = np.broadcast_to(np.asarray(mask, dtype=bool), state.mode.shape) & (state.mode == RELEASED)
        state.mode[mask] = APPROACHING
        return mask

    def grasp_error(self, state: PlannerState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Each arm's distance (m), orientation error (rad) and relative end-point speed (m/s)
        to its grasp on the object ``X_g = grasp_to_world(grasp, X_c)``, all (B, n)."""
        sc = self.scenario
        B, n = state.batch_size, self.n_arms
        pos, ori, speed = np.zeros((B, n)), np.zeros((B, n)), np.zeros((B, n))
        X, V = state.task_pose, state.task_vel
        c, s_ = np.cos(X[:, 2]), np.sin(X[:, 2])
        for i, arm in enumerate(sc.arms):
            m = arm.n_joints
            th = arm.base[2] + np.cumsum(state.q[:, i, :m], axis=1)
            w = np.cumsum(state.qd[:, i, :m], axis=1)
            L = np.asarray(arm.links)
            p = np.asarray(arm.base[:2]) + np.stack([(L * np.cos(th)).sum(1), (L * np.sin(th)).sum(1)], axis=1)
            v = np.stack([-(L * w * np.sin(th)).sum(1), (L * w * np.cos(th)).sum(1)], axis=1)
            cp = np.asarray(arm.grasp)
            r = np.stack([c * cp[0] - s_ * cp[1], s_ * cp[0] + c * cp[1]], axis=1)
            g = X[:, :2] + r
            gv = V[:, :2] + V[:, 2:3] * np.stack([-r[:, 1], r[:, 0]], axis=1)
            pos[:, i] = np.hypot(*(g - p).T)
            ori[:, i] = np.abs(wrap_angle(X[:, 2] + cp[2] - th[:, -1])) if arm.contact != "point" else 0.0
            speed[:, i] = np.hypot(*(gv - v).T)
        return pos, ori, speed

    def arrived(self, state: PlannerState) -> np.ndarray:
        """Approaching arms within :attr:`join_tolerance` of their grasp (B, n)."""
        pos, ori, speed = self.grasp_error(state)
        tp, to, tv = self.join_tolerance
        return (state.mode == APPROACHING) & (pos < tp) & (ori < to) & (speed < tv)

    def join(self, state: PlannerState, mask) -> np.ndarray:
        """Couple the free arms where ``mask`` is True: their state is made constraint-consistent
        by :func:`~vd_env.planner.kernel.project_copy` (a position step onto the grasp and the
        impulsive projection of the velocities onto the closed chains, the object taking its
        share by its inertia), in three passes (one more than :meth:`lock_joints`: the position
        step at a join is larger), and from now on they are in the reduce.  Returns the arms
        joined (B, n)."""
        mask = np.broadcast_to(np.asarray(mask, dtype=bool), state.mode.shape) & (state.mode != COUPLED)
        if not mask.any():
            return mask
        state.mode[mask] = COUPLED
        copies = np.flatnonzero(mask.any(axis=1))
        for _ in range(3 if self.projection else 0):
            kernel.project_batch(copies, state.t, state.task_pose, state.task_vel, state.q, state.qd, state.active,
                                 state.mode, self._params, self._workspace(state.batch_size))
        return mask

    def check_finite(self, state: PlannerState) -> None:
        """Raise :class:`PlannerDivergence` if any copy's state is no longer finite, naming the
        first such copy, its time and the arm (or the task point) that went first."""
        bad = ~(np.isfinite(state.task_pose).all(axis=1) & np.isfinite(state.task_vel).all(axis=1)
                & np.isfinite(state.q).all(axis=(1, 2)) & np.isfinite(state.qd).all(axis=(1, 2)))
        if not bad.any():
            return
        b = int(np.flatnonzero(bad)[0])
        arms = [a.name for i, a in enumerate(self.scenario.arms)
                if not (np.isfinite(state.q[b, i]).all() and np.isfinite(state.qd[b, i]).all())]
        what = f"{arms[0]}'s joints" if arms else "the task point"
        copy = f" (copy {b})" if state.batch_size > 1 else ""
        raise PlannerDivergence(
            f"the planner diverged by t = {state.t[b]:.4g} s{copy}: {what} are no longer finite; "
            f"reduce dt (now {self.dt:g} s, RK4-stable up to {stable_dt(self.scenario):.3g} s for the gains), "
            f"the gains K, B, kp or the distance to the target"
        )

    # ------------------------------------------------------------------ stepping
    def _extra(self, state: PlannerState, torque_extra) -> np.ndarray:
        shape = state.q.shape
        if torque_extra is None:
            return np.zeros(shape)
        extra = np.asarray(torque_extra, dtype=float)
        if extra.shape != shape:
            extra = np.broadcast_to(extra, shape)
        if not np.isfinite(extra).all():
            raise ValueError("torque_extra contains NaN or inf")
        return np.ascontiguousarray(extra)

    def _kernel_args(self, state: PlannerState, torque_extra, planner_torque: bool) -> KernelArgs:
        """The state, torque and parameter arguments every kernel entry point takes, in order."""
        return (
            state.t, state.task_pose, state.task_vel, state.q, state.qd, state.tank, state.target, state.active,
            state.mode, self._extra(state, torque_extra), 1.0 if planner_torque else 0.0, state.start, state.arrival,
            self._params, self._workspace(state.batch_size),
        )

    def step(self, state: PlannerState, n_steps: int = 1, *, torque_extra=None, planner_torque: bool = True) -> None:
        """Advance every copy by ``n_steps`` RK4 steps of ``dt``, in place.

        Args:
            torque_extra: torque added to ``tau^i`` at every joint, (B, n, M) or broadcastable;
                held constant over the steps (zero-order hold).  Ignored at locked joints.
            planner_torque: if False the planner's ``tau^i`` is dropped and the joint torque
                is ``torque_extra`` alone.
        """
        args = self._kernel_args(state, torque_extra, planner_torque)
        with threads.kernel_region(state.batch_size, self.num_threads) as parallel:
            fn = kernel.rk4_steps_parallel if parallel else kernel.rk4_steps_serial
            if not (state.mode == APPROACHING).any():
                fn(int(n_steps), self.dt, *args[:-1], self.projection, args[-1])
                return
            for _ in range(int(n_steps)):  # an approaching arm joins at the end of the step it arrives in
                fn(1, self.dt, *args[:-1], self.projection, args[-1])
                self.join(state, self.arrived(state))

    def rollout(self, state: PlannerState, n_periods: int, substeps: int, path_q: np.ndarray, path_pose: np.ndarray, *,
                rest_from: int = 1, position_tolerance: float = 0.0, orientation_tolerance: float = 0.0) -> int:
        """The expert's plan of a one-copy ``state``: up to ``n_periods`` control periods of
        ``substeps`` steps (:meth:`step` with no extra torque), the joints and task pose after
        period ``k`` written to ``path_q[k]`` (n, M) and ``path_pose[k]`` (3,), in one compiled
        call.  It stops after a period ``k + 1 >= rest_from`` that leaves it :meth:`at_rest`.
        Returns the periods run."""
        if state.batch_size != 1:
            raise ValueError(f"rollout plans one copy, got a batch of {state.batch_size}")
        if (state.mode == APPROACHING).any():  # arms join between steps: step by step in Python
            for k in range(int(n_periods)):
                self.step(state, substeps)
                path_q[k], path_pose[k] = state.q[0], state.task_pose[0]
                if k + 1 >= rest_from and self.at_rest(state, position_tolerance, orientation_tolerance):
                    return k + 1
            return int(n_periods)
        args = self._kernel_args(state, None, True)
        return int(kernel.rollout_periods(int(n_periods), int(substeps), self.dt, *args[:-1], self.projection, args[-1],
                                          int(rest_from), float(position_tolerance), float(orientation_tolerance),
                                          path_q, path_pose))

    @staticmethod
    def at_rest(state: PlannerState, position_tolerance: float, orientation_tolerance: float) -> bool:
        """Whether copy 0 of ``state`` is at rest as :meth:`rollout` means it: every task-point
        speed below :data:`~vd_env.planner.kernel.REST_SPEED`, within the tolerances of its target."""
        if np.abs(state.task_vel[0]).max() >= kernel.REST_SPEED:  # the cheap test first: moving
            return False
        d = state.target[0] - state.task_pose[0]
        return bool(np.hypot(d[0], d[1]) < position_tolerance and abs(wrap_angle(d[2])) < orientation_tolerance)

    # ------------------------------------------------------------------ sensing (fast path)
    def sense(self, state: PlannerState, *, torque_extra=None, planner_torque: bool = True) -> Sensing:
        """The light subset of :meth:`diagnostics` an environment needs at every step:
        ``lambda^i``, ``tau^i``, end poses, closed-chain error and the energy function.

        One compiled evaluation plus a few array operations (no pseudo-inverses), so it
        costs about as much as one RK4 stage.
        """
        B, n, M = state.batch_size, self.n_arms, self.max_joints
        buf = self._sense_buffers.get(B)
        if buf is None:
            buf = (np.zeros((B, 3)), np.zeros((B, n, M)), np.zeros((B, n, 3)), np.zeros((B, n, M)),
                   np.zeros((B, n, 12)))
            self._sense_buffers = {B: buf}
        task_acc, qdd, lam, tau, diag = buf
        with threads.kernel_region(B, self.num_threads) as parallel:
            evaluate = kernel.evaluate_batch_parallel if parallel else kernel.evaluate_batch
            evaluate(*self._kernel_args(state, torque_extra, planner_torque), task_acc, qdd, lam, tau, diag)
        pose_error = state.target - state.task_pose
        pose_error[:, 2] = wrap_angle(pose_error[:, 2])
        kinetic = 0.5 * (self._inertia * state.task_vel**2).sum(axis=1) + 0.5 * (state.qd**2).sum(axis=(1, 2))
        coupled = state.mode == COUPLED  # (B, n): free arms are in no spring and on no chain (§12)
        if self.law == "paper":
            potential = 0.5 * ((self._holding_gain_per_arm[None] * coupled[..., None]).sum(axis=1)
                               * pose_error**2).sum(axis=1)
        else:
            potential = 0.5 * (self._holding_gain_per_arm * coupled[..., None] * diag[..., 6:9] ** 2).sum(axis=(1, 2))
        offset = (diag[..., 3:5] - diag[..., 0:2]) * coupled[..., None]
        return Sensing(
            lam=lam.copy(),
            tau=tau.copy(),
            end_pose=diag[..., 0:3].copy(),
            pose_error=pose_error,
            constraint_error=np.sqrt((offset**2).sum(axis=2)).max(axis=1),
            energy=potential + kinetic,
        )

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self, state: PlannerState, *, torque_extra=None, planner_torque: bool = True) -> Diagnostics:
        """Evaluate the dynamics at the current state and report what the method computes.

        Raises :class:`PlannerDivergence` if the state is not finite."""
        self.check_finite(state)
        B, n, M = state.batch_size, self.n_arms, self.max_joints
        task_acc = np.zeros((B, 3))
        qdd = np.zeros((B, n, M))
        lam = np.zeros((B, n, 3))
        tau = np.zeros((B, n, M))
        diag = np.zeros((B, n, 12))
        kernel.evaluate_batch(
            *self._kernel_args(state, torque_extra, planner_torque),
            task_acc,
            qdd,
            lam,
            tau,
            diag,
        )
        sc = self.scenario
        coupled = state.mode == COUPLED  # (B, n): free arms are in no spring and on no chain (§12)
        holding = np.array([a.holds_object for a in sc.arms])[None] & coupled
        rigid_or_rel = np.array([a.contact != "point" for a in sc.arms])
        K = np.array([a.K for a in sc.arms])  # (n, 3)
        pose_error = state.target - state.task_pose
        pose_error[:, 2] = wrap_angle(pose_error[:, 2])
        kinetic = (0.5 * np.sum(np.asarray(sc.inertia) * state.task_vel**2, axis=1)
                   + 0.5 * np.sum(state.qd**2, axis=(1, 2)))
        paper_potential = 0.5 * np.sum(K[None] * holding[..., None] * pose_error[:, None, :] ** 2, axis=(1, 2))
        spring = diag[..., 6:9]
        spring_potential = 0.5 * np.sum(K * spring**2 * holding[..., None], axis=(1, 2))
        paper_energy = paper_potential + kinetic
        energy = paper_energy if self.law == "paper" else spring_potential + kinetic
        avoidance_energy = self.avoidance_energy(state)
        if sc.avoidance is not None:  # design doc §13: H + U is the energy function (eq. 13.10)
            energy = energy + avoidance_energy
            if self.energy_tank:  # ... and H + U + T with the energy tank (eq. 13.17); a reset copy's is filled so
                energy = energy + np.where(state.tank < 0.0, sc.avoidance.energy_tank * energy, state.tank)
        end_pose = diag[..., 0:3]
        offset = (diag[..., 3:5] - diag[..., 0:2]) * coupled[..., None]
        constraint_error = np.max(np.hypot(offset[..., 0], offset[..., 1]), axis=1)
        orient = np.abs(wrap_angle(diag[..., 5] - diag[..., 2]))
        orientation_error = np.max(np.where(rigid_or_rel[None] & coupled, orient, 0.0), axis=1)
        internal = _internal_forces(lam, diag[..., 3:5] - state.task_pose[:, None, :2], sc, coupled)
        return Diagnostics(
            task_acc=task_acc,
            qdd=qdd,
            lam=lam,
            tau=tau,
            energy=energy,
            paper_energy=paper_energy,
            constraint_error=constraint_error,
            orientation_error=orientation_error,
            internal_force=internal,
            internal_force_norm=np.sqrt(np.sum(internal**2, axis=(1, 2))),
            sigma_min=diag[..., 9].copy(),
            condition=diag[..., 10].copy(),
            damping=diag[..., 11].copy(),
            end_pose=end_pose.copy(),
            pose_error=pose_error,
            avoidance_energy=avoidance_energy,
        )


def _internal_forces(lam: np.ndarray, lever: np.ndarray, sc: Scenario, coupled: np.ndarray | None = None) -> np.ndarray:
    """Null-space (squeeze) part of the stacked contact forces of the holding arms.

    With the grasp map ``G = [G^1 ... G^n']`` (3 x sum l_i) and the stacked ``Lambda``,
    the internal part is ``Lambda - G^+ G Lambda``: the forces that cancel at the task point.
    Free arms (``coupled`` False, design doc §12) have no columns in ``G`` (and zero ``lambda``).
    """
    B, n, _ = lam.shape
    out = np.zeros_like(lam)
    rows: list[tuple[int, int]] = []
    for i, arm in enumerate(sc.arms):
        if not arm.holds_object:
            continue
        dof = 3 if arm.contact == "rigid" else 2
        rows.extend((i, j) for j in range(dof))
    if not rows:
        return out
    arm_idx = np.array([r[0] for r in rows])
    comp = np.array([r[1] for r in rows])
    # G columns: S(r) e_j  ->  [1,0,-ry], [0,1,rx], [0,0,1]
    G = np.zeros((B, 3, len(rows)))
    rx = lever[:, arm_idx, 0]
    ry = lever[:, arm_idx, 1]
    G[:, 0, :] = comp == 0
    G[:, 1, :] = comp == 1
    G[:, 2, :] = np.where(comp == 0, -ry, np.where(comp == 1, rx, 1.0))
    if coupled is not None:
        G *= coupled[:, arm_idx][:, None, :]
    stacked = lam[:, arm_idx, comp]  # (B, L)
    projected = np.einsum("blk,bk->bl", np.linalg.pinv(G), np.einsum("bkl,bl->bk", G, stacked))
    out[:, arm_idx, comp] = stacked - projected
    return out
