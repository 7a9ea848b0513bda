"""Planar serial-arm kinematics: forward kinematics, Jacobians, the grasp inverse
kinematics (one pose in numpy) and batched IK (many poses in one compiled call).

These are the set-up and analysis routines; the planner's hot loop has its own fused
copy of the forward kinematics in :mod:`vd_env.planner.kernel`.  Notation as in
``docs/design/virtual-dynamics.md``, section 2.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .geometry import rotation, sym3_cofactors, wrap_angle


def forward_kinematics(base, links, q) -> np.ndarray:
    """End-point pose ``[x, y, theta_m]`` of a planar arm; ``q`` may carry batch dims first.

    ``theta_k = beta + q_1 + ... + q_k`` (design doc, section 2).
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


# ----------------------------------------------------------------------------- batched IK
@nb.njit(cache=True, fastmath=False)
def ik_solve(base, links, m, want0, want1, want2, q, free, position_only, tol, max_iter, J, theta):
    """Damped Newton IK of one pose: moves the first ``m`` joints ``q`` (in place, from their
    start) to reach ``(want0, want1, want2)`` from ``base`` with ``links``; joints with ``free``
    0 stay put.  ``J`` (3, >= m) and ``theta`` (>= m) are scratch.  Returns the residual."""
    rows = 2 if position_only else 3
    res = np.inf
    for _ in range(max_iter):
        acc = base[2]
        x = base[0]
        y = base[1]
        for j in range(m):
            acc += q[j]
            theta[j] = acc
            x += links[j] * np.cos(acc)
            y += links[j] * np.sin(acc)
        ex = want0 - x
        ey = want1 - y
        ep = want2 - theta[m - 1]
        ep = (ep + np.pi) % (2.0 * np.pi) - np.pi
        if position_only:
            ep = 0.0
        res = np.sqrt(ex * ex + ey * ey + ep * ep)
        if res < tol:
            break
        # Jacobian (section 2 of the design doc): column j = [-sum_{k>=j} L sin, sum_{k>=j} L cos, 1]
        ts = 0.0
        tc = 0.0
        for j in range(m - 1, -1, -1):
            ts += links[j] * np.sin(theta[j])
            tc += links[j] * np.cos(theta[j])
            J[0, j] = -ts * free[j]
            J[1, j] = tc * free[j]
            J[2, j] = free[j] if rows == 3 else 0.0
        # damped least squares: dq = J^T (J J^T + mu I)^-1 e
        mu = 1e-6 + 1e-3 * min(res, 1.0)
        a00, a01, a02 = mu, 0.0, 0.0
        a11, a12, a22 = mu, 0.0, (mu if rows == 3 else 1.0)
        for j in range(m):
            a00 += J[0, j] * J[0, j]
            a01 += J[0, j] * J[1, j]
            a02 += J[0, j] * J[2, j]
            a11 += J[1, j] * J[1, j]
            a12 += J[1, j] * J[2, j]
            a22 += J[2, j] * J[2, j]
        c00, c01, c02, c11, c12, c22, det = sym3_cofactors(a00, a01, a02, a11, a12, a22)
        y0 = (c00 * ex + c01 * ey + c02 * ep) / det
        y1 = (c01 * ex + c11 * ey + c12 * ep) / det
        y2 = (c02 * ex + c12 * ey + c22 * ep) / det
        norm = 0.0
        for j in range(m):
            d = J[0, j] * y0 + J[1, j] * y1 + J[2, j] * y2
            theta[j] = d  # reuse as the step
            norm += d * d
        scale = 1.0
        norm = np.sqrt(norm)
        if norm > 0.3:  # bounded steps far from the solution
            scale = 0.3 / norm
        for j in range(m):
            q[j] += scale * theta[j]
    return res


@nb.njit(cache=True, fastmath=False)
def _ik_batch(base, links, want, q_start, free, position_only, tol, max_iter, out_q, out_residual):
    m = links.shape[0]
    J = np.zeros((3, m))
    theta = np.zeros(m)
    for b in range(want.shape[0]):
        q = out_q[b]
        for j in range(m):
            q[j] = q_start[b, j]
        out_residual[b] = ik_solve(base, links, m, want[b, 0], want[b, 1], want[b, 2], q, free[b], position_only, tol,
                                   max_iter, J, theta)


def _rows(x, k: int, m: int) -> np.ndarray:
    """``x`` ((m,) or (k, m)) as a C-ordered float (k, m) array for :func:`_ik_batch`, which only
    reads it.  One pose (every episode draw's case) is a reshape: ``np.broadcast_to`` cost
    about half of a draw's IK time."""
    x = np.asarray(x, dtype=float)
    if k == 1 and x.shape == (m,):
        return x.reshape(1, m)
    return np.ascontiguousarray(np.broadcast_to(x, (k, m)))


def ik_batch(arm, want, q_start, *, free=None, position_only: bool | None = None,
             tol: float = 1e-10, max_iter: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Joints of ``arm`` reaching each pose in ``want`` (k, 3), from ``q_start`` (k, m).

    The reset of a vector env needs every arm's joints for many random object poses; this
    does ``k`` poses of one arm in one numba call (damped Newton, ~10 us each).  Written by
    hand: no library offers batched planar IK with locked joints.

    Args:
        free: (k, m) or (m,) mask; joints with 0 stay at ``q_start`` (locked joints).
        position_only: match position only (default: for point contacts).

    Returns:
        ``(q, residual)``: joints (k, m) and the final pose residual norm (k,) in m / rad;
        a residual above ``tol`` means the pose was not reached (unreachable or a bad start).
    """
    want = np.ascontiguousarray(np.atleast_2d(want), dtype=float)
    k, m = want.shape[0], arm.n_joints
    q_start = _rows(q_start, k, m)
    free = _rows(np.ones(m) if free is None else free, k, m)
    if position_only is None:
        position_only = arm.contact == "point"
    q = np.zeros((k, m))
    residual = np.zeros(k)
    _ik_batch(np.asarray(arm.base, dtype=float), np.asarray(arm.links, dtype=float), want, q_start, free,
              bool(position_only), float(tol), int(max_iter), q, residual)
    return q, residual
