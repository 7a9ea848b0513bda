"""Where a step of the PettingZoo env on a physics task goes: its compiled calls, its resets, the rest.

    python tools/physics_step_split.py                   # CarryPhysics, 8 s, the expert, resets included
    python tools/physics_step_split.py --task CarryPhysics --seconds 20 --out split.json

The env is stepped as ``python -m baselines.peers`` steps it against gym-pusht (zero residual
actions, an episode's end followed by a reset), and the time of every call of a compiled kernel
through :class:`vd_env.entry.Bound` (the world's plan and substeps, the env's act and finish) is
summed by kernel, the resets' apart; what is left is Python (the PettingZoo layer, the core, the
world's loop over its copies). Run it single-threaded (``NUMBA_NUM_THREADS=1``) as the peers bench
does. The timers add ~1 us a call, so the total here is a little above the bench's step.

Why it matters: with no Python and no resets at all the step would cost what its compiled calls
cost, so their sum bounds what any rewrite of the Python around them can reach (docs/speed.md).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from vd_env import entry
from vd_env.env.parallel import parallel_env


def split(task: str = "CarryPhysics", seconds: float = 8.0, warm_steps: int = 100) -> dict:
    """Microseconds a step: per compiled kernel, ``compiled`` (their sum), ``resets`` and ``python``
    (the rest), from stepping ``task`` for ``seconds`` after ``warm_steps`` untimed steps."""
    if seconds <= 0:
        raise ValueError(f"seconds must be positive, got {seconds}")
    spent: dict[str, float] = {}  # the step's compiled calls (a reset's are counted with the reset)
    resetting = [False]
    call = entry.Bound.__call__

    def timed(self, *head):
        if resetting[0]:
            return call(self, *head)
        t0 = time.perf_counter()
        try:
            return call(self, *head)
        finally:
            name = self.dispatcher.__name__
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t0

    env = parallel_env(task=task)
    env.reset(seed=0)
    zero = {a: np.zeros(env.core.max_joints, np.float32) for a in env.possible_agents}
    entry.Bound.__call__ = timed  # type: ignore[method-assign]
    try:
        for _ in range(warm_steps):
            env.step({a: zero[a] for a in env.agents})
            if not env.agents:
                env.reset()
        spent.clear()
        steps = resets = 0
        in_resets = 0.0
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            env.step({a: zero[a] for a in env.agents})
            steps += 1
            if not env.agents:
                resetting[0] = True
                r0 = time.perf_counter()
                env.reset()
                in_resets += time.perf_counter() - r0
                resetting[0] = False
                resets += 1
        total = time.perf_counter() - t0
    finally:
        entry.Bound.__call__ = call  # type: ignore[method-assign]
        env.close()
    per_step = 1e6 / steps
    kernels = {name: s * per_step for name, s in sorted(spent.items(), key=lambda kv: -kv[1])}
    compiled = sum(spent.values()) * per_step
    return {"task": task, "steps": steps, "resets": resets, "step_us": total * per_step, "kernels_us": kernels,
            "compiled_us": compiled, "resets_us": in_resets * per_step,
            "reset_ms": 1e3 * in_resets / max(resets, 1),
            "python_us": (total - in_resets) * per_step - compiled}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="CarryPhysics")
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--out", help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    r = split(args.task, args.seconds)
    print(f"{r['task']}: {r['steps']} steps, {r['resets']} resets, {r['step_us']:.1f} us a step")
    for name, us in r["kernels_us"].items():
        print(f"  {name:22s} {us:6.1f} us")
    share = 100.0 / r["step_us"]
    print(f"  {'compiled, in all':22s} {r['compiled_us']:6.1f} us ({share * r['compiled_us']:.0f}%)")
    print(f"  {'resets':22s} {r['resets_us']:6.1f} us ({share * r['resets_us']:.0f}%; {r['reset_ms']:.2f} ms a reset)")
    print(f"  {'Python, the rest':22s} {r['python_us']:6.1f} us ({share * r['python_us']:.0f}%)")
    if args.out:
        Path(args.out).write_text(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
