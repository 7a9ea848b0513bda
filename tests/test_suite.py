"""The benchmark suite: its file, its training commands, the seed aggregation and the
framework-free exported actor (no training here: that is hours, see docs/benchmark)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from baselines.evaluation import EpisodeResult
from baselines.policies import MLPPolicy, read_meta
from baselines.suite import (
    ARTIFACT,
    SuiteError,
    aggregate_seeds,
    iqm,
    load_suite,
    main,
    stratified_bootstrap,
    train_commands,
)

ROOT = Path(__file__).resolve().parents[1]
SUITE = ROOT / "configs" / "benchmark" / "learned.yaml"


def test_the_shipped_suite_covers_every_physics_task_with_three_seeds():
    """Every physics task has a learned row; MAPPO and IPPO on three tasks each; three seeds."""
    suite = load_suite(SUITE)
    by_id = {r.id: r for r in suite.rows}
    physics = {"CarryPhysics", "CarryHeavy", "CarryFriction", "CarryObstacle", "CarryDisturbance"}
    assert physics <= {t for r in suite.rows for t in r.tasks}
    assert len(by_id["mappo"].tasks) >= 3 and len(by_id["ippo"].tasks) >= 3
    assert all(len(r.seeds_for(t)) >= 3 for r in suite.rows for t in r.tasks)
    assert suite.episodes == 100 and suite.episode_seed == 10_000


def test_every_sb3_command_of_the_suite_makes_a_valid_training_config(tmp_path):
    """The --set overrides the suite passes are accepted by baselines.train's loader."""
    from baselines.train import load_config

    suite = load_suite(SUITE)
    for row in suite.rows:
        if row.trainer != "sb3":
            continue
        for task in row.tasks:
            (cmd,) = train_commands(row, task, 2, tmp_path, python="python", benchmarl_python="bm")
            assert cmd[:3] == ["python", "-m", "baselines.train"]
            sets = [cmd[k + 1] for k, c in enumerate(cmd) if c == "--set"]
            cfg = load_config(cmd[3], sets)
            assert cfg["task"] == task and cfg["seed"] == 2 and cfg["total_timesteps"] == row.budget_for(task)
            assert cfg["run_name"] == f"{row.id}_{task}_s2"
            if row.init_from:
                assert cfg["init_from"] == str(tmp_path / f"{row.init_from}_{task}_s2" / ARTIFACT["bc"])


BC_SUITE = """
rows:
  - {id: bc, trainer: bc, config: configs/train/ppo_absolute_carry.yaml, tasks: [Carry]}
  - {id: from_bc, trainer: sb3, config: configs/train/ppo_absolute_pointcontact_from_bc.yaml, init_from: bc,
     tasks: [Carry], budget: 1000}
"""


def test_benchmarl_and_bc_commands(tmp_path):
    suite = load_suite(SUITE)
    by_id = {r.id: r for r in suite.rows}
    (cmd,) = train_commands(by_id["mappo"], "CarryPhysics", 1, tmp_path, python="py", benchmarl_python="bm/python")
    assert cmd == ["bm/python", "-m", "baselines.benchmarl", "CarryPhysics", "--algorithm", "mappo", "--frames",
                   str(by_id["mappo"].budget_for("CarryPhysics")), "--seed", "1", "--out",
                   str(tmp_path / "mappo_CarryPhysics_s1"), "--quiet"]
    (tmp_path / "bc.yaml").write_text(BC_SUITE)
    bc_suite = load_suite(tmp_path / "bc.yaml")
    bc_row, from_bc = bc_suite.rows
    demos, bc = train_commands(bc_row, "Carry", 0, tmp_path, python="py", benchmarl_python="bm")
    assert demos[2] == "baselines.collect_demos" and bc[2] == "baselines.bc" and bc[-2:] == ["--seed", "0"]
    (ppo,) = train_commands(from_bc, "Carry", 2, tmp_path, python="py", benchmarl_python="bm")
    assert ppo[-1] == f"init_from={tmp_path / 'bc_Carry_s2' / 'bc_model.zip'}"


def test_init_from_must_name_a_bc_row(tmp_path):
    (tmp_path / "s.yaml").write_text(BC_SUITE.replace("init_from: bc", "init_from: nope"))
    with pytest.raises(SuiteError, match="init_from must name a bc row"):
        load_suite(tmp_path / "s.yaml")


def test_print_commands_lists_what_is_missing(tmp_path, capsys):
    assert main([str(SUITE), "--runs", str(tmp_path), "--print-commands"]) == 0
    lines = capsys.readouterr().out.splitlines()
    suite = load_suite(SUITE)
    assert len(lines) == sum(len(r.seeds_for(t)) for r in suite.rows for t in r.tasks)
    assert {line.split()[2] for line in lines} == {"baselines.train", "baselines.benchmarl"}


@pytest.mark.parametrize("text, message", [
    ("rows: [{id: a, trainer: sb3x, tasks: [Carry], budget: 1}]", "rows[0].trainer: must be one of sb3, bc, benchmarl"),
    ("rows: [{id: a, trainer: benchmarl, algorithm: mappo, tasks: [Nope], budget: 1}]", "rows[0].tasks"),
    ("rows: [{id: a, trainer: benchmarl, algorithm: mappo, tasks: [Carry]}]", "rows[0].budget: every task"),
    ("rows: [{id: a, trainer: benchmarl, algorithm: dqn, tasks: [Carry], budget: 5}]", "rows[0].algorithm"),
    ("rows: [{id: a, trainer: benchmarl, algorithm: mappo, tasks: [Carry], budget: -5}]", "budget[default]"),
    ("rows: [{id: a, trainer: sb3, tasks: [Carry], budget: 5}]", "rows[0].config: an sb3 row needs"),
    ("rows: [{id: a, trainer: sb3, config: nope.yaml, tasks: [Carry], budget: 5}]", "does not exist"),
    ("rows: [{id: a, trainer: benchmarl, algorithm: mappo, tasks: [Carry], budget: 5, seeds: [1, 1]}]", "seeds"),
    ("rows: [{id: a, trainer: benchmarl, algorithm: mappo, tasks: [Carry], budget: 5, colour: red}]", "colour"),
    ("episodes: 0", "episodes: must be at least 1, got 0"),
    ("episodes: 2.5", "episodes: must be a whole number, got 2.5"),
    ("builtins: [expert, oracle]", "builtins must be a list"),
])
def test_bad_suite_files_are_refused_naming_the_field(tmp_path, text, message):
    path = tmp_path / "suite.yaml"
    path.write_text(text + "\n")
    with pytest.raises(SuiteError, match="suite.yaml") as info:
        load_suite(path)
    assert message in str(info.value)


def test_iqm_is_the_mean_of_the_middle_half():
    assert iqm([1, 2, 3, 4, 100, -100, 2.5, 3.5]) == pytest.approx(np.mean([2, 2.5, 3, 3.5]))
    assert iqm([5.0]) == 5.0


def test_stratified_bootstrap_widens_when_the_seeds_disagree():
    rng = np.random.default_rng(0)
    agree = [rng.binomial(1, 0.5, 100).astype(float) for _ in range(3)]
    disagree = [np.zeros(100), np.ones(100), rng.binomial(1, 0.5, 100).astype(float)]
    lo_a, hi_a = stratified_bootstrap(agree, np.mean)
    lo_d, hi_d = stratified_bootstrap(disagree, np.mean)
    assert lo_a < np.mean(np.concatenate(agree)) < hi_a
    assert hi_d - lo_d > 2 * (hi_a - lo_a)
    assert stratified_bootstrap([np.ones(50)] * 3, np.mean) == (1.0, 1.0)


def _fake_row(seed: int, successes: list[bool], digest: str = "d") -> dict:
    eps = [EpisodeResult(seed=10_000 + k, success=s, failed=not s, time_to_target=2.0 if s else float("nan"),
                         position_error=0.01 * (k + 1), orientation_error=0.0, episode_return=float(k),
                         effort=0.1, steps=10) for k, s in enumerate(successes)]
    return {"task": "Carry", "policy": "p", "action_mode": "residual", "world": "virtual", "kind": "model",
            "seed": 10_000, "initial_obs_digest": digest, "episodes_detail": [asdict(e) for e in eps],
            "torque_rms_per_episode": [1.0] * len(eps), "wall_s": 1.0, "env_steps": 10 * len(eps),
            "model": {"path": f"s{seed}"}, "training_seed": seed}


def test_aggregate_seeds_pools_episodes_and_keeps_each_seed():
    rows = [_fake_row(0, [True] * 4), _fake_row(1, [False] * 4), _fake_row(2, [True, True, False, False])]
    agg = aggregate_seeds(rows)
    assert agg["seeds"] == [0, 1, 2] and agg["episodes"] == 12
    assert agg["success_rate"] == pytest.approx(0.5) and agg["success_per_seed"] == [1.0, 0.0, 0.5]
    lo, hi = agg["success_ci"]
    assert lo < 0.5 < hi and lo >= 0.0 and hi <= 1.0
    assert agg["wall_s"] == 3.0 and len(agg["models"]) == 3
    assert "episodes_detail" not in agg and "torque_rms_per_episode" not in agg


def test_aggregate_seeds_refuses_seeds_that_met_different_episodes():
    with pytest.raises(RuntimeError, match="different episodes"):
        aggregate_seeds([_fake_row(0, [True]), _fake_row(1, [True], digest="other")])


def test_exported_actor_round_trips_and_acts_as_documented(tmp_path):
    rng = np.random.default_rng(1)
    w = [rng.normal(size=(16, 41)), rng.normal(size=(16, 16)), rng.normal(size=(8, 16))]
    b = [rng.normal(size=16), rng.normal(size=16), rng.normal(size=8)]
    meta = {
        "task": "Carry",
        "action_mode": "residual",
        "agents": ["arm_0", "arm_1", "arm_2"],
        "algo": "benchmarl-mappo",
    }
    path = MLPPolicy(w, b, meta).save(tmp_path / "actor.npz")
    actor = MLPPolicy.load(path)
    assert read_meta(path) == meta
    obs = rng.normal(size=(3, 41))
    loc = np.tanh(np.tanh(obs @ w[0].T + b[0]) @ w[1].T + b[1]) @ w[2].T + b[2]
    np.testing.assert_allclose(actor(obs), np.tanh(loc[:, :4]), rtol=1e-6)
    acts = actor.act({a: obs[k] for k, a in enumerate(meta["agents"])})
    np.testing.assert_allclose(acts["arm_1"], np.tanh(loc[1, :4]), rtol=1e-6)
    with pytest.raises(ValueError, match="41 entries"):
        actor(np.zeros(40))


def test_an_exported_actor_is_a_table_model(tmp_path):
    """baselines.benchmark evaluates an .npz actor like an SB3 zip (no torch needed)."""
    from baselines.benchmark import builtin_spec, evaluate_row, model_spec

    rng = np.random.default_rng(2)
    from vd_env import multi_arm_v0

    probe = multi_arm_v0.parallel_env(task="Carry")
    w = [np.zeros((8, probe.observation_space("arm_0").shape[0]))]  # 57 from task version 3
    probe.close()
    meta = {"task": "Carry", "action_mode": "residual", "world": "virtual", "agents": ["arm_0", "arm_1", "arm_2"],
            "algo": "benchmarl-mappo", "trained_timesteps": 123}
    path = MLPPolicy(w, [rng.normal(size=8) * 0], meta).save(tmp_path / "actor.npz")
    spec = model_spec("zero residual", path)
    assert spec.task == "Carry" and spec.meta["trained_timesteps"] == 123
    row = evaluate_row(spec, "Carry", 2, keep_episodes=True)
    expert = evaluate_row(builtin_spec("expert"), "Carry", 2)
    assert row["success_rate"] == expert["success_rate"] == 1.0  # residual 0 is the expert
    assert row["initial_obs_digest"] == expert["initial_obs_digest"]
    assert row["time_to_target_mean"] == expert["time_to_target_mean"]
    assert json.dumps(row["model"])


def test_headline_puts_each_learned_row_beside_the_expert():
    from baselines.suite import headline

    learned = aggregate_seeds(
        [_fake_row(0, [True] * 4), _fake_row(1, [False] * 4), _fake_row(2, [True, True, False, False])]
    )
    learned["training"] = {"budget": 500_000, "budget_unit": "SB3 timesteps (arm steps)"}
    expert = {**learned, "policy": "expert", "seeds": None, "success_per_seed": None, "success_rate": 1.0,
              "success_ci": [0.9, 1.0]}
    text = headline([expert, learned])
    rows = [line for line in text.splitlines() if line.startswith("| Carry")]
    assert rows[0].startswith("| Carry | expert (residual 0) | - | 100% [90-100] |")
    assert "| p | 0.5 M steps x 3 | 50% [" in rows[1] and "(100/0/50)" in rows[1]


PER_TASK_SEEDS = """
seeds: [0, 1, 2]
rows:
  - {id: m, trainer: benchmarl, algorithm: mappo, tasks: [Carry, CarryPhysics, CarryHeavy], budget: 5,
     seeds: {CarryPhysics: [0, 1, 2, 3, 4]}}
  - {id: i, trainer: benchmarl, algorithm: ippo, tasks: [Carry, CarryPhysics], budget: 5,
     seeds: {CarryPhysics: [3, 4.0], default: [7]}}
  - {id: p, trainer: benchmarl, algorithm: ippo, tasks: [Carry], budget: 5, seeds: [5, 6]}
"""


def test_seeds_may_be_given_per_task_as_budget_is(tmp_path):
    """``seeds: {TASK: [...], default: [...]}``: the task's own list, else default, else the file's."""
    (tmp_path / "s.yaml").write_text(PER_TASK_SEEDS)
    m, i, p = load_suite(tmp_path / "s.yaml").rows
    assert m.seeds_for("CarryPhysics") == [0, 1, 2, 3, 4]
    assert m.seeds_for("Carry") == m.seeds_for("CarryHeavy") == [0, 1, 2]
    assert i.seeds_for("CarryPhysics") == [3, 4] and i.seeds_for("Carry") == [7]
    assert p.seeds_for("Carry") == [5, 6]
    from baselines.suite import train_missing

    cmds = train_missing(load_suite(tmp_path / "s.yaml"), tmp_path, python="py", benchmarl_python="bm",
                         dry_run=True, log=lambda *_: None)
    assert len(cmds) == 3 + 5 + 3 + 1 + 2 + 2  # m: Carry, CarryPhysics, CarryHeavy; i: Carry, CarryPhysics; p
    physics = [c[c.index("--seed") + 1] for c in cmds if c[5] == "mappo" and c[3] == "CarryPhysics"]
    assert physics == ["0", "1", "2", "3", "4"]


@pytest.mark.parametrize("seeds, message", [
    ("{CarryHeavy: [0, 1]}",
     "rows[0].seeds: 'CarryHeavy' is not one of the row's tasks (Carry, CarryPhysics) nor default"),
    ("{CarryPhysics: [1, 1]}", "rows[0].seeds[CarryPhysics]: expected a list of distinct whole numbers"),
    ("{CarryPhysics: []}", "rows[0].seeds[CarryPhysics]: expected a list of distinct whole numbers"),
    ("{default: 3}", "rows[0].seeds[default]: expected a list of distinct whole numbers, got 3"),
    ("{CarryPhysics: [0, -1]}", "rows[0].seeds[CarryPhysics]: must be at least 0, got -1"),
    ("{CarryPhysics: [0, 1.5]}", "rows[0].seeds[CarryPhysics]: must be a whole number, got 1.5"),
    ("7", "rows[0].seeds: expected a list of distinct whole numbers, got 7"),
])
def test_bad_per_task_seeds_are_refused_naming_the_task(tmp_path, seeds, message):
    path = tmp_path / "suite.yaml"
    path.write_text(f"rows: [{{id: a, trainer: benchmarl, algorithm: mappo, tasks: [Carry, CarryPhysics], "
                    f"budget: 5, seeds: {seeds}}}]\n")
    with pytest.raises(SuiteError, match="suite.yaml") as info:
        load_suite(path)
    assert message in str(info.value)


def test_the_file_seeds_must_be_a_list_of_distinct_whole_numbers(tmp_path):
    path = tmp_path / "suite.yaml"
    path.write_text("seeds: {Carry: [0]}\n")
    with pytest.raises(SuiteError, match="suite.yaml: seeds: expected a list of distinct whole numbers"):
        load_suite(path)


def test_the_tables_learned_rows_are_the_suites_plan():
    """Every learned row of docs/benchmark/table.json has the seeds, budget and commands the
    suite gives it (planned_training, the block the suite writes), so a seed or budget changed
    in learned.yaml is a row to train and ship again."""
    from baselines.suite import planned_training

    suite = load_suite(SUITE)
    table = json.loads((ROOT / "docs" / "benchmark" / "table.json").read_text())
    learned = [r for r in table["rows"] if r["kind"] == "model" and r.get("training")]
    assert learned
    for row in learned:
        seeds, block = planned_training(suite, row["training"]["id"], row["task"])
        assert row["seeds"] == seeds, (row["task"], row["policy"])
        for key in ("id", "trainer", "budget", "budget_unit", "threads", "commands"):
            assert row["training"][key] == block[key], (row["task"], row["policy"], key)
        assert len(row["training"]["wall_s_per_seed"]) == len(seeds)
