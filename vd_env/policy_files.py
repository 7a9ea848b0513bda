"""Saved policies as per-agent policies for the PettingZoo env: SB3 zips and exported actors.

Every policy offers the interface of :class:`vd_env.policies.ExpertPolicy`:

* ``policy(observation)``: action(s) for one agent's observation(s) ``(..., D)``;
* ``policy.act(obs_dict) -> action_dict``: deterministic actions for a PettingZoo
  observation dict (``vd_env.multi_arm_v0``), so every tool (``baselines.evaluation``,
  ``vd-env render``, the benchmark table) runs the expert, RL and imitation policies the same way.

A model trained with parameter sharing (``team: false``, one slot per arm) maps each agent's
observation to its action with the shared network; a team model (``team: true``) maps the
concatenation in agent order to the concatenated actions.

Models saved by the baselines (``baselines.train``, ``baselines.bc``) carry ``vd_meta`` (algo,
task, action mode, world, team, agents), read back by :func:`read_meta`.  An actor exported
from another framework (BenchMARL's MAPPO / IPPO, ``baselines.benchmarl.export_actor``) is a
``.npz`` of its MLP's layers plus the same ``vd_meta``: :class:`MLPPolicy` runs it in numpy,
with neither torch nor the framework installed.  An SB3 zip needs Stable-Baselines3 (the
``rl`` extra), imported only when one is loaded.

This module lives in the library, not in the baselines, so that ``vd-env render --policy
model.zip`` works from the library alone (the library never imports the baselines).
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .policies import AgentPolicy
from .yamlio import regular_file

#: The algorithms whose zips :func:`read_meta` recognises.
ALGOS = ("ppo", "sac")


def read_meta(path: str | Path) -> dict[str, Any]:
    """``vd_meta`` of a saved model zip or exported actor ``.npz`` (empty if it has none),
    without loading the weights."""
    path = Path(path)
    if path.suffix == ".npz":
        return MLPPolicy.read_meta(path)
    if path.suffix != ".zip" and not path.exists():
        path = path.with_suffix(".zip")
    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data").decode())
    except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: not a Stable-Baselines3 model zip ({type(exc).__name__}: {exc})") from None
    meta = data.get("vd_meta") or {}
    if not meta.get("algo"):  # infer from the policy class (a model not saved by baselines)
        module = str((data.get("policy_class") or {}).get("__module__", ""))
        for algo in ALGOS:
            if f".{algo}." in module:
                meta = {**meta, "algo": algo}
    return meta


def _load_sb3(path: str | Path, device: str = "cpu"):
    """A PPO or SAC model for inference (the algorithm read from the file)."""
    meta = read_meta(path)
    if meta.get("algo") not in ALGOS:
        raise ValueError(f"{path}: cannot tell the algorithm (no vd_meta, unknown policy class)")
    try:
        from stable_baselines3 import PPO, SAC
        from stable_baselines3.common.base_class import BaseAlgorithm
    except ImportError as exc:
        raise ImportError(f"loading an SB3 model needs stable-baselines3 ({exc}); pip install 'vd-env[rl]'") from None
    algos: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "sac": SAC}
    return algos[meta["algo"]].load(str(path), device=device)


class SB3AgentPolicy(AgentPolicy):
    """A trained SB3 model acting for every agent; see the module docstring.

    Args:
        model: a PPO or SAC model (or anything with ``predict`` and ``observation_space``).
        agents: the agents' names in env order (team models concatenate in this order);
            default: the model's ``vd_meta["agents"]``, else the dict's order.
        deterministic: use the mean action (default) or sample.
    """

    def __init__(self, model, agents: list[str] | None = None, deterministic: bool = True):
        self.model = model
        self.meta: dict[str, Any] = dict(getattr(model, "vd_meta", None) or {})
        self.agents = list(agents) if agents is not None else self.meta.get("agents")
        self.deterministic = deterministic
        self.obs_dim = int(np.prod(model.observation_space.shape))
        self.act_dim = int(np.prod(model.action_space.shape))
        self.team = bool(self.meta.get("team", False))
        self.action_mode = self.meta.get("action_mode")
        self.task = self.meta.get("task")

    @classmethod
    def load(cls, path: str | Path, device: str = "cpu", **kwargs) -> SB3AgentPolicy:
        return cls(_load_sb3(path, device=device), **kwargs)

    def action(self, observation: np.ndarray) -> np.ndarray:
        """Action(s) for observation(s) of the model's input shape."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape[-1] != self.obs_dim:
            raise ValueError(f"observation must have {self.obs_dim} entries (the model's input), got shape {obs.shape}")
        flat = obs.reshape(-1, self.obs_dim)
        actions, _ = self.model.predict(flat, deterministic=self.deterministic)
        return np.asarray(actions, dtype=np.float32).reshape(obs.shape[:-1] + (self.act_dim,))

    def act(self, observations: Mapping) -> dict:
        """Actions for a PettingZoo observation dict."""
        names = [a for a in self.agents if a in observations] if self.agents else list(observations)
        if self.agents and len(names) != len(observations):
            unknown = sorted(set(observations) - set(self.agents))
            raise KeyError(f"observation for agent(s) {unknown} the model was not trained with ({self.agents})")
        obs = np.stack([np.asarray(observations[a], dtype=np.float32) for a in names])
        # a team model takes the concatenation (told by vd_meta, or by its input size)
        if self.team or (obs.shape[1] != self.obs_dim and obs.size == self.obs_dim):
            joint = self.action(obs.reshape(-1))
            per = joint.reshape(len(names), -1)
        else:
            per = self.action(obs)
        return {a: per[i] for i, a in enumerate(names)}


class MLPPolicy(AgentPolicy):
    """An exported actor (``.npz``): dense layers with tanh between them; the last layer's
    first half is the Gaussian's location ``loc`` and the deterministic action is
    ``tanh(loc)`` (TorchRL's ``TanhNormal`` on [-1, 1]).  Weights ``weight_k`` (out, in) are
    shared by every agent, or ``(n_agents, out, in)`` for one network per agent.  Same
    interface as :class:`SB3AgentPolicy`."""

    def __init__(self, weights: list[np.ndarray], biases: list[np.ndarray], meta: dict[str, Any]):
        if not weights or len(weights) != len(biases):
            raise ValueError("an exported actor needs one bias per weight matrix, at least one layer")
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        self.meta = dict(meta)
        self.agents = self.meta.get("agents")
        self.action_mode = self.meta.get("action_mode")
        self.task = self.meta.get("task")
        self.shared = self.weights[0].ndim == 2
        self.obs_dim = self.weights[0].shape[-1]
        self.act_dim = self.weights[-1].shape[-2] // 2

    @staticmethod
    def read_meta(path: str | Path) -> dict[str, Any]:
        with np.load(regular_file(path), allow_pickle=False) as data:
            return json.loads(str(data["vd_meta"])) if "vd_meta" in data else {}

    @classmethod
    def load(cls, path: str | Path, **_ignored) -> MLPPolicy:
        path = regular_file(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                n = sum(1 for k in data.files if k.startswith("weight_"))
                weights = [data[f"weight_{k}"] for k in range(n)]
                biases = [data[f"bias_{k}"] for k in range(n)]
                meta = json.loads(str(data["vd_meta"])) if "vd_meta" in data else {}
        except (zipfile.BadZipFile, KeyError, ValueError, EOFError) as exc:  # ValueError: not an .npz at all
            raise ValueError(f"{path}: not an exported actor .npz ({type(exc).__name__}: {exc})") from None
        return cls(weights, biases, meta)

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        arrays = {"vd_meta": np.array(json.dumps(self.meta))}
        arrays.update({f"weight_{k}": w for k, w in enumerate(self.weights)})
        arrays.update({f"bias_{k}": b for k, b in enumerate(self.biases)})
        np.savez(path, allow_pickle=False, **arrays)  # allow_pickle named: no array can bind to it
        return path

    def action(self, observation: np.ndarray) -> np.ndarray:
        """Actions for observations ``(..., D)`` (shared weights) or ``(..., n_agents, D)``."""
        x = np.asarray(observation, dtype=np.float64)
        if x.shape[-1] != self.obs_dim:
            raise ValueError(f"observation must have {self.obs_dim} entries (the actor's input), got shape {x.shape}")
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = (x @ w.T if self.shared else np.einsum("...ni,noi->...no", x, w)) + b
            if k < len(self.weights) - 1:
                x = np.tanh(x)
        return np.tanh(x[..., : self.act_dim]).astype(np.float32)

    def act(self, observations: Mapping) -> dict:
        """Actions for a PettingZoo observation dict (every agent present: a per-agent actor
        needs each agent in its slot)."""
        names = list(self.agents) if self.agents else list(observations)
        present = [a for a in names if a in observations]
        if self.shared:
            per = self.action(np.stack([np.asarray(observations[a], dtype=np.float32) for a in present]))
            return {a: per[i] for i, a in enumerate(present)}
        obs = np.stack([np.asarray(observations.get(a, np.zeros(self.obs_dim)), dtype=np.float32) for a in names])
        per = self.action(obs)
        return {a: per[i] for i, a in enumerate(names) if a in observations}


#: Suffixes of the policy files every ``--policy`` takes: SB3 zips (baselines.train,
#: baselines.bc) and exported actors (baselines.benchmarl, the benchmark suite).
POLICY_FILES = (".zip", ".npz")


def not_a_policy(spec: str, builtins: tuple[str, ...]) -> str:
    """The one message for a ``--policy`` that names neither a built-in nor a policy file."""
    return (f"{spec!r} is neither a built-in policy ({', '.join(builtins)}) nor a model .zip (baselines.train, "
            f"baselines.bc) or an exported actor .npz (baselines.benchmarl)")


def is_policy_file(name: str | Path) -> bool:
    """``name`` names a saved policy (by its suffix), not a built-in."""
    return Path(str(name)).suffix in POLICY_FILES


def task_mismatch(policy, task: str) -> str | None:
    """Why ``policy`` may not fit ``task`` (it was trained on another task), or None."""
    trained = (getattr(policy, "meta", None) or {}).get("task")
    if trained is None or trained == task:
        return None
    return (f"the policy was trained on {trained} and runs on {task}: its observations there mean another team, "
            f"targets or physics")


def check_fit(policy, env) -> None:
    """Refuse ``policy`` on a parallel ``env`` whose observations or actions have other sizes
    than it was trained with (it would fail inside its network at the first step)."""
    obs_dim, act_dim = getattr(policy, "obs_dim", None), getattr(policy, "act_dim", None)
    if obs_dim is None or act_dim is None:
        return
    scale = env.core.n_agents if getattr(policy, "team", False) else 1
    want_obs, want_act = env.core.obs_size * scale, env.core.max_joints * scale
    if (obs_dim, act_dim) != (want_obs, want_act):
        trained = (getattr(policy, "meta", None) or {}).get("task", "another task")
        raise ValueError(f"the policy takes observations of {obs_dim} entries and gives actions of {act_dim} "
                         f"(trained on {trained}); {env.task.name}'s are {want_obs} and {want_act}: "
                         f"it cannot act there")


def load_policy(path_or_name: str | Path, max_joints: int | None = None, action_mode: str = "residual",
                device: str = "cpu"):
    """``"expert"`` (needs ``max_joints``) or a saved model path, as a per-agent policy."""
    if str(path_or_name) == "expert":
        from .policies import ExpertPolicy

        if max_joints is None:
            raise ValueError("the expert needs max_joints (the task's M)")
        return ExpertPolicy(max_joints, action_mode)
    if not is_policy_file(path_or_name):
        raise ValueError(not_a_policy(str(path_or_name), ("expert",)))
    regular_file(path_or_name)  # a FIFO would block the loader forever
    if Path(path_or_name).suffix == ".npz":
        return MLPPolicy.load(path_or_name)
    return SB3AgentPolicy.load(path_or_name, device=device)
