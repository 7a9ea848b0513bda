"""Arrival at a chosen time (design doc §11, ``task_point.arrival_time``), measured on Fig. 5."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vd_env import Planner, load_scenario
from vd_env.geometry import wrap_angle
from vd_env.scenario import ConfigError
from vd_env.scenario.load import scenario_from_dict
from vd_env.tasks import load_task

FIG5 = load_scenario("configs/paper_fig5.yaml")


def _history(T, *, duration=8.0, torque=None, until=0.0):
    """t, position error, orientation error and the paper's energy of Fig. 5 with arrival time T,
    one sample per 0.01 s step; ``torque`` (n, M) is added to every joint while t < ``until``."""
    planner = Planner(dataclasses.replace(FIG5, arrival_time=T))
    state = planner.initial_state()
    rows = []
    for k in range(int(round(duration / planner.dt)) + 1):
        if k:
            extra = torque if (torque is not None and state.t[0] < until - 1e-9) else None
            planner.step(state, 1, torque_extra=extra)
        d = planner.diagnostics(state)
        rows.append((state.t[0], np.hypot(*d.pose_error[0, :2]), abs(d.pose_error[0, 2]), d.paper_energy[0]))
    return np.array(rows).T


@pytest.mark.parametrize("T", [2.0, 4.0])
def test_fig5_arrives_at_T_not_early(T):
    t, pos, ori, energy = _history(T)
    at = np.argmin(abs(t - T))
    assert pos[at] <= 1e-3 and ori[at] <= 3e-3  # measured ~1e-10 m, ~1e-10 rad
    assert pos[at:].max() <= 1e-3 and ori[at:].max() <= 3e-3  # stays
    early = np.argmin(abs(t - 0.8 * T))
    assert pos[early] > 0.015 and ori[early] > 0.02  # 1.85 cm and 0.030 rad from the target at 0.8 T
    half = np.argmin(abs(t - 0.5 * T))
    assert pos[half] > 0.15  # half way (0.160 m of the 0.320 m) at T / 2
    # before T the reference drives the system and nothing guarantees the paper's energy falls
    # (design doc §11); on Fig. 5 it happens to, from 56.5 J to 2e-7 J at T (the arms' null-space
    # self-motion, 5e-4 rad/s, which does not move the object)
    assert energy[at] < 1e-6 * energy[0]


def test_energy_never_rises_after_T():
    """A push before T leaves the task point off the reference; from T on the paper's autonomous
    dynamics hold, so with rigid grasps its energy never rises (design doc §9)."""
    T = 2.0
    torque = np.zeros((FIG5.n_arms, FIG5.max_joints))
    torque[0] = 3.0
    t, pos, ori, energy = _history(T, duration=6.0, torque=torque, until=1.0)
    at = np.argmin(abs(t - T))
    assert pos[at] > 1e-3  # the push really moved it off the reference
    after = energy[at:]
    assert after[0] > 1e-3
    assert np.diff(after).max() <= 1e-9 * after[0]


#: The planner's state after 300 steps of Fig. 5, from the planner before arrival times existed.
#: Compared within ATOL, not to the last bit: numba compiles for the host CPU (FMA contraction,
#: vector widths), so the same run differs by an ulp or so between CPUs (5.6e-17 seen on an AMD
#: EPYC). 1e-12 is ten thousand ulps of these values and a million times below what an arrival
#: term would change (a reference towards the target moves them by more than 1e-3).
FIG5_AT_300 = {
    "task_pose": [0.17165018590488415, 0.2852390062660187, 0.4609644221439616],
    "task_vel": [0.019936689981812052, -0.03940286978679636, 0.04706255674087119],
    "q_arm_0": [1.9415433050040682, -1.2407091613384833, -1.1340921422512291, 0.8942224207296059],
}
ATOL = 1e-12


def test_absent_is_unchanged():
    """No arrival time: the trajectory of the paper's dynamics (the values of the planner before
    arrival times existed, within ATOL), and an arrival time of 0 in the state is the same run
    bit for bit (one machine, one process)."""
    planner = Planner(FIG5)
    state = planner.initial_state()
    assert state.arrival[0] == 0.0
    planner.step(state, 300)
    np.testing.assert_allclose(state.task_pose[0], FIG5_AT_300["task_pose"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(state.task_vel[0], FIG5_AT_300["task_vel"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(state.q[0, 0], FIG5_AT_300["q_arm_0"], rtol=0, atol=ATOL)
    timed = Planner(dataclasses.replace(FIG5, arrival_time=4.0))
    other = timed.initial_state()
    other.arrival[:] = 0.0
    timed.step(other, 300)
    np.testing.assert_array_equal(other.task_pose, state.task_pose)
    np.testing.assert_array_equal(other.q, state.q)


def test_batch_copies_keep_their_own_start():
    """Each copy's reference starts at its own reset pose (``state.start``)."""
    planner = Planner(dataclasses.replace(FIG5, arrival_time=2.0))
    state = planner.initial_state(2)
    planner.step(state, 200)
    pos = np.hypot(*(state.target[:, :2] - state.task_pose[:, :2]).T)
    assert pos.max() <= 1e-3


def test_pymunk_world_arrives_at_T():
    """Closed loop from the measured state (the plan's time base is the episode time)."""
    from vd_env.worlds.pymunk.world import PymunkWorld

    T = 2.0
    world = PymunkWorld(dataclasses.replace(FIG5, arrival_time=T), 1, 0.05, planner_dt=0.05)
    errs = []
    for _ in range(80):
        world.step(np.zeros_like(world.state.q), planner_torque=True)
        e = world.state.target[0] - world.state.task_pose[0]
        errs.append((world.state.t[0], np.hypot(e[0], e[1]), abs(wrap_angle(e[2]))))
    t, pos, ori = np.array(errs).T
    at = np.argmin(abs(t - T))
    assert pos[at] <= 1e-3 and ori[at] <= 3e-3  # measured 0.30 mm, 0.43 mrad
    assert pos[at:].max() <= 1e-3
    assert pos[np.argmin(abs(t - 0.8 * T))] > 0.015
    assert not world.events[0]


def _scenario(arrival):
    raw = {"task_point": {"target": [0.1, 0.1, 0.0], "arrival_time": arrival},
           "arms": [{"base": [-0.8, 0.0, 0.0], "links": [0.4, 0.4, 0.4], "grasp": [-0.1, 0.0, 0.0],
                     "q_guess": [0.5, -0.5, -0.5]}]}
    return scenario_from_dict(raw, "test.yaml")


def test_loader_validates_arrival_time():
    assert _scenario(4.0).arrival_time == 4.0
    assert _scenario(100.0).arrival_time == 100.0  # beyond duration is allowed
    assert _scenario(None).arrival_time is None
    for bad in (0.0, -1.0, "inf", float("nan"), "soon", True):
        with pytest.raises(ConfigError, match="task_point.arrival_time"):
            _scenario(bad)


def test_carry_on_time_success_needs_the_window():
    from vd_env.env.core import MultiArmCore

    task = load_task("CarryOnTime")
    assert task.scenario.arrival_time == 3.0 and task.success.arrival_window == (2.0, 3.25)
    zeros = None
    for window, want in (((2.0, 3.25), True), ((3.5, 5.0), False), ((0.0, 1.0), False)):
        spec = dataclasses.replace(task, success=dataclasses.replace(task.success, arrival_window=window))
        core = MultiArmCore(spec, 4)
        core.reset(np.arange(4), [np.random.default_rng(s) for s in range(4)])
        zeros = np.zeros((4, core.n_agents, core.max_joints))
        for _ in range(120):
            core.step(zeros)
        assert core.success.all() == want and core.success.any() == want
        if want:
            assert ((core.time_to_target >= 2.0) & (core.time_to_target <= 3.25)).all()


@pytest.mark.parametrize("window", [[3.0, 2.0], [-1.0, 2.0], "soon", [1.0]])
def test_arrival_window_validated(window):
    task = load_task("CarryOnTime")
    with pytest.raises((ConfigError, TypeError, ValueError), match="arrival_window"):
        task.with_overrides(arrival_window=window)


def _run(where, *, planner_torque, steps=300):
    """Fig. 5 with arrival time 2 s and its feed-forward acting ``where``: task poses, joint
    angles and the lambda^i of every step."""
    planner = Planner(dataclasses.replace(FIG5, arrival_time=2.0, arrival_feedforward=where))
    state = planner.initial_state()
    poses, qs, lams = [], [], []
    for _ in range(steps):
        lams.append(planner.sense(state).lam[0].copy())
        planner.step(state, 1, planner_torque=planner_torque)
        poses.append(state.task_pose[0].copy())
        qs.append(state.q[0].copy())
    return np.array(poses), np.array(qs), np.array(lams), planner.diagnostics(state)


def test_feedforward_through_the_arms_moves_the_same():
    """``arrival_feedforward: arms`` (design doc §11) realises F_ff as A^T y^i in each holding arm's
    torque: with the planner's torques the task point and the arms move as with F_ff on the task
    point (rounding apart: measured 3e-16 m, 2e-15 rad), while the lambda^i now carry it."""
    pose_t, q_t, lam_t, _ = _run("task_point", planner_torque=True)
    pose_a, q_a, lam_a, diag = _run("arms", planner_torque=True)
    np.testing.assert_allclose(pose_a, pose_t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(q_a, q_t, rtol=0, atol=1e-12)
    assert np.abs(diag.pose_error[0]).max() <= 1e-6  # arrived (1.8e-10)
    assert np.abs(lam_a - lam_t).max() > 1e-3  # the feed-forward now flows through the grasps


def test_zero_torque_does_not_arrive_when_the_arms_carry_the_feedforward():
    """Without the planner's torques (absolute mode's zero action) F_ff on the task point still
    carried the box to its target (within 4.2 mm after 3 s); through the arms nothing moves it."""
    pose_t, _, _, diag_t = _run("task_point", planner_torque=False)
    pose_a, _, _, diag_a = _run("arms", planner_torque=False)
    start = np.asarray(FIG5.task_pose)
    assert np.hypot(*diag_t.pose_error[0, :2]) < 0.01
    assert np.abs(pose_a - start).max() < 1e-9  # at rest where it started
    np.testing.assert_allclose(np.abs(diag_a.pose_error[0]), np.abs(np.subtract(FIG5.target, FIG5.task_pose)),
                               rtol=0, atol=1e-9)


def test_carry_on_time_v3_asks_the_agents_for_the_feedforward():
    """Task version 3 sets ``arrival_feedforward: arms``: CarryOnTime's zero action in absolute mode
    no longer arrives (v2's did, in every episode), while the absolute-mode expert (the tau block)
    still does."""
    from vd_env.env.core import MultiArmCore
    from vd_env.policies import ExpertPolicy
    from vd_env.tasks import make_task

    outcomes = {}
    for version in (2, 3):
        task = make_task("CarryOnTime", version=version)
        assert task.scenario.arrival_feedforward == ("arms" if version == 3 else "task_point")
        for policy in ("zero", "expert"):
            core = MultiArmCore(task, 4, action_mode="absolute")
            core.reset(np.arange(4), [np.random.default_rng(s) for s in range(4)])
            expert = ExpertPolicy(core.max_joints, "absolute")
            for _ in range(120):
                obs = core.observations()
                act = expert.action(obs) if policy == "expert" else np.zeros(obs.shape[:-1] + (core.max_joints,))
                core.step(act.astype(float))
            outcomes[version, policy] = core.success.copy()
    assert outcomes[2, "zero"].all() and not outcomes[3, "zero"].any()
    assert outcomes[2, "expert"].all() and outcomes[3, "expert"].all()


def test_arrival_feedforward_validated():
    raw = {"task_point": {"target": [0.1, 0.1, 0.0], "arrival_time": 2.0, "arrival_feedforward": "arms"},
           "arms": [{"base": [-0.8, 0.0, 0.0], "links": [0.4, 0.4, 0.4], "grasp": [-0.1, 0.0, 0.0],
                     "q_guess": [0.5, -0.5, -0.5]}]}
    assert scenario_from_dict(raw, "test.yaml").arrival_feedforward == "arms"
    raw["task_point"]["arrival_feedforward"] = "object"
    with pytest.raises(ConfigError, match=r"test.yaml: task_point.arrival_feedforward: must be one of task_point, arms"
                       ):
        scenario_from_dict(raw, "test.yaml")
    with pytest.raises(ConfigError, match="CarryOnTime overrides: arrival_feedforward: must be one of"):
        load_task("CarryOnTime").with_overrides(arrival_feedforward=1)
