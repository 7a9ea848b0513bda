"""The pymunk world at other physics steps: its constraint correction is a rate per second,
so a finer ``dt`` changes the integration error and nothing else (``tools/physics_dt_sweep.py``
sweeps 1e-4 to 1/200 s over whole episodes)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vd_env import multi_arm_v0
from vd_env.tasks import load_task
from vd_env.worlds.pymunk import PhysicsParams


def test_constraint_correction_is_a_rate_per_second():
    """pymunk's error_bias (the error left after 1 s) is the same at every dt and a normal
    float: as a fraction per step it was ``0.8 ** (1 / dt)``, 0 below dt = 3e-4 s, which
    pymunk takes as a full correction in every step."""
    default = PhysicsParams()
    assert 1.0 - default.error_bias ** default.dt == pytest.approx(0.2)  # 20 % per step at 1/500 s, as before
    for dt in (1e-4, 2e-4, 1 / 200):
        p = PhysicsParams(dt=dt)
        assert p.error_bias == default.error_bias and p.error_bias > 1e-300
        assert 1.0 - p.error_bias ** dt == pytest.approx(-math.expm1(-p.constraint_correction_rate * dt))


def test_every_constraint_corrects_at_the_rate():
    env = multi_arm_v0.parallel_env(task="CarryJointFailure", world="pymunk",
                                    world_options={"params": PhysicsParams(dt=1e-4)})
    env.reset(seed=0)
    space = env.core.world.spaces()[0]
    assert space.constraints and all(c.error_bias == PhysicsParams().error_bias for c in space.constraints)


@pytest.mark.parametrize("seed", [0, 2])
def test_the_expert_keeps_its_grasps_at_dt_1e_4(seed):
    """At dt = 1e-4 s the expert's welds used to break within 1-9 control steps (3 seeds of 3);
    now 30 steps (1.5 s, the fast part of the motion) hold every grasp, the chain shut."""
    params = dataclasses.replace(PhysicsParams.from_task(load_task("CarryPhysics")), dt=1e-4)
    env = multi_arm_v0.parallel_env(task="CarryPhysics", max_cycles=30, world_options={"params": params})
    env.reset(seed=seed)
    worst = 0.0
    while env.agents:
        _, _, _, _, infos = env.step({a: np.zeros(4, np.float32) for a in env.agents})
        worst = max(worst, infos["arm_0"]["constraint_error"])
    assert env.core.steps[0] == 30 and not infos["arm_0"]["failed"]
    assert env.core.world.events[0] == []
    assert all(infos[a]["grasp_ok"] for a in infos)
    assert worst < 1e-4


def _through_the_lock(seed: int, **params) -> tuple[float, list, dict]:
    """CarryJointFailure's expert in pymunk up to two periods after its joint fails: the peak
    grip load of those periods, the world's events and the last infos."""
    p = PhysicsParams(**params)
    env = multi_arm_v0.parallel_env(task="CarryJointFailure", world="pymunk", world_options={"params": p})
    env.reset(seed=seed)
    lock = int(env.core.failure_step[0])
    peak = 0.0
    for k in range(lock + 2):
        if not env.agents:  # a grasp broke
            break
        _, _, _, _, infos = env.step({a: np.zeros(4, np.float32) for a in env.agents})
        if k >= lock:
            peak = max(peak, float(env.core.snap.grip_load.max()))
    return peak, env.core.world.events[0], infos["arm_0"]


def test_a_failing_joint_loads_the_grasps_alike_at_every_dt():
    """Seed 1 locks arm 0's last joint at 1.95 s while it turns.  Stopped within one physics
    step (lock_time 0) the impact's load is impulse / dt: the weld broke at 1/500 (1.2 of its
    grip) and at 1e-4 s (21); stopped by the brake over 20 ms it is 0.46 and 0.56."""
    fine, events, info = _through_the_lock(1, dt=1e-4)
    assert events == [] and info["grasp_ok"]
    default, events, info = _through_the_lock(1)
    assert events == [] and info["grasp_ok"]
    assert fine < 0.8 and default < 0.8 and fine / default < 1.5
    assert _through_the_lock(1, lock_time=0.0)[1][0]["arm"] == 0  # the impact: arm 0's weld breaks
