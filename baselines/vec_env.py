"""A native Stable-Baselines3 ``VecEnv`` over :class:`vd_env.env.core.MultiArmCore`.

Parameter sharing (default, ``team=False``): ``num_copies`` copies of the task times ``n``
arms give ``num_envs = num_copies * n`` *slots*; slot ``i`` is arm ``i % n`` of copy
``i // n`` (copy-major).  Each slot observes its own arm's observation ``(D,)`` and sends that
arm's action ``(M,)``; every slot of a copy gets the copy's shared reward.  One SB3 policy
therefore controls every arm (the arms tell themselves apart by their observation: base
offset, contact type, joint mask).

Team mode (``team=True``): one slot per copy, observation every arm's observation
concatenated ``(n D,)``, action every arm's action concatenated ``(n M,)`` (the layout of the
Gymnasium view :mod:`vd_env.env.gym`).

Autoreset follows SB3 (``DummyVecEnv``): when a copy's episode ends, every slot of that copy
gets ``done=True`` with

* ``infos[i]["terminal_observation"]``: that slot's last observation of the episode;
* ``infos[i]["TimeLimit.truncated"]``: True when the episode ended by ``max_cycles`` and not
  by success or failure, so PPO bootstraps with ``gamma V(terminal_observation)`` and the
  off-policy replay buffers treat the transition as not terminal;
* ``infos[i]["final_info"]``: the copy's :meth:`MultiArmCore.infos` at the end (errors,
  success, time to target, ...);

the copy is reset at once and the returned observation is the new episode's first.  The
copy's first slot (``i % n == 0``) also gets ``"episode": {"r": return, "l": length, "t":
seconds}`` and ``"is_success"``, which SB3 logs as ``rollout/ep_rew_mean``,
``rollout/ep_len_mean`` and ``rollout/success_rate``; only the first slot carries them so
that each episode is counted once, not once per arm.  (No ``VecMonitor`` needed.)

Seeding: :meth:`seed` ``(s)`` seeds copy ``c`` with ``s + c`` at the next :meth:`reset`,
which is what SB3's ``model.set_random_seed`` / the ``seed=`` argument of an algorithm does.
The copies' random streams then also drive every automatic reset, so ``seed(s); reset()``
reproduces the whole sequence of episodes; copy ``c`` draws exactly the episodes of
``gymnasium.make_vec(..., vectorization_mode="vector_entry_point").reset(seed=s)``'s copy
``c``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecEnv

from vd_env.env.core import MultiArmCore
from vd_env.tasks import TaskSpec, make_task


class MultiArmVecEnv(VecEnv):
    """See the module docstring.

    Args:
        task: task name (``"Carry"``), task YAML path, or :class:`TaskSpec`.
        num_copies: copies of the task stepped together (one batched planner call).
        world: ``"virtual"`` or ``"pymunk"``; default the task's own world.
        action_mode: ``"residual"`` or ``"absolute"``.
        team: one slot per copy (concatenated) instead of one slot per arm.
        seed: if given, :meth:`seed` is called with it.
        world_options: extra keyword arguments of the world.
        max_cycles, **overrides: task overrides (see :meth:`TaskSpec.with_overrides`).
    """

    render_mode = None

    def __init__(self, task: str | TaskSpec = "Carry", num_copies: int = 1, *, world: str | None = None,
                 action_mode: str = "residual", team: bool = False, seed: int | None = None,
                 world_options: dict | None = None, max_cycles: int | None = None, **overrides):
        if int(num_copies) < 1:
            raise ValueError(f"num_copies must be at least 1, got {num_copies}")
        self.task = make_task(task, max_cycles=max_cycles, **overrides)
        self.num_copies = C = int(num_copies)
        self.team = bool(team)
        self.core = MultiArmCore(self.task, C, world=world, action_mode=action_mode, world_options=world_options)
        self.action_mode = action_mode
        self.world = self.core.world_name  # the task's own world unless one was given
        self.agents = list(self.core.agents)
        self.n_agents = n = self.core.n_agents
        self.max_joints = M = self.core.max_joints
        self.obs_size = D = self.core.obs_size
        self.slots_per_copy = 1 if self.team else n
        if self.team:
            obs_space = gymnasium.spaces.Box(-np.inf, np.inf, (n * D,), np.float32)
            act_space = gymnasium.spaces.Box(-1.0, 1.0, (n * M,), np.float32)
        else:
            obs_space = gymnasium.spaces.Box(-np.inf, np.inf, (D,), np.float32)
            act_space = gymnasium.spaces.Box(-1.0, 1.0, (M,), np.float32)
        super().__init__(C * self.slots_per_copy, obs_space, act_space)
        self._copy_seeds: list[int | None] = [None] * C
        self._rngs = [seeding.np_random(None)[0] for _ in range(C)]
        self._actions: np.ndarray | None = None
        self._return = np.zeros(C)
        self._length = np.zeros(C, dtype=np.int64)
        self._t0 = time.time()
        self._started = False
        if seed is not None:
            self.seed(seed)

    # ------------------------------------------------------------------ seeding
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed copy ``c`` with ``seed + c`` at the next :meth:`reset` (a random base seed
        when ``seed`` is None).  Returns the copies' seeds."""
        if seed is None:
            seed = int(np.random.randint(0, np.iinfo(np.uint32).max, dtype=np.uint32))
        self._copy_seeds = [int(seed) + c for c in range(self.num_copies)]
        self._seeds = [self._copy_seeds[i // self.slots_per_copy] for i in range(self.num_envs)]
        return list(self._copy_seeds)

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        for c, s in enumerate(self._copy_seeds):
            if s is not None:
                self._rngs[c] = seeding.np_random(s)[0]
        if any(self._options):
            raise ValueError("MultiArmVecEnv takes no reset options")
        self._copy_seeds = [None] * self.num_copies
        self._reset_seeds()
        self._reset_options()
        self.core.reset(np.arange(self.num_copies), self._rngs)
        self._return[:] = 0.0
        self._length[:] = 0
        self._started = True
        return self._slot_obs(self.core.observations())

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        C, n, M, k = self.num_copies, self.n_agents, self.max_joints, self.slots_per_copy
        a = np.asarray(self._actions, dtype=float)
        if a.shape != (self.num_envs,) + self.action_space.shape:
            raise ValueError(f"actions must have shape {(self.num_envs,) + self.action_space.shape}, got {a.shape}")
        result = self.core.step(a.reshape(C, n, M))
        self._return += result.reward
        self._length += 1
        done = result.terminated | result.truncated
        obs = self._slot_obs(self.core.observations())
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        ended = np.flatnonzero(done)
        if ended.size:
            for c in ended:
                final = self.core.infos(int(c))
                truncated = bool(result.truncated[c] and not result.terminated[c])
                for j in range(k):
                    i = c * k + j
                    infos[i]["terminal_observation"] = obs[i].copy()
                    infos[i]["TimeLimit.truncated"] = truncated
                    infos[i]["final_info"] = final
                first = infos[c * k]
                first["episode"] = {"r": float(self._return[c]), "l": int(self._length[c]),
                                    "t": round(time.time() - self._t0, 6)}
                first["is_success"] = bool(result.success[c])
            self.core.reset(ended, [self._rngs[c] for c in ended])
            self._return[ended] = 0.0
            self._length[ended] = 0
            obs = self._slot_obs(self.core.observations())
        rewards = np.repeat(result.reward, k).astype(np.float32)
        dones = np.repeat(done, k)
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.core.world.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        method = getattr(self, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        return [None for _ in range(self.num_envs)]

    # ------------------------------------------------------------------ helpers
    def _slot_obs(self, obs: np.ndarray) -> np.ndarray:
        """(C, n, D) -> (C n, D) or (C, n D), float32."""
        return obs.reshape(self.num_envs, -1).astype(np.float32, copy=False)

    def slot_copy(self, i: int) -> int:
        """The copy of slot ``i``."""
        return i // self.slots_per_copy

    def slot_agent(self, i: int) -> str | None:
        """The agent of slot ``i`` (None in team mode)."""
        return None if self.team else self.agents[i % self.n_agents]
