"""The analytic expert: the paper's virtual-dynamics planner, acting from each agent's own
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

import numpy as np

from vd_env.env.core import observation_layout


class ExpertPolicy:
    """``policy(observation) -> action`` for one agent; see the module docstring.

    Args:
        max_joints: the task's ``M`` (the action size).
        action_mode: ``"residual"`` or ``"absolute"``.
    """

    def __init__(self, max_joints: int, action_mode: str = "residual"):
        if action_mode not in ("residual", "absolute"):
            raise ValueError(f"action_mode must be 'residual' or 'absolute', got {action_mode!r}")
        self.max_joints = int(max_joints)
        self.action_mode = action_mode
        start = 0
        for name, size, _ in observation_layout(self.max_joints):
            if name == "tau":
                self._tau = slice(start, start + size)
            if name == "active":
                self._active = slice(start, start + size)
            start += size
        self.obs_size = start

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """Action(s) for observation(s) of shape (..., obs_size)."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.shape[-1] != self.obs_size:
            raise ValueError(f"observation must have {self.obs_size} entries, got shape {obs.shape}")
        if self.action_mode == "residual":
            return np.zeros(obs.shape[:-1] + (self.max_joints,), dtype=np.float32)
        return (obs[..., self._tau] * obs[..., self._active]).astype(np.float32)

    def act(self, observations: dict) -> dict:
        """Actions for a PettingZoo observation dict, each agent from its own observation."""
        return {agent: self(obs) for agent, obs in observations.items()}
