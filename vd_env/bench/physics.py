"""How fast :class:`~vd_env.worlds.pymunk.PymunkWorld` runs, against a bare pymunk loop
(the ``physics`` suite of ``vd-env bench``).

An *env-style step* is one
control period of one copy: ``world.step(torque)`` followed by ``world.snapshot()``, as an
environment does.  The bare loop steps the very same pymunk space (same bodies, joints,
grasps and substeps) with no planner, no controller and no sensing: the floor that the
physics alone costs.  Speed is measured, never asserted in tests.
"""

from __future__ import annotations

import numpy as np

from ..resources import config_path
from ..scenario import load_scenario
from ..worlds.pymunk import PhysicsParams, PymunkWorld
from .timing import best_rate


def bench_physics(n_steps: int = 400, *, control_period: float = 0.05, params: PhysicsParams | None = None,
                  scenario: str = "paper_fig5", repeats: int = 3) -> dict:
    """Env-style control steps per second of PymunkWorld (batch 1, the expert: zero
    residual torque, ``planner_torque=True``) and of a bare pymunk loop over the same space.

    Args:
        n_steps: control steps per timing run (each run restarts the episode).
        control_period: seconds per control step.
        params: physics parameters (default :class:`PhysicsParams`).
        scenario: config name or path.
        repeats: best of this many runs.

    Returns:
        dict with ``world_steps_per_s``, ``bare_steps_per_s``, ``ratio`` (world / bare),
        ``substeps`` per control step, ``dt``, ``realtime_factor`` (simulated seconds per
        wall second, world) and the settings.
    """
    params = PhysicsParams() if params is None else params
    sc = load_scenario(config_path(scenario))
    world = PymunkWorld(sc, 1, control_period, params=params)
    init = world.planner.initial_state(1)
    zero = np.zeros((1, sc.n_arms, sc.max_joints))

    def restart():
        world.reset(np.array([0]), task_pose=init.task_pose, q=init.q, target=init.target, active=init.active,
                    rng=np.random.default_rng(0))

    def run_world(n):
        restart()
        for _ in range(n):
            world.step(zero, planner_torque=True)
            world.snapshot()

    def run_bare(n):
        restart()
        space, dt, S = world.spaces()[0], world.dt, world.substeps
        for _ in range(n):
            for _ in range(S):
                space.step(dt)

    run_world(5)  # compile and warm caches
    world_rate = best_rate(lambda: run_world(n_steps) or n_steps, 0.0, repeats)
    bare_rate = best_rate(lambda: run_bare(n_steps) or n_steps, 0.0, repeats)
    world.close()
    return {
        "scenario": sc.name,
        "control_period": control_period,
        "dt": world.dt,
        "substeps": world.substeps,
        "planner_steps": world.planner_steps,
        "n_steps": n_steps,
        "world_steps_per_s": world_rate,
        "bare_steps_per_s": bare_rate,
        "ratio": world_rate / bare_rate,
        "realtime_factor": world_rate * control_period,
    }


def run_physics_bench(*, seconds: float = 1.0, quick: bool = False, log=print) -> dict:
    """The ``physics`` suite of ``vd-env bench``: the world against a bare pymunk loop over
    the same bodies, and the whole PettingZoo env on ``CarryPhysics`` with the expert."""
    from .env import parallel_env_rate

    n_steps = 50 if quick else 400
    world = bench_physics(n_steps, repeats=1 if quick else 3)
    env_rate = parallel_env_rate("CarryPhysics", seconds=min(seconds, 0.2) if quick else seconds)
    log("physics speed, paper Fig. 5 in pymunk (batch 1, control period 0.05 s, expert)")
    log(
        f"  world step + snapshot: {world['world_steps_per_s']:>10,.0f} /s   bare pymunk loop: "
        f"{world['bare_steps_per_s']:>10,.0f} /s   ratio {world['ratio']:.2f}   "
        f"({world['substeps']} substeps of {world['dt']:.4g} s)"
    )
    log(f"  PettingZoo env, CarryPhysics: {env_rate:>10,.0f} env-steps/s")
    return {"physics": {**world, "env_steps_per_s_carry_physics": env_rate}}


def markdown(results: dict) -> str:
    p = results.get("physics")
    if not p:
        return ""
    return (
        "\n".join(
            [
                "| physics (pymunk, 0.05 s control period) | steps/s |",
                "|---|---:|",
                f"| PettingZoo env, CarryPhysics, expert | {p['env_steps_per_s_carry_physics']:,.0f} |",
                f"| PymunkWorld step + snapshot ({p['substeps']} substeps of {p['dt']:.4g} s) "
                f"| {p['world_steps_per_s']:,.0f} |",
                f"| bare pymunk loop, same bodies and substeps | {p['bare_steps_per_s']:,.0f} |",
                f"| ratio world / bare | {p['ratio']:.2f} |",
            ]
        )
        + "\n"
    )
