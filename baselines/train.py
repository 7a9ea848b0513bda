"""Train PPO or SAC on a vd-env task with Stable-Baselines3, from a YAML config.

    python -m baselines.train configs/train/ppo_residual_carry.yaml
    python -m baselines.train configs/train/ppo_residual_carry.yaml --set total_timesteps=200000 --set seed=1
    python -m baselines.train configs/train/ppo_residual_carry.yaml \\
        --resume runs/ppo_residual_carry/checkpoints/model_100000_steps.zip
    python -m baselines.train configs/train/smoke.yaml --check       # validate, print the resolved config

Every arm is an agent with one shared policy (parameter sharing, :mod:`baselines.vec_env`);
``team: true`` trains one policy for the whole team instead.  In ``residual`` mode the
policy's action is added to the planner's torque, so a policy that outputs 0 *is* the
paper's expert: the actor's last layer starts at zero (``residual_init: zero``) with a small
exploration noise (``init_log_std: -2``), and learning starts from the expert.  In
``absolute`` mode the policy commands the whole torque from scratch (or from a behaviour
cloning model, ``init_from``).

Config keys (defaults in :data:`DEFAULTS`; unknown keys are errors naming the key):

==================  =====================================================================
algo                ``ppo`` or ``sac``
task                task name (``vd_env.tasks.TASK_NAMES``) or task YAML path
task_overrides      flat task overrides, e.g. ``{max_cycles: 200, residual_scale: 5}``; ``version: 0``
                    trains on task version 0 (default: the latest)
world               ``virtual`` or ``pymunk`` (default: the task's own); ``world_options``: its keyword arguments
action_mode         ``residual`` or ``absolute``
team                false: one slot per arm (shared policy); true: one slot per copy
num_copies          task copies stepped together (``num_copies * n_arms`` SB3 envs)
total_timesteps     SB3 timesteps = slot steps (one arm's step counts one)
seed                seeds torch, numpy and the env (copy c: seed + c)
hyperparameters     keyword arguments of ``PPO`` / ``SAC`` (``n_steps``, ``batch_size``...)
policy_kwargs       the policy's (``net_arch``, ``activation_fn``: tanh|relu|elu|gelu...)
residual_init       ``zero`` (actor output layer zeroed) or ``ortho`` (SB3's init, gain 0.01)
init_log_std        initial log std of the actions (default -2 in residual mode, else
                    the algorithm's); PPO: ``log_std_init``, SAC: ``actor.log_std`` bias
sac_warmup          ``policy`` (sample the policy before ``learning_starts``; residual
                    default) or ``uniform`` (SB3's random actions; absolute default)
init_from           a model zip (e.g. from ``baselines.bc``) whose policy weights start
                    training (same architecture)
eval_freq           evaluate every this many timesteps (0: never) on a separate env
eval_episodes       episodes per evaluation; ``eval_copies`` copies play them (default:
                    ``min(eval_episodes, 32)``); ``eval_seed`` default ``seed + 1000000``
checkpoint_freq     save a checkpoint every this many timesteps (0: never);
                    ``checkpoint_replay_buffer``: SAC also saves its replay buffer
log_dir, run_name   outputs go to ``log_dir/run_name`` (run_name default: config file stem)
progress_bar        tqdm/rich progress bar (skipped with a warning if not installed)
tensorboard         also log TensorBoard events (if tensorboard is installed)
device, torch_threads, verbose
==================  =====================================================================

Outputs in ``log_dir/run_name/``: ``config.yaml`` (the resolved config, or
``config_resume_<steps>.yaml``), ``logs/`` (``progress.csv`` and TensorBoard events;
``logs/resume_<steps>/`` after a resume), ``checkpoints/model_<steps>_steps.zip``,
``eval/evaluations.npz`` and ``eval/best_model.zip``, ``final_model.zip`` and
``final_eval.json``.

``--resume PATH`` loads a checkpoint and trains on to ``total_timesteps`` with
``reset_num_timesteps=False`` (the timestep counter and the schedules continue; the
checkpoint's hyper-parameters are kept).
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import json
import re
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vd_env.validation import choice, flag, number, whole
from vd_env.yamlio import brief, key_name, parse_yaml, read_yaml, shorten

ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "gelu": "GELU", "leaky_relu": "LeakyReLU", "silu": "SiLU"}

DEFAULTS: dict[str, Any] = {
    "algo": "ppo",
    "task": "Carry",
    "task_overrides": {},
    "world": None,
    "world_options": {},
    "action_mode": "residual",
    "team": False,
    "num_copies": 8,
    "total_timesteps": 100_000,
    "seed": 0,
    "hyperparameters": {},
    "policy_kwargs": {},
    "residual_init": "zero",
    "init_log_std": None,
    "sac_warmup": None,
    "init_from": None,
    "eval_freq": 50_000,
    "eval_episodes": 16,
    "eval_copies": None,
    "eval_seed": None,
    "checkpoint_freq": 100_000,
    "checkpoint_replay_buffer": False,
    "log_dir": "runs",
    "run_name": None,
    "progress_bar": True,
    "tensorboard": True,
    "device": "cpu",
    "torch_threads": None,
    "verbose": 1,
}
#: Algorithm arguments the config sets elsewhere.
_RESERVED = {
    "self",
    "policy",
    "env",
    "seed",
    "tensorboard_log",
    "policy_kwargs",
    "verbose",
    "device",
    "_init_setup_model",
}


class TrainConfigError(ValueError):
    """A bad training config; the message names the key."""


# ----------------------------------------------------------------------------- config
def _err(source: str, key: str, msg: str) -> TrainConfigError:
    return TrainConfigError(f"{source}: {key}: {msg}")


#: Largest count or hyperparameter a config may give: far beyond any run, and exact as a float.
MAX_COUNT = 10**15


def _int(source: str, cfg: dict, key: str, minimum: int | None = None, allow_none: bool = False) -> None:
    """``cfg[key]`` as a whole number (3.0 is 3; :func:`vd_env.validation.whole`), in place."""
    if cfg[key] is None and allow_none:
        return
    cfg[key] = whole(cfg[key], f"{source}: {key}", minimum=minimum, maximum=MAX_COUNT, error=TrainConfigError)


def _choice(source: str, cfg: dict, key: str, choices: tuple[str, ...], allow_none: bool = False) -> None:
    if cfg[key] is None and allow_none:
        return
    choice(cfg[key], f"{source}: {key}", choices, error=TrainConfigError)


def _bool(source: str, cfg: dict, key: str) -> None:
    flag(cfg[key], f"{source}: {key}", error=TrainConfigError)


def _mapping(source, cfg, key):
    v = cfg[key]
    if v is None:
        cfg[key] = {}
    elif not isinstance(v, dict):
        raise _err(source, key, f"must be a mapping, got {brief(v)}")


def _net_arch(source: str, arch: Any) -> list[int] | dict[str, list[int]]:
    """Layer sizes, ``[64, 64]`` or ``{pi: [...], vf: [...]}`` (``qf`` for SAC): each a whole
    number from 1 to 65536 (64.0 is 64), at most 64 layers per list."""
    field = f"{source}: policy_kwargs.net_arch"
    wrong = TrainConfigError(f"{field}: must be a list of layer sizes (1..65536) or {{pi: [...], vf: [...]}}, "
                             f"got {brief(arch)}")

    def sizes(layers: Any, where: str) -> list[int]:
        if not isinstance(layers, list) or len(layers) > 64:
            raise wrong
        return [whole(u, f"{where}[{k}]", minimum=1, maximum=65536, error=TrainConfigError)
                for k, u in enumerate(layers)]

    if isinstance(arch, dict):
        if not all(isinstance(k, str) for k in arch):
            raise wrong
        return {k: sizes(v, f"{field}.{k}") for k, v in arch.items()}
    return sizes(arch, field)


def _signature_keys(cls) -> set[str]:
    import inspect

    return set(inspect.signature(cls.__init__).parameters)


def _signature_defaults(cls) -> dict[str, Any]:
    import inspect

    return {k: p.default for k, p in inspect.signature(cls.__init__).parameters.items()
            if p.default is not inspect.Parameter.empty}


def validate_config(raw: dict, source: str = "config") -> dict:
    """Defaults filled in and every key checked; raises :class:`TrainConfigError`."""
    if not isinstance(raw, dict):
        raise TrainConfigError(f"{source}: top level: must be a mapping of config keys")
    raw = {k: v for k, v in raw.items() if k != "resolved"}  # a saved config.yaml reads back
    unknown = sorted(set(map(str, raw)) - set(DEFAULTS))
    if unknown:
        raise _err(source, key_name(unknown[0]), f"unknown key; allowed: {', '.join(sorted(DEFAULTS))}")
    cfg = copy.deepcopy(DEFAULTS)
    cfg.update(copy.deepcopy(raw))
    _choice(source, cfg, "algo", ("ppo", "sac"))
    if not isinstance(cfg["task"], str):
        raise _err(source, "task", f"must be a task name or a task YAML path, got {brief(cfg['task'])}")
    from vd_env.tasks import TASK_NAMES, make_task, override_names

    if not cfg["task"].endswith((".yaml", ".yml")) and cfg["task"] not in TASK_NAMES:
        raise _err(
            source, "task", f"unknown task {brief(cfg['task'])}; known: {', '.join(TASK_NAMES)} (or a YAML path)"
        )
    for key in ("task_overrides", "world_options", "hyperparameters", "policy_kwargs"):
        _mapping(source, cfg, key)
    allowed = override_names() | {"version"}  # version: the task version (default the latest)
    for k in cfg["task_overrides"]:
        if k not in allowed:
            raise _err(
                source, f"task_overrides.{key_name(k)}", f"unknown task field; allowed: {', '.join(sorted(allowed))}"
            )
    try:
        make_task(cfg["task"], **cfg["task_overrides"])
    except Exception as exc:  # noqa: BLE001 - reported with the key
        raise _err(source, "task", shorten(f"cannot load it with task_overrides: {exc}")) from None
    if cfg["world"] is not None:
        _choice(source, cfg, "world", ("virtual", "pymunk"))
    _choice(source, cfg, "action_mode", ("residual", "absolute"))
    for key in ("team", "checkpoint_replay_buffer", "progress_bar", "tensorboard"):
        _bool(source, cfg, key)
    _int(source, cfg, "num_copies", 1)
    _int(source, cfg, "total_timesteps", 1)
    _int(source, cfg, "seed", 0)
    _int(source, cfg, "eval_freq", 0)
    _int(source, cfg, "eval_episodes", 1)
    _int(source, cfg, "eval_copies", 1, allow_none=True)
    _int(source, cfg, "eval_seed", 0, allow_none=True)
    _int(source, cfg, "checkpoint_freq", 0)
    _int(source, cfg, "torch_threads", 1, allow_none=True)
    _int(source, cfg, "verbose", 0)
    _choice(source, cfg, "residual_init", ("zero", "ortho"))
    _choice(source, cfg, "sac_warmup", ("policy", "uniform"), allow_none=True)
    if cfg["init_log_std"] is not None:
        number(cfg["init_log_std"], f"{source}: init_log_std", minimum=-20, maximum=20, error=TrainConfigError)
    for key in ("log_dir", "device"):
        if not isinstance(cfg[key], str):
            raise _err(source, key, f"must be a string, got {brief(cfg[key])}")
    if cfg["run_name"] is not None and (
        not isinstance(cfg["run_name"], str) or not re.fullmatch(r"[\w.\-]+", cfg["run_name"])
    ):
        raise _err(
            source, "run_name", f"must be a name of letters, digits, '_', '-', '.', got {brief(cfg['run_name'])}"
        )
    if cfg["init_from"] is not None and not isinstance(cfg["init_from"], str):
        raise _err(source, "init_from", f"must be a model path, got {brief(cfg['init_from'])}")
    # algorithm and policy arguments
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.sac.policies import SACPolicy

    algo_cls, policy_cls = (PPO, ActorCriticPolicy) if cfg["algo"] == "ppo" else (SAC, SACPolicy)
    algo_keys = _signature_keys(algo_cls) - _RESERVED
    for k in cfg["hyperparameters"]:
        if k in _RESERVED:
            raise _err(source, f"hyperparameters.{k}", "is set by a top-level key or by train.py, not here")
        if k not in algo_keys:
            raise _err(
                source,
                f"hyperparameters.{k}",
                f"not an argument of {algo_cls.__name__}; allowed: {', '.join(sorted(algo_keys))}",
            )
    defaults = _signature_defaults(algo_cls)
    hyper = cfg["hyperparameters"]
    for k, v in hyper.items():  # a number where SB3's default is a number, a bool where a bool
        d, field = defaults.get(k), f"{source}: hyperparameters.{k}"
        if isinstance(d, bool):
            flag(v, field, error=TrainConfigError)
        elif isinstance(d, int):  # a whole number where SB3's default is one: 2048.0 is 2048
            hyper[k] = whole(v, field, minimum=-MAX_COUNT, maximum=MAX_COUNT, error=TrainConfigError)
        elif isinstance(d, float):
            number(v, field, magnitude=MAX_COUNT, error=TrainConfigError)
    arch = cfg["policy_kwargs"].get("net_arch")
    if arch is not None:
        cfg["policy_kwargs"]["net_arch"] = _net_arch(source, arch)
    policy_keys = _signature_keys(policy_cls) - {"self", "observation_space", "action_space", "lr_schedule"}
    for k in cfg["policy_kwargs"]:
        if k not in policy_keys:
            raise _err(
                source,
                f"policy_kwargs.{k}",
                f"not an argument of {policy_cls.__name__}; allowed: {', '.join(sorted(policy_keys))}",
            )
    act = cfg["policy_kwargs"].get("activation_fn")
    if act is not None and act not in ACTIVATIONS:
        raise _err(source, "policy_kwargs.activation_fn", f"must be one of {', '.join(ACTIVATIONS)}, got {brief(act)}")
    if cfg["algo"] == "ppo" and cfg["init_log_std"] is not None and "log_std_init" in cfg["policy_kwargs"]:
        raise _err(source, "init_log_std", "set either init_log_std or policy_kwargs.log_std_init, not both")
    if cfg["algo"] != "sac" and cfg["sac_warmup"] is not None:
        raise _err(source, "sac_warmup", "only for algo: sac")
    if cfg["algo"] != "sac" and cfg["checkpoint_replay_buffer"]:
        raise _err(source, "checkpoint_replay_buffer", "only for algo: sac")
    # resolved defaults
    residual = cfg["action_mode"] == "residual"
    if cfg["init_log_std"] is None and residual and "log_std_init" not in cfg["policy_kwargs"]:
        cfg["init_log_std"] = -2.0
    if cfg["algo"] == "sac" and cfg["sac_warmup"] is None:
        cfg["sac_warmup"] = "policy" if residual else "uniform"
    if cfg["eval_copies"] is None:
        cfg["eval_copies"] = min(cfg["eval_episodes"], 32)
    if cfg["eval_seed"] is None:
        cfg["eval_seed"] = cfg["seed"] + 1_000_000
    if cfg["run_name"] is None:
        stem = Path(source).stem if source.endswith((".yaml", ".yml")) else "run"
        cfg["run_name"] = re.sub(r"[^\w.\-]", "_", stem)
    return cfg


def _set_dotted(cfg: dict, dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    node = cfg
    for k in keys[:-1]:
        node = node.setdefault(k, {})
        if not isinstance(node, dict):
            raise TrainConfigError(f"--set {dotted}: {k} is not a mapping")
    node[keys[-1]] = value


def load_config(path: str | Path, sets: list[str] | None = None) -> dict:
    """Read a YAML config, apply ``--set key=value`` overrides (dotted keys, YAML values),
    and validate it."""
    path = Path(path)
    raw = read_yaml(path, TrainConfigError)
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise TrainConfigError(f"{path}: top level: must be a mapping of config keys")
    named = False  # a --set run_name
    budget_set = False
    for item in sets or []:
        if "=" not in item:
            raise TrainConfigError(f"--set {brief(item)}: expected KEY=VALUE")
        key, value = item.split("=", 1)
        _set_dotted(raw, key.strip(), parse_yaml(value, f"--set {brief(item)}", TrainConfigError))
        named = named or key.strip() == "run_name"
        budget_set = budget_set or key.strip() == "total_timesteps"
    cfg = validate_config(raw, str(path))
    if budget_set and not named:  # the run's name says its budget, so a run of another budget does not collide
        cfg["run_name"] = f"{cfg['run_name']}_{budget_label(cfg['total_timesteps'])}"
    return cfg


def budget_label(steps: int) -> str:
    """``200000`` -> ``200k``, ``2000000`` -> ``2M`` (a run name's budget suffix)."""
    for size, unit in ((10**6, "M"), (10**3, "k")):
        if steps >= size and steps % size == 0:
            return f"{steps // size}{unit}"
    return str(steps)


# ----------------------------------------------------------------------------- building
def make_vec_env(cfg: dict, num_copies: int, seed: int | None = None):
    """The training / evaluation :class:`baselines.vec_env.MultiArmVecEnv` of ``cfg``."""
    from .vec_env import MultiArmVecEnv

    return MultiArmVecEnv(cfg["task"], num_copies, world=cfg["world"], action_mode=cfg["action_mode"], team=cfg["team"],
                          world_options=cfg["world_options"] or None, seed=seed, **cfg["task_overrides"])


def _policy_kwargs(cfg: dict) -> dict:
    import torch.nn as nn

    kw = copy.deepcopy(cfg["policy_kwargs"])
    if "activation_fn" in kw:
        kw["activation_fn"] = getattr(nn, ACTIVATIONS[kw["activation_fn"]])
    if cfg["algo"] == "ppo" and cfg["init_log_std"] is not None:
        kw["log_std_init"] = float(cfg["init_log_std"])
    return kw


def model_meta(cfg: dict, env) -> dict:
    """What :mod:`baselines.policies` needs to use a saved model (stored in the zip)."""
    return {"algo": cfg["algo"], "task": cfg["task"], "task_overrides": dict(cfg["task_overrides"]),
            "action_mode": cfg["action_mode"], "world": env.world, "team": cfg["team"], "agents": list(env.agents),
            "max_joints": int(env.max_joints), "obs_size": int(env.obs_size)}


def build_model(cfg: dict, env, tensorboard_log: str | None = None):
    """A fresh model of ``cfg`` on ``env``, initialised for residual learning if asked."""
    from .policies import algo_class, load_model
    from .sb3_algos import init_residual

    cls = algo_class(cfg["algo"])
    model = cls("MlpPolicy", env, seed=cfg["seed"], policy_kwargs=_policy_kwargs(cfg), verbose=cfg["verbose"],
                device=cfg["device"], tensorboard_log=tensorboard_log, **cfg["hyperparameters"])
    model.vd_meta = model_meta(cfg, env)
    if cfg["algo"] == "sac":
        model.warmup_from_policy = cfg["sac_warmup"] == "policy"
    if cfg["init_from"]:
        src = load_model(cfg["init_from"], device=cfg["device"])
        try:
            model.policy.load_state_dict(src.policy.state_dict())
        except RuntimeError as exc:
            raise TrainConfigError(f"init_from: {cfg['init_from']}: its policy does not fit this config's "
                                   f"policy (same algo, net_arch, team and task needed): {exc}") from None
        meta = getattr(src, "vd_meta", None) or {}
        print(f"init_from: the policy starts from the weights of {cfg['init_from']} "
              f"({meta.get('algo', cfg['algo'])} on {meta.get('task', '?')}, {meta.get('action_mode', '?')} mode)")
        if cfg["algo"] == "ppo" and cfg["init_log_std"] is not None:
            import torch as th

            with th.no_grad():
                model.policy.log_std.fill_(float(cfg["init_log_std"]))
    elif cfg["action_mode"] == "residual":
        init_residual(model, cfg["residual_init"], cfg["init_log_std"] if cfg["algo"] == "sac" else None)
    elif cfg["algo"] == "sac" and cfg["init_log_std"] is not None:
        init_residual(model, "ortho", cfg["init_log_std"])
    return model


def _progress_bar_available() -> bool:
    return importlib.util.find_spec("tqdm") is not None and importlib.util.find_spec("rich") is not None


def _tensorboard_available() -> bool:
    return importlib.util.find_spec("tensorboard") is not None


def _versions() -> dict:
    import gymnasium
    import stable_baselines3
    import torch

    import vd_env

    return {"vd_env": vd_env.__version__, "stable_baselines3": stable_baselines3.__version__,
            "torch": str(torch.__version__), "gymnasium": gymnasium.__version__, "numpy": np.__version__,
            "python": sys.version.split()[0]}


def _clear_run(run_dir: Path) -> None:
    """Remove a previous run's outputs (only the files train() writes)."""
    import shutil

    for sub in ("logs", "checkpoints", "eval"):
        if (run_dir / sub).is_dir():
            shutil.rmtree(run_dir / sub)
    for pattern in ("final_model.zip", "final_eval.json", "config.yaml", "config_resume_*.yaml"):
        for f in run_dir.glob(pattern):
            f.unlink()


@dataclass
class TrainResult:
    model: Any
    run_dir: Path
    final_eval: dict | None
    timesteps: int
    seconds: float

    @property
    def steps_per_second(self) -> float:
        return self.timesteps / max(self.seconds, 1e-9)


def train(cfg: dict | str | Path, resume: str | Path | None = None, overwrite: bool = False,
          sets: list[str] | None = None) -> TrainResult:
    """Train as configured (a validated dict, or a YAML path); see the module docstring."""
    import torch as th
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.logger import configure

    from .callbacks import VecEvalCallback, evaluate_vec
    from .policies import algo_class, read_meta

    if not isinstance(cfg, dict):
        cfg = load_config(cfg, sets)
    elif sets:
        raise TypeError("sets only with a config path")
    else:
        cfg = validate_config(cfg, "config")
    if cfg["torch_threads"] is not None:
        th.set_num_threads(cfg["torch_threads"])
        # the planner's kernels would otherwise contend with torch for the same cores
        # (training fell from ~17,000 to ~1,500 steps/s on 2 shared cores); vd_env.threads
        # sets the ceiling without starting numba's threading layer
        from vd_env import threads

        threads.set_num_threads(cfg["torch_threads"])
    run_dir = Path(cfg["log_dir"]) / cfg["run_name"]
    if resume is None and run_dir.exists() and any(run_dir.iterdir()) and not overwrite:
        raise FileExistsError(f"{run_dir} is not empty: pass --overwrite to replace it, --resume CHECKPOINT to go on "
                              f"training it, or --set run_name=NEW_NAME for a new run")
    if resume is None and overwrite and run_dir.exists():
        _clear_run(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    env = make_vec_env(cfg, cfg["num_copies"])
    num_envs = env.num_envs

    if resume is not None:
        resume = Path(resume)
        meta = read_meta(resume)
        for key in ("algo", "task", "action_mode", "team"):
            if key in meta and meta[key] != cfg[key]:
                raise TrainConfigError(
                    f"--resume {resume}: the checkpoint has {key}={meta[key]!r}, the config {cfg[key]!r}"
                )
        model = algo_class(cfg["algo"]).load(str(resume), env=env, device=cfg["device"])
        model.vd_meta = {**meta, **model_meta(cfg, env)}
        buf = resume.with_name(re.sub(r"_(\d+)_steps$", r"_replay_buffer_\1_steps", resume.stem) + ".pkl")
        if cfg["algo"] == "sac" and buf.exists():
            model.load_replay_buffer(str(buf))
        # new episodes and noise for the continuation, reproducibly
        model.set_random_seed(cfg["seed"] + int(model.num_timesteps))
        logs = run_dir / "logs" / f"resume_{model.num_timesteps}"
        config_name = f"config_resume_{model.num_timesteps}.yaml"
    else:
        model = build_model(cfg, env)
        logs = run_dir / "logs"
        config_name = "config.yaml"
    start_steps = int(model.num_timesteps)
    formats = ["csv"] + (["stdout"] if cfg["verbose"] else [])
    if cfg["tensorboard"]:
        if _tensorboard_available():
            formats.append("tensorboard")
        elif cfg["verbose"]:
            warnings.warn(
                "tensorboard is not installed: logging to logs/progress.csv only (pip install tensorboard)",
                stacklevel=2,
            )
    model.set_logger(configure(str(logs), formats))
    resolved = {**cfg, "resolved": {"run_dir": str(run_dir), "num_envs": num_envs, "n_agents": env.n_agents,
                                    "obs_size": env.obs_size, "max_joints": env.max_joints,
                                    "resumed_from": str(resume) if resume else None,
                                    "start_timesteps": start_steps, "log_formats": formats, "versions": _versions()}}
    (run_dir / config_name).write_text(yaml.safe_dump(resolved, sort_keys=False))

    callbacks = []
    if cfg["checkpoint_freq"] > 0:
        callbacks.append(CheckpointCallback(max(cfg["checkpoint_freq"] // num_envs, 1), str(run_dir / "checkpoints"),
                                            name_prefix="model", save_replay_buffer=cfg["checkpoint_replay_buffer"],
                                            verbose=min(cfg["verbose"], 1)))
    eval_env = make_vec_env(cfg, cfg["eval_copies"])  # periodic and final evaluations
    if cfg["eval_freq"] > 0:
        callbacks.append(VecEvalCallback(eval_env, eval_seed=cfg["eval_seed"], n_eval_episodes=cfg["eval_episodes"],
                                         eval_freq=max(cfg["eval_freq"] // num_envs, 1), log_path=str(run_dir / "eval"),
                                         best_model_save_path=str(run_dir / "eval"), deterministic=True,
                                         verbose=min(cfg["verbose"], 1)))
    progress = cfg["progress_bar"]
    if progress and not _progress_bar_available():
        warnings.warn("progress_bar needs tqdm and rich (pip install tqdm rich): training without it", stacklevel=2)
        progress = False
    remaining = cfg["total_timesteps"] - start_steps
    chunk = int(getattr(model, "n_steps", 1)) * num_envs  # SB3 stops at the first whole rollout past the budget
    if remaining > 0 and remaining % chunk:
        planned = start_steps + -(-remaining // chunk) * chunk
        print(f"note: {cfg['algo'].upper()} collects {chunk} timesteps per rollout"
              + (f" (n_steps {model.n_steps} x {num_envs} envs)" if hasattr(model, "n_steps") else "")
              + f", so total_timesteps {cfg['total_timesteps']} trains {planned}")
    t0 = time.time()
    if remaining > 0:
        model.learn(total_timesteps=remaining, callback=CallbackList(callbacks), reset_num_timesteps=resume is None,
                    progress_bar=progress)
    elif cfg["verbose"]:
        print(f"already at {start_steps} >= total_timesteps {cfg['total_timesteps']}: nothing to train")
    seconds = time.time() - t0
    model.save(str(run_dir / "final_model"))
    final = None
    if cfg["eval_episodes"] > 0:
        res = evaluate_vec(model, eval_env, cfg["eval_episodes"], cfg["eval_seed"])
        final = {"timesteps": int(model.num_timesteps), **res.summary()}
        (run_dir / "final_eval.json").write_text(json.dumps(final, indent=2))
    trained = int(model.num_timesteps) - start_steps
    if cfg["verbose"]:
        print(f"trained {trained} timesteps in {seconds:.1f} s ({trained / max(seconds, 1e-9):.0f} steps/s); "
              f"final model {run_dir / 'final_model.zip'}" + (f"; final eval {final}" if final else ""))
    env.close()
    eval_env.close()
    return TrainResult(model, run_dir, final, trained, seconds)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m baselines.train", description="Train PPO/SAC on a vd-env task (see the module docstring)."
    )
    p.add_argument("config", help="training config YAML (configs/train/*.yaml)")
    p.add_argument("--resume", metavar="PATH", help="checkpoint zip to continue from (reset_num_timesteps=False)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key (dotted for nested, YAML value), e.g. --set hyperparameters.n_steps=64")
    p.add_argument("--overwrite", action="store_true", help="replace a previous run's outputs in the run folder")
    p.add_argument("--check", action="store_true", help="validate the config, print it resolved, and exit")
    args = p.parse_args(argv)
    try:
        cfg = load_config(args.config, args.sets)
    except TrainConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.check:
        print(yaml.safe_dump(cfg, sort_keys=False), end="")
        return 0
    try:
        train(cfg, resume=args.resume, overwrite=args.overwrite)
    except (TrainConfigError, FileExistsError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
