"""One set of input rules (vd_env.validation): the same bad value gets the same refusal, in the
same words, from a task override, a scenario file, the command line, a training config and a
benchmark suite file; and a whole number written as a float (3.0) is 3 in every one of them."""

from __future__ import annotations

import copy

import pytest
import yaml

from baselines.suite import SuiteError, load_suite
from baselines.train import TrainConfigError, validate_config
from vd_env.cli import build_parser
from vd_env.resources import config_path
from vd_env.scenario import ConfigError, scenario_from_dict
from vd_env.tasks import make_task

FIG5 = yaml.safe_load(config_path("paper_fig5").read_text())


def task_refusal(field: str, value) -> str:
    with pytest.raises(ConfigError) as info:
        make_task("Carry", **{field: value})
    return str(info.value)


def scenario_refusal(edit) -> str:
    raw = copy.deepcopy(FIG5)
    edit(raw)
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(raw, "fig5.yaml")
    return str(info.value)


def cli_refusal(capsys, *args: str) -> str:
    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(list(args))
    assert info.value.code == 2
    return capsys.readouterr().err


def train_refusal(**raw) -> str:
    with pytest.raises(TrainConfigError) as info:
        validate_config({"task": "Carry", **raw}, "cfg.yaml")
    return str(info.value)


def suite_refusal(tmp_path, text: str) -> str:
    path = tmp_path / "suite.yaml"
    path.write_text(text + "\n")
    with pytest.raises(SuiteError) as info:
        load_suite(path)
    return str(info.value)


def set_fixed_joint(value):
    def edit(raw):
        raw["arms"][0]["fixed_joints"] = [value]

    return edit


def set_dt(value):
    def edit(raw):
        raw["dt"] = value

    return edit


def test_a_fractional_whole_number_is_refused_in_the_same_words_everywhere(capsys, tmp_path):
    words = "must be a whole number, got 2.5"
    refusals = {
        "task override": task_refusal("max_cycles", 2.5),
        "scenario": scenario_refusal(set_fixed_joint(2.5)),
        "command line": cli_refusal(capsys, "render", "Carry", "--out", "x.gif", "--max-steps", "2.5"),
        "training config": train_refusal(total_timesteps=2.5),
        "suite": suite_refusal(tmp_path, "episodes: 2.5"),
    }
    fields = {"task override": "timing.max_cycles: ", "scenario": "arms[0] (arm_0).fixed_joints[0]: ",
              "command line": "--max-steps: ", "training config": "cfg.yaml: total_timesteps: ",
              "suite": "suite.yaml: episodes: "}
    for source, message in refusals.items():
        assert fields[source] + words in message, (source, message)


def test_a_whole_number_written_as_a_float_is_that_number_everywhere(tmp_path):
    assert make_task("Carry", max_cycles=40.0).timing.max_cycles == 40
    raw = copy.deepcopy(FIG5)
    raw["arms"][0]["fixed_joints"] = [3.0]
    assert scenario_from_dict(raw, "fig5.yaml").arms[0].fixed_joints == (3,)
    args = build_parser().parse_args(["render", "Carry", "--out", "x.gif", "--max-steps", "3.0", "--seed", "7.0"])
    assert (args.max_steps, args.seed) == (3, 7) and type(args.max_steps) is int
    cfg = validate_config({"task": "Carry", "total_timesteps": 4096.0, "policy_kwargs": {"net_arch": [64.0, 64]}})
    assert cfg["total_timesteps"] == 4096 and type(cfg["total_timesteps"]) is int
    assert cfg["policy_kwargs"]["net_arch"] == [64, 64]
    path = tmp_path / "suite.yaml"
    path.write_text("episodes: 3.0\nepisode_seed: 5.0\n")
    suite = load_suite(path)
    assert (suite.episodes, suite.episode_seed) == (3, 5) and type(suite.episodes) is int


def test_below_the_minimum_is_refused_in_the_same_words_everywhere(capsys, tmp_path):
    words = "must be at least 1, got 0"
    assert "timing.max_cycles: " + words in task_refusal("max_cycles", 0)
    assert "--max-steps: " + words in cli_refusal(capsys, "render", "Carry", "--out", "x.gif", "--max-steps", "0")
    assert "total_timesteps: " + words in train_refusal(total_timesteps=0)
    assert "episodes: " + words in suite_refusal(tmp_path, "episodes: 0")


def test_a_negative_time_is_refused_in_the_same_words_everywhere(capsys):
    words = "must be positive, got -1"
    assert "timing.control_period: " + words in task_refusal("control_period", -1)
    assert "fig5.yaml: dt: " + words in scenario_refusal(set_dt(-1))
    assert "--dt: " + words in cli_refusal(capsys, "plan", "paper_fig5", "--out", "x.npz", "--dt", "-1")


def test_a_bool_or_a_word_is_not_a_number_anywhere(capsys):
    assert "action.residual_scale: must be a number, got bool True" in task_refusal("residual_scale", True)
    assert "fig5.yaml: dt: must be a number, got bool True" in scenario_refusal(set_dt(True))
    assert "init_log_std: must be a number, got bool True" in train_refusal(init_log_std=True)
    words = "must be a number, got str 'abc'"
    assert "action.residual_scale: " + words in task_refusal("residual_scale", "abc")
    assert "--dt: " + words in cli_refusal(capsys, "plan", "paper_fig5", "--out", "x.npz", "--dt", "abc")
    assert "init_log_std: " + words in train_refusal(init_log_std="abc")


def test_a_choice_outside_its_set_is_refused_in_the_same_words_everywhere(tmp_path):
    assert "cfg.yaml: algo: must be one of ppo, sac, got 'dqn'" in train_refusal(algo="dqn")
    message = suite_refusal(tmp_path, "rows: [{id: a, trainer: benchmarl, algorithm: dqn, tasks: [Carry], budget: 5}]")
    assert "rows[0].algorithm: must be one of mappo, ippo, masac, got 'dqn'" in message

    def bad_contact(raw):
        raw["arms"][0]["contact"] = "glue"

    assert "arms[0] (arm_0).contact: must be one of rigid, point, relative, got 'glue'" in scenario_refusal(bad_contact)
