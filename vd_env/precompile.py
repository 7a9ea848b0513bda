"""Compile every kernel a first use meets, ahead of time, into numba's cache.

numba compiles the planner's and the worlds' kernels for the host CPU at their first call; from
an empty cache that costs minutes (``vd-env bench --suite start`` measures it), a price a
newcomer should not pay at their first ``env.step``.  So ``pip install`` pays it: the build
backend (``_build/backend.py``) runs this module once, and every later process loads the
machine code from the cache in about a second.  It is also a command, for a cache that a kernel
edit, a new CPU or ``NUMBA_CACHE_DIR`` left empty::

    python -m vd_env.precompile          # or: vd-env precompile

The cases below are what a user's first minutes touch: one episode start and two steps of every
shipped task in its own world (residual and absolute actions), the Gymnasium vector env in both
kernel entries (the plain loop and, with two threads or more, the ``prange`` one), both worlds'
vector envs, and the planner's own rollout (``vd-env plan`` / ``check``).  The cache is numba's
own (keyed by CPU, numba version and each source file's content), so nothing here is a second
implementation: a case that is already cached costs its load, a stale or foreign one recompiles.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

#: Copies that make the vector env take the ``prange`` entry when two threads are allowed
#: (``vd_env.threads``: one thread per 64 copies).
PARALLEL_COPIES = 128


def _episode_start(task: str, action_mode: str = "residual") -> None:
    from .env.parallel import parallel_env

    env = parallel_env(task=task, action_mode=action_mode)
    env.reset(seed=0)
    zero = {a: np.zeros(env.core.max_joints, np.float32) for a in env.agents}
    for _ in range(2):
        env.step(zero)
    env.close()


def _vector(task: str, copies: int) -> None:
    import gymnasium

    from .bench.env import zero_action
    from .env.registration import env_id

    env = gymnasium.make_vec(env_id(task), num_envs=copies, vectorization_mode="vector_entry_point")
    env.reset(seed=0)
    zero = zero_action(env.action_space)
    for _ in range(2):
        env.step(zero)
    env.close()


def _planner_rollout() -> None:
    from .planner.rollout import simulate
    from .resources import config_path
    from .scenario import load_scenario

    simulate(load_scenario(config_path("paper_fig5.yaml")), duration=0.05)


def cases() -> list[tuple[str, Callable[[], None]]]:
    """(what, how) for every first use this module compiles."""
    import numba

    from .tasks import TASK_NAMES

    out: list[tuple[str, Callable[[], None]]] = [("planner rollout (vd-env plan)", _planner_rollout)]
    for task in TASK_NAMES:
        out.append((f"{task}: reset and step", functools.partial(_episode_start, task)))
    out.append(("Carry: absolute actions", lambda: _episode_start("Carry", "absolute")))
    out.append(("CarryPhysics: absolute actions", lambda: _episode_start("CarryPhysics", "absolute")))
    out.append(("vector env, Carry, 2 copies", lambda: _vector("Carry", 2)))
    out.append(("vector env, CarryPhysics, 2 copies", lambda: _vector("CarryPhysics", 2)))
    if numba.config.NUMBA_NUM_THREADS >= 2:
        out.append((f"vector env, Carry, {PARALLEL_COPIES} copies (threaded entry)",
                    lambda: _vector("Carry", PARALLEL_COPIES)))
    return out


def _kernel_names() -> dict[str, set[str]]:
    """Module file stem -> the cache names (``<stem>.<qualname>-<first line>``, numba's naming of
    its index and data files) of every compiled function of vd_env imported so far."""
    from numba.core.dispatcher import Dispatcher

    names: dict[str, set[str]] = {}
    for module in list(sys.modules.values()):
        if not getattr(module, "__name__", "").startswith("vd_env"):
            continue
        for obj in vars(module).values():
            if isinstance(obj, Dispatcher):
                f = obj.py_func
                stem = Path(f.__code__.co_filename).stem
                names.setdefault(stem, set()).add(f"{stem}.{f.__qualname__}-{f.__code__.co_firstlineno}")
    return names


def prune_stale() -> int:
    """Delete cache files of vd_env's ``__pycache__`` left by functions that no longer exist at
    their line (an edit moved them): numba never reads them again, and a wheel would carry them.
    Returns how many files went."""
    names = _kernel_names()
    removed = 0
    for path in Path(__file__).resolve().parent.rglob("__pycache__/*.nb[ic]"):
        base = path.name.split(".py3")[0]
        stem = base.split(".")[0]
        if stem in names and base not in names[stem]:
            path.unlink()
            removed += 1
    return removed


def precompile(log: Callable[[str], None] = print) -> float:
    """Run every case (compiling what the cache lacks), then drop stale cache files; returns the
    seconds it took."""
    start = time.perf_counter()
    for what, run in cases():
        t0 = time.perf_counter()
        run()
        log(f"  {what}: {time.perf_counter() - t0:.1f} s")
    total = time.perf_counter() - start
    log(f"vd-env: kernels compiled and cached in {total:.0f} s ({prune_stale()} stale cache files removed)")
    return total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m vd_env.precompile", description=__doc__.split("\n\n")[0])
    parser.add_argument("--quiet", action="store_true", help="print the total only")
    args = parser.parse_args(argv)
    precompile(log=(lambda m: None) if args.quiet else (lambda m: print(m, file=sys.stderr, flush=True)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
