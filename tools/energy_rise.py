"""How far the energy function rises along expert episodes, per task version.

    python tools/energy_rise.py                       # Carry, v2 and v3, 100 episodes from seed 10000
    python tools/energy_rise.py CarryJointFailure --versions 2 3 --episodes 30

The paper's claim (eq. 28; design doc eq. 13.10 with avoidance) is that ``H`` (``H + U``)
never rises with rigid grasps.  Each episode plays the expert (zero residual) in the virtual
world and reads ``info["energy"]`` at every control step; an episode counts as rising when some
step's increase exceeds ``1e-9`` of its initial value.  Also printed: the largest closure error
(``info["constraint_error"]``) and how many episodes reached the target.
"""

from __future__ import annotations

import argparse

import numpy as np


def energy_rise(task: str, version: int, episodes: int, seed: int) -> dict:
    """The energy's largest rise per episode (absolute and relative to the first step's value)."""
    from vd_env import multi_arm_v0

    env = multi_arm_v0.parallel_env(task=task, version=version, world="virtual")
    largest, relative, closure, successes = [], [], 0.0, 0
    try:
        for k in range(episodes):
            _, infos = env.reset(seed=seed + k)
            energy = [next(iter(infos.values()))["energy"]]
            success = False
            while env.agents:
                actions = {a: np.zeros(env.action_space(a).shape, np.float32) for a in env.agents}
                _, _, _, _, infos = env.step(actions)
                info = next(iter(infos.values()))
                energy.append(info["energy"])
                closure = max(closure, info["constraint_error"])
                success = success or bool(info["success"])
            rise = float(np.diff(energy).max())
            largest.append(rise)
            relative.append(rise / energy[0])
            successes += success
    finally:
        env.close()
    relative_arr = np.array(relative)
    return {"task": task, "version": version, "episodes": episodes, "rising": int((relative_arr > 1e-9).sum()),
            "largest_rise": max(largest), "largest_relative": float(relative_arr.max()),
            "median_relative": float(np.median(relative_arr)), "closure_error": closure, "successes": successes}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", nargs="?", default="Carry")
    parser.add_argument("--versions", type=int, nargs="+", default=[2, 3])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=10000)
    args = parser.parse_args(argv)
    for version in args.versions:
        r = energy_rise(args.task, version, args.episodes, args.seed)
        print(f"{r['task']}-v{version}: the energy rises in {r['rising']} of {r['episodes']} episodes, at most "
              f"{r['largest_rise']:.3g} ({100 * r['largest_relative']:.3g}% of its initial value; the median "
              f"episode's largest step {100 * r['median_relative']:.2g}%); closure error at most "
              f"{r['closure_error']:.2g} m; {r['successes']} of {r['episodes']} reach the target")


if __name__ == "__main__":
    main()
