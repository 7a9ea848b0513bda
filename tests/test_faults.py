"""Faults and bad input: nothing non-finite leaves an env, bad files and bad calls are
refused with short messages naming the field, never a traceback.  The long form of this
campaign is ``python -m baselines.faults`` (see docs/robustness.md)."""

from __future__ import annotations

import math
import re
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from baselines import faults
from vd_env.cli import main
from vd_env.env.core import STATE_LIMIT
from vd_env.env.gym import MultiArmGymEnv, MultiArmVectorEnv
from vd_env.env.parallel import parallel_env
from vd_env.resources import CONFIG_DIR, TASK_DIR
from vd_env.scenario import ConfigError, load_scenario, scenario_from_dict
from vd_env.tasks import load_task, make_task
from vd_env.yamlio import MAX_MESSAGE

ROOT = Path(__file__).resolve().parent.parent
FIG5 = (CONFIG_DIR / "paper_fig5.yaml").read_text()
CARRY = (TASK_DIR / "Carry.yaml").read_text().replace("../paper_fig5.yaml", "paper_fig5")
FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _write(tmp_path, text: str | bytes, name: str = "x.yaml") -> Path:
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


#: What a loader may allocate (traced by tracemalloc) before it refuses a bomb or a huge file:
#: a few MB, where expanding the alias bomb would take GB and reading the big files 50 MB.
REFUSAL_BYTES = 8 * 2**20


def _refused(loader, path, match: str, *, max_bytes: int | None = None) -> str:
    """``loader(path)`` raises a ConfigError matching ``match`` with a short message; with
    ``max_bytes``, having allocated at most that much: refused before it was read or built."""
    if max_bytes is not None:
        tracemalloc.start()
    try:
        with pytest.raises(ConfigError, match=match) as info:
            loader(path)
        if max_bytes is not None:
            peak = tracemalloc.get_traced_memory()[1]
            assert peak <= max_bytes, f"{peak / 2**20:.1f} MB allocated before refusing {path.name}"
    finally:
        if max_bytes is not None:
            tracemalloc.stop()
    message = str(info.value)
    assert len(message) < MAX_MESSAGE + 200, message[:300]
    return message


def _task(tmp_path, text: str):
    return load_task(_write(tmp_path, text))


def _task_refused(tmp_path, text: str, match: str) -> str:
    return _refused(load_task, _write(tmp_path, text), match)


# ----------------------------------------------------------------------------- non-finite outputs
def test_nan_obstacle_offset_is_refused_at_load(tmp_path):
    text = (TASK_DIR / "CarryObstacle.yaml").read_text().replace("../paper_fig5.yaml", "paper_fig5")
    text = text.replace("offset: 0.13", "offset: .nan")
    _task_refused(tmp_path, text, r"physics\.obstacle\.offset: must be finite")


@pytest.mark.parametrize("edit, match", [
    (("along: [0.5, 0.8]", "along: [0.5, 800]"), r"physics\.obstacle\.along: fractions"),
    (("offset: 0.13", "offset: 5.0"), r"physics\.obstacle\.offset: .* never in the box's way"),
])
def test_an_obstacle_that_no_draw_can_place_is_refused(tmp_path, edit, match):
    text = (TASK_DIR / "CarryObstacle.yaml").read_text().replace("../paper_fig5.yaml", "paper_fig5")
    assert edit[0] in text
    _task_refused(tmp_path, text.replace(*edit), match)


@pytest.mark.parametrize("override, match", [
    ({"residual_scale": 1e40}, "residual_scale"), ({"absolute_scale": 1e-37}, "absolute_scale"),
    ({"residual_scale": float("inf")}, "residual_scale"), ({"position_scale": 1e-300}, "position_scale"),
    ({"progress": 1e300}, "progress"),
])
def test_scales_that_overflow_float32_are_refused_when_the_env_is_made(override, match):
    with pytest.raises(ConfigError, match=match):
        parallel_env(**override)


def test_gym_env_refuses_a_step_after_the_end():
    env = MultiArmGymEnv(max_cycles=2)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape))
    *_, truncated, _ = env.step(np.zeros(env.action_space.shape))
    assert truncated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(env.action_space.shape))
    env.reset(seed=1)  # and a reset starts again
    env.step(np.zeros(env.action_space.shape))


@pytest.mark.parametrize("compiled", [False, True])
def test_the_guard_covers_everything_observed(monkeypatch, compiled):
    """A copy whose velocity (not only pose, q or lambda) blows up is failed and observed as zeros
    (the compiled step through the state it senses, the numpy oracle through the world's snapshot)."""
    from oracles.numpy_step import numpy_step

    if compiled:
        env = MultiArmGymEnv()
    else:
        with numpy_step(monkeypatch):
            env = MultiArmGymEnv()
    env.reset(seed=0)
    world = env.core.world
    assert (env.core.fast is not None) == compiled
    if compiled:
        world.state.qd[:] = 1e300 * world.state.active
    else:
        real = world.snapshot

        def exploding():
            snap = real()
            snap.qd[:] = 1e300
            snap.tau[:] = np.inf
            return snap

        monkeypatch.setattr(world, "snapshot", exploding)
    obs, reward, terminated, _, info = env.step(np.zeros(env.action_space.shape))
    assert obs.dtype == np.float32 and np.isfinite(obs).all()
    assert math.isfinite(reward) and terminated and info["failed"]
    assert all(math.isfinite(v) for k, v in info.items() if isinstance(v, float) and k != "time_to_target")


@FAST
@given(scale=st.floats(1e-6, 1e6), mode=st.sampled_from(["residual", "absolute"]),
       value=st.floats(-1e300, 1e300), seed=st.integers(0, 2**16))
def test_adversarial_actions_never_leak_non_finite_values(scale, mode, value, seed):
    key = "residual_scale" if mode == "residual" else "absolute_scale"
    env = MultiArmVectorEnv(num_envs=2, action_mode=mode, max_cycles=6, **{key: scale})
    obs, infos = env.reset(seed=seed)
    assert faults._finite_outputs(obs, infos)
    rng = np.random.default_rng(seed)
    for k in range(8):
        action = (
            np.full(env.action_space.shape, value) if k % 2 else faults._adversarial(rng, env.action_space.shape, k)
        )
        obs, reward, _, _, infos = env.step(action)
        assert obs.dtype == np.float32 and np.isfinite(obs).all()
        assert np.isfinite(reward.astype(np.float32)).all()
        assert faults._finite_outputs(infos)
    assert np.abs(env.core.snap.qd).max() <= STATE_LIMIT


# ----------------------------------------------------------------------------- the loaders
def _bomb() -> str:
    text = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    prev = "a"
    for c in "bcdefghi":
        text += f"{c}: &{c} [" + ",".join([f"*{prev}"] * 9) + "]\n"
        prev = c
    return text


@pytest.mark.parametrize("loader", [load_scenario, load_task], ids=["scenario", "task"])
def test_an_alias_bomb_is_refused_before_it_is_expanded(tmp_path, loader):
    path = _write(tmp_path, _bomb())
    assert path.stat().st_size < 1024  # 9**9 values once expanded
    _refused(loader, path, "aliases are expanded", max_bytes=REFUSAL_BYTES)


def test_big_files_and_arrays_are_refused_before_they_are_read_or_built(tmp_path):
    links = FIG5.replace("links: [0.4, 0.4, 0.4, 0.4]", "links: [" + ", ".join(["0.01"] * 20000) + "]", 1)
    _refused(load_scenario, _write(tmp_path, links, "a.yaml"), r"values once aliases are expanded",
             max_bytes=REFUSAL_BYTES)
    links = FIG5.replace("links: [0.4, 0.4, 0.4, 0.4]", "links: [" + ", ".join(["0.01"] * 1000) + "]", 1)
    _refused(load_scenario, _write(tmp_path, links, "a2.yaml"), r"links: has 1000 entries; at most 32")
    _refused(load_scenario, _write(tmp_path, "arms:\n  - links: [" + "0.1, " * 10_000_000 + "0.1]\n", "b.yaml"),
             "larger than", max_bytes=REFUSAL_BYTES)
    _refused(load_scenario, _write(tmp_path, "name: " + "x" * (50 * 1024 * 1024), "c.yaml"), "larger than",
             max_bytes=REFUSAL_BYTES)
    _refused(load_scenario, _write(tmp_path, FIG5.replace("name: paper-fig5", "name: " + "x" * 5000), "d.yaml"),
             "name: must be a non-empty string of at most 100")
    many = FIG5.replace("links: [0.4, 0.4, 0.4, 0.4]", "links: [" + ", ".join(["0.4"] * 30_000) + "]", 1)
    _refused(load_scenario, _write(tmp_path, many, "e.yaml"), "values once aliases are expanded")


def test_a_long_value_is_never_repeated_in_full(tmp_path):
    big = "x" * 100_000
    message = _refused(load_scenario, _write(tmp_path, FIG5.replace("dt: 0.01", f"dt: {big}")), "dt: must be a number")
    assert "xxxx..." in message or "..." in message


def test_deep_nesting_and_huge_integers(tmp_path):
    _refused(load_scenario, _write(tmp_path, "arms: " + "[" * 5000 + "]" * 5000, "a.yaml"), "not valid YAML|nested")
    _refused(load_scenario, _write(tmp_path, "a:\n" + "".join("  " * i + "b:\n" for i in range(1, 200)), "b.yaml"),
             "nested more than")
    _refused(load_scenario, _write(tmp_path, FIG5.replace("dt: 0.01", "dt: 1" + "0" * 400), "c.yaml"),
             r"dt: must be a finite number of ordinary size, got a whole number of 401 digits")
    expr = FIG5.replace(
        "target: [0.2, 0.25, 0.5235987755982988]", "target: [0.2, 0.25, '" + "(" * 300 + "pi" + ")" * 300 + "']"
    )
    _refused(load_scenario, _write(tmp_path, expr, "d.yaml"), r"task_point\.target\[2\]")


@pytest.mark.parametrize("content, what", [
    (bytes(range(256)) * 4, "binary"), (FIG5.encode("utf-16"), "UTF-16"), ("papér: 1".encode("latin-1"), "latin-1"),
])
@pytest.mark.parametrize("loader", [load_scenario, load_task], ids=["scenario", "task"])
def test_files_that_are_not_utf8_text_name_the_file(tmp_path, content, what, loader):
    path = _write(tmp_path, content, f"{what}.yaml")
    message = _refused(loader, path, "UTF-8|text file")
    assert str(path) in message


def test_the_task_loader_reports_yaml_syntax_errors(tmp_path):
    message = _task_refused(tmp_path, "name: [Carry\nscenario: : :\n", "not valid YAML")
    assert "\n" not in message


def test_repeated_keys_are_refused(tmp_path):
    _refused(load_scenario, _write(tmp_path, FIG5 + "dt: 0.02\n"), "repeated key 'dt'")
    _task_refused(tmp_path, CARRY.replace("timing:", "timing: {max_cycles: 5}\ntiming:"), "repeated key 'timing'")


@pytest.mark.parametrize(
    "edit, match",
    [
        (("scenario: paper_fig5", "scenario: 5"), r"scenario: must be the path"),
        (("randomise:\n", "randomise: 5\nx_randomise:\n"), r"randomise: must be a mapping"),
        (("x: [0.05, 0.3]", "x: [null, 0.3]"), r"randomise\.target\.x\[0\]: must be a number"),
        (("x: [0.05, 0.3]", "x: [a, 0.3]"), r"randomise\.target\.x\[0\]: must be a number"),
        (("  initial_pose:", "  joint_failure: {time: 5}\n  initial_pose:"), r"randomise\.joint_failure: must be"),
        (
            ("  initial_pose:", '  locked_joint: "no"\n  initial_pose:'),
            r"randomise\.locked_joint: must be true or false",
        ),
        (("  initial_pose:", '  collision_free: "false"\n  initial_pose:'), r"collision_free: must be true or false"),
        (("  initial_pose:", "  locked_joint: 1\n  initial_pose:"), r"locked_joint: must be true or false"),
        (("max_cycles: 300", "max_cycles: 1.7"), r"timing\.max_cycles: must be a whole number"),
        (("max_cycles: 300", "max_cycles: true"), r"timing\.max_cycles: must be a whole number"),
        (("position_tolerance: 0.01", "position_tolerance: true"), r"success\.position_tolerance: must be a number"),
        (
            ("control_period: 0.05, planner_dt: 0.05", "control_period: 0.5, planner_dt: 0.5"),
            r"timing\.planner_dt: 0.5 s is beyond RK4's stability limit .* every episode fails",
        ),
        (
            ("x: [0.05, 0.3], y: [0.05, 0.35]", "x: [3.0, 4.0], y: [3.0, 4.0]"),
            r"randomise\.target: out of reach.*centre",
        ),
        (("x: [0.05, 0.3]", "x: [0.05, 300.0]"), r"randomise: too few draws are feasible \(about 1 in"),
        (("  initial_pose:", "  joint_failure: {time: [20, 30]}\n  initial_pose:"), r"the joint would never fail"),
        (
            ("  initial_pose:", "  joint_failure: {time: [1, 1e300]}\n  initial_pose:"),
            r"joint_failure.time\[1\]: must be at most",
        ),
        (("name: Carry", "name: " + "C" * 10_000), r"name: must be a string of at most"),
    ],
)
def test_task_fields_are_checked(tmp_path, edit, match):
    old, new = edit
    assert old in CARRY, old
    text = CARRY.replace(old, new, 1)
    if "x_randomise" in text:  # drop the original randomise block
        text = re.sub(r"x_randomise:\n(  .*\n)*", "", text)
    _task_refused(tmp_path, text, match)


def test_a_target_range_out_of_reach_with_the_locked_joint(tmp_path):
    text = (TASK_DIR / "CarryLockedJoint.yaml").read_text().replace("../paper_fig5.yaml", "paper_fig5")
    _task(tmp_path, text)  # the shipped one loads
    far = re.sub(r"target: \{.*\}", "target: {x: [0.9, 0.9], y: [0.9, 0.9], phi: [0, 0]}", text)
    _task_refused(tmp_path, far, "out of reach")


def test_fixed_joints_must_be_a_list(tmp_path):
    text = (CONFIG_DIR / "paper_fig6a.yaml").read_text()
    assert re.search(r"fixed_joints: \[.*\]", text)
    bad = re.sub(r"fixed_joints: \[.*\]", "fixed_joints: 0", text, count=1)
    _refused(load_scenario, _write(tmp_path, bad), r"fixed_joints: must be a list of joint indices")


def test_implicit_multiplication_by_pi(tmp_path):
    sc = load_scenario(
        _write(tmp_path, FIG5.replace("0.5235987755982988", "'pi/6'").replace("3.141592653589793", "1pi"))
    )
    ref = load_scenario(CONFIG_DIR / "paper_fig5.yaml")
    assert sc.target == pytest.approx(ref.target) and sc.arms[1].grasp == pytest.approx(ref.arms[1].grasp)
    d = yaml.safe_load(FIG5)
    for text, value in (("4pi/3", 4 * math.pi / 3), ("0.5 pi", math.pi / 2), ("-2pi", -2 * math.pi), ("pi", math.pi)):
        d["task_point"]["target"] = [0.2, 0.25, text]
        assert scenario_from_dict(d).target[2] == pytest.approx(value)
    for text in ("pi pi", "4 pi pi", "pi4", "4pi(3)", "2**pi"):
        d["task_point"]["target"] = [0.2, 0.25, text]
        with pytest.raises(ConfigError, match=r"task_point\.target\[2\]"):
            scenario_from_dict(d)


def test_the_readme_scenario_example_reads():
    text = (ROOT / "docs" / "custom-tasks.md").read_text()  # the scenario reference (it was the README's)
    block = re.search(r"## Scenario files\s*```yaml\n(.*?)```", text, re.S).group(1)
    raw = yaml.safe_load(block)
    d = yaml.safe_load(FIG5)
    d["task_point"]["target"] = raw["task_point"]["target"]
    assert scenario_from_dict(d).target[2] == pytest.approx(math.pi / 6)
    start = raw["arms"][0]["relative_motion"]["start"]
    d["task_point"]["target"] = [0.2, 0.25, start[2]]
    assert scenario_from_dict(d).target[2] == pytest.approx(4 * math.pi / 3)


def test_physics_params_are_validated_at_load(tmp_path):
    text = (TASK_DIR / "CarryPhysics.yaml").read_text().replace("../paper_fig5.yaml", "paper_fig5")
    _task_refused(tmp_path, text.replace("grip_strength: 50.0", "grip_strength: 1" + "0" * 400), "grip_strength")
    _task_refused(tmp_path, text.replace("grip_strength: 50.0", "grip_strength: true"), "grip_strength")
    _task_refused(tmp_path, text.replace("grip_strength: 50.0", "solver_iterations: 1000000000"), "solver_iterations")
    _task_refused(tmp_path, text.replace("torque_limit: 30.0", "torque_limit: [1.0, 2.0]"), "torque_limit has 2 values")


def test_what_the_physics_world_would_refuse_is_refused_at_load(tmp_path):
    text = (TASK_DIR / "CarryFriction.yaml").read_text().replace("../paper_fig5.yaml", "paper_fig5")
    _task_refused(
        tmp_path, text.replace("[friction, friction, rigid]", "[friction, glue, rigid]"), "unknown grasp type 'glue'"
    )
    text = (TASK_DIR / "CarryPhysics.yaml").read_text().replace("../paper_fig5.yaml", "paper_fig5")
    _task_refused(
        tmp_path,
        text.replace("torque_limit: 30.0", "torque_limit: 30.0, dt: 0.003"),
        "whole multiple of physics.params.dt",
    )


def test_training_configs_use_the_same_reader(tmp_path):
    pytest.importorskip("stable_baselines3")
    from baselines.train import TrainConfigError, load_config

    smoke = (CONFIG_DIR / "train" / "smoke.yaml").read_text()
    for text, match in (
        (smoke + "seed: 1\n", "repeated key"),
        (_bomb(), "aliases"),
        (b"\xff\xfe\x00", "text file|UTF-8"),
        (smoke.replace("n_epochs: 2", "n_epochs: true"), "n_epochs"),
        (smoke.replace("n_epochs: 2", "n_epochs: 1" + "0" * 40), "n_epochs"),
        (smoke.replace("seed: 0", "seed: 1" + "0" * 400), "seed"),
        (smoke.replace("net_arch: [32, 32]", "net_arch: 5"), "net_arch"),
    ):
        with pytest.raises(TrainConfigError, match=match):
            load_config(_write(tmp_path, text))


@FAST
@given(data=st.data())
def test_random_valid_scenarios_load_or_are_refused_cleanly(data):
    """Random scenario dicts near the paper's: a Scenario or a ConfigError, nothing else."""
    d = yaml.safe_load(FIG5)
    for arm in d["arms"]:
        arm["base"] = [b + data.draw(st.floats(-0.3, 0.3)) for b in arm["base"]]
        n = data.draw(st.integers(1, 6))
        arm["links"] = [data.draw(st.floats(0.05, 0.6)) for _ in range(n)]
        arm["q_guess"] = [data.draw(st.floats(-3, 3)) for _ in range(n)]
        arm["B"] = [data.draw(st.floats(0.1, 50)) for _ in range(n)]
        arm["fixed_joints"] = data.draw(st.lists(st.integers(0, n - 1), max_size=2, unique=True))
    d["task_point"]["target"] = [data.draw(st.floats(-1, 1)), data.draw(st.floats(-1, 1)), data.draw(st.floats(-7, 7))]
    try:
        sc = scenario_from_dict(d)
    except ConfigError as exc:
        assert len(str(exc)) < MAX_MESSAGE + 200
        return
    assert all(len(a.q0) == a.n_joints for a in sc.arms)


_JUNK = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
                     lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=8), c, max_size=4),
                     max_leaves=12)


@FAST
@given(section=st.sampled_from(["timing", "randomise", "success", "reward", "action", "physics", "scenario", "law"]),
       value=_JUNK)
def test_random_junk_in_a_task_is_refused_cleanly(tmp_path, section, value):
    raw = yaml.safe_load(CARRY)
    raw[section] = value
    path = _write(tmp_path, yaml.safe_dump(raw), "junk.yaml")
    try:
        load_task(path)
    except ConfigError as exc:
        assert len(str(exc)) < MAX_MESSAGE + 200
        assert str(path) in str(exc)


# ----------------------------------------------------------------------------- command line
def _cli(argv, capsys) -> tuple[int, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return rc, err


@pytest.mark.parametrize(
    "argv, match",
    [
        (["plan", "paper_fig5", "--dt", "1e-9", "--out", "{tmp}/x.npz"], "plan runs at most 200000"),
        (
            ["plan", "paper_fig5", "--duration", "1e12", "--out", "{tmp}/x.npz"],
            "--duration: must be at most 100000, got 1e\\+12",
        ),
        (["plan", "paper_fig5", "--duration", "5000", "--out", "{tmp}/x.npz"], "plan runs at most 200000"),
        (["bench", "--suite", "planner", "--seconds", "1e300"], "--seconds: must be at most 600, got 1e\\+300"),
        (["render", "Carry", "--seed", "-1", "--out", "{tmp}/x.png"], "--seed: must be at least 0, got -1"),
        (["render", "Carry", "--frame", "-1000", "--out", "{tmp}/x.png"], "--frame: must be at least 0, got -1000"),
        (["render", "Carry", "--frame", "-1", "--out", "{tmp}/x.png"], "--frame: must be at least 0, got -1"),
        (["render", "Carry", "--max-steps", "-5", "--out", "{tmp}/x.png"], "--max-steps: must be at least 1, got -5"),
        (["bench", "--suite", "bogus"], "unknown suite"),
    ],
)
def test_cli_refuses_with_exit_2(argv, match, tmp_path, capsys):
    rc, err = _cli([a.replace("{tmp}", str(tmp_path)) for a in argv], capsys)
    assert rc == 2 and re.search(match, err), err
    assert err.strip().splitlines()[-1].startswith("vd-env")


def test_reproduce_without_matplotlib_names_the_plot_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib now raises ImportError
    rc, err = _cli(["reproduce", "--out", str(tmp_path / "r")], capsys)
    assert rc == 2 and "vd-env[plot]" in err and err.startswith("vd-env: error:")


def test_cli_check_of_a_bad_file_exits_2(tmp_path, capsys):
    for content in (_bomb(), FIG5.encode("utf-16"), FIG5 + "dt: 0.1\n"):
        rc, err = _cli(["check", str(_write(tmp_path, content))], capsys)
        assert rc == 2 and err.startswith("vd-env: error:") and len(err.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- env API
@pytest.mark.parametrize(
    "make", [lambda: MultiArmGymEnv(), lambda: MultiArmVectorEnv(num_envs=2)], ids=["gym", "vector"]
)
def test_step_before_reset_is_refused(make):
    env = make()
    with pytest.raises(RuntimeError, match=r"call reset\(\) first"):
        env.step(np.zeros(env.action_space.shape))


def test_parallel_step_before_reset_is_refused():
    with pytest.raises(RuntimeError, match=r"reset\(\)"):
        parallel_env().step({})


def test_vector_seeds():
    env = MultiArmVectorEnv(num_envs=2)
    a, _ = env.reset(seed=np.int64(5))
    b, _ = env.reset(seed=5)
    np.testing.assert_array_equal(a, b)
    env.reset(seed=[np.int64(1), None])
    for bad in ("a", 1.5, True, [1]):
        with pytest.raises((TypeError, ValueError), match="seed"):
            env.reset(seed=bad)


@pytest.mark.parametrize("task", [5, None, 1.5, ["Carry"]])
def test_a_task_that_is_not_a_name_is_refused_naming_task(task):
    with pytest.raises(TypeError, match="task"):
        parallel_env(task=task)
    with pytest.raises(TypeError, match="task"):
        make_task(task)


@pytest.mark.parametrize("num_envs", [None, 1.5, True, "2", [2]])
def test_num_envs_must_be_an_int(num_envs):
    with pytest.raises(TypeError, match="num_envs"):
        MultiArmVectorEnv(num_envs=num_envs)


_BAD = [
    ({"a": 1}, TypeError, "got a dict"), ("np.zeros(object)", TypeError, "Python objects"),
    ("np.ones(bool)", TypeError, "booleans"), ("np.full('0.5')", TypeError, "strings"),
    ("np.zeros(complex)", TypeError, "complex"), ("0.5", TypeError, "got a str"),
]


def _bad_action(spec, shape):
    if isinstance(spec, str) and spec.startswith("np."):
        return {"np.zeros(object)": np.zeros(shape, dtype=object), "np.ones(bool)": np.ones(shape, dtype=bool),
                "np.full('0.5')": np.full(shape, "0.5"), "np.zeros(complex)": np.zeros(shape, dtype=complex) + 1j}[spec]
    return spec


@pytest.mark.parametrize("value, error, match", _BAD)
def test_badly_typed_actions_are_refused(value, error, match):
    env = parallel_env()
    env.reset(seed=0)
    acts = {a: np.zeros(4) for a in env.agents}
    acts["arm_1"] = _bad_action(value, (4,))
    with pytest.raises(error, match=rf"agent 'arm_1'.*{match}"):
        env.step(acts)
    gym_env = MultiArmGymEnv()
    gym_env.reset(seed=0)
    with pytest.raises(error, match=match):
        gym_env.step(_bad_action(value, gym_env.action_space.shape))
    vec = MultiArmVectorEnv(num_envs=2)
    vec.reset(seed=0)
    with pytest.raises(error, match=match):
        vec.step(_bad_action(value, vec.action_space.shape))


@pytest.mark.parametrize("shape", [(1, 4), (4, 1), (8,), ()])
def test_parallel_actions_must_have_exactly_the_agents_shape(shape):
    env = parallel_env()
    env.reset(seed=0)
    acts = {a: np.zeros(4) for a in env.agents}
    acts["arm_2"] = np.zeros(shape)
    with pytest.raises(ValueError, match=r"agent 'arm_2' must be a float array of shape \(4,\)"):
        env.step(acts)


def test_a_list_instead_of_the_action_dict():
    env = parallel_env()
    env.reset(seed=0)
    with pytest.raises(TypeError, match="must be a dict mapping each agent"):
        env.step([np.zeros(4)] * 3)


# ----------------------------------------------------------------------------- the campaign
def test_a_small_campaign_is_clean():
    report = faults.campaign(cases=20, seed=3, long_steps=60, log=lambda m: None,
                             extra_kinds=[faults.training_configs()])
    for outcome in ("crash", "non-finite", "silent"):
        assert report.total(outcome) == 0, report.examples[outcome]
    # "slow" mixes the wall clock (which a busy machine stretches: the campaign reports it, the
    # tests do not judge it) with messages too long to read, which must not occur
    assert not [e for e in report.examples["slow"] if "character" in e], report.examples["slow"]
    table = report.table()
    assert "| **all** |" in table and "crashes" in table
