"""The measuring tools in ``tools/`` that docs cite: they run and their figures add up."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

from vd_env import entry

ROOT = Path(__file__).resolve().parents[1]


def _tool(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_physics_step_split_adds_up_to_the_step_and_names_the_worlds_kernels():
    split = _tool("physics_step_split")
    call = entry.Bound.__call__
    r = split.split("CarryPhysics", seconds=0.3, warm_steps=5)
    assert entry.Bound.__call__ is call  # the timers are taken off again
    assert r["steps"] > 0 and {"run_period", "plan_period", "act_batch", "finish_batch"} <= set(r["kernels_us"])
    assert r["compiled_us"] == pytest.approx(sum(r["kernels_us"].values()))
    assert r["compiled_us"] + r["resets_us"] + r["python_us"] == pytest.approx(r["step_us"])
    assert min(r["compiled_us"], r["python_us"], r["resets_us"]) >= 0.0


def test_the_physics_step_split_refuses_a_time_that_is_not_positive():
    with pytest.raises(ValueError, match="seconds must be positive, got 0"):
        _tool("physics_step_split").split(seconds=0)


def test_ab_revisions_runs_each_revision_from_its_own_worktree_and_reads_the_last_number():
    ab = _tool("ab_revisions")
    assert ab.last_number("steps: 1,234.5 a second, 3 rounds\n45,600 env-steps/s\n") == 45600.0
    with pytest.raises(ValueError, match="printed no number"):
        ab.last_number("nothing here")
    # each worktree's own vd_env is imported: "a" prints 1, "b" prints 2
    probe = [sys.executable, "-c", "import vd_env; print(1.0 if '/a/' in vd_env.__file__ else 2.0)"]
    lines = []
    r = ab.compare("HEAD", "HEAD", probe, rounds=2, repo=ROOT, log=lines.append)
    assert r["a"] == [1.0, 1.0] and r["b"] == [2.0, 2.0] and r["median_ratio"] == 2.0 and len(lines) == 2
    worktrees = subprocess.run(["git", "-C", str(ROOT), "worktree", "list"], capture_output=True, text=True).stdout
    assert "ab_revisions_" not in worktrees  # removed again
    with pytest.raises(ValueError, match="rounds must be at least 1"):
        ab.compare("HEAD", "HEAD", probe, rounds=0, repo=ROOT)


def test_ab_revisions_bursts_keep_one_server_per_worktree_and_drop_the_first_figure():
    ab = _tool("ab_revisions")
    # each worktree's own vd_env answers every request: "a" 1, 2, 3 ... (the first dropped), "b" twice that
    server = [sys.executable, "-c", "import sys, vd_env\nk = 1.0 if '/a/' in vd_env.__file__ else 2.0\n"
              "for n, _ in enumerate(sys.stdin): print(f'{k * n:.1f} steps/s', flush=True)"]
    lines = []
    r = ab.compare_bursts("HEAD", "HEAD", server, bursts=3, repo=ROOT, log=lines.append)
    assert r["a"] == [1.0, 2.0, 3.0] and r["b"] == [2.0, 4.0, 6.0]
    assert r["median_ratio"] == 2.0 and r["quartiles"] == (2.0, 2.0) and len(lines) == 3
    worktrees = subprocess.run(["git", "-C", str(ROOT), "worktree", "list"], capture_output=True, text=True).stdout
    assert "ab_revisions_" not in worktrees  # removed again
    quits = [sys.executable, "-c", "import sys; sys.stdin.readline(); print(1.0, flush=True); sys.exit('gone')"]
    with pytest.raises(RuntimeError, match="stopped answering .exit 1.: gone"):
        ab.compare_bursts("HEAD", "HEAD", quits, bursts=2, repo=ROOT)
    with pytest.raises(ValueError, match="bursts must be at least 1"):
        ab.compare_bursts("HEAD", "HEAD", server, bursts=0, repo=ROOT)


def test_ab_revisions_bursts_and_together_exclude_each_other(capsys):
    with pytest.raises(SystemExit):
        _tool("ab_revisions").main(["HEAD", "HEAD", "--bursts", "5", "--together", "--", "python", "x.py"])
    assert "not allowed with argument" in capsys.readouterr().err


def test_the_dt_sweep_applies_each_solver_iteration_count_and_times_its_steps():
    sweep = _tool("physics_dt_sweep")
    rows = sweep.sweep("CarryPhysics", (1 / 200,), 1, iterations=(None, 7))
    assert [r["iterations"] for r in rows] == [20, 7]  # None: the task's own
    assert all(r["dt"] == 1 / 200 and r["step_us"] > 0.0 and r["gap_max"] >= r["gap_median"] for r in rows)
    line = sweep.table(rows).splitlines()[3]
    assert line.startswith("| CarryPhysics | 1/200 | 7 | ")


@pytest.mark.parametrize("value, message", [("x", "expected whole numbers such as 20,10, got 'x'"),
                                            ("20,0", "every count must be from 1 to 1000, got '20,0'")])
def test_the_dt_sweep_refuses_iterations_that_are_not_counts(value, message, capsys):
    with pytest.raises(SystemExit):
        _tool("physics_dt_sweep").main(["--iterations", value])
    assert f"--iterations: {message}" in capsys.readouterr().err
