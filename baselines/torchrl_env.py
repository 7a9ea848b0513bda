"""A batched TorchRL env: ``num_envs`` copies of a task stepped in one batched world call.

TorchRL's ``PettingZooWrapper`` takes the PettingZoo env as it is, but it steps one copy at a
time through Python dictionaries (~200 frames/s under BenchMARL's MAPPO on one core).
:class:`VdEnvBatched` is the VMAS-style route instead: batch dimension first, one group
``"arm"`` holding every arm, all copies advanced by one :class:`vd_env.env.core.MultiArmCore`
step::

    from baselines.torchrl_env import VdEnvBatched
    env = VdEnvBatched("CarryPhysics", num_envs=32, seed=0)
    td = env.rollout(100)            # td["next", "arm", "reward"].shape == (32, 100, 3, 1)

========================  ==================  ==================================================
key                       shape               meaning
========================  ==================  ==================================================
``("arm","observation")``  (B, n, D) float32   every arm's observation (:mod:`vd_env.env.parallel`)
``("arm","action")``       (B, n, M) float32   in [-1, 1]; the task's action mode (residual default)
``("arm","reward")``       (B, n, 1) float32   the team's shared reward, once per arm
``("arm","info",k)``       (B, n, 1)           ``success`` (bool), ``position_error`` (m)
``done`` etc.              (B, 1) bool         ``terminated`` = success or failure,
                                               ``truncated`` = ``max_cycles`` reached
========================  ==================  ==================================================

Copies reset independently through TorchRL's ``"_reset"`` mask; copy ``i`` of ``seed=s`` draws
its episodes from ``numpy`` generator ``s + i``, so ``reset(seed=s + i)`` of the parallel env
meets the same first episode.  Tasks whose arms leave and join keep their arrays' size
(an absent arm observes zeros and a presence flag 0; its action is ignored).
"""

from __future__ import annotations

import numpy as np
import torch
from gymnasium.utils import seeding
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from vd_env.env.core import MultiArmCore
from vd_env.tasks import TaskSpec, make_task

GROUP = "arm"
INFO_KEYS = ("success", "position_error")


class VdEnvBatched(EnvBase):
    """``num_envs`` copies of ``task`` as one batched TorchRL env (see the module docstring).

    Args:
        task: a task name or YAML path, or a :class:`~vd_env.tasks.TaskSpec`.
        num_envs: copies (the env's batch size).
        world: ``"virtual"`` or ``"pymunk"``; default the task's own.
        action_mode: ``"residual"`` (default) or ``"absolute"``.
        max_cycles: episode length in control steps; default the task's.
        seed: seeds copy ``i`` with ``seed + i`` (None: fresh entropy).
        device: the tensors' device (the world runs on the CPU).
        **overrides: task overrides, as for :func:`vd_env.multi_arm_v0.parallel_env`.
    """

    _batch_locked = True

    def __init__(self, task: str | TaskSpec = "Carry", num_envs: int = 1, *, world: str | None = None,
                 action_mode: str = "residual", max_cycles: int | None = None, seed: int | None = None,
                 device: str | torch.device = "cpu", **overrides):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a whole number of copies >= 1, got {num_envs!r}")
        self.task = make_task(task, max_cycles=max_cycles, **overrides)
        self.core = MultiArmCore(self.task, int(num_envs), world=world, action_mode=action_mode)
        super().__init__(device=device, batch_size=torch.Size([int(num_envs)]))
        B, n, M, D = int(num_envs), self.core.n_agents, self.core.max_joints, self.core.obs_size
        self.agents = list(self.core.agents)
        self.group_map = {GROUP: self.agents}
        self.max_steps = self.task.timing.max_cycles
        info = Composite({"success": Categorical(2, (B, n, 1), dtype=torch.bool, device=device),
                          "position_error": Unbounded((B, n, 1), dtype=torch.float32, device=device)},
                         shape=(B, n), device=device)
        self.observation_spec = Composite(
            {GROUP: Composite({"observation": Unbounded((B, n, D), dtype=torch.float32, device=device), "info": info},
                              shape=(B, n), device=device)}, shape=(B,), device=device)
        self.action_spec = Composite(
            {GROUP: Composite({"action": Bounded(-1.0, 1.0, (B, n, M), dtype=torch.float32, device=device)},
                              shape=(B, n), device=device)}, shape=(B,), device=device)
        self.reward_spec = Composite(
            {GROUP: Composite({"reward": Unbounded((B, n, 1), dtype=torch.float32, device=device)},
                              shape=(B, n), device=device)}, shape=(B,), device=device)
        flag = lambda: Categorical(2, (B, 1), dtype=torch.bool, device=device)  # noqa: E731
        self.done_spec = Composite(
            {"done": flag(), "terminated": flag(), "truncated": flag()}, shape=(B,), device=device
        )
        self._rngs = [seeding.np_random(None)[0] for _ in range(B)]
        self._started = False
        if seed is not None:
            self.set_seed(seed)

    # ------------------------------------------------------------------ TorchRL hooks
    def _set_seed(self, seed: int | None):
        self._rngs = [seeding.np_random(None if seed is None else int(seed) + i)[0] for i in range(self.batch_size[0])]
        self._started = False
        return seed

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        B = self.batch_size[0]
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if mask is None or not self._started:
            index = np.arange(B)
        else:
            index = np.flatnonzero(mask.reshape(B).cpu().numpy())
        if index.size:
            self.core.reset(index, [self._rngs[i] for i in index])
        self._started = True
        false = torch.zeros((B, 1), dtype=torch.bool, device=self.device)
        return self._output(None, false, false)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = tensordict.get((GROUP, "action")).detach().cpu().numpy().astype(np.float64)
        result = self.core.step(actions)
        as_flag = lambda x: torch.as_tensor(x, device=self.device).reshape(-1, 1)  # noqa: E731
        return self._output(result.reward, as_flag(result.terminated), as_flag(result.truncated))

    def _output(self, reward, terminated: torch.Tensor, truncated: torch.Tensor) -> TensorDictBase:
        B, n = self.batch_size[0], self.core.n_agents
        info = self.core.info_arrays()
        per_arm = lambda x, dtype: torch.as_tensor(  # noqa: E731
            np.broadcast_to(np.asarray(x).reshape(B, 1, 1), (B, n, 1)).copy(), dtype=dtype, device=self.device)
        group = {"observation": torch.as_tensor(self.core.observations(), device=self.device),
                 "info": {"success": per_arm(info["success"], torch.bool),
                          "position_error": per_arm(info["position_error"], torch.float32)}}
        if reward is not None:
            group["reward"] = per_arm(reward, torch.float32)
        return TensorDict({GROUP: TensorDict(group, batch_size=(B, n), device=self.device),
                           "done": terminated | truncated, "terminated": terminated, "truncated": truncated},
                          batch_size=self.batch_size, device=self.device)
