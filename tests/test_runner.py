"""The episode runner: seeded episodes, summaries with intervals, the table, the sim-to-sim gap."""

from __future__ import annotations

import json
import math

import pytest

from baselines import evaluation as runner


def test_runner_table_and_json(tmp_path, capsys):
    table, js = tmp_path / "t.md", tmp_path / "r.json"
    assert runner.main(["Carry", "CarryTwoArm", "--episodes", "2", "--table", str(table), "--json", str(js)]) == 0
    rows = json.loads(js.read_text())
    assert [(r["task"], r["world"]) for r in rows] == [("Carry", "virtual"), ("CarryTwoArm", "virtual")]
    assert [e["seed"] for e in rows[0]["episodes"]] == [0, 1]
    lines = table.read_text().splitlines()
    assert lines[0].startswith("| task | world | policy | success")
    assert len(lines) == 4
    assert "Carry / expert (residual): success" in capsys.readouterr().out


def test_same_seeds_same_episodes_for_every_policy():
    from vd_env import multi_arm_v0

    env = multi_arm_v0.parallel_env(task="Carry", max_cycles=5)
    first = {}
    for name in runner.POLICIES:
        obs, _ = env.reset(seed=11)
        first[name] = obs["arm_0"]
    assert all((first[n] == first["expert"]).all() for n in runner.POLICIES)


def test_wilson_interval_contains_the_rate():
    for wins, n in [(0, 10), (5, 10), (10, 10), (98, 100)]:
        lo, hi = runner.wilson(wins, n)
        assert 0.0 <= lo <= wins / n <= hi <= 1.0
    assert all(math.isnan(v) for v in runner.wilson(0, 0))


def test_bad_arguments_exit_with_a_message(capsys):
    with pytest.raises(SystemExit):
        runner.main(["Nope"])
    assert "Nope" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        runner.main(["Carry", "--world", "mars"])
    assert "mars" in capsys.readouterr().err


def test_sim_to_sim_gap_is_small_on_carry_physics():
    gap = runner.sim_to_sim_gap("CarryPhysics", 1)
    assert gap["max_position_deviation"] < 0.01
