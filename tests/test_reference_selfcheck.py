"""Self-checks of the reference (oracle) planner, tests/oracles/reference_planner.py.

These check the oracle against the equations it implements (finite differences, the
constraint equations 16-20, the energy identity 34), not against the optimised kernel.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vd_env.scenario import ArmSpec, RelativeMotion, Scenario, Stabilisation

from oracles.reference_planner import (
    forward_kinematics,
    jacobian,
    jdot_qdot,
    reference_derivatives,
    reference_energy,
    relative_motion_profile,
)

BASES = [(-0.8, -0.4, 0.0), (0.8, -0.4, 0.0), (0.5, 0.9, 0.0)]
# Non-singular postures putting the end points near (-0.1, 0), (0.1, 0), (0, 0.1).
Q0 = [
    (2.309, -1.366, -1.524, 0.581),
    (0.824, 1.376, 1.514, -0.573),
    (-0.899, -1.786, -0.682, 1.797),
]
TARGET = np.array([0.1, 0.05, 0.3])


# --- independent helpers (written here, not taken from the module under test) -----------


def rot(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, -s], [s, c]])


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def S_of(r):
    return np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-r[1], r[0], 1.0]])


def H_of(contact):
    return np.eye(3) if contact != "point" else np.eye(3)[:2]


def grasp_from_fk(arm, q, task_pose):
    """grasp = [R^T (p - p_c), theta_m - phi_c] so that the chain is closed at task_pose."""
    X = forward_kinematics(arm, np.asarray(q, float))
    cp = rot(task_pose[2]).T @ (X[:2] - task_pose[:2])
    return (float(cp[0]), float(cp[1]), float(X[2] - task_pose[2]))


def make_scenario(contact="rigid", task_pose=(0.0, 0.0, 0.0), fixed=((), (), ()), inertia=(50.0, 50.0, 50.0)):
    task_pose = np.asarray(task_pose, float)
    arms = []
    for k, (base, q0) in enumerate(zip(BASES, Q0, strict=True)):
        proto = ArmSpec(name=f"arm_{k}", base=base, links=(0.4,) * 4, contact=contact,
                        grasp=(0.0, 0.0, 0.0), q0=q0, fixed_joints=tuple(fixed[k]),
                        K=(100.0, 100.0, 100.0), B=(10.0, 10.0, 10.0, 10.0))
        arms.append(replace(proto, grasp=grasp_from_fk(proto, q0, task_pose)))
    return Scenario(name="selfcheck", arms=tuple(arms), task_pose=tuple(task_pose), target=tuple(TARGET),
                    inertia=inertia, stabilisation=Stabilisation(kp=400.0, kd=40.0))


def closed_chain_qd(arm, q, task_pose, task_vel, rng, active=None, extra_vel=None):
    """Joint velocities with H J qd = H (S(r)^T Xdot_c [+ extra]) (velocity-level closure)."""
    m = arm.n_joints
    act = np.ones(m, bool) if active is None else np.asarray(active, bool)
    J = jacobian(arm, np.asarray(q, float))[:, act]
    H = H_of(arm.contact)
    cp = np.asarray(arm.grasp[:2]) if extra_vel is None else extra_vel[0]
    r = rot(task_pose[2]) @ cp
    b = S_of(r).T @ task_vel
    if extra_vel is not None:
        b = b + extra_vel[1]
    A = H @ J
    qa = np.linalg.pinv(A) @ (H @ b)
    null = np.eye(A.shape[1]) - np.linalg.pinv(A) @ A
    qa = qa + null @ rng.normal(size=A.shape[1]) * 0.3
    qd = np.zeros(m)
    qd[act] = qa
    return qd


def active_of(arm):
    act = np.ones(arm.n_joints, bool)
    act[list(arm.fixed_joints)] = False
    return act


# --- kinematics ---------------------------------------------------------------------------


def test_jacobian_and_jdot_qdot_against_finite_differences():
    rng = np.random.default_rng(0)
    for m in (2, 3, 5):
        arm = ArmSpec(name="r", base=tuple(rng.normal(size=3)), links=tuple(rng.uniform(0.2, 0.7, m)),
                      contact="rigid", grasp=(0, 0, 0), q0=(0.0,) * m, B=(1.0,) * m)
        q = rng.uniform(-np.pi, np.pi, m)
        qd = rng.normal(size=m)
        h = 1e-6
        J_fd = np.column_stack([
            (forward_kinematics(arm, q + h * e) - forward_kinematics(arm, q - h * e)) / (2 * h)
            for e in np.eye(m)
        ])
        np.testing.assert_allclose(jacobian(arm, q), J_fd, atol=1e-8)
        # Jdot qdot = d/dt (J(q(t)) qdot) at constant qdot: FD of J along qdot ...
        h = 1e-6
        jd_fd = (jacobian(arm, q + h * qd) @ qd - jacobian(arm, q - h * qd) @ qd) / (2 * h)
        np.testing.assert_allclose(jdot_qdot(arm, q, qd), jd_fd, atol=1e-7)
        # ... and the second difference of the end point along q(t) = q + t qdot.
        h = 1e-4
        X2 = (forward_kinematics(arm, q + h * qd) - 2 * forward_kinematics(arm, q)
              + forward_kinematics(arm, q - h * qd)) / h**2
        np.testing.assert_allclose(jdot_qdot(arm, q, qd), X2, atol=1e-5)


# --- relative-motion profile ----------------------------------------------------------------


def test_bang_bang_reproduces_eq38():
    mot = RelativeMotion(start=(-0.1, 0.1, 4 * np.pi / 3), end=(0.1, 0.1, 4 * np.pi / 3), t0=0.0,
                         duration=2.0, profile="bang-bang")
    for t in (-0.5, 0.0, 0.3, 0.999, 1.0, 1.5, 2.0, 2.7):
        x, v, a = relative_motion_profile(mot, t)
        if t < 0:
            ex, ev, ea = -0.1, 0.0, 0.0
        elif t < 1:
            ex, ev, ea = 0.1 * t**2 - 0.1, 0.2 * t, 0.2
        elif t <= 2:
            ex, ev, ea = -0.1 * t**2 + 0.4 * t - 0.3, -0.2 * t + 0.4, -0.2
        else:
            ex, ev, ea = 0.1, 0.0, 0.0
        np.testing.assert_allclose(x, [ex, 0.1, 4 * np.pi / 3], atol=1e-14)
        np.testing.assert_allclose(v, [ev, 0.0, 0.0], atol=1e-14)
        np.testing.assert_allclose(a, [ea, 0.0, 0.0], atol=1e-14)


@pytest.mark.parametrize("profile", ["bang-bang", "quintic"])
def test_profile_derivatives_by_finite_differences(profile):
    mot = RelativeMotion(start=(0.1, -0.2, 3.0), end=(-0.3, 0.4, -2.5), t0=0.7, duration=1.6, profile=profile)
    h = 1e-5
    for t in np.linspace(0.75, 2.25, 9):
        if abs((t - 0.7) / 1.6 - 0.5) < 1e-3:
            continue  # bang-bang switch
        x, v, a = relative_motion_profile(mot, t)
        xp, vp, _ = relative_motion_profile(mot, t + h)
        xm, vm, _ = relative_motion_profile(mot, t - h)
        np.testing.assert_allclose(v, (xp - xm) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(a, (vp - vm) / (2 * h), atol=1e-6)
    x_end, v_end, _ = relative_motion_profile(mot, 0.7 + 1.6)
    np.testing.assert_allclose(x_end, mot.end, atol=1e-14)  # orientation not wrapped
    np.testing.assert_allclose(v_end, 0.0, atol=1e-14)


# --- constraint equations (16-20) -------------------------------------------------------------


def check_constraints(scen, out, task_pose, task_vel, q, qd, active=None, atol=1e-9):
    """A qdd + H Jdot qd = G^T Xddot_c + Gdot^T Xdot_c, and M_c Xddot_c = -sum G lambda."""
    phi = task_pose[2]
    w = task_vel[2]
    force = np.zeros(3)
    for i, arm in enumerate(scen.arms):
        act = active_of(arm) if active is None else active[i]
        H = H_of(arm.contact)
        J = jacobian(arm, q[i])[:, act]
        A = H @ J
        r = rot(phi) @ np.asarray(arm.grasp[:2])
        G = S_of(r) @ H.T
        lhs = A @ out["qdd"][i][act] + H @ jdot_qdot(arm, q[i], qd[i])
        rhs = G.T @ out["task_acc"] + H @ np.array([-w**2 * r[0], -w**2 * r[1], 0.0])
        np.testing.assert_allclose(lhs, rhs, atol=atol)
        np.testing.assert_allclose(out["qdd"][i][~act], 0.0, atol=0)
        np.testing.assert_allclose(out["tau"][i][~act], 0.0, atol=0)
        # qdd = tau + A^T lambda (eq. 15)
        lam = out["lam"][i][: H.shape[0]]
        np.testing.assert_allclose(out["qdd"][i][act], out["tau"][i][act] + A.T @ lam, atol=1e-10)
        if arm.contact == "point":
            assert out["lam"][i][2] == 0.0
        force -= G @ lam
    M_c = np.diag(scen.inertia)
    np.testing.assert_allclose(M_c @ out["task_acc"], force, atol=1e-8)


@pytest.mark.parametrize("contact", ["rigid", "point"])
@pytest.mark.parametrize("law", ["paper", "contact-spring"])
@pytest.mark.parametrize("task_pose", [(0.0, 0.0, 0.0), (0.03, -0.02, 0.4)])
def test_closed_chain_constraints(contact, law, task_pose):
    rng = np.random.default_rng(1)
    task_pose = np.array(task_pose)
    scen = make_scenario(contact, task_pose)
    task_vel = np.array([0.05, -0.03, 0.4])
    q = [np.array(a.q0) for a in scen.arms]
    qd = [closed_chain_qd(a, qi, task_pose, task_vel, rng) for a, qi in zip(scen.arms, q, strict=True)]
    out = reference_derivatives(scen, 0.0, task_pose, task_vel, q, qd, TARGET, law=law)
    assert out["task_acc"].shape == (3,)
    check_constraints(scen, out, task_pose, task_vel, q, qd)
    assert np.linalg.norm(out["task_acc"]) > 1e-3  # a non-trivial state


def test_fixed_joints_fig6a():
    rng = np.random.default_rng(2)
    task_pose = np.zeros(3)
    scen = make_scenario("rigid", task_pose, fixed=((0,), (0,), ()))
    task_vel = np.array([-0.02, 0.04, -0.1])
    q = [np.array(a.q0) for a in scen.arms]
    qd = [
        closed_chain_qd(a, qi, task_pose, task_vel, rng, active=active_of(a))
        for a, qi in zip(scen.arms, q, strict=True)
    ]
    out = reference_derivatives(scen, 0.0, task_pose, task_vel, q, qd, TARGET)
    check_constraints(scen, out, task_pose, task_vel, q, qd)
    # explicit `active` equals the default built from fixed_joints
    out2 = reference_derivatives(scen, 0.0, task_pose, task_vel, q, qd, TARGET,
                                 active=[active_of(a) for a in scen.arms])
    np.testing.assert_array_equal(out["task_acc"], out2["task_acc"])


def test_baumgarte_terms_on_open_chain():
    """Off the constraint, the residual of (20) is exactly the stabilisation term."""
    rng = np.random.default_rng(3)
    task_pose = np.array([0.01, 0.02, 0.1])
    scen = make_scenario("point", np.zeros(3))
    task_vel = np.array([0.05, -0.03, 0.4])
    q = [np.array(a.q0) + rng.normal(size=4) * 1e-2 for a in scen.arms]
    qd = [rng.normal(size=4) * 0.1 for _ in scen.arms]
    out = reference_derivatives(scen, 0.0, task_pose, task_vel, q, qd, TARGET, law="paper")
    kp, kd = scen.stabilisation.kp, scen.stabilisation.kd
    w = task_vel[2]
    for i, arm in enumerate(scen.arms):
        H = H_of(arm.contact)
        J = jacobian(arm, q[i])
        r = rot(task_pose[2]) @ np.asarray(arm.grasp[:2])
        G = S_of(r) @ H.T
        X = forward_kinematics(arm, q[i])
        X_des = np.r_[task_pose[:2] + r, task_pose[2] + arm.grasp[2]]
        dX = X_des - X
        dX[2] = wrap(dX[2])
        stab = kp * H @ dX + kd * (G.T @ task_vel - H @ J @ qd[i])
        resid = H @ J @ out["qdd"][i] + H @ jdot_qdot(arm, q[i], qd[i]) - (
            G.T @ out["task_acc"] + H @ np.array([-w**2 * r[0], -w**2 * r[1], 0.0]))
        np.testing.assert_allclose(resid, stab, atol=1e-9)


def test_tau_extra_and_planner_torque():
    rng = np.random.default_rng(4)
    scen = make_scenario("rigid", np.zeros(3), fixed=((1,), (), ()))
    q = [np.array(a.q0) for a in scen.arms]
    qd = [rng.normal(size=4) * 0.1 for _ in scen.arms]
    qd[0][1] = 0.0
    extra = [rng.normal(size=4) for _ in scen.arms]
    base = reference_derivatives(scen, 0.0, np.zeros(3), np.zeros(3), q, qd, TARGET)
    both = reference_derivatives(scen, 0.0, np.zeros(3), np.zeros(3), q, qd, TARGET, tau_extra=extra)
    only = reference_derivatives(scen, 0.0, np.zeros(3), np.zeros(3), q, qd, TARGET, tau_extra=extra,
                                 planner_torque=False)
    for i in range(3):
        act = active_of(scen.arms[i])
        expect = np.where(act, base["tau"][i] + extra[i], 0.0)
        np.testing.assert_allclose(both["tau"][i], expect, atol=1e-12)
        np.testing.assert_allclose(only["tau"][i], np.where(act, extra[i], 0.0), atol=0)


# --- relative arm (eq. 19) --------------------------------------------------------------------


@pytest.mark.parametrize("profile", ["bang-bang", "quintic"])
def test_relative_arm_follows_eq19(profile):
    """Arms 1, 2 rigid, arm 3 relative: its end point acceleration is d2/dt2 of
    [p_c(t) + R(phi_c(t)) cp(t), phi_c(t) + cphi(t)] along the task point's motion."""
    rng = np.random.default_rng(5)
    task_pose = np.array([0.02, -0.01, 0.3])
    base = make_scenario("rigid", task_pose)
    arm3 = base.arms[2]
    t = 0.5
    d = np.array([0.2, 0.05, 0.3])
    T = 2.0
    g = np.asarray(arm3.grasp)
    # choose start so that cX(t) equals the FK-consistent grasp at time t
    probe = RelativeMotion(start=(0, 0, 0), end=tuple(d), t0=0.0, duration=T, profile=profile)
    offset, _, _ = relative_motion_profile(probe, t)
    start = g - offset
    mot = RelativeMotion(start=tuple(start), end=tuple(start + d), t0=0.0, duration=T, profile=profile)
    arm3 = replace(arm3, contact="relative", relative_motion=mot)
    scen = base.with_arms((base.arms[0], base.arms[1], arm3))
    cX, cXd, cXdd = relative_motion_profile(mot, t)
    np.testing.assert_allclose(cX, g, atol=1e-14)

    task_vel = np.array([0.05, -0.03, 0.4])
    q = [np.array(a.q0) for a in scen.arms]
    qd = [closed_chain_qd(a, qi, task_pose, task_vel, rng) for a, qi in zip(scen.arms[:2], q[:2], strict=True)]
    R = rot(task_pose[2])
    qd.append(closed_chain_qd(arm3, q[2], task_pose, task_vel, rng,
                              extra_vel=(cX[:2], np.r_[R @ cXd[:2], cXd[2]])))
    # the relative arm's velocity is closed too
    X3dot = jacobian(arm3, q[2]) @ qd[2]
    out = reference_derivatives(scen, t, task_pose, task_vel, q, qd, TARGET)

    acc = out["task_acc"]

    def x_des(s):
        pc = task_pose + task_vel * s + 0.5 * acc * s**2
        c, _, _ = relative_motion_profile(mot, t + s)
        return np.r_[pc[:2] + rot(pc[2]) @ c[:2], pc[2] + c[2]]

    h = 1e-3  # x_des is polynomial in s up to the rotation, so h can be large
    xdot_fd = (x_des(h) - x_des(-h)) / (2 * h)
    xdd_fd = (x_des(h) - 2 * x_des(0.0) + x_des(-h)) / h**2
    np.testing.assert_allclose(X3dot, xdot_fd, atol=1e-6)
    X3dd = jacobian(arm3, q[2]) @ out["qdd"][2] + jdot_qdot(arm3, q[2], qd[2])
    np.testing.assert_allclose(X3dd, xdd_fd, atol=1e-5)
    # the relative arm adds nothing to the task point: M_c Xddot_c = -sum over arms 1, 2
    force = np.zeros(3)
    for i in range(2):
        r = R @ np.asarray(scen.arms[i].grasp[:2])
        force -= S_of(r) @ out["lam"][i]
    np.testing.assert_allclose(np.diag(scen.inertia) @ acc, force, atol=1e-8)
    # its lambda: qdd = tau + J^T lambda with the full 3-vector
    np.testing.assert_allclose(out["qdd"][2], out["tau"][2] + jacobian(arm3, q[2]).T @ out["lam"][2], atol=1e-10)
    np.testing.assert_allclose(out["tau"][2], -10.0 * qd[2], atol=1e-12)  # eq. 23


# --- energy (eqs. 24-34) ------------------------------------------------------------------------


def energy_rates(scen, law, task_pose, task_vel, q, qd):
    out = reference_derivatives(scen, 0.0, task_pose, task_vel, q, qd, TARGET, law=law)
    # finite difference of H along the flow
    h = 1e-6

    def H_at(s):
        return reference_energy(scen, task_pose + s * task_vel, task_vel + s * out["task_acc"],
                                [qi + s * qdi for qi, qdi in zip(q, qd, strict=True)],
                                [qdi + s * qddi for qdi, qddi in zip(qd, out["qdd"], strict=True)], TARGET, law=law)

    hdot_fd = (H_at(h) - H_at(-h)) / (2 * h)
    dissipation = -sum(qdi @ np.diag(a.B) @ qdi for a, qdi in zip(scen.arms, qd, strict=True))
    return out, hdot_fd, dissipation


def test_energy_rate_paper_law_rigid():
    rng = np.random.default_rng(6)
    task_pose = np.zeros(3)
    scen = make_scenario("rigid", task_pose)
    task_vel = np.array([0.05, -0.03, 0.4])
    q = [np.array(a.q0) for a in scen.arms]
    qd = [closed_chain_qd(a, qi, task_pose, task_vel, rng) for a, qi in zip(scen.arms, q, strict=True)]
    out, hdot_fd, dissipation = energy_rates(scen, "paper", task_pose, task_vel, q, qd)
    # chain rule, eqs. 29-31
    e = TARGET - task_pose
    e[2] = wrap(e[2])
    hdot = (sum(-task_vel @ np.diag(a.K) @ e for a in scen.arms)
            + task_vel @ np.diag(scen.inertia) @ out["task_acc"]
            + sum(qdi @ qddi for qdi, qddi in zip(qd, out["qdd"], strict=True)))
    assert dissipation < -1e-3
    np.testing.assert_allclose(hdot, dissipation, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(hdot_fd, dissipation, rtol=1e-6, atol=1e-8)
    # energy value at the state, eqs. 24-28
    e_val = reference_energy(scen, task_pose, task_vel, q, qd, TARGET)
    expect = (3 * 0.5 * e @ np.diag([100.0] * 3) @ e + 0.5 * task_vel @ np.diag(scen.inertia) @ task_vel
              + 0.5 * sum(qdi @ qdi for qdi in qd))
    assert e_val == pytest.approx(expect, rel=1e-12)


@pytest.mark.parametrize("contact", ["rigid", "point"])
def test_energy_rate_contact_spring(contact):
    """The contact-spring law is an exact gradient: Hdot = -sum qd^T B qd for any contact."""
    rng = np.random.default_rng(7)
    task_pose = np.array([0.03, -0.02, 0.4])
    scen = make_scenario(contact, task_pose)
    task_vel = np.array([0.05, -0.03, 0.4])
    q = [np.array(a.q0) for a in scen.arms]
    qd = [closed_chain_qd(a, qi, task_pose, task_vel, rng) for a, qi in zip(scen.arms, q, strict=True)]
    out, hdot_fd, dissipation = energy_rates(scen, "contact-spring", task_pose, task_vel, q, qd)
    np.testing.assert_allclose(hdot_fd, dissipation, rtol=1e-6, atol=1e-8)


def test_energy_rate_paper_law_point_contact_is_not_dissipative_in_general():
    """Design note: with point contacts Hdot = sum Xdot_c^T (G G^+ - I) K e - sum qd^T B qd."""
    rng = np.random.default_rng(8)
    task_pose = np.zeros(3)
    scen = make_scenario("point", task_pose)
    task_vel = np.array([0.05, -0.03, 0.4])
    q = [np.array(a.q0) for a in scen.arms]
    qd = [closed_chain_qd(a, qi, task_pose, task_vel, rng) for a, qi in zip(scen.arms, q, strict=True)]
    out, hdot_fd, dissipation = energy_rates(scen, "paper", task_pose, task_vel, q, qd)
    e = TARGET - task_pose
    extra = 0.0
    for a in scen.arms:
        G = S_of(np.asarray(a.grasp[:2]))[:, :2]
        Gp = np.linalg.inv(G.T @ G) @ G.T
        extra += task_vel @ (G @ Gp - np.eye(3)) @ np.diag(a.K) @ e
    assert abs(extra) > 1e-3
    np.testing.assert_allclose(hdot_fd, extra + dissipation, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("contact", ["rigid", "point"])
def test_torque_laws_by_hand(contact):
    """eq. 22 and the contact-spring law, written out independently."""
    rng = np.random.default_rng(9)
    task_pose = np.array([0.03, -0.02, 0.4])
    target = np.array([0.1, 0.05, 0.3 + 2 * np.pi])  # orientation error must be wrapped
    scen = make_scenario(contact, task_pose)
    q = [np.array(a.q0) + rng.normal(size=4) * 1e-2 for a in scen.arms]
    qd = [rng.normal(size=4) * 0.1 for _ in scen.arms]
    task_vel = np.array([0.05, -0.03, 0.4])
    paper = reference_derivatives(scen, 0.0, task_pose, task_vel, q, qd, target, law="paper")
    spring = reference_derivatives(scen, 0.0, task_pose, task_vel, q, qd, target, law="contact-spring")
    e = target - task_pose
    e[2] = wrap(e[2])
    for i, a in enumerate(scen.arms):
        H = H_of(contact)
        A = H @ jacobian(a, q[i])
        K = np.diag(a.K)
        G = S_of(rot(task_pose[2]) @ np.asarray(a.grasp[:2])) @ H.T
        Gp = np.linalg.pinv(G)
        np.testing.assert_allclose(paper["tau"][i], A.T @ Gp @ K @ e - 10.0 * qd[i], atol=1e-10)
        x_star = np.r_[target[:2] + rot(target[2]) @ np.asarray(a.grasp[:2]), target[2] + a.grasp[2]]
        d = x_star - forward_kinematics(a, q[i])
        d[2] = wrap(d[2])
        np.testing.assert_allclose(spring["tau"][i], A.T @ H @ K @ d - 10.0 * qd[i], atol=1e-10)
