"""Arms that leave and join (design doc §12): the planner's coupling state, the CarryHandover
task's schedule, and PettingZoo agents that shrink and grow."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from vd_env import load_scenario
from vd_env.planner import APPROACHING, COUPLED, RELEASED, Planner
from vd_env.resources import config_path
from vd_env.scenario import ConfigError
from vd_env.tasks import load_task


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(config_path("handover.yaml"))


def _run(planner, state, steps, release_after_join=0.5):
    """Approach arm_3 at 0.5 s, release arm_0 0.5 s after arm_3 joined; record the chain error,
    the join time and arm_0's lambda after its release."""
    chain, t_join, t_release, lam_released = [], None, None, []
    for k in range(steps):
        if k == 10:
            planner.approach(state, [False, False, False, True])
        if t_join is not None and t_release is None and state.t[0] >= t_join + release_after_join - 1e-9:
            planner.release(state, [True, False, False, False])
            t_release = state.t[0]
        before = state.mode.copy()
        planner.step(state, 1)
        if t_join is None and (before[0, 3] != COUPLED) and state.mode[0, 3] == COUPLED:
            t_join = float(state.t[0])
        d = planner.diagnostics(state)
        chain.append(d.constraint_error[0])
        if t_release is not None:
            lam_released.append(np.abs(d.lam[0, 0]).max())
    return np.array(chain), t_join, t_release, np.array(lam_released)


def test_planner_join_and_release_keep_the_chains_closed(scenario):
    planner = Planner(scenario, dt=0.05)
    state = planner.initial_state()
    assert state.mode.tolist() == [[COUPLED, COUPLED, COUPLED, RELEASED]]
    d0 = planner.diagnostics(state)
    assert np.all(d0.lam[0, 3] == 0.0)  # a free arm exchanges no force
    chain, t_join, t_release, lam_released = _run(planner, state, 240)
    assert t_join is not None and 1.0 < t_join < 10.0
    assert t_release is not None
    assert chain.max() <= 1e-6
    assert lam_released.size and lam_released.max() == 0.0  # a released arm's lambda is 0
    assert state.mode.tolist() == [[RELEASED, COUPLED, COUPLED, COUPLED]]
    # the object reached its target with the new team
    err = state.target[0] - state.task_pose[0]
    assert np.abs(err[:2]).max() < 0.01
    # the released arm went home
    home = np.asarray(scenario.arms[0].home_posture)
    assert np.abs(state.q[0, 0, :4] - home).max() < 0.05


def test_join_projects_onto_the_grasp(scenario):
    planner = Planner(scenario, dt=0.05)
    state = planner.initial_state()
    planner.approach(state, [False, False, False, True])
    assert state.mode[0, 3] == APPROACHING
    while state.mode[0, 3] != COUPLED:
        planner.step(state, 1)
        assert state.t[0] < 15.0
    pos, ori, speed = planner.grasp_error(state)
    assert pos[0, 3] < 1e-6 and ori[0, 3] < 1e-6 and speed[0, 3] < 1e-6


def test_release_leaves_the_others_continuous(scenario):
    planner = Planner(scenario, dt=0.05)
    state = planner.initial_state()
    planner.step(state, 20)
    before = state.copy()
    planner.release(state, [True, False, False, False])
    for name in ("task_pose", "task_vel", "q", "qd"):  # nothing jumps at a release
        assert np.array_equal(getattr(state, name), getattr(before, name))


def test_handover_schedule_validation(tmp_path):
    good = config_path("tasks/CarryHandover.yaml").read_text()
    scen = config_path("handover.yaml")
    cases = {
        "handover.join.arm": good.replace("join: {arm: arm_3", "join: {arm: arm_9"),
        "handover.leave.arm": good.replace("leave: {arm: arm_0", "leave: {arm: arm_3"),
        "handover.join.approach_at": good.replace("approach_at: 0.5", "approach_at: -1"),
        "handover.leave": good.replace("at: 3.0}", "when: 3.0}"),
    }
    for field, text in cases.items():
        path = tmp_path / "Bad.yaml"
        path.write_text(text.replace("../handover.yaml", str(scen)))
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            load_task(path)


def _episode(env, seed):
    obs, infos = env.reset(seed=seed)
    agents = [list(env.agents)]
    out = []
    while env.agents:
        obs, rew, term, trunc, infos = env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents})
        out.append((obs, rew, term, trunc))
        if env.agents and env.agents != agents[-1]:
            agents.append(list(env.agents))
    return agents, out, infos


def test_agents_shrink_and_grow():
    from vd_env import multi_arm_v0

    env = multi_arm_v0.parallel_env(task="CarryHandover")
    obs, _ = env.reset(seed=3)
    assert env.possible_agents == ["arm_0", "arm_1", "arm_2", "arm_3"]
    assert env.agents == ["arm_0", "arm_1", "arm_2"] and set(obs) == set(env.agents)
    joined = left = None
    while env.agents:
        before = list(env.agents)
        obs, rew, term, trunc, infos = env.step({a: np.zeros(4, np.float32) for a in env.agents})
        if "arm_3" in obs and "arm_3" not in before:
            joined = env.core.steps[0]
            assert "arm_3" in env.agents and not term["arm_3"] and set(obs) == set(rew) == set(infos)
            assert obs["arm_3"][-1] == 1.0  # the presence flag
        if "arm_0" in before and "arm_0" not in env.agents and env.agents:
            left = env.core.steps[0]
            assert term["arm_0"] and "arm_0" in obs
    assert joined is not None and left is not None and left > joined
    assert infos["arm_3"]["success"]
    events = env.core.coupling_events[0]
    assert [(e["arm"], e["kind"]) for e in events] == [(3, "join"), (0, "leave")]
    # seed 3: arm_3 arrives at 4.00 s, after arm_0's scheduled 3.0 s, so arm_0 leaves a step later
    assert [e["t"] for e in events] == [4.0, 4.05] and joined == 80 and left == 81


def test_parallel_api():
    from pettingzoo.test import parallel_api_test

    from vd_env import multi_arm_v0

    parallel_api_test(multi_arm_v0.parallel_env(task="CarryHandover"), num_cycles=1000)


def test_determinism_and_pickling_mid_handover():
    import cloudpickle

    from vd_env import multi_arm_v0

    a = multi_arm_v0.parallel_env(task="CarryHandover")
    b = multi_arm_v0.parallel_env(task="CarryHandover")
    ra, rb = _episode(a, 11), _episode(b, 11)
    assert ra[0] == rb[0]
    for (oa, *xa), (ob, *xb) in zip(ra[1], rb[1], strict=True):
        assert oa.keys() == ob.keys() and all(np.array_equal(oa[k], ob[k]) for k in oa) and xa == xb
    # a copy taken while arm_3 approaches steps like the original through the join and the leave
    env = multi_arm_v0.parallel_env(task="CarryHandover")
    env.reset(seed=4)
    for _ in range(30):
        env.step({ag: np.zeros(4, np.float32) for ag in env.agents})
    assert env.core.world.coupling()[0, 3] == APPROACHING
    copies = [cloudpickle.loads(cloudpickle.dumps(env)), copy.deepcopy(env)]
    while env.agents:
        act = {ag: np.zeros(4, np.float32) for ag in env.agents}
        outs = [e.step(act) for e in [env, *copies]]
        for other in outs[1:]:
            assert other[0].keys() == outs[0][0].keys()
            assert all(np.array_equal(other[0][k], outs[0][0][k]) for k in other[0])
            assert other[1:4] == outs[0][1:4]
    assert len(env.core.coupling_events[0]) == 2


def test_gym_view_zeros_absent_arms():
    from vd_env.env.gym import MultiArmGymEnv

    env = MultiArmGymEnv(task="CarryHandover")
    obs, info = env.reset(seed=0)
    D = env.core.obs_size
    per_arm = obs.reshape(4, D)
    assert np.all(per_arm[3] == 0.0) and np.all(per_arm[:3, -1] == 1.0)
    assert info["coupled"].tolist() == [True, True, True, False]


def test_pymunk_world_makes_and_removes_the_grasps_and_pickles():
    import cloudpickle

    from vd_env import multi_arm_v0

    env = multi_arm_v0.parallel_env(task="CarryHandover", world="pymunk")
    env.reset(seed=1)
    world = env.core.world
    assert world._copies[0].grasps[3].constraints == []  # a free arm has no grasp yet
    copies = None
    while env.agents:
        act = {ag: np.zeros(4, np.float32) for ag in env.agents}
        if copies is None and world.coupling()[0, 3] == COUPLED:  # just joined: copy mid-handover
            copies = [cloudpickle.loads(cloudpickle.dumps(env)), copy.deepcopy(env)]
        outs = [e.step(act) for e in [env, *(copies or [])]]
        for other in outs[1:]:
            assert other[0].keys() == outs[0][0].keys()
            assert all(np.array_equal(other[0][k], outs[0][0][k]) for k in other[0])
            assert other[1:4] == outs[0][1:4]
    assert copies is not None
    cp = world._copies[0]
    assert len(cp.grasps[3].constraints) == 2 and cp.grasps[0].constraints == []
    info = outs[0][4]["arm_3"]
    assert info["success"] and not info["failed"]
    assert [(e["arm"], e["kind"]) for e in env.core.coupling_events[0]] == [(3, "join"), (0, "leave")]


def test_free_arm_scenario_validation(tmp_path):
    text = config_path("handover.yaml").read_text()
    bad = [
        (r"arms\[3\] \(arm_3\)\.start", text.replace("    start: free", "    start: loose")),
        (r"arms\[3\] \(arm_3\)\.start", text.replace("    q0: [-0.045, 1.618, 1.649, -1.651]", "")),
        (r"arms\[0\] \(arm_0\)\.home", text.replace("home: [2.844, -0.866, -2.191, 0.213]", "home: [1.0]")),
    ]
    for field, body in bad:
        path = tmp_path / "bad.yaml"
        path.write_text(body)
        with pytest.raises(ConfigError, match=field):
            load_scenario(path)
