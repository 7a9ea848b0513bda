"""What a scenario's arms can reach: initial joints for a task pose, the target shortfall
with locked joints (holding arms) and along the motion (relative arms), and a posture check.
Used by ``vd-env check``, the task episode draws and the scenario generators.
"""

from __future__ import annotations

import numpy as np

from ..geometry import grasp_to_world
from ..kinematics import IKError, forward_kinematics, ik_batch, jacobian, solve_ik
from .spec import ArmSpec, Scenario


def solve_initial_joints(scenario: Scenario, task_pose, *, q_guess=None) -> np.ndarray:
    """Joints (n, M) that put every arm at its grasp when the task point is at ``task_pose``.

    Each arm's IK starts from, and stays closest to, its ``q0`` (or ``q_guess[i]``).
    Raises :class:`~vd_env.kinematics.IKError` naming the arm when one cannot reach.
    """
    q = np.zeros((scenario.n_arms, scenario.max_joints))
    for i, arm in enumerate(scenario.arms):
        guess = np.asarray(arm.q0 if q_guess is None else q_guess[i][: arm.n_joints], dtype=float)
        try:
            q[i, : arm.n_joints] = solve_ik(
                arm.base, arm.links, grasp_to_world(arm.grasp, task_pose), guess, position_only=arm.n_joints < 3
            )
        except IKError as exc:
            raise IKError(f"{arm.name}: {exc}") from None
    return q


#: Pose residual (m, rad) below which a grasp counts as reached: the episode draws' own
#: tolerance (``vd_env.tasks.episodes.REACH_TOLERANCE``), far above IK's rounding (1e-16) and
#: below anything a run would notice.
REACH_TOLERANCE = 1e-6
#: Starting postures of the least-squares search per pose: the configured one plus random
#: ones, so that a posture where the Jacobian loses rank (a stretched arm) cannot stall it.
REACH_STARTS = 32
#: Samples along a relative motion's path (task frame) checked for reach.
PATH_SAMPLES = 11


def closest_approach(arm: ArmSpec, wants, q_start, free=None) -> float:
    """Largest over the poses ``wants`` (k, 3) of the smallest pose residual ``|[dx, dy, dphi]|``
    (position only for point contacts) that ``arm`` can achieve with its locked joints
    (``free`` False) held at ``q_start``.

    Damped least squares from :data:`REACH_STARTS` postures (``q_start`` and random ones,
    from a fixed seed), the best kept: 0 up to rounding for a reachable pose, the true
    shortfall of an unreachable one unless every start stalls in a worse local minimum.
    """
    wants = np.atleast_2d(np.asarray(wants, dtype=float))
    m = arm.n_joints
    free = np.ones(m, dtype=bool) if free is None else np.asarray(free, dtype=bool)
    rng = np.random.default_rng(0)
    starts = np.broadcast_to(np.asarray(q_start, dtype=float), (REACH_STARTS, m)).copy()
    starts[1:] = np.where(free, rng.uniform(-np.pi, np.pi, (REACH_STARTS - 1, m)), starts[1:])
    worst = 0.0
    for want in wants:
        _, residual = ik_batch(arm, np.broadcast_to(want, (REACH_STARTS, 3)), starts, free=free,
                               tol=1e-13, max_iter=300)
        worst = max(worst, float(residual.min()))
    return worst


def _free_mask(arm: ArmSpec) -> np.ndarray:
    free = np.ones(arm.n_joints, dtype=bool)
    free[list(arm.fixed_joints)] = False
    return free


def target_shortfall(scenario: Scenario, target=None) -> dict[str, float]:
    """Whether each holding arm can take its grasp when the task point is at the target.

    Locked joints stay at their initial angles.  0.0 means reachable (to
    :data:`REACH_TOLERANCE`); a positive value is the norm of the smallest pose residual
    ``[dx, dy, dphi]`` (m and rad; position only for point contacts) that the arm can
    achieve (:func:`closest_approach`).  A run cannot reach a target for which any arm falls
    short.  Relative arms: see :func:`relative_shortfall`.
    """
    target = scenario.target if target is None else target
    out: dict[str, float] = {}
    for arm in scenario.arms:
        if not arm.holds_object:
            continue
        gap = closest_approach(arm, grasp_to_world(arm.grasp, target)[None], arm.q0, _free_mask(arm))
        out[arm.name] = 0.0 if gap <= REACH_TOLERANCE else gap
    return out


def relative_shortfall(scenario: Scenario, target=None) -> dict[str, tuple[float, str]]:
    """For each relative arm, whether it can follow its motion ``cX^i(s)`` (eq. 19; sampled
    along the path from start to end) with the task point at its initial pose and at the
    target: ``(shortfall, where)``, 0.0 when reachable everywhere, else the worst residual
    (as :func:`target_shortfall`) and ``"at the start pose"`` or ``"at the target"``.

    Between the two the object moves; a path reachable at both ends of the carry is what can
    be checked without running the plan.
    """
    target = scenario.target if target is None else target
    out: dict[str, tuple[float, str]] = {}
    for arm in scenario.arms:
        rm = arm.relative_motion
        if rm is None:
            continue
        s = np.linspace(0.0, 1.0, PATH_SAMPLES)[:, None]
        path = np.asarray(rm.start) + s * (np.asarray(rm.end) - np.asarray(rm.start))
        worst, where = 0.0, ""
        for pose, label in ((scenario.task_pose, "at the start pose"), (target, "at the target")):
            wants = np.array([grasp_to_world(cx, pose) for cx in path])
            gap = closest_approach(arm, wants, arm.q0, _free_mask(arm))
            if gap > REACH_TOLERANCE and gap > worst:
                worst, where = gap, label
        out[arm.name] = (worst, where)
    return out


def initial_sigma_min(scenario: Scenario) -> dict[str, float]:
    """Smallest singular value of each arm's ``H J`` (free joints) at its initial posture:
    near 0 the arm starts at a singular posture, where the planner can stall."""
    out = {}
    for arm in scenario.arms:
        rows = slice(0, 2) if arm.contact == "point" else slice(0, 3)
        J = jacobian(arm.base, arm.links, np.asarray(arm.q0))[rows] * _free_mask(arm)[None, :]
        out[arm.name] = float(np.linalg.svd(J, compute_uv=False).min())
    return out


def check_posture(scenario: Scenario, q, task_pose) -> float:
    """Largest end-point position error of ``q`` against the grasps at ``task_pose``."""
    worst = 0.0
    for i, arm in enumerate(scenario.arms):
        end = forward_kinematics(arm.base, arm.links, np.asarray(q)[i, : arm.n_joints])
        want = grasp_to_world(arm.grasp, task_pose)
        worst = max(worst, float(np.hypot(*(end[:2] - want[:2]))))
    return worst
