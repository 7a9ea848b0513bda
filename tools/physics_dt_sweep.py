"""The expert in the pymunk world across physics steps: does anything depend on ``dt``?

    python tools/physics_dt_sweep.py --episodes 20 --out dt_sweep.md
    python tools/physics_dt_sweep.py --tasks CarryPhysics --dt 1/500,1/200 --iterations 20,10

For each task, each physics step ``dt`` and each count of solver iterations (default the task's
own; the task's other physical parameters kept), the
same seeded expert episodes (zero residual, seeds ``seed .. seed + episodes - 1``) are played
in the pymunk world and, once per seed, in the virtual world.  Per row: success rate, grasp
breaks (episodes with one / all break events), the median final position error, the largest
closed-chain error of any step, and the sim-to-sim gap: the largest task-point deviation from
the virtual world's path, as ``python -m baselines.evaluation TASK --gap`` measures it (worst
episode and median episode; only over the steps both episodes have, so an episode that
fails early shows a small gap), and the pymunk episodes' wall time a step (resets included): what
a coarser step or fewer iterations buy in speed, against what they cost in the gap.  Nothing
here should move with ``dt`` beyond the integration error; when the constraints' correction was
a fraction per step rather than a rate per second, the expert's grasps tore at 1e-4 and 2e-4 s.

``dt`` must divide the control period (0.05 s): 1/250 does not, so the coarsest step swept is
1/200 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from fractions import Fraction
from pathlib import Path

import numpy as np

from vd_env import multi_arm_v0
from vd_env.tasks import load_task
from vd_env.validation import whole_arg
from vd_env.worlds.pymunk import PhysicsParams

#: physics steps swept (s); each divides the 0.05 s control period
DTS: tuple[float, ...] = (1e-4, 2e-4, 5e-4, 1 / 1000, 1 / 500, 1 / 200)


def _episode(env, seed: int) -> dict:
    """One expert episode: its task-point path, outcome, grasp breaks and worst chain error."""
    env.reset(seed=seed)
    zero = {a: np.zeros(env.core.max_joints, np.float32) for a in env.possible_agents}
    path, chain, info = [env.core.snap.task_pose[0].copy()], 0.0, {}
    while env.agents:
        _, _, _, _, infos = env.step({a: zero[a] for a in env.agents})
        info = next(iter(infos.values()))
        path.append(env.core.snap.task_pose[0].copy())
        chain = max(chain, float(info["constraint_error"]))
    events = env.core.world.events[0] if env.core.world_name == "pymunk" else []
    return {"path": np.array(path), "success": bool(info["success"]), "position_error": float(info["position_error"]),
            "breaks": sum(e["kind"] == "break" for e in events), "chain": chain}


def _gap(virtual: np.ndarray, physics: np.ndarray) -> float:
    """The largest task-point position deviation (m) over the steps both paths have."""
    n = min(len(virtual), len(physics))
    d = virtual[:n, :2] - physics[:n, :2]
    return float(np.max(np.hypot(d[:, 0], d[:, 1])))


def sweep(task: str, dts, episodes: int, seed: int = 0, iterations=(None,)) -> list[dict]:
    """One row per solver iteration count (None: the task's) and ``dt`` for ``task`` (see the
    module docstring)."""
    spec = load_task(task)
    base = PhysicsParams.from_task(spec)
    env = multi_arm_v0.parallel_env(task=task, world="virtual")
    virtual = [_episode(env, seed + k)["path"] for k in range(episodes)]
    env.close()
    rows = []
    for dt, its in [(dt, its) for its in iterations for dt in dts]:
        params = dataclasses.replace(base, dt=dt, solver_iterations=base.solver_iterations if its is None else its)
        env = multi_arm_v0.parallel_env(task=task, world="pymunk", world_options={"params": params})
        _episode(env, seed + episodes)  # untimed: the first episode of a process loads the kernels
        start = time.perf_counter()
        eps = [_episode(env, seed + k) for k in range(episodes)]
        wall = time.perf_counter() - start
        env.close()
        gaps = [_gap(v, e["path"]) for v, e in zip(virtual, eps, strict=True)]
        steps = sum(len(e["path"]) - 1 for e in eps)
        rows.append({
            "task": task, "dt": dt, "iterations": params.solver_iterations, "episodes": episodes,
            "success": sum(e["success"] for e in eps) / episodes,
            "broken_episodes": sum(e["breaks"] > 0 for e in eps), "breaks": sum(e["breaks"] for e in eps),
            "final_error_median": float(np.median([e["position_error"] for e in eps])),
            "chain_max": max(e["chain"] for e in eps),
            "gap_max": max(gaps), "gap_median": float(np.median(gaps)), "wall_s": wall,
            "step_us": 1e6 * wall / max(steps, 1),
        })
        print(_line(rows[-1]), flush=True)
    return rows


def _dt_label(dt: float) -> str:
    """``1/500`` for a whole fraction of a second up to 1/1000, else ``2e-4``."""
    inverse = 1.0 / dt
    if abs(inverse - round(inverse)) < 1e-6 and inverse <= 1000:
        return f"1/{round(inverse)}"
    mantissa, exponent = f"{dt:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _line(r: dict) -> str:
    return (
        f"| {r['task']} | {_dt_label(r['dt'])} | {r['iterations']} | {100 * r['success']:.0f}% | "
        f"{r['broken_episodes']} / {r['breaks']} | "
        f"{100 * r['final_error_median']:.2f} | {1000 * r['chain_max']:.3f} | {1000 * r['gap_max']:.3f} | "
        f"{1000 * r['gap_median']:.3f} | {r['step_us']:.0f} |"
    )


def table(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    head = ("| task | dt (s) | solver iterations | success | grasp breaks (episodes / events) | "
            "final position error, median (cm) | "
            "max chain error (mm) | gap, worst episode (mm) | gap, median episode (mm) | us a step |\n"
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n")
    return head + "\n".join(_line(r) for r in rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python tools/physics_dt_sweep.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default="CarryPhysics,Carry,CarryJointFailure", help="comma-separated task names")
    parser.add_argument("--episodes", type=whole_arg("--episodes", minimum=1), default=20)
    parser.add_argument("--seed", type=whole_arg("--seed", minimum=0), default=0)
    parser.add_argument("--dt", default=None, help="comma-separated physics steps (s); default: " +
                        ", ".join(_dt_label(d) for d in DTS))
    parser.add_argument("--iterations", default=None,
                        help="comma-separated pymunk solver iteration counts; default: the task's own")
    parser.add_argument("--out", help="also write the Markdown table to this file")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    try:
        dts = DTS if args.dt is None else tuple(float(Fraction(x.strip())) for x in args.dt.split(","))  # "1/500"
    except (ValueError, ZeroDivisionError):
        parser.error(f"--dt: expected numbers or fractions such as 1e-4,1/500, got {args.dt!r}")
    if not all(d > 0 for d in dts):
        parser.error("--dt: every step must be a positive number of seconds")
    try:
        iterations = (None,) if args.iterations is None else tuple(int(x) for x in args.iterations.split(","))
    except ValueError:
        parser.error(f"--iterations: expected whole numbers such as 20,10, got {args.iterations!r}")
    if not all(i is None or 1 <= i <= 1000 for i in iterations):
        parser.error(f"--iterations: every count must be from 1 to 1000, got {args.iterations!r}")
    rows = []
    for task in args.tasks.split(","):
        rows += sweep(task, dts, args.episodes, args.seed, iterations)
    text = table(rows)
    print(text)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
