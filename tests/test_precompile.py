"""Kernels compiled ahead of time (vd_env.precompile, run by the build backend at install):
after it, a new process's first uses compile nothing; stale cache files are pruned."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from vd_env import precompile
from vd_env.tasks import TASK_NAMES

ROOT = Path(__file__).resolve().parent.parent

#: A first use in a new process, counting the vd_env functions numba had to compile (cache misses
#: fire numba's "numba:compile" event; a load from the cache does not).
FIRST_USES = textwrap.dedent('''
    from numba.core import event
    compiled = []
    class Count(event.Listener):
        def on_start(self, ev):
            f = ev.data["dispatcher"].py_func
            if f.__module__.startswith("vd_env"):
                compiled.append(f.__module__ + "." + f.__qualname__)
        def on_end(self, ev):
            pass
    event.register("numba:compile", Count())
    import numpy as np, gymnasium
    from vd_env import multi_arm_v0
    for task in ("Carry", "CarryPhysics", "CarryPointContact"):
        env = multi_arm_v0.parallel_env(task=task)
        env.reset(seed=3)
        for _ in range(3):
            env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents})
    vec = gymnasium.make_vec("vd_env/Carry-v1", num_envs=4, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    vec.step(np.zeros(vec.action_space.shape, np.float32))
    print(sorted(set(compiled)))
''')


def test_cases_cover_every_task_and_both_kernel_entries():
    names = [what for what, _ in precompile.cases()]
    for task in TASK_NAMES:
        assert f"{task}: reset and step" in names
    assert any(n.startswith("vector env, Carry") for n in names)
    assert any(n.startswith("vector env, CarryPhysics") for n in names)
    assert "planner rollout (vd-env plan)" in names


def test_after_precompile_a_new_process_compiles_nothing():
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(ROOT)
    # as the build backend does; with a warm cache (after the install) it only loads
    done = subprocess.run([sys.executable, "-m", "vd_env.precompile", "--quiet"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=3600)
    assert done.returncode == 0, done.stderr
    first = subprocess.run([sys.executable, "-c", FIRST_USES], cwd=ROOT, env=env, capture_output=True, text=True,
                           timeout=3600)
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip().splitlines()[-1] == "[]", f"compiled at first use: {first.stdout}"


def test_prune_removes_only_files_of_functions_that_moved(tmp_path, monkeypatch):
    import vd_env.planner.kernel as kernel

    cache = Path(kernel.__file__).parent / "__pycache__"
    cache.mkdir(exist_ok=True)
    f = kernel.profile_scalar.py_func
    current = cache / f"kernel.{f.__qualname__}-{f.__code__.co_firstlineno}.py311.test.nbc"
    stale = cache / f"kernel.{f.__qualname__}-99999.py311.test.nbc"
    foreign = cache / "someone_else.thing-1.py311.test.nbc"
    try:
        for p in (current, stale, foreign):
            p.write_bytes(b"")
        removed = precompile.prune_stale()
        assert removed >= 1
        assert current.exists() and foreign.exists() and not stale.exists()
    finally:
        for p in (current, stale, foreign):
            p.unlink(missing_ok=True)


@pytest.mark.parametrize("value", ["0", " 0 "])
def test_backend_skips_precompile_when_asked(value, monkeypatch, capsys):
    sys.path.insert(0, str(ROOT / "_build"))
    try:
        import backend
    finally:
        sys.path.remove(str(ROOT / "_build"))
    calls = []
    monkeypatch.setattr(backend.subprocess, "run", lambda *a, **k: calls.append(a))
    monkeypatch.setenv("VD_ENV_PRECOMPILE", value)
    backend._precompile()
    assert calls == []
    assert "VD_ENV_PRECOMPILE=0" in capsys.readouterr().err
