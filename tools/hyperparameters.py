"""The hyperparameters of every training config and of the benchmark's rows, as Markdown.

    python tools/hyperparameters.py                                       # print the tables
    python tools/hyperparameters.py --write docs/guide/hyperparameters.md # put them in the page

Read from the files that set them: ``configs/benchmark/learned.yaml`` (rows, tasks, budgets,
seeds), ``configs/train/*.yaml`` resolved by ``baselines.train.load_config`` (so the defaults a
file leaves out show too), and for BenchMARL the assignments in ``baselines/benchmarl.py``'s
``train()`` and its keyword defaults (read from the source, no BenchMARL needed).
``tests/test_docs.py`` checks that the page's tables are what this prints.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))

import doc_tables  # noqa: E402

SUITE = ROOT / "configs" / "benchmark" / "learned.yaml"
TRAIN_CONFIGS = ROOT / "configs" / "train"
BENCHMARL = ROOT / "baselines" / "benchmarl.py"
#: resolved keys that are bookkeeping, not hyperparameters
BOOKKEEPING = ("log_dir", "run_name", "progress_bar", "tensorboard", "device", "verbose", "checkpoint_freq",
               "checkpoint_replay_buffer", "world_options", "task_overrides", "init_from")
#: what baselines/benchmarl.py's train() sets that is bookkeeping
BENCHMARL_BOOKKEEPING = ("render", "loggers", "create_json", "save_folder", "checkpoint_at_end", "sampling_device",
                         "train_device", "buffer_device")


def fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int):
        return f"{value:,}" if abs(value) >= 10_000 else str(value)
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, dict):
        return ", ".join(f"{k} {fmt(v)}" for k, v in value.items()) or "-"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return str(value)


def rel(path: Path) -> str:
    return str(Path(path).resolve().relative_to(ROOT))


def suite_rows() -> list[dict]:
    """Every (learned row, task) of the suite: trainer, budget, seeds, config or algorithm."""
    from baselines.suite import load_suite

    suite = yaml.safe_load(SUITE.read_text())
    planned = {r.id: r for r in load_suite(SUITE).rows}  # the seeds as the suite reads them (per task)
    out = []
    for row in suite["rows"]:
        budgets = row["budget"] if isinstance(row["budget"], dict) else {"default": row["budget"]}
        for task in row["tasks"]:
            config = (row.get("configs") or {}).get(task, row.get("config"))
            out.append({"row": row["name"], "id": row["id"], "trainer": row["trainer"], "task": task,
                        "budget": budgets.get(task, budgets.get("default")),
                        "seeds": planned[row["id"]].seeds_for(task),
                        "config": config, "algorithm": row.get("algorithm")})
    return out


def resolved(config: str | Path) -> dict:
    from baselines.train import load_config

    return load_config(ROOT / config)


def flat(cfg: dict) -> dict:
    """A resolved config's hyperparameters, flattened (``hyperparameters.n_steps`` -> ``n_steps``)."""
    out = {}
    for key, value in cfg.items():
        if key in BOOKKEEPING or key == "resolved":
            continue
        if key in ("hyperparameters", "policy_kwargs") and isinstance(value, dict):
            out.update(value)
        else:
            out[key] = value
    return out


def benchmark_table() -> str:
    lines = ["| task | row | trainer | budget | seeds | config or algorithm |", "|---|---|---|---:|---|---|"]
    for r in suite_rows():
        unit = "frames" if r["trainer"] == "benchmarl" else "timesteps"
        what = f"`{r['config']}`" if r["config"] else f"`{r['algorithm']}` (`baselines/benchmarl.py`)"
        lines.append(f"| {r['task']} | {r['row']} | {r['trainer']} | {fmt(r['budget'])} {unit} "
                     f"| {', '.join(map(str, r['seeds']))} | {what} |")
    return "\n".join(lines) + "\n"


def sb3_table() -> str:
    """One column per config the benchmark trains with, one row per resolved hyperparameter."""
    rows = [r for r in suite_rows() if r["trainer"] == "sb3"]
    configs = list(dict.fromkeys(r["config"] for r in rows))
    flats = {c: flat(resolved(c)) for c in configs}
    keys = list(dict.fromkeys(k for c in configs for k in flats[c] if k not in ("task", "total_timesteps")))
    header = "| | " + " | ".join(f"`{Path(c).stem}`" for c in configs) + " |"
    lines = [header, "|---|" + "---|" * len(configs)]
    for label, values in (
        (
            "benchmark rows",
            [
                "; ".join(
                    f"{name} on " + ", ".join(r["task"] for r in rows if r["config"] == c and r["row"] == name)
                    for name in dict.fromkeys(r["row"] for r in rows if r["config"] == c)
                )
                for c in configs
            ],
        ),
        (
            "budget (timesteps)",
            [", ".join(sorted({fmt(r["budget"]) for r in rows if r["config"] == c})) for c in configs],
        ),
    ):
        lines.append(f"| {label} | " + " | ".join(values) + " |")
    for key in keys:
        values = [fmt(flats[c].get(key)) for c in configs]
        if key == "world":
            values = ["the task's own" if v == "-" else v for v in values]
        lines.append(f"| `{key}` | " + " | ".join(values) + " |")
    return "\n".join(lines) + "\n"


def configs_table() -> str:
    """Every training config, as written in its file (a key it leaves out takes the default)."""
    lines = [
        "| config | algo | task | mode | total_timesteps | copies | hyperparameters | policy |",
        "|---|---|---|---|---:|---:|---|---|",
    ]
    for path in sorted(TRAIN_CONFIGS.glob("*.yaml")):
        cfg = resolved(rel(path))
        written = yaml.safe_load(path.read_text()) or {}
        extra = {k: written[k] for k in ("residual_init", "init_log_std", "sac_warmup", "init_from") if k in written}
        policy = {**(written.get("policy_kwargs") or {}), **extra}
        lines.append(
            f"| `{path.name}` | {cfg['algo']} | {cfg['task']} | {cfg['action_mode']} | {fmt(cfg['total_timesteps'])} "
            f"| {cfg['num_copies']} | {fmt(written.get('hyperparameters') or {})} | {fmt(policy)} |"
        )
    return "\n".join(lines) + "\n"


def benchmarl_settings() -> list[tuple[str, str]]:
    """``(setting, value)`` as ``baselines/benchmarl.py`` sets them: ``train()``'s keyword
    defaults, then its assignments to the experiment config (``cfg.X = ...``), the algorithm
    config and the MLP (``_mlp``), as source text."""
    tree = ast.parse(BENCHMARL.read_text())
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    train = funcs["train"]
    out = []
    args = train.args
    for arg, default in zip(args.kwonlyargs, args.kw_defaults, strict=True):
        if default is not None and arg.arg not in ("verbose",):
            out.append((f"train(..., {arg.arg}=)", ast.unparse(default)))
    for func, owner, label in ((train, "cfg", "ExperimentConfig"), (train, "algorithm_config", "algorithm"),
                               (funcs["_mlp"], "config", "MlpConfig (actor and critic)")):
        for node in ast.walk(func):
            if not isinstance(node, ast.Assign):
                continue
            for target in node.targets:
                if (
                    isinstance(target, ast.Attribute)
                    and isinstance(target.value, ast.Name)
                    and target.value.id == owner
                ):
                    if target.attr not in BENCHMARL_BOOKKEEPING:
                        out.append((f"{label}.{target.attr}", ast.unparse(node.value)))
    for node in ast.walk(train):  # local names the values above use
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(node.targets[0], ast.Name) \
                and node.targets[0].id == "batch":
            out.append(("where batch", ast.unparse(node.value)))
    return out


def benchmarl_table() -> str:
    lines = ["| setting | value (source expression) |", "|---|---|"]
    lines += [f"| `{k}` | `{v}` |" for k, v in benchmarl_settings()]
    return "\n".join(lines) + "\n"


def tables() -> str:
    return ("**The benchmark's learned rows** (`configs/benchmark/learned.yaml`):\n\n" + benchmark_table()
            + "\n**Their Stable-Baselines3 configs**, resolved (every key, defaults included; the suite sets "
              "`task`, `total_timesteps` and `seed` per run):\n\n" + sb3_table()
            + "\n**BenchMARL** (MAPPO, IPPO), as `baselines/benchmarl.py` sets it (BenchMARL's own defaults "
              "otherwise):\n\n" + benchmarl_table()
            + "\n**Every training config** (`configs/train/`), as written (a key left out takes "
              "`baselines/train.py`'s default):\n\n" + configs_table())


def main(argv: list[str] | None = None) -> int:
    return doc_tables.main("hyperparameters", __doc__.split("\n\n")[0], tables, argv)


if __name__ == "__main__":
    raise SystemExit(main())
