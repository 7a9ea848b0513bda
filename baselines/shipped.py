"""Shipped policies: the benchmark's trained models kept in the repository, and the table's
learned rows made from them alone, without training.

    python -m baselines.benchmark --ship runs/benchmark/mappo_Carry_s0 --row-id mappo   # copy, evaluate, record
    python -m baselines.benchmark --from-policies                # every shipped row again, from policies/ alone
    python -m baselines.benchmark --add-row "my algo" a_s0.npz a_s1.npz a_s2.npz      # a new algorithm's row

**Files.** ``policies/<row id>_<task>_s<seed>.npz`` (a BenchMARL actor exported by
:func:`baselines.benchmarl.export_actor`) or ``.zip`` (a Stable-Baselines3 model saved by
:mod:`baselines.train`), each with ``<name>.json`` beside it: the run's training record
(command, budget, wall time, learning curve) and its evaluation on the table's episodes
(every episode's outcome), written by :func:`ship_run`.

**Rows.** A learned row of ``docs/benchmark/table.json`` keeps, per training seed, a
``seed_results`` entry: ``seed``, ``policy`` (the shipped file's path, or ``null`` for a
model that was not kept) and the per-episode ``success`` / ``return`` / ``time_to_target``
of that model on the row's episodes (``episode_seed + k``).  The aggregate columns are
:func:`baselines.suite.aggregate_seeds` of the seeds' evaluations, as the suite makes them.

**Plan.** With a suite file (``--suite``, default ``configs/benchmark/learned.yaml``) a row's
seeds, budget and commands are the suite's (:func:`baselines.suite.planned_training`, the
block the suite itself writes): a run is shipped only if its seed is one of the row's and it
was trained for the row's budget, and a row is rewritten once every one of its seeds is shipped
at that budget (a record of another budget, an older run's, does not count).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from .benchmark import _clean, evaluate_row, model_spec

POLICY_DIR = Path("policies")
TABLE = Path("docs/benchmark/table.json")
SUITE = Path("configs/benchmark/learned.yaml")
#: the artefact each trainer leaves in its run folder, and its extension when shipped
ARTEFACTS = (("actor.npz", ".npz"), ("final_model.zip", ".zip"))


def _load(path: Path) -> dict:
    return json.loads(Path(path).read_text())


def _dump(path: Path, data: Any) -> None:
    Path(path).write_text(json.dumps(_clean(data), indent=1) + "\n")


def table_command(table: dict) -> str:
    """The table's command line: the suite's (built-in rows), then how its shipped rows are remade."""
    base = str(table.get("command") or "").split("; ")[0]
    remake = "python -m baselines.benchmark --from-policies --out docs/benchmark"
    return f"{base}; learned rows with shipped models: {remake}"


def table_episodes(table: dict, task: str) -> tuple[int, int]:
    """``(episodes, episode_seed)`` of ``task``'s rows in ``table`` (its expert row's)."""
    for row in table["rows"]:
        if row["task"] == task and row["kind"] == "builtin":
            return int(row["episodes"]), int(row["seed"])
    raise ValueError(f"table.json has no built-in row on {task}: cannot tell its episodes")


def task_digest(table: dict, task: str) -> str | None:
    """The initial-observation digest of ``task``'s built-in rows: a new row must match it."""
    for row in table["rows"]:
        if row["task"] == task and row["kind"] == "builtin":
            return row["initial_obs_digest"]
    return None


def evaluate_seed(path: str | Path, name: str, episodes: int, episode_seed: int, training_seed: int) -> dict:
    """One model on episodes ``episode_seed + k``: :func:`baselines.benchmark.evaluate_row`
    with every episode kept (``episodes_detail``, ``torque_rms_per_episode``), JSON-clean."""
    spec = model_spec(name, path)
    row = evaluate_row(spec, spec.task, episodes, episode_seed, keep_episodes=True)
    row.pop("initial_observations")
    row["training_seed"] = training_seed
    return json.loads(json.dumps(_clean(row)))


def seed_result(seed_row: dict, policy: str | None) -> dict:
    """The table's per-seed record of one evaluated model (see the module docstring)."""
    eps = seed_row["episodes_detail"]
    return {"seed": seed_row["training_seed"], "policy": policy, "success_rate": seed_row["success_rate"],
            "success": [int(bool(e["success"])) for e in eps],
            "return": [round(float(e["episode_return"]), 4) for e in eps],
            "time_to_target": [e["time_to_target"] for e in eps]}


def learned_row(seed_rows: list[dict], policies: list[str | None], training: dict | None) -> dict:
    """A learned row from its seeds' evaluations (:func:`baselines.suite.aggregate_seeds`),
    with ``seed_results`` and each model's path set to its shipped file."""
    from .suite import aggregate_seeds

    row = aggregate_seeds(seed_rows)
    row["seed_results"] = [seed_result(r, p) for r, p in zip(seed_rows, policies, strict=True)]
    for model, path in zip(row["models"], policies, strict=True):
        model["path"] = path
    if training is not None:
        row["training"] = training
    return row


# ----------------------------------------------------------------------------- shipping a run
def _artefact(run_dir: Path) -> tuple[Path, str]:
    for name, ext in ARTEFACTS:
        if (run_dir / name).is_file():
            return run_dir / name, ext
    raise FileNotFoundError(f"{run_dir}: no {' or '.join(n for n, _ in ARTEFACTS)} (has the run finished?)")


def run_curve(run_dir: Path, n_arms: int) -> dict:
    """The run's learning curve against copy steps: an SB3 run's periodic deterministic
    evaluations (per-episode success and return), or a BenchMARL run's training-rollout mean
    return per iteration (its own evaluation is off: :func:`baselines.benchmarl.train`)."""
    npz = run_dir / "eval" / "evaluations.npz"
    if npz.exists():
        import yaml

        cfg = yaml.safe_load((run_dir / "config.yaml").read_text()) if (run_dir / "config.yaml").exists() else {}
        per_copy = 1 if cfg.get("team") else n_arms  # SB3 timesteps are arm steps
        with np.load(npz) as z:
            steps = (np.asarray(z["timesteps"]) // per_copy).astype(int).tolist()
            ret = np.asarray(z["results"], dtype=float).reshape(len(steps), -1).round(4).tolist()
            succ = (np.asarray(z["successes"], dtype=float).reshape(len(steps), -1).astype(int).tolist()
                    if "successes" in z.files else None)
        curve = {"source": "SB3 periodic evaluations (deterministic)", "step_count": steps, "return": ret}
        if succ is not None:
            curve["success"] = succ
        return curve
    scalars = sorted(run_dir.glob("*/*/scalars"))
    if scalars:
        read = lambda name: np.loadtxt(scalars[-1] / name, delimiter=",", ndmin=2)[:, 1]  # noqa: E731
        frames, ret = read("counters_total_frames.csv"), read("collection_reward_episode_reward_mean.csv")
        n = min(len(frames), len(ret))
        return {"source": "BenchMARL training rollouts (mean episode return per iteration)",
                "step_count": frames[:n].astype(int).tolist(), "return": [[round(float(x), 4)] for x in ret[:n]]}
    return {"source": None, "step_count": [], "return": []}


def _training_wall(run_dir: Path) -> float | None:
    if (run_dir / "result.json").exists():
        return _load(run_dir / "result.json").get("wall_s")
    from .benchmark import read_run

    return read_run(run_dir).elapsed_s


def _budget_refusal(run_dir: Path, meta: dict, budget: int, unit: str) -> str | None:
    """Why the run was not trained for ``budget``, or None (it was, or it does not say): an SB3
    run's ``config.yaml`` total_timesteps is the budget; a BenchMARL run trains whole batches,
    so its frames (``result.json``, else the actor's meta) are at least the budget and less than
    one batch (``frames_per_batch``) over it."""
    if (run_dir / "result.json").exists() or (meta.get("benchmarl") or {}).get("frames_per_batch"):
        frames = _load(run_dir / "result.json").get("frames") if (run_dir / "result.json").exists() else None
        frames = frames if frames is not None else meta.get("trained_timesteps")
        batch = (meta.get("benchmarl") or {}).get("frames_per_batch") or 1
        if frames is not None and not budget <= int(frames) < budget + batch:
            return (f"{run_dir}: trained {int(frames):,} frames (batches of {batch:,}), "
                    f"the row's budget is {budget:,} {unit}")
        return None
    if (run_dir / "config.yaml").exists():
        import yaml

        asked = (yaml.safe_load((run_dir / "config.yaml").read_text()) or {}).get("total_timesteps")
        if asked is not None and int(asked) != budget:
            return f"{run_dir}: trained for {int(asked):,}, the row's budget is {budget:,} {unit}"
    return None


def _plan(suite: Any, row_id: str, task: str) -> tuple[list[int], dict] | None:
    """The suite's seeds and training block of (row_id, task) (``suite`` a :class:`Suite` or its
    file), None without a suite; an error if the suite has no such row."""
    if suite is None:
        return None
    from .suite import load_suite, planned_training

    plan = planned_training(suite if hasattr(suite, "rows") else load_suite(suite), row_id, task)
    if plan is None:
        raise ValueError(f"the suite has no row {row_id!r} on {task}")
    return plan


def _find_row(table: dict, row_id: str, task: str) -> dict:
    for row in table["rows"]:
        if row["task"] == task and (row.get("training") or {}).get("id") == row_id:
            return row
    raise ValueError(f"table.json has no learned row {row_id!r} on {task} (known: "
                     f"{sorted({(r.get('training') or {}).get('id') for r in table['rows'] if r.get('training')})})")


def ship_run(run_dir: str | Path, row_id: str, *, table_path: str | Path = TABLE,
             policy_dir: str | Path = POLICY_DIR, suite: Any = None) -> Path:
    """Copy a finished run's model to ``policy_dir/<run>.npz|.zip``, evaluate it on its table
    row's episodes and write ``policy_dir/<run>.json`` (training record, curve, evaluation).
    ``run_dir`` is named ``<row id>_<task>_s<seed>`` (:func:`baselines.suite.run_dir`).  With
    ``suite`` (a suite file or :class:`baselines.suite.Suite`) the row's seeds, budget and
    commands are the suite's, and a seed it does not list or a run of another budget is refused;
    without, the table row's ``training`` block's."""
    from vd_env.tasks import load_task

    from .suite import machine

    run_dir, policy_dir = Path(run_dir), Path(policy_dir)
    table = _load(Path(table_path))
    artefact, ext = _artefact(run_dir)
    meta = model_spec(run_dir.name, artefact).meta or {}
    task = meta["task"]
    prefix = f"{row_id}_{task}_s"
    if not run_dir.name.startswith(prefix) or not run_dir.name[len(prefix):].isdigit():
        raise ValueError(f"{run_dir}: expected a run folder named {prefix}<seed> (row {row_id!r}, task {task})")
    seed = int(run_dir.name[len(prefix):])
    row = _find_row(table, row_id, task)
    plan = _plan(suite, row_id, task)
    seeds, training = plan if plan is not None else (row["seeds"], row["training"])
    if plan is not None and seed not in seeds:
        raise ValueError(f"{run_dir}: seed {seed} is not one of the suite's seeds for {row_id} on {task} ({seeds})")
    refusal = _budget_refusal(run_dir, meta, training["budget"], training["budget_unit"])
    if refusal is not None:
        raise ValueError(refusal)
    policy_dir.mkdir(parents=True, exist_ok=True)
    shipped = policy_dir / f"{run_dir.name}{ext}"
    shutil.copyfile(artefact, shipped)
    episodes, episode_seed = table_episodes(table, task)
    evaluation = evaluate_seed(shipped, row["policy"], episodes, episode_seed, seed)
    # this seed's command: its run folder follows "/" (--out runs/...) or "=" (run_name=...)
    commands = [c for c in training["commands"] if any(f"{sep}{run_dir.name} " in c + " " for sep in "/=")]
    steps = meta.get("trained_timesteps")
    per_copy = 1 if ext == ".npz" or meta.get("team") else load_task(task).scenario.n_arms  # SB3: arm steps
    record = {"policy": shipped.as_posix(), "row_id": row_id, "row": row["policy"], "task": task, "seed": seed,
              "training": {"command": commands[0] if commands else None, "wall_s": _training_wall(run_dir),
                           "trained_timesteps": steps,
                           "trained_copy_steps": None if steps is None else int(steps) // per_copy,
                           "budget": training["budget"], "budget_unit": training["budget_unit"],
                           "machine": machine()},
              "curve": run_curve(run_dir, load_task(task).scenario.n_arms), "evaluation": evaluation}
    out = policy_dir / f"{run_dir.name}.json"
    _dump(out, record)
    return out


def _machines(seeds: list[int], machines: list[str | None]) -> str | None:
    """A row's machine: its seeds' (each record's, else the table's), one, or each with its seeds."""
    names = list(dict.fromkeys(machines))
    if len(names) == 1:
        return names[0]
    return "; ".join(f"{m} (seed{'s' if machines.count(m) > 1 else ''} "
                     f"{', '.join(str(s) for s, n in zip(seeds, machines, strict=True) if n == m)})" for m in names)


def rows_from_records(table_path: str | Path = TABLE, policy_dir: str | Path = POLICY_DIR, *,
                      out_dir: str | Path | None = None, suite: Any = None) -> list[tuple[str, str]]:
    """Rewrite every learned row of the table whose seeds are all shipped (``policy_dir/*.json``,
    each recorded at the row's budget) from those records; learned rows with a seed not shipped
    get ``policy: null`` for it.  With ``suite`` (a suite file or :class:`baselines.suite.Suite`)
    a row the suite trains takes the suite's seeds and training block (budget, commands) when
    it is rewritten; the other rows keep the table's.  Also
    records each shipped seed's training wall time and curve in ``training.json``.  Writes
    ``table.json`` / ``table.md`` / ``headline.md`` / ``training.json`` (in ``out_dir``, default
    the table's folder);
    returns the (task, row) pairs rewritten."""
    from .benchmark import write_table

    table_path = Path(table_path)
    out_dir = Path(out_dir) if out_dir is not None else table_path.parent
    table = _load(table_path)
    from .suite import load_suite, planned_training

    if suite is not None and not hasattr(suite, "rows"):
        suite = load_suite(suite)
    records = {}
    for path in sorted(Path(policy_dir).glob("*.json")):
        rec = _load(path)
        records[(rec["row_id"], rec["task"], rec["seed"])] = rec
    rewritten, rows = [], []
    for row in table["rows"]:
        t = row.get("training")
        if row["kind"] != "model" or not t:
            rows.append(row)
            continue
        plan = planned_training(suite, t["id"], row["task"]) if suite is not None else None
        seeds, planned = plan if plan is not None else (row["seeds"], t)
        recs = [records.get((t["id"], row["task"], s)) for s in seeds]
        if all(r is not None and r["training"]["budget"] == planned["budget"] for r in recs):
            # a record shipped before records kept their machine: the one the table gave that seed
            known = dict(zip(row["seeds"], t.get("machine_per_seed") or [t.get("machine")] * len(row["seeds"]),
                             strict=True))
            machines = [r["training"].get("machine") or known.get(s, t.get("machine"))
                        for s, r in zip(seeds, recs, strict=True)]
            training = {**planned, "wall_s_per_seed": [r["training"]["wall_s"] for r in recs],
                        "machine": _machines(seeds, machines), "machine_per_seed": machines}
            new = learned_row([r["evaluation"] for r in recs], [r["policy"] for r in recs], training)
            rows.append(json.loads(json.dumps(_clean(new))))
            rewritten.append((row["task"], row["policy"]))
        else:
            row = dict(row)
            old = row.get("seed_results") or [{"seed": s, "success_rate": v} for s, v in
                                               zip(row["seeds"], row["success_per_seed"], strict=True)]
            row["seed_results"] = [{**o, "policy": None} for o in old]
            row["models"] = [{**m, "path": None} for m in row.get("models") or []]
            rows.append(row)
    from .suite import headline

    write_table(rows, out_dir, table_command(table), table.get("seed"))
    (out_dir / "headline.md").write_text(headline(rows))
    write_training_curves(rows, records, out_dir)
    write_record_curves(rows, records, out_dir)
    return rewritten


def write_record_curves(rows: list[dict], records: dict, out_dir: Path) -> list[Path]:
    """``curves_<Task>.png`` from the shipped records' learning curves (the run folders are not
    kept in the repository, the records are): per task, every learned row whose seeds are all
    recorded, each seed's curve as its record has it (SB3: the periodic evaluations' mean success
    and return; BenchMARL: its training rollouts' mean return), and the expert's success rate on
    the table's episodes dashed.  Tasks with no such row are left alone."""
    from .suite import plot_task_curves

    expert = {r["task"]: r["success_rate"] for r in rows if r["kind"] == "builtin" and r["policy"] == "expert"}
    series: dict[str, list] = {}
    for row in rows:
        t = row.get("training")
        if row["kind"] != "model" or not t:
            continue
        recs = [records.get((t["id"], row["task"], s)) for s in row["seeds"]]
        if any(r is None or not r.get("curve") for r in recs):
            continue
        curves = []
        for rec in recs:
            c = rec["curve"]
            ret = np.array([np.mean(v) for v in c["return"]], dtype=float)
            succ = (np.array([np.mean(v) for v in c["success"]], dtype=float) if c.get("success")
                    else np.full(len(ret), np.nan))
            curves.append((np.asarray(c["step_count"], dtype=float), succ, ret))
        series.setdefault(row["task"], []).append((row["policy"], t["trainer"], curves))
    return [plot_task_curves(task, s, Path(out_dir) / f"curves_{task}.png", expert.get(task))
            for task, s in series.items()]


def write_training_curves(rows: list[dict], records: dict, out_dir: Path) -> Path:
    """``training.json``: each learned row's training block plus, per shipped seed, its wall
    time, trained steps and learning curve (read by :func:`baselines.marl_eval.to_marl_eval`)."""
    summary = []
    for row in rows:
        t = row.get("training")
        if row["kind"] != "model" or not t:
            continue
        seeds = []
        for s in row["seeds"]:
            rec = records.get((t["id"], row["task"], s))
            seeds.append({"seed": s, "policy": rec["policy"] if rec else None,
                          "wall_s": rec["training"]["wall_s"] if rec else None,
                          "trained_timesteps": rec["training"]["trained_timesteps"] if rec else None,
                          "trained_copy_steps": rec["training"].get("trained_copy_steps") if rec else None,
                          "curve": rec["curve"] if rec else None})
        summary.append({"task": row["task"], "row": row["policy"], "seeds": row["seeds"], **t, "per_seed": seeds})
    path = Path(out_dir) / "training.json"
    _dump(path, summary)
    return path


def record_builtins(table_path: str | Path = TABLE, names: tuple[str, ...] = ("expert",), *,
                    tasks: list[str] | None = None) -> list[tuple[str, str]]:
    """Give the built-in rows ``names`` (on ``tasks``, default every task of the table) their
    per-episode record (``seed_results``, policy = the built-in's name), evaluated again on the
    row's episodes; refuses if the rerun's success count or episodes differ from the row's.
    The statistics compare learners with the expert run by run (:mod:`baselines.marl_eval`)."""
    from .benchmark import builtin_spec

    table_path = Path(table_path)
    table = _load(table_path)
    done = []
    for row in table["rows"]:
        if row["kind"] != "builtin" or row["policy"] not in names or (tasks and row["task"] not in tasks):
            continue
        ev = evaluate_row(builtin_spec(row["policy"]), row["task"], row["episodes"], row["seed"], keep_episodes=True)
        if ev["successes"] != row["successes"] or ev["initial_obs_digest"] != row["initial_obs_digest"]:
            raise RuntimeError(f"{row['task']} / {row['policy']}: the rerun scored {ev['successes']} (digest "
                               f"{ev['initial_obs_digest']}), the table {row['successes']} "
                               f"({row['initial_obs_digest']})")
        ev.pop("initial_observations")
        ev["training_seed"] = 0
        row["seed_results"] = [seed_result(json.loads(json.dumps(_clean(ev))), row["policy"])]
        done.append((row["task"], row["policy"]))
    _dump(table_path, table)
    return done


# ----------------------------------------------------------------------------- from the shipped files alone
def regenerate(table_path: str | Path = TABLE, *, out_dir: str | Path | None = None, episodes: int | None = None,
               log=print) -> dict:
    """Every learned row whose seeds all have a shipped ``policy``: each model evaluated again
    (no training, no record read) on the row's episodes (the first ``episodes`` of them if
    given), compared episode by episode with the table's ``seed_results``, and, over all the
    episodes, the row rebuilt.  Writes the table to ``out_dir`` if given.  Returns
    ``{"seeds": [...per seed: task, row, seed, policy, success_rate, recorded, mismatches]}``."""
    from .benchmark import write_table

    table = _load(Path(table_path))
    report, rows = [], []
    for row in table["rows"]:
        results = row.get("seed_results") or []
        if row["kind"] != "model" or not results or any(r.get("policy") is None for r in results):
            rows.append(row)
            continue
        per_seed = len(results[0]["success"])  # row["episodes"] pools the seeds
        n = per_seed if episodes is None else min(episodes, per_seed)
        seed_rows = []
        for rec in results:
            ev = evaluate_seed(rec["policy"], row["policy"], n, row["episode_seed"], rec["seed"])
            got = [int(bool(e["success"])) for e in ev["episodes_detail"]]
            wrong = [k for k, (a, b) in enumerate(zip(got, rec["success"][:n], strict=True)) if a != b]
            report.append({"task": row["task"], "row": row["policy"], "seed": rec["seed"], "policy": rec["policy"],
                           "episodes": n, "success_rate": ev["success_rate"],
                           "recorded": float(np.mean(rec["success"][:n])), "mismatched_episodes": wrong})
            log(f"{row['task']:18s} {row['policy']:20s} seed {rec['seed']}  {rec['policy']:44s} "
                f"success {100 * ev['success_rate']:5.1f}%  (table {100 * report[-1]['recorded']:5.1f}%, "
                f"{len(wrong)} episode(s) differ)")
            seed_rows.append(ev)
        if n == per_seed:
            new = learned_row(seed_rows, [r["policy"] for r in results], row.get("training"))
            rows.append(json.loads(json.dumps(_clean(new))))
        else:
            rows.append(row)
    if out_dir is not None:
        write_table(rows, out_dir, table_command(table), table.get("seed"))
    return {"seeds": report}


def add_row(name: str, policies: list[str | Path], *, table_path: str | Path = TABLE,
            out_dir: str | Path | None = None, seeds: list[int] | None = None, training: dict | None = None) -> dict:
    """A new algorithm's row: each of ``policies`` (one per training seed, all on one task)
    evaluated on the table's episodes of that task (checked by the initial-observation digest),
    aggregated as every learned row is, and written into the table (replacing a row of the same
    task and name) and ``marl_eval.json`` beside it.  Returns the row."""
    from .benchmark import write_table
    from .marl_eval import write_marl_eval

    table_path = Path(table_path)
    out_dir = Path(out_dir) if out_dir is not None else table_path.parent
    if not policies:
        raise ValueError("add_row: give one policy file per training seed")
    table = _load(table_path)
    metas = [model_spec(name, p) for p in policies]
    tasks = {m.task for m in metas}
    if len(tasks) != 1:
        raise ValueError(f"add_row: the policies are on different tasks ({sorted(tasks)}); one row is one task")
    task = tasks.pop()
    seeds = list(seeds) if seeds is not None else [
        int(m.meta.get("seed")) if isinstance((m.meta or {}).get("seed"), int) else k for k, m in enumerate(metas)]
    if len(seeds) != len(policies) or len(set(seeds)) != len(seeds):
        raise ValueError(f"add_row: expected {len(policies)} distinct seeds, got {seeds}")
    episodes, episode_seed = table_episodes(table, task)
    seed_rows = [evaluate_seed(p, name, episodes, episode_seed, s) for p, s in zip(policies, seeds, strict=True)]
    digest = task_digest(table, task)
    if digest is not None and seed_rows[0]["initial_obs_digest"] != digest:
        raise ValueError(f"add_row: {policies[0]} met other episodes than the table's {task} rows "
                         f"(digest {seed_rows[0]['initial_obs_digest']} != {digest}): trained with task overrides?")
    row = json.loads(json.dumps(_clean(learned_row(seed_rows, [Path(p).as_posix() for p in policies], training))))
    rows = [r for r in table["rows"] if not (r["task"] == task and r["policy"] == name)]
    at = max((k for k, r in enumerate(rows) if r["task"] == task), default=len(rows) - 1) + 1
    rows.insert(at, row)
    write_table(rows, out_dir, table_command(table), table.get("seed"))
    training_path = table_path.parent / "training.json"
    training_runs = _load(training_path) if training_path.exists() else []
    write_marl_eval({"rows": rows}, training_runs, out_dir)
    return row

