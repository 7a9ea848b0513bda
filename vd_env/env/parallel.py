"""Cooperative multi-arm carrying as a PettingZoo parallel environment: every arm an agent.

The arms hold one object and must bring it to a target pose.  Each arm's virtual joint torque
is the planner's ``tau^i`` (Tsuji et al., eq. 22) plus the agent's residual, so the zero
action *is* the paper's decentralised expert; learning has to beat it.

    from vd_env import multi_arm_v0
    env = multi_arm_v0.parallel_env(task="Carry")
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

+----------------------+-------------------------------------------------------------------+
| Agents               | ``arm_0 ... arm_{n-1}`` (3 for the paper's tasks)                 |
| Action space         | ``Box(-1, 1, (M,), float32)`` per agent, M = the task's most      |
|                      | joints; entries past an arm's joints, and locked joints, ignored  |
| Observation space    | ``Box(-inf, inf, (5 M + 21,), float32)`` per agent (table below;  |
|                      | more on tasks with ``avoidance`` or a handover)                   |
| State space          | the agents' observations concatenated, ``(n (5 M + 21),)``        |
| Reward               | shared: progress in pose error, success bonus, effort penalty     |
| Termination          | success held for ``hold_time``, or failure (physics: grasp broke) |
|                      | (with ``arrival_window``: a hold that begins inside the window)   |
| Truncation           | ``max_cycles`` steps (default 300 = 15 s)                          |
+----------------------+-------------------------------------------------------------------+

**Actions.** ``action_mode="residual"`` (default): joint torque ``tau^i + residual_scale * a``
(``residual_scale`` 10 N m by default); ``"absolute"``: ``absolute_scale * a`` alone (50 N m).
Actions are clipped to [-1, 1]; ``infos[agent]["clipped"]`` counts the clipped entries of that
step.  NaN or inf raises ``ValueError`` naming the agent.  The torque is held over the control
period (0.05 s, one RK4 step of the planner by default).

**Observation** of agent i (all from its own arm plus the shared task point; float32):

+-----------------+-------+--------------------------------------------------------------+
| block           | size  | content                                                      |
+=================+=======+==============================================================+
| sin_q, cos_q    | M, M  | joint angles (0 at padding)                                  |
| qd              | M     | joint velocities / 2 rad/s                                   |
| active          | M     | 1 free joint, 0 locked joint or padding                      |
| tau             | M     | planner torque ``tau^i`` / ``absolute_scale`` (so the         |
|                 |       | absolute-mode expert's action is this block)                 |
| end_offset      | 3     | end point - task point: x, y / 0.5 m, angle / pi             |
| pose_error      | 3     | target - task point: x, y / 0.2 m, angle (wrapped) / pi      |
| task_velocity   | 3     | x, y / 0.2 m/s, angle / 0.5 rad/s                            |
| lambda          | 3     | ``lambda^i`` (force x, y, moment) / 50                       |
| base_offset     | 2     | arm base - task point / 1 m                                  |
| obstacle        | 3     | obstacle centre - task point / 0.5 m, and 1 if there is one  |
| contact         | 4     | one-hot: rigid, point, relative, friction                    |
| other_arms      | 2M    | only with the scenario's ``avoidance`` (CarryObstacle-v2,    |
|                 | (n-1) | Carry-v3): every other arm's M joint positions after its     |
|                 |       | base (the last its end point) - task point / 0.5 m, 0 at     |
|                 |       | padding                                                      |
+-----------------+-------+--------------------------------------------------------------+

**Reward** (shared by all agents): with ``e = |p* - p| / 0.1 m + |phi* - phi| / 0.5 rad``,
``r = 10 (e_prev - e) - 0.01 mean_active(a^2) + 10 [success] - 10 [failure]``, and from v1
``- 10 (e_0 - e) [failure]``: a failed episode gives back its progress.
**Success**: position error < 1 cm and orientation error < 0.03 rad for 0.5 s.  A task with
``success.arrival_window: [t_lo, t_hi]`` (s) counts a hold only if it *begins* inside the window:
arriving early or late is not success (``CarryOnTime``: the planner's arrival time T = 3 s,
design doc §11, fixed per task so it needs no observation; 5 mm, 0.01 rad, window [2, 3.25] s).

**Infos.** ``infos[agent]`` has the same keys, types and shapes at every step, reset included
(what tensor libraries such as TorchRL need): numbers, never None or lists.
Shared by every agent: ``position_error``, ``orientation_error``, ``constraint_error``,
``energy`` (float: the planner's ``H``, eq. 28, without the avoidance potential ``U`` that
:meth:`~vd_env.planner.Planner.diagnostics` adds), ``success``, ``failed``, ``chain_broken``, ``overspeed``,
``joint_failed``, ``object_lost`` (bool), ``steps`` (int), ``time_to_target`` (float,
seconds; ``inf`` until success: not NaN, which Gymnasium's ``check_env`` and PettingZoo's seed
tests would never find equal to itself), ``min_clearance`` (float, m: the smallest clearance
since reset between the obstacles and the box or any link, and between links of different arms;
``inf`` while there is nothing to measure; design doc §13).  The agent's own: ``grasp_ok`` (bool, False once
its grasp broke or slipped off), ``coupled`` (bool, the arm holds the object: False for a
free arm of a task whose arms leave and join), ``clipped`` (int, action entries clipped this step).  Grasp
events are flags *on the step they happen*: ``grasp_broke`` and ``grasp_slipped`` (the agent's own grasp) and
``object_lost`` (the object left every arm's reach) are True only on that step; the full
log, with substep times, is ``env.core.world.events[0]``.  The Gymnasium env gives the same
keys with per-arm entries as bool arrays ``(n,)`` and ``clipped`` summed; the vector env
arrays with the copies first.

**Arms that leave and join** (``CarryHandover``, design doc §12): ``agents`` are the arms
currently coupled, ``possible_agents`` all of them.  An arm that joins is in ``agents`` and
in every returned dict from the step it joins (it acts from the next step); an arm that
leaves is in that step's dicts with its termination True and never comes back.  A free arm
moves under its own virtual dynamics (no actions, no observation returned; an action given
for it is ignored).  On such tasks every observation ends with a ``present`` entry (1), and
the global state and the Gymnasium team view hold zeros for absent arms.

Every weight, tolerance and scale is a task field (``configs/tasks/*.yaml``) and can be
overridden by keyword, e.g. ``parallel_env(task="Carry", max_cycles=100, residual_scale=5)``.

**Arguments** of :func:`parallel_env` (the Gymnasium view takes the same):

+------------------+-------------------------------------------------------------------+
| ``task``         | a shipped task's name (``"Carry"``, see ``vd_env.tasks.TASK_NAMES``),|
|                  | a path to your own task YAML, or a ``TaskSpec``                    |
| ``world``        | ``"virtual"`` (the planner's dynamics) or ``"pymunk"`` (contact    |
|                  | physics); default the task's own                                  |
| ``action_mode``  | ``"residual"`` (default; zero is the expert) or ``"absolute"``     |
| ``render_mode``  | ``None``, ``"rgb_array"`` or ``"human"`` (needs the ``render`` extra)|
| ``max_cycles``   | steps before truncation (default the task's, 300); also a         |
|                  | property: setting ``env.max_cycles`` takes effect at once          |
| ``world_options``| extra keywords of the world class                                 |
| ``**overrides``  | any task field by name: ``residual_scale=5``, ``hold_time=1`` ...  |
+------------------+-------------------------------------------------------------------+

**Version History** (``version=`` or the id's ``-vN``; a task by name is the latest)

* v3: the expert of ``Carry``, ``CarryJointFailure``, ``CarryLockedJoint`` and ``CarryOnTime``
  keeps the arms apart (``avoidance`` with the arms' potential, range
  0.16 m, gain 1000, in each holding arm's self-motion, design doc eqs. 13.7 and 13.14, paid
  for by an energy tank, eqs. 13.15-13.18, so that ``H + U + T`` never rises): v2's
  pymunk failures on Carry were two arms' links crossing (the six traced); Carry 96-100% in pymunk against
  92-96%, 100% in the virtual world; its observation gains the ``other_arms`` block.  ``CarryOnTime``'s
  arrival feed-forward acts through the arms' torques (``arrival_feedforward="arms"``, design doc §11): in
  v2 it pushed the box itself, and the zero action in absolute mode arrived on time.  Every other task's v3
  is its v2 (a version keeps the earlier ones' changes).
* v2: ``CarryObstacle`` draws only posts the arms can go around (``obstacle_passable``: no loop
  of two arms must pass the post to reach the planned target posture, design doc eq. 13.13;
  v1's post had to be passed through in 98 of the table's 100 episodes) and its expert sees the
  post and the other arms (``avoidance``, design doc §13): 85% in pymunk against v1's 1%; its
  observation gains the ``other_arms`` block (what the planner's between-arms term reads).
  ``CarryFourArm`` starts arms 2 and 3 apart (``scenario="four_arm_apart"``; v1's links
  overlapped at reset in pymunk): 95% in pymunk against 50%.  Every other task's v2 is its v1.
* v1: a failed episode refunds its progress reward (``failure_refund=1``): on CarryPhysics a
  policy that pushed hard and tore a grasp kept +23 to +31 per episode under v0, a local
  optimum PPO from scratch fell into; now failing returns ``-failure_penalty`` minus effort.
* v0: the first release.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from ..tasks import TaskSpec, make_task
from .core import MultiArmCore, action_array
from .view import RENDER_FPS, CopyView


class MultiArmParallelEnv(ParallelEnv):
    """See the module docstring."""

    metadata: dict[str, Any] = {"name": "multi_arm_v0", "render_modes": ["human", "rgb_array"],
                                "render_fps": RENDER_FPS, "is_parallelizable": True}

    def __init__(self, task: str | TaskSpec = "Carry", world: str | None = None, render_mode: str | None = None,
                 max_cycles: int | None = None, action_mode: str = "residual", world_options: dict | None = None,
                 **overrides):
        spec = make_task(task, max_cycles=max_cycles, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.task = spec
        self.render_mode = render_mode
        self.core = MultiArmCore(spec, 1, world=world, action_mode=action_mode, world_options=world_options)
        self.possible_agents = list(self.core.agents)
        self.agents: list[str] = []
        M, D, n = self.core.max_joints, self.core.obs_size, self.core.n_agents
        self._action_space = gymnasium.spaces.Box(-1.0, 1.0, (M,), np.float32)
        self._observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (D,), np.float32)
        self.state_space = gymnasium.spaces.Box(-np.inf, np.inf, (n * D,), np.float32)
        self.observation_spaces = {a: self._observation_space for a in self.possible_agents}
        self.action_spaces = {a: self._action_space for a in self.possible_agents}
        # drawn at the first reset, not here: copies of a fresh env (SuperSuit, AsyncVectorEnv
        # and Ray pickle it before any reset) then draw different episodes, like Gymnasium envs
        self.np_random: np.random.Generator | None = None
        self._view = CopyView(self.core, render_mode)
        self._obs: np.ndarray | None = None  # the agents' observations (n, D) since the last reset or step

    @property
    def max_cycles(self) -> int:
        """Steps before truncation (the task's ``timing.max_cycles``).  Setting it takes
        effect at once, in the running episode too."""
        return self.task.timing.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"max_cycles must be a whole number of steps, at least 1, got {value!r}")
        self.task = self.task.with_overrides(max_cycles=int(value))
        self.core.task = self.task

    # every call returns the one space object built in __init__ (PettingZoo's API test asks for
    # the same object each time; its examples cache the method, which would keep every env alive)
    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        return self._observation_space

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        return self._action_space

    # ------------------------------------------------------------------ API
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None or self.np_random is None:
            self.np_random, _ = seeding.np_random(seed)
        self.core.reset(np.array([0]), [self.np_random])
        self.agents = self._coupled_agents()
        self._view.restart()
        self._obs = self.core.observations()[0]
        infos = self._infos(np.zeros(self.core.n_agents, dtype=np.int64))
        if self.render_mode == "human":
            self.render()
        return self._observation_dict(), infos

    def step(self, actions: dict):
        if self._obs is None:
            raise RuntimeError("step() called before reset(); call reset() first")
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict mapping each agent ({', '.join(self.agents)}) to its action, "
                            f"a float array of shape ({self.core.max_joints},); got a {type(actions).__name__}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise KeyError(f"no action for agent(s) {missing}; every live agent must act each step")
        unknown = [a for a in actions if a not in self.possible_agents]
        if unknown:
            raise KeyError(f"unknown agent(s) {unknown}; agents are {self.possible_agents}")
        M = self.core.max_joints
        batch = np.zeros((1, self.core.n_agents, M))
        live = self.agents
        for i, agent in enumerate(self.possible_agents):
            if agent in live:  # an absent arm's action, if given, is ignored (design doc §12)
                # NaN / inf is refused, naming the agent, by the core's step
                value = actions[agent]
                if type(value) is np.ndarray and value.shape == (M,) and value.dtype.kind == "f":
                    batch[0, i] = value  # what action_array would accept as it is (the common case)
                else:
                    batch[0, i] = action_array(value, f"action of agent {agent!r}", (M,))
        result = self.core.step(batch)
        self._obs = self.core.observations()[0]
        self._view.record()
        reward = float(result.reward[0])
        term, trunc = bool(result.terminated[0]), bool(result.truncated[0])
        # arms that leave and join: a leaving agent is in this step's dicts, terminated; a joining
        # one appears in them (and in self.agents) and acts from the next step
        now = self._coupled_agents()
        keys = [a for a in self.possible_agents if a in self.agents or a in now]
        obs = self._observation_dict(keys)
        rewards = {a: reward for a in keys}
        terminations = {a: term or a not in now for a in keys}
        truncations = {a: trunc for a in keys}
        infos = self._infos(result.clipped[0], keys)
        self.agents = [] if term or trunc else now
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """The global state: every agent's observation, concatenated in agent order."""
        if self._obs is None:
            raise RuntimeError("call reset() before state()")
        return self._obs.reshape(-1).copy()

    def render(self):
        return self._view.render()

    def close(self):
        self._view.close()
        self.core.world.close()

    # ------------------------------------------------------------------ helpers
    def _coupled_agents(self) -> list[str]:
        """The agents now: the arms currently coupled (all of them unless arms leave and join)."""
        return [a for i, a in enumerate(self.possible_agents) if self.core.coupled[0, i]]

    def _observation_dict(self, keys=None) -> dict:
        keys = self.agents if keys is None else keys
        obs = self._obs
        assert obs is not None  # set by reset() and step() before they call this
        return {a: obs[i].copy() for i, a in enumerate(self.possible_agents) if a in keys}

    def _infos(self, clipped, keys=None) -> dict:
        keys = self.agents if keys is None else keys
        per_agent = self.core.agent_infos(0, clipped)
        return {a: per_agent[i] for i, a in enumerate(self.possible_agents) if a in keys}


def parallel_env(task: str | TaskSpec = "Carry", world: str | None = None, render_mode: str | None = None,
                 max_cycles: int | None = None, action_mode: str = "residual", **overrides) -> MultiArmParallelEnv:
    """The parallel env (see the module docstring); ``overrides`` are task fields."""
    return MultiArmParallelEnv(task=task, world=world, render_mode=render_mode, max_cycles=max_cycles,
                               action_mode=action_mode, **overrides)


def raw_env(**kwargs):
    """The AEC env, unwrapped (PettingZoo's ``raw_env`` convention): the parallel env turned
    into agent-by-agent turns (:class:`~vd_env.env.aec.MultiArmAECEnv`)."""
    from .aec import MultiArmAECEnv

    return MultiArmAECEnv(parallel_env(**kwargs))


def env(**kwargs):
    """The AEC env for AEC-only tools: :func:`raw_env` in PettingZoo's order-enforcing
    wrapper (what ``parallel_to_aec`` gives), with the parallel env's errors on misuse."""
    from .aec import OrderEnforcingAECEnv

    return OrderEnforcingAECEnv(raw_env(**kwargs))
