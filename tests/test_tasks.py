"""Task YAML files: discovery, a user's own task anywhere a name is accepted, and validation
errors that name the file and the field."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
import yaml

import vd_env  # noqa: F401  (registers the ids)
from vd_env import multi_arm_v0
from vd_env.env.registration import env_id
from vd_env.resources import CONFIG_DIR, TASK_DIR
from vd_env.scenario import ConfigError
from vd_env.tasks import PHYSICS_TASKS, TASK_NAMES, TaskSpec, load_task, make_task

MY_TASK = {
    "name": "CarryFar",
    "description": "targets further out",
    "scenario": "paper_fig5",
    "timing": {"control_period": 0.05, "planner_dt": 0.05, "max_cycles": 40},
    "randomise": {"target": {"x": [0.2, 0.3], "y": [0.2, 0.3], "phi": [0.0, 0.5]}},
}


def _write(tmp_path, raw, name="my_task.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(raw))
    return path


def test_tasks_are_discovered_from_the_yaml_files():
    files = {p.stem for p in TASK_DIR.glob("*.yaml")}
    assert set(TASK_NAMES) == files and len(TASK_NAMES) == len(files)
    worlds = {t: load_task(t).world for t in TASK_NAMES}
    assert set(PHYSICS_TASKS) == {t for t, w in worlds.items() if w == "pymunk"}
    # virtual-world tasks first, then the physics ones
    assert list(TASK_NAMES) == sorted(TASK_NAMES, key=lambda t: (worlds[t] != "virtual", t))
    assert TASK_DIR.parent == CONFIG_DIR


@pytest.mark.parametrize("task", TASK_NAMES)
def test_every_shipped_task_loads_and_names_itself(task):
    spec = load_task(task)
    assert isinstance(spec, TaskSpec) and spec.name == task
    assert load_task(TASK_DIR / f"{task}.yaml") == spec


def test_own_task_yaml_works_wherever_a_name_does(tmp_path):
    path = _write(tmp_path, MY_TASK)
    spec = make_task(str(path))
    assert spec.name == "CarryFar" and spec.timing.max_cycles == 40
    assert spec.randomise.target[0] == (0.2, 0.3)
    env = multi_arm_v0.parallel_env(task=str(path))
    obs, _ = env.reset(seed=0)
    target = env.core.snap.target[0]
    assert 0.2 <= target[0] <= 0.3 and 0.2 <= target[1] <= 0.3
    env.close()
    genv = gymnasium.make(env_id("Carry"), task=path)
    assert genv.unwrapped.task.name == "CarryFar"
    genv.close()
    assert make_task(path, max_cycles=7).timing.max_cycles == 7


def test_scenario_path_relative_to_the_task_file(tmp_path):
    (tmp_path / "sc").mkdir()
    (tmp_path / "sc" / "mine.yaml").write_text((CONFIG_DIR / "paper_fig5.yaml").read_text())
    spec = load_task(_write(tmp_path, {**MY_TASK, "scenario": "sc/mine.yaml"}))
    np.testing.assert_allclose(spec.scenario.arms[0].base, load_task("Carry").scenario.arms[0].base)


def test_make_task_refuses_what_is_not_a_task():
    with pytest.raises(TypeError, match="task: must be a task name"):
        make_task(5)
    with pytest.raises(ValueError, match="unknown task 'Cary'"):
        make_task("Cary")


@pytest.mark.parametrize(
    "change, field",
    [
        ({"colour": "red"}, "colour: unknown key"),
        ({"scenario": None}, "scenario"),
        ({"world": "mujoco"}, "world: must be one of virtual, pymunk"),
        ({"law": "newton"}, "law: must be one of paper, contact-spring"),
        ({"timing": {"control_period": 0.05, "planner_dt": 0.03}}, "timing.control_period"),
        ({"timing": {"max_cycles": 0}}, "timing.max_cycles"),
        ({"success": {"position_tolerance": -1}}, "success.position_tolerance"),
        ({"reward": {"effort": -0.5}}, "reward.effort"),
        ({"action": {"residual_scale": 0}}, "action.residual_scale"),
        ({"randomise": {"target": {"x": [0.3, 0.1]}}}, "randomise.target.x"),
        ({"randomise": {"target": {"z": [0, 1]}}}, "randomise.target"),
        ({"randomise": {"shuffle": True}}, "randomise.shuffle: unknown key"),
        ({"randomise": {"joint_failure": {"time": [3.0, 1.0]}}}, "randomise.joint_failure.time"),
    ],
)
def test_bad_task_files_are_refused_naming_the_field(tmp_path, change, field):
    raw = {**MY_TASK, **change}
    if raw.get("scenario") is None:
        raw.pop("scenario")
    path = _write(tmp_path, raw)
    with pytest.raises(ConfigError) as err:
        load_task(path)
    assert str(path) in str(err.value)
    assert field in str(err.value)


def test_missing_scenario_file_names_it(tmp_path):
    with pytest.raises(ConfigError, match="nowhere.yaml"):
        load_task(_write(tmp_path, {**MY_TASK, "scenario": "nowhere.yaml"}))


def test_arm_clearance_is_the_smallest_distance_between_arms_and_to_the_box():
    """The compiled clearance gives exactly the number of a brute-force numpy evaluation: every
    pair of sample points of two arms (np.linalg.norm), and every inner link point's distance to
    the box in its frame, plus half the clearance."""
    from vd_env.geometry import in_box_frame
    from vd_env.kinematics import joint_positions
    from vd_env.tasks.episodes import _SAMPLES_PER_LINK, CLEARANCE, arm_clearance

    rng = np.random.default_rng(0)
    s = (np.arange(_SAMPLES_PER_LINK) + 0.5) / _SAMPLES_PER_LINK
    for task in ("CarryPhysics", "CarryFourArm"):
        sc = load_task(task).scenario
        w, h = sc.object_size
        for T in (1, 7, 60):
            q = rng.normal(size=(T, sc.n_arms, sc.max_joints)) * 2
            pose = np.column_stack([rng.normal(size=(T, 2)) * 0.3, rng.normal(size=T)])
            points, inner = [], []
            for i, arm in enumerate(sc.arms):
                pts = joint_positions(arm.base, np.asarray(arm.links), q[:, i, : arm.n_joints])
                seg = pts[:, :-1, None, :] + s[None, None, :, None] * (pts[:, 1:, None, :] - pts[:, :-1, None, :])
                points.append(seg.reshape(T, -1, 2))
                inner.append(seg[:, :-1].reshape(T, -1, 2))
            brute = min(float(np.linalg.norm(a[:, :, None, :] - b[:, None, :, :], axis=3).min())
                        for k, a in enumerate(points) for b in points[k + 1:])
            for pts in inner:
                x, y = in_box_frame(pts, pose)
                gap = np.hypot(np.maximum(np.abs(x) - w / 2, 0.0), np.maximum(np.abs(y) - h / 2, 0.0))
                brute = min(brute, float(gap.min()) + CLEARANCE / 2)
            assert arm_clearance(sc, q, pose) == brute


def test_a_passable_post_is_read_from_the_yaml_and_a_bad_one_named(tmp_path):
    post = {"size": 0.06, "offset": 0.13, "along": [0.5, 0.8]}
    raw = {**MY_TASK, "world": "pymunk", "randomise": {**MY_TASK["randomise"], "collision_free": True}}
    spec = load_task(_write(tmp_path, {**raw, "physics": {"obstacle": {**post, "passable": True}}}))
    assert spec.physics.obstacle.passable
    assert not load_task(_write(tmp_path, {**raw, "physics": {"obstacle": post}})).physics.obstacle.passable
    with pytest.raises(ConfigError, match=r"physics\.obstacle\.passable: must be true or false"):
        load_task(_write(tmp_path, {**raw, "physics": {"obstacle": {**post, "passable": "yes"}}}))


def test_a_scenario_override_loads_the_file_and_a_bad_one_is_named():
    from vd_env.tasks import make_task

    assert make_task("CarryFourArm", version=1, scenario="four_arm_apart").scenario.name == "four-arm-apart"
    with pytest.raises(ConfigError, match=r"scenario: no scenario file 'nowhere'"):
        make_task("Carry", scenario="nowhere")
    with pytest.raises(ConfigError, match="scenario: must be a scenario file's name or path"):
        make_task("Carry", scenario=5)


def test_a_collision_free_override_must_be_a_boolean():
    from vd_env.tasks import make_task

    assert make_task("Carry", version=1, collision_free=True).randomise.collision_free
    with pytest.raises(ConfigError, match="collision_free: must be true or false"):
        make_task("Carry", collision_free=1)
