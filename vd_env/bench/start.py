"""``vd-env bench --suite start``: seconds from a fresh interpreter's start to its first env step.

Each figure is one new process (``python -c``), timed from just before it is spawned to the
moment its first ``step`` returns (the import, the env's construction, its reset and that step,
loading or compiling whatever kernels they need):

* **installed cache**: numba's cache as the install left it (``pip install`` compiles the
  kernels ahead of time, :mod:`vd_env.precompile`): what every run after the install pays;
* **empty cache** (not with ``--quick``: minutes): ``NUMBA_CACHE_DIR`` pointed at a new empty
  folder, so every kernel compiles from scratch: what a first use costs where nothing was
  precompiled (``VD_ENV_PRECOMPILE=0``, a new CPU, a kernel edited since the install).

Speed is measured here, never asserted in tests.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

#: Each case's code: the first line after the imports starts the make/reset/step phases
#: (``mark(name)`` records the time since the interpreter started).
_PRELUDE = """
import json, time
_t0 = time.perf_counter()
_phases = {}
def mark(name):
    _phases[name] = time.perf_counter() - _t0
"""
_REPORT = "\nprint(json.dumps({'phases': _phases, 'end': time.time()}), flush=True)\n"

#: what -> the code (its phases: import, make, reset, first step)
CASES = {
    "Carry (PettingZoo, virtual world)": '''
import numpy as np
from vd_env import multi_arm_v0
mark("import")
env = multi_arm_v0.parallel_env(task="Carry"); mark("make")
env.reset(seed=0); mark("reset")
env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents}); mark("first_step")
''',
    "CarryPhysics (PettingZoo, pymunk world)": '''
import numpy as np
from vd_env import multi_arm_v0
mark("import")
env = multi_arm_v0.parallel_env(task="CarryPhysics"); mark("make")
env.reset(seed=0); mark("reset")
env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents}); mark("first_step")
''',
    "Carry vector env, 1024 copies": '''
import numpy as np, gymnasium, vd_env
mark("import")
env = gymnasium.make_vec("vd_env/Carry-v1", num_envs=1024, vectorization_mode="vector_entry_point"); mark("make")
env.reset(seed=0); mark("reset")
env.step(np.zeros(env.action_space.shape, np.float32)); mark("first_step")
''',
}
PHASES = ("import", "make", "reset", "first_step")


def first_step(code: str, cache_dir: str | None = None) -> dict:
    """Run ``code`` (a :data:`CASES` value) in a new interpreter; ``total_s``: seconds from spawning it
    to the end of its first step, and its phases (seconds since its start, cumulative).
    ``cache_dir``: numba's cache folder for that process (None: the install's)."""
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    start = time.time()
    done = subprocess.run([sys.executable, "-c", _PRELUDE + code + _REPORT], capture_output=True, text=True, env=env,
                          timeout=3600)
    if done.returncode != 0:
        last = done.stderr.strip().splitlines()[-1] if done.stderr.strip() else f"exit {done.returncode}"
        raise RuntimeError(f"the first-step process failed: {last}")
    report = json.loads(done.stdout.strip().splitlines()[-1])
    return {"total_s": report["end"] - start, **{f"{k}_s": v for k, v in report["phases"].items()}}


def run_start_bench(*, seconds: float = 1.0, quick: bool = False, log: Callable[[str], None] = print) -> dict:
    """Every case with the installed cache (best of 3 after one run that fills a stale cache) and, unless
    ``quick``, with an empty one (``seconds`` is unused: each figure is one process)."""
    del seconds
    log("start-up: seconds from spawning a new interpreter to its first step's end")
    rows = []
    for what, code in CASES.items():
        first_step(code)  # a cache made stale by an edit is refilled here, not counted
        warm = min((first_step(code) for _ in range(1 if quick else 3)), key=lambda r: r["total_s"])
        row: dict = {"case": what, "installed_cache": warm}
        if not quick:
            with tempfile.TemporaryDirectory(prefix="vd-env-empty-cache-") as empty:
                row["empty_cache"] = first_step(code, cache_dir=empty)
        rows.append(row)
        phases = ", ".join(f"{p} {warm[p + '_s']:.2f}" for p in PHASES)
        cold = f"; empty cache {row['empty_cache']['total_s']:.1f} s" if "empty_cache" in row else ""
        log(f"  {what:40s}: installed cache {warm['total_s']:.2f} s (since start: {phases}){cold}")
    return {"start": rows}


def markdown(results: dict) -> str:
    rows = results.get("start", [])
    if not rows:
        return ""
    lines = ["| first step of | installed cache (s) | of which import / make / reset / step | empty cache (s) |",
             "|---|---:|---|---:|"]
    for r in rows:
        w = r["installed_cache"]
        ends = [w[p + "_s"] for p in PHASES]
        parts = [ends[0]] + [b - a for a, b in zip(ends[:-1], ends[1:], strict=True)]
        cold = f"{r['empty_cache']['total_s']:.1f}" if "empty_cache" in r else "not run (--quick)"
        lines.append(f"| {r['case']} | {w['total_s']:.2f} | {' / '.join(f'{p:.2f}' for p in parts)} | {cold} |")
    return "\n".join(lines) + "\n"
