"""Environment throughput: the PettingZoo env, the Gymnasium env and the native vector env.

Part of ``vd-env bench``.  Every figure steps the expert (zero residual) on ``Carry`` (3 arms,
virtual world, control period 0.05 s) and counts env steps per second, resets included.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium
import numpy as np
from numpy.typing import NDArray

from ..env.registration import env_id
from .timing import best_rate


def zero_action(space: gymnasium.spaces.Space) -> NDArray[np.float32]:
    """All-zero torques (the expert's zero residual) for an env's Box action space."""
    if not isinstance(space, gymnasium.spaces.Box):
        raise TypeError(f"expected a Box action space, got {space}")
    return np.zeros(space.shape, dtype=np.float32)


def parallel_env_rate(task: str = "Carry", seconds: float = 1.0, world: str | None = None) -> float:
    """Env steps/s of the PettingZoo env on ``task`` in ``world`` (default: the task's own)."""
    from ..env.parallel import parallel_env

    env = parallel_env(task=task, world=world)
    env.reset(seed=0)
    zero = {a: np.zeros(env.core.max_joints, dtype=np.float32) for a in env.possible_agents}

    def step() -> int:
        env.step(zero)
        if not env.agents:
            env.reset()
        return 1

    step()
    return best_rate(step, seconds)


def gym_env_rate(task: str = "Carry", seconds: float = 1.0) -> float:
    env = gymnasium.make(env_id(task))
    env.reset(seed=0)
    zero = zero_action(env.action_space)

    def step() -> int:
        _, _, term, trunc, _ = env.step(zero)
        if term or trunc:
            env.reset()
        return 1

    step()
    return best_rate(step, seconds)


def vector_env_rate(num_envs: int, task: str = "Carry", seconds: float = 1.0) -> float:
    env = gymnasium.make_vec(env_id(task), num_envs=num_envs, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    zero = zero_action(env.action_space)

    def step() -> int:
        env.step(zero)
        return num_envs

    step()
    return best_rate(step, seconds)


def run_env_bench(*, seconds: float = 1.0, quick: bool = False, log: Callable[[str], None] = print) -> dict:
    """Env steps/s of every interface; JSON-ready."""
    if quick:
        seconds = min(seconds, 0.2)
    log("environment speed, Carry (3 arms, virtual world, control period 0.05 s), expert, env-steps/s")
    rows = [
        {"interface": "PettingZoo parallel_env", "copies": 1, "env_steps_per_s": parallel_env_rate(seconds=seconds)},
        {"interface": "gymnasium.make", "copies": 1, "env_steps_per_s": gym_env_rate(seconds=seconds)},
    ]
    for n in (64, 1024):
        rows.append({"interface": "gymnasium.make_vec (vector_entry_point)", "copies": n,
                     "env_steps_per_s": vector_env_rate(n, seconds=seconds)})
    for row in rows:
        log(f"  {row['interface']:40s} x{row['copies']:5d}: {row['env_steps_per_s']:>12,.0f}")
    return {"env": rows}


def markdown(results: dict) -> str:
    lines = ["| interface | copies | env-steps/s |", "|---|---:|---:|"]
    for r in results.get("env", []):
        lines.append(f"| {r['interface']} | {r['copies']} | {r['env_steps_per_s']:,.0f} |")
    return "\n".join(lines) + "\n"
