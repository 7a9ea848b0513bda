"""The environment in the pymunk world: same API, same spaces, real failures, and the expert
follows the virtual world's plan."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest

import vd_env  # noqa: F401  (registers the ids)
from baselines.evaluation import make_policy, run_episodes, summarize
from vd_env import multi_arm_v0
from vd_env.tasks import PHYSICS_TASKS, load_task

SHORT = {"max_cycles": 30}


def _parallel_api_test(env, num_cycles):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from pettingzoo.test import parallel_api_test
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        parallel_api_test(env, num_cycles=num_cycles)


@pytest.mark.parametrize("task", PHYSICS_TASKS)
def test_physics_tasks_default_to_pymunk_and_pass_the_parallel_api_test(task):
    env = multi_arm_v0.parallel_env(task=task, **SHORT)
    assert env.core.world_name == "pymunk"
    _parallel_api_test(env, num_cycles=40)


@pytest.mark.parametrize("task", ["Carry", "CarrySlide", "CarryPointContact", "CarryTwoArm"])
def test_virtual_tasks_run_in_pymunk_with_the_same_spaces(task):
    virtual = multi_arm_v0.parallel_env(task=task, **SHORT)
    physics = multi_arm_v0.parallel_env(task=task, world="pymunk", **SHORT)
    assert physics.core.world_name == "pymunk"
    for agent in virtual.possible_agents:
        assert virtual.observation_space(agent) == physics.observation_space(agent)
        assert virtual.action_space(agent) == physics.action_space(agent)
    assert virtual.state_space == physics.state_space
    # same seed, same episode draw: the worlds start from the same state
    ov, _ = virtual.reset(seed=3)
    op, _ = physics.reset(seed=3)
    for agent in ov:
        np.testing.assert_allclose(ov[agent], op[agent], atol=1e-6)
    _parallel_api_test(physics, num_cycles=35)


@pytest.mark.parametrize("task", ["CarryPhysics", "CarryFriction"])
def test_gymnasium_and_sb3_check_env_in_pymunk(task):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        check_env(gymnasium.make(f"vd_env/{task}-v0", **SHORT).unwrapped)
        sb3_check_env(gymnasium.make(f"vd_env/{task}-v0", **SHORT).unwrapped)


def _episode(task, seed, actions_seed, steps=60, **kw):
    env = multi_arm_v0.parallel_env(task=task, **kw)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(actions_seed)
    record = [np.concatenate([obs[a] for a in env.possible_agents])]
    rewards, infos = [], []
    for _ in range(steps):
        if not env.agents:
            break
        acts = {a: rng.uniform(-0.5, 0.5, env.core.max_joints).astype(np.float32) for a in env.agents}
        obs, rew, _, _, info = env.step(acts)
        record.append(np.concatenate([obs[a] for a in env.possible_agents]))
        rewards.append(rew["arm_0"])
        infos.append(info["arm_0"])
    return np.array(record), np.array(rewards), infos, env


@pytest.mark.parametrize("task", ["CarryDisturbance", "CarryObstacle", "CarryFriction"])
def test_physics_episodes_are_deterministic_over_many_steps(task):
    """A fresh space per reset: same seed and actions give the same episode (pushes and the
    obstacle's place are drawn from the seed too); another seed gives another episode."""
    obs1, rew1, info1, env1 = _episode(task, 0, 1)
    obs2, rew2, info2, env2 = _episode(task, 0, 1)
    assert len(obs1) > 20
    np.testing.assert_allclose(obs1, obs2, rtol=0, atol=1e-9)
    np.testing.assert_allclose(rew1, rew2, rtol=0, atol=1e-9)
    flags = lambda infos: [(i["grasp_ok"], i["grasp_broke"], i["grasp_slipped"], i["object_lost"]) for i in infos]  # noqa: E731
    assert flags(info1) == flags(info2)
    assert env1.core.world.events == env2.core.world.events
    if task == "CarryObstacle":
        np.testing.assert_array_equal(env1.core.obstacles[0][0], env2.core.obstacles[0][0])
    obs3, *_ = _episode(task, 1, 1)
    assert not np.allclose(obs1[0], obs3[0])


def test_disturbances_push_the_object():
    """Pushes start at 0.5 per second and last 0.3 s (6 control steps); over five 15 s
    episodes with a team that cannot finish (success tolerance 1e-9) some must occur, with
    forces in the task's range."""
    env = multi_arm_v0.parallel_env(task="CarryDisturbance", position_tolerance=1e-9)
    spec = load_task("CarryDisturbance").physics.disturbance
    pushed_steps, forces = 0, []
    for seed in range(5):
        env.reset(seed=seed)
        while env.agents:
            env.step({a: np.zeros(4, np.float32) for a in env.agents})
            wrench = env.core.world.external_wrench[0]
            if np.any(wrench != 0):
                pushed_steps += 1
                forces.append(np.hypot(*wrench[:2]))
    assert pushed_steps >= 6
    assert spec.force[0] - 1e-9 <= min(forces) and max(forces) <= spec.force[1] + 1e-9


def test_obstacle_is_in_the_space_and_on_the_path():
    env = multi_arm_v0.parallel_env(task="CarryObstacle")
    env.reset(seed=0)
    (post,) = env.core.obstacles[0]
    centre = post.mean(axis=0)
    ep = env.core.episodes[0]
    start, goal = ep.task_pose[:2], ep.target[:2]
    path = goal - start
    u = np.dot(centre - start, path) / np.dot(path, path)
    rel = centre - start
    side = abs(path[0] * rel[1] - path[1] * rel[0]) / np.linalg.norm(path)
    spec = load_task("CarryObstacle").physics.obstacle
    assert spec.along[0] - 1e-9 <= u <= spec.along[1] + 1e-9
    assert side == pytest.approx(spec.offset)
    static = [s for s in env.core.world.spaces()[0].shapes if s.body.body_type == s.body.STATIC]
    assert len(static) == 1


def test_a_broken_grasp_ends_the_episode_and_says_which_arm_and_when():
    env = multi_arm_v0.parallel_env(task="CarryPhysics")
    env.reset(seed=0)
    env.core.world.external_wrench[0] = (400.0, 0.0, 0.0)  # far past 3 x 50 N of grip
    broke = set()
    for _ in range(20):
        _, _, term, trunc, infos = env.step({a: np.zeros(4, np.float32) for a in env.agents})
        broke |= {a for a in env.possible_agents if infos[a]["grasp_broke"]}  # flagged on the step it happens
        if not env.agents:
            break
    info = infos["arm_0"]
    assert term["arm_0"] and not trunc["arm_0"]
    assert info["failed"] and not info["success"]
    assert broke and all(not infos[a]["grasp_ok"] for a in broke)
    # the full log (substep times) is the world's
    breaks = [e for e in env.core.world.events[0] if e["kind"] == "break"]
    assert {env.possible_agents[e["arm"]] for e in breaks} == broke and all(e["t"] > 0 for e in breaks)


def test_random_absolute_torques_never_produce_nan():
    env = multi_arm_v0.parallel_env(task="CarryPhysics", action_mode="absolute", max_cycles=100)
    rng = np.random.default_rng(0)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        while env.agents:
            obs, rew, _, _, _ = env.step({a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents})
            assert all(np.all(np.isfinite(o)) for o in obs.values())
            assert np.isfinite(rew["arm_0"])


def test_pymunk_render_has_the_obstacle_and_contacts():
    env = multi_arm_v0.parallel_env(task="CarryObstacle", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    scene = env.core.scene(0, np.zeros((1, 2)))
    assert len(scene.obstacles) == 1 and scene.contacts is not None


def test_expert_follows_the_virtual_plan_within_a_centimetre():
    """The sim-to-sim gap: the same episode in both worlds, expert on, task-point paths."""
    worst = 0.0
    for seed in range(5):
        paths = {}
        for world in ("virtual", "pymunk"):
            env = multi_arm_v0.parallel_env(task="CarryPhysics", world=world, max_cycles=120)
            env.reset(seed=seed)
            path = [env.core.snap.task_pose[0].copy()]
            while env.agents:
                env.step({a: np.zeros(4, np.float32) for a in env.agents})
                path.append(env.core.snap.task_pose[0].copy())
            paths[world] = np.array(path)
        n = min(len(p) for p in paths.values())
        worst = max(worst, float(np.max(np.hypot(*(paths["virtual"][:n, :2] - paths["pymunk"][:n, :2]).T))))
    assert worst < 0.01, f"task-point paths differ by {worst:.4f} m"


def test_expert_succeeds_on_carry_physics():
    env = multi_arm_v0.parallel_env(task="CarryPhysics")
    results = run_episodes(env, make_policy("expert", env), 100, seed=0)
    summary = summarize(results)
    assert summary["success_rate"] >= 0.95, summary


def test_native_vector_env_equals_separate_envs_in_pymunk():
    """The batched core loops over pymunk spaces; copy i must still be exactly env i."""
    n, steps = 3, 40
    vec = gymnasium.make_vec("vd_env/CarryPhysics-v0", num_envs=n, vectorization_mode="vector_entry_point",
                             max_cycles=15)
    sync = gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make("vd_env/CarryPhysics-v0", max_cycles=15)] * n)
    ov, _ = vec.reset(seed=5)
    os_, _ = sync.reset(seed=5)
    np.testing.assert_array_equal(ov, os_)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = rng.uniform(-0.3, 0.3, vec.action_space.shape).astype(np.float32)
        rv = vec.step(a)
        rs = sync.step(a)
        for x, y in zip(rv[:4], rs[:4], strict=True):
            np.testing.assert_array_equal(x, y)


def test_native_vector_env_hands_over_in_pymunk_like_separate_envs():
    """Two copies through CarryHandover's join and leave in one pymunk world: the world
    checks a joining arm's grasp copy by copy (copy 1's check used to index a one-copy
    selection at row 1), and each copy still equals its own env step for step."""
    n = 2
    vec = gymnasium.make_vec("vd_env/CarryHandover-v1", num_envs=n, vectorization_mode="vector_entry_point",
                             world="pymunk")
    sync = gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make("vd_env/CarryHandover-v1", world="pymunk")] * n)
    core = vec.unwrapped.core
    ov, _ = vec.reset(seed=0)
    os_, _ = sync.reset(seed=0)
    np.testing.assert_array_equal(ov, os_)
    zero = np.zeros(vec.action_space.shape, np.float32)
    events = [None] * n
    for _ in range(300):
        rv, rs = vec.step(zero), sync.step(zero)
        for x, y in zip(rv[:4], rs[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        for b in np.flatnonzero(rv[2] | rv[3]):  # an episode ended: its events before the autoreset
            if events[b] is None:
                events[b] = ([(e["arm"], e["kind"]) for e in core.coupling_events[b]], bool(rv[4]["success"][b]))
        if all(e is not None for e in events):
            break
    assert events == [([(3, "join"), (0, "leave")], True)] * n


@pytest.mark.parametrize("seed", [1, 4, 11])
def test_the_expert_carries_on_through_a_joint_failure(seed):
    """CarryJointFailure in pymunk: these three episodes tore a grasp within 10 ms of the joint
    lock when a gear stopped the moving joint within one physics step (seed 1: the impact on
    arm 0's weld; 4 and 11: planned from a state with the joint stopped but the bodies not yet,
    the trackers pulled against the welds).  The brake (``lock_time``) stops it over 20 ms."""
    env = multi_arm_v0.parallel_env(task="CarryJointFailure", world="pymunk")
    (result,) = run_episodes(env, make_policy("expert", env), 1, seed=seed)
    assert env.core.failure_step[0] < result.steps  # the joint did fail
    assert result.success and env.core.world.events[0] == []


def _arms_gap_at_reset(version: int, seeds) -> float:
    """The smallest distance between the centre lines of two arms' links at reset (m)."""
    from vd_env.tasks.episodes import arm_clearance

    env = multi_arm_v0.parallel_env(task="CarryFourArm", world="pymunk", version=version)
    gaps = []
    for seed in seeds:
        env.reset(seed=seed)
        s = env.core.world.state
        gaps.append(arm_clearance(env.core.scenario, s.q[:1].copy(), s.task_pose[:1].copy()))
    return min(gaps)


def test_four_arm_version_2_starts_its_arms_apart_and_the_expert_carries_in_pymunk():
    """v1's arms 2 and 3 start with links 0.3-2 cm apart (centre lines; links are 4 cm thick), so
    pymunk tears arm 2's grasp at once in most episodes; v2's start 10 cm apart.  The expert, zero
    residual: 38 of these 40 episodes on v2 on this machine (v1: 19; 95 and 94 of 100 on seeds
    10000+k and 20000+k against v1's 50)."""
    seeds = range(6)
    assert _arms_gap_at_reset(1, seeds) < 0.04 < 0.09 < _arms_gap_at_reset(2, seeds)
    from baselines.evaluation import run_episodes
    from vd_env.policies import make_policy

    env = multi_arm_v0.parallel_env(task="CarryFourArm", world="pymunk")
    assert sum(r.success for r in run_episodes(env, make_policy("expert", env), 40)) >= 36  # 90%
