"""Faults of the planner: the closed chain through joint failures and
at the default control step, bang-bang switches off the step grid, the removed lagged coupling."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vd_env import Planner
from vd_env.geometry import rotation
from vd_env.planner import kernel

CHAIN_TOLERANCE = 1e-6  # m, the bound on the closed chain's error every planner run keeps


def _velocity_gap(planner, state):
    """Largest |H (A qd - S^T Xdot_c)| over the arms (the closed chain at velocity level)."""
    from vd_env.kinematics import jacobian

    sc = planner.scenario
    V = state.task_vel[0]
    worst = 0.0
    for i, arm in enumerate(sc.arms):
        m = arm.n_joints
        J = jacobian(arm.base, arm.links, state.q[0, i, :m]) * state.active[0, i, :m][None, :]
        r = rotation(state.task_pose[0, 2]) @ np.asarray(arm.grasp[:2])
        want = np.array([V[0] - V[2] * r[1], V[1] + V[2] * r[0], V[2]])
        rows = 2 if arm.contact == "point" else 3
        worst = max(worst, float(np.max(np.abs((J @ state.qd[0, i, :m] - want)[:rows]))))
    return worst


# ----------------------------------------------------------------------------- 1. joint failures
def test_locking_a_moving_joint_keeps_the_chain_shut_at_velocity_level(paper):
    """Stopping a joint is an impulse: the arm's other joints (and the object) must change
    speed with it, or the end point leaves the object."""
    planner = Planner(paper["fig5"], dt=0.05)
    state = planner.initial_state()
    planner.step(state, 10)  # mid-motion: every joint moving
    mask = np.zeros(state.q.shape, dtype=bool)
    mask[0, 0, 1] = True
    assert abs(state.qd[0, 0, 1]) > 0.05
    planner.lock_joints(state, mask)
    assert state.qd[0, 0, 1] == 0.0
    assert _velocity_gap(planner, state) < 1e-9
    worst = 0.0
    for _ in range(100):
        planner.step(state)
        worst = max(worst, planner.diagnostics(state).constraint_error[0])
    assert worst <= CHAIN_TOLERANCE


def test_locking_a_joint_in_one_copy_leaves_the_others_bit_for_bit(paper):
    planner = Planner(paper["fig5"], dt=0.05)
    state = planner.initial_state(3)
    state.target[1] += 0.05
    planner.step(state, 5)
    before = state.copy()
    mask = np.zeros(state.q.shape, dtype=bool)
    mask[1, 2, 0] = True
    planner.lock_joints(state, mask)
    for name in ("task_pose", "task_vel", "q", "qd"):
        assert np.array_equal(getattr(state, name)[[0, 2]], getattr(before, name)[[0, 2]])
    assert not np.array_equal(state.qd[1], before.qd[1])


def test_joint_failure_episode_seed_97_keeps_the_chain_shut():
    """The episode whose joint lock (step 13) once opened the chain from 4.5e-5 m to 1.3e-2 m:
    the projection at the lock makes the other joints' velocities consistent, so it stays shut."""
    from vd_env.env.parallel import parallel_env

    env = parallel_env(task="CarryJointFailure")
    _, infos = env.reset(seed=97)
    assert env.core.failure_step[0] == 13
    errors = [next(iter(infos.values()))["constraint_error"]]
    while env.agents:
        _, _, _, _, infos = env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents})
        errors.append(next(iter(infos.values()))["constraint_error"])
    env.close()
    assert len(errors) > 20 and max(errors) <= CHAIN_TOLERANCE


# ----------------------------------------------------------------------------- 2. default step
def _virtual_tasks():
    from vd_env.tasks import PHYSICS_TASKS, TASK_NAMES

    return [t for t in TASK_NAMES if t not in PHYSICS_TASKS]


@pytest.mark.parametrize("task", _virtual_tasks())
def test_chain_stays_shut_over_expert_episodes_at_default_settings(task):
    """Every step of expert episodes, default control step (0.05 s, one RK4 step): was ~1e-4 m."""
    from vd_env.env.parallel import parallel_env

    env = parallel_env(task=task)
    worst = 0.0
    for seed in range(3):
        _, infos = env.reset(seed=seed)
        worst = max(worst, next(iter(infos.values()))["constraint_error"])
        while env.agents:
            _, _, _, _, infos = env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents})
            worst = max(worst, next(iter(infos.values()))["constraint_error"])
    env.close()
    assert worst <= CHAIN_TOLERANCE, task


def test_projection_is_what_keeps_the_chain_shut_at_large_steps(paper):
    """The bare integrator drifts at dt = 0.05 s; the projection removes the drift."""
    worst = {}
    for projection in (False, True):
        planner = Planner(paper["fig5"], dt=0.05, projection=projection)
        state = planner.initial_state()
        err = 0.0
        for _ in range(100):
            planner.step(state)
            d = planner.diagnostics(state)
            err = max(err, d.constraint_error[0], d.orientation_error[0])
        worst[projection] = err
    assert worst[False] > 1e-5 and worst[True] <= 1e-8


def test_projection_keeps_the_path_accurate(paper):
    """The projection replaces the Baumgarte terms: with both, their stiff mode put the
    object's path at dt = 0.05 s 20x further from a dt = 0.001 s run (5e-5 m) than Baumgarte
    alone (2.5e-6 m); the projection alone is closer than either."""
    def path(dt, projection):
        planner = Planner(paper["fig5"], dt=dt, projection=projection)
        state = planner.initial_state()
        out = []
        for _ in range(int(round(5.0 / dt))):
            planner.step(state)
            out.append(state.task_pose[0].copy())
        return np.array(out)

    reference = path(0.001, False)[49::50]
    projected = np.abs(path(0.05, True) - reference).max()
    baumgarte = np.abs(path(0.05, False) - reference).max()
    assert projected < 1e-6 and projected < baumgarte


def test_projection_leaves_a_shut_chain_alone(paper):
    """On the closed chain the projection is the identity (to rounding): it changes nothing
    that the dynamics got right."""
    planner = Planner(paper["fig6c"])
    state = planner.initial_state()
    state.task_vel[0] = [0.05, -0.02, 0.1]
    one = np.array([0])
    kernel.project_batch(one, state.t, state.task_pose, state.task_vel, state.q, state.qd, state.active, state.mode,
                         planner._params, planner._workspace(1))  # make the velocities consistent
    before = state.copy()
    kernel.project_batch(one, state.t, state.task_pose, state.task_vel, state.q, state.qd, state.active, state.mode,
                         planner._params, planner._workspace(1))
    for name in ("task_pose", "task_vel", "q", "qd"):
        np.testing.assert_allclose(getattr(state, name), getattr(before, name), atol=1e-13)


# ----------------------------------------------------------------------------- 3. lagged coupling
def test_lagged_coupling_is_gone():
    """It is a fixed-point iteration on the arms' effective mass, stable only while
    rho(M_c^-1 sum G W G^T) < 1; Fig. 6(a) reaches 19 and went NaN at step 103."""
    from vd_env.cli import main

    with pytest.raises(TypeError):
        Planner(None, coupling="lagged")  # type: ignore[call-arg]
    with pytest.raises(SystemExit) as exc:
        main(["plan", "paper_fig6a", "--out", "x.npz", "--coupling", "lagged"])
    assert exc.value.code == 2


# ----------------------------------------------------------------------------- 4. bang-bang switches
@pytest.mark.parametrize("t0", [0.0, 0.005, 0.0137])
def test_bang_bang_switch_off_the_step_grid_costs_nothing(paper, t0):
    """Fig. 6(c) with the switches between steps (t0 = 0.005 s): 3.3e-5 m against 3.2e-8 m on
    the grid, before the step was split at the switch.  Measured without the projection,
    which would hide it."""
    sc = paper["fig6c"]
    rel = sc.arms[2]
    sc = sc.with_arms(sc.arms[:2] + (replace(rel, relative_motion=replace(rel.relative_motion, t0=t0)),))
    planner = Planner(sc, projection=False)
    state = planner.initial_state()
    worst = 0.0
    for _ in range(300):
        planner.step(state)
        worst = max(worst, planner.diagnostics(state).constraint_error[0])
    assert worst <= 1e-7
    assert state.t[0] == pytest.approx(3.0, abs=1e-12)  # the grid itself is unchanged


def test_next_switch_finds_each_switch_inside_a_step():
    contact = np.array([kernel.RIGID, kernel.RELATIVE, kernel.RELATIVE])
    t0 = np.array([0.0, 0.005, 0.3])
    duration = np.array([1.0, 2.0, 1.0])
    profile = np.array([0, kernel.PROFILE_BANG_BANG, kernel.PROFILE_QUINTIC])
    assert kernel.next_switch(0.0, 0.01, contact, t0, duration, profile) == 0.005
    assert kernel.next_switch(1.0, 1.01, contact, t0, duration, profile) == 1.005
    assert kernel.next_switch(0.295, 0.305, contact, t0, duration, profile) == pytest.approx(0.3)
    assert kernel.next_switch(0.795, 0.805, contact, t0, duration, profile) == 0.805  # quintic: no mid switch
    assert kernel.next_switch(0.005, 0.015, contact, t0, duration, profile) == 0.015  # at the start: not inside


# ----------------------------------------------------------------------------- 7. divergence
def test_a_divergence_names_the_time_and_the_arm():
    """A scenario built in code (no loader checks) with a target 1 km away: it went NaN and
    ended in numpy's 'SVD did not converge'."""
    from vd_env.planner import PlannerDivergence
    from vd_env.planner.rollout import simulate
    from vd_env.scenario.generators import ring_scenario

    sc = replace(ring_scenario(2), target=(1000.0, 0.0, 0.0))
    with pytest.raises(
        PlannerDivergence, match=r"^the planner diverged by t = 0\.06 s: arm_0's joints are no longer finite; reduce dt"
    ):
        simulate(sc, duration=2.0)


def test_planner_refuses_a_step_beyond_rk4s_limit(paper):
    with pytest.raises(ValueError, match=r"dt = 0.5 s is beyond RK4's stability limit of 0.1 s .* use dt <= 0.1 s"):
        Planner(paper["fig5"], dt=0.5)
    Planner(paper["fig5"], dt=0.1)  # at the limit: accepted
