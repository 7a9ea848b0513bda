"""Drawing episodes of a task: random start and target, IK-checked feasibility, joint
failures, obstacles, and (for ``collision_free`` tasks) an expert path whose arms stay apart.

:func:`sample_episode` draws one candidate from a :class:`numpy.random.Generator` and checks
by inverse kinematics that every arm reaches its grasp at the initial pose and (with any
locked joint held) at the target; infeasible draws are redrawn.  :class:`EpisodeDrawer`
adds the checks that need the expert's planned path (rolled out in the virtual world).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..geometry import in_box_frame
from ..kinematics import ik_solve, joint_positions
from ..scenario import Scenario
from ..worlds import VirtualWorld
from .spec import ObstacleSpec, TaskSpec

#: IK residual (m, rad) below which a pose counts as reached.
REACH_TOLERANCE = 1e-6
#: Draws tried per episode before giving up (each draw is cheap, compiled IK: ~0.1 ms).  A
#: task is accepted at load only if about 1 draw in 20 is feasible (``tasks.load``), so 1000
#: failures in a row have odds below 1e-20 there; 200 left a task at 2% feasibility failing
#: 1 reset in 50 (found by the fault campaign).
MAX_DRAWS = 1000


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


class DrawPlan:
    """What drawing episodes of one task needs, packed once (a draw is then a few random
    numbers and one compiled call per IK check, not a dozen small numpy calls per arm)."""

    def __init__(self, spec: TaskSpec):
        sc, rnd = spec.scenario, spec.randomise
        n, M = sc.n_arms, sc.max_joints
        lo = lambda ranges: np.array([r[0] for r in ranges])  # noqa: E731
        hi = lambda ranges: np.array([r[1] for r in ranges])  # noqa: E731
        self.pose_lo, self.pose_span = lo(rnd.initial_pose), hi(rnd.initial_pose) - lo(rnd.initial_pose)
        self.target_lo, self.target_span = lo(rnd.target), hi(rnd.target) - lo(rnd.target)
        self.active = base_active(sc)
        self.q_nominal = np.zeros((n, M))
        self.links = np.zeros((n, M))
        for i, arm in enumerate(sc.arms):
            self.q_nominal[i, : arm.n_joints] = arm.q0
            self.links[i, : arm.n_joints] = arm.links
        self.base = np.array([arm.base for arm in sc.arms], dtype=float)
        self.n_joints = np.array([arm.n_joints for arm in sc.arms], dtype=np.int64)
        ends = [_end_pose_in_task(arm) for arm in sc.arms]
        self.start_end = np.array([e[0] for e in ends], dtype=float)
        self.final_end = np.array([e[1] for e in ends], dtype=float)
        self.position_only = np.array([arm.contact == "point" for arm in sc.arms])
        self.starts_free = np.array([arm.start == "free" for arm in sc.arms])
        #: a draw's joints before its IK: an arm that starts free (design doc §12) stays at q0
        self.q_start = np.where(self.starts_free[:, None], self.q_nominal, 0.0)
        self._spare_q = np.zeros((n, M))
        self.nobody = np.zeros(n, dtype=bool)
        self._J, self._theta = np.zeros((3, M)), np.zeros(M)

    def reach(self, pose: np.ndarray, ends: np.ndarray, q_start: np.ndarray, free: np.ndarray, out: np.ndarray,
              skip: np.ndarray | None = None) -> bool:
        """Whether every arm (but ``skip``) reaches its end pose ``ends`` (n, 3, task frame) at
        ``pose`` from ``q_start`` with joints ``free``; their joints are written to ``out``."""
        return _reach_arms(np.asarray(pose, dtype=float), ends, self.base, self.links, self.n_joints, q_start, free,
                           self.position_only, self.nobody if skip is None else skip, REACH_TOLERANCE, out, self._J,
                           self._theta)


@njit(cache=True)
def _reach_arms(pose, ends, base, links, n_joints, q_start, free, position_only, skip, tolerance, out, J, theta):
    """IK of each arm not in ``skip`` to ``grasp_to_world(ends[i], pose)``; False at the first
    arm whose residual exceeds ``tolerance`` (its joints and the later arms' are then unset)."""
    c = math.cos(pose[2])
    s = math.sin(pose[2])
    for i in range(n_joints.shape[0]):
        if skip[i]:
            continue
        m = n_joints[i]
        for j in range(m):
            out[i, j] = q_start[i, j]
        g0, g1 = ends[i, 0], ends[i, 1]
        res = ik_solve(base[i], links[i], m, pose[0] + (c * g0 - s * g1), pose[1] + (s * g0 + c * g1),
                       pose[2] + ends[i, 2], out[i], free[i], position_only[i], 1e-10, 100, J, theta)
        if res > tolerance:
            return False
    return True


def _reachable(spec: TaskSpec, q: np.ndarray, active: np.ndarray, target: np.ndarray,
               plan: DrawPlan | None = None) -> bool:
    """Every arm reaches its final end pose at ``target`` from ``q`` with locked joints held."""
    plan = DrawPlan(spec) if plan is None else plan
    return plan.reach(target, plan.final_end, np.ascontiguousarray(q, dtype=float),
                      np.ascontiguousarray(active, dtype=float), plan._spare_q)


def sample_episode(spec: TaskSpec, rng: np.random.Generator, plan: DrawPlan | None = None) -> Episode:
    """Draw a feasible episode of ``spec`` from ``rng`` (the only randomness used); ``plan``
    (:class:`DrawPlan` of ``spec``) saves packing the task again on every call.

    Raises :class:`RuntimeError` if no feasible draw is found in :data:`MAX_DRAWS` tries
    (the task's ranges are then wrong).
    """
    plan = DrawPlan(spec) if plan is None else plan
    sc = spec.scenario
    n = sc.n_arms
    rnd = spec.randomise
    for draw in range(1, MAX_DRAWS + 1):
        pose = plan.pose_lo + plan.pose_span * rng.random(3)
        target = plan.target_lo + plan.target_span * rng.random(3)
        active = plan.active.copy()
        failure_step, failure_joint = -1, (-1, -1)
        if rnd.locked_joint or rnd.joint_failure_time is not None:
            arm_idx = int(rng.integers(n))
            free = np.flatnonzero(active[arm_idx])
            joint = int(free[rng.integers(len(free))])
            failure_joint = (arm_idx, joint)
        if rnd.joint_failure_time is not None:
            t = rnd.joint_failure_time[0] + (rnd.joint_failure_time[1] - rnd.joint_failure_time[0]) * rng.random()
            failure_step = int(round(t / spec.timing.control_period))
        # initial posture: each arm's joints nearest its nominal posture, reaching the grasp;
        # an arm that starts free (design doc §12) starts away from the object, at q0
        q = plan.q_start.copy()
        if not plan.reach(pose, plan.start_end, plan.q_nominal, active, q, skip=plan.starts_free):
            continue
        if rnd.locked_joint:
            active[failure_joint] = 0.0
        if not _reachable(spec, q, active, target, plan):
            continue
        obstacles = []
        if spec.physics.obstacle is not None:
            poly = _place_obstacle(spec, spec.physics.obstacle, rng, pose, target, q)
            if poly is None:
                continue
            obstacles.append(poly)
        return Episode(pose, target, q, active, failure_step, failure_joint, draw, obstacles)
    raise RuntimeError(f"task {spec.name}: no feasible episode in {MAX_DRAWS} draws; widen or fix its ranges")


def _place_obstacle(spec: TaskSpec, ob: ObstacleSpec, rng: np.random.Generator, pose, target, q,
                    chains: list[np.ndarray] | None = None) -> np.ndarray | None:
    """A square post (the task's ``ob``) beside the straight path from ``pose`` to ``target``, clear
    of the box at both ends and of every arm's initial posture ``q`` (its joint positions
    ``chains``, :func:`_arm_chains`, if the caller has them); None if this draw cannot place one."""
    centre = _post_beside_path(ob, rng, pose, target)
    if centre is None or not _post_clear(spec, ob, centre, pose, target, _arm_chains(spec.scenario, q)
                                         if chains is None else chains):
        return None
    return _post_corners(ob, centre)


def _post_beside_path(ob: ObstacleSpec, rng: np.random.Generator, pose, target) -> np.ndarray | None:
    """The post's centre (2,): at a fraction drawn from ``ob.along`` of the straight path from
    ``pose`` to ``target``, ``ob.offset`` to a side drawn at random (two draws of ``rng``); None
    (and no draw) if the path has no length."""
    start, goal = np.asarray(pose[:2]), np.asarray(target[:2])
    path = goal - start
    length = float(np.hypot(*path))
    if length < 1e-6:
        return None
    u = ob.along[0] + (ob.along[1] - ob.along[0]) * rng.random()
    side = 1.0 if rng.random() < 0.5 else -1.0
    normal = np.array([-path[1], path[0]]) / length
    return start + u * path + side * ob.offset * normal


def _post_corners(ob: ObstacleSpec, centre: np.ndarray) -> np.ndarray:
    """The square post's corners (4, 2) around ``centre``."""
    half = 0.5 * ob.size
    return centre + np.array([[-half, -half], [half, -half], [half, half], [-half, half]])


def _post_clear(spec: TaskSpec, ob: ObstacleSpec, centre: np.ndarray, pose, target, chains: list[np.ndarray]) -> bool:
    """Whether a post at ``centre`` is clear of the box at the start ``pose`` and at the ``target``,
    and of the links of the arms' initial posture (``chains``, :func:`_arm_chains`)."""
    half = 0.5 * ob.size
    box_radius = 0.5 * math.hypot(*spec.scenario.object_size)
    for end in (np.asarray(pose[:2]), np.asarray(target[:2])):  # the box must be free of the post at both ends
        if np.hypot(*(centre - end)) < box_radius + half * math.sqrt(2):
            return False
    for pts in chains:
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            ab = b - a
            t = np.clip(np.dot(centre - a, ab) / max(np.dot(ab, ab), 1e-12), 0.0, 1.0)
            if np.hypot(*(a + t * ab - centre)) < half * math.sqrt(2) + 0.03:
                return False
    return True


def failure_feasible(spec: TaskSpec, episode: Episode, q_at_failure: np.ndarray, plan: DrawPlan | None = None) -> bool:
    """Whether the target stays reachable once ``episode.failure_joint`` is locked at
    ``q_at_failure`` (n, M)."""
    active = episode.active.copy()
    active[episode.failure_joint] = 0.0
    return _reachable(spec, q_at_failure, active, episode.target, plan)


# ----------------------------------------------------------------------------- planned paths
#: Smallest allowed distance (m) between the centre lines of two arms' links, or between a
#: non-grasping link and the object, on a ``collision_free`` episode's expert path: the
#: physics world's links are 0.04 m thick, plus a margin.
CLEARANCE = 0.06
_SAMPLES_PER_LINK = 6


def arm_clearance(scenario, q_path: np.ndarray, pose_path: np.ndarray) -> float:
    """Smallest distance along a path (T steps) between points of different arms' links, and
    between the object and every link but each arm's grasping end link (m).

    Each link is sampled at :data:`_SAMPLES_PER_LINK` points; a link's distance to the box is
    measured from its centre line, plus half :data:`CLEARANCE` (a link's half-thickness suffices
    there).  One compiled call (:func:`_path_clearance`): every episode draw of a
    ``collision_free`` task checks its expert path with it, ~1 ms in numpy."""
    arms = scenario.arms
    n, M = len(arms), max(a.n_joints for a in arms)
    bases = np.array([a.base for a in arms], dtype=float)
    links = np.zeros((n, M))
    for i, a in enumerate(arms):
        links[i, : a.n_joints] = a.links
    n_joints = np.array([a.n_joints for a in arms], dtype=np.int64)
    w, h = scenario.object_size
    samples = (np.arange(_SAMPLES_PER_LINK) + 0.5) / _SAMPLES_PER_LINK
    return float(_path_clearance(bases, links, n_joints, np.ascontiguousarray(q_path[:, :, :M], dtype=float),
                                 np.ascontiguousarray(pose_path, dtype=float), float(w) / 2, float(h) / 2, samples,
                                 CLEARANCE / 2))


@njit(cache=True)
def _link_points(bases, links, n_joints, q_path, samples):
    """Sample points (n, T, M S, 2) along every link of every arm at every step (joint positions as
    :func:`vd_env.kinematics.joint_positions` sums them: angles and offsets cumulated from the base)."""
    n, T, M = q_path.shape[1], q_path.shape[0], links.shape[1]
    S = samples.shape[0]
    points = np.zeros((n, T, M * S, 2))
    for i in range(n):
        for t in range(T):
            angle = 0.0
            sum_x = 0.0
            sum_y = 0.0
            x0, y0 = bases[i, 0], bases[i, 1]
            for k in range(n_joints[i]):
                angle = q_path[t, i, k] if k == 0 else angle + q_path[t, i, k]
                theta = bases[i, 2] + angle
                step_x = links[i, k] * np.cos(theta)
                step_y = links[i, k] * np.sin(theta)
                sum_x = step_x if k == 0 else sum_x + step_x
                sum_y = step_y if k == 0 else sum_y + step_y
                x1, y1 = bases[i, 0] + sum_x, bases[i, 1] + sum_y
                for r in range(S):
                    points[i, t, k * S + r, 0] = x0 + samples[r] * (x1 - x0)
                    points[i, t, k * S + r, 1] = y0 + samples[r] * (y1 - y0)
                x0, y0 = x1, y1
    return points


@njit(cache=True, inline="always")
def _box_gap2(a, b):
    """The squared gap between two boxes (lo_x, hi_x, lo_y, hi_y): no point of one is nearer a
    point of the other (0 where they overlap)."""
    gap_x = max(b[0] - a[1], a[0] - b[1], 0.0)
    gap_y = max(b[2] - a[3], a[2] - b[3], 0.0)
    return gap_x * gap_x + gap_y * gap_y


@njit(cache=True)
def _path_clearance(bases, links, n_joints, q_path, pose_path, half_w, half_h, samples, half_clearance):
    """:func:`arm_clearance` in one call: the smallest squared distance between points of two
    arms at the same step (its root), and the box's distance to each arm's inner links."""
    points = _link_points(bases, links, n_joints, q_path, samples)
    n, T, S = points.shape[0], points.shape[1], samples.shape[0]
    M = links.shape[1]
    # the bounding box of each link's points at each step, and each arm's (the union): a pair of
    # arms, or of links, whose boxes are at least the best distance so far apart cannot come
    # closer (rounding is monotone, so neither can the computed distances) and is skipped: the
    # same minimum, most pairs never compared point by point (the links of two arms that hold
    # one box are near each other at every step, so the arms' boxes alone skip little)
    link_box = np.empty((n, T, M, 4))
    box = np.empty((n, T, 4))
    for i in range(n):
        for t in range(T):
            for k in range(n_joints[i]):
                lo_x = hi_x = points[i, t, k * S, 0]
                lo_y = hi_y = points[i, t, k * S, 1]
                for p in range(k * S + 1, (k + 1) * S):
                    x, y = points[i, t, p, 0], points[i, t, p, 1]
                    lo_x, hi_x = min(lo_x, x), max(hi_x, x)
                    lo_y, hi_y = min(lo_y, y), max(hi_y, y)
                link_box[i, t, k, 0], link_box[i, t, k, 1] = lo_x, hi_x
                link_box[i, t, k, 2], link_box[i, t, k, 3] = lo_y, hi_y
                if k == 0:
                    box[i, t, 0], box[i, t, 1], box[i, t, 2], box[i, t, 3] = lo_x, hi_x, lo_y, hi_y
                else:
                    box[i, t, 0], box[i, t, 1] = min(box[i, t, 0], lo_x), max(box[i, t, 1], hi_x)
                    box[i, t, 2], box[i, t, 3] = min(box[i, t, 2], lo_y), max(box[i, t, 3], hi_y)
    best_sq = np.inf
    for i in range(n):
        for j in range(i + 1, n):
            for t in range(T):
                if _box_gap2(box[i, t], box[j, t]) >= best_sq:
                    continue
                for k in range(n_joints[i]):
                    for kk in range(n_joints[j]):
                        if _box_gap2(link_box[i, t, k], link_box[j, t, kk]) >= best_sq:
                            continue
                        for p in range(k * S, (k + 1) * S):
                            ax, ay = points[i, t, p, 0], points[i, t, p, 1]
                            for q in range(kk * S, (kk + 1) * S):
                                dx = ax - points[j, t, q, 0]
                                dy = ay - points[j, t, q, 1]
                                d = dx * dx + dy * dy
                                if d < best_sq:
                                    best_sq = d
    best = math.sqrt(best_sq)
    for i in range(n):
        inner = (n_joints[i] - 1) * S  # every link but the grasping end link
        if inner == 0:
            continue
        near = np.inf
        for t in range(T):
            c, sn = np.cos(pose_path[t, 2]), np.sin(pose_path[t, 2])
            for p in range(inner):
                rx = points[i, t, p, 0] - pose_path[t, 0]
                ry = points[i, t, p, 1] - pose_path[t, 1]
                x = c * rx + sn * ry
                y = -sn * rx + c * ry
                dx = max(abs(x) - half_w, 0.0)
                dy = max(abs(y) - half_h, 0.0)
                d = np.hypot(dx, dy)
                if d < near:
                    near = d
        best = min(best, near + half_clearance)
    return best


#: Longest expert rollout (control steps) used to check a draw's planned path.
PLAN_HORIZON = 300
#: Draws tried for a feasible path before giving up (the task's ranges are then wrong).
MAX_PATH_DRAWS = 100
#: With passable posts (``ObstacleSpec.passable``): post placements tried per planned path, and
#: paths tried.  CarryObstacle-v2 on the table's seeds: ~17 paths an episode, ~10 placements a
#: path; some paths admit none (every placement in the box's way is inside a loop of two arms).
POST_TRIES = 50
MAX_PASSABLE_DRAWS = 2000


def obstacle_in_the_way(scenario, pose_path: np.ndarray, poly: np.ndarray) -> bool:
    """Whether the box, moved along ``pose_path`` (the expert's plan), runs into the post."""
    centre = poly.mean(axis=0)
    half = 0.5 * float(np.max(poly[:, 0]) - np.min(poly[:, 0]))
    w, h = scenario.object_size
    x, y = in_box_frame(np.broadcast_to(centre, (len(pose_path), 2)), pose_path)
    return bool(np.any((np.abs(x) < w / 2 + half) & (np.abs(y) < h / 2 + half)))


def _arm_chains(scenario, q: np.ndarray) -> list[np.ndarray]:
    """Every arm's base, joint and end positions (m + 1, 2) at the posture ``q`` (n, M)."""
    return [joint_positions(arm.base, np.asarray(arm.links), np.asarray(q[i, : arm.n_joints], dtype=float))
            for i, arm in enumerate(scenario.arms)]


def arm_loops(scenario, q: np.ndarray, pose: np.ndarray) -> list[np.ndarray]:
    """The closed loop (k, 2) of each pair of arms ``i < j`` at posture ``q`` and task pose
    ``pose`` (design doc §13, eq. 13.13): base ``i``, along arm ``i``'s links to its end point,
    through the task point to arm ``j``'s end point, back along arm ``j``'s links to base ``j``,
    straight to base ``i``."""
    chains = _arm_chains(scenario, q)
    centre = np.asarray(pose[:2], dtype=float)[None]
    return [np.vstack([chains[i], centre, chains[j][::-1], chains[i][:1]])
            for i in range(len(chains)) for j in range(i + 1, len(chains))]


def loop_windings(loops: list[np.ndarray], point) -> tuple[int, ...]:
    """The winding number of ``point`` about each of ``loops`` (:func:`arm_loops`)."""
    packed = _packed_loops(loops)
    out = np.zeros(len(loops), dtype=np.int64)
    _windings(*packed, float(point[0]), float(point[1]), out)
    return tuple(int(w) for w in out)


def _packed_loops(loops: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``loops`` as one array (L, K, 2), zero-padded, and each loop's number of points (L,)."""
    points = np.zeros((len(loops), max((len(lp) for lp in loops), default=0), 2))
    for k, loop in enumerate(loops):
        points[k, : len(loop)] = loop
    return points, np.array([len(lp) for lp in loops], dtype=np.int64)


@njit(cache=True)
def _windings(points, lengths, px, py, out) -> None:
    """The winding number of ``(px, py)`` about each packed loop (:func:`_packed_loops`) into
    ``out``: the turning of the direction to each vertex, wrapped to (-pi, pi] per edge.  Compiled:
    a passable-post draw asks it some 900 times a reset (two loops' sets per candidate post)."""
    for k in range(points.shape[0]):
        total = 0.0
        prev = math.atan2(points[k, 0, 1] - py, points[k, 0, 0] - px)
        for j in range(1, lengths[k]):
            angle = math.atan2(points[k, j, 1] - py, points[k, j, 0] - px)
            total += (angle - prev + math.pi) % (2 * math.pi) - math.pi
            prev = angle
        out[k] = round(total / (2 * math.pi))


def arm_loop_windings(scenario, q: np.ndarray, pose: np.ndarray, point) -> tuple[int, ...]:
    """The winding number of ``point`` about the loop of each pair of arms ``i < j``
    (:func:`arm_loops`; design doc §13, eq. 13.13).  A motion in which no link and not the box
    touches a post at ``point`` keeps every entry; a post whose entries differ between the start
    and the target postures cannot be passed."""
    return loop_windings(arm_loops(scenario, q, pose), point)


def joint_mask(batch: int, n_arms: int, max_joints: int, entries) -> np.ndarray:
    """A (batch, n, M) joint mask, True at each ``(copy, arm, joint)`` of ``entries``."""
    mask = np.zeros((batch, n_arms, max_joints), dtype=bool)
    for copy, arm, joint in entries:
        mask[copy, arm, joint] = True
    return mask


def _roll_expert(world: VirtualWorld, path: np.ndarray, poses: np.ndarray, failure_step: int,
                 tol: tuple[float, float], periods: int, at: int) -> int:
    """The expert's plan in the one-copy ``world`` for ``periods`` periods, written into
    ``path[at:]`` and ``poses[at:]`` (:meth:`~vd_env.planner.Planner.rollout`, its rest test
    from the period after ``failure_step`` on); returns the periods written."""
    return world.planner.rollout(world.state, periods, world.substeps, path[at:], poses[at:],
                                 rest_from=failure_step - at + 1, position_tolerance=tol[0],
                                 orientation_tolerance=tol[1])


class EpisodeDrawer:
    """Draws feasible episodes of one task: for joint-failure tasks, feasible along the
    expert's path; for ``collision_free`` tasks, with an expert path whose arms stay apart;
    with obstacles, a post that stands in the planned path's way.

    The expert is rolled out in a one-copy virtual world that the drawer keeps between draws.
    """

    def __init__(self, task: TaskSpec):
        self.task = task
        self.plan = DrawPlan(task)
        self._world: VirtualWorld | None = None

    def _expert_world(self) -> VirtualWorld:
        if self._world is None:
            tm = self.task.timing
            self._world = VirtualWorld(self.task.scenario, 1, tm.control_period, planner_dt=tm.planner_dt,
                                       law=self.task.law)
        return self._world

    def draw(self, rng: np.random.Generator) -> Episode:
        """A feasible episode drawn from ``rng`` (the only randomness used)."""
        spec = self.task
        sc = spec.scenario
        failure = spec.randomise.joint_failure_time is not None and not spec.randomise.locked_joint
        post = spec.physics.obstacle
        passable = post is not None and post.passable
        for _ in range(MAX_PASSABLE_DRAWS if passable else MAX_PATH_DRAWS):
            ep = sample_episode(spec, rng, self.plan)
            whole_path = spec.randomise.collision_free or passable  # the plan to its end
            if not (failure or whole_path):
                return ep
            # Roll the expert out in the virtual world: where is the failing joint when it
            # locks, and does the path keep the arms apart?
            w = self._expert_world()
            w.reset(np.array([0]), task_pose=ep.task_pose[None], q=ep.q[None], target=ep.target[None],
                    active=ep.active[None])
            # the planned path: up to PLAN_HORIZON steps, whatever the episode's max_cycles,
            # cut short once the expert has arrived and come to rest (never before a failure)
            steps = ep.failure_step if not whole_path else max(PLAN_HORIZON, ep.failure_step)
            path = np.empty((max(steps, 0) + 1,) + w.state.q.shape[1:])
            poses = np.empty((max(steps, 0) + 1, 3))
            path[0], poses[0] = w.state.q[0], w.state.task_pose[0]
            tol = (spec.success.position_tolerance, spec.success.orientation_tolerance)
            roll = functools.partial(_roll_expert, w, path, poses, ep.failure_step, tol)
            feasible = True
            if failure and 1 <= ep.failure_step <= steps:
                n = 1 + roll(ep.failure_step - 1, 1)  # up to the period in which the joint fails
                w.step(np.zeros_like(w.state.q), planner_torque=True)
                if not failure_feasible(spec, ep, w.state.q[0], self.plan):
                    feasible = False
                else:
                    w.lock_joints(joint_mask(1, sc.n_arms, sc.max_joints, [(0, *ep.failure_joint)]))
                    path[n], poses[n] = w.state.q[0], w.state.task_pose[0]
                    n += 1
                    if n <= steps and not w.planner.at_rest(w.state, *tol):
                        n += roll(steps - n + 1, n)
            else:
                n = 1 + roll(steps, 1)
            path, poses = path[:n], poses[:n]
            if feasible and spec.randomise.collision_free:
                feasible = arm_clearance(sc, path, poses) > CLEARANCE
            if feasible and passable:  # a post in the way that no loop of two arms must pass
                feasible = self._passable_post(ep, rng, path, poses)
            elif feasible and ep.obstacles:  # the post must stand in the planned path's way
                feasible = all(obstacle_in_the_way(sc, poses, poly) for poly in ep.obstacles)
            if feasible:
                return ep
        raise RuntimeError(f"task {spec.name}: no feasible episode (joint failure / collision-free"
                           f"{' / passable post' if passable else ''}) in "
                           f"{MAX_PASSABLE_DRAWS if passable else MAX_PATH_DRAWS} draws")

    def _passable_post(self, ep: Episode, rng: np.random.Generator, path: np.ndarray, poses: np.ndarray) -> bool:
        """Place ``ep``'s post (the one drawn first, then up to :data:`POST_TRIES` - 1 new
        placements from ``rng``) where it stands in the planned path's way and its winding
        numbers about every loop of two arms agree at the path's start and end (eq. 13.13)."""
        spec, sc = self.task, self.task.scenario
        ob = spec.physics.obstacle
        assert ob is not None  # only called for a task with a passable post
        chains = _arm_chains(sc, ep.q)
        start, end = _packed_loops(arm_loops(sc, path[0], poses[0])), _packed_loops(arm_loops(sc, path[-1], poses[-1]))
        w_start, w_end = np.zeros(len(start[1]), dtype=np.int64), np.zeros(len(end[1]), dtype=np.int64)
        for k in range(POST_TRIES):
            if k == 0:  # the post sample_episode placed (clear of the box's ends and the arms)
                if not ep.obstacles:
                    continue
                poly, centre = ep.obstacles[0], None
            else:
                centre = _post_beside_path(ob, rng, ep.task_pose, ep.target)
                if centre is None:
                    continue
                poly = _post_corners(ob, centre)
            # the same tests in any order: the cheapest first
            mid = poly.mean(axis=0)
            _windings(*start, float(mid[0]), float(mid[1]), w_start)
            _windings(*end, float(mid[0]), float(mid[1]), w_end)
            if not np.array_equal(w_start, w_end) or not obstacle_in_the_way(sc, poses, poly):
                continue
            if centre is None or _post_clear(spec, ob, centre, ep.task_pose, ep.target, chains):
                ep.obstacles[:] = [poly]
                return True
        return False
