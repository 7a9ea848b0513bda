"""The benchmark table: every policy on every task over the same seeded episodes, plus
learning curves from the training runs' logs.

    python -m baselines.benchmark                                   # zero, random, expert on every task
    python -m baselines.benchmark --tasks Carry CarryPointContact --episodes 50 \\
        --models "residual PPO=runs/ppo_residual_pointcontact/final_model.zip" \\
                 "PPO scratch=runs/ppo_absolute_pointcontact/final_model.zip" --out docs/benchmark
    python -m baselines.benchmark --no-table --curves runs/ppo_residual_pointcontact runs/ppo_absolute_pointcontact

Writes ``OUT/table.md`` and ``OUT/table.json`` (one row per (task, policy)), and with
``--curves`` one ``OUT/curves_<Task>.png`` per task with a run and ``OUT/training.md`` /
``training.json`` (each run's budget, wall time, throughput).  ``--render TABLE.json``
re-writes ``table.md`` from a ``table.json`` (e.g. after a formatting change).

**Episodes.** Episode ``k`` of every row is ``reset(seed=SEED + k)`` (default ``SEED`` =
10 000, disjoint from the training runs' evaluation seeds ``seed + 1 000 000`` and their
training copies' seeds ``0 ... num_copies - 1``), so every policy meets the same
episodes; each row stores a digest of its episodes' initial observations
(``initial_obs_digest``), equal across the rows of a task (unless a model was trained with
task overrides that change the episodes).

**Built-in policies** (``--policies``, comma-separated):

=================  ==========  ===========================================================
name               mode        actions
=================  ==========  ===========================================================
``zero``           absolute    all zero: no joint torque at all (the arms only move under
                               the object's constraint forces); *not* residual mode, where
                               zero is the expert
``random``         absolute    uniform in [-1, 1] (seeded by ``SEED``): the untrained
                               from-scratch baseline
``expert``         residual    the paper's planner (residual 0; ``tau^i`` re-evaluated by
                               the env at every planner step)
``expert_absolute`` absolute   the planner's torque read from the observation and held over
                               the control period (what behaviour cloning imitates)
``random_residual`` residual   the expert plus a uniform residual (``residual_scale`` 10 N m)
=================  ==========  ===========================================================

**Models** (``--models NAME=PATH.zip``): a model saved by :mod:`baselines.train` or
:mod:`baselines.bc` carries its task, task overrides, action mode and world
(``vd_meta``); it is evaluated on its own task only, in its own mode and world,
deterministically (mean action).

**Worlds.** Built-in policies run in each task's default world (pymunk for the physics
tasks), models in the world they were trained in (the ``world`` column).

**Columns.** Success rate with its Wilson 95% interval; episodes ended by a failure; time
to target (s) as mean ± 95% normal CI over the successful episodes; final position error (cm) and orientation error
(rad) as median and mean ± 95% CI over all episodes; effort = mean squared (clipped) action,
as :func:`baselines.evaluation.run_episodes` computes it (it depends on the mode: the residual
expert's is 0), and the mode-independent commanded torque RMS (N m, over active joints; in
residual mode the planner's part is the observation's ``tau`` block at the start of the
control period); the row's wall time (s) for its episodes.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import json
import math
import sys
import time
import zipfile
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vd_env.policies import DEFAULT_MODES
from vd_env.tasks import TASK_NAMES, load_task
from vd_env.validation import whole_arg

from .evaluation import EpisodeResult, make_policy, mean_ci, run_episodes, wilson

DEFAULT_SEED = 10_000
#: where a table goes unless ``--out`` says otherwise: never over the shipped docs/benchmark
#: (``baselines.suite`` regenerates that one on purpose)
DEFAULT_OUT = Path("results/benchmark")
#: name -> (runner policy, action mode): the built-ins in their default modes (the same in
#: every tool, :data:`vd_env.policies.DEFAULT_MODES`) and the two other-mode variants
BUILTINS: dict[str, tuple[str, str]] = {
    **{name: (name, mode) for name, mode in DEFAULT_MODES.items()},
    "expert_absolute": ("expert", "absolute"),
    "random_residual": ("random", "residual"),
}
DEFAULT_POLICIES = ("zero", "random", "expert")


@dataclass
class PolicySpec:
    """One policy to evaluate: a built-in (``builtin`` set) or a model (``path`` set)."""

    name: str
    builtin: str | None = None
    path: str | None = None
    action_mode: str = "residual"
    task: str | None = None  # a model's own task
    world: str | None = None  # a model's world
    overrides: dict | None = None
    meta: dict | None = None


def builtin_spec(name: str) -> PolicySpec:
    if name not in BUILTINS:
        raise ValueError(f"unknown built-in policy {name!r}; known: {', '.join(BUILTINS)}")
    runner_name, mode = BUILTINS[name]
    return PolicySpec(name=name, builtin=runner_name, action_mode=mode)


def _model_timesteps(path: Path) -> int | None:
    try:
        with zipfile.ZipFile(path) as zf:
            return int(json.loads(zf.read("data").decode()).get("num_timesteps"))
    except Exception:  # noqa: BLE001 - informational only
        return None


def model_spec(name: str, path: str | Path) -> PolicySpec:
    """A saved model as a :class:`PolicySpec` (task, mode, world from its ``vd_meta``)."""
    from .policies import read_meta

    path = Path(path)
    if not path.exists() and path.with_suffix(".zip").exists():
        path = path.with_suffix(".zip")
    if not path.exists():
        raise FileNotFoundError(f"model {name}: {path} does not exist")
    meta = read_meta(path)
    for key in ("task", "action_mode"):
        if key not in meta:
            raise ValueError(f"model {name}: {path} has no vd_meta[{key!r}] "
                             "(not saved by baselines.train / baselines.bc / baselines.benchmarl)")
    steps = meta.get("trained_timesteps") if path.suffix == ".npz" else _model_timesteps(path)
    meta = {**meta, "trained_timesteps": steps, "bc": meta.get("bc")}
    return PolicySpec(name=name, path=str(path), action_mode=meta["action_mode"], task=meta["task"],
                      world=meta.get("world"), overrides=dict(meta.get("task_overrides") or {}), meta=meta)


# ----------------------------------------------------------------------------- rows
class _Recorder:
    """Wraps a policy: records each episode's initial observations and the commanded torque."""

    def __init__(self, policy: Callable[[dict], dict], agents: list[str], max_joints: int, action_mode: str,
                 task_spec):
        from vd_env.policies import ExpertPolicy

        self.policy = policy
        self.agents = agents
        self.residual = action_mode == "residual"
        self.scale = task_spec.action.residual_scale if self.residual else task_spec.action.absolute_scale
        self.tau_scale = task_spec.action.absolute_scale
        probe = ExpertPolicy(max_joints, "absolute")
        self._tau, self._active = probe._tau, probe._active
        self.new_episode = True
        self.initial: list[np.ndarray] = []
        self.torque_sq: list[float] = []  # per episode: sum over steps of the mean squared active torque
        self.steps: list[int] = []

    def __call__(self, obs: dict) -> dict:
        actions = self.policy(obs)
        present = [a for a in self.agents if a in obs]  # arms that leave and join are agents only while coupled
        o = np.stack([np.asarray(obs[a], dtype=np.float64) for a in present])
        if self.new_episode:
            self.initial.append(o.astype(np.float32))
            self.torque_sq.append(0.0)
            self.steps.append(0)
            self.new_episode = False
        a = np.clip(np.stack([np.asarray(actions[ag], dtype=np.float64) for ag in present]), -1.0, 1.0)
        active = o[:, self._active] > 0
        torque = self.scale * a + (self.tau_scale * o[:, self._tau] if self.residual else 0.0)
        n = max(int(active.sum()), 1)
        self.torque_sq[-1] += float((torque[active] ** 2).sum() / n)
        self.steps[-1] += 1
        return actions

    def end_episode(self, _result) -> None:
        self.new_episode = True

    def digest(self) -> str:
        h = hashlib.sha1()
        for o in self.initial:
            h.update(np.round(o, 5).astype(np.float32).tobytes())
        return h.hexdigest()[:16]

    def torque_rms(self) -> list[float]:
        return [math.sqrt(s / max(n, 1)) for s, n in zip(self.torque_sq, self.steps, strict=True)]


def _clean(x: Any) -> Any:
    """JSON-safe: NaN/inf to None, numpy scalars to Python, tuples to lists."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return None if not math.isfinite(float(x)) else float(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def summarize_row(results: list[EpisodeResult], torque_rms: list[float]) -> dict:
    """The table's statistics of one row's episodes (NaN where undefined)."""
    n = len(results)
    wins = sum(r.success for r in results)
    lo, hi = wilson(wins, n)
    if n:  # runner.wilson can round to -1e-17 at 0 successes
        lo, hi = min(max(lo, 0.0), wins / n), max(min(hi, 1.0), wins / n)
    times = [r.time_to_target for r in results if r.success]
    ttt, ttt_ci = mean_ci(times)
    pos = [r.position_error for r in results]
    ori = [r.orientation_error for r in results]
    pos_m, pos_ci = mean_ci(pos)
    ori_m, ori_ci = mean_ci(ori)
    eff_m, eff_ci = mean_ci([r.effort for r in results])
    ret_m, ret_ci = mean_ci([r.episode_return for r in results])
    tq_m, tq_ci = mean_ci(torque_rms)
    return {
        "episodes": n,
        "successes": wins,
        "success_rate": wins / n if n else math.nan,
        "success_ci": [lo, hi],
        "time_to_target_mean": ttt,
        "time_to_target_ci": ttt_ci,
        "time_to_target_median": float(np.median(times)) if times else math.nan,
        "position_error_median": float(np.median(pos)) if n else math.nan,
        "position_error_mean": pos_m,
        "position_error_ci": pos_ci,
        "orientation_error_median": float(np.median(ori)) if n else math.nan,
        "orientation_error_mean": ori_m,
        "orientation_error_ci": ori_ci,
        "effort_mean": eff_m,
        "effort_ci": eff_ci,
        "torque_rms_mean": tq_m,
        "torque_rms_ci": tq_ci,
        "return_mean": ret_m,
        "return_ci": ret_ci,
        "steps_mean": float(np.mean([r.steps for r in results])) if n else math.nan,
        "failures": sum(r.failed for r in results),
    }


def evaluate_row(spec: PolicySpec, task: str, episodes: int, seed: int = DEFAULT_SEED, *,
                 world: str | None = None, keep_episodes: bool = False) -> dict:
    """One table row: ``spec`` on ``task`` over episodes ``seed ... seed + episodes - 1``."""
    from vd_env import multi_arm_v0

    from .policies import load_policy

    overrides = dict(spec.overrides or {})
    task_spec = load_task(task).with_overrides(**overrides) if overrides else load_task(task)
    world = world or spec.world or task_spec.world
    env = multi_arm_v0.parallel_env(task=task, world=world, action_mode=spec.action_mode, **overrides)
    try:
        if spec.builtin is not None:
            policy = make_policy(spec.builtin, env, seed=seed)
        else:
            model = load_policy(spec.path)
            if model.action_mode is not None and model.action_mode != spec.action_mode:
                raise ValueError(f"model {spec.name} acts in {model.action_mode} mode, not {spec.action_mode}")
            policy = model.act
        rec = _Recorder(policy, list(env.possible_agents), env.core.max_joints, spec.action_mode, task_spec)
        t0 = time.perf_counter()
        results = run_episodes(env, rec, episodes, seed=seed, on_episode=rec.end_episode)
        wall = time.perf_counter() - t0
    finally:
        env.close()
    row = {"task": task, "policy": spec.name, "action_mode": spec.action_mode, "world": world,
           "kind": "builtin" if spec.builtin is not None else "model", "seed": seed,
           **summarize_row(results, rec.torque_rms()), "wall_s": wall, "env_steps": int(sum(r.steps for r in results)),
           "initial_obs_digest": rec.digest(), "task_overrides": overrides}
    if spec.path is not None:
        meta = spec.meta or {}
        row["model"] = {"path": spec.path, "algo": meta.get("algo"), "trained_timesteps": meta.get("trained_timesteps"),
                        "bc": meta.get("bc") is not None}
    if keep_episodes:
        row["episodes_detail"] = [asdict(r) for r in results]
        row["initial_observations"] = rec.initial
        row["torque_rms_per_episode"] = rec.torque_rms()
    return row


def evaluate_table(tasks: list[str], policies: list[PolicySpec], episodes: int, seed: int = DEFAULT_SEED, *,
                   verbose: bool = True, keep_episodes: bool = False) -> list[dict]:
    """Rows for every built-in policy on every task, and every model on its own task
    (in the order of ``tasks``; a model whose task is not listed comes after)."""
    builtins = [p for p in policies if p.builtin is not None]
    models = [p for p in policies if p.builtin is None]
    order = list(tasks) + [m.task for m in models if m.task not in tasks]
    order = list(dict.fromkeys(order))
    rows = []
    for task in order:
        todo = (builtins if task in tasks else []) + [m for m in models if m.task == task]
        for spec in todo:
            row = evaluate_row(spec, task, episodes, seed, keep_episodes=keep_episodes)
            rows.append(row)
            if verbose:
                print(f"{task:18s} {spec.name:22s} {spec.action_mode:8s} success {100 * row['success_rate']:5.1f}% "
                      f"[{100 * row['success_ci'][0]:.0f}-{100 * row['success_ci'][1]:.0f}] "
                      f"pos {100 * row['position_error_median']:.2f} cm  {row['wall_s']:.1f} s", flush=True)
    return rows


# ----------------------------------------------------------------------------- formatting
def _fmt(x: float | None, digits: int = 2, scale: float = 1.0) -> str:
    if x is None or not math.isfinite(x):
        return "–"
    return f"{scale * x:.{digits}f}"


def _pm(mean, ci, digits=2, scale=1.0) -> str:
    if mean is None or not math.isfinite(mean):
        return "–"
    if ci is None or not math.isfinite(ci):
        return _fmt(mean, digits, scale)
    return f"{_fmt(mean, digits, scale)} ± {_fmt(ci, digits, scale)}"


def _budget(n: float, unit: str) -> str:
    word = "frames" if "frames" in unit else "epochs" if "epochs" in unit else "steps"
    return f"{n / 1e6:g} M {word}" if n >= 1e5 else f"{n:g} {word}"


def _label(row: dict) -> str:
    if row.get("seeds"):
        t = row.get("training") or {}
        budget = _budget(t["budget"], t.get("budget_unit", "")) + ", " if t.get("budget") else ""
        lost = any(r.get("policy") is None for r in row.get("seed_results") or [])
        return f"{row['policy']} ({budget}{len(row['seeds'])} seeds)" + (" †" if lost else "")
    if row["kind"] == "model":
        steps = (row.get("model") or {}).get("trained_timesteps")
        if (row.get("model") or {}).get("bc"):
            return row["policy"] if "BC" in row["policy"] else f"{row['policy']} (behaviour cloning)"
        return f"{row['policy']}" + (f" ({steps / 1e6:.2g} M steps)" if steps else "")
    return row["policy"]


COLUMNS = ("task", "policy", "mode", "world", "success [95% CI]", "failed", "time to target (s)",
           "final pos. error (cm): median / mean ± CI", "final orient. error (rad): median / mean ± CI",
           "effort (mean a²)", "torque RMS (N m)", "episodes", "wall (s)")


def markdown_table(rows: list[dict]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "|".join("---" for _ in COLUMNS) + "|"]
    for r in rows:
        lo, hi = r["success_ci"]
        succ = f"{100 * r['success_rate']:.0f}% [{_fmt(lo, 0, 100)}–{_fmt(hi, 0, 100)}]"
        if r.get("success_per_seed"):
            succ += " (" + "/".join(_fmt(x, 0, 100) for x in r["success_per_seed"]) + ")"
        ttt = _pm(r["time_to_target_mean"], r["time_to_target_ci"], 2)
        if r["successes"]:
            ttt += f" (n={r['successes']})"
        pos = (f"{_fmt(r['position_error_median'], 2, 100)} / "
               f"{_pm(r['position_error_mean'], r['position_error_ci'], 2, 100)}")
        ori = (f"{_fmt(r['orientation_error_median'], 3)} / "
               f"{_pm(r['orientation_error_mean'], r['orientation_error_ci'], 3)}")
        cells = [r["task"], _label(r), r["action_mode"], r["world"], succ, str(r["failures"]), ttt, pos, ori,
                 _fmt(r["effort_mean"], 3), _fmt(r["torque_rms_mean"], 1), str(r["episodes"]), _fmt(r["wall_s"], 1)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_table(rows: list[dict], out: str | Path, command: str | None = None, seed: int = DEFAULT_SEED,
                markdown_only: bool = False) -> tuple[Path, Path]:
    """``OUT/table.md`` and ``OUT/table.json`` of ``rows`` (``markdown_only``: the .md alone)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    n = sorted({r["episodes"] for r in rows})
    head = [
        f"Episodes k = 0 ... {max(n) - 1 if n else 0} seeded {seed} + k, the same for every policy of a task "
        f"(initial-observation digests in table.json).  Success: Wilson 95% interval.  Failed: episodes ended by a "
        f"failure (closed chain opened, joint overspeed, physics: a grasp broke).  Time to target: mean ± 95% CI over "
        f"the successful episodes (n).  Learned rows with seeds: success is the mean over the training seeds and the "
        f"episodes, its interval a 95% stratified bootstrap over seeds and episodes, then each seed's rate; the other "
        f"columns pool every seed's episodes.  Errors: median / mean ± 95% CI over all episodes.  Effort: mean "
        f"squared clipped action (mode-dependent: the residual expert's is 0); torque RMS: the commanded joint "
        f"torque, mode-independent.  Wall: the row's episodes, one process, single-threaded.  Learned rows' models "
        f"are in policies/ (table.json names each seed's file; `python -m baselines.benchmark --from-policies` "
        f"remakes the rows from them); † marks a row whose models were not kept (retrain it with training.md's "
        f"commands)."
    ]
    if command:
        head.append(f"\nMade by `{command}`.")
    md = "\n".join(head) + "\n\n" + markdown_table(rows)
    md_path, json_path = out / "table.md", out / "table.json"
    md_path.write_text(md)
    if markdown_only:
        return md_path, json_path
    json_rows = [
        {k: v for k, v in r.items() if k not in ("episodes_detail", "initial_observations", "torque_rms_per_episode")}
        for r in rows
    ]
    json_path.write_text(json.dumps(_clean({"seed": seed, "command": command, "rows": json_rows}), indent=1) + "\n")
    return md_path, json_path


# ----------------------------------------------------------------------------- curves
@dataclass
class RunLog:
    """A training run's learning curve (``eval/evaluations.npz``, else ``logs/progress.csv``)."""

    run_dir: Path
    name: str
    task: str
    action_mode: str
    world: str
    config: dict
    eval_timesteps: np.ndarray
    eval_success: np.ndarray
    eval_return: np.ndarray
    train_timesteps: np.ndarray
    train_success: np.ndarray
    elapsed_s: float | None
    total_timesteps: int | None

    @property
    def label(self) -> str:
        algo = str(self.config.get("algo", "ppo")).upper()
        if self.action_mode == "residual":
            return f"residual {algo}"
        return f"{algo} from BC" if self.config.get("init_from") else f"{algo} from scratch (absolute)"


def _read_progress(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _col(rows: list[dict], key: str, x: str = "time/total_timesteps") -> tuple[np.ndarray, np.ndarray]:
    xs, ys = [], []
    for r in rows:
        if r.get(key) not in (None, "") and r.get(x) not in (None, ""):
            xs.append(float(r[x]))
            ys.append(float(r[key]))
    return np.asarray(xs), np.asarray(ys)


def read_run(run_dir: str | Path) -> RunLog:
    """A run folder of :mod:`baselines.train` (``config.yaml``, ``logs/``, ``eval/``)."""
    import yaml

    run_dir = Path(run_dir)
    cfg_path = run_dir / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text()) if cfg_path.exists() else {}
    rows = _read_progress(run_dir / "logs" / "progress.csv")
    npz = run_dir / "eval" / "evaluations.npz"
    if npz.exists():
        with np.load(npz) as z:
            ts = np.asarray(z["timesteps"], dtype=float)
            ret = np.asarray(z["results"], dtype=float).reshape(len(ts), -1).mean(axis=1) if len(ts) else np.zeros(0)
            succ = (np.asarray(z["successes"], dtype=float).reshape(len(ts), -1).mean(axis=1)
                    if "successes" in z.files and len(ts) else np.full(len(ts), np.nan))
    else:
        ts, succ = _col(rows, "eval/success_rate")
        _, ret = _col(rows, "eval/mean_reward")
        if len(ret) != len(ts):
            ret = np.full(len(ts), np.nan)
    tr_ts, tr_succ = _col(rows, "rollout/success_rate")
    el_ts, elapsed = _col(rows, "time/time_elapsed")
    total = int(el_ts[-1]) if len(el_ts) else (int(ts[-1]) if len(ts) else None)
    return RunLog(run_dir=run_dir, name=run_dir.name, task=str(cfg.get("task", "?")),
                  action_mode=str(cfg.get("action_mode", "?")), world=str(cfg.get("world", "virtual")), config=cfg,
                  eval_timesteps=ts, eval_success=succ, eval_return=ret, train_timesteps=tr_ts, train_success=tr_succ,
                  elapsed_s=float(elapsed[-1]) if len(elapsed) else None, total_timesteps=total)


def expert_level(run: RunLog) -> dict:
    """The expert's success rate and mean return on ``run``'s evaluation episodes
    (:func:`baselines.callbacks.evaluate_vec` with ``eval_copies == eval_episodes`` plays
    exactly ``evaluate_parallel``'s episodes with the same seed)."""
    from vd_env.policies import ExpertPolicy

    from .evaluation import evaluate_parallel

    cfg = run.config
    n = int(cfg.get("eval_episodes", 16))
    seed = int(cfg.get("eval_seed", int(cfg.get("seed", 0)) + 1_000_000))
    task = load_task(run.task)  # the expert takes the blocks a task appends (other_arms, present) unpinned
    res = evaluate_parallel(ExpertPolicy(task.scenario.max_joints, "residual"), run.task, n, seed,
                            action_mode="residual", world=run.world, **(cfg.get("task_overrides") or {}))
    s = res.summary()
    return {"success_rate": s["success_rate"], "mean_return": s["mean_return"], "episodes": n, "seed": seed,
            "exact_episodes": int(cfg.get("eval_copies", n) or n) == n}


def plot_curves(runs: list[RunLog], out_png: str | Path, expert: dict | None = None, title: str | None = None) -> Path:
    """Eval success rate and eval return against SB3 timesteps for ``runs`` (one task), the
    expert's level dashed; training-rollout success (stochastic policy) dotted.  Uses the
    object-oriented Matplotlib API on an Agg canvas (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.2), dpi=110)
    FigureCanvasAgg(fig)
    ax_s, ax_r = fig.subplots(1, 2)
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    for i, run in enumerate(runs):
        c = colours[i % len(colours)]
        label = f"{run.label} [{run.name}]"
        if len(run.eval_timesteps):
            ax_s.plot(run.eval_timesteps, 100 * run.eval_success, "-o", ms=3, color=c, label=f"{label} (eval)")
            ax_r.plot(run.eval_timesteps, run.eval_return, "-o", ms=3, color=c, label=label)
        if len(run.train_timesteps):
            ax_s.plot(run.train_timesteps, 100 * run.train_success, ":", lw=1, color=c, alpha=0.7,
                      label=f"{run.label} (training rollouts)")
    if expert is not None:
        n = expert.get("episodes")
        ax_s.axhline(100 * expert["success_rate"], ls="--", color="k", lw=1.2,
                     label=f"expert ({100 * expert['success_rate']:.0f}% of the same {n} eval episodes)")
        if expert.get("mean_return") is not None:
            ax_r.axhline(expert["mean_return"], ls="--", color="k", lw=1.2, label="expert")
    n_arms = None
    if runs:
        try:
            n_arms = len(load_task(runs[0].task).scenario.arms)
        except Exception:  # noqa: BLE001
            n_arms = None
    xlabel = "SB3 timesteps (arm steps" + (f"; {n_arms} per copy step)" if n_arms else ")")
    ax_s.set(xlabel=xlabel, ylabel="success rate (%)", ylim=(-3, 103), title="evaluation success (deterministic)")
    ax_r.set(xlabel=xlabel, ylabel="mean episode return", title="evaluation return")
    from matplotlib.ticker import FuncFormatter

    for ax in (ax_s, ax_r):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="center right", framealpha=0.85)
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1e6:g} M" if x else "0"))
    fig.suptitle(title or (runs[0].task if runs else ""), fontsize=11)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png)
    return out_png


def training_summary(runs: list[RunLog]) -> list[dict]:
    """Each run's budget, wall time of ``learn`` (SB3's ``time/time_elapsed``, evaluations
    included) and throughput."""
    out = []
    for r in runs:
        last_eval = (float(r.eval_success[-1]) if len(r.eval_success) else None)
        best_eval = (float(np.nanmax(r.eval_success)) if len(r.eval_success) else None)
        out.append({"run": r.name, "task": r.task, "action_mode": r.action_mode, "world": r.world,
                    "algo": r.config.get("algo"), "init_from": r.config.get("init_from"),
                    "budget_timesteps": r.config.get("total_timesteps"), "trained_timesteps": r.total_timesteps,
                    "num_copies": r.config.get("num_copies"), "seed": r.config.get("seed"),
                    "wall_s": r.elapsed_s,
                    "timesteps_per_s": (r.total_timesteps / r.elapsed_s) if r.elapsed_s and r.total_timesteps else None,
                    "eval_episodes": r.config.get("eval_episodes"), "last_eval_success": last_eval,
                    "best_eval_success": best_eval})
    return out


def write_curves(run_dirs: list[str | Path], out: str | Path, *, with_expert: bool = True,
                 verbose: bool = True) -> list[Path]:
    """One ``curves_<Task>.png`` per task of ``run_dirs``, and ``training.md`` / ``.json``."""
    out = Path(out)
    runs = [read_run(d) for d in run_dirs]
    by_task: dict[str, list[RunLog]] = {}
    for r in runs:
        by_task.setdefault(r.task, []).append(r)
    paths, experts = [], {}
    for task, group in by_task.items():
        expert = None
        if with_expert and task in TASK_NAMES:
            expert = expert_level(group[0])
            experts[task] = expert
        world = group[0].world
        title = (f"{task} ({world} world): learning curves, {len(group)} run(s), "
                 f"eval on {group[0].config.get('eval_episodes')} fixed episodes")
        p = plot_curves(group, out / f"curves_{task}.png", expert, title)
        paths.append(p)
        if verbose:
            print(f"wrote {p}")
    summary = training_summary(runs)
    payload = _clean({"runs": summary, "expert_on_eval_episodes": experts})
    (out / "training.json").write_text(json.dumps(payload, indent=1) + "\n")
    lines = ["| run | task | mode | world | budget (SB3 timesteps) | wall (s) | throughput (timesteps/s) | "
             "final eval success | best eval success | expert on the same eval episodes |", "|" + "---|" * 10]
    for s in summary:
        e = experts.get(s["task"])
        mode = s["action_mode"] + (" (init BC)" if s["init_from"] else "")
        lines.append(f"| {s['run']} | {s['task']} | {mode} | {s['world']} | "
                     f"{s['budget_timesteps']:,} | {_fmt(s['wall_s'], 0)} | {_fmt(s['timesteps_per_s'], 0)} | "
                     f"{_fmt(s['last_eval_success'], 0, 100)}% | {_fmt(s['best_eval_success'], 0, 100)}% | "
                     f"{_fmt(e['success_rate'], 0, 100) + '%' if e else '–'} |")
    (out / "training.md").write_text("\n".join(lines) + "\n")
    return paths


def find_runs(root: str | Path = "runs") -> list[Path]:
    root = Path(root)
    if not root.is_dir():
        return []
    logged = ("eval/evaluations.npz", "logs/progress.csv")
    return sorted(p for p in root.iterdir() if p.is_dir() and any((p / f).exists() for f in logged))


# ----------------------------------------------------------------------------- CLI
def _parse_models(items: list[str]) -> list[PolicySpec]:
    specs = []
    for item in items:
        if "=" in item:
            name, path = item.split("=", 1)
        else:
            path = item
            name = Path(item).parent.name or Path(item).stem
        specs.append(model_spec(name.strip(), path.strip()))
    return specs


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m baselines.benchmark", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", nargs="+", default=list(TASK_NAMES), choices=TASK_NAMES, metavar="TASK",
                   help=f"tasks for the built-in policies (default: all {len(TASK_NAMES)})")
    p.add_argument(
        "--episodes", type=whole_arg("--episodes", minimum=1), default=20, help="episodes per row (default 20)"
    )
    p.add_argument("--seed", type=whole_arg("--seed", minimum=0), default=DEFAULT_SEED,
                   help=f"episode k is seeded SEED + k (default {DEFAULT_SEED})")
    p.add_argument("--policies", default=",".join(DEFAULT_POLICIES),
                   help=f"comma-separated built-ins ({', '.join(BUILTINS)}); '' for none (default: zero,random,expert)")
    p.add_argument("--models", nargs="*", default=[], metavar="NAME=PATH.zip",
                   help="trained models, each evaluated on its own task")
    p.add_argument("--out", default=str(DEFAULT_OUT), help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument("--no-table", action="store_true", help="only the curves")
    p.add_argument("--curves", nargs="*", default=None, metavar="RUN_DIR",
                   help="also plot learning curves of these run folders (none listed: every run under --runs)")
    p.add_argument("--runs", default="runs", help="where --curves looks for runs when none are listed")
    p.add_argument("--no-expert-line", action="store_true", help="curves without the expert's level")
    p.add_argument("--render", metavar="TABLE.json", help="only re-write table.md (in --out) from a table.json")
    p.add_argument("--quiet", action="store_true")
    shipped = p.add_argument_group("shipped policies (baselines.shipped, baselines.marl_eval)")
    shipped.add_argument("--table", default="docs/benchmark/table.json",
                         help="the table the options below read (default docs/benchmark/table.json)")
    shipped.add_argument(
        "--from-policies",
        action="store_true",
        help="re-evaluate every learned row's shipped policies (no training) and write the table to --out",
    )
    shipped.add_argument("--check-episodes", type=whole_arg("--check-episodes", minimum=1), default=None, metavar="N",
                         help="with --from-policies: only the first N episodes, compared with the table's records")
    shipped.add_argument("--ship", nargs="+", metavar="RUN_DIR",
                         help="copy finished runs' models to policies/, evaluate them, and rewrite the --table rows "
                              "whose seeds are all shipped (needs --row-id)")
    shipped.add_argument("--row-id", help="with --ship: the table row's training id (mappo, ippo, ppo_residual, ...)")
    shipped.add_argument("--from-records", action="store_true",
                         help="rewrite the --table rows whose seeds are all shipped, training.json and the learning "
                              "curves (curves_<Task>.png) from policies/*.json alone: no training, no evaluation "
                              "(--ship does this after shipping)")
    shipped.add_argument("--suite", default=None, metavar="SUITE.yaml",
                         help="with --ship: the suite file whose seeds, budgets and commands the rows take "
                              "(default configs/benchmark/learned.yaml if it exists; 'none': the table's own)")
    shipped.add_argument("--add-row", nargs="+", metavar=("NAME", "POLICY"),
                         help="a new algorithm's row: NAME then one policy file per training seed; evaluated on the "
                              "table's episodes and written into --table and marl_eval.json beside it")
    shipped.add_argument("--marl-eval", action="store_true",
                         help="write marl_eval.json, aggregate.md/.json and performance_profiles.png beside --table")
    args = p.parse_args(argv)
    if args.from_policies or args.ship or args.add_row or args.marl_eval or args.from_records:
        return _shipped_main(args, p)
    if args.render:
        data = json.loads(Path(args.render).read_text())
        md, _ = write_table(data["rows"], args.out, data.get("command"), data.get("seed", DEFAULT_SEED),
                            markdown_only=True)
        if not args.quiet:
            print(f"wrote {md}")
        return 0
    if args.episodes < 1:
        p.error("--episodes must be at least 1")
    try:
        policies = [builtin_spec(n.strip()) for n in args.policies.split(",") if n.strip()]
        policies += _parse_models(args.models)
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not args.no_table:
        if not policies:
            p.error("no policies (pass --policies and/or --models, or --no-table)")
        t0 = time.perf_counter()
        rows = evaluate_table(args.tasks, policies, args.episodes, args.seed, verbose=not args.quiet)
        given = argv if argv is not None else sys.argv[1:]
        command = "python -m baselines.benchmark " + " ".join(_quote(a) for a in given)
        md, js = write_table(rows, args.out, command, args.seed)
        if not args.quiet:
            print(f"wrote {md} and {js} ({len(rows)} rows, {time.perf_counter() - t0:.0f} s)")
    if args.curves is not None:
        dirs = args.curves or find_runs(args.runs)
        if not dirs:
            print(f"error: no runs to plot (none under {args.runs})", file=sys.stderr)
            return 2
        write_curves(dirs, args.out, with_expert=not args.no_expert_line, verbose=not args.quiet)
    return 0


def _shipped_main(args: argparse.Namespace, p: argparse.ArgumentParser) -> int:
    """The shipped-policy commands (see :mod:`baselines.shipped`)."""
    from . import shipped
    from .marl_eval import write_marl_eval
    from .suite import load_suite

    table = Path(args.table)
    if not table.is_file():
        p.error(f"--table: {table} does not exist")
    try:
        if args.ship or args.from_records:
            suite = args.suite or (str(shipped.SUITE) if shipped.SUITE.is_file() else "none")
            suite = None if suite == "none" else load_suite(suite)
        if args.ship:
            if not args.row_id:
                p.error("--ship needs --row-id (the table row's training id, e.g. mappo)")
            for run in args.ship:
                record = shipped.ship_run(run, args.row_id, table_path=table, suite=suite)
                ev = json.loads(record.read_text())["evaluation"]
                print(f"shipped {run}: {record} (success {100 * ev['success_rate']:.0f}% on the table's episodes)")
            for task, row in shipped.rows_from_records(table, suite=suite):
                print(f"rewrote {task} / {row} from its shipped seeds")
        elif args.from_records:
            for task, row in shipped.rows_from_records(table, suite=suite):
                print(f"rewrote {task} / {row} from its shipped seeds")
            print(f"wrote {table.parent / 'training.json'} and the curves_<Task>.png of those rows' tasks")
        if args.add_row:
            if len(args.add_row) < 2:
                p.error("--add-row NAME POLICY [POLICY ...]: give a name and at least one policy file")
            row = shipped.add_row(args.add_row[0], args.add_row[1:], table_path=table)
            per = "/".join(f"{100 * x:.0f}" for x in row["success_per_seed"])
            print(f"{row['task']} / {row['policy']}: success {100 * row['success_rate']:.1f}% "
                  f"[{100 * row['success_ci'][0]:.0f}-{100 * row['success_ci'][1]:.0f}] per seed {per}; "
                  f"wrote {table} and {table.parent / 'marl_eval.json'}")
        if args.from_policies:
            out = None if args.check_episodes else args.out
            report = shipped.regenerate(table, out_dir=out, episodes=args.check_episodes,
                                        log=(lambda *_: None) if args.quiet else print)
            wrong = [r for r in report["seeds"] if r["mismatched_episodes"]]
            print(f"{len(report['seeds'])} shipped seed(s) re-evaluated; {len(wrong)} differ from the table's records"
                  + ("" if out is None else f"; wrote {Path(out) / 'table.json'}"))
            if wrong:
                return 1
        if args.marl_eval:
            data = json.loads(table.read_text())
            training = table.parent / "training.json"
            stats = write_marl_eval(data, json.loads(training.read_text()) if training.exists() else [], table.parent)
            print(f"wrote {table.parent / 'marl_eval.json'}, aggregate.md / .json, performance_profiles.png "
                  f"({len(stats)} algorithms)")
    except (ValueError, FileNotFoundError) as exc:  # SuiteError is a ValueError
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def _quote(a: str) -> str:
    import shlex

    return shlex.quote(a)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
