"""Multi-agent PPO on RLlib with one policy shared by every arm, on many processes.

    python -m baselines.rllib CarryPhysics --iterations 20 --env-runners 8 --out runs/rllib_physics
    python -m baselines.rllib CarryPhysics --iterations 200 --env-runners 64 --out runs/rllib --address auto

The parallel env goes to RLlib through its own ``ParallelPettingZooEnv`` wrapper, nothing
else: each of the ``--env-runners`` processes (Ray actors) builds its copies of the env and
samples; the learner updates the shared policy.  After every iteration the algorithm is
checkpointed to ``OUT/checkpoint`` (``Algorithm.from_checkpoint`` restores it) and
``OUT/result.json`` is rewritten with ``iterations``, ``env_runners`` (and their process ids,
``env_runner_pids``), ``timesteps`` (env
steps sampled so far), ``episode_return_mean`` (the team's return: the sum over agents of the
shared reward), ``success_rate`` (episodes ending in success, over RLlib's metrics window),
plus the task, world, seed and versions; ``OUT/progress.jsonl`` has one line per iteration.

Seeding: ``--seed`` goes to ``config.debugging(seed=...)``, which seeds every env runner (and
through it its envs' resets) and the learner.  That alone left two runs with the same seed
apart from the first step (iteration 1's return 90.13 and 89.16, same weights, same random
numbers): RLlib keeps the agents that act next as a ``set`` of their names, so which arm got
which of the sampled actions (and the rows of the train batch) followed Python's string
hashing, salted anew in every process.  So the run's processes hash with
:data:`HASH_SEED`: :func:`main` reruns itself with ``PYTHONHASHSEED`` set when it is not,
and Ray starts every worker with it (``runtime_env``); the runs are then repeatable.

Growing past one machine: start a Ray cluster (``ray start --head`` on one node, ``ray start
--address=HEAD_IP:6379`` on the others, each with the ``rllib`` extra installed:
``pip install torch==2.13.0 -e ".[rllib]"``) and run the same command on the head with
``--address auto`` (or ``--address HEAD_IP:6379``); the env runners then spread over the
cluster's CPUs.  Without ``--address`` a local Ray instance with ``env_runners + 1`` CPUs is
started.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from vd_env.validation import number_arg, whole_arg

POLICY = "shared"
#: ``PYTHONHASHSEED`` of the driver and of every Ray worker (see "Seeding" above).
HASH_SEED = "0"

try:
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
except ImportError:  # pragma: no cover - the rllib extra is missing; main() says so
    ParallelPettingZooEnv = None

if ParallelPettingZooEnv is not None:

    class MultiArmRLlibEnv(ParallelPettingZooEnv):
        """RLlib's own ``ParallelPettingZooEnv`` around :func:`vd_env.multi_arm_v0.parallel_env`,
        built from the ``env_config`` dict (``task``, ``world``, ``max_cycles``, any override).
        A class importable by name (not a ``register_env`` lambda), so that a checkpoint
        restores in any Ray session that has vd-env installed."""

        def __init__(self, config: dict | None = None):
            from vd_env import multi_arm_v0

            super().__init__(multi_arm_v0.parallel_env(**dict(config or {})))


def _callbacks():
    from ray.rllib.callbacks.callbacks import RLlibCallback

    class SuccessCallback(RLlibCallback):
        """Logs ``success`` (1/0) at the end of every episode, from the env's infos."""

        def on_episode_end(self, *, episode, metrics_logger=None, **kwargs):
            infos = episode.get_infos(-1)
            success = any(bool(info.get("success", False)) for info in infos.values() if isinstance(info, dict))
            if metrics_logger is not None:
                metrics_logger.log_value("success", float(success), reduce="mean", window=100)

    return SuccessCallback


def build_config(task: str, *, env_runners: int, seed: int, world: str | None = None, max_cycles: int | None = None,
                 train_batch_size: int = 2000, minibatch_size: int = 256, num_epochs: int = 5, lr: float = 3e-4,
                 hidden: tuple[int, ...] = (128, 128)):
    """The PPO config: one shared policy, ``env_runners`` sampling processes."""
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.core.rl_module.multi_rl_module import MultiRLModuleSpec
    from ray.rllib.core.rl_module.rl_module import RLModuleSpec
    env_config = {"task": task}
    if world is not None:
        env_config["world"] = world
    if max_cycles is not None:
        env_config["max_cycles"] = max_cycles
    return (
        PPOConfig()
        .environment(MultiArmRLlibEnv, env_config=env_config)
        .env_runners(num_env_runners=env_runners, num_envs_per_env_runner=1)
        .training(train_batch_size_per_learner=train_batch_size, minibatch_size=minibatch_size,
                  num_epochs=num_epochs, lr=lr)
        .multi_agent(policies={POLICY}, policy_mapping_fn=lambda agent_id, *args, **kwargs: POLICY)
        .rl_module(rl_module_spec=MultiRLModuleSpec(rl_module_specs={POLICY: RLModuleSpec()}),
                   model_config=DefaultModelConfig(fcnet_hiddens=list(hidden)))
        .callbacks(_callbacks())
        .debugging(seed=seed)
    )


def _metric(result: dict, *path, default=float("nan")) -> float:
    node = result
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return default
        node = node[key]
    try:
        return float(node)
    except (TypeError, ValueError):
        return default


def train(task: str, iterations: int, env_runners: int, out: str | Path, *, seed: int = 0, address: str | None = None,
          world: str | None = None, max_cycles: int | None = None, verbose: bool = True, **hyper) -> dict:
    """Train, checkpoint after every iteration, write ``out/result.json``; returns it."""
    import ray
    import ray.rllib

    from vd_env.tasks import load_task

    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    # every worker hashes strings alike (RLlib's sets of agent names; see "Seeding" above)
    runtime_env = {"env_vars": {"PYTHONHASHSEED": HASH_SEED}}
    if address:
        ray.init(address=address, runtime_env=runtime_env, ignore_reinit_error=True, include_dashboard=False,
                 log_to_driver=False)
    else:
        ray.init(num_cpus=env_runners + 1, runtime_env=runtime_env, ignore_reinit_error=True,
                 include_dashboard=False, log_to_driver=False)
    try:
        config = build_config(task, env_runners=env_runners, seed=seed, world=world, max_cycles=max_cycles, **hyper)
        algo = config.build_algo()
        # the sampling processes, as proof that they are separate (and how many there are)
        pids = sorted(set(algo.env_runner_group.foreach_env_runner(lambda runner: os.getpid(),
                                                                   local_env_runner=False))) if env_runners else []
        summary: dict = {}
        with open(out / "progress.jsonl", "w") as progress:
            for it in range(1, iterations + 1):
                result = algo.train()
                summary = {
                    "task": task,
                    "world": world or load_task(task).world,
                    "iterations": it,
                    "env_runners": env_runners,
                    "env_runner_pids": pids,
                    "timesteps": int(_metric(result, "num_env_steps_sampled_lifetime", default=0)),
                    "episode_return_mean": _metric(result, "env_runners", "episode_return_mean"),
                    "success_rate": _metric(result, "env_runners", "success"),
                    "episodes": int(_metric(result, "env_runners", "num_episodes_lifetime", default=0)),
                    "seed": seed,
                    "address": address,
                    "ray": ray.__version__,
                    "checkpoint": str(out / "checkpoint"),
                }
                algo.save_to_path(str(out / "checkpoint"))
                progress.write(json.dumps(summary) + "\n")
                progress.flush()
                (out / "result.json").write_text(json.dumps(summary, indent=2) + "\n")
                if verbose:
                    print(
                        f"iteration {it}: {summary['timesteps']} env steps, "
                        f"return {summary['episode_return_mean']:.2f}, "
                        f"success {summary['success_rate']:.2f}",
                        flush=True,
                    )
        algo.stop()
        return summary
    finally:
        ray.shutdown()


def _rerun_with_hash_seed(argv: list[str]) -> int:
    """Run this command again in a process that hashes strings with :data:`HASH_SEED` (the
    local learner lives in this process; a running interpreter cannot change its own)."""
    env = {**os.environ, "PYTHONHASHSEED": HASH_SEED}
    root = str(Path(__file__).resolve().parent.parent)  # baselines/ runs from the checkout
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p)
    return subprocess.run([sys.executable, "-m", "baselines.rllib", *argv], env=env).returncode


def main(argv: list[str] | None = None) -> int:
    from vd_env.tasks import TASK_NAMES

    p = argparse.ArgumentParser(prog="python -m baselines.rllib", description=__doc__.split("\n\n")[0])
    p.add_argument("task", choices=TASK_NAMES)
    p.add_argument("--iterations", type=whole_arg("--iterations", minimum=1), default=10)
    p.add_argument(
        "--env-runners", type=whole_arg("--env-runners", minimum=0), default=2, help="sampling processes (Ray actors)"
    )
    p.add_argument("--out", required=True, help="output folder: result.json, progress.jsonl, checkpoint/")
    p.add_argument("--seed", type=whole_arg("--seed", minimum=0), default=0)
    p.add_argument("--address", default=None, help="a running Ray cluster ('auto' or HEAD_IP:6379); default: local")
    p.add_argument("--world", default=None, choices=("virtual", "pymunk"), help="default: the task's own world")
    p.add_argument("--max-cycles", type=whole_arg("--max-cycles", minimum=1), default=None)
    p.add_argument(
        "--train-batch-size",
        type=whole_arg("--train-batch-size", minimum=1),
        default=2000,
        help="env steps per iteration",
    )
    p.add_argument("--minibatch-size", type=whole_arg("--minibatch-size", minimum=1), default=256)
    p.add_argument("--num-epochs", type=whole_arg("--num-epochs", minimum=1), default=5)
    p.add_argument("--lr", type=number_arg("--lr", positive=True), default=3e-4)
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    if ParallelPettingZooEnv is None:
        print("error: RLlib is not installed: pip install torch==2.13.0 -e \".[rllib]\"", file=sys.stderr)
        return 2
    if os.environ.get("PYTHONHASHSEED") != HASH_SEED:
        return _rerun_with_hash_seed(sys.argv[1:] if argv is None else list(argv))
    res = train(args.task, args.iterations, args.env_runners, args.out, seed=args.seed, address=args.address,
                world=args.world, max_cycles=args.max_cycles, verbose=not args.quiet,
                train_batch_size=args.train_batch_size, minibatch_size=args.minibatch_size, num_epochs=args.num_epochs,
                lr=args.lr)
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
