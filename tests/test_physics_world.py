"""PymunkWorld: the planner's plan in pymunk contact physics (vd_env.worlds.pymunk)."""

from __future__ import annotations

import numpy as np
import pytest

from vd_env import scenario_from_dict
from vd_env.worlds import VirtualWorld, WorldSnapshot
from vd_env.worlds.base import World
from vd_env.worlds.pymunk import GRASP_TYPES, PhysicsParams, PymunkWorld

T = 0.05  # control period (s)


def _zero(sc, batch=1):
    return np.zeros((batch, sc.n_arms, sc.max_joints))


def _initial(world):
    return world.planner.initial_state(world.batch_size)


def _reset(world, index, init=None):
    init = _initial(world) if init is None else init
    index = np.atleast_1d(index)
    world.reset(index, task_pose=init.task_pose[index], q=init.q[index], target=init.target[index],
                active=init.active[index], rng=np.random.default_rng(0))


def _pull_scenario(contact="rigid"):
    """One 3-link arm holding the box by its left face; stiff, light task point so that the
    plan follows a slowly applied load quasi-statically."""
    return scenario_from_dict({
        "name": "pull", "task_point": {"pose": [0, 0, 0], "target": [0, 0, 0], "inertia": [1, 1, 1]},
        "object": {"size": [0.2, 0.2]},
        "arms": [{"base": [-0.6, -0.3, 0], "links": [0.4, 0.4, 0.3], "contact": contact, "grasp": [-0.1, 0, 0],
                  "q_guess": [1.0, -1.5, 0.5], "K": [1000, 1000, 1000]}],
    })


def _squeeze_scenario():
    """Two 2-link arms pressing on the box's left and right faces from below."""
    return scenario_from_dict({
        "name": "squeeze", "task_point": {"pose": [0, 0, 0], "target": [0, 0, 0], "inertia": [5, 5, 5]},
        "object": {"size": [0.2, 0.2]},
        "arms": [
            {"base": [-0.5, -0.4, 0], "links": [0.4, 0.4], "contact": "point", "grasp": [-0.1, 0, 0],
             "q_guess": [1.5, -1.5], "B": [5, 5]},
            {"base": [0.5, -0.4, 0], "links": [0.4, 0.4], "contact": "point", "grasp": [0.1, 0, np.pi],
             "q_guess": [1.6, 1.5], "B": [5, 5]},
        ],
    })


# ----------------------------------------------------------------------------- parameters
@pytest.mark.parametrize("field, value", [
    ("link_density", 0.0), ("link_width", -0.01), ("object_mass", float("nan")), ("object_friction", -0.1),
    ("grip_strength", 0), ("grip_torque", -1.0), ("torque_limit", (5.0, -1.0)), ("torque_limit", "big"),
    ("joint_limits", (1.0, -1.0)), ("gravity", (0.0, 1.0, 2.0)), ("dt", 0.0), ("dt", 0.1),
    ("solver_iterations", 0), ("constraint_correction_rate", 0.0), ("constraint_correction_rate", 701.0),
    ("constraint_correction_rate", "fast"), ("tracking_frequency", -5.0),
    ("tracking_damping", -1.0), ("joint_damping", -0.1), ("squeeze", -3.0), ("slip_tolerance", 0.0),
    ("feedforward", "yes"), ("lock_time", -0.01), ("lock_time", 2.0),
])
def test_params_reject_bad_values_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PhysicsParams(**{field: value})


def test_params_defaults_and_derived():
    p = PhysicsParams()
    assert p.gravity_vector == (0.0, 0.0)
    assert p.grip_torque_limit == pytest.approx(0.1 * p.grip_strength)
    assert p.box_moment((0.2, 0.2)) == pytest.approx(p.object_mass * 0.08 / 12)
    assert p.torque_limits(4) == (p.torque_limit,) * 4
    with pytest.raises(ValueError, match="torque_limit"):
        PhysicsParams(torque_limit=(1.0, 2.0)).torque_limits(4)


def test_constructor_checks(paper):
    sc = paper["fig5"]
    with pytest.raises(ValueError, match="params.dt"):
        PymunkWorld(sc, 1, 0.05, params=PhysicsParams(dt=0.003))
    with pytest.raises(ValueError, match="grasp_types"):
        PymunkWorld(sc, 1, T, grasp_types=["rigid", "glue", None])
    with pytest.raises(ValueError, match="grasp_types"):
        PymunkWorld(sc, 1, T, grasp_types=["relative", None, None])   # fig5 has no relative motion
    with pytest.raises(ValueError, match="grasp_types"):
        PymunkWorld(paper["fig6c"], 1, T, grasp_types=[None, None, "rigid"])
    assert GRASP_TYPES == ("rigid", "point", "relative", "friction")


# ----------------------------------------------------------------------------- interface
def test_implements_the_world_interface(paper):
    sc = paper["fig5"]
    w = PymunkWorld(sc, 2, T)
    assert isinstance(w, World) and w.name == "pymunk"
    s = w.snapshot()
    assert isinstance(s, WorldSnapshot)
    B, n, M = 2, sc.n_arms, sc.max_joints
    shapes = {"t": (B,), "task_pose": (B, 3), "task_vel": (B, 3), "target": (B, 3), "q": (B, n, M), "qd": (B, n, M),
              "active": (B, n, M), "lam": (B, n, 3), "tau": (B, n, M), "end_pose": (B, n, 3), "pose_error": (B, 3),
              "constraint_error": (B,), "energy": (B,), "grasp_ok": (B, n), "grip_load": (B, n), "failed": (B,)}
    for name, shape in shapes.items():
        assert getattr(s, name).shape == shape, name
    # at reset the measured state is the scenario's initial state, at rest
    init = _initial(w)
    np.testing.assert_allclose(s.q, init.q, atol=1e-12)
    np.testing.assert_allclose(s.task_pose, init.task_pose, atol=1e-12)
    assert np.all(s.qd == 0) and np.all(s.grasp_ok) and not np.any(s.failed)
    assert np.all(s.constraint_error < 1e-9)
    # the snapshot agrees with the virtual world's at the same state
    v = VirtualWorld(sc, 2, T, planner_dt=sc.dt).snapshot()
    for name in ("lam", "tau", "end_pose", "pose_error", "energy"):
        np.testing.assert_allclose(getattr(s, name), getattr(v, name), atol=1e-9, err_msg=name)
    w.step(_zero(sc, 2), planner_torque=True)
    assert np.all(w.snapshot().t == pytest.approx(T))
    with pytest.raises(ValueError):
        w.step(np.full((2, n, M), np.nan), planner_torque=True)
    w.close()


# ----------------------------------------------------------------------------- determinism
def test_determinism_fresh_space_per_reset(paper):
    sc = paper["fig6c"]
    rng = np.random.default_rng(3)
    torques = rng.uniform(-1.0, 1.0, (30, 2, sc.n_arms, sc.max_joints))

    def run(world):
        out = []
        for u in torques:
            world.step(u, planner_torque=True)
            out.append(world.snapshot())
        return out

    w = PymunkWorld(sc, 2, T)
    space_before = w.spaces()[1]
    first = run(w)
    _reset(w, np.array([0, 1]))
    assert w.spaces()[1] is not space_before          # a fresh space per reset
    second = run(w)
    fresh = run(PymunkWorld(sc, 2, T))                 # a brand-new world
    for a, b, c in zip(first, second, fresh, strict=True):
        for name in ("q", "qd", "task_pose", "task_vel", "lam", "tau", "grip_load", "energy"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-9, err_msg=name)
            np.testing.assert_allclose(getattr(a, name), getattr(c, name), rtol=0, atol=1e-9, err_msg=name)
    # copies are independent: resetting copy 1 mid-run leaves copy 0 alone
    w = PymunkWorld(sc, 2, T)
    for k, u in enumerate(torques):
        if k == 10:
            _reset(w, 1)
        w.step(u, planner_torque=True)
    np.testing.assert_allclose(w.snapshot().q[0], first[-1].q[0], atol=1e-9)


# ----------------------------------------------------------------------------- robustness
def test_random_torques_do_not_explode(paper):
    sc = paper["fig5"]
    p = PhysicsParams()
    w = PymunkWorld(sc, 1, T, params=p)
    rng = np.random.default_rng(0)
    limit = np.array(p.torque_limits(sc.max_joints))
    worst_qd = worst_v = 0.0
    for _ in range(2000):
        w.step(rng.uniform(-1.0, 1.0, (1, sc.n_arms, sc.max_joints)) * limit, planner_torque=False)
        s = w.snapshot()
        assert np.all(np.isfinite(s.q)) and np.all(np.isfinite(s.qd))
        assert np.all(np.isfinite(s.task_pose)) and np.all(np.isfinite(s.task_vel))
        worst_qd = max(worst_qd, float(np.abs(s.qd).max()))
        worst_v = max(worst_v, float(np.abs(s.task_vel).max()))
    assert np.all(np.isfinite(w.applied_torque)) and np.all(np.abs(w.applied_torque) <= limit + 1e-9)
    assert worst_qd < 400.0, worst_qd      # rad/s: bounded by torque limits and joint damping
    assert worst_v < 100.0, worst_v        # m/s, rad/s: what the arms can throw it at
    # random torques of this size tear the grasps: recorded as events, copy failed
    assert s.failed[0] and w.events[0] and {e["kind"] for e in w.events[0]} <= {"break", "slip", "lost"}


# ----------------------------------------------------------------------------- grasps
@pytest.mark.parametrize("contact, load", [("rigid", "force"), ("rigid", "moment"), ("point", "force")])
def test_grasp_breaks_past_its_strength_and_not_before(contact, load):
    sc = _pull_scenario(contact)
    p = PhysicsParams(grip_strength=20.0)
    period = p.dt  # replan every physics step: the load is then quasi-static
    strength = p.grip_strength if load == "force" else p.grip_torque_limit
    ramp = int(round(1.0 / period))
    for frac, breaks in ((0.95, False), (1.05, True)):
        w = PymunkWorld(sc, 1, period, params=p, planner_dt=period)
        peak = 0.0
        for k in range(int(round(1.5 / period))):
            value = frac * strength * min(1.0, k / ramp)
            # along the line through the grasp and the centre (no moment), or a pure moment
            w.external_wrench[0] = (value, 0.0, 0.0) if load == "force" else (0.0, 0.0, value)
            w.step(_zero(sc), planner_torque=True)
            s = w.snapshot()
            peak = max(peak, float(s.grip_load[0, 0]))
        if breaks:
            assert not s.grasp_ok[0, 0] and s.failed[0]
            ev = [e for e in w.events[0] if e["kind"] == "break"]
            assert len(ev) == 1 and ev[0]["arm"] == 0 and ev[0]["load"] > 1.0
            assert 0.9 < ev[0]["t"] < 1.0          # while the load crossed the strength
            assert s.grip_load[0, 0] == 0.0
        else:
            assert s.grasp_ok[0, 0] and not s.failed[0] and w.events[0] == []
            assert 0.9 < peak < 1.0


def test_friction_grasp_holds_only_while_squeezing():
    sc = _squeeze_scenario()
    results = {}
    for squeeze in (0.0, 15.0):
        p = PhysicsParams(gravity=(0.0, -9.81), squeeze=squeeze)
        w = PymunkWorld(sc, 1, T, params=p, grasp_types=["friction", "friction"])
        for _ in range(40):                       # 2 s
            w.step(_zero(sc), planner_torque=True)
        results[squeeze] = (w.snapshot(), w.events[0])
    held, _ = results[15.0]
    assert np.all(held.grasp_ok) and not held.failed[0]
    assert abs(held.task_pose[0, 1]) < 0.01       # the 1 kg box stays up, within 1 cm
    assert np.all((held.grip_load > 0.2) & (held.grip_load < 1.0))   # inside the friction cone
    dropped, events = results[0.0]
    assert not np.any(dropped.grasp_ok) and dropped.failed[0]
    assert dropped.task_pose[0, 1] < -0.5         # it fell
    assert {e["kind"] for e in events} >= {"slip"}


def test_relative_grasp_slides_on_the_face(paper):
    sc = paper["fig6c"]
    w = PymunkWorld(sc, 1, T)
    for _ in range(60):                           # the relative motion lasts 2 s
        w.step(_zero(sc), planner_torque=True)
    s = w.snapshot()
    cp = w._copies[0]
    tip = cp.obj.world_to_local(cp.arm_links[2][-1].local_to_world((0.5 * sc.arms[2].links[-1], 0.0)))
    assert tip.x == pytest.approx(0.1, abs=1e-3)  # slid from x = -0.1 to 0.1 ...
    assert tip.y == pytest.approx(0.1, abs=1e-4)  # ... along the top face
    assert np.all(s.grasp_ok) and s.constraint_error[0] < 1e-4


@pytest.mark.parametrize("lock_time", [0.0, 0.02, 0.08])
def test_locked_joint_is_physically_locked(paper, lock_time):
    """A joint failing while it moves is stopped by its brake at constant deceleration over
    ``lock_time`` (over two control periods at 0.08 s), then held by a gear where it stopped:
    pymunk moves the bodies with each substep's speed before its solve, so the joint turns
    ``qd dt (n + 1) / 2`` in the ``n`` substeps of the brake; at 0 a gear holds it at once."""
    sc = paper["fig5"]
    w = PymunkWorld(sc, 1, T, params=PhysicsParams(lock_time=lock_time))
    for _ in range(5):
        w.step(_zero(sc), planner_torque=True)
    qd = w.snapshot().qd[0, 1, 2]
    mask = np.zeros((1, sc.n_arms, sc.max_joints), dtype=bool)
    mask[0, 1, 2] = True
    w.lock_joints(mask)
    q_lock = w.snapshot().q[0, 1, 2]
    assert abs(qd) > 0.05  # it was moving
    for _ in range(40):
        w.step(_zero(sc), planner_torque=True)
    s = w.snapshot()
    n = round(lock_time / w.dt)
    assert s.active[0, 1, 2] == 0 and s.qd[0, 1, 2] == 0
    assert s.q[0, 1, 2] - q_lock == pytest.approx(qd * w.dt * (n + 1) / 2 if n else 0.0, abs=1e-7)
    cp = w._copies[0]
    assert not cp.brakes and type(cp.locks[(1, 2)]).__name__ == "GearJoint"
    assert w.applied_torque[0, 1, 2] == 0
    assert np.all(s.grasp_ok) and not s.failed[0]


# ----------------------------------------------------------------------------- sim to sim
def test_expert_follows_the_virtual_world_on_fig5(paper):
    sc = paper["fig5"]
    w = PymunkWorld(sc, 1, T)
    v = VirtualWorld(sc, 1, T, planner_dt=sc.dt)
    zero = _zero(sc)
    deviation = 0.0
    for _ in range(int(round(sc.duration / T))):  # 10 s
        w.step(zero, planner_torque=True)
        v.step(zero, planner_torque=True)
        a, b = w.snapshot(), v.snapshot()
        deviation = max(deviation, float(np.hypot(*(a.task_pose[0, :2] - b.task_pose[0, :2]))))
        assert np.all(a.grasp_ok) and not a.failed[0]
    print(f"max task-point deviation from the virtual world: {deviation * 1e3:.3f} mm")
    assert deviation < 2e-3                       # measured 0.03 mm at dt = 1/500 (goal: 1 cm)
    assert np.hypot(*a.pose_error[0, :2]) < 0.02  # the object reached the target
    assert abs(a.pose_error[0, 2]) < 0.01
    assert np.all(a.grip_load < 0.1)
