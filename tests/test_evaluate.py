"""The benchmark table and learning curves of :mod:`baselines.benchmark` (fast: tiny runs)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("matplotlib")

from baselines import benchmark as ev  # noqa: E402
from baselines.evaluation import wilson  # noqa: E402

TASKS = ["Carry", "CarryPointContact"]
EPISODES = 3


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    rc = ev.main(["--tasks", *TASKS, "--episodes", str(EPISODES), "--policies", "zero,random,expert",
                  "--out", str(out), "--quiet"])
    assert rc == 0
    return out, json.loads((out / "table.json").read_text()), (out / "table.md").read_text()


def test_table_rows_and_columns(table):
    _, data, md = table
    rows = data["rows"]
    assert [(r["task"], r["policy"]) for r in rows] == [(t, p) for t in TASKS for p in ("zero", "random", "expert")]
    for r in rows:
        assert r["episodes"] == EPISODES
        assert r["wall_s"] > 0
        for key in ("success_rate", "success_ci", "time_to_target_mean", "position_error_median", "position_error_mean",
                    "orientation_error_median", "effort_mean", "torque_rms_mean", "initial_obs_digest"):
            assert key in r
    lines = [line for line in md.splitlines() if line.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert header == list(ev.COLUMNS)
    assert len(lines) == 2 + len(rows)  # header, rule, one line per row
    assert all(len(line.strip("|").split("|")) == len(ev.COLUMNS) for line in lines[2:])
    assert "python -m baselines.benchmark" in md
    # --render re-writes the same Markdown from table.json
    out, _, _ = table
    assert ev.main(["--render", str(out / "table.json"), "--out", str(out / "again"), "--quiet"]) == 0
    assert (out / "again" / "table.md").read_text() == md


def test_wilson_bounds_are_sane(table):
    _, data, _ = table
    for r in data["rows"]:
        lo, hi = r["success_ci"]
        assert 0.0 <= lo <= r["success_rate"] <= hi <= 1.0
    for k, n in [(0, 20), (20, 20), (11, 20), (1, 3), (0, 50)]:
        lo, hi = wilson(k, n)
        assert -1e-12 <= lo <= k / n <= hi <= 1.0 + 1e-12 and hi - lo > 0  # runner's (rounding at 0)
        results = [ev.EpisodeResult(0, i < k, False, 1.0, 0.0, 0.0, 0.0, 0.0, 1) for i in range(n)]
        s = ev.summarize_row(results, [0.0] * n)
        lo2, hi2 = s["success_ci"]
        assert 0.0 <= lo2 <= s["success_rate"] <= hi2 <= 1.0
        assert lo2 == pytest.approx(lo, abs=1e-12) and hi2 == pytest.approx(hi, abs=1e-12)


def test_zero_and_random_are_absolute_expert_residual(table):
    _, data, _ = table
    modes = {(r["task"], r["policy"]): r["action_mode"] for r in data["rows"]}
    for t in TASKS:
        assert modes[(t, "zero")] == "absolute"
        assert modes[(t, "random")] == "absolute"
        assert modes[(t, "expert")] == "residual"
    assert ev.builtin_spec("zero").action_mode == "absolute"
    zero = [r for r in data["rows"] if r["policy"] == "zero"]
    # no torque at all (residual zero would be the expert, with its planner torque)
    assert all(r["effort_mean"] == 0.0 and r["torque_rms_mean"] == 0.0 for r in zero)
    expert = [r for r in data["rows"] if r["policy"] == "expert"]
    assert all(r["effort_mean"] == 0.0 and r["torque_rms_mean"] > 0.0 for r in expert)


def test_same_episodes_for_every_policy(table):
    _, data, _ = table
    for t in TASKS:
        digests = {r["initial_obs_digest"] for r in data["rows"] if r["task"] == t}
        assert len(digests) == 1
    a = ev.evaluate_row(ev.builtin_spec("zero"), "Carry", 2, seed=123, keep_episodes=True)
    b = ev.evaluate_row(ev.builtin_spec("expert"), "Carry", 2, seed=123, keep_episodes=True)
    assert [e["seed"] for e in a["episodes_detail"]] == [123, 124]
    for oa, ob in zip(a["initial_observations"], b["initial_observations"], strict=True):
        np.testing.assert_array_equal(oa, ob)
    c = ev.evaluate_row(ev.builtin_spec("expert"), "Carry", 2, seed=125, keep_episodes=True)
    assert not np.array_equal(c["initial_observations"][0], b["initial_observations"][0])


def test_model_rows_only_on_own_task(tmp_path):
    from baselines.train import load_config, train, validate_config

    raw = load_config(ev.Path(__file__).resolve().parent.parent / "configs" / "train" / "smoke.yaml")
    raw.update({"log_dir": str(tmp_path), "eval_freq": 0, "checkpoint_freq": 0, "tensorboard": False,
                "eval_episodes": 1})
    res = train(validate_config(raw, "smoke.yaml"))
    spec = ev.model_spec("smoke", res.run_dir / "final_model.zip")
    assert spec.task == "Carry" and spec.action_mode == "residual" and spec.overrides == {"max_cycles": 40}
    rows = ev.evaluate_table(["CarryPointContact"], [ev.builtin_spec("zero"), spec], 1, verbose=False)
    assert [(r["task"], r["policy"]) for r in rows] == [("CarryPointContact", "zero"), ("Carry", "smoke")]
    assert rows[1]["kind"] == "model" and rows[1]["task_overrides"] == {"max_cycles": 40}
    assert rows[1]["model"]["trained_timesteps"] >= 768


def _fake_run(root, name, mode, successes, returns):
    import yaml

    run = root / name
    (run / "logs").mkdir(parents=True)
    (run / "eval").mkdir()
    cfg = {"algo": "ppo", "task": "Carry", "action_mode": mode, "world": "virtual", "total_timesteps": 3000,
           "eval_episodes": 2, "eval_copies": 2, "eval_seed": 5, "seed": 0, "num_copies": 2, "task_overrides": {}}
    (run / "config.yaml").write_text(yaml.safe_dump(cfg))
    ts = [1000, 2000, 3000]
    np.savez(run / "eval" / "evaluations", timesteps=ts, results=np.array(returns, dtype=float),
             ep_lengths=np.full((3, 2), 100), successes=np.array(successes, dtype=bool))
    with (run / "logs" / "progress.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, ["time/total_timesteps", "time/time_elapsed", "rollout/success_rate"])
        w.writeheader()
        for i, t in enumerate(ts):
            w.writerow({"time/total_timesteps": t, "time/time_elapsed": i + 1, "rollout/success_rate": 0.5})
    return run


def test_curves_write_png(tmp_path):
    res = _fake_run(tmp_path, "res", "residual", [[1, 1], [1, 0], [1, 1]], [[5, 6], [4, 5], [6, 7]])
    scr = _fake_run(tmp_path, "scr", "absolute", [[0, 0], [0, 0], [0, 1]], [[-5, -6], [-4, -5], [0, 1]])
    run = ev.read_run(res)
    np.testing.assert_allclose(run.eval_success, [1.0, 0.5, 1.0])
    np.testing.assert_allclose(run.eval_return, [5.5, 4.5, 6.5])
    assert run.label.startswith("residual") and ev.read_run(scr).label.endswith("(absolute)")
    out = tmp_path / "out"
    p = ev.plot_curves([run, ev.read_run(scr)], out / "c.png", {"success_rate": 0.5, "mean_return": 3.0, "episodes": 2})
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    paths = ev.write_curves([res, scr], out)  # with the expert's level on the eval episodes
    assert [q.name for q in paths] == ["curves_Carry.png"] and paths[0].stat().st_size > 1000
    summary = json.loads((out / "training.json").read_text())
    assert [r["run"] for r in summary["runs"]] == ["res", "scr"]
    assert summary["runs"][0]["timesteps_per_s"] == pytest.approx(1000.0)
    assert 0.0 <= summary["expert_on_eval_episodes"]["Carry"]["success_rate"] <= 1.0
    assert (out / "training.md").read_text().count("\n") == 4
    # progress.csv alone (no evaluations.npz): the eval/ rows give the curve
    (scr / "eval" / "evaluations.npz").unlink()
    with (scr / "logs" / "progress.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, ["time/total_timesteps", "time/time_elapsed", "eval/success_rate", "eval/mean_reward"])
        w.writeheader()
        w.writerow({"time/total_timesteps": 1000, "time/time_elapsed": 1})
        w.writerow({"time/total_timesteps": 1000, "eval/success_rate": 0.25, "eval/mean_reward": -2.0})
        w.writerow({"time/total_timesteps": 2000, "eval/success_rate": 0.75, "eval/mean_reward": 2.0})
    only_csv = ev.read_run(scr)
    np.testing.assert_allclose(only_csv.eval_timesteps, [1000, 2000])
    np.testing.assert_allclose(only_csv.eval_success, [0.25, 0.75])
    np.testing.assert_allclose(only_csv.eval_return, [-2.0, 2.0])
    assert ev.plot_curves([only_csv], out / "d.png").exists()


def test_collect_demos_relative_out(tmp_path, monkeypatch):
    """Regression: a relative ``--out`` (docs/baselines.md's ``--out demos/``) made Minari's
    ``get_size`` join the dataset path twice (FileNotFoundError after the .npz was written)."""
    pytest.importorskip("minari")
    from baselines.collect_demos import collect, load_minari

    monkeypatch.chdir(tmp_path)
    res = collect("Carry", 2, "demos", seed=0, action_mode="absolute", verbose=False, max_cycles=20)
    assert (tmp_path / "demos" / "Carry_expert_absolute.npz").exists()
    assert len(load_minari(res["minari_root"], "Carry", "absolute")) == 2
