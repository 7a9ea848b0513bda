"""The shipped policies (policies/) and the rows made from them: every path in the table exists,
a shipped model re-evaluated plays the table's recorded episodes again, a new algorithm's row
is written in both formats, and marl-eval's layout and statistics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from baselines import marl_eval, shipped
from baselines.benchmark import builtin_spec, evaluate_row, main as benchmark_main
from baselines.evaluation import main as evaluation_main

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "docs" / "benchmark" / "table.json"
TRAINING = ROOT / "docs" / "benchmark" / "training.json"
EPISODES = 3  # episodes re-played per check: the table's first ones


def _table() -> dict:
    return json.loads(TABLE.read_text())


def _shipped_rows(table: dict) -> list[dict]:
    return [r for r in table["rows"] if r.get("seed_results") and r["kind"] == "model"
            and all(s.get("policy") for s in r["seed_results"])]


def _cheapest(table: dict, suffix: str) -> tuple[dict, dict]:
    """A shipped row and seed with a ``suffix`` file, virtual world first (fast episodes)."""
    rows = sorted(_shipped_rows(table), key=lambda r: (r["world"] != "virtual", r["wall_s"]))
    for row in rows:
        for rec in row["seed_results"]:
            if rec["policy"].endswith(suffix):
                return row, rec
    pytest.fail(f"no learned row of table.json ships a {suffix} policy")


def test_every_policy_path_in_the_table_exists_and_is_small():
    table = _table()
    paths = [s["policy"] for r in table["rows"] if r["kind"] == "model" for s in r.get("seed_results") or []
             if s.get("policy")]
    paths += [m["path"] for r in table["rows"] for m in r.get("models") or [] if m.get("path")]
    assert paths and SHIPPED_FORMATS, "no learned row names a shipped policy"
    missing = [p for p in paths if not (ROOT / p).is_file()]
    assert not missing, f"table.json names policies that are not in the repository: {missing}"
    total = sum(f.stat().st_size for f in (ROOT / "policies").iterdir() if f.is_file())
    assert total <= 50e6, f"policies/ holds {total / 1e6:.1f} MB (at most 50)"
    for row in _shipped_rows(table):  # each shipped seed's record is the row's, per episode
        assert [s["seed"] for s in row["seed_results"]] == row["seeds"]
        for rec, rate in zip(row["seed_results"], row["success_per_seed"], strict=True):
            assert len(rec["success"]) == row["episodes"] // len(row["seeds"])  # row["episodes"] pools the seeds
            assert np.mean(rec["success"]) == pytest.approx(rate)


#: the formats the table ships (exported actors .npz, SB3 models .zip): each is re-played
SHIPPED_FORMATS = sorted({Path(s["policy"]).suffix for r in _shipped_rows(_table()) for s in r["seed_results"]})


@pytest.mark.parametrize("suffix", SHIPPED_FORMATS)
def test_a_shipped_policy_replays_the_tables_episodes(suffix, tmp_path):
    """``python -m baselines.evaluation TASK --policy PATH`` on the table's first episodes
    gives the outcomes table.json records for them (same machine: the same numbers), for
    every format shipped."""
    table = _table()
    row, rec = _cheapest(table, suffix)
    out = tmp_path / "eval.json"
    assert evaluation_main([row["task"], "--policy", str(ROOT / rec["policy"]), "--episodes", str(EPISODES),
                            "--seed", str(row["episode_seed"]), "--json", str(out)]) == 0
    (played,) = json.loads(out.read_text())
    assert played["mode"] == row["action_mode"] and played["world"] == row["world"]
    eps = played["episodes"]
    assert [int(e["success"]) for e in eps] == rec["success"][:EPISODES]
    np.testing.assert_allclose([e["episode_return"] for e in eps], rec["return"][:EPISODES], atol=2e-4)


def test_from_policies_checks_the_shipped_rows(tmp_path):
    """``--from-policies --check-episodes N`` on a table of one shipped row re-plays every seed
    and reports no episode that differs (exit 0); a record tampered with is reported (exit 1)."""
    table = _table()
    row, _ = _cheapest(table, ".npz")
    path = tmp_path / "table.json"
    small = {**table, "rows": [{**row, "seed_results": [{**s, "policy": str(ROOT / s["policy"])}
                                                       for s in row["seed_results"]]}]}
    path.write_text(json.dumps(small))
    assert benchmark_main(["--from-policies", "--table", str(path), "--check-episodes", "2", "--quiet"]) == 0
    flipped = small["rows"][0]["seed_results"][0]
    flipped["success"] = [1 - flipped["success"][0]] + flipped["success"][1:]
    path.write_text(json.dumps(small))
    report = shipped.regenerate(path, episodes=2, log=lambda *_: None)
    assert report["seeds"][0]["mismatched_episodes"] == [0]
    assert all(not r["mismatched_episodes"] for r in report["seeds"][1:])


def test_a_new_algorithms_row_is_scored_on_the_tables_episodes(tmp_path):
    """``--add-row NAME P0 P1``: the models play the task's episodes of the table (here its
    first 3, an expert row of 3 episodes being the whole table), the row aggregates the seeds
    and records each, and marl_eval.json beside the table holds it in marl-eval's layout."""
    table = _table()
    row, _ = _cheapest(table, ".npz")
    expert = evaluate_row(builtin_spec("expert"), row["task"], EPISODES, row["episode_seed"])
    path = tmp_path / "table.json"
    path.write_text(json.dumps({"seed": table["seed"], "command": "test", "rows": [expert]}))
    policies = [str(ROOT / s["policy"]) for s in row["seed_results"][:2]]
    assert benchmark_main(["--table", str(path), "--add-row", "newcomer", *policies]) == 0
    written = json.loads(path.read_text())
    (new,) = [r for r in written["rows"] if r["policy"] == "newcomer"]
    assert new["task"] == row["task"] and new["episodes"] == 2 * EPISODES and len(new["seed_results"]) == 2
    for got, want in zip(new["seed_results"], row["seed_results"][:2], strict=True):
        assert got["success"] == want["success"][:EPISODES]
    assert new["success_rate"] == pytest.approx(np.mean([s["success"] for s in new["seed_results"]]))
    assert "newcomer" in (tmp_path / "table.md").read_text()
    runs = json.loads((tmp_path / "marl_eval.json").read_text())[marl_eval.ENVIRONMENT][row["task"]]["newcomer"]
    assert sorted(runs) == [f"seed_{s['seed']}" for s in new["seed_results"]]
    first = runs[f"seed_{new['seed_results'][0]['seed']}"]
    assert first["absolute_metrics"]["success_rate"] == [float(x) for x in new["seed_results"][0]["success"]]
    with pytest.raises(ValueError, match="different tasks|one policy"):
        shipped.add_row("x", [], table_path=path)


# ----------------------------------------------------------------------------- marl-eval
def _synthetic_table() -> tuple[dict, list[dict]]:
    def res(seed, success, policy="p.npz"):
        return {"seed": seed, "policy": policy, "success_rate": float(np.mean(success)), "success": success,
                "return": [float(s) for s in success], "time_to_target": [1.0 if s else None for s in success]}

    rows = [{"task": "A", "policy": "expert", "kind": "builtin", "seed_results": [res(0, [1, 0], "expert")]},
            {"task": "A", "policy": "algo", "kind": "model", "seeds": [0, 1],
             "training": {"trainer": "benchmarl", "budget": 100}, "seed_results": [res(0, [1, 1]), res(1, [1, 0])]},
            {"task": "A", "policy": "lost", "kind": "model", "seeds": [0], "training": {"trainer": "sb3"},
             "seed_results": [{"seed": 0, "policy": None, "success_rate": 0.5}]}]
    training = [{"task": "A", "row": "algo", "per_seed": [
        {"seed": 0, "trained_copy_steps": 100, "curve": {"step_count": [50], "return": [[0.3]]}}]}]
    return {"rows": rows}, training


def test_marl_eval_layout():
    """environment -> task -> algorithm -> seed_k -> step_k (step_count + per-episode metric
    lists) and absolute_metrics; rows without per-episode records are left out."""
    table, training = _synthetic_table()
    data = marl_eval.to_marl_eval(table, training)
    algs = data["vd_env"]["A"]
    assert sorted(algs) == ["algo", "expert"]
    seed0 = algs["algo"]["seed_0"]
    assert seed0["step_0"] == {"step_count": 50, "return": [0.3]}
    assert seed0["step_1"]["step_count"] == 100 and seed0["step_1"]["success_rate"] == [1.0, 1.0]
    assert seed0["absolute_metrics"]["success_rate"] == [1.0, 1.0]
    assert list(algs["algo"]["seed_1"]) == ["step_0", "absolute_metrics"]  # no curve: the final step only
    assert algs["expert"]["seed_0"]["absolute_metrics"]["time_to_target"] == [1.0, None]


def test_marl_eval_statistics():
    """IQM trims a quarter each side; P(X > Y) counts ties half and is 1 - P(Y > X); the
    performance profile is the fraction of runs above tau."""
    assert marl_eval.iqm([0, 1, 2, 3, 4, 5, 6, 100]) == pytest.approx(3.5)
    x = {"A": np.array([0.9, 0.8]), "B": np.array([0.5])}
    y = {"A": np.array([0.8]), "B": np.array([0.6])}
    assert marl_eval.probability_of_improvement(x, y) == pytest.approx((0.75 + 0.0) / 2)
    assert marl_eval.probability_of_improvement(y, x) == pytest.approx(1 - (0.75 + 0.0) / 2)
    profile = marl_eval.performance_profile(x, taus=[0.0, 0.7, 0.85, 1.0])
    np.testing.assert_allclose(profile, [1.0, 2 / 3, 1 / 3, 0.0])
    table, training = _synthetic_table()
    stats = marl_eval.aggregate(marl_eval.to_marl_eval(table, training), draws=200)
    assert stats["algo"]["p_improvement_over_expert"] == pytest.approx(0.75)  # runs 1.0, 0.5 vs the expert's 0.5
    lo, hi = stats["algo"]["iqm_ci"]
    assert 0.5 <= lo <= hi <= 1.0


def test_the_shipped_marl_eval_file_is_current():
    """docs/benchmark/marl_eval.json is to_marl_eval(table.json, training.json), and has every
    shipped row."""
    data = marl_eval.to_marl_eval(_table(), json.loads(TRAINING.read_text()))
    shipped_file = json.loads((ROOT / "docs" / "benchmark" / "marl_eval.json").read_text())
    assert shipped_file == json.loads(json.dumps(data))
    for row in _shipped_rows(_table()):
        assert row["policy"] in shipped_file["vd_env"][row["task"]]


# ----------------------------------------------------------------------------- the suite's plan
PLAN = """
seeds: [0, 1, 2]
rows:
  - {id: mappo, name: "MAPPO (BenchMARL)", trainer: benchmarl, algorithm: mappo, tasks: [CarryPhysics],
     budget: BUDGET, seeds: {CarryPhysics: [0, 1, 2, 3, 4]}}
"""


def _three_seed_row(tmp_path) -> tuple[dict, Path]:
    """MAPPO on CarryPhysics as a row of seeds 0-2 trained on "machine A" (a table written before
    records kept their machine), with their records, plus records of seeds 3 and 4 (copies of
    seed 0's) from "machine B"."""
    table = _table()
    (row,) = [r for r in table["rows"]
              if r["task"] == "CarryPhysics" and (r.get("training") or {}).get("id") == "mappo"]
    k = [s["seed"] for s in row["seed_results"]].index
    keep = [k(0), k(1), k(2)]
    row = {**row, "seeds": [0, 1, 2], "seed_results": [row["seed_results"][j] for j in keep],
           "success_per_seed": [row["success_per_seed"][j] for j in keep],
           "training": {key: v for key, v in row["training"].items() if key != "machine_per_seed"}
           | {"machine": "machine A"}}
    table = {**table, "rows": [r for r in table["rows"] if r["task"] == "CarryPhysics" and r["kind"] == "builtin"]
             + [row]}
    (tmp_path / "table.json").write_text(json.dumps(table))
    out = tmp_path / "policies"
    out.mkdir()
    first = None
    for rec in row["seed_results"]:
        data = json.loads((ROOT / Path(rec["policy"]).with_suffix(".json")).read_text())
        data["training"].pop("machine", None)
        first = first or data
        (out / f"mappo_CarryPhysics_s{rec['seed']}.json").write_text(json.dumps(data))
    for s in (3, 4):
        data = {**first, "seed": s, "training": {**first["training"], "machine": "machine B"},
                "evaluation": {**first["evaluation"], "training_seed": s}}
        (out / f"mappo_CarryPhysics_s{s}.json").write_text(json.dumps(data))
    return row, out


def test_rows_take_the_suites_seeds_and_budget_once_every_seed_is_shipped(tmp_path):
    """rows_from_records(suite=...): a row whose suite seeds are all recorded at the suite's
    budget takes the suite's seeds and commands, and each seed's machine (its record's, else the
    table's), the same again when rewritten again; a row whose records are of another budget is
    not rewritten from them."""
    row, policies = _three_seed_row(tmp_path)
    suite = tmp_path / "suite.yaml"
    suite.write_text(PLAN.replace("BUDGET", str(row["training"]["budget"])))
    for _ in range(2):
        done = shipped.rows_from_records(tmp_path / "table.json", policies, suite=suite)
        assert ("CarryPhysics", row["policy"]) in done
        (new,) = [r for r in json.loads((tmp_path / "table.json").read_text())["rows"] if r["kind"] == "model"]
        assert new["seeds"] == [0, 1, 2, 3, 4] and len(new["seed_results"]) == 5
        assert [c.split("--seed ")[1].split()[0] for c in new["training"]["commands"]] == ["0", "1", "2", "3", "4"]
        assert new["training"]["commands"][4].endswith("--out runs/benchmark/mappo_CarryPhysics_s4 --quiet")
        assert new["training"]["machine"] == "machine A (seeds 0, 1, 2); machine B (seeds 3, 4)"
        assert new["training"]["machine_per_seed"] == ["machine A"] * 3 + ["machine B"] * 2
        assert new["success_per_seed"][:3] == row["success_per_seed"]
    suite.write_text(PLAN.replace("BUDGET", str(2 * row["training"]["budget"])))
    assert ("CarryPhysics", row["policy"]) not in shipped.rows_from_records(tmp_path / "table.json", policies,
                                                                          suite=suite)


def test_ship_refuses_a_seed_or_a_budget_the_suite_does_not_plan(tmp_path):
    table = _table()
    (row,) = [r for r in table["rows"]
              if r["task"] == "CarryPhysics" and (r.get("training") or {}).get("id") == "mappo"]
    suite = tmp_path / "suite.yaml"
    suite.write_text(PLAN.replace("BUDGET", str(row["training"]["budget"])))
    actor = ROOT / row["seed_results"][0]["policy"]
    for seed, frames, message in ((7, row["training"]["budget"], "seed 7 is not one of the suite's seeds"),
                                  (3, row["training"]["budget"] // 2, "the row's budget is"),
                                  (4, 2 * row["training"]["budget"], "the row's budget is")):
        run = tmp_path / f"mappo_CarryPhysics_s{seed}"
        run.mkdir()
        (run / "actor.npz").write_bytes(actor.read_bytes())
        (run / "result.json").write_text(json.dumps({"frames": frames}))
        with pytest.raises(ValueError, match=message):
            shipped.ship_run(run, "mappo", table_path=TABLE, policy_dir=tmp_path / "policies", suite=suite)
    assert not (tmp_path / "policies").exists()


def test_the_curves_are_drawn_from_the_shipped_records(tmp_path, monkeypatch):
    """Rewriting the rows from the records draws each task's learning curves from the records
    (the run folders are not kept): every seed's curve, the expert's rate dashed; a task whose
    learned rows lack a recorded seed gets no picture."""
    from baselines import suite as suite_module

    row, policies = _three_seed_row(tmp_path)
    drawn = {}

    def plot(task, series, path, expert=None):
        drawn[task] = (series, path, expert)
        return path

    monkeypatch.setattr(suite_module, "plot_task_curves", plot)
    shipped.rows_from_records(tmp_path / "table.json", policies)
    (series, path, expert) = drawn["CarryPhysics"]
    assert path == tmp_path / "curves_CarryPhysics.png" and list(drawn) == ["CarryPhysics"]
    ((name, trainer, curves),) = series
    assert name == row["policy"] and trainer == "benchmarl" and len(curves) == 3  # the row's seeds 0-2
    rec = json.loads((policies / "mappo_CarryPhysics_s0.json").read_text())["curve"]
    steps, success, ret = curves[0]
    np.testing.assert_array_equal(steps, rec["step_count"])
    np.testing.assert_allclose(ret, [np.mean(v) for v in rec["return"]])
    assert np.isnan(success).all()  # BenchMARL's own evaluation is off: returns only
    table = json.loads((tmp_path / "table.json").read_text())
    (expert_row,) = [r for r in table["rows"] if r["kind"] == "builtin" and r["policy"] == "expert"]
    assert expert == expert_row["success_rate"]
    (policies / "mappo_CarryPhysics_s1.json").unlink()
    drawn.clear()
    shipped.rows_from_records(tmp_path / "table.json", policies)
    assert drawn == {}
    real = shipped.write_record_curves  # and the real drawing writes a PNG
    monkeypatch.undo()
    out = real([r for r in table["rows"]], {(row["training"]["id"], "CarryPhysics", s): json.loads(
        (ROOT / Path(r["policy"]).with_suffix(".json")).read_text()) for s, r in zip(
        row["seeds"], row["seed_results"], strict=True)}, tmp_path / "png")
    assert [p.name for p in out] == ["curves_CarryPhysics.png"] and out[0].stat().st_size > 10_000
