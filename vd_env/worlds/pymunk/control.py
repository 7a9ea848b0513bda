"""Compiled pieces of the physics world's tracking controller (numba).

* :func:`reference_period`: cubic-Hermite interpolation of the planner's knots (one per
  planner step) to every physics substep of a control period, and the object wrench each
  holding arm should supply (minimum-norm share of the reference object's inverse
  dynamics, plus the internal squeeze of friction grasps).
* :func:`substep_torques`: the computed-torque law at one physics substep, from measured
  link-body angles and angular velocities to body torques.

Shapes: ``n`` arms padded to ``M`` joints; ``S`` substeps; ``P`` planner steps per period.
Per-arm share codes: 0 rigid (force and moment), 1 point or friction (force only), 2 none
(relative arms, broken grasps).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from ...geometry import sym3_cofactors

#: no reference counting in the kernels run at every physics substep (as the planner's per-copy
#: kernels), given as keywords: ``_nrt`` is a private option, not in numba's typed signature of ``njit``
UNCOUNTED: dict[str, Any] = {"_nrt": False}

SHARE_RIGID, SHARE_POINT, SHARE_NONE = 0, 1, 2


@njit(cache=True)
def _hermite(s, h, y0, v0, y1, v1):
    """Value, derivative and second derivative of the cubic Hermite segment at ``s`` in [0, 1]."""
    s2 = s * s
    s3 = s2 * s
    y = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * v0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * h * v1
    yd = (6 * s2 - 6 * s) / h * y0 + (3 * s2 - 4 * s + 1) * v0 + (-6 * s2 + 6 * s) / h * y1 + (3 * s2 - 2 * s) * v1
    ydd = (12 * s - 6) / (h * h) * y0 + (6 * s - 4) / h * v0 + (-12 * s + 6) / (h * h) * y1 + (6 * s - 2) / h * v1
    return y, yd, ydd


@njit(cache=True)
def _locate(tau, h, P):
    k = int(math.floor(tau / h))
    if k < 0:
        k = 0
    if k > P - 1:
        k = P - 1
    s = (tau - k * h) / h
    return k, s


@njit(cache=True)
def _inv3(a, out):
    """Inverse of the symmetric 3x3 ``a`` (Tikhonov-regularised) into ``out``."""
    eps = 1e-10 * (a[0, 0] + a[1, 1] + a[2, 2] + 1e-12)
    a00 = a[0, 0] + eps
    a11 = a[1, 1] + eps
    a22 = a[2, 2] + eps
    a01, a02, a12 = a[0, 1], a[0, 2], a[1, 2]
    c00, c01, c02, c11, c12, c22, det = sym3_cofactors(a00, a01, a02, a11, a12, a22)
    out[0, 0] = c00 / det
    out[0, 1] = c01 / det
    out[0, 2] = c02 / det
    out[1, 0] = c01 / det
    out[1, 1] = c11 / det
    out[1, 2] = c12 / det
    out[2, 0] = c02 / det
    out[2, 1] = c12 / det
    out[2, 2] = c22 / det


@njit(cache=True)
def _grasp_map_apply(share, lever, vec, out):
    """``out = G vec`` (3,) for stacked per-arm wrenches ``vec`` (n, 3)."""
    out[0] = 0.0
    out[1] = 0.0
    out[2] = 0.0
    for i in range(share.shape[0]):
        if share[i] == SHARE_NONE:
            continue
        fx, fy = vec[i, 0], vec[i, 1]
        out[0] += fx
        out[1] += fy
        out[2] += lever[i, 0] * fy - lever[i, 1] * fx
        if share[i] == SHARE_RIGID:
            out[2] += vec[i, 2]


@njit(cache=True)
def _grasp_map_transpose(share, lever, w, out):
    """``out = G^T w`` as per-arm wrenches (n, 3); zero rows for arms that do not hold."""
    for i in range(share.shape[0]):
        if share[i] == SHARE_NONE:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0
            continue
        out[i, 0] = w[0] - lever[i, 1] * w[2]
        out[i, 1] = w[1] + lever[i, 0] * w[2]
        out[i, 2] = w[2] if share[i] == SHARE_RIGID else 0.0


@njit(cache=True)
def reference_period(knot_q, knot_qd, knot_X, knot_V, h, dt, n_sub, share, grasp, squeeze_dir,
                     obj_mass, obj_moment, gravity, feedforward,
                     out_q, out_qd, out_qdd, out_lam):
    """Interpolate the planner's knots to every substep and share the object's dynamics.

    Args:
        knot_q, knot_qd: (B, P + 1, n, M) planner joint angles/velocities at its steps.
        knot_X, knot_V: (B, P + 1, 3) planner task-point pose/velocity.
        h, dt: planner step and physics step; ``n_sub`` substeps per period.
        share: (B, n) share codes (see the module docstring).
        grasp: (n, 3) grasp offsets in the task frame (lever arms).
        squeeze_dir: (B, n, 2) squeeze force of each friction arm in the task frame (N).
        obj_mass, obj_moment, gravity: the object's physics.
        feedforward: if False the object share is zero (the squeeze stays).
        out_q, out_qd, out_qdd: (B, S, n, M) reference angle at ``(j - 1/2) dt``, velocity
            at ``j dt`` and acceleration at ``(j + 1/2) dt`` for substep j: pymunk's step
            moves positions with the previous velocity before updating velocities, so after
            a step the body angle lags the body angular velocity by half a step.
        out_lam: (B, S, n, 3) wrench each arm should apply on the object at ``(j + 1/2) dt``
            (world frame: force x, y and moment).
    """
    B = knot_q.shape[0]
    P = knot_q.shape[1] - 1
    n = knot_q.shape[2]
    M = knot_q.shape[3]
    lever = np.zeros((n, 2))
    wrench = np.zeros(3)
    gg = np.zeros((3, 3))
    ggi = np.zeros((3, 3))
    tmp3 = np.zeros(3)
    sq = np.zeros((n, 3))
    sq_proj = np.zeros((n, 3))
    lam = np.zeros((n, 3))
    for b in range(B):
        for j in range(n_sub):
            # pymunk moves positions with the velocity of the previous step, then updates the
            # velocities: after substep j the body velocity is the node velocity v(j dt) but
            # the position is half a substep behind, q((j - 1/2) dt), and the torque of
            # substep j takes the velocity from node j to node j + 1 (mid-point (j + 1/2) dt)
            tau0 = j * dt
            kq, sq_ = _locate(tau0 - 0.5 * dt, h, P)
            kv, sv = _locate(tau0, h, P)
            k, s = _locate(tau0 + 0.5 * dt, h, P)
            for i in range(n):
                for m in range(M):
                    y, yd, ydd = _hermite(sq_, h, knot_q[b, kq, i, m], knot_qd[b, kq, i, m],
                                          knot_q[b, kq + 1, i, m], knot_qd[b, kq + 1, i, m])
                    out_q[b, j, i, m] = y
                    y, yd, ydd = _hermite(sv, h, knot_q[b, kv, i, m], knot_qd[b, kv, i, m],
                                          knot_q[b, kv + 1, i, m], knot_qd[b, kv + 1, i, m])
                    out_qd[b, j, i, m] = yd
                    y, yd, ydd = _hermite(s, h, knot_q[b, k, i, m], knot_qd[b, k, i, m],
                                          knot_q[b, k + 1, i, m], knot_qd[b, k + 1, i, m])
                    out_qdd[b, j, i, m] = ydd
            # object pose and acceleration at the mid-point
            phi, _, alpha = _hermite(s, h, knot_X[b, k, 2], knot_V[b, k, 2], knot_X[b, k + 1, 2], knot_V[b, k + 1, 2])
            _, _, ax = _hermite(s, h, knot_X[b, k, 0], knot_V[b, k, 0], knot_X[b, k + 1, 0], knot_V[b, k + 1, 0])
            _, _, ay = _hermite(s, h, knot_X[b, k, 1], knot_V[b, k, 1], knot_X[b, k + 1, 1], knot_V[b, k + 1, 1])
            c = math.cos(phi)
            sn = math.sin(phi)
            any_hold = False
            for i in range(n):
                lever[i, 0] = c * grasp[i, 0] - sn * grasp[i, 1]
                lever[i, 1] = sn * grasp[i, 0] + c * grasp[i, 1]
                sq[i, 0] = c * squeeze_dir[b, i, 0] - sn * squeeze_dir[b, i, 1]
                sq[i, 1] = sn * squeeze_dir[b, i, 0] + c * squeeze_dir[b, i, 1]
                sq[i, 2] = 0.0
                if share[b, i] != SHARE_NONE:
                    any_hold = True
            for i in range(n):
                lam[i, 0] = 0.0
                lam[i, 1] = 0.0
                lam[i, 2] = 0.0
            if any_hold:
                # G G^T = sum_i G_i G_i^T
                for r in range(3):
                    for q in range(3):
                        gg[r, q] = 0.0
                for i in range(n):
                    if share[b, i] == SHARE_NONE:
                        continue
                    rx, ry = lever[i, 0], lever[i, 1]
                    gg[0, 0] += 1.0
                    gg[1, 1] += 1.0
                    gg[0, 2] += -ry
                    gg[1, 2] += rx
                    gg[2, 2] += rx * rx + ry * ry
                    if share[b, i] == SHARE_RIGID:
                        gg[2, 2] += 1.0
                gg[2, 0] = gg[0, 2]
                gg[2, 1] = gg[1, 2]
                _inv3(gg, ggi)
                if feedforward:
                    wrench[0] = obj_mass * (ax - gravity[0])
                    wrench[1] = obj_mass * (ay - gravity[1])
                    wrench[2] = obj_moment * alpha
                    for r in range(3):
                        tmp3[r] = ggi[r, 0] * wrench[0] + ggi[r, 1] * wrench[1] + ggi[r, 2] * wrench[2]
                    _grasp_map_transpose(share[b], lever, tmp3, lam)
                # squeeze: (I - G^+ G) sq, only its null-space (internal) part
                _grasp_map_apply(share[b], lever, sq, wrench)
                for r in range(3):
                    tmp3[r] = ggi[r, 0] * wrench[0] + ggi[r, 1] * wrench[1] + ggi[r, 2] * wrench[2]
                _grasp_map_transpose(share[b], lever, tmp3, sq_proj)
                for i in range(n):
                    if share[b, i] == SHARE_NONE:
                        continue
                    for r in range(3):
                        lam[i, r] += sq[i, r] - sq_proj[i, r]
            for i in range(n):
                for r in range(3):
                    out_lam[b, j, i, r] = lam[i, r]


@njit(cache=True)
def substep_torques(state, stride, off_a, off_w, rows, q_ref, qd_ref, qdd_ref, lam, active, base_angle, offsets,
                    n_joints, links, mass, moment, gravity, omega, zeta, damping, limit, out_body, out_joint):
    """:func:`substep_torques_into` with its own scratch."""
    substep_torques_into(state, stride, off_a, off_w, rows, q_ref, qd_ref, qdd_ref, lam, active, base_angle, offsets,
                         n_joints, links, mass, moment, gravity, omega, zeta, damping, limit, out_body, out_joint,
                         np.empty((6, links.shape[1])))


@njit(cache=True, **UNCOUNTED)
def substep_torques_into(state, stride, off_a, off_w, rows, q_ref, qd_ref, qdd_ref, lam, active, base_angle, offsets,
                         n_joints, links, mass, moment, gravity, omega, zeta, damping, limit, out_body, out_joint,
                         scratch):
    """Computed-torque tracking law at one substep of one copy (``scratch``: (6, M) floats; no
    reference counting, as the planner's per-copy kernels: it runs at every physics substep).

    Args:
        state: flat body records (pymunk batch layout): link ``l`` (arms in order, ``L``
            links) has its angle at ``state[rows[l] * stride + off_a]`` and its angular
            velocity at ``state[rows[l] * stride + off_w]``.
        q_ref, qd_ref, qdd_ref: (n, M) reference at this substep.
        lam: (n, 3) wrench each arm should apply on the object (world frame).
        active: (n, M) 1 for free joints.
        base_angle: (n,) base angles; offsets: (n,) index of each arm's first link in ``ang``.
        links, mass, moment: (n, M) link lengths, masses, moments about the centre.
        gravity: (2,); omega, zeta: tracking gains; damping: joint viscous friction ``c``;
            limit: (n, M) torque limits.
        out_body: body torques by record: link ``l``'s at ``out_body[rows[l]]`` (other
            entries untouched); out_joint: (n, M) actuator torques.

    Per joint the actuator applies ``tau = ID(q, qd, qdd_ref + omega^2 (q_ref - q) +
    2 zeta omega (qd_ref - qd); end wrench lam) + c qd_ref``, zero at locked joints, clipped
    to the limits; the joint's passive friction adds ``-c qd``.  Joint k pushes link k by
    ``+tau_k`` and link k-1 by ``-tau_k``.
    """
    n = n_joints.shape[0]
    kp = omega * omega
    kd = 2.0 * zeta * omega
    gx, gy = gravity[0], gravity[1]
    cs, sn, al, acx, acy, out_damp = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], scratch[5]
    for i in range(n):
        m_i = n_joints[i]
        o = offsets[i]
        theta_prev = base_angle[i]
        w_prev = 0.0
        om = 0.0
        alpha = 0.0
        jx = 0.0
        jy = 0.0
        for k in range(m_i):
            r = rows[o + k] * stride
            theta = state[r + off_a]
            w = state[r + off_w]
            q = theta - theta_prev
            qd = w - w_prev
            theta_prev = theta
            w_prev = w
            if active[i, k] > 0.0:
                acc = qdd_ref[i, k] + kp * (q_ref[i, k] - q) + kd * (qd_ref[i, k] - qd)
            else:
                acc = 0.0
            om = w
            alpha += acc
            c = math.cos(theta)
            s = math.sin(theta)
            L = links[i, k]
            ex = -alpha * s - om * om * c
            ey = alpha * c - om * om * s
            acx[k] = jx + 0.5 * L * ex
            acy[k] = jy + 0.5 * L * ey
            jx += L * ex
            jy += L * ey
            cs[k] = c
            sn[k] = s
            al[k] = alpha
        fx = lam[i, 0]
        fy = lam[i, 1]
        tn = lam[i, 2]
        for k in range(m_i - 1, -1, -1):
            m = mass[i, k]
            L = links[i, k]
            Fx = m * (acx[k] - gx) + fx
            Fy = m * (acy[k] - gy) + fy
            tk = moment[i, k] * al[k] + tn + 0.5 * L * (cs[k] * Fy - sn[k] * Fx) + 0.5 * L * (cs[k] * fy - sn[k] * fx)
            fx, fy, tn = Fx, Fy, tk
            out_joint[i, k] = tk
        for k in range(m_i):
            if active[i, k] > 0.0:
                tk = out_joint[i, k] + damping * qd_ref[i, k]
                lim = limit[i, k]
                if tk > lim:
                    tk = lim
                elif tk < -lim:
                    tk = -lim
                elif not (tk == tk):  # NaN (a diverged reference): apply nothing
                    tk = 0.0
            else:
                tk = 0.0
            out_joint[i, k] = tk
        # passive viscous joint friction, outside the actuator's limit
        w_prev = 0.0
        for k in range(m_i):
            w = state[rows[o + k] * stride + off_w]
            qd = w - w_prev
            w_prev = w
            out_damp[k] = -damping * qd if active[i, k] > 0.0 else 0.0
        for k in range(m_i):
            nxt = out_joint[i, k + 1] + out_damp[k + 1] if k + 1 < m_i else 0.0
            out_body[rows[o + k]] = out_joint[i, k] + out_damp[k] - nxt
