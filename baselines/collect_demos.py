"""Record the expert (:class:`vd_env.policies.ExpertPolicy`) as demonstrations.

    python -m baselines.collect_demos CarryPhysics --episodes 100 --action-mode absolute
    python -m baselines.collect_demos Carry --episodes 100 --out demos/ --action-mode absolute

The episodes are recorded in the task's own world (``virtual`` for Carry, ``pymunk`` for
CarryPhysics, ...) unless ``--world`` says otherwise.  Two views of the same episodes:

* a Minari dataset ``vd_env/<Task>-<world>-expert-<mode>-v0`` for the Gymnasium view
  (``gymnasium.make("vd_env/<Task>-v0", world=..., action_mode=...)``: the whole team as one
  agent, observations and actions concatenated in agent order).  Without ``--out`` it goes
  where Minari looks by default (``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets``), so
  ``minari.load_dataset(id)`` finds it; with ``--out DIR`` under ``DIR/minari/`` (load it with
  ``MINARI_DATASETS_PATH=DIR/minari``, or :func:`load_minari`).  Its env spec is stored with
  the world, so ``dataset.recover_environment()`` rebuilds the env in that world; the world,
  task, action mode and seed are also in the dataset's metadata
  (``dataset.storage.metadata["world"]``...).  Episode ``k`` is seeded ``seed + k``
  (``dataset[k].id``; the seed is in the episode's metadata).  Made with
  ``minari.create_dataset_from_buffers`` (Minari's ``DataCollector`` needs jax).
* per-agent arrays ``<Task>_expert_<mode>.npz`` (``<Task>_<world>_expert_<mode>.npz`` when
  recorded outside the task's own world) in ``DIR`` (``demos/`` without ``--out``) for
  multi-agent imitation (see
  :func:`load_demos`): ``obs`` (T, n, D) float32, ``actions`` (T, n, M) float32,
  ``next_obs`` (T, n, D), ``rewards`` (T,) float64, ``terminations`` (T,), ``truncations`` (T,),
  ``episode`` (T,) episode index, ``episode_seeds`` (E,), ``success`` (E,), ``agents`` (n,),
  and ``meta`` (a JSON string: task, action mode, world, overrides, seed).  T counts
  transitions over all episodes (``obs[t]`` the observation the action ``actions[t]`` was
  taken in).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from vd_env.policies import ExpertPolicy
from vd_env.validation import whole_arg

INFO_KEYS = ("position_error", "orientation_error", "constraint_error", "success", "failed")


def task_world(task: str, world: str | None = None) -> str:
    """``world``, or the task's own world when None."""
    from vd_env.tasks import load_task

    return load_task(task).world if world is None else world


def dataset_id(task: str, action_mode: str, world: str | None = None) -> str:
    """The Minari id of :func:`collect`'s dataset (``world`` None: the task's own)."""
    return f"vd_env/{task}-{task_world(task, world)}-expert-{action_mode}-v0"


def default_minari_root() -> Path:
    """Where Minari looks for datasets: ``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets``."""
    from minari.storage import get_dataset_path

    return get_dataset_path().resolve()


@contextmanager
def _datasets_path(path: Path | None):
    if path is None:  # Minari's own default
        yield
        return
    old = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(path)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = old


def collect(task: str, episodes: int, out: str | Path | None = None, *, seed: int = 0, action_mode: str = "absolute",
            world: str | None = None, minari_dataset: bool = True, overwrite: bool = False, verbose: bool = True,
            **overrides) -> dict:
    """Record ``episodes`` expert episodes of ``task`` in ``world`` (default the task's own);
    returns paths and a summary.  ``out`` None: the Minari dataset in Minari's default
    location, the arrays in ``demos/``; else both in ``out`` (the dataset under ``out/minari``)."""
    import gymnasium

    import vd_env  # noqa: F401 - registers the envs
    from vd_env.env.registration import env_id

    own = task_world(task)
    world = own if world is None else world
    folder = Path("demos") if out is None else Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    npz = folder / f"{task}{'' if world == own else '_' + world}_expert_{action_mode}.npz"
    if npz.exists() and not overwrite:
        raise FileExistsError(f"{npz} exists (pass overwrite=True / --overwrite)")
    # absolute: Minari's get_size joins the data path with paths that already contain it
    root = None if out is None else folder.resolve() / "minari"
    did = dataset_id(task, action_mode, world)
    if minari_dataset:
        import minari

        with _datasets_path(root):
            if did in minari.list_local_datasets():
                if not overwrite:
                    where = root or default_minari_root()
                    raise FileExistsError(f"Minari dataset {did} exists in {where} (pass overwrite=True / --overwrite)")
                minari.delete_dataset(did)
    env = gymnasium.make(env_id(task), action_mode=action_mode, world=world, **overrides)
    core = env.unwrapped.core
    n, M, D = core.n_agents, core.max_joints, core.obs_size
    expert = ExpertPolicy(M, action_mode, core.has_presence, core.other_arms)
    buffers: list = []
    per_agent = {k: [] for k in ("obs", "actions", "next_obs", "rewards", "terminations", "truncations", "episode")}
    seeds, successes, returns = [], [], []
    try:
        for k in range(episodes):
            s = seed + k
            obs, info = env.reset(seed=s)
            ep_obs, ep_act, ep_rew, ep_term, ep_trunc = [obs], [], [], [], []
            ep_info = {key: [info[key]] for key in INFO_KEYS}
            done = False
            while not done:
                action = expert(obs.reshape(n, D)).reshape(n * M)
                obs, reward, terminated, truncated, info = env.step(action)
                ep_obs.append(obs)
                ep_act.append(action)
                ep_rew.append(float(reward))
                ep_term.append(bool(terminated))
                ep_trunc.append(bool(truncated))
                for key in INFO_KEYS:
                    ep_info[key].append(info[key])
                done = terminated or truncated
            o = np.asarray(ep_obs, dtype=np.float32)
            a = np.asarray(ep_act, dtype=np.float32)
            T = len(ep_act)
            infos = {key: np.asarray(v) for key, v in ep_info.items()}
            if minari_dataset:
                from minari.data_collector import EpisodeBuffer

                buffers.append(EpisodeBuffer(id=k, seed=s, observations=o, actions=a, rewards=np.asarray(ep_rew),
                                             terminations=np.asarray(ep_term), truncations=np.asarray(ep_trunc),
                                             infos=infos))
            per_agent["obs"].append(o[:-1].reshape(T, n, D))
            per_agent["next_obs"].append(o[1:].reshape(T, n, D))
            per_agent["actions"].append(a.reshape(T, n, M))
            per_agent["rewards"].append(np.asarray(ep_rew, dtype=np.float64))
            per_agent["terminations"].append(np.asarray(ep_term))
            per_agent["truncations"].append(np.asarray(ep_trunc))
            per_agent["episode"].append(np.full(T, k, dtype=np.int64))
            seeds.append(s)
            successes.append(bool(info["success"]))
            returns.append(float(np.sum(ep_rew)))
            if verbose:
                print(
                    f"episode {k} (seed {s}): {T} steps, return {returns[-1]:.2f}, "
                    f"{'success' if successes[-1] else 'no success'}, final error {100 * info['position_error']:.2f} cm"
                )
        meta = {"task": task, "action_mode": action_mode, "world": world, "overrides": overrides, "seed": seed,
                "episodes": episodes, "policy": "expert", "env_id": env_id(task)}
        np.savez_compressed(npz, **{k: np.concatenate(v) for k, v in per_agent.items()},
                            episode_seeds=np.asarray(seeds), success=np.asarray(successes), returns=np.asarray(returns),
                            agents=np.asarray(core.agents), meta=json.dumps(meta))
        result = {
            "npz": str(npz),
            "world": world,
            "episodes": episodes,
            "transitions": int(sum(len(r) for r in per_agent["rewards"])),
            "success_rate": float(np.mean(successes)),
            "mean_return": float(np.mean(returns)),
        }
        if minari_dataset:
            with _datasets_path(root):
                dataset = minari.create_dataset_from_buffers(
                    dataset_id=did,
                    buffer=buffers,
                    env=env,
                    eval_env=env.spec,
                    author_email="n/a",
                    algorithm_name="vd_env virtual-dynamics expert (ExpertPolicy)",
                    author="vd-env",
                    code_permalink="baselines/collect_demos.py",
                    description=(
                        f"{episodes} episodes of the analytic expert on {task} ({action_mode} mode, {world} world); "
                        f"episode k seeded {seed} + k. Team view: observations/actions concatenated in agent order "
                        f"{core.agents}."
                    ),
                    ref_max_score=float(np.mean(returns)),
                    data_format="hdf5",
                )
                dataset.storage.update_metadata({"world": world, "task": task, "action_mode": action_mode,
                                                 "seed": seed, "policy": "expert"})
                root = root or default_minari_root()
            result.update({"minari_root": str(root), "dataset_id": did})
        return result
    finally:
        env.close()


def load_demos(path: str | Path) -> dict:
    """The per-agent arrays of :func:`collect` (``meta`` parsed, ``agents`` as a list)."""
    with np.load(path, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    data["meta"] = json.loads(str(data["meta"]))
    data["agents"] = [str(a) for a in data["agents"]]
    return data


def load_minari(root: str | Path | None, task: str, action_mode: str, world: str | None = None):
    """The Minari dataset :func:`collect` wrote under ``root`` (``DIR/minari``; None: Minari's
    default location) for ``world`` (None: the task's own)."""
    import minari

    with _datasets_path(None if root is None else Path(root)):
        return minari.load_dataset(dataset_id(task, action_mode, world))


def main(argv: list[str] | None = None) -> int:
    from vd_env.tasks import TASK_NAMES

    p = argparse.ArgumentParser(prog="python -m baselines.collect_demos", description=__doc__.split("\n\n")[0])
    p.add_argument("task", choices=TASK_NAMES)
    p.add_argument("--episodes", type=whole_arg("--episodes", minimum=1), default=50)
    p.add_argument("--out", default=None,
                   help="output folder: the arrays, and the Minari dataset under OUT/minari (default: the dataset "
                        "where Minari looks, $MINARI_DATASETS_PATH or ~/.minari/datasets, and the arrays in demos/)")
    p.add_argument("--seed", type=whole_arg("--seed", minimum=0), default=0, help="episode k is seeded seed + k")
    p.add_argument("--action-mode", default="absolute", choices=("residual", "absolute"),
                   help="absolute (default): the expert's action is tau / absolute_scale; residual: it is 0")
    p.add_argument("--world", default=None, choices=("virtual", "pymunk"), help="default: the task's own world")
    p.add_argument("--max-cycles", type=whole_arg("--max-cycles", minimum=1), default=None)
    p.add_argument("--no-minari", action="store_true", help="only the per-agent .npz")
    p.add_argument("--overwrite", action="store_true")
    p.add_argument("--quiet", action="store_true")
    args = p.parse_args(argv)
    overrides = {"max_cycles": args.max_cycles} if args.max_cycles else {}
    try:
        res = collect(
            args.task,
            args.episodes,
            args.out,
            seed=args.seed,
            action_mode=args.action_mode,
            world=args.world,
            minari_dataset=not args.no_minari,
            overwrite=args.overwrite,
            verbose=not args.quiet,
            **overrides,
        )
    except FileExistsError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
