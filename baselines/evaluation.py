"""Evaluating policies: play seeded episodes of any task with any per-agent policy (built-in,
or a model saved by :mod:`baselines.train` / :mod:`baselines.bc`) and summarise them.

    python -m baselines.evaluation Carry --policy expert --episodes 100
    python -m baselines.evaluation CarryPointContact --policy random --action-mode absolute
    python -m baselines.evaluation CarryPointContact --policy runs/ppo_residual_pointcontact/final_model.zip
    python -m baselines.evaluation all --world virtual,pymunk --episodes 100 --table docs/results/expert_table.md
    python -m baselines.evaluation CarryPhysics --gap --episodes 20

Episode ``k`` is ``env.reset(seed=seed + k)`` of the PettingZoo parallel env, so every policy
meets the same episodes.  A policy is a callable ``policy(observations: dict) -> actions: dict``
(each agent's action from the dict; the built-in ones use only each agent's own entry).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from vd_env import multi_arm_v0
from vd_env.env.core import ACTION_MODES
from vd_env.policies import POLICIES, Policy, choose_action_mode, make_policy
from vd_env.policy_files import check_fit, is_policy_file, load_policy, not_a_policy, task_mismatch
from vd_env.tasks import TASK_NAMES
from vd_env.validation import whole_arg
from vd_env.worlds import WORLD_NAMES


@dataclass
class EpisodeResult:
    """One episode: its seed, outcome, time to target (s; NaN if never), final errors,
    return, mean squared action (effort), length in steps."""

    seed: int
    success: bool
    failed: bool
    time_to_target: float
    position_error: float
    orientation_error: float
    episode_return: float
    effort: float
    steps: int


def _finite_or_nan(x) -> float:
    x = float(x)
    return x if math.isfinite(x) else math.nan


def run_episodes(env: multi_arm_v0.MultiArmParallelEnv, policy: Policy, episodes: int, *, seed: int = 0,
                 on_episode: Callable[[EpisodeResult], None] | None = None) -> list[EpisodeResult]:
    """Play ``episodes`` episodes with seeds ``seed, seed + 1, ...``."""
    results = []
    zero = np.zeros(env.core.max_joints, np.float32)  # the action of an arm that is not an agent now
    for k in range(episodes):
        obs, infos = env.reset(seed=seed + k)
        total, effort, steps = 0.0, 0.0, 0
        while env.agents:
            actions = policy(obs)
            # effort as the reward counts it: free joints of the coupled arms (the agents) only
            active = (env.core.snap.active[0] > 0) & env.core.coupled[0][:, None]
            obs, rewards, _, _, infos = env.step(actions)
            total += next(iter(rewards.values()))
            a = np.clip(np.stack([actions.get(agent, zero) for agent in env.possible_agents]), -1, 1)
            effort += float(np.sum(np.square(a) * active) / max(int(active.sum()), 1))
            steps += 1
        info = next(iter(infos.values()))
        result = EpisodeResult(
            seed=seed + k,
            success=bool(info["success"]),
            failed=bool(info["failed"]),
            time_to_target=_finite_or_nan(info["time_to_target"]),  # the env's inf until success
            position_error=float(info["position_error"]),
            orientation_error=float(info["orientation_error"]),
            episode_return=total,
            effort=effort / max(steps, 1),
            steps=steps,
        )
        results.append(result)
        if on_episode is not None:
            on_episode(result)
    return results


def mean_ci(values, z: float = 1.96) -> tuple[float, float]:
    """Mean and the half-width of its normal-approximation 95% confidence interval."""
    v = np.asarray([x for x in values if not math.isnan(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    half = z * v.std(ddof=1) / math.sqrt(v.size) if v.size > 1 else math.nan
    return float(v.mean()), float(half)


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a success rate (low, high)."""
    if n == 0:
        return math.nan, math.nan
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)  # clamp float round-off at 0 and 1


def summarize(results: list[EpisodeResult]) -> dict:
    """Success rate (with Wilson 95% interval), median and mean time to target over the
    successful episodes, median final errors, mean return and effort."""
    n = len(results)
    wins = sum(r.success for r in results)
    lo, hi = wilson(wins, n)
    times = [r.time_to_target for r in results if r.success]
    ttt, ttt_ci = mean_ci(times)
    return {
        "episodes": n,
        "success_rate": wins / n if n else math.nan,
        "success_ci": (lo, hi),
        "time_to_target_mean": ttt,
        "time_to_target_ci": ttt_ci,
        "time_to_target_median": float(np.median(times)) if times else math.nan,
        "final_position_error_median": float(np.median([r.position_error for r in results])) if n else math.nan,
        "final_orientation_error_median": float(np.median([r.orientation_error for r in results])) if n else math.nan,
        "return_mean": mean_ci([r.episode_return for r in results])[0],
        "effort_mean": mean_ci([r.effort for r in results])[0],
        "failures": sum(r.failed for r in results),
    }


def format_summary(task: str, policy: str, mode: str, s: dict) -> str:
    return (
        f"{task} / {policy} ({mode}): success {100 * s['success_rate']:.0f}% "
        f"[{100 * s['success_ci'][0]:.0f}-{100 * s['success_ci'][1]:.0f}%] of {s['episodes']}, "
        f"time to target {s['time_to_target_median']:.2f} s (median), "
        f"final error {100 * s['final_position_error_median']:.2f} cm / "
        f"{s['final_orientation_error_median']:.3f} rad (median)"
    )


def sim_to_sim_gap(task: str, episodes: int, *, seed: int = 0) -> dict:
    """The expert's task-point path in the pymunk world against the virtual world's, episode
    for episode (same seeds): the largest position (m) and angle (rad) deviation."""
    worst_pos, worst_ang = [], []
    for k in range(episodes):
        paths = {}
        for world in WORLD_NAMES:
            env = multi_arm_v0.parallel_env(task=task, world=world)
            env.reset(seed=seed + k)
            zero = {a: np.zeros(env.core.max_joints, np.float32) for a in env.possible_agents}
            path = [env.core.snap.task_pose[0].copy()]
            while env.agents:
                env.step(zero)
                path.append(env.core.snap.task_pose[0].copy())
            paths[world] = np.array(path)
            env.close()
        n = min(len(p) for p in paths.values())
        d = paths["virtual"][:n] - paths["pymunk"][:n]
        worst_pos.append(float(np.max(np.hypot(d[:, 0], d[:, 1]))))
        worst_ang.append(float(np.max(np.abs(d[:, 2]))))
    return {"task": task, "episodes": episodes, "max_position_deviation": max(worst_pos),
            "median_position_deviation": float(np.median(worst_pos)), "max_angle_deviation": max(worst_ang)}


def expert_table(rows: list[dict]) -> str:
    """Markdown table of :func:`summarize` rows (with ``task``, ``world``, ``policy``, ``mode``,
    ``wall_s``)."""
    lines = [
        "| task | world | policy | success (95% CI) | time to target, median (s) | final position error, median (cm) "
        "| final orientation error, median (rad) | episodes | wall (s) |",
        "|---|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        s = r["summary"]
        lines.append(
            f"| {r['task']} | {r['world']} | {r['policy']} ({r['mode']}) | {100 * s['success_rate']:.0f}% "
            f"({100 * s['success_ci'][0]:.0f}-{100 * s['success_ci'][1]:.0f}%) | {s['time_to_target_median']:.2f} | "
            f"{100 * s['final_position_error_median']:.2f} | {s['final_orientation_error_median']:.3f} | "
            f"{s['episodes']} | {r['wall_s']:.0f} |"
        )
    return "\n".join(lines) + "\n"


@dataclass
class EvalResult:
    """Per-episode results of an evaluation (and their means)."""

    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    position_errors: list[float] = field(default_factory=list)  # at the episode's end, m
    orientation_errors: list[float] = field(default_factory=list)  # rad
    time_to_target: list[float | None] = field(default_factory=list)
    runner: list | None = None  # baselines.evaluation.EpisodeResult per episode (evaluate_parallel)

    def add(self, ret: float, length: int, info: dict) -> None:
        self.returns.append(float(ret))
        self.lengths.append(int(length))
        self.successes.append(bool(info["success"]))
        self.position_errors.append(float(info["position_error"]))
        self.orientation_errors.append(float(info["orientation_error"]))
        ttt = info.get("time_to_target")
        # the env says inf until success; a JSON row says None
        self.time_to_target.append(None if ttt is None or not math.isfinite(ttt) else float(ttt))

    def summary(self) -> dict:
        return {
            "episodes": len(self.returns),
            "mean_return": float(np.mean(self.returns)),
            "std_return": float(np.std(self.returns)),
            "mean_length": float(np.mean(self.lengths)),
            "success_rate": float(np.mean(self.successes)),
            "mean_position_error": float(np.mean(self.position_errors)),
            "mean_orientation_error": float(np.mean(self.orientation_errors)),
        }


def evaluate_parallel(policy, task="Carry", n_episodes: int = 10, seed: int = 0, *, action_mode: str = "residual",
                      world: str | None = None, **overrides) -> EvalResult:
    """Run a per-agent ``policy`` on ``vd_env.multi_arm_v0`` with
    :func:`run_episodes` (episode ``k`` seeded ``seed + k``, the same
    episodes for every policy).

    ``policy`` has ``act(obs_dict) -> action_dict`` or is such a callable.  A policy that
    knows its action mode (``policy.action_mode``, e.g. a loaded model) must match
    ``action_mode``.  :func:`summarize` of the same episodes is in ``result.runner``.
    """
    own = getattr(policy, "action_mode", None)
    if own is not None and own != action_mode:
        raise ValueError(f"policy was made for action_mode={own!r}, evaluated with {action_mode!r}")
    if isinstance(task, str):
        if (warning := task_mismatch(policy, task)) is not None:
            warnings.warn(warning, UserWarning, stacklevel=2)
    act = policy.act if hasattr(policy, "act") else policy
    env = multi_arm_v0.parallel_env(task=task, world=world, action_mode=action_mode, **overrides)
    try:
        episodes = run_episodes(env, act, n_episodes, seed=seed)
    finally:
        env.close()
    result = EvalResult()
    for e in episodes:
        ttt = None if np.isnan(e.time_to_target) else float(e.time_to_target)
        result.add(e.episode_return, e.steps, {"success": e.success, "position_error": e.position_error,
                                               "orientation_error": e.orientation_error, "time_to_target": ttt})
    result.runner = episodes
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.evaluation", description=__doc__.split("\n\n")[0])
    parser.add_argument("tasks", nargs="+", help=f"task names, or 'all' ({', '.join(TASK_NAMES)})")
    parser.add_argument("--policy", default="expert",
                        help=f"{', '.join(POLICIES)} (zero and random act in absolute mode unless --action-mode says "
                             f"otherwise), a model .zip saved by baselines.train / baselines.bc, or an exported actor "
                             f".npz (baselines.benchmarl)")
    parser.add_argument("--episodes", type=whole_arg("--episodes", minimum=1), default=100)
    parser.add_argument("--seed", type=whole_arg("--seed", minimum=0), default=0)
    parser.add_argument("--world", default=None,
                        help="virtual, pymunk, or a comma-separated list (default: each task's own world)")
    parser.add_argument("--action-mode", choices=ACTION_MODES, default=None,
                        help="default: a model's own; expert residual; zero and random absolute")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="a task override, e.g. --set inertia=auto --set max_cycles=400 (YAML values; repeatable)")
    parser.add_argument("--json", help="also write every summary and episode to this JSON file")
    parser.add_argument("--table", help="also write a Markdown table of the summaries to this file")
    parser.add_argument("--gap", action="store_true",
                        help="instead: the expert's sim-to-sim gap (pymunk against virtual task-point path)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    tasks = list(TASK_NAMES) if args.tasks == ["all"] else args.tasks
    unknown = [t for t in tasks if t not in TASK_NAMES]
    if unknown:
        parser.error(f"unknown task(s) {unknown}; known: {', '.join(TASK_NAMES)} or 'all'")
    if args.gap:
        for task in tasks:
            g = sim_to_sim_gap(task, args.episodes, seed=args.seed)
            print(
                f"{task}: pymunk vs virtual task-point path over {g['episodes']} episodes: largest deviation "
                f"{1000 * g['max_position_deviation']:.2f} mm "
                f"(median episode {1000 * g['median_position_deviation']:.2f} mm), "
                f"{1000 * g['max_angle_deviation']:.2f} mrad"
            )
        return 0
    worlds = [None] if args.world is None else args.world.split(",")
    bad = [w for w in worlds if w is not None and w not in WORLD_NAMES]
    if bad:
        parser.error(f"--world: unknown world(s) {bad}; choose from {', '.join(WORLD_NAMES)}")
    sets = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep or not key:
            parser.error(f"--set: expected FIELD=VALUE, got {item!r}")
        import yaml

        sets[key] = yaml.safe_load(value)
    model = None
    if args.policy not in POLICIES:
        if not is_policy_file(args.policy):
            parser.error(f"--policy: {not_a_policy(args.policy, POLICIES)}")
        try:
            model = load_policy(args.policy)
        except (ValueError, OSError) as exc:  # a missing file, a FIFO, a zip that is not a model
            parser.error(f"--policy: {exc}")
    try:
        mode = choose_action_mode(args.policy, args.action_mode, model.action_mode if model is not None else None)
    except ValueError as exc:
        parser.error(f"--action-mode: {exc}")
    rows = []
    for task in tasks:
        for world in worlds:
            overrides = {}
            if model is not None and task == model.meta.get("task"):
                overrides = dict(model.meta.get("task_overrides") or {})  # the task the model was trained on
            if model is not None and (warning := task_mismatch(model, task)):
                print(f"warning: {warning}", file=sys.stderr)
            env = multi_arm_v0.parallel_env(task=task, world=world, action_mode=mode, **{**overrides, **sets})
            if model is not None:
                try:
                    check_fit(model, env)
                except ValueError as exc:
                    parser.error(f"--policy: {exc}")
            policy = make_policy(args.policy, env, seed=args.seed) if model is None else model.act
            start = time.perf_counter()
            results = run_episodes(env, policy, args.episodes, seed=args.seed)
            wall = time.perf_counter() - start
            summary = summarize(results)
            print(
                f"{format_summary(task, args.policy, mode, summary)}  [{env.core.world_name}, {wall:.1f} s]", flush=True
            )
            rows.append(
                {
                    "task": task,
                    "world": env.core.world_name,
                    "policy": args.policy,
                    "mode": mode,
                    "overrides": sets,
                    "wall_s": wall,
                    "summary": summary,
                    "episodes": [asdict(r) for r in results],
                }
            )
            env.close()
    from pathlib import Path

    if args.json:
        import json

        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(rows, indent=1))
    if args.table:
        Path(args.table).parent.mkdir(parents=True, exist_ok=True)
        Path(args.table).write_text(expert_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
