"""``vd-env bench``: how fast the planner steps, and how accurate it is against its step size.

Speed is measured here, never asserted in tests.  Every figure is scenario-steps per second
of wall time (one RK4 step of one copy = one scenario-step), after compilation, best of a
few repeats.
"""

from __future__ import annotations

import os
import platform
from collections.abc import Callable

import numpy as np

from ..planner import Planner
from ..planner.rollout import simulate
from ..resources import config_path
from ..scenario import load_scenario
from ..scenario.generators import ring_scenario
from .timing import best_rate

#: The sweeps of a full run (``--quick`` keeps batches 1, 64, 1024 and arms 2, 3, 6, 12); the
#: charts of docs/speed.md are drawn from them (tools/bench_charts.py).
BATCHES = (1, 4, 16, 64, 256, 1024, 4096)
ARMS = (2, 3, 4, 6, 8, 10, 12)


def steps_per_second(planner: Planner, batch: int, steps_per_call: int, seconds: float, repeats: int = 3) -> float:
    """Best-of-``repeats`` scenario-steps/s for ``batch`` copies advanced ``steps_per_call`` at a time."""
    state = planner.initial_state(batch)
    planner.step(state, 1)  # compile / warm caches

    def step() -> int:
        nonlocal state
        planner.step(state, steps_per_call)
        if not np.all(np.isfinite(state.task_pose)):  # a long timing run must stay sane
            state = planner.initial_state(batch)
        return steps_per_call * batch

    return best_rate(step, seconds / repeats, repeats)


def _accuracy(sc, dt: float, reference) -> dict:
    traj = simulate(sc, dt=dt)
    every = int(round(dt / 0.001))
    ref_pose = reference.task_pose[::every]
    n = min(len(ref_pose), len(traj.task_pose))
    return {
        "dt": dt,
        "max_task_pose_deviation": float(np.max(np.abs(traj.task_pose[:n] - ref_pose[:n]))),
        "worst_constraint_error": float(np.max(traj.constraint_error)),
        "final_position_error": float(np.hypot(*traj.pose_error[-1, :2])),
    }


def run_planner_bench(*, seconds: float = 1.0, quick: bool = False, log: Callable[[str], None] = print) -> dict:
    """Time the planner and measure its accuracy against dt; returns everything as a JSON-ready dict."""
    if quick:
        seconds = min(seconds, 0.2)
    batches = (1, 64, 1024) if quick else BATCHES
    paper = load_scenario(config_path("paper_fig5"))
    results: dict = {
        "machine": {
            "cpus": os.cpu_count(),
            "numba_threads": _numba_threads(),
            "python": platform.python_version(),
            "processor": platform.processor() or platform.machine(),
        },
        "seconds_per_figure": seconds,
        "paper_3x4": [],
        "arms": [],
        "accuracy": [],
    }
    log("planner speed, paper Fig. 5 (3 arms x 4 joints), scenario-steps/s")
    planner = Planner(paper)
    for batch in batches:
        row = {
            "batch": batch,
            "steps_per_s_1_per_call": steps_per_second(planner, batch, 1, seconds),
            "steps_per_s_50_per_call": steps_per_second(planner, batch, 50, seconds),
        }
        results["paper_3x4"].append(row)
        log(
            f"  batch {batch:5d}: {row['steps_per_s_1_per_call']:>12,.0f} (1 step/call)  "
            f"{row['steps_per_s_50_per_call']:>12,.0f} (50 steps/call)"
        )
    log("cost against arms (ring scenarios, 4 joints each, 50 steps/call)")
    for n_arms in (2, 3, 6, 12) if quick else ARMS:
        planner = Planner(ring_scenario(n_arms))
        for batch in (1, 1024):
            rate = steps_per_second(planner, batch, 50, seconds)
            row = {
                "arms": n_arms,
                "batch": batch,
                "steps_per_s": rate,
                "us_per_step": 1e6 / rate,
                "us_per_arm_step": 1e6 / rate / n_arms,
            }
            results["arms"].append(row)
            log(
                f"  {n_arms:2d} arms batch {batch:5d}: {rate:>12,.0f} steps/s  {row['us_per_step']:8.3f} us/step  "
                f"{row['us_per_arm_step']:8.3f} us/arm-step"
            )
    log("accuracy against dt, paper Fig. 5 over 10 s, against RK4 at dt = 0.001")
    reference = simulate(paper, dt=0.001)
    for dt in ((0.05, 0.01) if quick else (0.05, 0.02, 0.01, 0.005)):
        row = _accuracy(paper, dt, reference)
        results["accuracy"].append(row)
        log(
            f"  dt {dt:5.3f}: max |task pose - reference| {row['max_task_pose_deviation']:.2e}, "
            f"worst chain error {row['worst_constraint_error']:.1e} m, final error {row['final_position_error']:.2e} m"
        )
    return results


def _numba_threads() -> int:
    import numba

    return int(numba.get_num_threads())


def markdown(results: dict) -> str:
    """The bench results as the tables of docs/speed.md."""
    lines = ["| batch | steps/s, 1 step per call | steps/s, 50 steps per call |", "|---:|---:|---:|"]
    for r in results["paper_3x4"]:
        lines.append(f"| {r['batch']} | {r['steps_per_s_1_per_call']:,.0f} | {r['steps_per_s_50_per_call']:,.0f} |")
    lines += ["", "| arms | batch | steps/s | us per step | us per arm-step |", "|---:|---:|---:|---:|---:|"]
    for r in results["arms"]:
        lines.append(
            f"| {r['arms']} | {r['batch']} | {r['steps_per_s']:,.0f} | {r['us_per_step']:.3f} "
            f"| {r['us_per_arm_step']:.3f} |"
        )
    lines += [
        "",
        "| dt | max deviation from dt=0.001 (m, rad) | worst chain error (m) | final error (m) |",
        "|---:|---:|---:|---:|",
    ]
    for r in results["accuracy"]:
        lines.append(
            f"| {r['dt']} | {r['max_task_pose_deviation']:.2e} | {r['worst_constraint_error']:.1e} "
            f"| {r['final_position_error']:.2e} |"
        )
    return "\n".join(lines) + "\n"
