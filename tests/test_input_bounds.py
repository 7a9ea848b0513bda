"""Every quantity that sets work, memory or a division is bounded, and refused by name.

The classes of input a fault campaign found accepted and then failing deep inside: whole
numbers too large for a float, times shorter than the step that integrates them, settings
that make one step take minutes or a batch exhaust memory, special files as configs, the AEC
env's misuse. Each refusal is one line naming the field (``vd_env.validation``).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest

import vd_env  # noqa: F401  (registers the ids)
from vd_env import multi_arm_v0
from vd_env.planner import Planner
from vd_env.resources import CONFIG_DIR, TASK_DIR
from vd_env.scenario import ConfigError, load_scenario
from vd_env.tasks import load_task

FIG5_TEXT = (CONFIG_DIR / "paper_fig5.yaml").read_text()
FIG6C_TEXT = (CONFIG_DIR / "paper_fig6c.yaml").read_text()
FIG5 = load_scenario(CONFIG_DIR / "paper_fig5.yaml")
HUGE = 10**400


def _write(tmp_path, text, name="case.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# ----------------------------------------------------------------------------- huge whole numbers
@pytest.mark.parametrize("override, field", [
    ({"residual_scale": HUGE}, "action.residual_scale"),
    ({"absolute_scale": -HUGE}, "action.absolute_scale"),
    ({"max_cycles": HUGE}, "timing.max_cycles"),
    ({"hold_time": HUGE}, "success.hold_time"),
    ({"control_period": HUGE}, "timing.control_period"),
    ({"progress": HUGE}, "reward.progress"),
    ({"inertia": [HUGE, 50, 50]}, "inertia[0]"),
])
@pytest.mark.parametrize("kind", ["parallel", "gymnasium", "vector"])
def test_huge_whole_numbers_are_refused_by_name(kind, override, field):
    make = {
        "parallel": lambda: multi_arm_v0.parallel_env(task="Carry", **override),
        "gymnasium": lambda: gymnasium.make("vd_env/Carry-v1", **override),
        "vector": lambda: gymnasium.make_vec("vd_env/Carry-v1", num_envs=2, vectorization_mode="vector_entry_point",
                                             **override),
    }[kind]
    with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")) as info:
        make()
    assert "digits" in str(info.value) or "at most" in str(info.value)


@pytest.mark.parametrize("inertia, match", [
    (["50", "50", "50"], r"inertia\[0\]: must be a number, got str"),
    ([True] * 3, r"inertia\[0\]: must be a number, got bool"),
    ([1e300] * 3, r"inertia\[0\]: must be at most 1e\+09"),
    ([1e-300] * 3, r"inertia\[0\]: must be at least 1e-06"),
    ("abc", "must be 'auto' or three positive numbers"),
    ([50, 50], "must be 'auto' or three positive numbers"),
])
def test_inertia_override_is_checked_by_type_and_range(inertia, match):
    with pytest.raises(ConfigError, match=match):
        multi_arm_v0.parallel_env(task="Carry", inertia=inertia)


def test_bools_and_strings_are_not_numbers():
    for value in (True, "5", None):
        with pytest.raises(ConfigError, match="action.residual_scale: must be a number"):
            multi_arm_v0.parallel_env(task="Carry", residual_scale=value)
    with pytest.raises(ConfigError, match="timing.max_cycles: must be a whole number"):
        multi_arm_v0.parallel_env(task="Carry", max_cycles=12.5)
    assert multi_arm_v0.parallel_env(task="Carry", max_cycles=12.0).max_cycles == 12  # YAML's 12.0 is 12


# ----------------------------------------------------------------------------- times
@pytest.mark.parametrize("edit, match", [
    (("  inertia: [50.0, 50.0, 50.0]", "  arrival_time: 1.0e-200\n  inertia: [50.0, 50.0, 50.0]"),
     r"task_point.arrival_time: 1e-200 s is shorter than dt \(0.01 s\)"),
    (("  inertia: [50.0, 50.0, 50.0]", "  arrival_time: 1.0e+300\n  inertia: [50.0, 50.0, 50.0]"),
     "task_point.arrival_time: must be at most"),
    (("  inertia: [50.0, 50.0, 50.0]", "  arrival_time: 5.0e+5\n  inertia: [50.0, 50.0, 50.0]"),
     "task_point.arrival_time: 500000 s is beyond the longest time accepted, 100000 s"),
    (("dt: 0.01 ", "dt: 1.0e-300 "), r"dt: 1e-300 s is shorter than the shortest step accepted \(1e-06 s\)"),
    (("duration: 10.0 ", "duration: 1.0e+300 "), "duration: must be at most"),
    (("duration: 10.0 ", "duration: 0.001 "), r"duration: 0.001 s is shorter than dt \(0.01 s\)"),
    (("K: [100, 100, 100]", "K: [1.0e-300, 100, 100]"), r"K\[0\]: must be at least 1e-06"),
    (("B: [10, 10, 10, 10]", "B: [10, 1.0e-300, 10, 10]"), r"B\[1\]: must be at least 1e-06"),
    (("grasp: [-0.1, 0.0, 0.0]", "grasp: [1.0e+200, 0.0, 0.0]"), r"grasp\[0\]: must be at most 1000 in magnitude"),
    (("links: [0.4, 0.4, 0.4, 0.4]", "links: [1.0e+200, 0.4, 0.4, 0.4]"), r"links\[0\]: must be at most 1000"),
    (("name: paper-fig5", "name: ''"), "name: must be a non-empty string"),
])
def test_scenario_numbers_are_bounded(tmp_path, edit, match):
    assert edit[0] in FIG5_TEXT
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way to the refusal
        with pytest.raises(ConfigError, match=match):
            load_scenario(_write(tmp_path, FIG5_TEXT.replace(edit[0], edit[1], 1)))


def test_a_relative_motion_spans_at_least_one_step(tmp_path):
    assert "duration: 2.0" in FIG6C_TEXT
    with pytest.raises(ConfigError, match=r"relative_motion.duration: 1e-200 s is shorter than dt"):
        load_scenario(_write(tmp_path, FIG6C_TEXT.replace("duration: 2.0", "duration: 1.0e-200")))


def test_the_planner_refuses_a_time_shorter_than_its_step():
    """A scenario built in code (no loader) with a tiny arrival time used to raise
    ZeroDivisionError out of the kernel (``Planner.diagnostics``, ``vd-env plan``)."""
    with pytest.raises(ValueError, match=r"task_point.arrival_time: 1e-200 s is shorter than the planner's dt"):
        Planner(dataclasses.replace(FIG5, arrival_time=1e-200))
    with pytest.raises(ValueError, match="shorter than the planner's dt"):
        Planner(dataclasses.replace(FIG5, arrival_time=0.02), dt=0.05)
    with pytest.raises(ValueError, match="dt: 1e-09 s is shorter than the shortest step accepted"):
        Planner(FIG5, dt=1e-9)
    with pytest.raises(ValueError, match="dt: must be a finite number of ordinary size"):
        Planner(FIG5, dt=HUGE)
    Planner(dataclasses.replace(FIG5, arrival_time=0.05), dt=0.05)  # one step is enough


def test_task_times_are_checked_against_the_env_step():
    """The env integrates with ``timing.planner_dt``, not the scenario's dt: an arrival time
    shorter than it is refused when the task is built."""
    from vd_env.tasks import make_task
    from vd_env.tasks.spec import validate_task

    spec = make_task("CarryOnTime")
    short = dataclasses.replace(spec, scenario=dataclasses.replace(spec.scenario, arrival_time=0.01))
    with pytest.raises(ConfigError, match=r"t: scenario: task_point.arrival_time: 0.01 s is shorter than "
                                          r"timing.planner_dt \(0.05 s\)"):
        validate_task(short, "t")


# ----------------------------------------------------------------------------- work and memory
@pytest.mark.parametrize("override, match", [
    ({"planner_dt": 1e-9}, "timing.planner_dt: 1e-09 s is shorter than the shortest step accepted"),
    ({"planner_dt": 1e-5}, r"5000 steps per control step; at most 1000 are allowed"),
    ({"control_period": 1e6}, "timing.control_period: 1e\\+06 s is beyond the longest time accepted, 10 s"),
])
def test_work_per_step_is_bounded(override, match):
    with pytest.raises(ConfigError, match=match):
        multi_arm_v0.parallel_env(task="Carry", **override)
    # within the bounds: 5 s of 0.05 s RK4 steps is 100 per control step
    assert multi_arm_v0.parallel_env(task="Carry", control_period=5.0).core.world.substeps == 100


def test_physics_step_is_bounded_at_load(tmp_path):
    text = (TASK_DIR / "CarryPhysics.yaml").read_text().replace("../", str(CONFIG_DIR) + "/")
    assert "torque_limit: 30.0" in text
    bad = text.replace("torque_limit: 30.0", "torque_limit: 30.0, dt: 1.0e-6")
    with pytest.raises(ConfigError, match=r"physics.params.dt = 0.05 / 1e-06 s is 50000 .* at most 5000"):
        load_task(_write(tmp_path, bad, "t.yaml"))
    with pytest.raises(ConfigError, match=r"physics.params: dt must be at least 1e-06 s, got 1e-09"):
        load_task(_write(tmp_path, text.replace("torque_limit: 30.0", "torque_limit: 30.0, dt: 1.0e-9"), "u.yaml"))


def test_a_batch_that_cannot_fit_is_refused_before_allocating():
    with pytest.raises(ValueError, match=r"num_envs: 100000000 copies need about .* GiB .* use at most \d+ copies"):
        gymnasium.make_vec("vd_env/Carry-v1", num_envs=10**8, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="num_envs: 1000000 copies"):
        gymnasium.make_vec("vd_env/CarryPhysics-v1", num_envs=10**6, vectorization_mode="vector_entry_point")


@pytest.mark.parametrize("options, match", [
    ("abc", "world_options: must be a dict of keyword arguments"),
    (5, "world_options: must be a dict of keyword arguments"),
    ({1: 2}, "world_options: must be a dict of keyword arguments"),
])
def test_world_options_must_be_a_mapping(options, match):
    with pytest.raises(TypeError, match=match):
        multi_arm_v0.parallel_env(task="Carry", world_options=options)


# ----------------------------------------------------------------------------- files
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX FIFOs")
def test_a_fifo_is_refused_as_a_config_without_blocking(tmp_path):
    fifo = tmp_path / "f.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ConfigError, match=r"f.yaml: is a FIFO \(named pipe\); give a regular file"):
        load_scenario(fifo)
    with pytest.raises(ConfigError, match="is a FIFO"):
        load_task(fifo)
    with pytest.raises(ConfigError, match="is a folder"):
        load_scenario(tmp_path)
    for argv in (["check", str(fifo)], ["plan", str(fifo), "--out", str(tmp_path / "x.npz")],
                 ["render", str(fifo), "--out", str(tmp_path / "x.png")],
                 ["plan", "paper_fig5", "--duration", "0.1", "--out", str(_fifo(tmp_path, "o.npz"))]):
        result = subprocess.run([sys.executable, "-m", "vd_env.cli", *argv], capture_output=True, text=True,
                                timeout=120)
        assert result.returncode == 2, (argv, result.stderr)
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(lines) == 1 and lines[0].startswith("vd-env: error:"), (argv, result.stderr)


def _fifo(tmp_path, name):
    path = tmp_path / name
    os.mkfifo(path)
    return path


def test_bench_seconds_are_bounded():
    from vd_env import bench

    with pytest.raises(ValueError, match="--seconds .*: must be at most 600"):
        bench.run({"planner"}, seconds=1e300)


def test_a_huge_grasp_gives_one_line_on_the_command_line(tmp_path):
    config = _write(tmp_path, FIG5_TEXT.replace("grasp: [-0.1, 0.0, 0.0]", "grasp: [1.0e+200, 0.0, 0.0]"))
    result = subprocess.run([sys.executable, "-m", "vd_env.cli", "check", str(config)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "grasp[0]: must be at most 1000 in magnitude" in lines[0], result.stderr


# ----------------------------------------------------------------------------- the AEC env
@pytest.mark.parametrize("make", [multi_arm_v0.env, multi_arm_v0.raw_env])
def test_the_aec_env_refuses_misuse_like_the_parallel_env(make):
    env = make(task="Carry", max_cycles=2)
    zero = np.zeros(env.action_space("arm_0").shape, np.float32)
    with pytest.raises(RuntimeError, match=r"step\(\) called before reset\(\); call reset\(\) first"):
        env.step(zero)
    with pytest.raises(RuntimeError, match=r"observe\(\) called before reset\(\)"):
        env.observe("arm_0")
    env.reset(seed=0)
    turns = 0
    for agent in env.agent_iter():
        _, _, term, trunc, _ = env.last()
        if term or trunc:
            if turns < 100:
                with pytest.raises(ValueError, match=f"agent '{agent}' is done .* its turn takes None"):
                    env.step(zero)
            env.step(None)
        else:
            env.step(zero)
        turns += 1
    assert turns == 3 * 2 + 3  # two rounds of three turns, then each agent's dead step
    with pytest.raises(RuntimeError, match=r"step\(\) called on a finished episode; call reset\(\) first"):
        env.step(zero)
    with pytest.raises(RuntimeError, match=r"step\(\) called on a finished episode"):
        env.step(None)


def test_max_cycles_is_forwarded_on_the_aec_env():
    for make in (multi_arm_v0.env, multi_arm_v0.raw_env):
        env = make(task="Carry", max_cycles=7)
        assert env.max_cycles == 7
        env.max_cycles = 3
        assert env.unwrapped.max_cycles == 3 and env.unwrapped.task.timing.max_cycles == 3
        env.reset(seed=1)
        rounds = 0
        while env.agents:
            for _ in range(len(env.agents)):
                _, _, term, trunc, _ = env.last()
                env.step(None if term or trunc else np.zeros(env.action_space(env.agent_selection).shape, np.float32))
            rounds += 1
        assert rounds == 3 + 1  # three steps, then the round of dead steps


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX FIFOs")
def test_a_fifo_is_refused_as_a_policy(tmp_path):
    from baselines.policies import load_policy

    for name in ("actor.npz", "model.zip"):
        fifo = _fifo(tmp_path, name)
        with pytest.raises(ValueError, match="is a FIFO"):
            load_policy(fifo)
    result = subprocess.run([sys.executable, "-m", "baselines.evaluation", "Carry", "--policy", str(fifo),
                             "--episodes", "1"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "--policy: " in result.stderr and "is a FIFO" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_physics_world_bounds_its_own_inputs():
    from vd_env.worlds.pymunk.params import PhysicsParams

    with pytest.raises(ValueError, match="object_mass must be at least 0.001 kg, got 1e-12"):
        PhysicsParams(object_mass=1e-12)
    with pytest.raises(ValueError, match="dt must be at least 1e-06 s"):
        PhysicsParams(dt=1e-9)
    with pytest.raises(TypeError, match=r"world_options: 'substeps' is not an option of the pymunk world; "
                                        r"it takes grasp_types, num_threads, params"):
        multi_arm_v0.parallel_env(task="CarryPhysics", world_options={"substeps": 5})
    with pytest.raises(ValueError, match=r"control_period / params.dt = 0.05 / 1e-06 s is 50000 steps .* at most 5000"):
        multi_arm_v0.parallel_env(task="CarryPhysics", world_options={"params": PhysicsParams(dt=1e-6)})
