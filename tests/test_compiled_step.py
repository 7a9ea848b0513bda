"""The compiled env step (vd_env.env.compiled) against the same rules written in numpy over the
world's snapshot (tests/oracles/numpy_step.py), side by side over whole episodes in both worlds:
every observation, reward, termination, truncation and info must be the same bits."""

from __future__ import annotations

import numpy as np
import pytest

from vd_env.env import layout
from vd_env.env.core import MultiArmCore
from vd_env.env.gym import MultiArmVectorEnv
from vd_env.env.parallel import parallel_env

from oracles.numpy_step import NumpyStepCore, numpy_step

TASKS = ["Carry", "CarryFourArm", "CarryLockedJoint", "CarryJointFailure", "CarryHandover", "CarryOnTime",
         "CarryPointContact", "CarrySlide"]


def same(x, y) -> bool:
    """Equal bit for bit (floats by their bytes, so -0.0 != 0.0 and NaN == NaN)."""
    x, y = np.asarray(x), np.asarray(y)
    return x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()


def assert_same_tree(x, y, where):
    if isinstance(x, dict):
        assert isinstance(y, dict) and list(x) == list(y), where
        for key in x:
            assert_same_tree(x[key], y[key], f"{where}[{key!r}]")
    else:
        assert type(x) is type(y), f"{where}: {type(x).__name__} vs {type(y).__name__}"
        assert same(x, y), f"{where}: {x!r} vs {y!r}"


def generic_env(monkeypatch, **kwargs):
    with numpy_step(monkeypatch):
        env = parallel_env(**kwargs)
    assert isinstance(env.core, NumpyStepCore) and env.core.fast is None
    return env


def _policy(kind: str, rng):
    if kind == "expert":
        return lambda agents, M: {a: np.zeros(M, np.float32) for a in agents}
    # "noisy": small residuals; "random": the whole box and beyond it (clipping, failed episodes)
    scale = 0.3 if kind == "noisy" else 1.0
    return lambda agents, M: {a: (rng.uniform(-1.3, 1.3, M) * scale).astype(np.float32) for a in agents}


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("policy", ["expert", "noisy", "random"])
def test_parallel_env_compiled_equals_generic(task, policy, monkeypatch):
    compare_whole_episodes(task, policy, monkeypatch)


@pytest.mark.parametrize("task,world", [("CarryPhysics", None), ("CarryFriction", None), ("CarryHeavy", None),
                                        ("CarryDisturbance", None), ("CarryObstacle", None),
                                        ("CarryJointFailure", "pymunk"), ("CarryHandover", "pymunk")])
@pytest.mark.parametrize("policy", ["expert", "random"])
def test_physics_env_compiled_equals_generic(task, world, policy, monkeypatch):
    """The compiled sensing, reward, observation and infos around pymunk's own step: grasps that
    break and slip, pushes, posts, joint failures and arms that leave and join."""
    compare_whole_episodes(task, policy, monkeypatch, world=world, seeds=1)


def compare_whole_episodes(task, policy, monkeypatch, *, world=None, seeds=2):
    fast, slow = parallel_env(task=task, world=world), generic_env(monkeypatch, task=task, world=world)
    assert fast.core.fast is not None
    M = fast.core.max_joints
    for seed in range(seeds):
        out_f, out_s = fast.reset(seed=seed), slow.reset(seed=seed)
        assert_same_tree(dict(enumerate(out_f)), dict(enumerate(out_s)), f"{task} reset {seed}")
        act = _policy(policy, np.random.default_rng(seed))
        steps = 0
        while slow.agents:
            assert fast.agents == slow.agents
            actions = act(slow.agents, M)
            out_f, out_s = fast.step(actions), slow.step(actions)
            assert_same_tree(
                dict(enumerate(out_f)), dict(enumerate(out_s)), f"{task} {policy} seed {seed} step {steps}"
            )
            assert same(fast.state(), slow.state())
            steps += 1
        assert not fast.agents
        for name in (
            "t",
            "task_pose",
            "task_vel",
            "target",
            "q",
            "qd",
            "active",
            "lam",
            "tau",
            "end_pose",
            "pose_error",
            "constraint_error",
            "energy",
            "grasp_ok",
            "grip_load",
            "failed",
        ):
            assert same(getattr(fast.core.snap, name), getattr(slow.core.snap, name)), name
        assert fast.core.coupling_events == slow.core.coupling_events


@pytest.mark.parametrize("overrides", [{"max_joint_speed": 0.3}, {"max_constraint_error": 1e-15}])
def test_failed_episodes_compiled_equals_generic(overrides, monkeypatch):
    """Failures (overspeed, chain broken) with their penalty and refund."""
    fast, slow = (
        parallel_env(task="CarryFourArm", **overrides),
        generic_env(monkeypatch, task="CarryFourArm", **overrides),
    )
    rng = np.random.default_rng(0)
    failed = 0
    for seed in range(3):
        assert_same_tree(dict(enumerate(fast.reset(seed=seed))), dict(enumerate(slow.reset(seed=seed))), "reset")
        while slow.agents:
            actions = {a: rng.uniform(-1, 1, fast.core.max_joints).astype(np.float32) for a in slow.agents}
            out_f, out_s = fast.step(actions), slow.step(actions)
            assert_same_tree(dict(enumerate(out_f)), dict(enumerate(out_s)), f"{overrides} seed {seed}")
        failed += next(iter(out_s[4].values()))["failed"]
    assert failed == 3


@pytest.mark.parametrize(
    "task,copies", [("Carry", 4), ("CarryJointFailure", 4), ("CarryHandover", 4), ("CarryFourArm", 20)]
)
def test_vector_env_compiled_equals_generic(task, copies, monkeypatch):
    """Copies with autoresets, random actions; absolute mode for Carry; 20 copies take the
    parallel (prange) kernels of both paths (one thread per 8 copies here, and the prange entry
    even where the ceiling leaves one thread)."""
    from vd_env import threads

    monkeypatch.setattr(threads, "MIN_COPIES_PER_THREAD", 8)
    monkeypatch.setattr(threads, "PARALLEL_MIN_THREADS", 1 if copies == 20 else 10**9)
    assert threads.use_parallel_entry(copies) == (copies == 20)
    mode = "absolute" if task == "Carry" else "residual"
    fast = MultiArmVectorEnv(copies, task=task, action_mode=mode, max_cycles=60)
    with numpy_step(monkeypatch):
        slow = MultiArmVectorEnv(copies, task=task, action_mode=mode, max_cycles=60)
    assert isinstance(slow.core, NumpyStepCore) and not isinstance(fast.core, NumpyStepCore)
    rng = np.random.default_rng(1)
    assert_same_tree(dict(enumerate(fast.reset(seed=3))), dict(enumerate(slow.reset(seed=3))), "reset")
    for step in range(150):
        a = rng.uniform(-1.2, 1.2, fast.action_space.shape) * (0.2 if step < 60 else 1.0)
        assert_same_tree(dict(enumerate(fast.step(a))), dict(enumerate(slow.step(a))), f"{task} step {step}")


def test_a_diverged_copy_is_handled_alike():
    """A state beyond the divergence guard: failed, observed as the zeroed state, in both paths."""
    from vd_env.tasks import make_task

    task = make_task("Carry")
    cores = [MultiArmCore(task, 2), NumpyStepCore(task, 2)]
    for c in cores:
        c.reset(np.arange(2), [np.random.default_rng(s) for s in (0, 1)])
        c.world.state.qd[1, 0, 0] = 1e13
    results = [c.step(np.zeros((2, 3, 4))) for c in cores]
    for name in ("reward", "terminated", "truncated", "success", "failed", "clipped"):
        assert same(getattr(results[0], name), getattr(results[1], name)), name
    assert results[0].failed[1] and not results[0].failed[0]
    assert same(cores[0].observations(), cores[1].observations())
    assert_same_tree(cores[0].info_arrays(), cores[1].info_arrays(), "infos")


def test_a_non_finite_action_is_refused_before_anything_moves():
    from vd_env.tasks import make_task

    core = MultiArmCore(make_task("Carry"), 2)
    core.reset(np.arange(2), [np.random.default_rng(s) for s in (0, 1)])
    before = core.world.state.copy()
    a = np.zeros((2, 3, 4))
    a[1, 2, 3] = np.nan
    with pytest.raises(ValueError, match="agent 'arm_2' in copy 1 is not finite"):
        core.step(a)
    assert same(core.world.state.q, before.q) and same(core.steps, np.zeros(2, np.int64))


def test_the_kernels_tables_are_the_documented_layout():
    """The kernel writes each block of observation_layout and each info key at its place: a
    reordered block or a dropped key fails here, not silently in a policy's input."""
    from vd_env.tasks import make_task

    for task_name in ("Carry", "CarryHandover"):
        core = MultiArmCore(make_task(task_name), 1)
        core.reset(np.arange(1), [np.random.default_rng(0)])
        blocks = layout.observation_layout(core.max_joints, core.has_presence, core.other_arms)
        assert core.observations().shape == (1, core.n_agents, sum(size for _, size, _ in blocks))
        oracle = NumpyStepCore(make_task(task_name), 1)
        oracle.reset(np.arange(1), [np.random.default_rng(0)])
        start = 0
        for name, size, _ in blocks:  # block by block, so a failure names the block
            assert same(
                core.observations()[..., start : start + size], oracle.observations()[..., start : start + size]
            ), name
            start += size
        infos = core.infos(0)
        assert tuple(infos) == layout.AGENT_INFO_KEYS[:-1]  # all but the agent's own "clipped"
        assert set(layout.INFO_FLOAT + layout.INFO_BOOL + layout.PER_ARM_INFO) <= set(infos)
        assert_same_tree(core.info_arrays(), oracle.info_arrays(), task_name)


def test_gymnasium_env_compiled_equals_generic(monkeypatch):
    from vd_env.env.gym import MultiArmGymEnv

    fast = MultiArmGymEnv(task="CarryLockedJoint")
    with numpy_step(monkeypatch):
        slow = MultiArmGymEnv(task="CarryLockedJoint")
    rng = np.random.default_rng(2)
    for seed in range(2):
        assert_same_tree(dict(enumerate(fast.reset(seed=seed))), dict(enumerate(slow.reset(seed=seed))), "reset")
        done = False
        while not done:
            a = rng.uniform(-1.2, 1.2, fast.action_space.shape).astype(np.float32)
            out_f, out_s = fast.step(a), slow.step(a)
            assert_same_tree(dict(enumerate(out_f)), dict(enumerate(out_s)), f"seed {seed}")
            done = out_s[2] or out_s[3]


def test_a_grasp_load_beyond_the_guard_fails_the_copy_alike(monkeypatch):
    """The one observed quantity the pymunk world adds to the planner's (the grasps' load) is
    under the divergence guard on the compiled path as on the generic one."""
    fast, slow = parallel_env(task="CarryPhysics"), generic_env(monkeypatch, task="CarryPhysics")
    for env in (fast, slow):
        env.reset(seed=0)
        world = env.core.world
        honest = world.grasp_state_into  # grasp_state() reads it too: both paths see the load

        def grasp_state_into(ok, load, failed, world=world, honest=honest):
            honest(ok, load, failed)
            if world.state.t[0] > 0.22:
                load[0, 1] = np.inf

        monkeypatch.setattr(world, "grasp_state_into", grasp_state_into)
    zero = {a: np.zeros(fast.core.max_joints, np.float32) for a in fast.possible_agents}
    for step in range(10):
        out_f, out_s = fast.step(zero), slow.step(zero)
        assert_same_tree(dict(enumerate(out_f)), dict(enumerate(out_s)), f"step {step}")
        if not slow.agents:
            break
    assert step == 4  # t = 0.25 s: the first snapshot with the load
    assert out_f[2]["arm_0"] and out_f[4]["arm_0"]["failed"] and not out_f[4]["arm_0"]["success"]
    for name in ("task_pose", "q", "lam", "grip_load", "grasp_ok", "failed"):  # the zeroed snapshot
        assert same(getattr(fast.core.snap, name), getattr(slow.core.snap, name)), name
    assert not fast.core.snap.grip_load.any() and not fast.core.snap.task_pose.any()
