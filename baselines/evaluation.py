"""Evaluating policies: batched on :class:`baselines.vec_env.MultiArmVecEnv` (during
training), and per agent on the PettingZoo env (any policy, the same way).

* :func:`evaluate_vec`: ``n_episodes`` episodes of a model on the SB3 vec env, counting each
  copy's episode once (not once per arm slot, as SB3's ``evaluate_policy`` would), with the
  env re-seeded each time so every evaluation sees the same episodes.
* :class:`VecEvalCallback`: SB3's ``EvalCallback`` (best model, ``evaluations.npz``,
  ``eval/mean_reward``, ``eval/mean_ep_length``, ``eval/success_rate``) on
  :func:`evaluate_vec`, plus ``eval/position_error`` and ``eval/orientation_error``.
* :func:`evaluate_parallel`: a per-agent policy (``policy.act(obs_dict)`` or a callable) on
  ``vd_env.multi_arm_v0`` through :func:`baselines.runner.run_episodes`; episode ``k`` is
  seeded ``seed + k``.

CLI: ``python -m baselines.evaluation expert|MODEL.zip --task Carry --episodes 20``.
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import asdict, dataclass, field

import numpy as np
from stable_baselines3.common.callbacks import EvalCallback

from .vec_env import MultiArmVecEnv


@dataclass
class EvalResult:
    """Per-episode results of an evaluation (and their means)."""

    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    position_errors: list[float] = field(default_factory=list)  # at the episode's end, m
    orientation_errors: list[float] = field(default_factory=list)  # rad
    time_to_target: list[float | None] = field(default_factory=list)
    runner: list | None = None  # baselines.runner.EpisodeResult per episode (evaluate_parallel)

    def add(self, ret: float, length: int, info: dict) -> None:
        self.returns.append(float(ret))
        self.lengths.append(int(length))
        self.successes.append(bool(info["success"]))
        self.position_errors.append(float(info["position_error"]))
        self.orientation_errors.append(float(info["orientation_error"]))
        self.time_to_target.append(info.get("time_to_target"))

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


def evaluate_vec(model, venv: MultiArmVecEnv, n_episodes: int, seed: int, deterministic: bool = True) -> EvalResult:
    """``n_episodes`` episodes of ``model`` (anything with SB3's ``predict``) on ``venv``.

    Copy ``c`` plays ``(n_episodes + c) // num_copies`` episodes; the env is seeded with
    ``seed`` first (so the episodes are the same every call).  With ``num_copies ==
    n_episodes`` these are exactly the episodes of :func:`evaluate_parallel` with the same
    ``seed`` (copy ``c``'s first episode is ``reset(seed=seed + c)``'s).
    """
    C, k = venv.num_copies, venv.slots_per_copy
    targets = np.array([(n_episodes + c) // C for c in range(C)])
    counts = np.zeros(C, dtype=np.int64)
    per_copy: list[list[tuple]] = [[] for _ in range(C)]
    venv.seed(seed)
    obs = venv.reset()
    while (counts < targets).any():
        actions, _ = model.predict(obs, deterministic=deterministic)
        obs, _, dones, infos = venv.step(actions)
        for c in np.flatnonzero(dones[::k]):
            if counts[c] < targets[c]:
                info = infos[c * k]
                per_copy[c].append((info["episode"]["r"], info["episode"]["l"], info["final_info"]))
                counts[c] += 1
    result = EvalResult()
    for c in range(C):
        for ret, length, info in per_copy[c]:
            result.add(ret, length, info)
    return result


class VecEvalCallback(EvalCallback):
    """SB3's ``EvalCallback`` with :func:`evaluate_vec` (see the module docstring).

    ``eval_freq`` counts callback calls (vec-env steps), as in SB3.
    """

    def __init__(self, eval_env: MultiArmVecEnv, *, eval_seed: int, **kwargs):
        super().__init__(eval_env, **kwargs)
        self.eval_seed = int(eval_seed)
        self.last_result: EvalResult | None = None

    def _on_step(self) -> bool:
        continue_training = True
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            res = evaluate_vec(self.model, self.eval_env, self.n_eval_episodes, self.eval_seed, self.deterministic)
            self.last_result = res
            if self.log_path is not None:
                self.evaluations_timesteps.append(self.num_timesteps)
                self.evaluations_results.append(res.returns)
                self.evaluations_length.append(res.lengths)
                self.evaluations_successes.append(res.successes)
                np.savez(self.log_path, timesteps=self.evaluations_timesteps, results=self.evaluations_results,
                         ep_lengths=self.evaluations_length, successes=self.evaluations_successes)
            s = res.summary()
            self.last_mean_reward = s["mean_return"]
            if self.verbose >= 1:
                print(f"Eval num_timesteps={self.num_timesteps}, episode_reward={s['mean_return']:.2f} "
                      f"+/- {s['std_return']:.2f}, success {100 * s['success_rate']:.0f}%, "
                      f"final error {100 * s['mean_position_error']:.2f} cm")
            self.logger.record("eval/mean_reward", s["mean_return"])
            self.logger.record("eval/mean_ep_length", s["mean_length"])
            self.logger.record("eval/success_rate", s["success_rate"])
            self.logger.record("eval/position_error", s["mean_position_error"])
            self.logger.record("eval/orientation_error", s["mean_orientation_error"])
            self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
            self.logger.dump(self.num_timesteps)
            if s["mean_return"] > self.best_mean_reward:
                if self.verbose >= 1:
                    print("New best mean reward!")
                if self.best_model_save_path is not None:
                    self.model.save(os.path.join(self.best_model_save_path, "best_model"))
                self.best_mean_reward = s["mean_return"]
                if self.callback_on_new_best is not None:
                    continue_training = self.callback_on_new_best.on_step()
            if self.callback is not None:
                continue_training = continue_training and self._on_event()
        return continue_training


def evaluate_parallel(policy, task="Carry", n_episodes: int = 10, seed: int = 0, *, action_mode: str = "residual",
                      world: str | None = None, **overrides) -> EvalResult:
    """Run a per-agent ``policy`` on ``vd_env.multi_arm_v0`` with
    :func:`baselines.runner.run_episodes` (episode ``k`` seeded ``seed + k``, the same
    episodes for every policy).

    ``policy`` has ``act(obs_dict) -> action_dict`` or is such a callable.  A policy that
    knows its action mode (``policy.action_mode``, e.g. a loaded model) must match
    ``action_mode``.  ``runner.summarize`` of the same episodes is in ``result.runner``.
    """
    from vd_env import multi_arm_v0

    from .runner import run_episodes

    own = getattr(policy, "action_mode", None)
    if own is not None and own != action_mode:
        raise ValueError(f"policy was made for action_mode={own!r}, evaluated with {action_mode!r}")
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
    from .policies import load_policy

    p = argparse.ArgumentParser(prog="python -m baselines.evaluation", description=__doc__.split("\n\n")[0])
    p.add_argument("policy", help="'expert' or a model .zip saved by baselines.train / baselines.bc")
    p.add_argument("--task", default=None, help="task (default: the model's task, else Carry)")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--seed", type=int, default=1_000_000, help="episode k is seeded seed + k")
    p.add_argument("--action-mode", default=None, choices=("residual", "absolute"))
    p.add_argument("--world", default=None, choices=("virtual", "pymunk"))
    p.add_argument("--json", action="store_true", help="print the per-episode results as JSON")
    args = p.parse_args(argv)
    from vd_env.tasks import load_task

    overrides: dict = {}
    if args.policy == "expert":
        task = args.task or "Carry"
        mode = args.action_mode or "residual"
        policy = load_policy("expert", max_joints=load_task(task).scenario.max_joints, action_mode=mode)
        world = args.world  # None: the task's own world
    else:
        policy = load_policy(args.policy)
        meta = policy.meta
        task = args.task or meta.get("task", "Carry")
        mode = args.action_mode or meta.get("action_mode", "residual")
        world = args.world or meta.get("world")
        if task == meta.get("task"):
            overrides = dict(meta.get("task_overrides") or {})  # the task the model was trained on
    res = evaluate_parallel(policy, task, args.episodes, args.seed, action_mode=mode, world=world, **overrides)
    from .runner import summarize

    out = {**res.summary(), "runner_summary": summarize(res.runner)}
    if args.json:
        out = {**out, **{k: v for k, v in asdict(res).items() if k != "runner"}}
    print(json.dumps({"policy": args.policy, "task": task, "task_overrides": overrides, "action_mode": mode,
                      "world": world, **out}, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
