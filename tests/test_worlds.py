"""Worlds behind one interface: a world written outside the package (tests/toy_world/) is one
class and one registration, and every env and task runs in it through World alone."""

from __future__ import annotations

import numpy as np
import pytest
from toy_world.world import FineStepWorld

from vd_env import multi_arm_v0
from vd_env.resources import CONFIG_DIR, TASK_DIR
from vd_env.scenario import ConfigError
from vd_env.tasks import load_task
from vd_env.worlds import WORLD_NAMES, WORLDS, World, register_world, world_class, world_names

register_world("fine_step", "toy_world.world:FineStepWorld")


def test_a_registered_world_is_known_by_name(monkeypatch):
    assert "fine_step" in world_names() and "fine_step" not in WORLD_NAMES  # the shipped ones stay as they were
    assert world_class("fine_step") is FineStepWorld
    with pytest.raises(ValueError, match="must read 'module:Class'"):
        register_world("broken", "toy_world.world.FineStepWorld")
    monkeypatch.setitem(WORLDS, "not_a_world", "numpy:ndarray")
    with pytest.raises(TypeError, match="is not a vd_env.worlds.World subclass"):
        world_class("not_a_world")


def test_the_pettingzoo_api_holds_in_the_new_world():
    from pettingzoo.test import parallel_api_test

    env = multi_arm_v0.parallel_env(task="Carry", world="fine_step", max_cycles=20)
    parallel_api_test(env, num_cycles=30)


def test_the_new_world_follows_the_virtual_dynamics():
    """Half the RK4 step of the virtual world: the same motion to RK4's accuracy, with the same
    rules (reward, observations) applied by the one compiled step."""
    fine = multi_arm_v0.parallel_env(task="Carry", world="fine_step")
    exact = multi_arm_v0.parallel_env(task="Carry", world="virtual")
    assert not fine.core.world.steps_in_kernel and exact.core.world.steps_in_kernel
    obs_f, _ = fine.reset(seed=3)
    obs_e, _ = exact.reset(seed=3)
    assert all(np.array_equal(obs_f[a], obs_e[a]) for a in fine.agents)  # the same draw, the same sensing
    zero = {a: np.zeros(fine.core.max_joints, np.float32) for a in fine.agents}
    worst = 0.0
    for _ in range(40):
        _, r_f, *_ = fine.step(zero)
        _, r_e, *_ = exact.step(zero)
        worst = max(worst, float(np.abs(fine.core.snap.task_pose - exact.core.snap.task_pose).max()))
        assert r_f["arm_0"] == pytest.approx(r_e["arm_0"], abs=1e-4)
    assert 0.0 < worst < 1e-5, worst  # a different integration, within RK4's error


def _task_file(tmp_path, shipped: str, name: str, world: str):
    """A copy of a shipped task file under another name and world (its scenario path made absolute)."""
    text = (TASK_DIR / f"{shipped}.yaml").read_text().replace("scenario: ../", f"scenario: {CONFIG_DIR}/")
    path = tmp_path / f"{name}.yaml"
    path.write_text(text.replace(f"name: {shipped}", f"name: {name}") + f"\nworld: {world}\n")
    return path


def test_a_task_file_names_the_new_world_and_its_checks_apply(tmp_path):
    assert load_task(_task_file(tmp_path, "Carry", "Mine", "fine_step")).world == "fine_step"
    with pytest.raises(ConfigError, match="handover: the fine_step world has no arms that leave and join"):
        load_task(_task_file(tmp_path, "CarryHandover", "MyHandover", "fine_step"))
    with pytest.raises(ConfigError, match="world: must be one of virtual, pymunk, .*fine_step.*, got 'nowhere'"):
        load_task(_task_file(tmp_path, "Carry", "Nowhere", "nowhere"))


def test_worlds_without_bodies_report_intact_grasps():
    core = multi_arm_v0.parallel_env(task="Carry", world="fine_step").core
    ok, load, failed = World.grasp_state(core.world)
    assert ok.all() and not load.any() and not failed.any()
