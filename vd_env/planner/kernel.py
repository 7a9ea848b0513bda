"""Compiled core of the virtual-dynamics planner (numba).

Why hand-written and compiled: the method's per-arm algebra is a handful of 3x3 operations
per joint chain, far too small for numpy to amortise its per-call overhead (a batched numpy
RK4 step reaches ~1,800 steps/s for one scenario).  Here every per-arm quantity is a scalar
expression, the workspace is preallocated by the caller, a whole run of RK4 steps happens
inside one call, and the batch of independent copies is spread over cores with ``prange``.

Conventions (see ``vd_env.planner.planner`` for the packing):

* ``n`` arms padded to ``M`` joints; ``n_joints[i]`` is the true count.  Loops run to
  ``n_joints[i]`` so padding is never read.
* A locked (fixed) joint has ``active == 0``: its Jacobian column is zeroed, which is
  exactly the paper's "column removed from J" (design doc §8); its torque is
  zeroed too, so its acceleration ``tau + A^T lambda`` is identically 0.
* Point contacts are handled in the rigid-grasp 3-D form with the third row and column of
  ``W = (A A^T)^-1`` zero, which is ``H^T (H J J^T H^T)^-1 H`` exactly; their third
  ``lambda`` component is therefore 0.
* Contact codes: 0 rigid, 1 point, 2 relative.  Law codes: 0 paper (eq. 22), 1 contact-spring.
* Profile codes: 0 bang-bang (eq. 38), 1 quintic.
* Arrival at a chosen time (design doc §11): per copy ``start`` (X_0) and ``arrival`` (T, 0 =
  none); the springs pull toward the quintic reference, with feed-forward before T.  A step
  that straddles T is split there.
* After each RK4 step (which is split at any profile switch inside it, :func:`next_switch`),
  :func:`project_copy` puts the copy back on its closed chains unless the caller turns it off.
* With the arms' term in the self-motion and its energy tank (design doc eqs. 13.15-13.18), each
  step's rise of ``H + U`` (:func:`energy_copy`) beyond the extra torque's work is paid from the
  copy's tank; a step the tank cannot pay for is taken again with the term in full.
"""

from __future__ import annotations

import math
from collections import namedtuple
from typing import Any

import numpy as np
from numba import njit, prange

from ..geometry import sym3_cofactors, wrap_angle_compiled
from .obstacles import A_AN, A_ET, detour_reference, joint_points, link_torques, object_force, potential_copy

RIGID, POINT, RELATIVE = 0, 1, 2
LAW_PAPER, LAW_CONTACT_SPRING = 0, 1
PROFILE_BANG_BANG, PROFILE_QUINTIC = 0, 1
#: Coupling states of an arm (design doc §12): in the reduce, released (joint spring to its
#: home posture), approaching its grasp on the object.  Free arms have lambda = 0, qddot = tau.
COUPLED, RELEASED, APPROACHING = 0, 1, 2
#: What :func:`derivatives` reports besides the accelerations: nothing (inside RK4), everything
#: (:meth:`Planner.diagnostics`), or the poses and springs alone (the env's sensing: no eigen-solve
#: where the posture is far enough from singular that its damping is certainly zero).
DIAG_NONE, DIAG_FULL, DIAG_POSES = 0, 1, 2
#: DIAG_POSES solves for the eigenvalues where ``det`` is below this many times the damping test's
#: bound: beyond it ``lambda_min >= det / (tr / 2)^2 > 4 threshold^2``, so even with the rounding of
#: the eigen-solve ``sqrt(lambda_min) > threshold`` and the damping (and every bit) equals DIAG_FULL's.
POSES_EIG_MARGIN = 4.0

#: The planner's parameters, one record per scenario (built by ``Planner._pack``); numba
#: compiles attribute access on it.  Per arm (n, ...) unless noted:
#: ``n_joints`` (n,) int, ``links`` / ``gain_b`` / ``home`` (n, M), ``base`` / ``gain_k`` /
#: ``grasp`` / ``rel_start`` / ``rel_end`` (n, 3), ``contact`` / ``rel_profile`` (n,) int,
#: ``rel_t0`` / ``rel_duration`` (n,), ``inertia`` (3,) ``M_c``, ``law`` code, Baumgarte ``kp``,
#: ``kd``, the damped inverse's ``sing_threshold``, ``sing_damping``, ``free_gain`` (n, 7);
#: avoidance (design doc §13): ``object_half`` (2,) the box's half sizes, ``avoid`` 0/1,
#: ``avoid_gain`` (len(AVOID_FIELDS),), ``obstacles`` (rows, MAX_OBSTACLES, 3) discs per copy
#: (copy ``b`` reads row ``min(b, rows - 1)``; the last row is always empty); ``ff_arms`` 1 where
#: an arrival time's feed-forward acts through the holding arms' torques, 0 on the task point (§11).
PlannerParams = namedtuple("PlannerParams", (
    "n_joints", "links", "base", "gain_k", "gain_b", "contact", "grasp", "rel_start", "rel_end", "rel_t0",
    "rel_duration", "rel_profile", "inertia", "law", "kp", "kd", "sing_threshold", "sing_damping", "home", "free_gain",
    "object_half", "avoid", "avoid_gain", "obstacles", "ff_arms"))

TWO_PI = 2.0 * math.pi
#: Task-point speed (m/s, rad/s) below which a planned path counts as at rest (:func:`rollout_periods`).
REST_SPEED = 1e-3

#: numba's ``_nrt`` (reference counting of arrays) for the per-copy functions: off.  They never
#: allocate or return an array, only take slices of their caller's, whose owners outlive the call;
#: with counting on, every array argument and slice costs an atomic increment and decrement per
#: call, which measured 45% of a serial RK4 step (5.7 against 2.0 us per copy-step on Carry, the
#: same bits).  Nothing is lost: the entry points, which own the arrays, keep counting.
COUNT_REFERENCES = False

#: :data:`COUNT_REFERENCES` given as keywords: ``_nrt`` is a private option, not in numba's typed
#: signature of ``njit``
_REFERENCES: dict[str, Any] = {"_nrt": COUNT_REFERENCES}

#: The projection's damped inverse (see :func:`project_copy`): far lighter than the dynamics'
#: (``Singularity.damping``, 0.02), so that an arm passing close to a singular posture stays on
#: the object (the object yields instead); its step is bounded (rad) for a rare large error.
PROJECTION_DAMPING = 0.002
PROJECTION_MAX_STEP = 0.1

#: The per-copy scratch, as shaped arrays with the batch first (see :func:`make_workspace`): a
#: copy's blocks are plain slices ``ws[0][b, j]``, never reshapes of one flat row (each reshape
#: costs a helper call and a reference count per RK4 step).
WS_NM = 11  # (n, M) blocks: qs, qds, acc_q, acc_qd, qdd, tau, Jx, Jy, avoidance, the step's q and qd
WS_N3 = 4  # (n, 3) blocks: lam (or the projection's cvel), cvec (cpos), lever, spare
WS_V3 = 7  # (3,) vectors: Xs, Vs, acc_X, acc_V, task_acc, the step's X and V
WS_AVOID = 8  # the (n, M) block of the avoidance torques
WS_STEP_Q, WS_STEP_QD, WS_STEP_X, WS_STEP_V = 9, 10, 5, 6  # a step's start, kept for the energy tank's redo
#: :attr:`~vd_env.planner.PlannerState.tank` of a copy whose energy tank is not filled yet: its
#: first gated RK4 step fills it with ``energy_tank`` times the energy function (design doc eq. 13.16)
TANK_UNFILLED = -1.0


def make_workspace(batch: int, n_arms: int, max_joints: int) -> tuple:
    """The kernels' scratch for ``batch`` copies: ``((B, WS_NM, n, M), (B, WS_N3, n, 3), (B, n, 6),
    (B, WS_V3, 3), (B, n, M + 1, 2))`` float64; ``(B, n, 6)`` holds each arm's symmetric ``W``, the
    last every arm's joint positions (avoidance, design doc §13)."""
    return (np.zeros((batch, WS_NM, n_arms, max_joints)), np.zeros((batch, WS_N3, n_arms, 3)),
            np.zeros((batch, n_arms, 6)), np.zeros((batch, WS_V3, 3)), np.zeros((batch, n_arms, max_joints + 1, 2)))


@njit(cache=True, inline="always")
def obstacle_row(P, b):
    """Copy ``b``'s obstacle discs (MAX_OBSTACLES, 3)."""
    rows = P.obstacles.shape[0]
    # np.int64: a prange index is unsigned, and numba unifies unsigned with signed ints as a float
    row = np.int64(b)
    return P.obstacles[row if row < rows else rows - 1]


@njit(cache=True, inline="always")
def _wrap(angle):
    """Wrap to [-pi, pi)."""
    return angle - TWO_PI * math.floor((angle + math.pi) / TWO_PI)


@njit(cache=True)
def profile_scalar(t, t_branch, t0, duration, profile):
    """Normalised progress ``s``, ``ds/dt`` and ``d2s/dt2`` of a relative motion at time t.

    Bang-bang (eq. 38): constant acceleration for the first half, constant deceleration
    for the second.  Quintic: minimum jerk, s = 10 u^3 - 15 u^4 + 6 u^5.

    The piece of the profile (rest, accelerate, decelerate, rest) is chosen at
    ``t_branch`` and evaluated at ``t``.  RK4 passes the middle of its step, so that
    stages landing exactly on a switch (t = 1 s in eq. 38) use the piece that covers
    the step: RK4 then integrates the piecewise profile exactly.
    """
    u = (t - t0) / duration
    ub = (t_branch - t0) / duration
    if ub < 0.0:
        return 0.0, 0.0, 0.0
    if ub > 1.0:
        return 1.0, 0.0, 0.0
    if profile == PROFILE_BANG_BANG:
        if ub < 0.5:
            s, sd, sdd = 2.0 * u * u, 4.0 * u, 4.0
        else:
            v = 1.0 - u
            s, sd, sdd = 1.0 - 2.0 * v * v, 4.0 * v, -4.0
    else:
        u2 = u * u
        u3 = u2 * u
        s = u3 * (10.0 - 15.0 * u + 6.0 * u2)
        sd = 30.0 * u2 * (1.0 - 2.0 * u + u2)
        sdd = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2)
    return s, sd / duration, sdd / (duration * duration)


@njit(cache=True)
def sym3_eig_min_max(a00, a01, a02, a11, a12, a22):
    """Smallest and largest eigenvalue of a symmetric 3x3 matrix (trigonometric method)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if p2 <= 1e-300:
        return q, q
    p = math.sqrt(p2 / 6.0)
    det_b = (
        b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    )
    r = det_b / (2.0 * p * p * p)
    r = min(1.0, max(-1.0, r))
    phi = math.acos(r) / 3.0
    lam_max = q + 2.0 * p * math.cos(phi)
    lam_min = q + 2.0 * p * math.cos(phi + TWO_PI / 3.0)
    return max(lam_min, 0.0), lam_max


@njit(cache=True)
def sym2_eig_min_max(a00, a01, a11):
    """Smallest and largest eigenvalue of a symmetric 2x2 matrix."""
    mean = 0.5 * (a00 + a11)
    half = math.sqrt(0.25 * (a00 - a11) * (a00 - a11) + a01 * a01)
    return max(mean - half, 0.0), mean + half


@njit(cache=True)
def _damped_mu2(lam_min, threshold, damping):
    """Adaptive damping: zero for sigma_min >= threshold, rising smoothly to damping^2."""
    sigma = math.sqrt(lam_min)
    if sigma >= threshold:
        return 0.0
    ratio = sigma / threshold
    return damping * damping * (1.0 - ratio * ratio)


@njit(cache=True, inline="always")
def grasp_pinv(kind, rx, ry, f0, f1, f2):
    """``G^+ F``: the part of a wrench ``F`` on the task point that one grasp carries, as the
    end point's wrench (eq. 22's ``G^+``; lever ``r = (rx, ry)`` from the task point).  Rigid:
    ``S^-1``; a point contact: ``(G^T G)^-1 G^T`` with ``G = S H^T``, no moment (third entry 0)."""
    if kind == RIGID:
        return f0, f1, f2 + ry * f0 - rx * f1
    g0 = f0 - ry * f2
    g1 = f1 + rx * f2
    det = 1.0 + rx * rx + ry * ry
    return ((1.0 + rx * rx) * g0 + rx * ry * g1) / det, (rx * ry * g0 + (1.0 + ry * ry) * g1) / det, 0.0


@njit(cache=True, inline="always")
def arm_kinematics(base, links, m, active, q, qd, Jx, Jy):
    """Forward kinematics of one arm, its Jacobian rows and ``Jdot qdot`` (design doc §2).

    Writes the first two Jacobian rows into ``Jx``, ``Jy`` (locked joints' columns zeroed;
    the third row is ``active`` itself) and returns ``(x, y, theta_m, (Jdot qdot)_x,
    (Jdot qdot)_y)``; the third component of ``Jdot qdot`` is 0 in the plane.
    """
    th = base[2]
    wsum = 0.0
    px = base[0]
    py = base[1]
    jdx = 0.0
    jdy = 0.0
    for k in range(m):
        th += q[k]
        wsum += qd[k]
        lc = links[k] * math.cos(th)
        ls = links[k] * math.sin(th)
        px += lc
        py += ls
        jdx -= lc * wsum * wsum
        jdy -= ls * wsum * wsum
        Jx[k] = ls
        Jy[k] = lc
    # column j sums the links from j outwards: -sum_{k>=j} L_k sin, sum_{k>=j} L_k cos
    sum_s = 0.0
    sum_c = 0.0
    for k in range(m - 1, -1, -1):
        sum_s += Jx[k]
        sum_c += Jy[k]
        Jx[k] = -sum_s * active[k]
        Jy[k] = sum_c * active[k]
    return px, py, th, jdx, jdy


# Inlined into its callers, as the projection and the evaluation are into theirs:
# a call passes every array flattened into ~8 words, and RK4 called this with ~40 arrays four times
# a step (12% of an env step at 1024 copies; the same bits).  numba inlines only calls of fewer
# than ~30 arguments (more compile to a ``*args`` call), hence the packed ``P`` and ``scratch``.
@njit(cache=True, inline="always", **_REFERENCES)
def derivatives(t, t_branch, X, V, q, qd, target, active, mode, tau_extra, planner_weight, start, arrival, P, passive,
                scratch, want_diag, diag_arm):
    """Accelerations of one copy: the task point's ``Xddot_c`` and every arm's ``qddot``.

    Implements eqs. (15)-(23) as corrected in design doc §4, coupled exactly through the
    task point (one reduce over arms, a 3x3 solve, one broadcast back).

    Writes ``task_acc`` (3), ``qdd`` (n, M), ``lam`` (n, 3), ``tau`` (n, M).  With
    ``want_diag`` :data:`DIAG_FULL` it also writes, per arm, into ``diag_arm`` (n, 12): end point (3),
    desired end point on the object (3), spring error ``X*^i - X^i`` (3), sigma_min of
    ``H J``, condition number of ``A A^T`` (inf when singular), damping mu^2 used;
    :data:`DIAG_POSES` all but sigma_min and the condition number (the same bits otherwise).
    ``passive``: the arms' potential acts in full whatever ``arm_null_space`` (the energy tank's
    fallback, design doc eq. 13.18).
    """
    n_joints, links, base, gain_k, gain_b = P.n_joints, P.links, P.base, P.gain_k, P.gain_b
    contact, grasp, rel_start, rel_end, rel_t0 = P.contact, P.grasp, P.rel_start, P.rel_end, P.rel_t0
    rel_duration, rel_profile, inertia, law, kp, kd = P.rel_duration, P.rel_profile, P.inertia, P.law, P.kp, P.kd
    sing_threshold, sing_damping, home, free_gain = P.sing_threshold, P.sing_damping, P.home, P.free_gain
    Jx, Jy, wsym, cvec, lever, tau, lam, qdd, task_acc, avoid_tau, pts, obst = scratch
    n = n_joints.shape[0]
    # avoidance (design doc §13): every arm's -dU/dq^i, and the object's wrench shared by the holding arms
    avoiding = P.avoid != 0
    holding = 0  # the arms that hold the object: they share its wrenches (eq. 13.4, §11's F_ff through the arms)
    if avoiding or (arrival > 0.0 and P.ff_arms != 0):  # the only users: the paper's step never counts
        for i in range(n):
            if contact[i] != RELATIVE and mode[i] == COUPLED:
                holding += 1
    fo0 = fo1 = fo2 = 0.0
    if avoiding:
        for i in range(n):
            joint_points(base[i], links[i], n_joints[i], q[i], pts[i])
        self_motion = P.avoid_gain[A_AN] > 0.0 and not passive
        for i in range(n):
            link_torques(i, n, n_joints, links, contact, mode, active[i], P.avoid_gain, obst, pts, self_motion,
                         avoid_tau[i])
        fo0, fo1, fo2 = object_force(X, V, target, P.object_half[0], P.object_half[1], P.avoid_gain, obst)
        if holding > 0:  # eq. 13.4: each holding arm carries an equal share
            fo0 /= holding
            fo1 /= holding
            fo2 /= holding
    c = math.cos(X[2])
    s = math.sin(X[2])
    w = V[2]
    # arrival at a chosen time (design doc §11): the springs pull toward a minimum-jerk reference
    # X_r(t) from the reset pose ``start`` to the target over [0, arrival]; feed-forward ``ff`` before it
    xr0, xr1, xr2 = target[0], target[1], target[2]
    vr0 = vr1 = vr2 = ar0 = ar1 = ar2 = 0.0
    ff = 0.0
    if arrival > 0.0:
        sr, srd, srdd = profile_scalar(t, t_branch, 0.0, arrival, PROFILE_QUINTIC)
        if t_branch <= arrival:  # after T: X_r = X* exactly
            d0, d1, d2 = target[0] - start[0], target[1] - start[1], _wrap(target[2] - start[2])
            xr0, xr1, xr2 = start[0] + sr * d0, start[1] + sr * d1, start[2] + sr * d2
            vr0, vr1, vr2, ar0, ar1, ar2 = srd * d0, srd * d1, srd * d2, srdd * d0, srdd * d1, srdd * d2
            ff = 1.0 if t_branch < arrival else 0.0
    # with ``ff_arms`` the feed-forward acts through the holding arms' torques instead: each arm's
    # tau^i gets A^T y^i (below), whose sum moves the task point as F_ff would (§11), and the
    # task point's own equation gets none; mc* is each holding arm's share of M_c Xddot_r
    ffa = 0.0
    mc0 = mc1 = mc2 = 0.0
    if ff > 0.0 and P.ff_arms != 0:
        ff = 0.0
        if holding > 0:
            ffa = 1.0
            mc0 = inertia[0] * ar0 / holding
            mc1 = inertia[1] * ar1 / holding
            mc2 = inertia[2] * ar2 / holding
    if avoiding:  # eq. 13.11: the reference goes round the obstacles (a no-op without a detour margin)
        xr0, xr1 = detour_reference(X, xr0, xr1, P.object_half[0], P.object_half[1], P.avoid_gain, obst)
    e0 = xr0 - X[0]
    e1 = xr1 - X[1]
    e2 = _wrap(xr2 - X[2])
    ct = st = 0.0
    if law != LAW_PAPER:  # the contact-point springs' target frame (a sincos per call saved otherwise)
        ct = math.cos(xr2)
        st = math.sin(xr2)

    # Reduce: M_c + sum_i S W S^T and -sum_i S W c over the holding arms.
    m00 = inertia[0]
    m11 = inertia[1]
    m22 = inertia[2]
    m01 = 0.0
    m02 = 0.0
    m12 = 0.0
    r0 = 0.0
    r1 = 0.0
    r2 = 0.0

    for i in range(n):
        mi = n_joints[i]
        kind = contact[i]
        px, py, th, jdx, jdy = arm_kinematics(base[i], links[i], mi, active[i], q[i], qd[i], Jx[i], Jy[i])
        # end-point velocity J qdot and A A^T entries
        vx = 0.0
        vy = 0.0
        vphi = 0.0
        a00 = 0.0
        a01 = 0.0
        a02 = 0.0
        a11 = 0.0
        a12 = 0.0
        a22 = 0.0
        for k in range(mi):
            jx = Jx[i, k]
            jy = Jy[i, k]
            a = active[i, k]
            vx += jx * qd[i, k]
            vy += jy * qd[i, k]
            vphi += a * qd[i, k]
            a00 += jx * jx
            a01 += jx * jy
            a02 += jx * a
            a11 += jy * jy
            a12 += jy * a
            a22 += a
        # --- where the object says the end point should be ----------------------------
        if kind == RELATIVE:
            sp, spd, spdd = profile_scalar(t, t_branch, rel_t0[i], rel_duration[i], rel_profile[i])
            d0 = rel_end[i, 0] - rel_start[i, 0]
            d1 = rel_end[i, 1] - rel_start[i, 1]
            d2 = rel_end[i, 2] - rel_start[i, 2]
            cpx = rel_start[i, 0] + d0 * sp
            cpy = rel_start[i, 1] + d1 * sp
            cphi = rel_start[i, 2] + d2 * sp
            cpdx, cpdy, cphid = d0 * spd, d1 * spd, d2 * spd
            cpddx, cpddy, cphidd = d0 * spdd, d1 * spdd, d2 * spdd
        else:
            cpx = grasp[i, 0]
            cpy = grasp[i, 1]
            cphi = grasp[i, 2]
            cpdx = cpdy = cphid = 0.0
            cpddx = cpddy = cphidd = 0.0
        rx = c * cpx - s * cpy  # lever r = R cp (world frame)
        ry = s * cpx + c * cpy
        lever[i, 0] = rx
        lever[i, 1] = ry
        rcpdx = c * cpdx - s * cpdy  # R cpdot
        rcpdy = s * cpdx + c * cpdy
        rcpddx = c * cpddx - s * cpddy  # R cpddot
        rcpddy = s * cpddx + c * cpddy
        # desired pose and velocity of the end point (attached point of the object)
        xd0 = X[0] + rx
        xd1 = X[1] + ry
        xd2 = X[2] + cphi
        vd0 = V[0] - w * ry + rcpdx
        vd1 = V[1] + w * rx + rcpdy
        vd2 = w + cphid
        # --- virtual joint torque (eq. 22 / 23, or the contact-point spring) ------------
        u0 = 0.0
        u1 = 0.0
        u2 = 0.0
        sd0 = 0.0
        sd1 = 0.0
        sd2 = 0.0
        if kind != RELATIVE:
            if law == LAW_PAPER:
                u0, u1, u2 = grasp_pinv(kind, rx, ry, gain_k[i, 0] * e0, gain_k[i, 1] * e1, gain_k[i, 2] * e2)
            else:
                # X*^i: the attached point when the task point is at its target
                sd0 = xr0 + ct * cpx - st * cpy - px
                sd1 = xr1 + st * cpx + ct * cpy - py
                u0 = gain_k[i, 0] * sd0
                u1 = gain_k[i, 1] * sd1
                if kind == RIGID:  # a point contact has no orientation spring
                    sd2 = _wrap(xr2 + cphi - th)
                    u2 = gain_k[i, 2] * sd2
        fm = mode[i]
        if avoiding and kind != RELATIVE and fm == COUPLED:  # eq. 13.4: + A^T G^+ F_o / n_h
            h0, h1, h2 = grasp_pinv(kind, rx, ry, fo0, fo1, fo2)
            u0 += h0
            u1 += h1
            u2 += h2
        if fm == APPROACHING:  # design doc §12: J^T (K_a (X_g - X^i) + D_a (Xdot_g - Xdot^i)), X_g its grasp
            u0 = free_gain[i, 0] * (xd0 - px) + free_gain[i, 3] * (vd0 - vx)
            u1 = free_gain[i, 1] * (xd1 - py) + free_gain[i, 4] * (vd1 - vy)
            u2 = free_gain[i, 2] * _wrap(xd2 - th) + free_gain[i, 5] * (vd2 - vphi)
        elif fm == RELEASED:
            u0 = u1 = u2 = 0.0
        at0 = 0.0
        at1 = 0.0
        at2 = 0.0
        for k in range(mi):
            a = active[i, k]
            if avoiding:  # eqs. 13.6-13.7: + (-dU/dq^i)
                tk = planner_weight * (Jx[i, k] * u0 + Jy[i, k] * u1 + a * u2 - gain_b[i, k] * qd[i, k]
                                       + avoid_tau[i, k])
            else:
                tk = planner_weight * (Jx[i, k] * u0 + Jy[i, k] * u1 + a * u2 - gain_b[i, k] * qd[i, k])
            tk = (tk + tau_extra[i, k]) * a
            tau[i, k] = tk
            at0 += Jx[i, k] * tk
            at1 += Jy[i, k] * tk
            at2 += a * tk
        if fm != COUPLED:  # design doc §12: a free arm's own dynamics (in absolute mode too), plus any extra torque
            kq = free_gain[i, 6] if fm == RELEASED else 0.0
            for k in range(mi):
                a = active[i, k]
                tau[i, k] = (Jx[i, k] * u0 + Jy[i, k] * u1 + a * u2 + kq * (home[i, k] - q[i, k])
                             - gain_b[i, k] * qd[i, k] + tau_extra[i, k]) * a
                if avoiding:  # a free arm keeps clear too
                    tau[i, k] += avoid_tau[i, k] * a
        # --- W = (A A^T + mu^2 I)^-1, damped only near singular postures -----------------
        mu2 = 0.0
        if kind == POINT:
            det = a00 * a11 - a01 * a01
            tr = a00 + a11
            bound = sing_threshold * sing_threshold * tr
            if want_diag == DIAG_FULL or det <= bound or (want_diag == DIAG_POSES and det <= bound * POSES_EIG_MARGIN):
                lmin, lmax = sym2_eig_min_max(a00, a01, a11)  # <=: a fully locked arm has A = 0
                mu2 = _damped_mu2(lmin, sing_threshold, sing_damping)
                if want_diag == DIAG_FULL:
                    diag_arm[i, 9] = math.sqrt(lmin)
                    diag_arm[i, 10] = lmax / lmin if lmin > 0.0 else np.inf
                if mu2 > 0.0:
                    a00 += mu2
                    a11 += mu2
                    det = a00 * a11 - a01 * a01
            w00 = a11 / det
            w01 = -a01 / det
            w11 = a00 / det
            w02 = 0.0
            w12 = 0.0
            w22 = 0.0
        else:
            c00, c01, c02, c11, c12, c22, det = sym3_cofactors(a00, a01, a02, a11, a12, a22)
            tr = a00 + a11 + a22
            # lambda_min >= det / (tr/2)^2, so the eigen-solve runs only near singularities
            bound = sing_threshold * sing_threshold * 0.25 * tr * tr
            if want_diag == DIAG_FULL or det <= bound or (want_diag == DIAG_POSES and det <= bound * POSES_EIG_MARGIN):
                lmin, lmax = sym3_eig_min_max(a00, a01, a02, a11, a12, a22)  # <=: A = 0 when fully locked
                mu2 = _damped_mu2(lmin, sing_threshold, sing_damping)
                if want_diag == DIAG_FULL:
                    diag_arm[i, 9] = math.sqrt(lmin)
                    diag_arm[i, 10] = lmax / lmin if lmin > 0.0 else np.inf
                if mu2 > 0.0:
                    a00 += mu2
                    a11 += mu2
                    a22 += mu2
                    c00, c01, c02, c11, c12, c22, det = sym3_cofactors(a00, a01, a02, a11, a12, a22)
            w00 = c00 / det
            w01 = c01 / det
            w02 = c02 / det
            w11 = c11 / det
            w12 = c12 / det
            w22 = c22 / det
        wsym[i, 0] = w00
        wsym[i, 1] = w01
        wsym[i, 2] = w02
        wsym[i, 3] = w11
        wsym[i, 4] = w12
        wsym[i, 5] = w22
        if arrival > 0.0 and kind != RELATIVE:  # -B (qdot - qdot_r), qdot_r = A^T W G^T Xdot_r (§11)
            g0, g1, g2 = vr0 - ry * vr2, vr1 + rx * vr2, vr2
            y0 = w00 * g0 + w01 * g1 + w02 * g2
            y1 = w01 * g0 + w11 * g1 + w12 * g2
            y2 = w02 * g0 + w12 * g1 + w22 * g2
            for k in range(mi):
                a = active[i, k]
                dtk = planner_weight * gain_b[i, k] * (Jx[i, k] * y0 + Jy[i, k] * y1 + a * y2) * a
                tau[i, k] += dtk
                at0 += Jx[i, k] * dtk
                at1 += Jy[i, k] * dtk
                at2 += a * dtk
            if ffa > 0.0 and fm == COUPLED:
                # F_ff through this arm (§11, ff_arms): tau^i += A^T y,
                # y = W (G^T Xddot_r + c0^i) + G^+ M_c Xddot_r / n_h, c0^i = Gdot^T Xdot_c - H Jdot qdot;
                # A A^T W = I away from singular postures, so the reduce below receives this arm's
                # G W G^T Xddot_r + G W c0^i + M_c Xddot_r / n_h of F_ff, and qddot is unchanged
                z0 = ar0 - ry * ar2 - w * w * rx - jdx
                z1 = ar1 + rx * ar2 - w * w * ry - jdy
                y0 = w00 * z0 + w01 * z1 + w02 * ar2
                y1 = w01 * z0 + w11 * z1 + w12 * ar2
                y2 = w02 * z0 + w12 * z1 + w22 * ar2
                # a point contact's G G^+ is a projection: exact no more
                h0, h1, h2 = grasp_pinv(kind, rx, ry, mc0, mc1, mc2)
                y0 += h0
                y1 += h1
                y2 += h2
                for k in range(mi):
                    a = active[i, k]
                    dtk = planner_weight * (Jx[i, k] * y0 + Jy[i, k] * y1 + a * y2) * a
                    tau[i, k] += dtk
                    at0 += Jx[i, k] * dtk
                    at1 += Jy[i, k] * dtk
                    at2 += a * dtk
        # --- c^i: everything in lambda^i = W (S^T Xddot_c + c^i) except the S^T Xddot_c --
        # Gdot^T Xdot_c and the relative-motion terms of eq. 19, Baumgarte, -H Jdot qdot, -A tau
        ep2 = _wrap(xd2 - th)
        ci0 = -w * w * rx - 2.0 * w * rcpdy + rcpddx + kp * (xd0 - px) + kd * (vd0 - vx) - jdx - at0
        ci1 = -w * w * ry + 2.0 * w * rcpdx + rcpddy + kp * (xd1 - py) + kd * (vd1 - vy) - jdy - at1
        ci2 = cphidd + kp * ep2 + kd * (vd2 - vphi) - at2
        cvec[i, 0] = ci0
        cvec[i, 1] = ci1
        cvec[i, 2] = ci2
        if fm != COUPLED:  # a free arm leaves the reduce: lambda^i = 0, qddot = tau
            for j in range(6):
                wsym[i, j] = 0.0
        if want_diag != DIAG_NONE:
            diag_arm[i, 0] = px
            diag_arm[i, 1] = py
            diag_arm[i, 2] = th
            diag_arm[i, 3] = xd0
            diag_arm[i, 4] = xd1
            diag_arm[i, 5] = xd2
            diag_arm[i, 6] = sd0
            diag_arm[i, 7] = sd1
            diag_arm[i, 8] = sd2
            diag_arm[i, 11] = mu2
        if kind != RELATIVE and fm == COUPLED:
            # P = S W;  S W S^T and S W c, with S = [[1,0,0],[0,1,0],[-ry,rx,1]]
            p20 = -ry * w00 + rx * w01 + w02
            p21 = -ry * w01 + rx * w11 + w12
            p22 = -ry * w02 + rx * w12 + w22
            m00 += w00
            m01 += w01
            m11 += w11
            m02 += -ry * w00 + rx * w01 + w02
            m12 += -ry * w01 + rx * w11 + w12
            m22 += -ry * p20 + rx * p21 + p22
            # feed-forward (§11): F_ff's sum G W c0^i, c0^i = Gdot^T Xdot_c - H Jdot qdot, cancels here
            f0 = ci0
            f1 = ci1
            if ff > 0.0:
                f0 += w * w * rx + jdx
                f1 += w * w * ry + jdy
            wc0 = w00 * f0 + w01 * f1 + w02 * ci2
            wc1 = w01 * f0 + w11 * f1 + w12 * ci2
            wc2 = w02 * f0 + w12 * f1 + w22 * ci2
            r0 -= wc0
            r1 -= wc1
            r2 -= -ry * wc0 + rx * wc1 + wc2

    if ff > 0.0:  # F_ff's (M_c + sum G W G^T) Xddot_r
        r0 += m00 * ar0 + m01 * ar1 + m02 * ar2
        r1 += m01 * ar0 + m11 * ar1 + m12 * ar2
        r2 += m02 * ar0 + m12 * ar1 + m22 * ar2
    # Task-point acceleration: the 3x3 solve.
    c00 = m11 * m22 - m12 * m12
    c01 = m02 * m12 - m01 * m22
    c02 = m01 * m12 - m02 * m11
    det = m00 * c00 + m01 * c01 + m02 * c02
    ax = (c00 * r0 + c01 * r1 + c02 * r2) / det
    ay = (c01 * r0 + (m00 * m22 - m02 * m02) * r1 + (m01 * m02 - m00 * m12) * r2) / det
    aphi = (c02 * r0 + (m01 * m02 - m00 * m12) * r1 + (m00 * m11 - m01 * m01) * r2) / det

    # Broadcast: lambda^i = W (S^T Xddot_c + c^i), qddot = tau + A^T lambda (eq. 15).
    for i in range(n):
        rx = lever[i, 0]
        ry = lever[i, 1]
        b0 = ax - ry * aphi + cvec[i, 0]
        b1 = ay + rx * aphi + cvec[i, 1]
        b2 = aphi + cvec[i, 2]
        l0 = wsym[i, 0] * b0 + wsym[i, 1] * b1 + wsym[i, 2] * b2
        l1 = wsym[i, 1] * b0 + wsym[i, 3] * b1 + wsym[i, 4] * b2
        l2 = wsym[i, 2] * b0 + wsym[i, 4] * b1 + wsym[i, 5] * b2
        lam[i, 0] = l0
        lam[i, 1] = l1
        lam[i, 2] = l2
        for k in range(n_joints[i]):
            qdd[i, k] = tau[i, k] + Jx[i, k] * l0 + Jy[i, k] * l1 + active[i, k] * l2
    task_acc[0] = ax
    task_acc[1] = ay
    task_acc[2] = aphi


@njit(cache=True, inline="always")
def _inverse_arm(kind, a00, a01, a02, a11, a12, a22, sing_threshold, damping):
    """``W = (A A^T + mu^2 I)^-1`` of one arm as its six entries ``(w00, w01, w02, w11, w12, w22)``
    (``H^T (H A A^T H^T)^-1 H`` for a point contact), damped as in :func:`derivatives` near
    singular postures; a fully locked arm (A = 0) gets ``I / mu^2``."""
    if kind == POINT:
        det = a00 * a11 - a01 * a01
        if det <= sing_threshold * sing_threshold * (a00 + a11):
            lmin, _ = sym2_eig_min_max(a00, a01, a11)
            mu2 = _damped_mu2(lmin, sing_threshold, damping)
            a00 += mu2
            a11 += mu2
            det = a00 * a11 - a01 * a01
        return a11 / det, -a01 / det, 0.0, a00 / det, 0.0, 0.0
    c00, c01, c02, c11, c12, c22, det = sym3_cofactors(a00, a01, a02, a11, a12, a22)
    tr = a00 + a11 + a22
    if det <= sing_threshold * sing_threshold * 0.25 * tr * tr:
        lmin, _ = sym3_eig_min_max(a00, a01, a02, a11, a12, a22)
        mu2 = _damped_mu2(lmin, sing_threshold, damping)
        c00, c01, c02, c11, c12, c22, det = sym3_cofactors(a00 + mu2, a01, a02, a11 + mu2, a12, a22 + mu2)
    return c00 / det, c01 / det, c02 / det, c11 / det, c12 / det, c22 / det


@njit(cache=True, inline="always", **_REFERENCES)
def project_copy(t, X, V, q, qd, active, mode, P, Jx, Jy, wsym, cpos, cvel, lever):
    """Put one copy back on its closed chains: a Gauss-Newton step on the positions and the
    projection of the velocities, both linearised at the current posture.

    The correction is the smallest in the dynamics' own metric (``M_c`` for the task point,
    unit inertia for the joints) that zeroes every arm's error ``e^i`` (the attached point's
    pose, or velocity, minus the end point's; ``H``-rows for point contacts):

        dq^i = A^T mu^i,   mu^i = W^i (e^i + S^T dX_c),
        (M_c + sum_holding S W S^T) dX_c = - sum_holding S W e^i,

    the same reduce, 3x3 solve and broadcast as :func:`derivatives` (relative arms move with the
    object but do not move it, as in eq. 16).  Near a singular posture an arm is "heavy" (W
    large) and the object yields instead of the chain opening.

    Used after every RK4 step against drift (the position step squares the step's drift; the
    velocity step is exact to first order in that drift) and, impulsively, when a joint locks:
    on a shut chain the velocity step is then exactly the constraint impulse that stops the
    joint, shared by the arm's other joints and the object in proportion to their inertia.
    Locked joints and padding never move (their columns of A are zero).
    """
    n_joints, links, base, contact, grasp = P.n_joints, P.links, P.base, P.contact, P.grasp
    rel_start, rel_end, rel_t0, rel_duration, rel_profile = (P.rel_start, P.rel_end, P.rel_t0, P.rel_duration,
                                                             P.rel_profile)
    inertia, sing_threshold = P.inertia, P.sing_threshold
    n = n_joints.shape[0]
    c = math.cos(X[2])
    s = math.sin(X[2])
    w = V[2]
    m00 = inertia[0]
    m11 = inertia[1]
    m22 = inertia[2]
    m01 = m02 = m12 = 0.0
    rp0 = rp1 = rp2 = 0.0
    rv0 = rv1 = rv2 = 0.0
    for i in range(n):
        if mode[i] != COUPLED:  # a free arm is on no chain (design doc §12)
            continue
        m = n_joints[i]
        kind = contact[i]
        cpx = grasp[i, 0]  # the end point in the task frame, eq. 19 for relative arms
        cpy = grasp[i, 1]
        cphi = grasp[i, 2]
        cpdx = cpdy = cphid = 0.0
        if kind == RELATIVE:
            sp, spd, _ = profile_scalar(t, t, rel_t0[i], rel_duration[i], rel_profile[i])
            d0 = rel_end[i, 0] - rel_start[i, 0]
            d1 = rel_end[i, 1] - rel_start[i, 1]
            d2 = rel_end[i, 2] - rel_start[i, 2]
            cpx = rel_start[i, 0] + d0 * sp
            cpy = rel_start[i, 1] + d1 * sp
            cphi = rel_start[i, 2] + d2 * sp
            cpdx, cpdy, cphid = d0 * spd, d1 * spd, d2 * spd
        rx = c * cpx - s * cpy
        ry = s * cpx + c * cpy
        lever[i, 0] = rx
        lever[i, 1] = ry
        px, py, th, _, _ = arm_kinematics(base[i], links[i], m, active[i], q[i], qd[i], Jx[i], Jy[i])
        p0 = X[0] + rx - px
        p1 = X[1] + ry - py
        p2 = _wrap(X[2] + cphi - th)
        v0 = V[0] - w * ry + c * cpdx - s * cpdy
        v1 = V[1] + w * rx + s * cpdx + c * cpdy
        v2 = w + cphid
        a00 = a01 = a02 = a11 = a12 = a22 = 0.0
        for k in range(m):
            jx = Jx[i, k]
            jy = Jy[i, k]
            a = active[i, k]
            v0 -= jx * qd[i, k]
            v1 -= jy * qd[i, k]
            v2 -= a * qd[i, k]
            a00 += jx * jx
            a01 += jx * jy
            a02 += jx * a
            a11 += jy * jy
            a12 += jy * a
            a22 += a
        cpos[i, 0] = p0
        cpos[i, 1] = p1
        cpos[i, 2] = p2
        cvel[i, 0] = v0
        cvel[i, 1] = v1
        cvel[i, 2] = v2
        w00, w01, w02, w11, w12, w22 = _inverse_arm(kind, a00, a01, a02, a11, a12, a22, sing_threshold,
                                                    PROJECTION_DAMPING)
        wsym[i, 0] = w00
        wsym[i, 1] = w01
        wsym[i, 2] = w02
        wsym[i, 3] = w11
        wsym[i, 4] = w12
        wsym[i, 5] = w22
        if kind != RELATIVE:
            q20 = -ry * w00 + rx * w01 + w02
            q21 = -ry * w01 + rx * w11 + w12
            q22 = -ry * w02 + rx * w12 + w22
            m00 += w00
            m01 += w01
            m11 += w11
            m02 += q20
            m12 += q21
            m22 += -ry * q20 + rx * q21 + q22
            wp0 = w00 * p0 + w01 * p1 + w02 * p2
            wp1 = w01 * p0 + w11 * p1 + w12 * p2
            wp2 = w02 * p0 + w12 * p1 + w22 * p2
            rp0 -= wp0
            rp1 -= wp1
            rp2 -= -ry * wp0 + rx * wp1 + wp2
            wv0 = w00 * v0 + w01 * v1 + w02 * v2
            wv1 = w01 * v0 + w11 * v1 + w12 * v2
            wv2 = w02 * v0 + w12 * v1 + w22 * v2
            rv0 -= wv0
            rv1 -= wv1
            rv2 -= -ry * wv0 + rx * wv1 + wv2
    c00, c01, c02, c11, c12, c22, det = sym3_cofactors(m00, m01, m02, m11, m12, m22)
    dx = (c00 * rp0 + c01 * rp1 + c02 * rp2) / det
    dy = (c01 * rp0 + c11 * rp1 + c12 * rp2) / det
    dphi = (c02 * rp0 + c12 * rp1 + c22 * rp2) / det
    du = (c00 * rv0 + c01 * rv1 + c02 * rv2) / det
    dv = (c01 * rv0 + c11 * rv1 + c12 * rv2) / det
    dw = (c02 * rv0 + c12 * rv1 + c22 * rv2) / det
    for i in range(n):
        if mode[i] != COUPLED:
            continue
        rx = lever[i, 0]
        ry = lever[i, 1]
        m = n_joints[i]
        # positions: mu = W (e + S^T dX), dq = A^T mu, bounded far from the chain (never in normal use)
        b0 = cpos[i, 0] + dx - ry * dphi
        b1 = cpos[i, 1] + dy + rx * dphi
        b2 = cpos[i, 2] + dphi
        y0 = wsym[i, 0] * b0 + wsym[i, 1] * b1 + wsym[i, 2] * b2
        y1 = wsym[i, 1] * b0 + wsym[i, 3] * b1 + wsym[i, 4] * b2
        y2 = wsym[i, 2] * b0 + wsym[i, 4] * b1 + wsym[i, 5] * b2
        norm2 = 0.0
        for k in range(m):
            d = Jx[i, k] * y0 + Jy[i, k] * y1 + active[i, k] * y2
            norm2 += d * d
        scale = 1.0 if norm2 <= PROJECTION_MAX_STEP * PROJECTION_MAX_STEP else PROJECTION_MAX_STEP / math.sqrt(norm2)
        for k in range(m):
            q[i, k] += scale * (Jx[i, k] * y0 + Jy[i, k] * y1 + active[i, k] * y2)
        # velocities
        b0 = cvel[i, 0] + du - ry * dw
        b1 = cvel[i, 1] + dv + rx * dw
        b2 = cvel[i, 2] + dw
        y0 = wsym[i, 0] * b0 + wsym[i, 1] * b1 + wsym[i, 2] * b2
        y1 = wsym[i, 1] * b0 + wsym[i, 3] * b1 + wsym[i, 4] * b2
        y2 = wsym[i, 2] * b0 + wsym[i, 4] * b1 + wsym[i, 5] * b2
        for k in range(m):
            qd[i, k] += Jx[i, k] * y0 + Jy[i, k] * y1 + active[i, k] * y2
    X[0] += dx
    X[1] += dy
    X[2] += dphi
    V[0] += du
    V[1] += dv
    V[2] += dw


@njit(cache=True)
def next_switch(t, t_end, contact, rel_t0, rel_duration, rel_profile):
    """The earliest instant in ``(t, t_end)`` where a relative motion's acceleration jumps
    (bang-bang: start, half-way, end; quintic: start and end), else ``t_end``.

    RK4 assumes a smooth right-hand side over its step; stepping to the switch and
    restarting there keeps it fourth order (a switch inside a step costs ~1e3 in chain error).
    """
    best = t_end
    guard = 1e-9 * (t_end - t)  # never a sliver of a step from rounding
    for i in range(contact.shape[0]):
        if contact[i] != RELATIVE:
            continue
        for frac in (0.0, 0.5, 1.0):
            if frac == 0.5 and rel_profile[i] != PROFILE_BANG_BANG:
                continue
            ts = rel_t0[i] + frac * rel_duration[i]
            if t + guard < ts < best - guard:
                best = ts
    return best


@njit(cache=True, inline="always")
def _copy_state(n_joints, X, V, q, qd, X_to, V_to, q_to, qd_to):
    """One copy's ``X, V, q, qd`` into ``X_to ... qd_to`` (an arm's joints up to ``n_joints``)."""
    for j in range(3):
        X_to[j] = X[j]
        V_to[j] = V[j]
    for i in range(n_joints.shape[0]):
        for k in range(n_joints[i]):
            q_to[i, k] = q[i, k]
            qd_to[i, k] = qd[i, k]


@njit(cache=True, inline="always")
def energy_copy(X, V, q, qd, target, mode, P, obst, pts):
    """The energy function ``H + U`` of one copy under the paper's law (eqs. 24-28, 13.10), as
    :meth:`~vd_env.planner.Planner.diagnostics` reports it: the task point's and the arms' kinetic
    energy, each holding arm's spring ``K^i`` on the task point's error to its target, and the
    avoidance potential (:func:`~vd_env.planner.obstacles.potential_copy`; ``pts`` is scratch)."""
    n_joints, contact, gain_k, inertia = P.n_joints, P.contact, P.gain_k, P.inertia
    n = n_joints.shape[0]
    e0 = target[0] - X[0]
    e1 = target[1] - X[1]
    e2 = _wrap(target[2] - X[2])
    total = 0.5 * (inertia[0] * V[0] * V[0] + inertia[1] * V[1] * V[1] + inertia[2] * V[2] * V[2])
    for i in range(n):
        for k in range(n_joints[i]):
            total += 0.5 * qd[i, k] * qd[i, k]
        if contact[i] != RELATIVE and mode[i] == COUPLED:
            total += 0.5 * (gain_k[i, 0] * e0 * e0 + gain_k[i, 1] * e1 * e1 + gain_k[i, 2] * e2 * e2)
        joint_points(P.base[i], P.links[i], n_joints[i], q[i], pts[i])
    return total + potential_copy(X, n_joints, P.links, contact, mode, P.object_half[0], P.object_half[1],
                                  P.avoid_gain, obst, pts)


@njit(cache=True, **_REFERENCES)
def _rk4_copy(b, n_steps, dt, t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight, start, arrival, P,
              project, ws, diag_dummy):
    n_joints, contact, rel_t0, rel_duration, rel_profile = (P.n_joints, P.contact, P.rel_t0, P.rel_duration,
                                                            P.rel_profile)
    n = n_joints.shape[0]
    w_nm, w_n3, w_n6, w_v3, w_pts = ws
    avoid_tau, pts, obst = w_nm[b, WS_AVOID], w_pts[b], obstacle_row(P, b)
    qs, qds, acc_q, acc_qd, qdd, tau, Jx, Jy = (w_nm[b, 0], w_nm[b, 1], w_nm[b, 2], w_nm[b, 3], w_nm[b, 4],
                                                w_nm[b, 5], w_nm[b, 6], w_nm[b, 7])
    lam, cvec, lever = w_n3[b, 0], w_n3[b, 1], w_n3[b, 2]
    wsym = w_n6[b]
    Xs, Vs, acc_X, acc_V, ta = w_v3[b, 0], w_v3[b, 1], w_v3[b, 2], w_v3[b, 3], w_v3[b, 4]
    q0, qd0, X0, V0 = w_nm[b, WS_STEP_Q], w_nm[b, WS_STEP_QD], w_v3[b, WS_STEP_X], w_v3[b, WS_STEP_V]

    Xb = X[b]
    Vb = V[b]
    qb = q[b]
    qdb = qd[b]
    tb = target[b]
    actb = active[b]
    modeb = mode[b]
    extb = tau_extra[b]
    startb = start[b]
    arrb = arrival[b]
    has_switches = False  # only relative motions switch
    for i in range(n):
        if contact[i] == RELATIVE:
            has_switches = True
    # the energy tank (design doc eqs. 13.15-13.18): a step of the arms' term in the self-motion
    # that would raise H + U by more than the tank holds is taken again with the term in full
    # (none without the planner's torque: the term is then off)
    gated = P.avoid != 0 and P.avoid_gain[A_AN] > 0.0 and P.avoid_gain[A_ET] >= 0.0 and planner_weight != 0.0
    energy = 0.0
    if gated:
        energy = energy_copy(Xb, Vb, qb, qdb, tb, modeb, P, obst, pts)
        if tank[b] < 0.0:  # TANK_UNFILLED: the copy's first step since its reset
            tank[b] = P.avoid_gain[A_ET] * energy
    for _ in range(n_steps):
        t_start = t[b]
        t_end = t_start + dt
        if gated:
            _copy_state(n_joints, Xb, Vb, qb, qdb, X0, V0, q0, qd0)
        for attempt in range(2):
            passive = attempt == 1
            t0 = t_start
            while t0 < t_end:
                t1 = next_switch(t0, t_end, contact, rel_t0, rel_duration, rel_profile) if has_switches else t_end
                if t0 + 1e-9 * dt < arrb < t1 - 1e-9 * dt:  # the arrival time ends a substep (§11)
                    t1 = arrb
                h_step = dt if (t0 == t_start and t1 == t_end) else t1 - t0  # a whole step: exactly dt
                for j in range(3):
                    acc_X[j] = 0.0
                    acc_V[j] = 0.0
                    Xs[j] = Xb[j]
                    Vs[j] = Vb[j]
                for i in range(n):
                    for k in range(n_joints[i]):
                        acc_q[i, k] = 0.0
                        acc_qd[i, k] = 0.0
                        qs[i, k] = qb[i, k]
                        qds[i, k] = qdb[i, k]
                for stage in range(4):
                    h = 0.0 if stage == 0 else (0.5 * h_step if stage < 3 else h_step)
                    weight = 1.0 if (stage == 0 or stage == 3) else 2.0
                    # the middle of the (sub)step picks the profile's piece: no stage sees a switch
                    derivatives(t0 + h, t0 + 0.5 * h_step, Xs, Vs, qs, qds, tb, actb, modeb, extb, planner_weight,
                                startb, arrb, P, passive,
                                (Jx, Jy, wsym, cvec, lever, tau, lam, qdd, ta, avoid_tau, pts, obst), DIAG_NONE,
                                diag_dummy)
                    # accumulate k_stage and form the next stage's state
                    hn = 0.5 * h_step if stage < 2 else h_step
                    for j in range(3):
                        acc_X[j] += weight * Vs[j]
                        acc_V[j] += weight * ta[j]
                    for i in range(n):
                        for k in range(n_joints[i]):
                            acc_q[i, k] += weight * qds[i, k]
                            acc_qd[i, k] += weight * qdd[i, k]
                    if stage < 3:
                        for j in range(3):
                            Xs[j] = Xb[j] + hn * Vs[j]
                            Vs[j] = Vb[j] + hn * ta[j]
                        for i in range(n):
                            for k in range(n_joints[i]):
                                qs[i, k] = qb[i, k] + hn * qds[i, k]
                                qds[i, k] = qdb[i, k] + hn * qdd[i, k]
                sixth = h_step / 6.0
                for j in range(3):
                    Xb[j] += sixth * acc_X[j]
                    Vb[j] += sixth * acc_V[j]
                for i in range(n):
                    for k in range(n_joints[i]):
                        qb[i, k] += sixth * acc_q[i, k]
                        qdb[i, k] += sixth * acc_qd[i, k]
                t0 = t1
            if project:
                project_copy(t_end, Xb, Vb, qb, qdb, actb, modeb, P, Jx, Jy, wsym, cvec, lam, lever)
            if not gated:
                break
            # eq. 13.17: the tank pays for what the step raised H + U by beyond the extra torque's
            # work (held over the step, exactly tau . (q_k+1 - q_k)); a step it cannot pay for is
            # taken again from its start with the arms' term in full (eq. 13.18)
            after = energy_copy(Xb, Vb, qb, qdb, tb, modeb, P, obst, pts)
            rise = after - energy
            for i in range(n):
                for k in range(n_joints[i]):
                    rise -= extb[i, k] * actb[i, k] * (qb[i, k] - q0[i, k])
            if rise <= tank[b] or passive:
                if rise > 0.0:
                    tank[b] = max(tank[b] - rise, 0.0)
                energy = after
                break
            _copy_state(n_joints, X0, V0, q0, qd0, Xb, Vb, qb, qdb)
        t[b] = t_end


# Two entry points over the same per-copy integrator.  They must be distinct top-level
# functions: numba's on-disk cache keys on the qualified name and source line, so two
# closures from one factory would share (and overwrite) one cache entry.
@njit(cache=True)
def rk4_steps_serial(n_steps, dt, t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight, start,
                     arrival, P, project, ws):
    """Advance every copy of the batch by ``n_steps`` classical RK4 steps, in place (one core);
    with ``project`` each step ends with :func:`project_copy`.

    As fast per copy as :func:`rk4_steps_parallel` on one thread, and it never starts numba's
    threading layer: GNU OpenMP's does not survive ``fork()`` (the worker processes of
    Gymnasium's ``AsyncVectorEnv``)."""
    diag_dummy = np.zeros((1, 1))
    for b in range(X.shape[0]):
        _rk4_copy(b, n_steps, dt, t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight, start,
                  arrival, P, project, ws, diag_dummy)


@njit(cache=True, parallel=True)
def rk4_steps_parallel(n_steps, dt, t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight, start,
                       arrival, P, project, ws):
    """As :func:`rk4_steps_serial`, with the copies spread over all cores."""
    diag_dummy = np.zeros((1, 1))
    for b in prange(X.shape[0]):
        _rk4_copy(b, n_steps, dt, t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight, start,
                  arrival, P, project, ws, diag_dummy)


@njit(cache=True)
def rollout_periods(n_periods, substeps, dt, t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight,
                    start, arrival, P, project, ws, rest_from, position_tolerance, orientation_tolerance, path_q,
                    path_pose):
    """Copy 0 over up to ``n_periods`` control periods of ``substeps`` RK4 steps (as
    :func:`rk4_steps_serial`), its joints and pose after period ``k`` written to ``path_q[k]``,
    ``path_pose[k]``; it stops after a period ``k + 1 >= rest_from`` that leaves it at rest (every
    task-point speed below :data:`REST_SPEED`, within the tolerances of its target).  Returns the periods run."""
    diag_dummy = np.zeros((1, 1))
    # np.int64: a literal 0 would make numba compile a second _rk4_copy specialised on it (41 s at install)
    first = np.int64(0)
    for k in range(n_periods):
        _rk4_copy(first, substeps, dt, t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight, start,
                  arrival, P, project, ws, diag_dummy)
        path_q[k] = q[0]
        path_pose[k] = X[0]
        if k + 1 < rest_from:
            continue
        moving = False
        for j in range(3):
            if abs(V[0, j]) >= REST_SPEED:
                moving = True
        if moving:
            continue
        pos = math.hypot(target[0, 0] - X[0, 0], target[0, 1] - X[0, 1])
        ori = abs(wrap_angle_compiled(target[0, 2] - X[0, 2]))
        if pos < position_tolerance and ori < orientation_tolerance:
            return k + 1
    return n_periods


@njit(cache=True, **_REFERENCES)
def project_one(b, t, X, V, q, qd, active, mode, P, ws):
    """:func:`project_copy` on copy ``b`` of the batch, in place (its scratch in ``ws``)."""
    w_nm, w_n3, w_n6 = ws[0], ws[1], ws[2]
    Jx, Jy = w_nm[b, 6], w_nm[b, 7]
    cvel, cpos, lever = w_n3[b, 0], w_n3[b, 1], w_n3[b, 2]
    wsym = w_n6[b]
    project_copy(t[b], X[b], V[b], q[b], qd[b], active[b], mode[b], P, Jx, Jy, wsym, cpos, cvel, lever)


@njit(cache=True)
def project_batch(copies, t, X, V, q, qd, active, mode, P, ws):
    """:func:`project_copy` on the copies ``copies`` of the batch (indices), in place."""
    for b in copies:
        project_one(b, t, X, V, q, qd, active, mode, P, ws)


@njit(cache=True, inline="always", **_REFERENCES)
def _evaluate_copy(b, t, X, V, q, qd, target, active, mode, tau_extra, planner_weight, start, arrival, P, ws,
                   out_task_acc, out_qdd, out_lam, out_tau, out_diag, diag_mode):
    """Evaluate the dynamics of copy ``b`` at its current state, with diagnostics."""
    w_nm, w_n3, w_n6 = ws[0], ws[1], ws[2]
    avoid_tau, pts, obst = w_nm[b, WS_AVOID], ws[4][b], obstacle_row(P, b)
    Jx, Jy = w_nm[b, 6], w_nm[b, 7]
    cvec, lever = w_n3[b, 1], w_n3[b, 2]
    wsym = w_n6[b]
    derivatives(t[b], t[b], X[b], V[b], q[b], qd[b], target[b], active[b], mode[b], tau_extra[b], planner_weight,
                start[b], arrival[b], P, False,
                (Jx, Jy, wsym, cvec, lever, out_tau[b], out_lam[b], out_qdd[b], out_task_acc[b], avoid_tau, pts, obst),
                diag_mode, out_diag[b])


@njit(cache=True)
def evaluate_batch(t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight, start, arrival, P, ws,
                   out_task_acc, out_qdd, out_lam, out_tau, out_diag):
    """Evaluate the dynamics of every copy at its current state, with diagnostics (one core)."""
    for b in range(X.shape[0]):
        _evaluate_copy(b, t, X, V, q, qd, target, active, mode, tau_extra, planner_weight, start, arrival, P, ws,
                       out_task_acc, out_qdd, out_lam, out_tau, out_diag, DIAG_FULL)


@njit(cache=True, parallel=True)
def evaluate_batch_parallel(t, X, V, q, qd, tank, target, active, mode, tau_extra, planner_weight, start, arrival, P,
                            ws, out_task_acc, out_qdd, out_lam, out_tau, out_diag):
    """As :func:`evaluate_batch`, with the copies spread over all cores."""
    for b in prange(X.shape[0]):
        _evaluate_copy(b, t, X, V, q, qd, target, active, mode, tau_extra, planner_weight, start, arrival, P, ws,
                       out_task_acc, out_qdd, out_lam, out_tau, out_diag, DIAG_FULL)
