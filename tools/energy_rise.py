"""How far the energy function rises along expert episodes, per task version.

    python tools/energy_rise.py                       # Carry, v2 and v3, 100 episodes from seed 10000
    python tools/energy_rise.py CarryJointFailure --versions 2 3 --episodes 30
    python tools/energy_rise.py Carry --versions 3 --planner-dt 0.0125   # the same with a finer RK4 step
    python tools/energy_rise.py Carry --versions 3 --no-tank    # v3's arms' term without its energy tank

The paper's claim (eq. 28; design doc eq. 13.10 with avoidance) is that the energy function
never rises with rigid grasps: ``H``, ``H + U`` where the task has ``avoidance``, and
``H + U + T`` where the arms' term in the self-motion has its energy tank ``T`` (v3, design doc
eqs. 13.15-13.18).  Each episode plays the expert (zero residual) in the virtual world and reads,
after every control step, :meth:`Planner.diagnostics`'s ``energy`` at the world's state (``U`` is
summed in numpy over every pair of links, so a run of 100 episodes takes minutes).  Printed
beside: the rises of ``H + U`` (what the tank paid for) and of the env's ``info["energy"]``,
which is ``H`` alone; the lowest the tank came to, as a share of its fill.  An episode counts as
rising when some step's increase exceeds ``1e-9`` of the first step's energy function.  Also
printed: the largest closure error (``info["constraint_error"]``) and how many episodes reached
the target.
"""

from __future__ import annotations

import argparse

import numpy as np

#: a step's rise, relative to the episode's first value, that counts
RISE = 1e-9


def energy_rise(task: str, version: int, episodes: int, seed: int, planner_dt: float | None = None,
                tank: bool = True) -> dict:
    """Per episode, the largest one-step rise of the energy function (relative to its first value)
    and of ``H + U`` and ``H`` (the info's; relative to the first ``H + U``); ``tank`` False drops
    the energy tank of the arms' term in the self-motion (``avoidance.energy_tank = None``)."""
    from vd_env import multi_arm_v0
    from vd_env.tasks.load import task_version_overrides

    overrides: dict = {} if planner_dt is None else {"planner_dt": planner_dt}
    avoidance = task_version_overrides(task, version).get("avoidance")
    if not tank and isinstance(avoidance, dict):
        overrides["avoidance"] = {**avoidance, "energy_tank": None}
    env = multi_arm_v0.parallel_env(task=task, version=version, world="virtual", **overrides)
    world = env.core.world  # the virtual world: its planner and state are the episode's own
    tanked = world.planner.energy_tank
    relative, relative_hu, relative_h, lowest, closure, successes = [], [], [], [], 0.0, 0
    try:
        for k in range(episodes):
            _, infos = env.reset(seed=seed + k)
            d = world.planner.diagnostics(world.state)
            energy, h_plus_u = [float(d.energy[0])], [float(d.paper_energy[0] + d.avoidance_energy[0])]
            info_energy = [next(iter(infos.values()))["energy"]]
            fill, low, success = energy[0] - h_plus_u[0], np.inf, False  # the tank at reset counts as its fill
            while env.agents:
                actions = {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
                _, _, _, _, infos = env.step(actions)
                info = next(iter(infos.values()))
                d = world.planner.diagnostics(world.state)
                energy.append(float(d.energy[0]))
                h_plus_u.append(float(d.paper_energy[0] + d.avoidance_energy[0]))
                info_energy.append(info["energy"])
                low = min(low, float(world.state.tank[0]))
                closure = max(closure, info["constraint_error"])
                success = success or bool(info["success"])
            relative.append(float(np.diff(energy).max()) / energy[0])
            relative_hu.append(float(np.diff(h_plus_u).max()) / h_plus_u[0])
            relative_h.append(float(np.diff(info_energy).max()) / h_plus_u[0])
            lowest.append(low / fill if tanked and fill > 0 else 1.0)
            successes += success
    finally:
        env.close()
    rel, rel_hu, rel_h = np.array(relative), np.array(relative_hu), np.array(relative_h)
    return {"task": task, "version": version, "episodes": episodes, "tank": tanked, "rising": int((rel > RISE).sum()),
            "largest_relative": float(rel.max()), "median_relative": float(np.median(rel)),
            "rising_hu": int((rel_hu > RISE).sum()), "largest_relative_hu": float(rel_hu.max()),
            "rising_h": int((rel_h > RISE).sum()), "largest_relative_h": float(rel_h.max()),
            "tank_lowest": float(min(lowest)), "tank_dry": int((np.array(lowest) <= 0.0).sum()),
            "closure_error": closure, "successes": successes}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", nargs="?", default="Carry")
    parser.add_argument("--versions", type=int, nargs="+", default=[2, 3])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=10000)
    parser.add_argument("--planner-dt", type=float, default=None, help="the RK4 step (s); the task's by default")
    parser.add_argument("--no-tank", action="store_true", help="drop the energy tank of v3's arms' term")
    args = parser.parse_args(argv)
    for version in args.versions:
        r = energy_rise(args.task, version, args.episodes, args.seed, args.planner_dt, tank=not args.no_tank)
        function = "H + U + T" if r["tank"] else "the energy function"
        tank = (f"; the tank came down to {100 * r['tank_lowest']:.3g}% of its fill, dry in {r['tank_dry']}"
                if r["tank"] else "")
        print(f"{r['task']}-v{version}: {function} rises in {r['rising']} of {r['episodes']} episodes, at "
              f"most {100 * r['largest_relative']:.3g}% of its initial value (the median episode's largest step "
              f"{100 * r['median_relative']:.2g}%); H + U in {r['rising_hu']}, at most "
              f"{100 * r['largest_relative_hu']:.3g}% of its initial value; H alone (info['energy']) in "
              f"{r['rising_h']}, at most "
              f"{100 * r['largest_relative_h']:.3g}%{tank}; closure error at most {r['closure_error']:.2g} m; "
              f"{r['successes']} of {r['episodes']} reach the target")


if __name__ == "__main__":
    main()
