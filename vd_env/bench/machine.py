"""How the envs use the machine: cost against batch size, and the vector env beside a busy core.

Part of ``vd-env bench`` (suite ``machine``; the time to a first step is suite ``start``,
:mod:`vd_env.bench.start`).

* **Batch sweep**: the native vector env (``gymnasium.make_vec``, expert) at 1 ... 4096 copies,
  env-steps/s and microseconds per copy-step, with the thread policy of :mod:`vd_env.threads`.
* **Contention**: the vector env at 64 and 1024 copies idle, then beside a process that keeps
  one core busy, with this package's thread policy and with every numba thread in a static
  split (numba's default), each as the ratio busy / idle.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable

from ..env.registration import env_id
from .env import zero_action
from .timing import best_rate

_BUSY = "import time\nt = time.time()\nwhile time.time() - t < {seconds}: pass\n"


def vector_rate(
    num_envs: int, seconds: float, num_threads: int | None = None, static_all_threads: bool = False
) -> float:
    """Env-steps/s of the native vector env on Carry with the expert.  ``static_all_threads``:
    bypass :mod:`vd_env.threads` (every numba thread, numba's static split)."""
    import gymnasium

    from .. import threads

    options = {"num_threads": num_threads}
    env = gymnasium.make_vec(env_id("Carry"), num_envs=num_envs, vectorization_mode="vector_entry_point",
                             world_options=options)
    env.reset(seed=0)
    zero = zero_action(env.action_space)
    saved = (threads.MIN_COPIES_PER_THREAD, threads.CHUNK_COPIES)
    if static_all_threads:
        threads.MIN_COPIES_PER_THREAD, threads.CHUNK_COPIES = 1, 0
    try:
        def step() -> int:
            env.step(zero)
            return num_envs

        step()
        return best_rate(step, seconds)
    finally:
        threads.MIN_COPIES_PER_THREAD, threads.CHUNK_COPIES = saved
        env.close()


def contention(copies: int, seconds: float) -> list[dict]:
    """Busy / idle ratios of the vector env at ``copies`` for both thread policies."""
    rows = []
    for policy, static in (("vd_env.threads (default)", False), ("all numba threads, static split", True)):
        idle = vector_rate(copies, seconds, static_all_threads=static)
        busy_proc = subprocess.Popen([sys.executable, "-c", _BUSY.format(seconds=6 * seconds + 5)])
        try:
            time.sleep(0.3)
            busy = vector_rate(copies, seconds, static_all_threads=static)
        finally:
            busy_proc.kill()
            busy_proc.wait()
        rows.append({"copies": copies, "policy": policy, "idle_steps_per_s": idle, "busy_steps_per_s": busy,
                     "ratio": busy / idle})
    return rows


def run_machine_bench(*, seconds: float = 1.0, quick: bool = False, log: Callable[[str], None] = print) -> dict:
    import numba

    if quick:
        seconds = min(seconds, 0.2)
    log(f"machine: {os.cpu_count()} cores, numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads, "
        f"layer {numba.config.THREADING_LAYER})")
    sweep = []
    for n in ((1, 64, 1024) if quick else (1, 4, 16, 64, 256, 1024, 4096)):
        rate = vector_rate(n, seconds)
        sweep.append({"copies": n, "env_steps_per_s": rate, "us_per_copy_step": 1e6 / rate})
        log(f"  vector env x{n:5d}: {rate:>12,.0f} env-steps/s ({1e6 / rate:.2f} us per copy-step)")
    shared = []
    for copies in ((64,) if quick else (64, 1024)):
        for row in contention(copies, seconds):
            shared.append(row)
            log(f"  x{copies} {row['policy']:34s} idle {row['idle_steps_per_s']:>10,.0f}  beside a busy core "
                f"{row['busy_steps_per_s']:>10,.0f}  ratio {row['ratio']:.2f}")
    return {"machine": {"cores": os.cpu_count(), "numba_threads": numba.config.NUMBA_NUM_THREADS,
                        "threading_layer": str(numba.config.THREADING_LAYER),
                        "batch_sweep": sweep, "contention": shared}}


def markdown(results: dict) -> str:
    m = results.get("machine", {})
    if not m:
        return ""
    lines = ["| vector env copies | env-steps/s | us per copy-step |", "|---:|---:|---:|"]
    lines += [
        f"| {r['copies']} | {r['env_steps_per_s']:,.0f} | {r['us_per_copy_step']:.2f} |" for r in m["batch_sweep"]
    ]
    lines += ["", "| copies | threads | idle env-steps/s | beside a busy core | ratio |", "|---:|---|---:|---:|---:|"]
    lines += [f"| {r['copies']} | {r['policy']} | {r['idle_steps_per_s']:,.0f} | {r['busy_steps_per_s']:,.0f} | "
              f"{r['ratio']:.2f} |" for r in m["contention"]]
    return "\n".join(lines) + "\n"
