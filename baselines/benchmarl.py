"""The tasks as a BenchMARL task, and a one-command BenchMARL run.

    python -m baselines.benchmarl CarryPhysics --algorithm mappo --frames 200000 --seed 0 --out runs/benchmarl

:class:`VdEnvTask` is a BenchMARL ``TaskClass`` whose env is :class:`baselines.torchrl_env.VdEnvBatched`:
BenchMARL's ``n_envs_per_worker`` copies stepped in one batched world call, as VMAS tasks are
(one group ``"arm"``, continuous actions, MAPPO's critic on every arm's observation, infos
``success`` and ``position_error`` under ``("arm", "info")``).  TorchRL's ``PettingZooWrapper``
over the PettingZoo env also works, at ~200 frames/s against ~6000 (virtual world, one core).
Use the task in your own experiments::

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from baselines.benchmarl import VdEnvTask
    task = VdEnvTask("CarryPhysics", {"world": "pymunk", "action_mode": "residual"})
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(), model_config=MlpConfig.get_from_yaml(),
               seed=0, config=ExperimentConfig.get_from_yaml()).run()

The command trains ``--algorithm`` (``mappo``, ``ippo`` or ``masac``) for ``--frames`` copy
steps (residual mode by default: on top of the planner's ``tau^i``; policy std 0.135 at the
start, MLPs of 128 x 128 tanh, 1024-sample minibatches, 5 epochs, gamma 0.995, as the SB3
configs), exports the actor to ``OUT/actor.npz`` (:func:`export_actor`: numpy, checked against
the policy; :mod:`baselines.benchmark` evaluates it like an SB3 model), plays
``--eval-episodes`` deterministic episodes with it and writes ``OUT/result.json``
(``algorithm``, ``task``, ``world``, ``frames``, ``seed``, ``wall_s``, ``success_rate``,
``mean_return``), plus BenchMARL's experiment folder (csv logs, checkpoint) under ``OUT``.
BenchMARL 1.5 needs TorchRL < 0.12; install it in its own venv with torch pinned in the same
command (else pip pulls a CUDA build)::

    pip install torch==2.13.0 -e ".[benchmarl]"
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from vd_env.validation import number_arg, whole_arg

try:
    from benchmarl.environments.common import TaskClass
except ImportError:  # pragma: no cover - the benchmarl extra is missing; main() says so
    TaskClass = None

ALGORITHMS = ("mappo", "ippo", "masac")

if TaskClass is not None:

    class VdEnvTask(TaskClass):
        """A vd-env task for BenchMARL: ``name`` a task name (``"CarryPhysics"``), ``config``
        keywords of :class:`baselines.torchrl_env.VdEnvBatched` (``world``, ``max_cycles``,
        ``action_mode``, task overrides).  The env is batched like VMAS's (BenchMARL's
        ``n_envs_per_worker`` copies in one world), one group ``"arm"``, no global state
        (MAPPO's critic sees every arm's observation), infos ``success`` and
        ``position_error`` under ``("arm", "info")``."""

        def __init__(self, name: str, config: dict | None = None):
            super().__init__(name=name, config=dict(config or {}))

        def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None, device) -> Callable:
            from .torchrl_env import VdEnvBatched

            name, config = self.name, dict(self.config)
            return lambda: VdEnvBatched(name, num_envs=num_envs, seed=seed, device=device, **config)

        def supports_continuous_actions(self) -> bool:
            return True

        def supports_discrete_actions(self) -> bool:
            return False

        def has_render(self, env) -> bool:
            return False

        def max_steps(self, env) -> int:
            return env.max_steps

        def group_map(self, env) -> dict[str, list[str]]:
            return env.group_map

        def state_spec(self, env):
            return None

        def action_mask_spec(self, env):
            return None

        def observation_spec(self, env):
            spec = env.full_observation_spec_unbatched.clone()
            del spec[("arm", "info")]
            return spec

        def info_spec(self, env):
            spec = env.full_observation_spec_unbatched.clone()
            del spec[("arm", "observation")]
            return spec

        def action_spec(self, env):
            return env.full_action_spec_unbatched

        @staticmethod
        def env_name() -> str:
            return "vd_env"


def export_actor(policy, path: str | Path, meta: dict, *, check_batch: int = 256, atol: float = 1e-5) -> Path:
    """Write a BenchMARL (TorchRL) actor as a framework-free ``.npz`` that
    :class:`baselines.policies.MLPPolicy` runs in numpy, and prove the copy: its actions on
    ``check_batch`` random observations must equal the policy's deterministic ones within
    ``atol``, else :class:`RuntimeError`.  ``meta`` becomes its ``vd_meta``."""
    import torch
    from tensordict import TensorDict
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from .policies import MLPPolicy

    params = {}
    for key, value in policy.state_dict().items():
        if ".mlp.params." in key and isinstance(value, torch.Tensor):
            layer, kind = key.rsplit(".mlp.params.", 1)[1].split(".")
            params.setdefault(int(layer), {})[kind] = value.detach().cpu().numpy()
    if not params or any(set(v) != {"weight", "bias"} for v in params.values()):
        raise RuntimeError(f"the policy's MLP parameters were not found ({sorted(policy.state_dict())[:4]} ...)")
    layers = [params[k] for k in sorted(params)]
    actor = MLPPolicy([p["weight"] for p in layers], [p["bias"] for p in layers], meta)
    n_agents = len(meta["agents"])
    obs = torch.randn(check_batch, n_agents, actor.obs_dim)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = policy(TensorDict({("arm", "observation"): obs}, batch_size=[check_batch]))
    expected = td["arm", "action"].numpy()
    got = actor(obs.numpy())
    gap = float(np.abs(got - expected).max())
    if gap > atol:
        raise RuntimeError(f"the exported actor differs from the policy by {gap:.2e} (> {atol:g}); "
                           "the architecture is not the dense tanh MLP + TanhNormal this export knows")
    return actor.save(path)


def _algorithm_config(name: str):
    from benchmarl.algorithms import IppoConfig, MappoConfig, MasacConfig

    return {"mappo": MappoConfig, "ippo": IppoConfig, "masac": MasacConfig}[name].get_from_yaml()


def _mlp(config_class):
    """BenchMARL's MLP with the SB3 configs' layers: 128 x 128, tanh."""
    config = config_class.get_from_yaml()
    config.num_cells = [128, 128]
    return config


def train(task: str, algorithm: str, frames: int, out: str | Path, *, seed: int = 0, world: str | None = None,
          action_mode: str = "residual", max_cycles: int | None = None, eval_episodes: int = 10,
          batch_frames: int = 6400, n_envs: int = 32, initial_std: float = 0.135, verbose: bool = True) -> dict:
    """Train with BenchMARL on ``n_envs`` batched copies, export the actor
    (``out/actor.npz``, :func:`export_actor`), play ``eval_episodes`` deterministic episodes
    seeded ``seed + 1 000 000 + k`` with it, write ``out/result.json``; returns it."""
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig

    from vd_env.tasks import load_task

    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm must be one of {ALGORITHMS}, got {algorithm!r}")
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    spec = load_task(task)
    world = world or spec.world
    env_config = {"world": world, "action_mode": action_mode}
    if max_cycles is not None:
        env_config["max_cycles"] = max_cycles
    vd_task = VdEnvTask(task, env_config)

    cfg = ExperimentConfig.get_from_yaml()
    batch = min(batch_frames, frames)
    cfg.max_n_frames = frames
    cfg.on_policy_collected_frames_per_batch = cfg.off_policy_collected_frames_per_batch = batch
    cfg.on_policy_n_envs_per_worker = cfg.off_policy_n_envs_per_worker = n_envs
    cfg.on_policy_minibatch_size = min(1024, batch)  # as the SB3 PPO configs: 1024-sample minibatches, 5 epochs
    cfg.on_policy_n_minibatch_iters = 5
    cfg.off_policy_n_optimizer_steps = 20
    cfg.off_policy_train_batch_size = 128
    cfg.off_policy_memory_size = max(10 * batch, 10_000)
    cfg.lr = 3e-4
    cfg.gamma = 0.995  # as the SB3 configs
    cfg.evaluation = False  # evaluated below, on whole deterministic episodes
    cfg.render = False
    cfg.loggers = ["csv"]
    cfg.create_json = True
    cfg.save_folder = str(out)
    cfg.checkpoint_at_end = True
    cfg.sampling_device = cfg.train_device = cfg.buffer_device = "cpu"

    algorithm_config = _algorithm_config(algorithm)
    if hasattr(algorithm_config, "scale_mapping"):
        # the policy's initial std (BenchMARL's default 1.0 would drown the residual expert in noise;
        # 0.135 = exp(-2), the SB3 configs' init_log_std)
        algorithm_config.scale_mapping = f"biased_softplus_{initial_std:g}"
    experiment = Experiment(task=vd_task, algorithm_config=algorithm_config,
                            model_config=_mlp(MlpConfig), critic_model_config=_mlp(MlpConfig),
                            seed=seed, config=cfg)
    t0 = time.perf_counter()
    experiment.run()

    wall = time.perf_counter() - t0
    meta = {"algo": f"benchmarl-{algorithm}", "task": task, "world": world, "action_mode": action_mode,
            "agents": list(spec.scenario.arm_names), "team": False,
            "trained_timesteps": int(experiment.total_frames), "seed": seed, "wall_s": wall,
            "benchmarl": {"frames_per_batch": batch, "n_envs": n_envs, "initial_std": initial_std}}
    actor_path = export_actor(experiment.policy, out / "actor.npz", meta)

    from vd_env import multi_arm_v0

    from .evaluation import run_episodes, summarize
    from .policies import MLPPolicy

    env = multi_arm_v0.parallel_env(task=task, world=world, action_mode=action_mode, max_cycles=max_cycles)
    results = run_episodes(env, MLPPolicy.load(actor_path).act, eval_episodes, seed=seed + 1_000_000)
    env.close()
    summary = summarize(results)
    result = {
        "algorithm": algorithm,
        "task": task,
        "world": world,
        "action_mode": action_mode,
        "frames": int(experiment.total_frames),
        "seed": seed,
        "wall_s": wall,
        "success_rate": float(summary["success_rate"]),
        "mean_return": float(summary["return_mean"]),
        "eval_episodes": eval_episodes,
        "actor": str(actor_path),
        "experiment_folder": str(experiment.folder_name),
    }
    experiment.close()
    (out / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    if verbose:
        print(json.dumps(result, indent=2))
    return result


def main(argv: list[str] | None = None) -> int:
    from vd_env.tasks import TASK_NAMES

    p = argparse.ArgumentParser(prog="python -m baselines.benchmarl", description=__doc__.split("\n\n")[0])
    p.add_argument("task", choices=TASK_NAMES)
    p.add_argument("--algorithm", default="mappo", choices=ALGORITHMS)
    p.add_argument("--frames", type=whole_arg("--frames", minimum=1), default=100_000, help="env steps to train for")
    p.add_argument("--seed", type=whole_arg("--seed", minimum=0), default=0)
    p.add_argument("--out", required=True, help="output folder: result.json and BenchMARL's experiment folder")
    p.add_argument("--world", default=None, choices=("virtual", "pymunk"), help="default: the task's own world")
    p.add_argument("--action-mode", default="residual", choices=("residual", "absolute"),
                   help="residual: on top of the planner's torque tau^i (default); absolute: from scratch")
    p.add_argument("--max-cycles", type=whole_arg("--max-cycles", minimum=1), default=None)
    p.add_argument(
        "--n-envs", type=whole_arg("--n-envs", minimum=1), default=32, help="batched copies collecting (default 32)"
    )
    p.add_argument(
        "--initial-std",
        type=number_arg("--initial-std", positive=True),
        default=0.135,
        help="the policy's initial action std (default 0.135)",
    )
    p.add_argument("--eval-episodes", type=whole_arg("--eval-episodes", minimum=0), default=10)
    p.add_argument(
        "--batch-frames",
        type=whole_arg("--batch-frames", minimum=1),
        default=6400,
        help="env steps collected per iteration (default 6400)",
    )
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    if min(args.frames, args.eval_episodes, args.batch_frames, args.n_envs) < 1:
        print("error: --frames, --eval-episodes, --batch-frames and --n-envs must be at least 1", file=sys.stderr)
        return 2
    if not args.initial_std > 0:
        print(f"error: --initial-std must be positive, got {args.initial_std}", file=sys.stderr)
        return 2
    if TaskClass is None:
        print("error: BenchMARL is not installed: pip install torch==2.13.0 -e \".[benchmarl]\"", file=sys.stderr)
        return 2
    train(args.task, args.algorithm, args.frames, args.out, seed=args.seed, world=args.world,
          action_mode=args.action_mode, max_cycles=args.max_cycles, eval_episodes=args.eval_episodes,
          batch_frames=args.batch_frames, n_envs=args.n_envs, initial_std=args.initial_std, verbose=not args.quiet)
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
