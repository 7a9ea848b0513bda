"""Gymnasium views of the multi-arm task: one agent controlling the whole team.

``gymnasium.make("vd_env/Carry-v1")`` gives :class:`MultiArmGymEnv`: the observation is every
arm's observation concatenated (agent order), ``(n (5 M + 21),)``; the action every arm's
action concatenated, ``Box(-1, 1, (n M,))``; the reward the team's shared reward.  Spaces,
reward, termination and truncation are those of :mod:`vd_env.env.parallel` (see its table).
On a task whose arms leave and join (``CarryHandover``, design doc §12) the arrays keep their
size: an absent (free) arm's block of the observation is zeros, every block ends with a
``present`` entry (1 coupled, 0 absent), its action is ignored, and ``info["coupled"]`` (n,)
says which arms hold the object.

``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")`` gives
:class:`MultiArmVectorEnv`: all ``N`` copies advance in one batched planner call.  It
autoresets in Gymnasium's default ``NEXT_STEP`` mode (declared in ``metadata``): the step
after an episode ends resets that copy, ignores its action, and returns its first
observation with reward 0.  ``reset(seed=s)`` seeds copy ``i`` with ``s + i``, exactly like
``SyncVectorEnv`` over ``N`` separate envs, which it matches step for step.

Misuse is refused with a message saying what to do: stepping :class:`MultiArmGymEnv` before
``reset()`` or after its episode ended (terminated or truncated), stepping the vector env
before ``reset()``, an action that is not a real-valued array of the action space's shape.
"""

from __future__ import annotations

import numbers

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..tasks import TaskSpec, make_task
from .core import MultiArmCore, action_array
from .view import RENDER_FPS, CopyView


def _spaces(core: MultiArmCore) -> tuple[gymnasium.spaces.Box, gymnasium.spaces.Box]:
    n, M, D = core.n_agents, core.max_joints, core.obs_size
    return (gymnasium.spaces.Box(-np.inf, np.inf, (n * D,), np.float32),
            gymnasium.spaces.Box(-1.0, 1.0, (n * M,), np.float32))


class MultiArmGymEnv(gymnasium.Env):
    """The whole team as one Gymnasium agent (see the module docstring)."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": RENDER_FPS}

    def __init__(self, task: str | TaskSpec = "Carry", world: str | None = None, render_mode: str | None = None,
                 max_cycles: int | None = None, action_mode: str = "residual", world_options: dict | None = None,
                 **overrides):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.task = make_task(task, max_cycles=max_cycles, **overrides)
        self.render_mode = render_mode
        self.core = MultiArmCore(self.task, 1, world=world, action_mode=action_mode, world_options=world_options)
        self.observation_space, self.action_space = _spaces(self.core)
        self.agents = list(self.core.agents)
        self._view = CopyView(self.core, render_mode)
        self._state = "unreset"  # "running" after reset(), "ended" once terminated or truncated

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._state = "running"
        self.core.reset(np.array([0]), [self.np_random])
        self._view.restart()
        if self.render_mode == "human":
            self.render()
        return self.core.observations()[0].reshape(-1), self._info(np.zeros(self.core.n_agents, dtype=np.int64))

    def step(self, action):
        if self._state != "running":
            raise RuntimeError("step() called before reset(); call reset() first" if self._state == "unreset" else
                               "step() called after the episode ended (terminated or truncated); call reset() "
                               "to start a new one")
        a = action_array(action, "action (every arm's joints, in agent order)",
                         (self.core.n_agents * self.core.max_joints,))
        result = self.core.step(a.reshape(1, self.core.n_agents, self.core.max_joints))
        if result.terminated[0] or result.truncated[0]:
            self._state = "ended"
        self._view.record()
        if self.render_mode == "human":
            self.render()
        return (self.core.observations()[0].reshape(-1), float(result.reward[0]), bool(result.terminated[0]),
                bool(result.truncated[0]), self._info(result.clipped[0]))

    def _info(self, clipped) -> dict:
        info = self.core.infos(0)
        info["clipped"] = int(np.sum(clipped))
        return info

    def render(self):
        return self._view.render()

    def close(self):
        self._view.close()
        self.core.world.close()


def _seed_value(s) -> int:
    if isinstance(s, (bool, np.bool_)) or not isinstance(s, numbers.Integral):
        raise TypeError(f"each seed must be an int or None, got {type(s).__name__} {s!r}")
    return int(s)


class MultiArmVectorEnv(VectorEnv):
    """``num_envs`` copies stepped in one batched call (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, task: str | TaskSpec = "Carry", world: str | None = None,
                 render_mode: str | None = None, max_cycles: int | None = None, action_mode: str = "residual",
                 world_options: dict | None = None, max_episode_steps: int | None = None, **overrides):
        if isinstance(num_envs, (bool, np.bool_)) or not isinstance(num_envs, numbers.Integral):
            raise TypeError(f"num_envs must be a whole number of copies (an int), "
                            f"got {type(num_envs).__name__} {num_envs!r}")
        if int(num_envs) < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if max_episode_steps is not None and max_cycles is None:
            max_cycles = max_episode_steps  # gymnasium.make_vec passes the spec's limit this way
        self.task = make_task(task, max_cycles=max_cycles, **overrides)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.core: MultiArmCore = MultiArmCore(self.task, self.num_envs, world=world, action_mode=action_mode,
                                               world_options=world_options)
        self.single_observation_space, self.single_action_space = _spaces(self.core)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        self._needs_reset: np.ndarray = np.zeros(self.num_envs, dtype=bool)
        self._view: CopyView = CopyView(self.core, render_mode)
        self._started: bool = False

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        seeds: list[int | None]
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, numbers.Integral) and not isinstance(seed, (bool, np.bool_)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        elif isinstance(seed, (list, tuple, np.ndarray)):
            seeds = [None if s is None else _seed_value(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list must have {self.num_envs} entries, got {len(seeds)}")
        else:
            raise TypeError(f"seed must be None, an int or a list of {self.num_envs} ints (or None), "
                            f"got {type(seed).__name__}")
        for i, s in enumerate(seeds):
            if s is not None or not self._started:
                self._rngs[i] = seeding.np_random(s)[0]
        self._started = True
        self.core.reset(np.arange(self.num_envs), self._rngs)
        self._needs_reset[:] = False
        clipped = np.zeros((self.num_envs, self.core.n_agents), dtype=np.int64)
        return self._obs(), self._infos(clipped)

    def step(self, actions):
        if not self._started:
            raise RuntimeError("step() called before reset(); call reset() first")
        B, n, M = self.num_envs, self.core.n_agents, self.core.max_joints
        a = action_array(actions, "actions (copies, every arm's joints)", (B, n * M))
        a = a.reshape(B, n, M).copy()
        resetting = np.flatnonzero(self._needs_reset)
        a[resetting] = 0.0  # ignored: those copies restart instead of stepping
        result = self.core.step(a)
        reward, terminated, truncated = result.reward.copy(), result.terminated.copy(), result.truncated.copy()
        if resetting.size:
            self.core.reset(resetting, [self._rngs[i] for i in resetting])
            reward[resetting] = 0.0
            terminated[resetting] = False
            truncated[resetting] = False
            result.clipped[resetting] = 0
        self._needs_reset = terminated | truncated
        return self._obs(), reward, terminated, truncated, self._infos(result.clipped)

    def _obs(self) -> np.ndarray:
        return self.core.observations().reshape(self.num_envs, -1)

    def _infos(self, clipped) -> dict:
        values = {**self.core.info_arrays(), "clipped": np.asarray(clipped).sum(axis=1)}
        mask = np.ones(self.num_envs, dtype=bool)
        infos = {}
        for key, value in values.items():
            infos[key] = value
            infos["_" + key] = mask
        return infos

    def render(self):
        """An ``rgb_array`` frame of copy 0 (its trail is not recorded)."""
        if self.render_mode != "rgb_array":
            gymnasium.logger.warn("render() needs render_mode='rgb_array'")
            return None
        self._view.restart()
        return self._view.render()

    def close_extras(self, **kwargs):
        self._view.close()
        self.core.world.close()
