"""The measuring tools in ``tools/`` that docs cite: they run and their figures add up."""

from __future__ import annotations

import importlib.util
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
