"""The physics world's compiled substeps (vd_env.worlds.pymunk.period) against the same
substeps as a Python loop over pymunk's API (tests/oracles/pymunk_loop.py).

The compiled loop calls Chipmunk from numba in the Python loop's order, so the two must give
the same trajectories bit for bit: joints, object, torques, grasp loads, events and their
times, through grasp breaks, friction grasps, sliders, pushes, joint locks and handovers.
"""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from vd_env import scenario_from_dict
from vd_env.env.parallel import parallel_env
from vd_env.worlds import register_world, world_names
from vd_env.worlds.pymunk import PhysicsParams, PymunkWorld, native

from oracles.pymunk_loop import PythonLoopWorld

#: The oracle as a world of its own: what a third world takes (one class, one registration).
LOOP = "pymunk_python_loop"
register_world(LOOP, "oracles.pymunk_loop:PythonLoopWorld")


def _worlds(*args, **kwargs) -> list[PymunkWorld]:
    """The package's world and the oracle, built alike."""
    return [PymunkWorld(*args, **kwargs), PythonLoopWorld(*args, **kwargs)]


def _same_world(a: PymunkWorld, b: PymunkWorld) -> None:
    sa, sb = a.snapshot(), b.snapshot()
    for name in ("t", "task_pose", "task_vel", "q", "qd", "grasp_ok", "grip_load", "failed", "lam", "tau"):
        np.testing.assert_array_equal(getattr(sa, name), getattr(sb, name), err_msg=name)
    np.testing.assert_array_equal(a.applied_torque, b.applied_torque)
    assert a.events == b.events


def test_compiled_path_is_available_and_used(paper):
    assert native.available() and LOOP in world_names()
    w = PymunkWorld(paper["fig5"], 1, 0.05)
    assert w._copies[0].ptrs is not None and not hasattr(w, "_io")
    w = PythonLoopWorld(paper["fig5"], 1, 0.05)
    assert id(w._copies[0]) in w._io


def test_the_body_reader_reads_what_pymunk_reads(paper):
    """The object's pose and velocity as compiled code reads them (pymunk's batch reader, through
    :class:`native.BodyReader`) equal pymunk's own properties, copy by copy, after a period."""
    w = PymunkWorld(paper["fig5"], 2, 0.05)
    w.external_wrench[1] = (3.0, -2.0, 0.5)  # the copies apart
    w.step(np.zeros(w.state.q.shape), planner_torque=True)
    for b, cp in enumerate(w._copies):
        o = cp.obj
        read = (o.position.x, o.position.y, o.angle, o.velocity.x, o.velocity.y, o.angular_velocity)
        np.testing.assert_array_equal(w._obj_raw[b], read)
    assert np.all(w._obj_raw[0] != w._obj_raw[1])
    assert w._reader is not None and w._reader.count[0] == 6  # six values, far below its capacity
    twin = pickle.loads(pickle.dumps(w))  # the reader is process-local: the copy makes its own
    assert twin._reader is not None and twin._reader.data != w._reader.data
    for world in (w, twin):
        world.step(np.zeros(w.state.q.shape), planner_torque=True)
    np.testing.assert_array_equal(twin._obj_raw, w._obj_raw)
    np.testing.assert_array_equal(twin.state.task_pose, w.state.task_pose)


def test_a_pymunk_without_the_compiled_path_is_refused(paper, monkeypatch):
    monkeypatch.setattr(native, "available", lambda: False)
    with pytest.raises(RuntimeError, match=r"pymunk 7's cffi library.*pip install 'pymunk>=7.0'"):
        PymunkWorld(paper["fig5"], 1, 0.05)


@pytest.mark.parametrize("task, action_mode, steps", [
    ("CarryPhysics", "residual", 80),
    ("CarryPhysics", "absolute", 40),      # random torques tear the welds: breaks mid-period
    ("CarryHeavy", "residual", 80),        # torque limits bind
    ("CarryFriction", "residual", 60),     # fingertips and the squeeze
    ("CarryDisturbance", "residual", 120),  # pushes (their force set from Python each substep)
    ("CarrySlide", "residual", 60),        # a slider in a groove
    ("CarryJointFailure", "residual", 80),  # a joint locks mid-episode
    ("CarryHandover", "residual", 120),    # an arm joins, another leaves
])
def test_compiled_substeps_equal_the_python_loop(task, action_mode, steps):
    envs = [parallel_env(task=task, world=world, action_mode=action_mode) for world in ("pymunk", LOOP)]
    rng = np.random.default_rng(1)
    broke = 0
    for seed in (3, 4):
        for env in envs:
            env.reset(seed=seed)
        assert isinstance(envs[1].core.world, PythonLoopWorld)  # really the Python loop
        _same_world(envs[0].core.world, envs[1].core.world)
        for _ in range(steps):
            if not envs[0].agents:
                break
            if action_mode == "absolute":
                actions = {a: rng.uniform(-1, 1, envs[0].core.max_joints).astype(np.float32) for a in envs[0].agents}
            else:
                actions = {a: np.zeros(envs[0].core.max_joints, np.float32) for a in envs[0].agents}
            for env in envs:
                env.step(actions)
            assert envs[0].agents == envs[1].agents
            _same_world(envs[0].core.world, envs[1].core.world)
        broke += sum(e["kind"] == "break" for e in envs[0].core.world.events[0])
    if action_mode == "absolute":
        assert broke > 0  # the break path was exercised


def test_compiled_substeps_equal_the_python_loop_through_two_breaks_in_one_period():
    """Two pins pulled apart by a push: both grasps may break in one substep."""
    sc = scenario_from_dict({
        "name": "pull2", "task_point": {"pose": [0, 0, 0], "target": [0, 0, 0], "inertia": [1, 1, 1]},
        "object": {"size": [0.2, 0.2]},
        "arms": [
            {"base": [-0.6, -0.3, 0], "links": [0.4, 0.4, 0.3], "contact": "point", "grasp": [-0.1, 0, 0],
             "q_guess": [1.0, -1.5, 0.5]},
            {"base": [0.6, -0.3, 0], "links": [0.4, 0.4, 0.3], "contact": "point", "grasp": [0.1, 0, np.pi],
             "q_guess": [2.1, 1.5, -0.5]},
        ],
    })
    p = PhysicsParams(grip_strength=5.0)
    worlds = _worlds(sc, 2, 0.05, params=p)
    zero = np.zeros((2, sc.n_arms, sc.max_joints))
    for k in range(30):
        for w in worlds:
            w.external_wrench[:] = [(0.0, 4.0 * k, 0.0), (0.0, -3.0 * k, 0.5)]
            w.step(zero, planner_torque=True)
        _same_world(*worlds)
    assert all(any(e["kind"] == "break" for e in ev) for ev in worlds[0].events)


def test_pickled_compiled_world_steps_like_the_original():
    env = parallel_env(task="CarryDisturbance")
    env.reset(seed=5)
    zero = {a: np.zeros(env.core.max_joints, np.float32) for a in env.agents}
    for _ in range(30):
        env.step(zero)
    copy = pickle.loads(pickle.dumps(env))
    for _ in range(30):
        if not env.agents:
            break
        env.step(zero)
        copy.step(zero)
        _same_world(env.core.world, copy.core.world)


def test_a_brake_over_two_periods_steps_alike_compiled_python_and_pickled(paper):
    """A joint's brake (here 0.08 s, longer than a control period) holds on across periods in
    both loops, and a copy pickled while it brakes rebuilds it by replaying the lock."""
    sc = paper["fig5"]
    p = PhysicsParams(lock_time=0.08)
    worlds = _worlds(sc, 1, 0.05, params=p)
    zero = np.zeros((1, sc.n_arms, sc.max_joints))
    mask = np.zeros((1, sc.n_arms, sc.max_joints), dtype=bool)
    mask[0, 0, 1] = True
    for w in worlds:
        for _ in range(5):
            w.step(zero, planner_torque=True)
        w.lock_joints(mask)
        w.step(zero, planner_torque=True)
    assert (0, 1) in worlds[0]._copies[0].brakes  # still braking
    worlds.append(pickle.loads(pickle.dumps(worlds[0])))
    _same_world(worlds[0], worlds[2])
    for _ in range(4):
        for w in worlds:
            w.step(zero, planner_torque=True)
        _same_world(worlds[0], worlds[1])
        _same_world(worlds[0], worlds[2])
    assert not worlds[2]._copies[0].brakes and type(worlds[2]._copies[0].locks[(0, 1)]).__name__ == "GearJoint"
