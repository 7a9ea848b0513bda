"""Small additions to SB3's algorithms for residual learning.

* :func:`init_residual`: make a fresh policy's deterministic action exactly zero (the
  expert, in residual mode) with a small exploration noise: the last layer of the actor
  (PPO's ``action_net``, SAC's ``actor.mu``) zeroed, and SAC's state-independent part of
  ``log_std`` set to ``log_std``.  PPO's ``log_std`` is the policy kwarg ``log_std_init``.
  SB3's default orthogonal init with gain 0.01 already gives means of order 0.01-0.05
  (``residual_init: ortho`` keeps it).
* :class:`VDSAC`: SAC whose warm-up (before ``learning_starts``) may sample the current
  policy instead of uniform random actions (``warmup_from_policy``), so a residual agent's
  first transitions are near the expert's and not random +-residual_scale torques.
"""

from __future__ import annotations

import torch as th
from stable_baselines3 import PPO, SAC


class VDSAC(SAC):
    """SAC with :attr:`warmup_from_policy` (saved with the model)."""

    warmup_from_policy: bool = False

    def _sample_action(self, learning_starts, action_noise=None, n_envs: int = 1):
        if self.warmup_from_policy:
            learning_starts = 0  # sample the policy from the first step (training still waits)
        return super()._sample_action(learning_starts, action_noise, n_envs)


def init_residual(model, mode: str = "zero", log_std: float | None = None) -> None:
    """Initialise ``model``'s actor for residual learning (see the module docstring).

    Args:
        mode: ``"zero"``: zero the actor's output layer; ``"ortho"``: keep SB3's init.
        log_std: SAC only: the initial log standard deviation (before tanh) of every action.
    """
    if mode not in ("zero", "ortho"):
        raise ValueError(f"residual_init must be 'zero' or 'ortho', got {mode!r}")
    with th.no_grad():
        if isinstance(model, PPO):
            if mode == "zero":
                model.policy.action_net.weight.zero_()
                model.policy.action_net.bias.zero_()
        elif isinstance(model, SAC):
            actor = model.policy.actor
            if mode == "zero":
                actor.mu.weight.zero_()
                actor.mu.bias.zero_()
            if log_std is not None and not getattr(actor, "use_sde", False):
                actor.log_std.weight.mul_(0.01)
                actor.log_std.bias.fill_(float(log_std))
        else:  # pragma: no cover - only the two algorithms are configured
            raise TypeError(f"no residual init for {type(model).__name__}")
    # the target networks of SAC hold copies of the critics only: nothing to sync
