"""Every env survives ``cloudpickle`` and ``copy.deepcopy`` (SuperSuit, AsyncVectorEnv and Ray
workers pickle it), and the copy steps bit for bit like the original: every task, both worlds,
mid-episode and across the next reset."""

from __future__ import annotations

import copy

import cloudpickle
import numpy as np
import pytest

from vd_env import multi_arm_v0
from vd_env.env.gym import MultiArmGymEnv, MultiArmVectorEnv
from vd_env.tasks import TASK_NAMES

WORLDS = ("virtual", "pymunk")


def _copies(env):
    return [cloudpickle.loads(cloudpickle.dumps(env)), copy.deepcopy(env)]


def _assert_same(a, b, where):
    """Bit-identical nested outputs (dicts, arrays, scalars; NaN equals NaN)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _assert_same(a[k], b[k], f"{where}/{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{i}]")
    else:
        x, y = np.asarray(a), np.asarray(b)
        assert x.dtype == y.dtype and x.shape == y.shape, where
        assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), where


@pytest.mark.parametrize("world", WORLDS)
@pytest.mark.parametrize("task", TASK_NAMES)
def test_parallel_env_copy_steps_like_the_original(task, world):
    env = multi_arm_v0.parallel_env(task=task, world=world, max_cycles=8)
    env.reset(seed=5)
    rng = np.random.default_rng(1)
    M = env.core.max_joints
    act = lambda: {a: (0.3 * rng.uniform(-1, 1, M)).astype(np.float32) for a in env.possible_agents}  # noqa: E731
    for _ in range(3):  # a history the copies must carry
        env.step(act())
    copies = _copies(env)
    for k in range(10):  # through the end of the episode (8 steps) and an unseeded reset
        if not env.agents:
            outs = [e.reset() for e in [env, *copies]]
        else:
            a = act()
            outs = [e.step(a) for e in [env, *copies]]
        for out in outs[1:]:
            _assert_same(outs[0], out, f"{task}/{world} step {k}")
    for e in [env, *copies]:
        e.close()


@pytest.mark.parametrize("world", WORLDS)
def test_gym_and_vector_env_copies_step_like_the_original(world):
    rng = np.random.default_rng(2)
    single = MultiArmGymEnv(task="CarryFriction", world=world, max_cycles=6)
    vec = MultiArmVectorEnv(3, task="CarryJointFailure", world=world, max_cycles=5)
    for env in (single, vec):
        env.reset(seed=9)
        for _ in range(2):
            env.step((0.3 * rng.uniform(-1, 1, env.action_space.shape)).astype(np.float32))
        copies = _copies(env)
        for k in range(8):  # past the end: the vector env autoresets, the single env is reset
            a = (0.3 * rng.uniform(-1, 1, env.action_space.shape)).astype(np.float32)
            outs = [e.step(a) for e in [env, *copies]]
            for out in outs[1:]:
                _assert_same(outs[0], out, f"{type(env).__name__} step {k}")
            if env is single and (outs[0][2] or outs[0][3]):
                for e in [env, *copies]:
                    e.reset()
        for e in [env, *copies]:
            e.close()


def test_pymunk_copy_after_a_lock_and_a_broken_grasp():
    """The copy replays the episode so far, joint locks and broken grasps included."""
    env = multi_arm_v0.parallel_env(task="CarryPhysics")
    env.reset(seed=0)
    world = env.core.world
    n, M = env.core.n_agents, env.core.max_joints
    lock = np.zeros((1, n, M), dtype=bool)
    lock[0, 0, 1] = True
    world.step(np.zeros((1, n, M)), planner_torque=True)
    world.lock_joints(lock)
    world.external_wrench[0] = (120.0, 0.0, 0.0)  # past some grasps' 50 N of grip
    for _ in range(30):
        world.step(np.zeros((1, n, M)), planner_torque=True)
        if world.events[0]:
            break
    assert any(e["kind"] == "break" for e in world.events[0])
    world.external_wrench[0] = 0.0
    copies = _copies(world)
    for c in copies:
        assert [g.ok for g in c._copies[0].grasps] == [g.ok for g in world._copies[0].grasps]
        assert len(c._copies[0].space.constraints) == len(world._copies[0].space.constraints)
    rng = np.random.default_rng(0)
    for k in range(15):
        torque = rng.uniform(-3, 3, (1, n, M))
        for w in [world, *copies]:
            w.step(torque, planner_torque=True)
        for c in copies:
            _assert_same(vars(world.snapshot()), vars(c.snapshot()), f"snapshot {k}")
            assert c.events == world.events
    env.close()


def test_async_vector_env_runs_physics_tasks_like_sync():
    """``make_vec(..., vectorization_mode="async")`` ships the env to worker processes."""
    import gymnasium

    import vd_env  # noqa: F401  (registers the ids)

    kw = {"num_envs": 2, "max_cycles": 4}
    envs = [gymnasium.make_vec("vd_env/CarryPhysics-v0", vectorization_mode=mode, **kw) for mode in ("async", "sync")]
    outs = [e.reset(seed=0) for e in envs]
    _assert_same(outs[0][0], outs[1][0], "reset")
    for k in range(6):  # across the autoreset
        a = np.full(envs[0].action_space.shape, 0.1, np.float32)
        outs = [e.step(a) for e in envs]
        for part in range(4):
            _assert_same(outs[0][part], outs[1][part], f"step {k}")
    for e in envs:
        e.close()
