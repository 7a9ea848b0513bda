"""How far the energy function rises along expert episodes, per task version.

    python tools/energy_rise.py                       # Carry, v2 and v3, 100 episodes from seed 10000
    python tools/energy_rise.py CarryJointFailure --versions 2 3 --episodes 30
    python tools/energy_rise.py Carry --versions 3 --planner-dt 0.0125   # the same with a finer RK4 step

The paper's claim (eq. 28; design doc eq. 13.10 with avoidance) is that the energy function
never rises with rigid grasps: ``H``, and ``H + U`` where the task has ``avoidance``.  Each
episode plays the expert (zero residual) in the virtual world and reads, after every control
step, :meth:`Planner.diagnostics`'s ``energy`` at the world's state (``H + U``; ``U`` is summed
in numpy over every pair of links, so a run of 100 episodes takes minutes).  The env's
``info["energy"]`` is ``H`` alone, without ``U``: its rises are printed beside, since under the
arms' potential ``H`` and ``H + U`` rise in different episodes.  An episode counts as rising when
some step's increase exceeds ``1e-9`` of the first step's energy function.  Also printed: the
largest closure error (``info["constraint_error"]``) and how many episodes reached the target.
"""

from __future__ import annotations

import argparse

import numpy as np

#: a step's rise, relative to the episode's first value, that counts
RISE = 1e-9


def energy_rise(task: str, version: int, episodes: int, seed: int, planner_dt: float | None = None) -> dict:
    """Per episode, the largest one-step rise of ``H + U`` and of ``H`` (the info's), relative to
    the first step's ``H + U``."""
    from vd_env import multi_arm_v0

    overrides = {} if planner_dt is None else {"planner_dt": planner_dt}
    env = multi_arm_v0.parallel_env(task=task, version=version, world="virtual", **overrides)
    world = env.core.world  # the virtual world: its planner and state are the episode's own
    relative, relative_h, closure, successes = [], [], 0.0, 0
    try:
        for k in range(episodes):
            _, infos = env.reset(seed=seed + k)
            energy = [float(world.planner.diagnostics(world.state).energy[0])]
            info_energy = [next(iter(infos.values()))["energy"]]
            success = False
            while env.agents:
                actions = {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
                _, _, _, _, infos = env.step(actions)
                info = next(iter(infos.values()))
                energy.append(float(world.planner.diagnostics(world.state).energy[0]))
                info_energy.append(info["energy"])
                closure = max(closure, info["constraint_error"])
                success = success or bool(info["success"])
            relative.append(float(np.diff(energy).max()) / energy[0])
            relative_h.append(float(np.diff(info_energy).max()) / energy[0])
            successes += success
    finally:
        env.close()
    rel, rel_h = np.array(relative), np.array(relative_h)
    return {"task": task, "version": version, "episodes": episodes, "rising": int((rel > RISE).sum()),
            "largest_relative": float(rel.max()), "median_relative": float(np.median(rel)),
            "rising_h": int((rel_h > RISE).sum()), "largest_relative_h": float(rel_h.max()),
            "closure_error": closure, "successes": successes}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", nargs="?", default="Carry")
    parser.add_argument("--versions", type=int, nargs="+", default=[2, 3])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=10000)
    parser.add_argument("--planner-dt", type=float, default=None, help="the RK4 step (s); the task's by default")
    args = parser.parse_args(argv)
    for version in args.versions:
        r = energy_rise(args.task, version, args.episodes, args.seed, args.planner_dt)
        print(f"{r['task']}-v{version}: the energy function rises in {r['rising']} of {r['episodes']} episodes, at "
              f"most {100 * r['largest_relative']:.3g}% of its initial value (the median episode's largest step "
              f"{100 * r['median_relative']:.2g}%); H alone (info['energy']) in {r['rising_h']}, at most "
              f"{100 * r['largest_relative_h']:.3g}%; closure error at most {r['closure_error']:.2g} m; "
              f"{r['successes']} of {r['episodes']} reach the target")


if __name__ == "__main__":
    main()
