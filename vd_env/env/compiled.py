"""The environment step in compiled code (numba).

:class:`~vd_env.env.core.MultiArmCore` has two paths: a generic one over any
:class:`~vd_env.worlds.World` (numpy around the world's ``step`` and ``snapshot``), and this
one.  For the virtual world the whole step: actions -> torques -> RK4 with the chain
projection (design doc §5, §7) -> joint failures (§8) and joins (§12) -> sensing ->
observation, reward, termination and info arrays, for the whole batch in
:func:`step_batch_serial` (or ``_parallel``).  For a world that steps itself and keeps the
planner's state of what it measures (pymunk), the parts on either side of its step:
:func:`act_batch` (actions -> torques) and :func:`finish_batch` (sensing -> infos, with the
world's grasp table ``grasps``).  Everything is written into arrays the core allocates once
(:class:`~vd_env.env.fast.CompiledStep`).

It is the generic path's arithmetic, operation for operation, so that both give the same bits:

* the state advances through the planner's own :func:`~vd_env.planner.kernel._rk4_copy`,
  :func:`~vd_env.planner.kernel.project_copy` and :func:`~vd_env.planner.kernel._evaluate_copy`;
* numpy's reductions are replayed in numpy's order: :func:`_np_sum` is numpy's pairwise sum
  of a contiguous run (eight accumulators from eight entries on), :func:`_np_wrap` its
  ``mod``-based :func:`~vd_env.geometry.wrap_angle`, :func:`_np_round9` ``np.round(x, 9)``;
* products keep Python's left-to-right grouping (``a * b * c`` is ``(a * b) * c``).

``tests/test_compiled_step.py`` runs both paths side by side over whole episodes.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit, prange

from ..geometry import wrap_angle_compiled as _np_wrap
from ..planner.kernel import (
    APPROACHING,
    COUNT_REFERENCES,
    COUPLED,
    DIAG_POSES,
    POINT,
    _evaluate_copy,
    _rk4_copy,
    obstacle_row,
    project_one,
)
from ..planner.obstacles import A_RL, PHYSICAL_LINK_RADIUS, smallest_clearance
from .layout import (
    ANGULAR_VELOCITY_SCALE,
    BASE_SCALE,
    ERROR_SCALE,
    FORCE_SCALE,
    OFFSET_SCALE,
    QD_SCALE,
    STATE_LIMIT,
    VELOCITY_SCALE,
)

#: numba's reference counting in the per-copy kernels (:data:`~vd_env.planner.kernel.COUNT_REFERENCES`),
#: given as keywords: ``_nrt`` is a private option, not in numba's typed signature of ``njit``
_REFERENCES: dict[str, Any] = {"_nrt": COUNT_REFERENCES}

#: Layout of the float configuration vector ``cf`` (:class:`~vd_env.env.fast.CompiledStep` fills
#: it from the task): a vector indexed by these names rather than a record of scalars, because
#: the env's ``max_cycles`` may change between steps and a vector is one argument to type per call.
(CF_SCALE, CF_PLANNER_WEIGHT, CF_POS_TOL, CF_ORI_TOL, CF_MAX_CERR, CF_MAX_SPEED, CF_POS_SCALE, CF_ORI_SCALE,
 CF_PROGRESS, CF_EFFORT, CF_BONUS, CF_PENALTY, CF_REFUND, CF_PERIOD, CF_WIN_LO, CF_WIN_HI, CF_ABS_SCALE, CF_DT,
 CF_JOIN_POS, CF_JOIN_ORI, CF_JOIN_SPEED, CF_SIZE) = range(22)
#: Layout of the int configuration vector ``ci``.
(CI_HOLD, CI_MAX_CYCLES, CI_SUBSTEPS, CI_WINDOW, CI_PRESENCE, CI_HANDOVER, CI_HAS_JOIN, CI_HAS_LEAVE, CI_PROJECT,
 CI_LAW_PAPER, CI_OTHER_ARMS, CI_SIZE) = range(12)


# ---------------------------------------------------------------------------- the records
class State(NamedTuple):
    """The planner's state of every copy (:class:`~vd_env.planner.PlannerState`'s arrays):
    what the world measures, advanced in place by the virtual world's step."""

    t: np.ndarray  # (B,)
    task_pose: np.ndarray  # (B, 3) oX^c
    task_vel: np.ndarray  # (B, 3)
    q: np.ndarray  # (B, n, M)
    qd: np.ndarray  # (B, n, M)
    target: np.ndarray  # (B, 3)
    active: np.ndarray  # (B, n, M) 1 free, 0 locked or padding
    mode: np.ndarray  # (B, n) int64 COUPLED / RELEASED / APPROACHING
    start: np.ndarray  # (B, 3) the task pose at reset
    arrival: np.ndarray  # (B,) the arrival time of each copy's target
    tank: np.ndarray  # (B,) the energy tank (design doc eq. 13.16), J; TANK_UNFILLED after a reset


class Sensed(NamedTuple):
    """The snapshot of every copy (:class:`~vd_env.worlds.WorldSnapshot`'s fields) and the
    sensing's scratch, written by :func:`_sense_copy`."""

    t: np.ndarray  # (B,)
    task_pose: np.ndarray  # (B, 3)
    task_vel: np.ndarray  # (B, 3)
    target: np.ndarray  # (B, 3)
    q: np.ndarray  # (B, n, M)
    qd: np.ndarray  # (B, n, M)
    active: np.ndarray  # (B, n, M)
    lam: np.ndarray  # (B, n, 3) lambda^i (eq. 19)
    tau: np.ndarray  # (B, n, M) tau^i (eq. 22) with no residual
    end_pose: np.ndarray  # (B, n, 3)
    pose_error: np.ndarray  # (B, 3) target - task pose, angle wrapped
    constraint_error: np.ndarray  # (B,) closed-chain error (m)
    energy: np.ndarray  # (B,) the energy function H
    task_acc: np.ndarray  # (B, 3) scratch
    qdd: np.ndarray  # (B, n, M) scratch
    diag: np.ndarray  # (B, n, 12) scratch: end poses, grasp points, s_ij
    zero_torque: np.ndarray  # (B, n, M) zeros: no residual in the sensing
    inertia: np.ndarray  # (3,) the task point's virtual inertia
    gain_per_arm: np.ndarray  # (n, 3) each arm's holding gain K^i


class Episodes(NamedTuple):
    """Each copy's episode bookkeeping (:class:`~vd_env.env.core.MultiArmCore`'s arrays)."""

    steps: np.ndarray  # (B,) int64
    within: np.ndarray  # (B,) int64: steps in a row inside the tolerances
    success: np.ndarray  # (B,) bool
    time_to_target: np.ndarray  # (B,) s; NaN until success
    failure_step: np.ndarray  # (B,) int64: the step of a scheduled joint failure, or -1
    failure_joint: np.ndarray  # (B, 2) int64: its arm and joint
    clipped_total: np.ndarray  # (B, n) int64
    diverged: np.ndarray  # (B,) bool
    chain_broken: np.ndarray  # (B,) bool
    overspeed: np.ndarray  # (B,) bool
    prev_error: np.ndarray  # (B,) the reward's error e at the last step
    initial_error: np.ndarray  # (B,) e at reset
    coupled: np.ndarray  # (B, n) bool
    joined: np.ndarray  # (B,) bool
    left: np.ndarray  # (B,) bool
    world_failed: np.ndarray  # (B,) bool
    min_clearance: np.ndarray  # (B,) m: the smallest clearance since reset (design doc §13)


class Outputs(NamedTuple):
    """What a step returns and reports, per copy."""

    reward: np.ndarray  # (B,)
    terminated: np.ndarray  # (B,) bool
    truncated: np.ndarray  # (B,) bool
    success: np.ndarray  # (B,) bool: succeeded at this step
    failed: np.ndarray  # (B,) bool
    clipped: np.ndarray  # (B, n) int64: action entries clipped at this step
    torque: np.ndarray  # (B, n, M): the joint torque u of the actions
    position_error: np.ndarray  # (B,)
    orientation_error: np.ndarray  # (B,)
    info_float: np.ndarray  # (B, len(INFO_FLOAT))
    info_bool: np.ndarray  # (B, len(INFO_BOOL)) bool
    info_arm: np.ndarray  # (B, n, 4) bool: grasp_ok, grasp_broke, grasp_slipped, coupled
    obs: np.ndarray  # (B, n, D) float32


class Grasps(NamedTuple):
    """What the world measures beside the planner's state (:meth:`World.grasp_state` and the
    step's events; constant in a world without bodies)."""

    state: np.ndarray  # (B, n, 3) bool: ok, broke at this step, slipped at this step
    lost: np.ndarray  # (B,) bool: the object was lost at this step
    grip_load: np.ndarray  # (B, n) fraction of each grasp's strength


class Fixed(NamedTuple):
    """The parts of the observation that do not change within an episode."""

    joint_exists: np.ndarray  # (n, M) bool
    base: np.ndarray  # (n, 2) each arm's base
    contact: np.ndarray  # (n, 4) one-hot contact type
    obstacle: np.ndarray  # (B, 3) centre of the first obstacle and a flag
    base_angle: np.ndarray  # (n,) each arm's base angle (the other_arms block's kinematics)
    links: np.ndarray  # (n, M) link lengths, 0 at padding


# ---------------------------------------------------------------------------- numpy's arithmetic
@njit(cache=True, inline="always")
def _np_sum(a, start, n):
    """``np.sum`` of ``a[start:start + n]`` (contiguous, n <= 128) in numpy's own order: a plain
    loop below eight entries, else eight interleaved accumulators combined pairwise, then the rest."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[start + i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    stop = n - n % 8
    while i < stop:
        j = start + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[start + i]
        i += 1
    return res


@njit(cache=True, inline="always")
def _np_round9(x):
    """``np.round(x, 9)``: ``rint(x * 1e9) / 1e9``."""
    return np.rint(x * 1e9) / 1e9


@njit(cache=True, inline="always")
def _np_max(m, v):
    """``np.maximum(m, v)`` (NaN-propagating)."""
    return m if (m >= v or m != m) else v


@njit(cache=True, inline="always")
def _out_of_range(x):
    return not (abs(x) <= STATE_LIMIT)


# ---------------------------------------------------------------------------- arms that join (§12)
@njit(cache=True, **_REFERENCES)
def _arrived(b, state, P, join_pos, join_ori, join_speed, flat, arrived):
    """:meth:`Planner.arrived` of copy ``b`` into ``arrived`` (n,) bool: approaching arms within the
    join tolerance of their grasp (the numpy code's order: cumulative sums, then the base angle)."""
    n_joints, links, base, contact, grasp = P.n_joints, P.links, P.base, P.contact, P.grasp  # PlannerParams
    q, qd, mode = state.q, state.qd, state.mode
    Xb = state.task_pose[b]
    Vb = state.task_vel[b]
    c = math.cos(Xb[2])
    s_ = math.sin(Xb[2])
    any_arrived = False
    for i in range(n_joints.shape[0]):
        arrived[i] = False
        if mode[b, i] != APPROACHING:
            continue
        m = n_joints[i]
        cq = 0.0
        cw = 0.0
        th_last = 0.0
        for k in range(m):  # flat: L cos th, L sin th, L w sin th, L w cos th
            cq += q[b, i, k]
            cw += qd[b, i, k]
            th = base[i, 2] + cq
            L = links[i, k]
            ct = math.cos(th)
            st = math.sin(th)
            flat[k] = L * ct
            flat[m + k] = L * st
            flat[2 * m + k] = L * cw * st
            flat[3 * m + k] = L * cw * ct
            th_last = th
        px = base[i, 0] + _np_sum(flat, 0, m)
        py = base[i, 1] + _np_sum(flat, m, m)
        vx = -_np_sum(flat, 2 * m, m)
        vy = _np_sum(flat, 3 * m, m)
        rx = c * grasp[i, 0] - s_ * grasp[i, 1]
        ry = s_ * grasp[i, 0] + c * grasp[i, 1]
        pos = math.hypot(Xb[0] + rx - px, Xb[1] + ry - py)
        ori = abs(_np_wrap(Xb[2] + grasp[i, 2] - th_last)) if contact[i] != POINT else 0.0
        speed = math.hypot(Vb[0] + Vb[2] * -ry - vx, Vb[1] + Vb[2] * rx - vy)
        if pos < join_pos and ori < join_ori and speed < join_speed:
            arrived[i] = True
            any_arrived = True
    return any_arrived


# ---------------------------------------------------------------------------- sensing and observing
@njit(cache=True, **_REFERENCES)
def _sense_copy(b, state, P, cf, ci, ws, sensed, scratch):
    """The world's snapshot of copy ``b`` (:meth:`VirtualWorld.snapshot` and :meth:`Planner.sense`):
    the planner's ``lambda``, ``tau`` and end poses at the state with no residual, the pose error,
    the closed-chain error and the energy; the state copied beside them.  Returns whether any
    observed quantity is out of range (the divergence guard)."""
    X, V, q, qd, target, mode = state.task_pose, state.task_vel, state.q, state.qd, state.target, state.mode
    lam, tau, end_pose, pose_error = sensed.lam, sensed.tau, sensed.end_pose, sensed.pose_error
    diag, gain_arm = sensed.diag, sensed.gain_per_arm
    n, M = q.shape[1], q.shape[2]
    _evaluate_copy(b, state.t, X, V, q, qd, target, state.active, mode, sensed.zero_torque, 1.0, state.start,
                   state.arrival, P, ws, sensed.task_acc, sensed.qdd, lam, tau, diag, DIAG_POSES)
    sensed.t[b] = state.t[b]
    for j in range(3):
        sensed.task_pose[b, j] = X[b, j]
        sensed.task_vel[b, j] = V[b, j]
        sensed.target[b, j] = target[b, j]
    for i in range(n):
        for k in range(M):
            sensed.q[b, i, k] = q[b, i, k]
            sensed.qd[b, i, k] = qd[b, i, k]
            sensed.active[b, i, k] = state.active[b, i, k]
    pe0 = target[b, 0] - X[b, 0]
    pe1 = target[b, 1] - X[b, 1]
    pe2 = _np_wrap(target[b, 2] - X[b, 2])
    pose_error[b, 0] = pe0
    pose_error[b, 1] = pe1
    pose_error[b, 2] = pe2
    # kinetic: 0.5 sum(inertia Xdot^2) + 0.5 sum(qdot^2) (numpy's pairwise order over the (n, M) block)
    for j in range(3):
        scratch[j] = sensed.inertia[j] * (V[b, j] * V[b, j])
    kin_task = _np_sum(scratch, 0, 3)
    for i in range(n):
        for k in range(M):
            v = qd[b, i, k]
            scratch[i * M + k] = v * v
    kinetic = 0.5 * kin_task + 0.5 * _np_sum(scratch, 0, n * M)
    if ci[CI_LAW_PAPER]:  # 0.5 sum_j (sum_i K^i_j [coupled]) e_j^2
        for j in range(3):
            g = 0.0
            for i in range(n):
                g += gain_arm[i, j] * (1.0 if mode[b, i] == COUPLED else 0.0)
            e = (pe0, pe1, pe2)[j]
            scratch[j] = g * (e * e)
        potential = 0.5 * _np_sum(scratch, 0, 3)
    else:  # 0.5 sum_ij K^i_j [coupled] s_ij^2
        for i in range(n):
            for j in range(3):
                sv = diag[b, i, 6 + j]
                scratch[i * 3 + j] = gain_arm[i, j] * (1.0 if mode[b, i] == COUPLED else 0.0) * (sv * sv)
        potential = 0.5 * _np_sum(scratch, 0, 3 * n)
    sensed.energy[b] = potential + kinetic
    worst = 0.0
    for i in range(n):
        cpl = 1.0 if mode[b, i] == COUPLED else 0.0
        o0 = (diag[b, i, 3] - diag[b, i, 0]) * cpl
        o1 = (diag[b, i, 4] - diag[b, i, 1]) * cpl
        d = math.sqrt(0.0 + o0 * o0 + o1 * o1)
        worst = d if i == 0 else _np_max(worst, d)
        for j in range(3):
            end_pose[b, i, j] = diag[b, i, j]
    sensed.constraint_error[b] = worst
    # the divergence guard over everything observed (the grasps' loads: _loads_out_of_range)
    bad = _out_of_range(sensed.energy[b]) or _out_of_range(worst)
    for j in range(3):
        bad = bad or _out_of_range(X[b, j]) or _out_of_range(V[b, j]) or _out_of_range(pose_error[b, j])
    for i in range(n):
        for j in range(3):
            bad = bad or _out_of_range(lam[b, i, j]) or _out_of_range(end_pose[b, i, j])
        for k in range(M):
            bad = bad or _out_of_range(q[b, i, k]) or _out_of_range(qd[b, i, k]) or _out_of_range(tau[b, i, k])
    return bad


@njit(cache=True, **_REFERENCES)
def _zero_observed(b, sensed):
    """Zero copy ``b``'s observed quantities in the snapshot (a diverged copy observes zeros)."""
    sensed.task_pose[b, :] = 0.0
    sensed.task_vel[b, :] = 0.0
    sensed.q[b, :, :] = 0.0
    sensed.qd[b, :, :] = 0.0
    sensed.lam[b, :, :] = 0.0
    sensed.tau[b, :, :] = 0.0
    sensed.end_pose[b, :, :] = 0.0
    sensed.pose_error[b, :] = 0.0
    sensed.constraint_error[b] = 0.0
    sensed.energy[b] = 0.0


@njit(cache=True, **_REFERENCES)
def _errors_copy(b, sensed, cf, pos_err, ori_err):
    """:func:`~vd_env.geometry.pose_errors` of the snapshot and the reward's error ``e``."""
    snap_pose, snap_target = sensed.task_pose, sensed.target
    d0 = snap_target[b, 0] - snap_pose[b, 0]
    d1 = snap_target[b, 1] - snap_pose[b, 1]
    pos = math.hypot(d0, d1)
    ori = abs(_np_wrap(snap_target[b, 2] - snap_pose[b, 2]))
    pos_err[b] = pos
    ori_err[b] = ori
    return pos / cf[CF_POS_SCALE] + ori / cf[CF_ORI_SCALE]


@njit(cache=True, **_REFERENCES)
def _observe_copy(b, sensed, ci, cf, static, coupled, obs):
    """:meth:`MultiArmCore.observations` of copy ``b`` (see :func:`vd_env.env.core.observation_layout`),
    float32; returns False if any entry is not finite (then the copy observes zeros)."""
    snap_pose, snap_vel, snap_q, snap_qd, snap_active, lam, tau, end_pose, pose_error = (
        sensed.task_pose, sensed.task_vel, sensed.q, sensed.qd, sensed.active, sensed.lam, sensed.tau, sensed.end_pose,
        sensed.pose_error)
    exists, base, contact, obstacle = static.joint_exists, static.base, static.contact, static.obstacle
    n, M = exists.shape
    D = obs.shape[2]
    abs_scale = cf[CF_ABS_SCALE]
    presence = ci[CI_PRESENCE] != 0
    px, py, pphi = snap_pose[b, 0], snap_pose[b, 1], snap_pose[b, 2]
    e0, e1, e2 = pose_error[b, 0] / ERROR_SCALE, pose_error[b, 1] / ERROR_SCALE, pose_error[b, 2] / np.pi
    v0, v1 = snap_vel[b, 0] / VELOCITY_SCALE, snap_vel[b, 1] / VELOCITY_SCALE
    v2 = snap_vel[b, 2] / ANGULAR_VELOCITY_SCALE
    if obstacle[b, 2] != 0.0:
        ob0 = (obstacle[b, 0] - px) / OFFSET_SCALE
        ob1 = (obstacle[b, 1] - py) / OFFSET_SCALE
        ob2 = 1.0
    else:
        ob0 = ob1 = ob2 = 0.0
    finite = True
    for i in range(n):
        row = obs[b, i]
        f = 1.0 if (not presence or coupled[b, i]) else 0.0
        for k in range(M):
            sq = cq = 0.0
            if exists[i, k]:  # side by side, one sincos call
                sq = math.sin(snap_q[b, i, k])
                cq = math.cos(snap_q[b, i, k])
            row[k] = sq * f
            row[M + k] = cq * f
            row[2 * M + k] = snap_qd[b, i, k] / QD_SCALE * f
            row[3 * M + k] = snap_active[b, i, k] * f
            row[4 * M + k] = tau[b, i, k] / abs_scale * f
        o = 5 * M
        row[o] = (end_pose[b, i, 0] - px) / OFFSET_SCALE * f
        row[o + 1] = (end_pose[b, i, 1] - py) / OFFSET_SCALE * f
        row[o + 2] = _np_wrap(end_pose[b, i, 2] - pphi) / np.pi * f
        row[o + 3] = e0 * f
        row[o + 4] = e1 * f
        row[o + 5] = e2 * f
        row[o + 6] = v0 * f
        row[o + 7] = v1 * f
        row[o + 8] = v2 * f
        row[o + 9] = lam[b, i, 0] / FORCE_SCALE * f
        row[o + 10] = lam[b, i, 1] / FORCE_SCALE * f
        row[o + 11] = lam[b, i, 2] / FORCE_SCALE * f
        row[o + 12] = (base[i, 0] - px) / BASE_SCALE * f
        row[o + 13] = (base[i, 1] - py) / BASE_SCALE * f
        row[o + 14] = ob0 * f
        row[o + 15] = ob1 * f
        row[o + 16] = ob2 * f
        for j in range(4):
            row[o + 17 + j] = contact[i, j] * f
        o += 21
        if ci[CI_OTHER_ARMS] != 0:
            for j in range(n):
                if j != i:
                    _other_arm_joints(b, j, snap_q, static, px, py, f, row, o)
                    o += 2 * M
        if presence:
            row[o] = f
        if finite:
            for k in range(D):
                if not np.isfinite(row[k]):
                    finite = False
    if not finite:
        obs[b, :, :] = 0.0
    return finite


@njit(cache=True, inline="always")
def _other_arm_joints(b, j, q, static, px, py, f, row, o):
    """Arm ``j``'s joint positions after its base (its end point last) minus the task point, / the
    offset scale, into ``row[o:o + 2 M]`` (0 at padding): summed as
    :func:`vd_env.kinematics.joint_positions` sums them (angles, then steps, cumulated from the base)."""
    exists, base, base_angle, links = static.joint_exists, static.base, static.base_angle, static.links
    M = exists.shape[1]
    angle = 0.0
    sum_x = 0.0
    sum_y = 0.0
    for k in range(M):
        if not exists[j, k]:
            row[o + 2 * k] = 0.0
            row[o + 2 * k + 1] = 0.0
            continue
        angle = q[b, j, k] if k == 0 else angle + q[b, j, k]
        theta = base_angle[j] + angle
        step_x = links[j, k] * np.cos(theta)
        step_y = links[j, k] * np.sin(theta)
        sum_x = step_x if k == 0 else sum_x + step_x
        sum_y = step_y if k == 0 else sum_y + step_y
        row[o + 2 * k] = (base[j, 0] + sum_x - px) / OFFSET_SCALE * f
        row[o + 2 * k + 1] = (base[j, 1] + sum_y - py) / OFFSET_SCALE * f


@njit(cache=True, inline="always")
def _loads_out_of_range(b, grasps):
    """Whether a grasp load of copy ``b`` (the one observed quantity that is not the planner's)
    is beyond the divergence guard."""
    load = grasps.grip_load
    for i in range(load.shape[1]):
        if _out_of_range(load[b, i]):
            return True
    return False


@njit(cache=True, **_REFERENCES)
def _clearance(b, state, P, ws):
    """Copy ``b``'s smallest clearance now (:func:`~vd_env.planner.obstacles.smallest_clearance`):
    links ``avoidance.link_radius`` thick, 0.02 m (the physics world's) without avoidance."""
    radius = P.avoid_gain[A_RL] if P.avoid != 0 else PHYSICAL_LINK_RADIUS
    return smallest_clearance(state.task_pose[b], state.q[b], P.n_joints, P.base, P.links, P.contact, P.object_half[0],
                              P.object_half[1], radius, obstacle_row(P, b), ws[4][b])


@njit(cache=True, **_REFERENCES)
def _write_infos(b, sensed, book, grasps, out):
    """The info tables of copy ``b`` (:meth:`MultiArmCore.info_arrays`, columns
    :data:`~vd_env.env.layout.INFO_FLOAT` and ``INFO_BOOL``) from the sensing ``sensed``, the
    bookkeeping ``book`` and the world's grasps ``grasps``."""
    info_f, info_b, arm_b = out.info_float, out.info_bool, out.info_arm
    info_f[b, 0] = out.position_error[b]
    info_f[b, 1] = out.orientation_error[b]
    info_f[b, 2] = sensed.constraint_error[b]
    info_f[b, 3] = sensed.energy[b]
    ttt = book.time_to_target[b]
    info_f[b, 4] = np.inf if ttt != ttt else ttt  # "not yet": inf in every env (a NaN never equals itself)
    info_f[b, 5] = book.min_clearance[b]
    info_b[b, 0] = book.success[b]
    info_b[b, 1] = book.world_failed[b] or book.diverged[b] or book.chain_broken[b] or book.overspeed[b]
    info_b[b, 2] = book.chain_broken[b]
    info_b[b, 3] = book.overspeed[b]
    info_b[b, 4] = book.failure_step[b] >= 0 and book.steps[b] >= book.failure_step[b]
    grasp = grasps.state
    info_b[b, 5] = grasps.lost[b]
    for i in range(book.coupled.shape[1]):
        arm_b[b, i, 0] = grasp[b, i, 0]
        arm_b[b, i, 1] = grasp[b, i, 1]
        arm_b[b, i, 2] = grasp[b, i, 2]
        arm_b[b, i, 3] = book.coupled[b, i]


# ---------------------------------------------------------------------------- the step
@njit(cache=True, **_REFERENCES)
def _act_copy(b, actions, state, P, cf, book, out, scratch):
    """Copy ``b``'s actions as joint torques into ``out``'s torque (locked joints, padding and free
    arms ignore theirs, §12; clipped to [-1, 1] and counted); returns the reward's effort."""
    active, coupled, clipped_total = state.active, book.coupled, book.clipped_total
    clipped, torque = out.clipped, out.torque
    n, M = torque.shape[1], torque.shape[2]
    scale = cf[CF_SCALE]
    # actions -> torques: locked joints, padding and free arms ignore theirs (§12); clip, count
    n_active = 0
    for i in range(n):
        cnt = 0
        for k in range(M):
            on = active[b, i, k] > 0.0 and coupled[b, i]
            a = actions[b, i, k] if on else 0.0
            if a > 1.0 or a < -1.0:
                cnt += 1
            a = min(max(a, -1.0), 1.0)
            if on:
                n_active += 1
            scratch[i * M + k] = a * a
            torque[b, i, k] = scale * a
        clipped[b, i] = cnt
        clipped_total[b, i] += cnt
    return _np_sum(scratch, 0, n * M) / max(n_active, 1)


@njit(cache=True, **_REFERENCES)
def _advance_copy(b, state, P, cf, ci, ws, sensed, book, out, scratch, mode_before, arrived):
    """The virtual world's step of copy ``b`` with ``out``'s torque, and what the env does right
    after it: the step count, who holds the object, a scheduled joint failure."""
    t, X, V, q, qd = state.t, state.task_pose, state.task_vel, state.q, state.qd
    target, active, mode = state.target, state.active, state.mode
    steps, coupled = book.steps, book.coupled
    n = q.shape[1]
    # the world's step: RK4 with the projection; an approaching arm joins at the end of the step it arrives in
    substeps = ci[CI_SUBSTEPS]
    project = ci[CI_PROJECT] != 0
    approaching = False
    for i in range(n):
        if mode[b, i] == APPROACHING:
            approaching = True
    diag_dummy = sensed.task_acc  # a float (., 3) array RK4 never writes (no diagnostics inside it)
    # one call site of the (inlined) integrator: all substeps at once, or one by one while an arm approaches
    calls, per_call = (substeps, 1) if approaching else (1, substeps)
    for _ in range(calls):
        _rk4_copy(b, per_call, cf[CF_DT], t, X, V, q, qd, state.tank, target, active, mode, out.torque,
                  cf[CF_PLANNER_WEIGHT], state.start, state.arrival, P, project, ws, diag_dummy)
        if approaching and _arrived(b, state, P, cf[CF_JOIN_POS], cf[CF_JOIN_ORI], cf[CF_JOIN_SPEED], scratch, arrived):
            for i in range(n):
                if arrived[i]:
                    mode[b, i] = COUPLED
            if project:
                for _ in range(3):
                    project_one(b, t, X, V, q, qd, active, mode, P, ws)
    steps[b] += 1
    if ci[CI_HANDOVER]:  # who holds the object now (the events are logged by the caller)
        for i in range(n):
            now = mode[b, i] == COUPLED
            if now != (mode_before[b, i] == COUPLED):
                if now:
                    book.joined[b] = True
                else:
                    book.left[b] = True
            coupled[b, i] = now
    # a scheduled joint failure: lock it, and project the impulse onto the chains twice (§8)
    if steps[b] == book.failure_step[b]:
        i, k = book.failure_joint[b, 0], book.failure_joint[b, 1]
        active[b, i, k] = 0.0
        qd[b, i, k] = 0.0
        if project:
            for _ in range(2):
                project_one(b, t, X, V, q, qd, active, mode, P, ws)


@njit(cache=True, **_REFERENCES)
def _finish_copy(b, effort, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch):
    """After any world's step of copy ``b``: sensing, the divergence guard (over the grasps'
    loads in ``grasps`` too), success, reward, termination, observation and infos."""
    steps, within, success, diverged, prev_error = book.steps, book.within, book.success, book.diverged, book.prev_error
    pos_err, ori_err = out.position_error, out.orientation_error
    n, M = state.q.shape[1], state.q.shape[2]
    # sensing, the divergence guard
    if _sense_copy(b, state, P, cf, ci, ws, sensed, scratch) or _loads_out_of_range(b, grasps):
        diverged[b] = True
        _zero_observed(b, sensed)
    error = _errors_copy(b, sensed, cf, pos_err, ori_err)
    # success: held for hold_time (after the handover), begun inside the arrival window
    done = True
    if ci[CI_HAS_JOIN]:
        done = done and book.joined[b]
    if ci[CI_HAS_LEAVE]:
        done = done and book.left[b]
    inside = pos_err[b] < cf[CF_POS_TOL] and ori_err[b] < cf[CF_ORI_TOL] and done
    within[b] = within[b] + 1 if inside else 0
    hold = ci[CI_HOLD]
    ok = within[b] >= hold
    if ci[CI_WINDOW]:
        begun = _np_round9(float(steps[b] - within[b] + 1) * cf[CF_PERIOD])
        ok = ok and begun >= cf[CF_WIN_LO] and begun <= cf[CF_WIN_HI]
    if ok and not success[b]:
        book.time_to_target[b] = _np_round9(float(steps[b] - hold + 1) * cf[CF_PERIOD])
    success[b] = success[b] or ok
    if sensed.constraint_error[b] > cf[CF_MAX_CERR]:
        book.chain_broken[b] = True
    fastest = abs(sensed.qd[b, 0, 0])
    for i in range(n):
        for k in range(M):
            fastest = _np_max(fastest, abs(sensed.qd[b, i, k]))
    if fastest > cf[CF_MAX_SPEED]:
        book.overspeed[b] = True
    failed = book.world_failed[b] or diverged[b] or book.chain_broken[b] or book.overspeed[b]
    # reward (core.MultiArmCore.step's formula, grouped as there)
    progress = 0.0 if diverged[b] else prev_error[b] - error
    r = cf[CF_PROGRESS] * progress - cf[CF_EFFORT] * effort
    r = r + cf[CF_BONUS] * (1.0 if ok else 0.0) - cf[CF_PENALTY] * (1.0 if failed else 0.0)
    paid = book.initial_error[b] - prev_error[b] + progress
    r = r - cf[CF_REFUND] * cf[CF_PROGRESS] * paid * (1.0 if failed else 0.0)
    prev_error[b] = error
    out.reward[b] = r
    out.terminated[b] = ok or failed
    out.success[b] = ok
    out.failed[b] = failed
    out.truncated[b] = steps[b] >= ci[CI_MAX_CYCLES] and not (ok or failed)
    if not _observe_copy(b, sensed, ci, cf, static, book.coupled, out.obs):
        diverged[b] = True  # the last net (unreachable with the bounds above)
    book.min_clearance[b] = min(book.min_clearance[b], _clearance(b, state, P, ws))
    _write_infos(b, sensed, book, grasps, out)




@njit(cache=True, **_REFERENCES)
def _step_copy(b, actions, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch, mode_before, arrived):
    effort = _act_copy(b, actions, state, P, cf, book, out, scratch)
    _advance_copy(b, state, P, cf, ci, ws, sensed, book, out, scratch, mode_before, arrived)
    _finish_copy(b, effort, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch)


@njit(cache=True)
def first_bad_action(actions):
    """Flat index of the first non-finite action, or -1."""
    flat = actions.reshape(-1)
    for j in range(flat.shape[0]):
        if not np.isfinite(flat[j]):
            return j
    return -1


@njit(cache=True, parallel=True)
def step_batch_parallel(actions, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch, mode_before,
                        arrived):
    """One environment step of every copy (see the module docstring), the copies spread over
    numba's threads; returns the flat index of the first non-finite action (then nothing has
    moved), else -1.  Copies share nothing but read-only parameters (``scratch`` and
    ``arrived`` have a row per copy).

    The caller takes it only for batches big enough for two threads (:mod:`vd_env.threads`): on
    one thread :func:`step_batch_serial` is as fast, and it never starts the threading layer (slow to
    wake for one copy beside busy processes, and GNU OpenMP's does not survive ``fork()``)."""
    bad = first_bad_action(actions)
    if bad >= 0:
        return bad
    for b in prange(actions.shape[0]):
        _step_copy(b, actions, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch[b], mode_before,
                   arrived[b])
    return -1


@njit(cache=True)
def step_batch_serial(actions, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch, mode_before, arrived):
    """:func:`step_batch_parallel` in a plain loop (small batches)."""
    bad = first_bad_action(actions)
    if bad >= 0:
        return bad
    for b in range(actions.shape[0]):
        _step_copy(b, actions, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch[b], mode_before,
                   arrived[b])
    return -1


@njit(cache=True)
def act_batch(actions, state, P, cf, book, out, scratch, effort):
    """The first part of :func:`step_batch_serial` for a world stepped outside (pymunk): every
    copy's actions as torques into ``out``'s torque and its effort into ``effort`` (B,); returns
    the flat index of the first non-finite action (then nothing is written), else -1."""
    bad = first_bad_action(actions)
    if bad >= 0:
        return bad
    for b in range(actions.shape[0]):
        effort[b] = _act_copy(b, actions, state, P, cf, book, out, scratch[b])
    return -1


@njit(cache=True)
def finish_batch(effort, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch):
    """The last part of :func:`step_batch_serial` after that world's step (see :func:`_finish_copy`)."""
    for b in range(effort.shape[0]):
        _finish_copy(b, effort[b], state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch[b])


@njit(cache=True)
def reset_batch(index, state, P, cf, ci, ws, sensed, book, grasps, static, out, scratch):
    """The snapshot, errors, observation and infos of the copies ``index`` just reset; the
    initial error ``e_0`` is written to ``prev_error`` and ``initial_error``.  Returns the
    number of those copies whose state is out of range (the caller refuses the draw)."""
    n_bad = 0
    for b in index:
        if _sense_copy(b, state, P, cf, ci, ws, sensed, scratch[b]) or _loads_out_of_range(b, grasps):
            n_bad += 1
        e = _errors_copy(b, sensed, cf, out.position_error, out.orientation_error)
        book.prev_error[b] = e
        book.initial_error[b] = e
        book.min_clearance[b] = _clearance(b, state, P, ws)
        if not _observe_copy(b, sensed, ci, cf, static, book.coupled, out.obs):
            book.diverged[b] = True
        _write_infos(b, sensed, book, grasps, out)
    return n_bad


# ---------------------------------------------------------------------------- packed twins
# Each batch kernel above as its entry point calls it (vd_env.entry.Bound): the per-call
# arguments, then the fixed ones in one vd_env.entry.Packed record (``args[-1].args``),
# converted from Python as one object instead of some 60-90 arrays.
@njit(cache=True)
def step_batch_serial_packed(*args):
    return step_batch_serial(*args[:-1], *args[-1].args)


@njit(cache=True)
def step_batch_parallel_packed(*args):
    return step_batch_parallel(*args[:-1], *args[-1].args)


@njit(cache=True)
def act_batch_packed(*args):
    return act_batch(*args[:-1], *args[-1].args)


@njit(cache=True)
def finish_batch_packed(*args):
    return finish_batch(*args[:-1], *args[-1].args)


@njit(cache=True)
def reset_batch_packed(*args):
    return reset_batch(*args[:-1], *args[-1].args)
