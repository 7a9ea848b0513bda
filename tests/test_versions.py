"""Module version and task versions (see :mod:`vd_env.multi_arm_v0`): every registered id
``vd_env/<Task>-v<N>`` makes that task under that version's rules in every registry, and the
one API module, ``multi_arm_v0``, serves every version of every task."""

from __future__ import annotations

import gymnasium
import pettingzoo
import pytest

import vd_env  # noqa: F401  (registers the ids)
from vd_env import multi_arm_v0
from vd_env.env.registration import NAMESPACE, env_id
from vd_env.resources import config_path
from vd_env.scenario import load_scenario
from vd_env.tasks import TASK_NAMES
from vd_env.tasks.load import LATEST_VERSION, VERSIONS, load_task, task_version_overrides

EXPECTED = {env_id(task, version): (task, version) for task in TASK_NAMES for version in VERSIONS}


def _ours(registry) -> set[str]:
    return {name for name in registry if name.startswith(NAMESPACE + "/")}


def test_the_registries_hold_every_task_at_every_version_and_nothing_else():
    assert _ours(gymnasium.registry) == set(EXPECTED)
    assert _ours(pettingzoo.parallel_registry) == set(EXPECTED)
    assert _ours(pettingzoo.aec_registry) == set(EXPECTED)
    assert len(TASK_NAMES) == len(set(TASK_NAMES)) and len(EXPECTED) == len(TASK_NAMES) * len(VERSIONS)


def _rules(task_spec) -> dict:
    """The fields a task version sets (:data:`~vd_env.tasks.load.VERSIONS`), read off a made env."""
    return {field: getattr(task_spec.reward, field) for field in VERSIONS[LATEST_VERSION]}


def _task_rules(task_spec) -> dict:
    """What :data:`~vd_env.tasks.load.TASK_VERSIONS` may set, read off a made env: a passable
    post, the avoidance, the scenario."""
    post = task_spec.physics.obstacle
    return {"obstacle_passable": bool(post is not None and post.passable),
            "avoidance": task_spec.scenario.avoidance is not None, "scenario": task_spec.scenario.name,
            "collision_free": task_spec.randomise.collision_free,
            "arrival_feedforward": task_spec.scenario.arrival_feedforward}


def _expected_task_rules(task: str, version: int) -> dict:
    own = load_task(task)  # the YAML, before any version's rules
    rules = {"obstacle_passable": False, "avoidance": False, "scenario": own.scenario.name,
             "collision_free": own.randomise.collision_free, "arrival_feedforward": "task_point"}
    for key, value in task_version_overrides(task, version).items():
        if key == "scenario":
            value = load_scenario(config_path(value)).name
        elif key == "avoidance":
            value = value is not False and value is not None  # True or a mapping of its fields
        rules[key] = value
    return rules


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_registered_id_makes_its_task_under_its_versions_rules(name):
    task, version = EXPECTED[name]
    gym_env = gymnasium.make(name)
    parallel = pettingzoo.make("parallel", name)
    aec = pettingzoo.make("aec", name)
    module = multi_arm_v0.parallel_env(task=task, version=version)
    try:
        specs = [gym_env.unwrapped.task, parallel.task, aec.unwrapped.task, module.task]
        assert {s.name for s in specs} == {task}
        assert all(_rules(s) == VERSIONS[version] for s in specs), name
        assert all(_task_rules(s) == _expected_task_rules(task, version) for s in specs), name
        assert specs[1:] == specs[:1] * 3  # the same task, whichever registry made it
        observations, _ = parallel.reset(seed=0)
        assert observations and set(observations) == set(parallel.agents) <= set(parallel.possible_agents)
    finally:
        for env in (gym_env, parallel, aec, module):
            env.close()


def test_a_task_by_name_is_its_latest_version():
    assert multi_arm_v0.parallel_env(task="Carry").task == multi_arm_v0.parallel_env(task="Carry",
                                                                                     version=LATEST_VERSION).task
    assert env_id("Carry") == f"{NAMESPACE}/Carry-v{LATEST_VERSION}"
    with pytest.raises(ValueError, match=r"version: must be one of \[0, 1, 2, 3\], got 7"):
        multi_arm_v0.parallel_env(task="Carry", version=7)


def test_version_2_changes_carry_obstacle_and_carry_four_arm_alone():
    """v2 is v1 for every task but CarryObstacle (passable posts, an expert that avoids) and
    CarryFourArm (arms 2 and 3 start apart)."""
    for task in TASK_NAMES:
        v1 = multi_arm_v0.parallel_env(task=task, version=1).task
        v2 = multi_arm_v0.parallel_env(task=task, version=2).task
        if task == "CarryObstacle":
            assert v2 != v1 and v2.physics.obstacle.passable and v2.scenario.avoidance is not None
            assert not v1.physics.obstacle.passable and v1.scenario.avoidance is None
        elif task == "CarryFourArm":
            assert (v1.scenario.name, v2.scenario.name) == ("four-arm", "four-arm-apart")
            assert v2 == v1.with_overrides(scenario="four_arm_apart")
        else:
            assert v2 == v1, task


def test_version_3_keeps_the_arms_apart_in_carry_and_three_variants_and_keeps_version_2s_changes():
    """v3 is v2 for every task but Carry, CarryJointFailure, CarryLockedJoint and CarryOnTime,
    whose expert keeps the arms apart in their self-motion (design doc eq. 13.14, with its energy
    tank, eqs. 13.15-13.18), so every
    agent observes the other arms; CarryOnTime's arrival feed-forward acts through the arms."""
    apart = {"Carry", "CarryJointFailure", "CarryLockedJoint", "CarryOnTime"}
    for task in TASK_NAMES:
        v2 = multi_arm_v0.parallel_env(task=task, version=2).task
        v3 = multi_arm_v0.parallel_env(task=task, version=3).task
        if task in apart:
            avoid = v3.scenario.avoidance
            assert v2.scenario.avoidance is None and avoid is not None
            assert (avoid.arm_null_space, avoid.arm_range, avoid.arm_gain) == (1.0, 0.16, 1000.0)
            assert avoid.energy_tank == 2.0  # the term's energy tank (design doc eqs. 13.15-13.18)
            # CarryOnTime's arrival feed-forward acts through the arms (design doc §11)
            ff = {"arrival_feedforward": "arms"} if task == "CarryOnTime" else {}
            assert v3 == v2.with_overrides(avoidance={"arm_null_space": 1, "arm_range": 0.16, "arm_gain": 1000,
                                                      "energy_tank": 2}, **ff)
            assert v3.scenario.arrival_feedforward == ("arms" if task == "CarryOnTime" else "task_point")
        else:
            assert v3 == v2, task
    v2_env = multi_arm_v0.parallel_env(task="Carry", version=2)
    v3_env = multi_arm_v0.parallel_env(task="Carry", version=3)
    try:
        blocks = (v2_env.observation_space(v2_env.possible_agents[0]).shape[0],
                  v3_env.observation_space(v3_env.possible_agents[0]).shape[0])
        assert blocks == (41, 57)  # the other_arms block: 2 other arms x 4 joints x (x, y)
    finally:
        v2_env.close()
        v3_env.close()
