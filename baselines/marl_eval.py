"""The benchmark in marl-eval's format, and the aggregate statistics drawn from it.

    python -m baselines.benchmark --marl-eval        # docs/benchmark/marl_eval.json, aggregate.md/.json, profile png

**Format** (marl-eval's raw-data layout, as BenchMARL's ``JsonWriter`` writes it)::

    {"vd_env": {TASK: {ALGORITHM: {"seed_0": {"step_0": {"step_count": N, "return": [...], ...},
                                              ...,
                                              "absolute_metrics": {"success_rate": [...], "return": [...]}}}}}}

``ALGORITHM`` is a table row's name (``"MAPPO (BenchMARL)"``) or a built-in (``"expert"``).
``absolute_metrics`` are the shipped model's per-episode results on the table's episodes
(``episode_seed + k``; ``success_rate`` 1 or 0 per episode, ``return``, ``time_to_target`` in s,
``null`` when it never arrived), from ``table.json``'s ``seed_results``.  The steps are the
run's learning curve from ``training.json`` (an SB3 run's periodic evaluations: per-episode
``success_rate`` and ``return``; a BenchMARL run's training rollouts: their mean ``return``,
one value a step), then a last step with the absolute metrics at the steps trained.
``step_count`` counts copy steps (every arm's step: BenchMARL's frames; an SB3 run's arm steps
divided by the arms), but a new row's last step, which is its model's own count.  The expert is
deterministic and untrained: one ``seed_0`` with one step at 0.  Rows whose models were not
kept (no per-episode record) are left out.

**Statistics** (:func:`aggregate`), following rliable (Agarwal et al., 2021) on the success
rate per (run, task), which is already on [0, 1] (no normalisation):

* IQM: the interquartile mean of the runs' scores pooled over the algorithm's tasks, with a
  95% stratified-bootstrap interval (runs resampled within each task), beside the expert's
  IQM on the same tasks (algorithms cover different tasks);
* probability of improvement over the expert, P(X > Y): for each task the Mann-Whitney
  statistic over (run of X, run of the expert) pairs, ties counting 1/2, averaged over the
  tasks both have, with the same bootstrap interval;
* performance profiles: the fraction of runs (over tasks) whose score exceeds tau, for tau
  in [0, 1].

rliable 1.2 (and marl-eval, on top of it) pulls arch, statsmodels, pandas, seaborn and scipy
into the environment; these three statistics are a few lines of numpy, so they are computed
here, by rliable's definitions.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

ENVIRONMENT = "vd_env"
BASELINE = "expert"
BOOTSTRAP_DRAWS = 2000
TAUS = np.linspace(0.0, 1.0, 101)


def _metrics(result: dict) -> dict:
    return {"success_rate": [float(x) for x in result["success"]], "return": list(result["return"]),
            "time_to_target": list(result["time_to_target"])}


def to_marl_eval(table: dict, training: list[dict]) -> dict:
    """marl-eval's raw-data dict of ``table`` (``table.json``) and ``training``
    (``training.json``'s list): see the module docstring."""
    curves = {(t["task"], t["row"], s["seed"]): s for t in training for s in (t.get("per_seed") or [])}
    data: dict = {ENVIRONMENT: {}}
    for row in table["rows"]:
        task = data[ENVIRONMENT].setdefault(row["task"], {})
        if row["kind"] == "builtin" and row.get("seed_results"):
            (res,) = row["seed_results"]
            m = _metrics(res)
            task[row["policy"]] = {"seed_0": {"step_0": {"step_count": 0, **m}, "absolute_metrics": m}}
            continue
        results = row.get("seed_results") or []
        if row["kind"] != "model" or not results or any("success" not in r for r in results):
            continue
        runs = {}
        models = row.get("models") or [{}] * len(results)
        for res, model in zip(results, models, strict=True):
            m = _metrics(res)
            steps = {}
            seed_train = curves.get((row["task"], row["policy"], res["seed"])) or {}
            curve = seed_train.get("curve") or {}
            for k, count in enumerate(curve.get("step_count") or []):
                step = {"step_count": int(count), "return": list(curve["return"][k])}
                if curve.get("success"):
                    step["success_rate"] = [float(x) for x in curve["success"][k]]
                steps[f"step_{k}"] = step
            final = seed_train.get("trained_copy_steps") or model.get("trained_timesteps") or 0
            steps[f"step_{len(steps)}"] = {"step_count": int(final), **m}
            runs[f"seed_{res['seed']}"] = {**steps, "absolute_metrics": m}
        task[row["policy"]] = runs
    data[ENVIRONMENT] = {t: algs for t, algs in data[ENVIRONMENT].items() if algs}
    return data


def run_scores(data: dict, metric: str = "success_rate") -> dict[str, dict[str, np.ndarray]]:
    """algorithm -> task -> each run's mean ``absolute_metrics[metric]``."""
    scores: dict[str, dict[str, np.ndarray]] = {}
    for env in data.values():
        for task, algs in env.items():
            for alg, runs in algs.items():
                vals = [np.mean(run["absolute_metrics"][metric]) for run in runs.values()]
                scores.setdefault(alg, {})[task] = np.asarray(vals, dtype=float)
    return scores


def iqm(x) -> float:
    """Interquartile mean (rliable's ``scipy.stats.trim_mean(x, 0.25)``: 25% cut each side)."""
    x = np.sort(np.asarray(x, dtype=float).ravel())
    cut = int(0.25 * len(x))
    return float(x[cut: len(x) - cut].mean())


def probability_of_improvement(x: dict[str, np.ndarray], y: dict[str, np.ndarray]) -> float:
    """P(X > Y) over the tasks both have: per task, the fraction of (run of X, run of Y) pairs
    where X scores higher (ties 1/2), then the mean over tasks."""
    tasks = sorted(set(x) & set(y))
    if not tasks:
        return float("nan")
    per_task = []
    for t in tasks:
        a, b = x[t][:, None], y[t][None, :]
        per_task.append(float(((a > b) + 0.5 * (a == b)).mean()))
    return float(np.mean(per_task))


def _bootstrap(scores: dict[str, np.ndarray], statistic, draws: int, rng) -> tuple[float, float]:
    stats = []
    for _ in range(draws):
        sample = {t: v[rng.integers(len(v), size=len(v))] for t, v in scores.items()}
        stats.append(statistic(sample))
    lo, hi = np.percentile(stats, [2.5, 97.5])
    return float(lo), float(hi)


def performance_profile(scores: dict[str, np.ndarray], taus=TAUS) -> np.ndarray:
    """The fraction of runs, pooled over tasks, whose score exceeds each tau."""
    pooled = np.concatenate(list(scores.values()))
    return np.array([(pooled > tau).mean() for tau in taus])


def aggregate(data: dict, baseline: str = BASELINE, draws: int = BOOTSTRAP_DRAWS, seed: int = 0) -> dict:
    """Per algorithm: its tasks, runs, IQM and mean success with 95% stratified-bootstrap
    intervals, P(improvement over ``baseline``) on the shared tasks with its interval, and the
    performance profile (success > tau)."""
    rng = np.random.default_rng(seed)
    scores = run_scores(data)
    base = scores.get(baseline, {})
    out = {}
    for alg, by_task in scores.items():
        entry = {"tasks": sorted(by_task), "runs": int(sum(len(v) for v in by_task.values())),
                 "iqm": iqm(np.concatenate(list(by_task.values()))),
                 "iqm_ci": _bootstrap(by_task, lambda s: iqm(np.concatenate(list(s.values()))), draws, rng),
                 "mean": float(np.mean(np.concatenate(list(by_task.values())))),
                 "profile_tau": TAUS.round(2).tolist(), "profile": performance_profile(by_task).tolist()}
        if alg != baseline and set(by_task) & set(base):
            shared = {t: by_task[t] for t in by_task if t in base}
            entry["p_improvement_over_" + baseline] = probability_of_improvement(shared, base)
            entry["p_improvement_ci"] = _bootstrap(shared, lambda s: probability_of_improvement(s, base), draws, rng)
            entry["shared_tasks"] = sorted(shared)
            entry[baseline + "_iqm_on_shared_tasks"] = iqm(np.concatenate([base[t] for t in shared]))
        out[alg] = entry
    return out


def aggregate_markdown(stats: dict, baseline: str = BASELINE) -> str:
    lines = ["| algorithm | tasks | runs | IQM success [95% CI] | mean success | "
             f"{baseline}'s IQM on these tasks | P(improvement over {baseline}) [95% CI] (shared tasks) |",
             "|---|---|---:|---|---:|---:|---|"]
    for alg, s in stats.items():
        lo, hi = s["iqm_ci"]
        p = s.get("p_improvement_over_" + baseline)
        poi = "–" if p is None else (f"{p:.2f} [{s['p_improvement_ci'][0]:.2f}–{s['p_improvement_ci'][1]:.2f}] "
                                     f"({', '.join(s['shared_tasks'])})")
        base = s.get(baseline + "_iqm_on_shared_tasks")
        base = "–" if base is None else f"{100 * base:.0f}%"
        lines.append(f"| {alg} | {', '.join(s['tasks'])} | {s['runs']} | {100 * s['iqm']:.0f}% "
                     f"[{100 * lo:.0f}–{100 * hi:.0f}] | {100 * s['mean']:.0f}% | {base} | {poi} |")
    return "\n".join(lines) + "\n"


def plot_profiles(stats: dict, path: Path) -> Path:
    """Performance profiles (fraction of runs with success > tau), one line per algorithm."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.2), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for alg, s in stats.items():
        ax.step(s["profile_tau"], s["profile"], where="post", lw=2 if alg == BASELINE else 1.4,
                ls="--" if alg == BASELINE else "-", label=f"{alg} ({len(s['tasks'])} tasks, {s['runs']} runs)")
    ax.set(xlabel="success rate tau", ylabel="fraction of runs with success > tau", ylim=(-0.02, 1.02),
           title="performance profiles (runs pooled over each algorithm's tasks)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path)
    return path


def write_marl_eval(table: dict, training: list[dict], out: str | Path) -> dict:
    """``OUT/marl_eval.json`` and the statistics: ``aggregate.json``, ``aggregate.md``,
    ``performance_profiles.png``.  Returns the statistics."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data = to_marl_eval(table, training)
    (out / "marl_eval.json").write_text(json.dumps(data) + "\n")
    stats = aggregate(data)
    (out / "aggregate.json").write_text(json.dumps(stats, indent=1) + "\n")
    head = ("Success rate per (run, task) from `marl_eval.json` (each shipped model on the table's episodes): "
            "IQM and probability of improvement as rliable defines them, 95% stratified-bootstrap intervals "
            f"({BOOTSTRAP_DRAWS} draws); made by `python -m baselines.benchmark --marl-eval`.  An algorithm's IQM "
            "pools its own tasks, so compare IQMs only between algorithms on the same tasks; P(improvement) uses "
            "the tasks it shares with the expert.  Profiles: `performance_profiles.png`.\n\n")
    (out / "aggregate.md").write_text(head + aggregate_markdown(stats))
    plot_profiles(stats, out / "performance_profiles.png")
    return stats
