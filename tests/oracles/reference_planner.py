"""Reference (oracle) implementation of the planar virtual-dynamics planner.

This module is a deliberately literal, unoptimised transcription of the planar equations in
``docs/design/virtual-dynamics.md`` (the "design doc", authoritative) which
restates Sections II-III of Tsuji et al. (the "paper") with the printed slips corrected.
It evaluates ONE scenario state at ONE instant, builds every matrix explicitly
(``S``, ``H``, ``G``, ``G^+``, ``A = H J``, ``W = (A A^T)^-1``) and solves the coupled
system with ``np.linalg.solve`` / ``np.linalg.inv``.  It exists so that an optimised kernel
can be compared against it; clarity wins over speed everywhere.

Equation numbers refer to the paper, as corrected by the design doc (§4):

* (9)      ``Xdot^i = J^i qdot^i``
* (11)     ``Xdot_tr^i = H^i Xdot^i = G^iT Xdot_c``
* (12)     ``S(r) = [[1, 0, 0], [0, 1, 0], [-r_y, r_x, 1]]`` (planar)
* (15)     ``qddot = tau + A^T lambda``,  ``A = H J``
* (16,17)  ``M_c Xddot_c = - sum_holding G^k lambda^k``
* (18)     ``Xddot_tr = G^T Xddot_c + Gdot^T Xdot_c``  (holding arms)
* (19)     relative-motion arms, planar form (design doc §6)
* (20)     ``A qddot + H Jdot qdot = Xddot_tr``
* (21)     solved as ``lambda = W (Xddot_tr - H Jdot qdot - A tau)``
* (22)     ``tau = A^T G^+ K (X_c* - X_c) - B qdot``  (holding arms, paper law)
* (23)     ``tau = - B qdot``  (relative arms)
* (24-28)  energy function ``H``

Conventions used throughout (all arrays are numpy float arrays):

* a pose is ``[x, y, phi]``; ``R(phi)`` is the 2-D rotation matrix;
* ``J2 = [[0, -1], [1, 0]]`` (rotation by +90 degrees, ``d/dt R = w J2 R``);
* every orientation *difference* is wrapped to ``(-pi, pi]``; absolute angles are not.
"""

from __future__ import annotations

import numpy as np

from vd_env.geometry import wrap_angle
from vd_env.scenario import ArmSpec, RelativeMotion, Scenario

__all__ = [
    "relative_motion_profile",
    "forward_kinematics",
    "jacobian",
    "jdot_qdot",
    "reference_derivatives",
    "reference_energy",
]

LAWS = ("paper", "contact-spring")

#: ``J2``: the planar cross-product / 90-degree rotation matrix of eq. 19.
J2 = np.array([[0.0, -1.0], [1.0, 0.0]])


# ---------------------------------------------------------------------------------------
# Small explicit building blocks
# ---------------------------------------------------------------------------------------


def rotation(phi: float) -> np.ndarray:
    """The 2-D rotation matrix ``R(phi)`` (2 x 2)."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def pose_difference(a, b) -> np.ndarray:
    """``a - b`` for two poses, with the orientation component wrapped to ``(-pi, pi]``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    d = a - b
    d[2] = wrap_angle(d[2])
    return d


def contact_matrix(contact: str) -> np.ndarray:
    """Contact-type matrix ``H^i`` (``l_i x 3``), design doc §3.

    rigid / relative: ``I_3``; point contact (force, no moment): ``[[1,0,0],[0,1,0]]``.
    """
    if contact in ("rigid", "relative"):
        return np.eye(3)
    if contact == "point":
        return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    raise ValueError(f"unknown contact type {contact!r}")


def s_matrix(r) -> np.ndarray:
    """``S(r)`` of eq. 12 in the plane (3 x 3).

    A force ``f`` at the end point gives the moment ``r x f = r_x f_y - r_y f_x`` at the
    task point, i.e. ``S(r) [f; m] = [f; m + r_x f_y - r_y f_x]``.
    """
    rx, ry = float(r[0]), float(r[1])
    return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-ry, rx, 1.0]])


def g_matrix(r, H: np.ndarray) -> np.ndarray:
    """``G^i = S(r^i) H^iT`` (3 x l_i), eq. 10 / design doc §3."""
    return s_matrix(r) @ H.T


def g_pseudo_inverse(G: np.ndarray) -> np.ndarray:
    """``G^+ = (G^T G)^-1 G^T`` (l_i x 3), the Moore-Penrose left inverse (eq. 22).

    For point contacts this is NOT ``H S^-1`` (the paper's second expression).
    """
    return np.linalg.inv(G.T @ G) @ G.T


def gdot_t_xdot_c(r, H: np.ndarray, w: float) -> np.ndarray:
    """``Gdot^T Xdot_c = H [-w^2 r_x, -w^2 r_y, 0]`` with ``w = phidot_c`` (design doc §3)."""
    return H @ np.array([-w * w * r[0], -w * w * r[1], 0.0])


def _gains(arm: ArmSpec) -> tuple[np.ndarray, np.ndarray]:
    """``K^i = diag(arm.K)`` (3 x 3) and ``B^i = diag(arm.B)`` (m x m)."""
    K = np.diag(np.asarray(arm.K, dtype=float))
    if K.shape != (3, 3):
        raise ValueError(f"arm {arm.name}: K must have 3 values, got {arm.K!r}")
    if len(arm.B) != arm.n_joints:
        raise ValueError(
            f"arm {arm.name}: B must have n_joints={arm.n_joints} values, got {arm.B!r}"
        )
    B = np.diag(np.asarray(arm.B, dtype=float))
    return K, B


# ---------------------------------------------------------------------------------------
# Relative motion cX^i(t) (eqs. 19, 23, 38)
# ---------------------------------------------------------------------------------------


def relative_motion_profile(motion: RelativeMotion, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """cX(t), d/dt cX, d2/dt2 cX (each shape (3,)) in the task frame.

    With ``T = motion.duration``, ``tau = (t - t0) / T`` and ``d = end - start`` (all three
    components, orientation NOT wrapped):

    * ``t < t0``: ``start``, zero velocity and acceleration;
    * ``t > t0 + T``: ``end``, zero velocity and acceleration;
    * ``t0 <= t <= t0 + T``:

      - ``"bang-bang"``: acceleration ``a = 4 d / T^2`` for ``tau < 0.5`` and ``-a`` for
        ``tau >= 0.5`` (the second half is used at exactly ``tau = 0.5``).  This reproduces
        eq. 38 (``0.1 t^2 - 0.1`` for ``t <= 1``, ``-0.1 t^2 + 0.4 t - 0.3`` for ``t >= 1``);
      - ``"quintic"``: ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``, pose ``start + d s``, velocity
        ``d s' / T``, acceleration ``d s'' / T^2``.

    A non-positive duration is a step at ``t0`` (``start`` before, ``end`` from ``t0`` on).
    """
    start = np.asarray(motion.start, dtype=float)
    end = np.asarray(motion.end, dtype=float)
    d = end - start
    t0 = float(motion.t0)
    T = float(motion.duration)
    zero = np.zeros(3)

    if T <= 0.0:
        return (start.copy() if t < t0 else end.copy()), zero.copy(), zero.copy()
    if t < t0:
        return start.copy(), zero.copy(), zero.copy()
    if t > t0 + T:
        return end.copy(), zero.copy(), zero.copy()

    tau = (t - t0) / T
    if motion.profile == "bang-bang":
        a = 4.0 * d / T**2
        if tau < 0.5:
            elapsed = t - t0
            pos = start + 0.5 * a * elapsed**2
            vel = a * elapsed
            acc = a.copy()
        else:
            remaining = (t0 + T) - t
            pos = end - 0.5 * a * remaining**2
            vel = a * remaining
            acc = -a
        return pos, vel, acc
    if motion.profile == "quintic":
        s = 10.0 * tau**3 - 15.0 * tau**4 + 6.0 * tau**5
        ds = 30.0 * tau**2 - 60.0 * tau**3 + 30.0 * tau**4
        dds = 60.0 * tau - 180.0 * tau**2 + 120.0 * tau**3
        return start + d * s, d * ds / T, d * dds / T**2
    raise ValueError(f"unknown relative-motion profile {motion.profile!r}")


# ---------------------------------------------------------------------------------------
# Kinematics of one arm (design doc §2, eq. 9)
# ---------------------------------------------------------------------------------------


def _absolute_angles(arm: ArmSpec, q) -> np.ndarray:
    """``theta_k = beta + q_1 + ... + q_k`` for k = 1..m."""
    q = np.asarray(q, dtype=float)
    if q.shape != (arm.n_joints,):
        raise ValueError(f"arm {arm.name}: q must have shape ({arm.n_joints},), got {q.shape}")
    beta = float(arm.base[2])
    theta = np.zeros(arm.n_joints)
    running = beta
    for k in range(arm.n_joints):
        running = running + q[k]
        theta[k] = running
    return theta


def forward_kinematics(arm: ArmSpec, q: np.ndarray) -> np.ndarray:
    """End point ``X^i = [bx + sum L_k cos theta_k, by + sum L_k sin theta_k, theta_m]``, (3,).

    The orientation ``theta_m`` is returned unwrapped.
    """
    theta = _absolute_angles(arm, q)
    L = np.asarray(arm.links, dtype=float)
    x = float(arm.base[0])
    y = float(arm.base[1])
    for k in range(arm.n_joints):
        x += L[k] * np.cos(theta[k])
        y += L[k] * np.sin(theta[k])
    return np.array([x, y, theta[-1]])


def jacobian(arm: ArmSpec, q: np.ndarray) -> np.ndarray:
    """Jacobian ``J^i`` (3 x m) of eq. 9 with all columns.

    Column ``j``: ``[-sum_{k>=j} L_k sin theta_k, sum_{k>=j} L_k cos theta_k, 1]``.
    """
    theta = _absolute_angles(arm, q)
    L = np.asarray(arm.links, dtype=float)
    m = arm.n_joints
    J = np.zeros((3, m))
    for j in range(m):
        for k in range(j, m):
            J[0, j] -= L[k] * np.sin(theta[k])
            J[1, j] += L[k] * np.cos(theta[k])
        J[2, j] = 1.0
    return J


def jdot_qdot(arm: ArmSpec, q, qd) -> np.ndarray:
    """``Jdot qdot = [-sum L_k w_k^2 cos theta_k, -sum L_k w_k^2 sin theta_k, 0]``, (3,).

    ``w_k = qdot_1 + ... + qdot_k`` (design doc §2; needed in eq. 20, never
    ``J qdot``).
    """
    theta = _absolute_angles(arm, q)
    qd = np.asarray(qd, dtype=float)
    L = np.asarray(arm.links, dtype=float)
    out = np.zeros(3)
    w = 0.0
    for k in range(arm.n_joints):
        w = w + qd[k]
        out[0] -= L[k] * w * w * np.cos(theta[k])
        out[1] -= L[k] * w * w * np.sin(theta[k])
    return out


# ---------------------------------------------------------------------------------------
# The planner at one instant
# ---------------------------------------------------------------------------------------


def _default_active(arm: ArmSpec) -> np.ndarray:
    active = np.ones(arm.n_joints, dtype=bool)
    for j in arm.fixed_joints:
        active[j] = False
    return active


def _attached_point_at_target(arm: ArmSpec, target: np.ndarray) -> np.ndarray:
    """``X*^i = [p_c* + R(phi_c*) cp, phi_c* + cphi]``: the attached point at the target pose."""
    cp = np.asarray(arm.grasp[:2], dtype=float)
    cphi = float(arm.grasp[2])
    p_star = target[:2] + rotation(target[2]) @ cp
    return np.array([p_star[0], p_star[1], target[2] + cphi])


def reference_derivatives(scenario: Scenario, t: float, task_pose, task_vel, q: list, qd: list, target,
                          *, law: str = "paper", active: list | None = None, tau_extra: list | None = None,
                          planner_torque: bool = True) -> dict:
    """Accelerations of the planner's virtual dynamics at one state (eqs. 15-23, exact coupling).

    Args:
        scenario: the arms, ``M_c = diag(scenario.inertia)`` and the Baumgarte gains
            ``kp = scenario.stabilisation.kp``, ``kd = scenario.stabilisation.kd``.
        t: time (only used for the relative motions ``cX^i(t)``).
        task_pose, task_vel: ``X_c = [p_c, phi_c]`` and ``Xdot_c``.
        q, qd: one array per arm (length ``n_joints``).
        target: ``X_c*``.
        law: ``"paper"`` (eq. 22) or ``"contact-spring"`` (design doc §9).
        active: one boolean array per arm, True = joint free.  Default: all joints free except
            ``arm.fixed_joints``.  An inactive joint's column is removed from ``J``; its
            ``qddot`` and ``tau`` are 0, and its ``qdot`` is treated as 0 inside the arm's
            subsystem ("its qdot stays 0", design doc §8).
        tau_extra: optional extra torque per arm (length ``n_joints``), added to ``tau``.
        planner_torque: if False the planner's torque (22)/(23) is replaced by zero before
            ``tau_extra`` is added.

    Per arm ``i`` (only active joints, superscript ``i`` dropped):

    * ``A = H J_active`` (eq. 15), ``W = (A A^T)^-1`` (exact, no damping);
    * holding arms (rigid, point): ``r = R(phi_c) cp`` with ``(cp, cphi) = arm.grasp``,
      ``G = S(r) H^T``, transmitted acceleration (18) ``G^T Xddot_c + Gdot^T Xdot_c``;
    * relative arms: ``H = I``, ``r = R(phi_c) cp(t)``, transmitted acceleration (19)
      ``S(r)^T Xddot_c + [-w^2 r + 2 w R J2 cpdot + R cpddot, cphiddot]``;
    * Baumgarte terms added to the transmitted acceleration:
      ``kp H (X_des - X^i) + kd H (Xdot_des - J qdot)`` with
      ``X_des = [p_c + r, phi_c + cphi]`` (orientation difference wrapped),
      ``Xdot_des = S(r)^T Xdot_c`` (holding) or ``S(r)^T Xdot_c + [R cpdot, cphidot]``
      (relative);
    * torque: paper law (22) ``A^T G^+ K (X_c* - X_c) - B qdot``; contact-spring law
      ``A^T H K (X*^i - X^i) - B qdot``; relative arms (23) ``-B qdot``;
    * writing the transmitted acceleration minus ``H Jdot qdot + A tau`` as
      ``G^T Xddot_c + c`` (eq. 20-21), ``lambda = W (G^T Xddot_c + c)``.

    Task point (eqs. 16-17, exact coupling): ``(M_c + sum_holding G W G^T) Xddot_c =
    - sum_holding G W c``; relative arms add nothing to the sums.  Then per arm
    ``lambda = W (G^T Xddot_c + c)`` and ``qddot = tau + A^T lambda`` (eq. 15).

    Returns:
        dict with ``"task_acc"`` (3,), ``"qdd"`` (list, full length, zeros at fixed joints),
        ``"lam"`` (list of (3,): point contacts zero-padded ``[f_x, f_y, 0]``), ``"tau"``
        (list, full length, zeros at fixed joints).
    """
    if law not in LAWS:
        raise ValueError(f"unknown law {law!r}; expected one of {LAWS}")
    arms = scenario.arms
    n = len(arms)
    if len(q) != n or len(qd) != n:
        raise ValueError("q and qd need one array per arm")

    X_c = np.asarray(task_pose, dtype=float)
    Xdot_c = np.asarray(task_vel, dtype=float)
    X_star = np.asarray(target, dtype=float)
    p_c = X_c[:2]
    phi_c = float(X_c[2])
    w = float(Xdot_c[2])
    R = rotation(phi_c)
    M_c = np.diag(np.asarray(scenario.inertia, dtype=float))
    kp = float(scenario.stabilisation.kp)
    kd = float(scenario.stabilisation.kd)

    # Task-point error of the paper's law, orientation wrapped: e = X_c* - X_c.
    e_task = pose_difference(X_star, X_c)

    # ---- per-arm subsystem: everything that does not depend on Xddot_c -----------------
    per_arm = []
    for i, arm in enumerate(arms):
        m = arm.n_joints
        q_i = np.asarray(q[i], dtype=float)
        qd_i = np.asarray(qd[i], dtype=float).copy()
        if q_i.shape != (m,) or qd_i.shape != (m,):
            raise ValueError(f"arm {arm.name}: q and qd must have shape ({m},)")
        act = _default_active(arm) if active is None else np.asarray(active[i], dtype=bool)
        if act.shape != (m,):
            raise ValueError(f"arm {arm.name}: active must have shape ({m},)")
        qd_i[~act] = 0.0  # a fixed joint does not move
        idx = np.flatnonzero(act)

        K, B_full = _gains(arm)
        B = B_full[np.ix_(idx, idx)]
        H = contact_matrix(arm.contact)

        # Kinematics; the reduced Jacobian literally drops the fixed joints' columns.
        X_i = forward_kinematics(arm, q_i)
        J_full = jacobian(arm, q_i)
        J = J_full[:, idx]
        qd_a = qd_i[idx]
        Jdqd = jdot_qdot(arm, q_i, qd_i)  # = Jdot_active qdot_active since fixed qdot = 0
        A = H @ J  # eq. 15
        W = np.linalg.inv(A @ A.T)

        if arm.holds_object:
            cp = np.asarray(arm.grasp[:2], dtype=float)
            cphi = float(arm.grasp[2])
            r = R @ cp
            S = s_matrix(r)
            G = g_matrix(r, H)
            # eq. 18: free (Xddot_c-independent) part of the transmitted acceleration.
            acc_free = gdot_t_xdot_c(r, H, w)
            X_des = np.array([p_c[0] + r[0], p_c[1] + r[1], phi_c + cphi])
            Xdot_des = S.T @ Xdot_c
            # Torque.
            if law == "paper":
                G_plus = g_pseudo_inverse(G)
                tau_a = A.T @ (G_plus @ (K @ e_task)) - B @ qd_a  # eq. 22
            else:
                X_star_i = _attached_point_at_target(arm, X_star)
                d_i = pose_difference(X_star_i, X_i)
                tau_a = A.T @ (H @ (K @ d_i)) - B @ qd_a  # contact spring
        else:
            motion = arm.relative_motion
            if motion is None:
                raise ValueError(f"arm {arm.name}: relative contact without relative_motion")
            cX, cXd, cXdd = relative_motion_profile(motion, t)
            cp, cphi = cX[:2], float(cX[2])
            cpd, cphid = cXd[:2], float(cXd[2])
            cpdd, cphidd = cXdd[:2], float(cXdd[2])
            r = R @ cp
            S = s_matrix(r)
            G = S  # Xddot_c enters the relative arm's constraint through S(r)^T (eq. 19)
            # eq. 19 (design doc §6): S(r)^T Xddot_c + [ -w^2 r + 2 w R J2 cpdot + R cpddot, cphiddot ]
            lin = -w * w * r + 2.0 * w * (R @ J2 @ cpd) + R @ cpdd
            acc_free = np.array([lin[0], lin[1], cphidd])
            X_des = np.array([p_c[0] + r[0], p_c[1] + r[1], phi_c + cphi])
            Rcpd = R @ cpd
            Xdot_des = S.T @ Xdot_c + np.array([Rcpd[0], Rcpd[1], cphid])
            tau_a = -B @ qd_a  # eq. 23

        if not planner_torque:
            tau_a = np.zeros(len(idx))
        if tau_extra is not None and tau_extra[i] is not None:
            extra = np.asarray(tau_extra[i], dtype=float)
            if extra.shape != (m,):
                raise ValueError(f"arm {arm.name}: tau_extra must have shape ({m},)")
            tau_a = tau_a + extra[idx]

        # Baumgarte stabilisation of the transmitted acceleration.
        stab = kp * (H @ pose_difference(X_des, X_i)) + kd * (H @ (Xdot_des - J @ qd_a))

        # eqs. 20-21: lambda = W (G^T Xddot_c + c),  c = free + stab - H Jdot qdot - A tau.
        c = acc_free + stab - H @ Jdqd - A @ tau_a

        per_arm.append(dict(idx=idx, A=A, W=W, G=G, c=c, tau_a=tau_a, H=H))

    # ---- task point: (M_c + sum G W G^T) Xddot_c = - sum G W c (eqs. 16-17) -------------
    lhs = M_c.copy()
    rhs = np.zeros(3)
    for arm, data in zip(arms, per_arm, strict=True):
        if not arm.holds_object:
            continue  # relative arms add nothing to the sum in (16)
        G, W, c = data["G"], data["W"], data["c"]
        lhs = lhs + G @ W @ G.T
        rhs = rhs - G @ W @ c
    task_acc = np.linalg.solve(lhs, rhs)

    # ---- broadcast back: lambda and qddot per arm (eqs. 15, 21) ----------------------------
    qdd_out, lam_out, tau_out = [], [], []
    for arm, data in zip(arms, per_arm, strict=True):
        m = arm.n_joints
        idx, A, W, G, c, tau_a = (data[k] for k in ("idx", "A", "W", "G", "c", "tau_a"))
        lam = W @ (G.T @ task_acc + c)
        qdd_a = tau_a + A.T @ lam

        qdd_full = np.zeros(m)
        qdd_full[idx] = qdd_a
        tau_full = np.zeros(m)
        tau_full[idx] = tau_a
        lam3 = np.zeros(3)
        lam3[: lam.shape[0]] = lam

        qdd_out.append(qdd_full)
        lam_out.append(lam3)
        tau_out.append(tau_full)

    return {"task_acc": task_acc, "qdd": qdd_out, "lam": lam_out, "tau": tau_out}


# ---------------------------------------------------------------------------------------
# Energy (eqs. 24-28)
# ---------------------------------------------------------------------------------------


def reference_energy(scenario, task_pose, task_vel, q: list, qd: list, target, *, law: str = "paper") -> float:
    """The energy function ``H`` of eqs. 24-28.

    * ``law="paper"``: ``H = sum_holding 1/2 e^T K^i e + 1/2 Xdot_c^T M_c Xdot_c
      + 1/2 sum_all qdot^T qdot`` with ``e = X_c* - X_c`` (orientation wrapped).
    * ``law="contact-spring"``: the potential is instead
      ``sum_holding 1/2 d^T (H K H^T) d`` with ``d = H (X*^i - X^i)``,
      ``X*^i = [p_c* + R(phi_c*) cp, phi_c* + cphi]``, ``X^i`` the arm's forward kinematics
      (orientation difference wrapped).

    ``qdot`` is used as given for every joint (fixed joints are expected to have 0).
    """
    if law not in LAWS:
        raise ValueError(f"unknown law {law!r}; expected one of {LAWS}")
    X_c = np.asarray(task_pose, dtype=float)
    Xdot_c = np.asarray(task_vel, dtype=float)
    X_star = np.asarray(target, dtype=float)
    M_c = np.diag(np.asarray(scenario.inertia, dtype=float))

    potential = 0.0
    for i, arm in enumerate(scenario.arms):
        if not arm.holds_object:
            continue
        K = np.diag(np.asarray(arm.K, dtype=float))
        if law == "paper":
            e = pose_difference(X_star, X_c)  # eq. 27
            potential += 0.5 * e @ K @ e
        else:
            H = contact_matrix(arm.contact)
            X_i = forward_kinematics(arm, np.asarray(q[i], dtype=float))
            d = H @ pose_difference(_attached_point_at_target(arm, X_star), X_i)
            potential += 0.5 * d @ (H @ K @ H.T) @ d

    kinetic_task = 0.5 * Xdot_c @ M_c @ Xdot_c  # eq. 28
    kinetic_joints = 0.0
    for qd_i in qd:  # eqs. 25-26: all arms, holding and relative
        qd_i = np.asarray(qd_i, dtype=float)
        kinetic_joints += 0.5 * qd_i @ qd_i
    return float(potential + kinetic_task + kinetic_joints)
