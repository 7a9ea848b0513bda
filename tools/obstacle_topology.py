"""Which seeded episodes of an obstacle task can be done at all (design doc §13, eq. 13.13).

For each episode the expert is rolled out in the virtual world with the post absent; the post's
winding number about the loop of every pair of arms is compared at the start and at the end of
that plan.  Where an entry changes, the arms must pass through the post to reach the planner's
target posture: no collision-free motion does it, whatever the virtual forces.

    python tools/obstacle_topology.py CarryObstacle --seed 10000 --episodes 100 --version 1

(v1: 98 of 100 blocked; v2 draws only passable posts, so none.)
"""

from __future__ import annotations

import argparse

import numpy as np

from vd_env import multi_arm_v0
from vd_env.tasks.episodes import arm_loop_windings


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task", help="a task with a physics.obstacle (CarryObstacle)")
    parser.add_argument("--seed", type=int, default=10000)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--version", type=int, default=None, help="the task version (default: the latest)")
    parser.add_argument("--list", action="store_true", help="print each episode's windings")
    args = parser.parse_args(argv)
    env = multi_arm_v0.parallel_env(task=args.task, world="virtual", version=args.version)
    core = env.core
    M = core.max_joints
    open_seeds = []
    for k in range(args.episodes):
        seed = args.seed + k
        env.reset(seed=seed)
        posts = [poly.mean(axis=0) for poly in core.episodes[0].obstacles]
        if not posts:
            parser.error(f"{args.task}: its episodes have no obstacle")
        start = [arm_loop_windings(core.scenario, core.world.state.q[0], core.world.state.task_pose[0], c)
                 for c in posts]
        while env.agents:
            env.step({a: np.zeros(M, np.float32) for a in env.agents})
        end = [arm_loop_windings(core.scenario, core.world.state.q[0], core.world.state.task_pose[0], c)
               for c in posts]
        passable = start == end
        if passable:
            open_seeds.append(seed)
        if args.list:
            print(seed, "start", start, "end", end, "passable" if passable else "blocked", flush=True)
    n = args.episodes
    print(f"{args.task}, seeds {args.seed}..{args.seed + n - 1}: {n - len(open_seeds)} of {n} blocked "
          f"(a post changes its loop of two arms); passable: {' '.join(map(str, open_seeds)) or 'none'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
