"""The whole benchmark table from one YAML: train what is missing, evaluate every seed, aggregate.

    python -m baselines.suite configs/benchmark/learned.yaml                 # train (hours), evaluate, write
    python -m baselines.suite configs/benchmark/learned.yaml --no-train --runs runs/benchmark
    python -m baselines.suite configs/benchmark/learned.yaml --print-commands

The suite file (``configs/benchmark/learned.yaml``) names each learned row: an ``id`` (its run
folders are ``<runs>/<id>_<task>_s<seed>``), a display ``name``, a ``trainer`` (``sb3``,
``bc`` or ``benchmarl``), its ``tasks``, a ``budget`` (a number, or a mapping per task with
``default``), the training ``config`` (per task under ``configs``), and the ``seeds`` (the
file's ``seeds`` unless the row has its own: a list, or a mapping per task as ``budget`` is,
``default`` for the rest, itself the file's ``seeds`` if not given).  A run is trained only if its model is missing
(``final_model.zip``, ``bc_model.zip`` or BenchMARL's exported ``actor.npz``); BenchMARL runs
use the interpreter of ``--benchmarl-python`` (its own venv, see :mod:`baselines.benchmarl`).

Then every seed's model plays the table's episodes (``episode_seed + k``, the same for every
policy of a task, as in :mod:`baselines.benchmark`) and each row aggregates its seeds:

* ``success_rate``: the mean over seeds and episodes; ``success_ci``: a 95% stratified
  bootstrap interval (seeds resampled, then episodes within each seed; 2000 draws, as
  rliable's stratified bootstrap), so it widens when seeds disagree; ``success_per_seed``;
* ``return_iqm`` / ``position_error_iqm``: interquartile means of the pooled episodes
  (rliable / marl-eval's robust aggregate) with the same bootstrap interval;
* the other columns of :func:`baselines.benchmark.summarize_row` over the pooled episodes;
* ``seeds``, ``training`` (trainer, budget and its unit, wall time per seed, machine, the
  commands that made each seed).

Learning curves (``curves_<Task>.png``) show each row's mean over seeds with the min-max band.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vd_env.tasks import TASK_NAMES
from vd_env.validation import choice, whole
from vd_env.yamlio import brief, read_yaml

from .benchmark import (
    BUILTINS,
    DEFAULT_SEED,
    _clean,
    builtin_spec,
    evaluate_row,
    model_spec,
    summarize_row,
    write_table,
)
from .evaluation import EpisodeResult

TRAINERS = ("sb3", "bc", "benchmarl")
#: BenchMARL algorithms a benchmarl row may name.
BENCHMARL_ALGORITHMS = ("mappo", "ippo", "masac")
#: the file each trainer leaves when its run is complete
ARTIFACT = {"sb3": "final_model.zip", "bc": "bc_model.zip", "benchmarl": "actor.npz"}
BUDGET_UNIT = {"sb3": "SB3 timesteps (arm steps)", "bc": "epochs over 100 expert demos",
               "benchmarl": "BenchMARL frames (copy steps)"}
DEFAULT_BENCHMARL_PYTHON = ".venvs/benchmarl/bin/python"
#: where the suite's run folders are unless ``--runs`` says otherwise (the table's commands name them)
DEFAULT_RUNS = "runs/benchmark"
BOOTSTRAP_DRAWS = 2000


class SuiteError(ValueError):
    """A suite file that cannot be used; the message names the file and the field."""


@dataclass
class LearnedRow:
    """One learned row of the table (see the module docstring)."""

    id: str
    name: str
    trainer: str
    tasks: list[str]
    seeds: dict[str, list[int]]  # task or "default" -> training seeds
    config: str | None = None
    configs: dict[str, str] = field(default_factory=dict)
    budget: dict[str, int] = field(default_factory=dict)  # task or "default" -> budget
    algorithm: str | None = None
    init_from: str | None = None  # the id of a bc row whose seed-k model starts seed k

    def budget_for(self, task: str) -> int | None:
        return self.budget.get(task, self.budget.get("default"))

    def seeds_for(self, task: str) -> list[int]:
        return list(self.seeds.get(task, self.seeds["default"]))

    def config_for(self, task: str) -> str | None:
        return self.configs.get(task, self.config)


@dataclass
class Suite:
    episodes: int
    episode_seed: int
    builtins: list[str]
    rows: list[LearnedRow]


def _whole(value: Any, where: str, minimum: int = 0) -> int:
    """A whole number of at least ``minimum`` (3.0 is 3), by :func:`vd_env.validation.whole`."""
    return whole(value, where, minimum=minimum, error=SuiteError)


def _seed_list(value: Any, where: str) -> list[int]:
    """A non-empty list of distinct whole numbers (training seeds)."""
    if not isinstance(value, list) or not value:
        raise SuiteError(f"{where}: expected a list of distinct whole numbers, got {brief(value)}")
    seeds = [_whole(s, where) for s in value]
    if len(set(seeds)) != len(seeds):
        raise SuiteError(f"{where}: expected a list of distinct whole numbers, got {brief(value)}")
    return seeds


def _row_seeds(value: Any, where: str, tasks: list[str], default: list[int]) -> dict[str, list[int]]:
    """A row's ``seeds``: a list (every task), or a mapping task -> list with ``default`` for
    the other tasks (the file's ``seeds`` if not given); a key must be one of the row's tasks."""
    if not isinstance(value, dict):
        return {"default": _seed_list(value, where)}
    out = {"default": default}
    for task, seeds in value.items():
        if task != "default" and task not in tasks:
            raise SuiteError(f"{where}: {brief(task)} is not one of the row's tasks ({', '.join(tasks)}) "
                             f"nor default")
        out[str(task)] = _seed_list(seeds, f"{where}[{task}]")
    return out


def _config_path(name, where: str) -> str:
    """A training config as given, else under the shipped ``configs/`` (an installed wheel)."""
    from vd_env.resources import CONFIG_DIR

    if not isinstance(name, str):
        raise SuiteError(f"{where}: a training config must be a path, got {brief(name)}")
    if Path(name).is_file():
        return name
    parts = Path(name).parts
    shipped = CONFIG_DIR.joinpath(*parts[1:]) if parts and parts[0] == "configs" else None
    if shipped is not None and shipped.is_file():
        return str(shipped)
    raise SuiteError(f"{where}: training config {brief(name)} does not exist")


def load_suite(path: str | Path) -> Suite:
    """Read and check a suite file; every error names the file and the field."""
    path = Path(path)
    raw = read_yaml(path, SuiteError)
    src = path.name
    if not isinstance(raw, dict):
        raise SuiteError(f"{src}: expected a mapping at the top, got {brief(raw)}")
    unknown = set(raw) - {"episodes", "episode_seed", "builtins", "seeds", "rows"}
    if unknown:
        raise SuiteError(
            f"{src}: unknown field(s) {sorted(unknown)}; known: episodes, episode_seed, builtins, seeds, rows"
        )
    episodes = _whole(raw.get("episodes", 100), f"{src}: episodes", 1)
    episode_seed = _whole(raw.get("episode_seed", DEFAULT_SEED), f"{src}: episode_seed")
    builtins = raw.get("builtins", [])
    if not isinstance(builtins, list) or any(b not in BUILTINS for b in builtins):
        raise SuiteError(f"{src}: builtins must be a list of {list(BUILTINS)}, got {brief(builtins)}")
    default_seeds = _seed_list(raw.get("seeds", [0, 1, 2]), f"{src}: seeds")
    rows, ids = [], set()
    for k, item in enumerate(raw.get("rows") or []):
        where = f"{src}: rows[{k}]"
        if not isinstance(item, dict):
            raise SuiteError(f"{where}: expected a mapping, got {brief(item)}")
        known = {"id", "name", "trainer", "tasks", "seeds", "config", "configs", "budget", "algorithm", "init_from"}
        if set(item) - known:
            raise SuiteError(f"{where}: unknown field(s) {sorted(set(item) - known)}; known: {sorted(known)}")
        rid = item.get("id")
        if not isinstance(rid, str) or not rid.replace("_", "").isalnum() or rid in ids:
            raise SuiteError(f"{where}.id: expected a unique name of letters, digits and _, got {brief(rid)}")
        ids.add(rid)
        trainer = choice(item.get("trainer"), f"{where}.trainer", TRAINERS, error=SuiteError)
        tasks = item.get("tasks")
        if not isinstance(tasks, list) or not tasks or any(t not in TASK_NAMES for t in tasks):
            raise SuiteError(
                f"{where}.tasks: expected a list of task names ({', '.join(TASK_NAMES)}), got {brief(tasks)}"
            )
        seeds = _row_seeds(item.get("seeds", default_seeds), f"{where}.seeds", tasks, default_seeds)
        budget = item.get("budget", {})
        budget = budget if isinstance(budget, dict) else {"default": budget}
        budget = {str(t): _whole(b, f"{where}.budget[{t}]", 1) for t, b in budget.items()}
        if trainer != "bc" and any(row_budget is None for row_budget in
                                   (budget.get(t, budget.get("default")) for t in tasks)):
            raise SuiteError(f"{where}.budget: every task needs a budget (a number, or a mapping with default)")
        configs = {t: _config_path(c, where) for t, c in (item.get("configs") or {}).items()}
        if item.get("config") is not None:
            item = {**item, "config": _config_path(item["config"], where)}
        if trainer in ("sb3", "bc") and not (item.get("config") or configs):
            raise SuiteError(f"{where}.config: an {trainer} row needs a training config")
        if trainer == "benchmarl":
            choice(item.get("algorithm"), f"{where}.algorithm", BENCHMARL_ALGORITHMS, error=SuiteError)
        rows.append(LearnedRow(id=rid, name=str(item.get("name", rid)), trainer=trainer, tasks=list(tasks),
                               seeds=seeds, config=item.get("config"), configs=dict(configs), budget=budget,
                               algorithm=item.get("algorithm"), init_from=item.get("init_from")))
    by_id = {r.id: r for r in rows}
    for r in rows:
        if r.init_from is not None and (r.init_from not in by_id or by_id[r.init_from].trainer != "bc"):
            raise SuiteError(f"{src}: rows[{r.id}].init_from must name a bc row, got {brief(r.init_from)}")
    return Suite(episodes, episode_seed, list(builtins), rows)


# ----------------------------------------------------------------------------- training
def run_dir(runs: Path, row: LearnedRow | str, task: str, seed: int) -> Path:
    """``<runs>/<row id>_<task>_s<seed>`` (``row`` a row or its id)."""
    return runs / f"{row if isinstance(row, str) else row.id}_{task}_s{seed}"


def demos_path(runs: Path, task: str) -> Path:
    return runs / "demos" / f"{task}_expert_absolute.npz"


def train_commands(row: LearnedRow, task: str, seed: int, runs: Path, *, python: str,
                   benchmarl_python: str) -> list[list[str]]:
    """The commands that train seed ``seed`` of ``row`` on ``task`` (in order)."""
    out = run_dir(runs, row, task, seed)
    if row.trainer == "sb3":
        cmd = [python, "-m", "baselines.train", row.config_for(task), "--set", f"task={task}",
               "--set", f"total_timesteps={row.budget_for(task)}", "--set", f"seed={seed}",
               "--set", f"run_name={out.name}", "--set", f"log_dir={runs}", "--set", "progress_bar=false",
               "--set", "tensorboard=false", "--overwrite"]
        if row.init_from is not None:
            cmd += ["--set", f"init_from={run_dir(runs, row.init_from, task, seed) / ARTIFACT['bc']}"]
        return [cmd]
    if row.trainer == "bc":
        cmds = []
        if not demos_path(runs, task).exists():
            cmds.append([python, "-m", "baselines.collect_demos", task, "--episodes", "100", "--out",
                         str(runs / "demos"), "--action-mode", "absolute", "--overwrite", "--quiet", "--no-minari"])
        epochs = row.budget_for(task)
        cmds.append([python, "-m", "baselines.bc", str(demos_path(runs, task)), "--out", str(out), "--config",
                     row.config_for(task), "--seed", str(seed)] + (["--epochs", str(epochs)] if epochs else []))
        return cmds
    return [[benchmarl_python, "-m", "baselines.benchmarl", task, "--algorithm", row.algorithm, "--frames",
             str(row.budget_for(task)), "--seed", str(seed), "--out", str(out), "--quiet"]]


def _order(suite: Suite) -> list[LearnedRow]:
    """bc rows first (PPO from BC starts from their models)."""
    return sorted(suite.rows, key=lambda r: r.trainer != "bc")


def train_missing(suite: Suite, runs: Path, *, python: str, benchmarl_python: str, dry_run: bool = False,
                  log=print) -> list[list[str]]:
    """Train every (row, task, seed) whose model is missing; returns the commands (run unless ``dry_run``)."""
    done = []
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    env["PYTHONPATH"] = os.pathsep.join([str(Path.cwd()), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    for row in _order(suite):
        for task in row.tasks:
            for seed in row.seeds_for(task):
                out = run_dir(runs, row, task, seed)
                if (out / ARTIFACT[row.trainer]).exists():
                    continue
                for cmd in train_commands(row, task, seed, runs, python=python, benchmarl_python=benchmarl_python):
                    done.append(cmd)
                    log(" ".join(shlex.quote(c) for c in cmd))
                    if not dry_run:
                        runs.mkdir(parents=True, exist_ok=True)
                        log_file = runs / f"{out.name}.log"
                        with log_file.open("a") as fh:
                            subprocess.run(cmd, check=True, stdout=fh, stderr=subprocess.STDOUT, env=env)
    return done


# ----------------------------------------------------------------------------- aggregation
def iqm(values) -> float:
    """Interquartile mean: the mean of the middle 50% (rliable's ``trim_mean(x, 0.25)``)."""
    x = np.sort(np.asarray(values, dtype=float))
    x = x[np.isfinite(x)]
    if not len(x):
        return float("nan")
    cut = int(0.25 * len(x))
    return float(x[cut: len(x) - cut].mean())


def stratified_bootstrap(per_seed: list[np.ndarray], statistic, draws: int = BOOTSTRAP_DRAWS,
                         seed: int = 0) -> tuple[float, float]:
    """95% interval of ``statistic`` over seeds and episodes: each draw resamples the seeds
    with replacement, then each chosen seed's episodes with replacement."""
    rng = np.random.default_rng(seed)
    stats = np.empty(draws)
    for d in range(draws):
        chosen = rng.integers(len(per_seed), size=len(per_seed))
        sample = np.concatenate([per_seed[s][rng.integers(len(per_seed[s]), size=len(per_seed[s]))] for s in chosen])
        stats[d] = statistic(sample)
    lo, hi = np.nanpercentile(stats, [2.5, 97.5])
    return float(lo), float(hi)


def aggregate_seeds(rows: list[dict]) -> dict:
    """One table row from the per-seed rows of one (learned row, task): see the module docstring."""
    first = rows[0]
    digests = {r["initial_obs_digest"] for r in rows}
    if len(digests) != 1:
        raise RuntimeError(f"{first['task']} / {first['policy']}: the seeds met different episodes ({sorted(digests)})")
    per_seed = [[EpisodeResult(**e) for e in r["episodes_detail"]] for r in rows]
    pooled = [e for eps in per_seed for e in eps]
    torque = [t for r in rows for t in r["torque_rms_per_episode"]]
    out = {
        k: v
        for k, v in first.items()
        if k not in ("episodes_detail", "initial_observations", "torque_rms_per_episode", "model", "seed")
    }
    out.update(summarize_row(pooled, torque))
    success = [np.array([e.success for e in eps], dtype=float) for eps in per_seed]
    returns = [np.array([e.episode_return for e in eps]) for eps in per_seed]
    pos = [np.array([e.position_error for e in eps]) for eps in per_seed]
    out["success_ci"] = list(stratified_bootstrap(success, np.mean))
    out["success_interval"] = "95% stratified bootstrap over seeds and episodes"
    out["success_per_seed"] = [float(s.mean()) for s in success]
    out["return_iqm"] = iqm(np.concatenate(returns))
    out["return_iqm_ci"] = list(stratified_bootstrap(returns, iqm))
    out["position_error_iqm"] = iqm(np.concatenate(pos))
    out["position_error_iqm_ci"] = list(stratified_bootstrap(pos, iqm))
    out["seeds"] = [r["training_seed"] for r in rows]
    out["episode_seed"] = first["seed"]
    out["wall_s"] = float(sum(r["wall_s"] for r in rows))
    out["env_steps"] = int(sum(r["env_steps"] for r in rows))
    out["models"] = [r["model"] for r in rows]
    return out


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, no GPU, Python {platform.python_version()}"


def _training_wall(trainer: str, path: Path) -> float | None:
    """Seconds the run trained (SB3's time_elapsed, BenchMARL's run, BC: unknown)."""
    if trainer == "benchmarl":
        result = path / "result.json"
        if result.exists():
            return json.loads(result.read_text()).get("wall_s")
        timers = sorted(path.glob("*/*/scalars/timers_total_time.csv"))  # BenchMARL's own clock
        return float(np.loadtxt(timers[-1], delimiter=",", ndmin=2)[-1, 1]) if timers else None
    if trainer == "sb3":
        from .benchmark import read_run

        return read_run(path).elapsed_s
    return None


def training_block(row: LearnedRow, task: str, runs: Path, *, benchmarl_python: str,
                   walls: list[float | None] | None = None) -> dict:
    """A table row's ``training``: the trainer, budget and unit, wall time per seed (``walls``,
    else unknown), machine (and per seed: this one), threads and the commands of every seed
    (``python`` for the SB3 and bc interpreter, ``benchmarl_python`` for BenchMARL's, run
    folders under ``runs``)."""
    seeds = row.seeds_for(task)
    if walls is not None and len(walls) != len(seeds):
        raise ValueError(f"{row.id} on {task}: {len(walls)} wall time(s) for seeds {seeds}")
    return {"id": row.id, "trainer": row.trainer, "budget": row.budget_for(task),
            "budget_unit": BUDGET_UNIT[row.trainer],
            "wall_s_per_seed": list(walls) if walls is not None else [None] * len(seeds),
            "machine": machine(), "machine_per_seed": [machine()] * len(seeds), "threads": 1,
            "commands": [" ".join(shlex.quote(c) for c in cmd) for s in seeds
                         for cmd in train_commands(row, task, s, runs, python="python",
                                                   benchmarl_python=benchmarl_python)]}


def planned_training(suite: Suite, row_id: str, task: str, *, runs: Path | str = DEFAULT_RUNS,
                     benchmarl_python: str = DEFAULT_BENCHMARL_PYTHON) -> tuple[list[int], dict] | None:
    """The seeds and ``training`` block (walls unknown) the suite gives row ``row_id`` on
    ``task``, as :func:`evaluate_learned` writes them; None if the suite does not train that row
    on that task."""
    for row in suite.rows:
        if row.id == row_id and task in row.tasks:
            return row.seeds_for(task), training_block(row, task, Path(runs), benchmarl_python=benchmarl_python)
    return None


def _evaluate_seed(row: LearnedRow, task: str, seed: int, path: Path, suite: Suite) -> dict:
    """One seed's model on the table's episodes, cached beside the model (``table_eval.json``,
    reused while the model file, the episodes and the row's name are unchanged)."""
    stat = path.stat()
    key = {"episodes": suite.episodes, "episode_seed": suite.episode_seed, "name": row.name,
           "model_size": stat.st_size, "model_mtime_ns": stat.st_mtime_ns}
    cache = path.parent / "table_eval.json"
    if cache.exists():
        cached = json.loads(cache.read_text())
        if cached.get("key") == key:
            return cached["row"]
    r = evaluate_row(model_spec(row.name, path), task, suite.episodes, suite.episode_seed, keep_episodes=True)
    r.pop("initial_observations")
    r["training_seed"] = seed
    cache.write_text(json.dumps(_clean({"key": key, "row": r})) + "\n")
    return json.loads(cache.read_text())["row"]  # the same (JSON-clean) values whether cached or not


def evaluate_learned(suite: Suite, runs: Path, *, benchmarl_python: str, log=print) -> list[dict]:
    """The learned rows, every seed evaluated and aggregated (in the suite's order)."""
    rows = []
    for row in suite.rows:
        for task in row.tasks:
            per_seed = []
            seeds = row.seeds_for(task)
            for seed in seeds:
                path = run_dir(runs, row, task, seed) / ARTIFACT[row.trainer]
                if not path.exists():
                    raise FileNotFoundError(f"{row.id} on {task}, seed {seed}: {path} is missing (train it first)")
                per_seed.append(_evaluate_seed(row, task, seed, path, suite))
            agg = aggregate_seeds(per_seed)
            walls = [_training_wall(row.trainer, run_dir(runs, row, task, s)) for s in seeds]
            agg["training"] = training_block(row, task, runs, benchmarl_python=benchmarl_python, walls=walls)
            rows.append(agg)
            per = "/".join(f"{100 * s:.0f}" for s in agg["success_per_seed"])
            log(f"{task:18s} {row.name:22s} success {100 * agg['success_rate']:5.1f}% "
                f"[{100 * agg['success_ci'][0]:.0f}-{100 * agg['success_ci'][1]:.0f}] per seed {per}")
    return rows


def code_fingerprint() -> str:
    """A digest of the env's code, scenarios and tasks: a built-in policy's row depends on nothing else
    (not on the training configs or this suite file)."""
    import hashlib

    import vd_env
    from vd_env.resources import CONFIG_DIR

    h = hashlib.sha1()
    root = Path(vd_env.__file__).parent
    for path in sorted([*root.rglob("*.py"), *CONFIG_DIR.glob("*.yaml"), *(CONFIG_DIR / "tasks").glob("*.yaml")]):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def evaluate_builtins(suite: Suite, tasks: list[str], runs: Path | None = None, log=print) -> list[dict]:
    """The built-in policies' rows, cached under ``runs/builtins`` while the env's code
    (:func:`code_fingerprint`) and the episodes are unchanged."""
    rows = []
    key = {"episodes": suite.episodes, "episode_seed": suite.episode_seed, "code": code_fingerprint()}
    for task in tasks:
        for name in suite.builtins:
            cache = runs / "builtins" / f"{task}_{name}_{suite.episodes}x{suite.episode_seed}.json" if runs else None
            cached = json.loads(cache.read_text()) if cache is not None and cache.exists() else {}
            if cached.get("key") == key:
                r = cached["row"]
            else:
                r = evaluate_row(builtin_spec(name), task, suite.episodes, suite.episode_seed)
                if cache is not None:
                    cache.parent.mkdir(parents=True, exist_ok=True)
                    cache.write_text(json.dumps(_clean({"key": key, "row": r})) + "\n")
                    r = json.loads(cache.read_text())["row"]
            rows.append(r)
            log(f"{task:18s} {name:22s} success {100 * r['success_rate']:5.1f}%")
    return rows


def merge_rows(builtin_rows: list[dict], learned_rows: list[dict]) -> list[dict]:
    """Built-ins then learned rows, task by task (in TASK_NAMES order)."""
    order = {t: k for k, t in enumerate(TASK_NAMES)}
    rows = builtin_rows + learned_rows
    return sorted(rows, key=lambda r: (order.get(r["task"], len(order)), r["kind"] != "builtin"))


def headline(rows: list[dict]) -> str:
    """The learned rows beside the expert on their tasks, as Markdown (success mean [interval]
    (per seed), time to target, failures, torque RMS, budget)."""
    from .benchmark import _budget

    tasks = list(dict.fromkeys(r["task"] for r in rows if r.get("seeds")))
    lines = [
        "| task | policy | budget x seeds | success [95% CI] (per seed) | time to target (s) | failed "
        "| torque RMS (N m) |",
        "|---|---|---|---|---|---|---|",
    ]
    for task in tasks:
        for r in rows:
            if r["task"] != task or not (r.get("seeds") or r["policy"] in ("expert", "expert_absolute")):
                continue
            lo, hi = r["success_ci"]
            succ = f"{100 * r['success_rate']:.0f}% [{100 * lo:.0f}-{100 * hi:.0f}]"
            if r.get("success_per_seed"):
                succ += " (" + "/".join(f"{100 * x:.0f}" for x in r["success_per_seed"]) + ")"
            t = r.get("training") or {}
            budget = f"{_budget(t['budget'], t.get('budget_unit', ''))} x {len(r['seeds'])}" if r.get("seeds") else "-"
            ttt = "-" if r["time_to_target_mean"] is None else f"{r['time_to_target_mean']:.2f}"
            name = {"expert": "expert (residual 0)", "expert_absolute": "expert, absolute mode"}.get(
                r["policy"], r["policy"]
            )
            lines.append(f"| {task} | {name} | {budget} | {succ} | {ttt} | {r['failures']} / {r['episodes']} | "
                         f"{r['torque_rms_mean']:.1f} |")
    return "\n".join(lines) + "\n"


def write_training(learned: list[dict], out: Path) -> Path:
    """``OUT/training.md`` / ``training.json``: each learned row's budget, seeds, wall time
    per seed, machine and the command of its first seed (the others differ only in the seed)."""
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        "| task | row | trainer | budget | seeds | training wall per seed (s) "
        "| command (seed 0; others: --seed / seed=) |",
        "|---|---|---|---|---|---|---|",
    ]
    summary = []
    for r in learned:
        t = r["training"]
        walls = t["wall_s_per_seed"]
        wall = "/".join("?" if w is None else f"{w:.0f}" for w in walls)
        budget = f"{t['budget']:,} {t['budget_unit']}" if t.get("budget") else t["budget_unit"]
        first = [c for c in t["commands"] if "baselines.collect_demos" not in c][0]
        lines.append(f"| {r['task']} | {r['policy']} | {t['trainer']} | {budget} | {', '.join(map(str, r['seeds']))} | "
                     f"{wall} | `{first}` |")
        summary.append({"task": r["task"], "row": r["policy"], "seeds": r["seeds"], **t})
    machines = sorted({r["training"]["machine"] for r in learned})
    lines += ["", f"Machine: {'; '.join(machines)}; every run single-threaded (NUMBA_NUM_THREADS=1, "
              "OMP_NUM_THREADS=1, torch_threads 1), two runs side by side on the two cores."]
    (out / "training.md").write_text("\n".join(lines) + "\n")
    (out / "training.json").write_text(json.dumps(_clean(summary), indent=1) + "\n")
    return out / "training.md"


# ----------------------------------------------------------------------------- curves
def _sb3_curve(path: Path, n_arms: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    from .benchmark import read_run

    run = read_run(path)
    if not len(run.eval_timesteps):
        return None
    per_copy = 1 if run.config.get("team") else n_arms  # SB3 timesteps per copy step
    return run.eval_timesteps / per_copy, run.eval_success, run.eval_return


def _benchmarl_curve(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    scalars = sorted(path.glob("*/*/scalars"))
    if not scalars:
        return None
    read = lambda name: np.loadtxt(scalars[-1] / name, delimiter=",", ndmin=2)[:, 1]  # noqa: E731
    try:
        frames, ret = read("counters_total_frames.csv"), read("collection_reward_episode_reward_mean.csv")
    except OSError:
        return None
    n = min(len(frames), len(ret))
    return frames[:n], np.full(n, np.nan), ret[:n]


def write_seed_curves(suite: Suite, runs: Path, out: Path, expert: dict[str, float] | None = None,
                      log=print) -> list[Path]:
    """``curves_<Task>.png`` from the run folders: per learned row the mean over seeds and the
    min-max band of the evaluation success (SB3 runs' periodic deterministic evaluations) and of
    the episode return (SB3: those evaluations; BenchMARL: its training rollouts), against copy
    steps; ``expert`` (task -> success rate on the table's episodes) dashed."""
    from vd_env.tasks import load_task

    paths = []
    tasks = [t for t in TASK_NAMES if any(t in r.tasks for r in suite.rows if r.trainer != "bc")]
    for task in tasks:
        n_arms = load_task(task).scenario.n_arms
        series = []
        for row in (r for r in suite.rows if task in r.tasks and r.trainer != "bc"):
            curves = []
            for seed in row.seeds_for(task):
                path = run_dir(runs, row, task, seed)
                c = _sb3_curve(path, n_arms) if row.trainer == "sb3" else _benchmarl_curve(path)
                if c is not None:
                    curves.append(c)
            series.append((row.name, row.trainer, curves))
        paths.append(plot_task_curves(task, series, out / f"curves_{task}.png", (expert or {}).get(task)))
        log(f"wrote {paths[-1]}")
    return paths


def plot_task_curves(task: str, series: list[tuple[str, str, list]], path: Path, expert: float | None = None) -> Path:
    """One task's ``curves_<Task>.png``: per learned row ``(name, trainer, curves)``, each curve
    ``(copy steps, success, return)`` arrays of one seed (success NaN where the trainer does not
    evaluate), the mean over seeds and the min-max band (seeds cut to the shortest); ``expert``
    (its success rate on the table's episodes) dashed."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    fig = Figure(figsize=(11, 4.2), dpi=110)
    FigureCanvasAgg(fig)
    ax_s, ax_r = fig.subplots(1, 2)
    for k, (name, trainer, curves) in enumerate(series):
        if not curves:
            continue
        n = min(len(c[0]) for c in curves)
        x = np.asarray(curves[0][0][:n], dtype=float)
        colour = colours[k % len(colours)]
        label = f"{name} ({len(curves)} seeds)"
        for ax, j, scale in ((ax_s, 1, 100.0), (ax_r, 2, 1.0)):
            y = np.stack([np.asarray(c[j][:n], dtype=float) for c in curves]) * scale
            if np.isnan(y).all():
                continue
            ax.plot(x, y.mean(axis=0), "-", color=colour, label=label + (" rollouts" if trainer == "benchmarl" else ""))
            ax.fill_between(x, y.min(axis=0), y.max(axis=0), color=colour, alpha=0.2)
    if expert is not None:
        ax_s.axhline(100 * expert, ls="--", color="k", lw=1.2, label="expert (the table's episodes)")
    ax_s.set(xlabel="copy steps (every arm's step)", ylabel="success rate (%)", ylim=(-3, 103),
             title="evaluation success (deterministic), mean and min-max over seeds")
    ax_r.set(xlabel="copy steps (every arm's step)", ylabel="mean episode return",
             title="episode return (BenchMARL: training rollouts)")
    for ax in (ax_s, ax_r):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="lower right", framealpha=0.85)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v / 1e6:g} M" if v else "0"))
    fig.suptitle(f"{task}: learning curves", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


# ----------------------------------------------------------------------------- CLI
def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m baselines.suite", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("suite", help="suite file (configs/benchmark/learned.yaml)")
    p.add_argument("--runs", default=DEFAULT_RUNS, help=f"run folders (default {DEFAULT_RUNS})")
    p.add_argument("--out", default="docs/benchmark", help="table, curves (default docs/benchmark)")
    p.add_argument("--no-train", action="store_true", help="evaluate only; a missing model is an error")
    p.add_argument("--print-commands", action="store_true", help="print the training commands still to run, and stop")
    p.add_argument(
        "--benchmarl-python",
        default=os.environ.get("VD_ENV_BENCHMARL_PYTHON", DEFAULT_BENCHMARL_PYTHON),
        help=f"interpreter of BenchMARL's venv (default $VD_ENV_BENCHMARL_PYTHON or {DEFAULT_BENCHMARL_PYTHON})",
    )
    p.add_argument("--no-builtins", action="store_true", help="only the learned rows")
    args = p.parse_args(argv)
    try:
        suite = load_suite(args.suite)
    except SuiteError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    runs, out = Path(args.runs), Path(args.out)
    if args.print_commands or not args.no_train:
        train_missing(suite, runs, python=sys.executable, benchmarl_python=args.benchmarl_python,
                      dry_run=args.print_commands)
        if args.print_commands:
            return 0
    t0 = time.perf_counter()
    try:
        learned = evaluate_learned(suite, runs, benchmarl_python=args.benchmarl_python)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    builtin_rows = [] if args.no_builtins else evaluate_builtins(suite, list(TASK_NAMES), runs)
    rows = merge_rows(builtin_rows, learned)
    given = argv if argv is not None else sys.argv[1:]
    command = "python -m baselines.suite " + " ".join(shlex.quote(a) for a in given)
    md, js = write_table(rows, out, command, suite.episode_seed)
    print(f"wrote {md} and {js} ({len(rows)} rows, {time.perf_counter() - t0:.0f} s)")
    print(f"wrote {write_training(learned, out)}")
    (out / "headline.md").write_text(headline(rows))
    print(f"wrote {out / 'headline.md'}")
    expert = {r["task"]: r["success_rate"] for r in builtin_rows if r["policy"] == "expert"}
    write_seed_curves(suite, runs, out, expert)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
