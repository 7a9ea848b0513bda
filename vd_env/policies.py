"""The policy protocol, and the built-in policies: the analytic expert, zero and random.

Every policy the tools take (a built-in, an SB3 zip: :class:`~vd_env.policy_files.SB3AgentPolicy`,
an exported actor: :class:`~vd_env.policy_files.MLPPolicy`) is an :class:`AgentPolicy`: called
with one agent's observation array it returns that agent's action, called with a PettingZoo
observation dict (``{agent: observation}``) it returns the action dict, each agent acting from
its own observation.  ``python -m baselines.evaluation``, ``vd-env render`` and the benchmark
take any of them by ``--policy`` (a built-in's name or the file's path).

The expert is the paper's virtual-dynamics planner, acting from each agent's own
observation.

Tsuji et al.'s method is decentralised: arm i's torque ``tau^i`` (eq. 22) uses only its own
joints and the shared task point through ``lambda^i``.  The environment puts ``tau^i`` in
every agent's observation, so the expert needs nothing else:

* residual mode: the residual is zero (the env adds ``tau^i`` itself);
* absolute mode: the action is the ``tau`` block of the observation, which the env scales by
  ``1 / absolute_scale``, so ``a = tau^i / absolute_scale`` reproduces the planner's torque
  (held over the control period, so slightly different from residual mode's continuously
  re-evaluated ``tau^i``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping

import numpy as np

from .env.core import ACTION_MODES
from .env.layout import observation_layout, observation_size


class AgentPolicy(ABC):
    """A policy for every agent of a task: :meth:`action` maps one agent's observation (or a
    stack of them, ``(..., obs_size)``) to its action; calling the policy with a PettingZoo
    observation dict maps each agent's observation to its action (:meth:`act`)."""

    #: the action mode the policy acts in (``"residual"``/``"absolute"``), None if either
    action_mode: str | None = None

    @abstractmethod
    def action(self, observation: np.ndarray) -> np.ndarray:
        """Action(s) for one agent's observation(s) ``(..., obs_size)``."""

    def act(self, observations: Mapping) -> dict:
        """Actions for a PettingZoo observation dict, each agent from its own observation."""
        return {agent: self.action(obs) for agent, obs in observations.items()}

    def __call__(self, observation):
        """:meth:`act` for an observation dict, :meth:`action` for an array."""
        if isinstance(observation, Mapping):
            return self.act(observation)
        return self.action(observation)


#: What the tools accept as a policy: an :class:`AgentPolicy`, or any callable from the
#: observation dict to the action dict (PettingZoo parallel form).
Policy = AgentPolicy | Callable[[dict], dict]
#: The built-in policies :func:`make_policy` knows.
POLICIES = ("expert", "zero", "random")
#: What each built-in means unless an action mode is asked for, in every tool (evaluation,
#: ``vd-env render``, the benchmark table): ``zero`` and ``random`` are torques (absolute mode:
#: no torque at all, a uniform random one), the expert acts in residual mode (its residual is
#: zero and the env adds the planner's ``tau^i``). In residual mode ``zero`` *is* the expert.
DEFAULT_MODES = {"expert": "residual", "zero": "absolute", "random": "absolute"}


def choose_action_mode(policy: str, requested: str | None = None, model_mode: str | None = None) -> str:
    """The action mode a policy runs in: a model's own (``model_mode``; a different
    ``requested`` is refused), else ``requested``, else the built-in's :data:`DEFAULT_MODES`."""
    if requested is not None and requested not in ACTION_MODES:
        raise ValueError(f"action mode must be one of {ACTION_MODES}, got {requested!r}")
    if model_mode is not None:
        if requested is not None and requested != model_mode:
            raise ValueError(f"{policy} was trained in {model_mode} mode; it cannot act in {requested} mode "
                             f"(drop the action mode or ask for {model_mode})")
        return model_mode
    if requested is not None:
        return requested
    return DEFAULT_MODES.get(policy, "residual")


class ExpertPolicy(AgentPolicy):
    """The paper's planner for every agent; see the module docstring.

    It reads only the observation's ``tau`` and ``active`` blocks, which lead it, so the blocks
    some tasks append (``other_arms``, ``present``) need not be known: by default it takes any
    observation of the layout for ``max_joints`` with or without them, and ``presence`` /
    ``other_arms`` given pin the size exactly (:func:`make_policy` pins the env's).

    Args:
        max_joints: the task's ``M`` (the action size).
        action_mode: ``"residual"`` or ``"absolute"``.
        presence: the observations end with the presence flag of a task whose arms leave and
            join (``env.core.has_presence``; design doc §12); ``None``: either.
        other_arms: the other arms the observation's ``other_arms`` block holds
            (``env.core.other_arms``; 0 without it); ``None``: any number.
    """

    def __init__(self, max_joints: int, action_mode: str = "residual", presence: bool | None = None,
                 other_arms: int | None = None):
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        self.max_joints = int(max_joints)
        self.action_mode = action_mode
        self.presence = presence
        self.other_arms = other_arms
        start = 0
        for name, size, _ in observation_layout(self.max_joints, bool(presence), other_arms or 0):
            if name == "tau":
                self._tau = slice(start, start + size)
            if name == "active":
                self._active = slice(start, start + size)
            start += size
        self.obs_size = start  # the size with the blocks given (the smallest one when unpinned)

    def _accepts(self, size: int) -> bool:
        """Whether an observation of ``size`` entries has this expert's layout."""
        extra = size - observation_size(self.max_joints, False, 0)
        per_arm = 2 * self.max_joints  # one other arm's block
        for flag in ((0, 1) if self.presence is None else (int(self.presence),)):
            rest = extra - flag
            if rest >= 0 and (rest % per_arm == 0 if self.other_arms is None else rest == per_arm * self.other_arms):
                return True
        return False

    def _sizes(self) -> str:
        """The sizes :meth:`_accepts` takes, in words (for the error)."""
        if self.presence is not None and self.other_arms is not None:
            return str(self.obs_size)
        base = observation_size(self.max_joints, False, 0) + int(bool(self.presence))
        tail = "" if self.presence is not None else " (plus 1 with the presence flag)"
        if self.other_arms is not None:
            return f"{base + 2 * self.max_joints * self.other_arms}{tail}"
        return f"{base} + {2 * self.max_joints} per other arm observed{tail}"

    def action(self, observation: np.ndarray) -> np.ndarray:
        """Action(s) for observation(s) of shape (..., obs_size)."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.ndim == 0 or not self._accepts(obs.shape[-1]):
            raise ValueError(f"observation must have {self._sizes()} entries, got shape {obs.shape}")
        if self.action_mode == "residual":
            return np.zeros(obs.shape[:-1] + (self.max_joints,), dtype=np.float32)
        return (obs[..., self._tau] * obs[..., self._active]).astype(np.float32)



class ZeroPolicy(AgentPolicy):
    """All-zero actions: the expert in residual mode, no torque at all in absolute mode."""

    def __init__(self, max_joints: int):
        self.max_joints = int(max_joints)

    def action(self, observation: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(observation)[:-1] + (self.max_joints,), dtype=np.float32)


class RandomPolicy(AgentPolicy):
    """Uniform actions on [-1, 1], drawn from its own generator (seeded)."""

    def __init__(self, max_joints: int, seed: int = 0):
        self.max_joints = int(max_joints)
        self.rng = np.random.default_rng(seed)

    def action(self, observation: np.ndarray) -> np.ndarray:
        shape = np.shape(observation)[:-1] + (self.max_joints,)
        return self.rng.uniform(-1.0, 1.0, shape).astype(np.float32)


def make_policy(name: str, env, *, seed: int = 0) -> AgentPolicy:
    """A built-in policy for a parallel env: ``expert`` (the paper's planner), ``zero``
    (all-zero actions: the expert in residual mode, no torque in absolute mode) or ``random``
    (uniform, seeded)."""
    M = env.core.max_joints
    if name == "expert":
        return ExpertPolicy(M, env.core.action_mode, env.core.has_presence, env.core.other_arms)
    if name == "zero":
        return ZeroPolicy(M)
    if name == "random":
        return RandomPolicy(M, seed)
    raise ValueError(f"unknown policy {name!r}; built-in policies: {', '.join(POLICIES)}")
