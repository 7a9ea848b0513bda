"""Planar serial-arm kinematics and the grasp inverse kinematics (numpy).

These are the set-up and analysis routines; the planner's hot loop has its own fused
copy of the forward kinematics in :mod:`vd_env.planner.kernel`.
"""

from __future__ import annotations

import numpy as np

from .scenario import wrap_angle


def rotation(phi: float) -> np.ndarray:
    """The 2-D rotation matrix ``R(phi)``."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def forward_kinematics(base, links, q) -> np.ndarray:
    """End-point pose ``[x, y, theta_m]`` of a planar arm; ``q`` may carry batch dims first.

    ``theta_k = beta + q_1 + ... + q_k`` (design note, "Notation").
    """
    q = np.asarray(q, dtype=float)
    links = np.asarray(links, dtype=float)
    theta = base[2] + np.cumsum(q, axis=-1)
    x = base[0] + np.sum(links * np.cos(theta), axis=-1)
    y = base[1] + np.sum(links * np.sin(theta), axis=-1)
    return np.stack([x, y, theta[..., -1]], axis=-1)


def joint_positions(base, links, q) -> np.ndarray:
    """Positions of the base, every joint and the end point: shape ``(..., m + 1, 2)``."""
    q = np.asarray(q, dtype=float)
    theta = base[2] + np.cumsum(q, axis=-1)
    steps = np.stack([links * np.cos(theta), links * np.sin(theta)], axis=-1)
    origin = np.broadcast_to(np.asarray(base[:2], dtype=float), steps[..., :1, :].shape)
    return np.concatenate([origin, origin + np.cumsum(steps, axis=-2)], axis=-2)


def jacobian(base, links, q) -> np.ndarray:
    """Jacobian ``J`` (3 x m): column j is ``[-sum_{k>=j} L_k sin, sum_{k>=j} L_k cos, 1]``."""
    q = np.asarray(q, dtype=float)
    links = np.asarray(links, dtype=float)
    theta = base[2] + np.cumsum(q)
    ls = links * np.sin(theta)
    lc = links * np.cos(theta)
    tail_s = np.cumsum(ls[::-1])[::-1]
    tail_c = np.cumsum(lc[::-1])[::-1]
    return np.stack([-tail_s, tail_c, np.ones_like(q)])


def grasp_from_posture(base, links, q, task_pose) -> np.ndarray:
    """The grasp ``cX^i = [R^T (p^i - p_c), theta_m - phi_c]`` read off a posture."""
    end = forward_kinematics(base, links, q)
    rel = rotation(task_pose[2]).T @ (end[:2] - np.asarray(task_pose[:2], dtype=float))
    return np.array([rel[0], rel[1], float(wrap_angle(end[2] - task_pose[2]))])


def grasp_to_world(grasp, task_pose) -> np.ndarray:
    """World pose of a grasp point: ``[p_c + R cp, phi_c + cphi]``."""
    p = np.asarray(task_pose[:2], dtype=float) + rotation(task_pose[2]) @ np.asarray(grasp[:2], dtype=float)
    return np.array([p[0], p[1], task_pose[2] + grasp[2]])


class IKError(ValueError):
    """The requested end-point pose cannot be reached."""


def solve_ik(
    base,
    links,
    target_pose,
    q_guess,
    *,
    position_only: bool = False,
    free=None,
    tol: float = 1e-12,
    max_iter: int = 200,
) -> np.ndarray:
    """Joint vector reaching ``target_pose`` that is closest to ``q_guess``.

    Minimises ``|q - q_guess|^2`` subject to ``FK(q) = target`` by the projected Newton
    iteration ``q += J^+ err + (I - J^+ J)(q_guess - q)``: its fixed points satisfy the
    constraint with ``q - q_guess`` orthogonal to the constraint's null space, the
    first-order condition of the nearest solution.  Joints with ``free[j] == False`` stay
    at ``q_guess[j]`` (locked joints).  Raises :class:`IKError` when the iteration does not
    reach ``tol``.
    """
    links = np.asarray(links, dtype=float)
    q_guess = np.asarray(q_guess, dtype=float)
    target_pose = np.asarray(target_pose, dtype=float)
    rows = slice(0, 2) if position_only else slice(0, 3)
    reach = float(np.sum(np.abs(links)))
    dist = float(np.hypot(*(target_pose[:2] - np.asarray(base[:2], dtype=float))))
    if dist > reach:
        raise IKError(f"the grasp point is {dist:.4f} m from the base, beyond the arm's reach of {reach:.4f} m")
    q = q_guess.copy()
    err_norm = np.inf
    for _ in range(max_iter):
        err = target_pose - forward_kinematics(base, links, q)
        err[2] = wrap_angle(err[2])
        err = err[rows]
        err_norm = float(np.linalg.norm(err))
        J = jacobian(base, links, q)[rows]
        if free is not None:
            J = J * np.asarray(free, dtype=float)[None, :]
        if err_norm < tol:
            break
        # The correction uses a damped pseudo-inverse (robust near singular postures); the
        # pull towards the guess uses the exact null-space projector, so that it never
        # disturbs the constraint to first order.
        damping = min(err_norm, 1.0) * 1e-3
        J_damped = J.T @ np.linalg.inv(J @ J.T + damping * np.eye(J.shape[0]))
        null = np.eye(len(q)) - np.linalg.pinv(J) @ J
        if free is not None:
            null = null * np.asarray(free, dtype=float)[:, None]
        step = J_damped @ err + null @ (q_guess - q)
        # keep Newton steps bounded far from the solution
        step_norm = np.linalg.norm(step)
        if step_norm > 0.5:
            step *= 0.5 / step_norm
        q = q + step
    if not np.isfinite(err_norm) or err_norm >= max(tol, 1e-10):
        raise IKError(f"inverse kinematics did not converge (residual {err_norm:.2e})")
    return q
