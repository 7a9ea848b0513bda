"""Batched inverse kinematics for many grasp poses at once (compiled).

The environment resets many copies at a time, each needing every arm's joints for a random
object pose and a reachability check of a random target.  :func:`vd_env.kinematics.solve_ik`
does one pose in Python; this module does ``k`` poses of one arm in one numba call
(damped Newton, ~10 us each), so a vector env's autoreset stays cheap.

Hand-written because the solve is a few lines of 3x3 algebra per iteration; no library
offers batched planar IK with locked joints.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .scenario import ArmSpec


@nb.njit(cache=True, fastmath=False)
def _ik_batch(base, links, want, q_start, free, position_only, tol, max_iter, out_q, out_residual):
    k = want.shape[0]
    m = links.shape[0]
    rows = 2 if position_only else 3
    J = np.zeros((3, m))
    theta = np.zeros(m)
    for b in range(k):
        q = out_q[b]
        for j in range(m):
            q[j] = q_start[b, j]
        res = np.inf
        for it in range(max_iter):
            acc = base[2]
            x = base[0]
            y = base[1]
            for j in range(m):
                acc += q[j]
                theta[j] = acc
                x += links[j] * np.cos(acc)
                y += links[j] * np.sin(acc)
            ex = want[b, 0] - x
            ey = want[b, 1] - y
            ep = want[b, 2] - theta[m - 1]
            ep = (ep + np.pi) % (2.0 * np.pi) - np.pi
            if position_only:
                ep = 0.0
            res = np.sqrt(ex * ex + ey * ey + ep * ep)
            if res < tol:
                break
            # Jacobian (design note): column j = [-sum_{k>=j} L sin, sum_{k>=j} L cos, 1]
            ts = 0.0
            tc = 0.0
            for j in range(m - 1, -1, -1):
                ts += links[j] * np.sin(theta[j])
                tc += links[j] * np.cos(theta[j])
                J[0, j] = -ts * free[b, j]
                J[1, j] = tc * free[b, j]
                J[2, j] = free[b, j] if rows == 3 else 0.0
            # damped least squares: dq = J^T (J J^T + mu I)^-1 e
            mu = 1e-6 + 1e-3 * min(res, 1.0)
            a00 = mu; a01 = 0.0; a02 = 0.0; a11 = mu; a12 = 0.0; a22 = mu if rows == 3 else 1.0
            for j in range(m):
                a00 += J[0, j] * J[0, j]; a01 += J[0, j] * J[1, j]; a02 += J[0, j] * J[2, j]
                a11 += J[1, j] * J[1, j]; a12 += J[1, j] * J[2, j]; a22 += J[2, j] * J[2, j]
            c00 = a11 * a22 - a12 * a12
            c01 = a02 * a12 - a01 * a22
            c02 = a01 * a12 - a02 * a11
            c11 = a00 * a22 - a02 * a02
            c12 = a01 * a02 - a00 * a12
            c22 = a00 * a11 - a01 * a01
            det = a00 * c00 + a01 * c01 + a02 * c02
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
        out_residual[b] = res


def ik_batch(arm: ArmSpec, want, q_start, *, free=None, position_only: bool | None = None,
             tol: float = 1e-10, max_iter: int = 100) -> tuple[np.ndarray, np.ndarray]:
    """Joints of ``arm`` reaching each pose in ``want`` (k, 3), from ``q_start`` (k, m).

    Args:
        free: (k, m) or (m,) mask; joints with 0 stay at ``q_start`` (locked joints).
        position_only: match position only (default: for point contacts).

    Returns:
        ``(q, residual)``: joints (k, m) and the final pose residual norm (k,) in m / rad;
        a residual above ``tol`` means the pose was not reached (unreachable or a bad start).
    """
    want = np.ascontiguousarray(np.atleast_2d(want), dtype=float)
    k, m = want.shape[0], arm.n_joints
    q_start = np.ascontiguousarray(np.broadcast_to(np.asarray(q_start, dtype=float), (k, m)))
    free = np.ascontiguousarray(np.broadcast_to(np.ones(m) if free is None else np.asarray(free, dtype=float), (k, m)))
    if position_only is None:
        position_only = arm.contact == "point"
    q = np.zeros((k, m))
    residual = np.zeros(k)
    _ik_batch(np.asarray(arm.base, dtype=float), np.asarray(arm.links, dtype=float), want, q_start, free,
              bool(position_only), float(tol), int(max_iter), q, residual)
    return q, residual
