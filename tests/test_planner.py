"""Physics invariants of the planner (design doc) and agreement with the numpy oracle."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vd_env import Planner
from vd_env.geometry import rotation
from vd_env.paper.metrics import ENERGY_RISE_TOLERANCE, largest_energy_rise
from vd_env.planner.rollout import simulate
from vd_env.scenario import RelativeMotion
from vd_env.scenario.generators import random_scenario, ring_scenario

from oracles import reference_planner as reference

CHAIN_TOLERANCE = 1e-6  # m, the bound on the closed chain's error every planner run keeps


def untuned_scenarios():
    """Scenarios nobody tuned: 2-4 arms, 3-5 links, mixed contacts, locked joints."""
    rng = np.random.default_rng(2024)
    out = [random_scenario(rng) for _ in range(5)]
    out.append(ring_scenario(2, links=[(0.45, 0.4, 0.35), (0.3, 0.3, 0.3, 0.3, 0.3)]))
    out.append(
        ring_scenario(
            3, contacts=["rigid", "point", "relative"], fixed_joints=[(0,), (), (1,)], relative_profile="quintic"
        )
    )
    return out


def rigid_only(sc):
    return all(a.contact == "rigid" for a in sc.arms)


# ----------------------------------------------------------------------------- oracle
@pytest.mark.parametrize("case", ["fig5", "fig6a", "fig6b", "fig6c"])
@pytest.mark.parametrize("law", ["paper", "contact-spring"])
@pytest.mark.parametrize("projection", [False, True])
def test_kernel_matches_independent_numpy_reference(paper, case, law, projection):
    """Random states (off the constraint manifold too), random targets and extra torques.

    With the projection on, the planner's dynamics drop the Baumgarte terms (the projection
    replaces them), so the oracle is given kp = kd = 0; the oracle itself never projects."""
    sc = paper[case]
    sc = replace(sc, singularity=replace(sc.singularity, threshold=1e-12))  # the oracle does not damp
    planner = Planner(sc, law=law, projection=projection)
    if projection:
        sc = replace(sc, stabilisation=replace(sc.stabilisation, kp=0.0, kd=0.0))
    rng = np.random.default_rng(7)
    n = [a.n_joints for a in sc.arms]
    for _ in range(10):
        s = planner.initial_state()
        s.t[:] = rng.uniform(0, 2.5)
        s.task_pose[0] += rng.normal(0, 0.02, 3)
        s.task_vel[0] = rng.normal(0, 0.3, 3)
        s.q[0] += rng.normal(0, 0.05, s.q[0].shape) * s.active[0]
        s.qd[0] = rng.normal(0, 0.5, s.q[0].shape) * s.active[0]
        s.target[0] += rng.normal(0, 0.3, 3)
        extra = rng.normal(0, 1, s.q.shape)
        d = planner.diagnostics(s, torque_extra=extra)
        qs = [s.q[0, i, : n[i]] for i in range(sc.n_arms)]
        qds = [s.qd[0, i, : n[i]] for i in range(sc.n_arms)]
        ref = reference.reference_derivatives(
            sc, s.t[0], s.task_pose[0], s.task_vel[0], qs, qds, s.target[0], law=law,
            active=[s.active[0, i, : n[i]] > 0 for i in range(sc.n_arms)],
            tau_extra=[extra[0, i, : n[i]] for i in range(sc.n_arms)],
        )
        np.testing.assert_allclose(d.task_acc[0], ref["task_acc"], rtol=1e-9, atol=1e-9)
        for i in range(sc.n_arms):
            np.testing.assert_allclose(d.qdd[0, i, : n[i]], ref["qdd"][i], rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(d.lam[0, i], ref["lam"][i], rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(d.tau[0, i, : n[i]], ref["tau"][i], rtol=1e-9, atol=1e-9)
        energy = reference.reference_energy(sc, s.task_pose[0], s.task_vel[0], qs, qds, s.target[0], law=law)
        assert d.energy[0] == pytest.approx(energy, rel=1e-12)


# ----------------------------------------------------------------------------- energy
@pytest.mark.parametrize("case", ["fig5", "fig6a"])
@pytest.mark.parametrize("law", ["paper", "contact-spring"])
def test_energy_never_rises_with_rigid_grasps_paper_cases(paper, case, law):
    traj = simulate(paper[case], law=law)
    assert largest_energy_rise(traj.energy) <= ENERGY_RISE_TOLERANCE
    assert traj.energy[-1] < 0.05 * traj.energy[0]


def test_energy_never_rises_with_rigid_grasps_untuned():
    checked = 0
    for sc in untuned_scenarios():
        if not rigid_only(sc):
            sc = sc.with_arms(tuple(replace(a, contact="rigid", relative_motion=None) for a in sc.arms))
        traj = simulate(sc, duration=6.0)
        assert largest_energy_rise(traj.energy) <= ENERGY_RISE_TOLERANCE, sc.name
        checked += 1
    assert checked >= 5


def test_contact_spring_energy_never_rises_for_point_contacts(paper):
    """The design doc's variant (§9) is an exact gradient for every contact type."""
    traj = simulate(paper["fig6b"], law="contact-spring")
    assert largest_energy_rise(traj.energy) <= ENERGY_RISE_TOLERANCE
    assert traj.energy[-1] < 0.5 * traj.energy[0]
    # (the orientation still swings slowly: small levers against M_c's 50 kg m^2, under
    # either law; monotone energy does not make that mode well damped)


def test_paper_law_energy_can_rise_with_point_contacts(paper):
    """Measured, as design doc §9 warns: G G^+ is a projection, the proof does not hold."""
    traj = simulate(paper["fig6b"])
    assert largest_energy_rise(traj.paper_energy) > 1e-4


# ----------------------------------------------------------------------------- constraints
@pytest.mark.parametrize("case", ["fig5", "fig6a", "fig6b", "fig6c"])
def test_closed_chains_stay_shut_paper_cases(paper, case):
    traj = simulate(paper[case])
    assert np.max(traj.constraint_error) <= CHAIN_TOLERANCE
    assert np.max(traj.orientation_error) <= CHAIN_TOLERANCE


def test_closed_chains_stay_shut_untuned():
    for sc in untuned_scenarios():
        for law in ("paper", "contact-spring"):
            traj = simulate(sc, duration=5.0, law=law)
            assert np.max(traj.constraint_error) <= CHAIN_TOLERANCE, (sc.name, law)
            assert np.all(np.isfinite(traj.q[~np.isnan(traj.q)]))


def test_fixed_joints_never_move(paper):
    for sc in [paper["fig6a"], *untuned_scenarios()]:
        traj = simulate(sc, duration=4.0)
        locked = [(i, j) for i, a in enumerate(sc.arms) for j in a.fixed_joints]
        for i, j in locked:
            assert np.all(traj.q[:, i, j] == traj.q[0, i, j])
            assert np.all(traj.qd[:, i, j] == 0.0)
    assert any(a.fixed_joints for sc in untuned_scenarios() for a in sc.arms)


def test_locking_a_joint_mid_run_freezes_it(paper):
    planner = Planner(paper["fig5"])
    state = planner.initial_state()
    planner.step(state, 100)
    mask = np.zeros(state.q.shape, dtype=bool)
    mask[0, 1, 2] = True
    planner.lock_joints(state, mask)
    angle = state.q[0, 1, 2]
    planner.step(state, 300)
    assert state.q[0, 1, 2] == angle and state.qd[0, 1, 2] == 0.0
    assert planner.diagnostics(state).constraint_error[0] < CHAIN_TOLERANCE


# ----------------------------------------------------------------------------- relative motion
def _relative_tracking_error(sc, traj, arm_index):
    """End point against p_c + R cp(t), phi_c + cphi(t) from the oracle's profile."""
    motion = sc.arms[arm_index].relative_motion
    worst_p, worst_phi = 0.0, 0.0
    for k, t in enumerate(traj.t):
        cx, _, _ = reference.relative_motion_profile(motion, t)
        pose = traj.task_pose[k]
        want = pose[:2] + rotation(pose[2]) @ cx[:2]
        end = traj.end_pose[k, arm_index]
        worst_p = max(worst_p, float(np.hypot(*(end[:2] - want))))
        worst_phi = max(worst_phi, abs(float(np.angle(np.exp(1j * (end[2] - pose[2] - cx[2]))))))
    return worst_p, worst_phi


@pytest.mark.parametrize("profile", ["bang-bang", "quintic"])
def test_relative_arm_follows_its_motion_in_the_task_frame(paper, profile):
    sc = paper["fig6c"]
    rel = sc.arms[2]
    sc = sc.with_arms(sc.arms[:2] + (replace(rel, relative_motion=replace(rel.relative_motion, profile=profile)),))
    traj = simulate(sc, duration=4.0)
    p_err, phi_err = _relative_tracking_error(sc, traj, 2)
    assert p_err <= CHAIN_TOLERANCE and phi_err <= CHAIN_TOLERANCE
    # and it really moved: 0.2 m along the top face, in the task frame
    start = traj.end_pose[0, 2, :2] - traj.task_pose[0, :2]
    end = rotation(traj.task_pose[-1, 2]).T @ (traj.end_pose[-1, 2, :2] - traj.task_pose[-1, :2])
    assert start[0] == pytest.approx(-0.1, abs=1e-9) and end[0] == pytest.approx(0.1, abs=1e-6)


def test_relative_arm_lambda_vanishes_at_rest(paper):
    sc = paper["fig6c"]
    traj = simulate(sc, duration=40.0)
    lam_rel = np.linalg.norm(traj.lam[:, 2], axis=1)
    assert np.max(np.abs(traj.task_vel[-1])) < 1e-4 and np.nanmax(np.abs(traj.qd[-1])) < 1e-3
    assert lam_rel[-1] < 1e-3 * np.max(lam_rel)


# ----------------------------------------------------------------------------- equilibrium
def test_equilibrium_is_the_target_with_one_rigid_grasp(paper):
    """Eq. 37: one rigid arm makes sum G G^+ K nonsingular, so the rest state is the target."""
    sc = paper["fig6b"]  # point contacts everywhere ...
    sc = sc.with_arms((replace(sc.arms[0], contact="rigid"),) + sc.arms[1:])  # ... but one
    traj = simulate(sc, duration=45.0)
    assert np.max(np.abs(traj.pose_error[-1])) < 1e-5
    assert np.max(np.abs(traj.task_vel[-1])) < 1e-4


def _fig6a_locked_at(angle):
    """Fig. 6(a) with arm 0's locked first joint at ``angle`` instead of its q_guess 1.2 rad."""
    import yaml

    from vd_env.resources import config_path
    from vd_env.scenario import scenario_from_dict

    raw = yaml.safe_load(config_path("paper_fig6a").read_text())
    raw["arms"][0]["q_guess"][0] = angle
    return scenario_from_dict(raw, "fig6a-variant")


def test_unreachable_target_ends_short_of_it():
    """Fig. 6(a) with arm 0 locked at 2.229 rad (where the old IK left it): the target is out
    of reach, so eq. 37's premise (a nonsingular A at rest) fails and the run stops short."""
    from vd_env.scenario import target_shortfall

    sc = _fig6a_locked_at(2.229)
    assert target_shortfall(sc)["arm_0"] > 0.01
    traj = simulate(sc, duration=30.0)
    assert 0.005 < np.hypot(*traj.pose_error[-1, :2]) < 0.03
    assert np.min(traj.sigma_min[:, 0]) < 0.05  # arm 0 stretched towards a singular posture


def test_paper_fig6a_keeps_its_locked_joints_and_converges(paper):
    """Fig. 6(a) as in the paper: joint 0 of arms 0 and 1 locked at their q_guess (1.2, 1.9 rad),
    the other joints carry the object to the target."""
    sc = paper["fig6a"]
    assert sc.arms[0].q0[0] == 1.2 and sc.arms[1].q0[0] == 1.9
    traj = simulate(sc)
    assert np.all(traj.q[:, 0, 0] == 1.2) and np.all(traj.q[:, 1, 0] == 1.9)
    assert np.hypot(*traj.pose_error[-1, :2]) < 1e-4 and abs(traj.pose_error[-1, 2]) < 1e-4


def test_paper_fig5_converges(paper):
    traj = simulate(paper["fig5"])
    assert np.hypot(*traj.pose_error[-1, :2]) < 2e-3 and abs(traj.pose_error[-1, 2]) < 2e-3


# ----------------------------------------------------------------------------- batching
def _perturbed_batch(planner, B, rng):
    state = planner.initial_state(B)
    state.target += rng.normal(0, 0.05, state.target.shape)
    state.qd += rng.normal(0, 0.1, state.qd.shape) * state.active  # different initial motion
    return state


@pytest.mark.parametrize("B", [5, 40])  # serial and parallel kernels
def test_batch_equals_each_copy_alone(paper, B):
    planner = Planner(paper["fig6c"])
    rng = np.random.default_rng(3)
    batch = _perturbed_batch(planner, B, rng)
    singles = [batch.select(b) for b in range(B)]
    planner.step(batch, 150)
    for b, single in enumerate(singles):
        planner.step(single, 150)
        for name in ("task_pose", "task_vel", "q", "qd", "t"):
            assert np.array_equal(getattr(batch, name)[b], getattr(single, name)[0]), (b, name)


def test_one_call_of_many_steps_equals_many_calls(paper):
    planner = Planner(paper["fig5"])
    a, b = planner.initial_state(), planner.initial_state()
    planner.step(a, 200)
    for _ in range(200):
        planner.step(b)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.task_pose, b.task_pose)


def test_rk4_converges_at_fourth_order(paper):
    sc = paper["fig5"]
    fine = simulate(sc, duration=2.0, dt=0.0025).task_pose[-1]
    err = [np.max(np.abs(simulate(sc, duration=2.0, dt=dt).task_pose[-1] - fine)) for dt in (0.04, 0.02)]
    assert err[0] / err[1] > 10  # 2^4 = 16 for a fourth-order method


# ----------------------------------------------------------------------------- singularities
def test_singular_posture_is_damped_not_blown_up():
    """A fully stretched 3-link arm holding rigidly: A A^T is singular."""
    sc = ring_scenario(2, links=(0.4, 0.4, 0.4))
    planner = Planner(sc)
    state = planner.initial_state()
    state.q[0, 0, :] = [0.3, 0.0, 0.0]  # straight arm: sigma_min(H J) = 0
    d = planner.diagnostics(state)
    assert d.sigma_min[0, 0] < 1e-6
    assert d.damping[0, 0] > 0 and np.isinf(d.condition[0, 0]) or d.condition[0, 0] > 1e8
    assert np.all(np.isfinite(d.qdd)) and np.all(np.isfinite(d.lam))
    planner.step(state, 100)
    assert np.all(np.isfinite(state.q)) and np.all(np.isfinite(state.task_pose))
    # regular postures are solved exactly: no damping at the paper's start
    assert np.all(planner.diagnostics(planner.initial_state()).damping == 0.0)


# ----------------------------------------------------------------------------- diagnostics
def test_internal_forces_are_in_the_null_space_of_the_grasp_map(paper):
    for case in ("fig5", "fig6b"):
        sc = paper[case]
        planner = Planner(sc)
        state = planner.initial_state()
        planner.step(state, 50)
        d = planner.diagnostics(state)
        wrench = np.zeros(3)
        squeeze_wrench = np.zeros(3)
        for i, arm in enumerate(sc.arms):
            r = rotation(state.task_pose[0, 2]) @ np.asarray(arm.grasp[:2])  # lever R cp
            S = np.array([[1, 0, 0], [0, 1, 0], [-r[1], r[0], 1]])
            wrench += S @ d.lam[0, i]
            squeeze_wrench += S @ d.internal_force[0, i]
        assert np.allclose(squeeze_wrench, 0, atol=1e-9 * (1 + np.abs(d.lam).max()))
        # M_c Xddot_c = -sum G lambda (eq. 16-17)
        assert np.allclose(np.asarray(sc.inertia) * d.task_acc[0], -wrench, atol=1e-6)
        assert d.internal_force_norm[0] > 0  # three arms on one body do squeeze it


def test_torque_extra_is_checked():
    sc = ring_scenario(2)
    planner = Planner(sc)
    state = planner.initial_state()
    bad = np.zeros(state.q.shape)
    bad[0, 1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        planner.step(state, torque_extra=bad)


def test_planner_rejects_bad_options(paper):
    with pytest.raises(ValueError, match="law"):
        Planner(paper["fig5"], law="springy")
    with pytest.raises(ValueError, match="dt"):
        Planner(paper["fig5"], dt=-0.1)


def test_absolute_torque_mode_drops_the_planner_torque(paper):
    planner = Planner(paper["fig5"])
    state = planner.initial_state()
    state.qd[0, 0, 0] = 0.3
    extra = np.full(state.q.shape, 0.5) * state.active
    d = planner.diagnostics(state, torque_extra=extra, planner_torque=False)
    assert np.allclose(d.tau, extra)
    d_with = planner.diagnostics(state, torque_extra=extra)
    d_plain = planner.diagnostics(state)
    assert np.allclose(d_with.tau, d_plain.tau + extra)


def test_relative_motion_profiles_match_eq_38():
    motion = RelativeMotion(start=(-0.1, 0.1, 4.18879020478639), end=(0.1, 0.1, 4.18879020478639), duration=2.0)
    from vd_env.planner.kernel import profile_scalar

    for t in np.linspace(0, 3, 31):
        s, _, sdd = profile_scalar(t, t, motion.t0, motion.duration, 0)
        x = -0.1 + 0.2 * s
        expected = 0.1 * t**2 - 0.1 if t <= 1 else (-0.1 * t**2 + 0.4 * t - 0.3 if t <= 2 else 0.1)
        assert x == pytest.approx(expected, abs=1e-12)
        assert 0.2 * sdd == pytest.approx(0.2 if t < 1 else (-0.2 if t <= 2 else 0.0))


def test_fully_locked_arm_holds_the_object_without_crashing(paper):
    """A = 0 for an arm whose joints are all locked: the damped inverse takes over (no
    division by zero) and the rigid grasp of a frozen arm pins the object nearly in place."""
    planner = Planner(paper["fig5"])
    state = planner.initial_state(1)
    mask = np.zeros((3, 4), dtype=bool)
    mask[0, :] = True
    planner.lock_joints(state, mask)
    q_locked = state.q[0, 0].copy()
    planner.step(state, 1000)
    assert np.all(np.isfinite(state.task_pose)) and np.all(np.isfinite(state.q))
    assert np.array_equal(state.q[0, 0], q_locked)
    assert np.linalg.norm(state.task_pose[0, :2] - np.asarray(paper["fig5"].task_pose[:2])) < 1e-3


def test_rollout_records_the_same_path_as_stepping_and_stops_at_rest(paper):
    """Planner.rollout (one compiled call) gives the bits of one step() per period, and stops
    after the first period from ``rest_from`` on that is at rest within the tolerances."""
    planner = Planner(paper["fig5"], dt=0.05)
    tol = (0.01, 0.03)

    def at_rest(s):
        return bool(np.abs(s.task_vel[0]).max() < 1e-3 and np.hypot(*(s.target[0, :2] - s.task_pose[0, :2])) < tol[0]
                    and abs(s.target[0, 2] - s.task_pose[0, 2]) < tol[1])

    stops = []
    for rest_from in (1, 120):
        a, b = planner.initial_state(1), planner.initial_state(1)
        path_q, path_pose = np.empty((300, 3, 4)), np.empty((300, 3))
        done = planner.rollout(a, 300, 1, path_q, path_pose, rest_from=rest_from, position_tolerance=tol[0],
                               orientation_tolerance=tol[1])
        assert rest_from <= done < 300
        for k in range(done):
            planner.step(b, 1)
            np.testing.assert_array_equal(path_q[k], b.q[0])
            np.testing.assert_array_equal(path_pose[k], b.task_pose[0])
            assert (k + 1 >= rest_from and at_rest(b)) == (k == done - 1)
        stops.append(done)
    assert 20 < stops[0] < stops[1]
    with pytest.raises(ValueError, match="rollout plans one copy"):
        planner.rollout(planner.initial_state(2), 5, 1, path_q, path_pose)
