"""Charts of the bench's cost against arms and batch, for docs/speed.md.

    vd-env bench --suite planner,machine --out docs/bench.json
    python tools/bench_charts.py docs/bench.json --out docs/figures/bench

reads the sweeps of a full (not ``--quick``) bench run and draws, in microseconds of one core's
wall time per unit of work (lower is better):

* ``cost_vs_arms.png``: one RK4 step of one copy of a ring of n arms x 4 joints
  (``vd_env.scenario.generators.ring_scenario``), n = 2 ... 12, per step and per arm-step, at
  batch 1 and 1024;
* ``cost_vs_batch.png``: one copy-step against the batch size, 1 ... 4096: the planner's RK4 step
  of the paper's 3 x 4 arms (1 and 50 steps per call; suite ``planner``) and the Gymnasium
  vector env's whole control step on ``Carry`` (sensing, observation, reward and resets included;
  suite ``machine``'s batch sweep).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _need(data: dict, key: str, path: Path) -> list:
    rows = data.get(key)
    if not rows:
        raise SystemExit(f"{path}: no '{key}' rows; run vd-env bench --suite planner,machine --out {path} first")
    return rows


def cost_vs_arms(data: dict, path: Path, out: Path) -> Path:
    rows = _need(data, "arms", path)
    fig, (ax_step, ax_arm) = plt.subplots(1, 2, figsize=(9, 3.6))
    for batch in sorted({r["batch"] for r in rows}):
        sel = sorted((r for r in rows if r["batch"] == batch), key=lambda r: r["arms"])
        arms = [r["arms"] for r in sel]
        ax_step.plot(arms, [r["us_per_step"] for r in sel], "o-", label=f"batch {batch}")
        ax_arm.plot(arms, [r["us_per_arm_step"] for r in sel], "o-", label=f"batch {batch}")
    ax_step.set(xlabel="arms (4 joints each)", ylabel="us per copy-step", title="one RK4 step of one copy")
    ax_arm.set(xlabel="arms (4 joints each)", ylabel="us per arm-step", title="per arm")
    for ax in (ax_step, ax_arm):
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
        ax.legend()
    fig.tight_layout()
    target = out / "cost_vs_arms.png"
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def cost_vs_batch(data: dict, path: Path, out: Path) -> Path:
    planner = sorted(_need(data, "paper_3x4", path), key=lambda r: r["batch"])
    vector = sorted(_need(data.get("machine", {}), "batch_sweep", path), key=lambda r: r["copies"])
    fig, ax = plt.subplots(figsize=(6.4, 4))
    batches = [r["batch"] for r in planner]
    ax.plot(batches, [1e6 / r["steps_per_s_1_per_call"] for r in planner], "o-",
            label="planner RK4 step, 1 step per call")
    ax.plot(batches, [1e6 / r["steps_per_s_50_per_call"] for r in planner], "o-",
            label="planner RK4 step, 50 steps per call")
    ax.plot([r["copies"] for r in vector], [1e6 / r["env_steps_per_s"] for r in vector], "s-",
            label="vector env control step (Carry)")
    ax.set(xscale="log", yscale="log", xlabel="copies in the batch", ylabel="us per copy-step",
           title="cost per copy against batch size (paper's 3 arms x 4 joints)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    target = out / "cost_vs_batch.png"
    fig.savefig(target, dpi=110)
    plt.close(fig)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python tools/bench_charts.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("bench", help="the bench JSON (vd-env bench --out)")
    parser.add_argument("--out", default="docs/figures/bench", help="folder for the PNGs")
    args = parser.parse_args(argv)
    path = Path(args.bench)
    if not path.is_file():
        parser.error(f"{path}: no such bench JSON (vd-env bench --suite planner,machine --out {path})")
    data = json.loads(path.read_text())
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for target in (cost_vs_arms(data, path, out), cost_vs_batch(data, path, out)):
        print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
