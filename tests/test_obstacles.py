"""Obstacles and the other arms as virtual forces (design doc §13, issue 21).

The claims: the new torques are minus the gradient of the potential ``U`` that
:func:`vd_env.planner.obstacles.avoidance_potential` evaluates independently (finite
differences); the object's share does the power of ``-dU_o/dt`` and the gyroscopic force none;
with rigid grasps ``H + U`` never rises and the chain stays shut; with avoidance on, no obstacle
and the arms apart, the planner is the paper's bit for bit; a post on the straight path is
passed with the gyroscopic force where the potentials alone leave the object closer to it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vd_env import Planner, load_scenario
from vd_env.planner.obstacles import avoidance_potential, detour_reference
from vd_env.resources import config_path
from vd_env.scenario import Avoidance, ConfigError, scenario_from_dict

FIG5 = load_scenario(config_path("paper_fig5.yaml"))


def _planner(avoidance, **replace) -> Planner:
    return Planner(dataclasses.replace(FIG5, avoidance=avoidance, **replace), dt=0.05)


def _avoidance_torque(avoidance, state_fn, discs):
    """Planner torque with avoidance minus without, at rest with the target on the task point
    (so eq. 22's spring and the damping are zero): the avoidance torque alone."""
    out = []
    for a in (avoidance, None):
        p = _planner(a)
        s = state_fn(p)
        if a is not None:
            p.set_obstacles([0], [discs])
        out.append(p.diagnostics(s).tau[0])
    return out[0] - out[1], p


def _fd_gradient(sc, avoidance, pose, q, discs, i, m, h=1e-6):
    qp, qm = q.copy(), q.copy()
    qp[i, m] += h
    qm[i, m] -= h
    return (avoidance_potential(sc, avoidance, pose, qp, discs)
            - avoidance_potential(sc, avoidance, pose, qm, discs)) / (2 * h)


def test_link_torques_are_minus_the_gradient_of_the_obstacle_potential():
    avoid = Avoidance(object_gain=0.0, gyro_gain=0.0, arm_gain=0.0, link_range=0.07)
    base = _planner(None).initial_state()
    # a disc beside arm 0's second link, far from the box
    angles = np.cumsum(base.q[0, 0])
    pts = np.array([-0.8, -0.4]) + np.cumsum(0.4 * np.stack([np.cos(angles), np.sin(angles)], 1), 0)
    mid = 0.5 * (pts[0] + pts[1])
    disc = (mid[0] + 0.08, mid[1] - 0.02, 0.04)

    def state(p):
        s = p.initial_state()
        s.target[:] = s.task_pose
        return s

    torque, p = _avoidance_torque(avoid, state, [disc])
    s = state(p)
    assert np.abs(torque[0]).max() > 1.0  # the disc is in range
    sc = p.scenario
    for i, arm in enumerate(sc.arms):
        for m in range(arm.n_joints):
            expected = -_fd_gradient(sc, avoid, s.task_pose[0], s.q[0], [disc], i, m)
            assert torque[i, m] == pytest.approx(expected, rel=1e-5, abs=1e-6)


def _posture_with_arms_in_range(avoid):
    """Fig. 5's arms in a random posture (chains open: the arms' torques depend on q alone) with
    two arms within ``avoid``'s range of each other (the same draw for every test)."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        qs = np.array([np.asarray(a.q0) + rng.normal(0, 0.4, 4) for a in FIG5.arms])
        if avoidance_potential(FIG5, avoid, np.zeros(3), qs, []) > 1.0:
            return qs
    pytest.fail("no posture with two arms in range")


def _state_at(q):
    """A state factory for :func:`_avoidance_torque`: the initial state with the arms at ``q``, at rest on target."""
    def state(p):
        s = p.initial_state()
        s.q[0] = q
        s.target[:] = s.task_pose
        return s
    return state


def test_arm_torques_share_one_potential_per_pair():
    avoid = Avoidance(object_gain=0.0, gyro_gain=0.0, link_gain=0.0, arm_range=0.3)
    q = _posture_with_arms_in_range(avoid)
    torque, p = _avoidance_torque(avoid, _state_at(q), [])
    for i in range(3):
        for m in range(4):
            expected = -_fd_gradient(FIG5, avoid, np.zeros(3), q, [], i, m)
            assert torque[i, m] == pytest.approx(expected, rel=1e-5, abs=1e-6)


def test_the_arms_term_in_the_self_motion_moves_no_end_point():
    # eq. 13.14: with arm_null_space the arms' potential acts in each holding arm's null space
    avoid = Avoidance(object_gain=0.0, gyro_gain=0.0, link_gain=0.0, arm_range=0.3, arm_null_space=1.0)
    full = dataclasses.replace(avoid, arm_null_space=0.0)
    qs = _posture_with_arms_in_range(avoid)
    state = _state_at(qs)
    projected, p = _avoidance_torque(avoid, state, [])
    unprojected, _ = _avoidance_torque(full, state, [])
    for i, arm in enumerate(FIG5.arms):
        th = arm.base[2] + np.cumsum(qs[i])
        L = np.asarray(arm.links)
        A = np.array([[-(L[j:] * np.sin(th[j:])).sum() for j in range(4)],
                      [(L[j:] * np.cos(th[j:])).sum() for j in range(4)], [1.0] * 4])
        assert np.abs(A @ projected[i]).max() < 1e-9 * max(np.abs(unprojected[i]).max(), 1.0)
        # what is left is the potential's torque less its end-point part: N (-dU/dq)
        N = np.eye(4) - A.T @ np.linalg.solve(A @ A.T, A)
        np.testing.assert_allclose(projected[i], N @ unprojected[i], atol=1e-6)
    assert np.abs(projected).max() > 0.1  # the arms are in range and the self-motion is pushed


def test_object_share_does_the_power_of_minus_dU_and_the_gyroscopic_force_none():
    avoid = Avoidance(link_gain=0.0, arm_gain=0.0, object_range=0.05)
    disc = (0.0, -0.17, 0.04)  # 3 cm below the box: in the object's range and the gyroscopic shell
    xdot = np.array([0.05, -0.08, 0.2])

    def state(p):
        s = p.initial_state()
        s.target[:] = s.task_pose
        s.task_vel[0] = xdot
        d = p.diagnostics(s)  # consistent joint velocities: qdot^i = A^+ G^T Xdot_c (rigid, 4 joints)
        for i, arm in enumerate(p.scenario.arms):
            th = arm.base[2] + np.cumsum(s.q[0, i])
            L = np.asarray(arm.links)
            J = np.array([[-(L[j:] * np.sin(th[j:])).sum() for j in range(4)],
                          [(L[j:] * np.cos(th[j:])).sum() for j in range(4)], [1.0] * 4])
            r = d.end_pose[0, i, :2] - s.task_pose[0, :2]
            tr = np.array([xdot[0] - xdot[2] * r[1], xdot[1] + xdot[2] * r[0], xdot[2]])
            s.qd[0, i] = np.linalg.pinv(J) @ tr
        return s

    torque, p = _avoidance_torque(avoid, state, [disc])
    s = state(p)
    power = float((s.qd[0] * torque).sum())
    h = 1e-6
    U = lambda pose: avoidance_potential(p.scenario, avoid, pose, s.q[0], [disc])  # noqa: E731
    dU = (U(s.task_pose[0] + h * xdot) - U(s.task_pose[0] - h * xdot)) / (2 * h)
    assert abs(dU) > 1.0  # in range
    assert power == pytest.approx(-dU, rel=1e-5)


def test_energy_never_rises_and_the_chain_stays_shut_round_a_post_on_the_straight_path():
    target = (0.3, 0.35, np.pi / 6)
    disc = (0.15, 0.175, 0.0424)  # half-way along the straight path
    results = {}
    for gyro in (0.0, 1000.0):
        # no detour (it moves the reference, eq. 13.11) and the ranges under which the potentials
        # alone let the box into the post
        p = _planner(Avoidance(gyro_gain=gyro, detour_margin=0.0, object_range=0.05, link_range=0.07), target=target)
        s = p.initial_state()
        p.set_obstacles([0], [[disc]])
        energy, clear = [], []
        for _ in range(300):  # 15 s
            p.step(s, 1)
            d = p.diagnostics(s)
            energy.append(d.energy[0])
            clear.append(p.clearances(s)["object"][0])
            assert d.constraint_error[0] < 1e-9
        assert np.diff(energy).max() <= 1e-9 * energy[0]  # H + U never rises (eq. 13.10)
        results[gyro] = min(clear)
    # the potentials alone let the box into the post; the gyroscopic force takes it round
    assert results[0.0] < 0.0 < results[1000.0]


def test_the_detour_keeps_the_box_clear_and_arrives_and_the_energy_falls_once_it_ends():
    target = np.array([0.3, 0.35, np.pi / 6])
    disc = (0.15, 0.175, 0.0424)  # on the straight path
    avoid = Avoidance(gyro_gain=0.0, arm_gain=0.0)  # the detour alone (eq. 13.11), the arms unsprung
    p = _planner(avoid, target=tuple(target))
    s = p.initial_state()
    p.set_obstacles([0], [[disc]])
    discs = np.zeros((4, 3))
    discs[0] = disc
    half = 0.5 * np.array(FIG5.object_size)
    energy, clear, detour = [], [], []
    for _ in range(300):  # 15 s
        p.step(s, 1)
        d = p.diagnostics(s)
        energy.append(d.energy[0])
        clear.append(p.clearances(s)["object"][0])
        ref = detour_reference(s.task_pose[0], target[0], target[1], half[0], half[1],
                               np.array(avoid.as_array()), discs)
        detour.append(not np.allclose(ref, target[:2]))
        assert d.constraint_error[0] < 1e-9
    detour = np.array(detour)
    assert detour[:5].all() and not detour[-50:].any()  # the post blocks the straight way, then not
    last = np.flatnonzero(detour).max()
    assert np.diff(energy[last + 1:]).max() <= 1e-9 * energy[0]  # H + U never rises once the detour ends
    assert min(clear) > 0.02  # the box keeps clear by about the margin
    assert np.hypot(*(s.task_pose[0, :2] - target[:2])) < 0.01  # and arrives (the target is free)


def test_the_compiled_clearance_is_the_numpy_one():
    # the env's min_clearance info (compiled) against Planner.clearances (numpy, written apart)
    rng = np.random.default_rng(7)
    p = _planner(None)
    s = p.initial_state(8)
    s.q[:] += rng.normal(0.0, 0.5, s.q.shape)  # postures whose links come close or cross
    s.task_pose[:] += rng.normal(0.0, 0.05, s.task_pose.shape)
    p.set_obstacles(np.arange(8), [[(rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.4), 0.04)] for _ in range(8)])
    compiled = p.smallest_clearance(s)
    numpy = p.clearances(s)["min"]
    assert np.all(np.isfinite(compiled)) and (compiled < 0.0).any() and (compiled > 0.0).any()
    np.testing.assert_allclose(compiled, numpy, rtol=0, atol=1e-12)


def test_the_pruned_clearance_is_the_smallest_of_every_pairs_distance():
    """The arms' part of the compiled clearance skips pairs of links that cannot be the nearest: its
    result is exactly the smallest computed distance over every pair (no pruning, the same compiled
    segment distance), on postures that fold, cross and touch."""
    from numba import njit

    from vd_env.planner.obstacles import (
        PHYSICAL_LINK_RADIUS,
        RELATIVE_CODE,
        _segments_distance2,
        joint_points,
        smallest_clearance,
    )

    @njit
    def every_pair(q, n_joints, base, links, contact, pts):
        for i in range(n_joints.shape[0]):
            joint_points(base[i], links[i], n_joints[i], q[i], pts[i])
        near2 = np.inf
        for i in range(n_joints.shape[0]):
            for j in range(i + 1, n_joints.shape[0]):
                for k in range(n_joints[i]):
                    for kk in range(n_joints[j]):
                        if not (contact[i] != RELATIVE_CODE and contact[j] != RELATIVE_CODE
                                and k == n_joints[i] - 1 and kk == n_joints[j] - 1):
                            near2 = min(near2, _segments_distance2(pts[i, k, 0], pts[i, k, 1], pts[i, k + 1, 0],
                                                                   pts[i, k + 1, 1], pts[j, kk, 0], pts[j, kk, 1],
                                                                   pts[j, kk + 1, 0], pts[j, kk + 1, 1]))
        return np.sqrt(near2)

    rng = np.random.default_rng(3)
    no_discs = np.zeros((0, 3))
    for name in ("paper_fig5", "four_arm", "paper_fig6c"):  # three arms, four, and relative contacts
        p = Planner(load_scenario(config_path(f"{name}.yaml")))
        P = p._params
        pts = np.zeros((p.n_arms, p.max_joints + 1, 2))
        for spread in (0.05, 0.5, 3.0):
            for _ in range(300):
                q = p.initial_state(1).q[0] + rng.normal(0.0, spread, (p.n_arms, p.max_joints))
                got = smallest_clearance(np.zeros(3), q, P.n_joints, P.base, P.links, P.contact, 0.1, 0.1,
                                         PHYSICAL_LINK_RADIUS, no_discs, pts)
                # the box is far off (its half sizes apply only to discs): the arms' part alone
                assert got == every_pair(q, P.n_joints, P.base, P.links, P.contact, pts) - 2 * PHYSICAL_LINK_RADIUS


def test_avoidance_on_with_nothing_near_gives_the_papers_bits():
    runs = []
    for avoid in (None, Avoidance(arm_range=0.01)):
        p = Planner(dataclasses.replace(FIG5, avoidance=avoid))
        s = p.initial_state()
        p.step(s, 300)
        runs.append(np.concatenate([s.task_pose.ravel(), s.q.ravel(), s.qd.ravel()]))
    assert runs[0].tobytes() == runs[1].tobytes()


def test_a_bad_avoidance_field_is_named():
    raw = {"task_point": {"target": [0.1, 0.1, 0.0]}, "arms": [dict(name="a", base=[-0.8, -0.4, 0.0], links=[0.4] * 4,
                                                                    contact="rigid", q0=[1.2, -0.6, -0.6, 0.0])]}
    with pytest.raises(ConfigError, match="avoidance.object_range"):
        scenario_from_dict({**raw, "avoidance": {"object_range": -1}})
    with pytest.raises(ConfigError, match="avoidance"):
        scenario_from_dict({**raw, "avoidance": {"reach": 1}})
    assert scenario_from_dict({**raw, "avoidance": True}).avoidance == Avoidance()


# ----------------------------------------------------------------------------- CarryObstacle v2

def _blocked(version: int, seeds) -> int:
    """Episodes whose post the arms must pass through (eq. 13.13): its winding numbers about the
    loops of two arms differ between the start and the end of the expert's run in the virtual world."""
    from vd_env import multi_arm_v0
    from vd_env.tasks.episodes import arm_loop_windings

    env = multi_arm_v0.parallel_env(task="CarryObstacle", world="virtual", version=version)
    core, blocked = env.core, 0
    for seed in seeds:
        env.reset(seed=seed)
        (post,) = core.episodes[0].obstacles
        centre = post.mean(axis=0)
        start = arm_loop_windings(core.scenario, core.world.state.q[0], core.world.state.task_pose[0], centre)
        while env.agents:
            env.step({a: np.zeros(core.max_joints, np.float32) for a in env.agents})
        blocked += start != arm_loop_windings(core.scenario, core.world.state.q[0], core.world.state.task_pose[0],
                                              centre)
    return blocked


def test_version_2_posts_never_stand_inside_a_loop_the_arms_must_open():
    seeds = range(100, 112)
    assert _blocked(2, seeds) == 0
    assert _blocked(1, seeds) >= 9  # v1's draw: 98 of the table's 100 episodes blocked


def test_the_expert_goes_around_the_post_in_pymunk():
    """CarryObstacle-v2, the expert (zero residual), pymunk: 35 of these 40 episodes on this
    machine (85 and 86 of 100 on seeds 10000+k and 20000+k); v1's were 1 of 100."""
    from baselines.evaluation import run_episodes
    from vd_env import multi_arm_v0
    from vd_env.policies import make_policy

    env = multi_arm_v0.parallel_env(task="CarryObstacle")
    assert sum(r.success for r in run_episodes(env, make_policy("expert", env), 40)) >= 32  # 80%


def test_a_passable_post_needs_an_obstacle_and_a_boolean():
    from vd_env.tasks import make_task

    with pytest.raises(ConfigError, match="obstacle_passable: the task has no physics.obstacle"):
        make_task("CarryPhysics", obstacle_passable=True)
    with pytest.raises(ConfigError, match="obstacle_passable: must be true or false"):
        make_task("CarryObstacle", obstacle_passable="yes")
    assert not make_task("CarryObstacle", obstacle_passable=False).physics.obstacle.passable


@pytest.mark.parametrize("world", ["virtual", "pymunk"])
def test_with_avoidance_each_arm_observes_the_other_arms_joints(world):
    """CarryObstacle-v2's observation ends with the other arms' joint positions (eq. 13.7 reads
    them): each equals forward kinematics of the measured joints; without avoidance the block is absent."""
    from vd_env import multi_arm_v0
    from vd_env.env.layout import OFFSET_SCALE, observation_size
    from vd_env.kinematics import joint_positions

    env = multi_arm_v0.parallel_env(task="CarryObstacle", world=world)
    core = env.core
    M, n = core.max_joints, core.n_agents
    assert core.other_arms == n - 1
    assert core.obs_size == observation_size(M, other_arms=n - 1) == 5 * M + 21 + 2 * M * (n - 1)
    obs, _ = env.reset(seed=5)
    for _ in range(4):
        obs, *_ = env.step({a: np.zeros(M, np.float32) for a in env.agents})
    s = core.snap
    for i, agent in enumerate(env.possible_agents):
        block = obs[agent][5 * M + 21:].reshape(n - 1, M, 2)
        for k, j in enumerate(j for j in range(n) if j != i):
            arm = core.scenario.arms[j]
            want = (joint_positions(arm.base, np.asarray(arm.links), s.q[0, j, : arm.n_joints])[1:]
                    - s.task_pose[0, :2]) / OFFSET_SCALE
            np.testing.assert_allclose(block[k, : arm.n_joints], want, atol=1e-6)
            assert not block[k, arm.n_joints:].any()
    assert multi_arm_v0.parallel_env(task="CarryObstacle", version=1).core.obs_size == 5 * M + 21


@pytest.mark.parametrize("seed", [10002, 10024])
def test_the_arms_term_in_full_keeps_the_energy_function_from_rising_on_carry(seed):
    # eq. 13.10 with the arms' potential (13.7) acting in full: H + U (Planner.diagnostics, not the
    # info's H) never rises along the expert's episode, on two seeds where the v3 expert's term in
    # the self-motion (13.14) makes it rise by 2.6% and 4.9% (tools/energy_rise.py)
    from vd_env import multi_arm_v0

    env = multi_arm_v0.parallel_env(task="Carry", world="virtual",
                                    avoidance={"arm_null_space": 0, "arm_range": 0.16, "arm_gain": 1000})
    world = env.core.world
    env.reset(seed=seed)
    energy, potential = [world.planner.diagnostics(world.state).energy[0]], []
    while env.agents:
        env.step({a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents})
        d = world.planner.diagnostics(world.state)
        energy.append(d.energy[0])
        potential.append(d.avoidance_energy[0])
    env.close()
    assert max(potential) > 0.01 * energy[0]  # the arms come within range of each other
    assert np.diff(energy).max() <= 1e-9 * energy[0]


# ----------------------------------------------------------------------------- the energy tank (eqs. 13.15-13.18)

def _v3_episode(task, seed, **avoidance):
    """The v3 expert's episode in the virtual world, per control step: the energy function of
    ``Planner.diagnostics`` (``H + U + T`` with a tank), ``U``, the tank; and whether it arrived."""
    from vd_env import multi_arm_v0
    from vd_env.tasks.load import ARMS_APART

    env = multi_arm_v0.parallel_env(task=task, world="virtual", avoidance={**ARMS_APART, **avoidance})
    world = env.core.world
    env.reset(seed=seed)
    d = world.planner.diagnostics(world.state)
    energy, potential, tank, success = [d.energy[0]], [d.avoidance_energy[0]], [world.state.tank[0]], False
    while env.agents:
        _, _, _, _, infos = env.step({a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents})
        d = world.planner.diagnostics(world.state)
        energy.append(d.energy[0])
        potential.append(d.avoidance_energy[0])
        tank.append(world.state.tank[0])
        success = success or bool(next(iter(infos.values()))["success"])
    env.close()
    return np.array(energy), np.array(potential), np.array(tank), success


@pytest.mark.parametrize(("task", "seed"), [("Carry", 10024), ("CarryLockedJoint", 10056)])
def test_with_the_energy_tank_the_v3_expert_never_raises_h_plus_u_plus_t(task, seed):
    # eq. 13.17 on the two episodes whose H + U the arms' term in the self-motion raises most
    # (4.9% and 11.5% without the tank, tools/energy_rise.py)
    from vd_env.planner import TANK_UNFILLED
    from vd_env.tasks.load import ARMS_APART

    energy, potential, tank, success = _v3_episode(task, seed)
    assert success
    assert np.diff(energy).max() <= 1e-12 * energy[0]
    assert tank[0] == TANK_UNFILLED  # after the reset; the diagnostics count it as its fill (eq. 13.16)
    fill = ARMS_APART["energy_tank"] / (1.0 + ARMS_APART["energy_tank"]) * energy[0]
    tank[0] = fill
    assert tank.min() >= 0.0
    h_plus_u = energy - tank
    np.testing.assert_allclose(tank[1], fill, rtol=1e-9)  # filled at the first step, before it paid anything
    assert tank.min() < 0.9 * fill  # the tank paid ...
    assert np.diff(h_plus_u).max() > 1e-3 * h_plus_u[0]  # ... for rises of H + U
    assert potential.max() > 0.01 * h_plus_u[0]  # the arms came within range of each other
    unchecked, _, _, _ = _v3_episode(task, seed, energy_tank=None)  # no tank: H + U rises
    assert np.diff(unchecked).max() > 1e-2 * unchecked[0]


def test_an_empty_tank_takes_every_rising_step_with_the_arms_term_in_full():
    # energy_tank 0: from the first step every step the self-motion's term would raise H + U in is
    # taken again in full (eq. 13.18), which is passive: H + U never rises, and the path is not v3's
    energy, potential, tank, _ = _v3_episode("Carry", 10024, energy_tank=0.0)
    assert not tank[1:].any()
    assert np.diff(energy).max() <= 1e-9 * energy[0]
    _, v3_potential, _, _ = _v3_episode("Carry", 10024)
    steps = min(len(potential), len(v3_potential))
    assert np.abs(potential[:steps] - v3_potential[:steps]).max() > 1e-3 * energy[0]


def test_the_tank_does_not_pay_for_the_extra_torques_work():
    # the agent's torque is a port (eq. 13.17): H + U + T may rise by its work tau . dq, no more,
    # and the tank pays nothing for it
    # (Carry-v3's seed 10024, whose arms meet in the first 1.3-1.8 s, with a small random torque)
    from vd_env import multi_arm_v0

    env = multi_arm_v0.parallel_env(task="Carry", world="virtual")
    env.reset(seed=10024)
    p, s = env.core.world.planner, env.core.world.state.copy()
    env.close()
    rng = np.random.default_rng(3)
    energy, tank, paid = p.diagnostics(s).energy[0], None, 0.0
    for _ in range(40):
        torque = rng.uniform(-0.5, 0.5, s.q.shape) * s.active
        q0 = s.q.copy()
        p.step(s, 1, torque_extra=torque)
        after = p.diagnostics(s).energy[0]
        work = float((torque * (s.q - q0)).sum())
        assert after - energy <= work + 1e-9 * energy  # E never rises by more than the port's work
        if tank is not None:  # the tank pays the rise of H + U beyond that work, exactly
            rise = (after - s.tank[0]) - (energy - tank) - work
            np.testing.assert_allclose(tank - s.tank[0], max(rise, 0.0), atol=1e-9 * energy)
            paid += tank - s.tank[0]
        energy, tank = after, s.tank[0]
    assert s.tank.min() > 0.0 and paid > 0.0


def test_the_compiled_avoidance_potential_is_the_numpy_one():
    from vd_env.planner.kernel import COUPLED
    from vd_env.planner.obstacles import joint_points, potential_copy

    avoid = Avoidance(arm_range=0.3, link_range=0.2, object_range=0.2)
    sc = dataclasses.replace(FIG5, avoidance=avoid)
    p = Planner(sc)
    P = p._params
    rng = np.random.default_rng(5)
    n, M = sc.n_arms, sc.max_joints
    checked = 0
    for _ in range(30):
        pose = np.array(sc.task_pose) + rng.normal(0.0, [0.1, 0.1, 0.3])
        q = p.initial_state().q[0] + rng.normal(0.0, 0.4, (n, M)) * (P.links > 0)
        discs = [(pose[0] + rng.normal(0, 0.3), pose[1] + rng.normal(0, 0.3), 0.1)]
        obst = np.zeros((4, 3))
        obst[0] = discs[0]
        pts = np.zeros((n, M + 1, 2))
        for i in range(n):
            joint_points(P.base[i], P.links[i], P.n_joints[i], q[i], pts[i])
        mode = np.full(n, COUPLED)
        compiled = potential_copy(pose, P.n_joints, P.links, P.contact, mode, P.object_half[0], P.object_half[1],
                                  P.avoid_gain, obst, pts)
        want = avoidance_potential(sc, avoid, pose, q, discs)
        np.testing.assert_allclose(compiled, want, rtol=1e-10, atol=1e-12)
        checked += want > 0
    assert checked > 20  # the states came within range


def test_a_bad_energy_tank_is_named():
    raw = {"task_point": {"target": [0.1, 0.1, 0.0]}, "arms": [dict(name="a", base=[-0.8, -0.4, 0.0], links=[0.4] * 4,
                                                                    contact="rigid", q0=[1.2, -0.6, -0.6, 0.0])]}
    with pytest.raises(ConfigError, match="avoidance.energy_tank: .*needs arm_null_space > 0"):
        scenario_from_dict({**raw, "avoidance": {"energy_tank": 1.0}})
    with pytest.raises(ConfigError, match="avoidance.energy_tank: must be >= 0"):
        scenario_from_dict({**raw, "avoidance": {"energy_tank": -1.0, "arm_null_space": 1}})
    tank = scenario_from_dict({**raw, "avoidance": {"energy_tank": 0.5, "arm_null_space": 1}})
    with pytest.raises(ValueError, match="energy_tank keeps the books of the paper law's H"):
        Planner(tank, law="contact-spring")
