"""The AEC (agent-by-agent) view of the parallel env, for AEC-only tools.

PettingZoo's ``parallel_to_aec_wrapper`` turns the parallel env into turns; on misuse it
fails deep inside (``AttributeError: ... no attribute 'terminations'`` before ``reset``, a bare
``KeyError: 'arm_2'`` after the end, ``AssertionError`` for an action given to a finished
agent). These subclasses refuse the same misuse with the parallel env's own clear errors,
and forward ``max_cycles`` so that it means the same on every view.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from .parallel import MultiArmParallelEnv

BEFORE_RESET = "{what}() called before reset(); call reset() first"
AFTER_END = "step() called on a finished episode; call reset() first"


class _MaxCycles:
    """``max_cycles`` of the wrapped env, the same on every view."""

    #: the wrapped env (the PettingZoo wrapper this is mixed into sets it)
    env: Any

    @property
    def max_cycles(self) -> int:
        """Steps (full rounds of turns) before truncation; setting it takes effect at once."""
        return self.env.max_cycles

    @max_cycles.setter
    def max_cycles(self, value: int) -> None:
        self.env.max_cycles = value


class MultiArmAECEnv(_MaxCycles, parallel_to_aec_wrapper):
    """:class:`~vd_env.env.parallel.MultiArmParallelEnv` as turns (PettingZoo's ``raw_env``)."""

    def __init__(self, parallel: MultiArmParallelEnv):
        super().__init__(parallel)
        self._has_reset = False

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        super().reset(seed=seed, options=options)
        self._has_reset = True

    def step(self, action: Any) -> None:
        if not self._has_reset:
            raise RuntimeError(BEFORE_RESET.format(what="step"))
        if not self.agents:
            raise RuntimeError(AFTER_END)
        agent = self.agent_selection
        if (self.terminations[agent] or self.truncations[agent]) and action is not None:
            raise ValueError(f"agent {agent!r} is done (terminated or truncated): its turn takes None, "
                             f"got {type(action).__name__}")
        super().step(action)

    def observe(self, agent: str):
        if not self._has_reset:
            raise RuntimeError(BEFORE_RESET.format(what="observe"))
        if agent not in self._observations:
            raise KeyError(f"no observation of agent {agent!r}; agents now: {self.agents}")
        return super().observe(agent)

    def last(self, observe: bool = True):
        if not self._has_reset:
            raise RuntimeError(BEFORE_RESET.format(what="last"))
        if not self.agents:
            raise RuntimeError("last() called on a finished episode (no agent left); call reset() first")
        return super().last(observe)


class OrderEnforcingAECEnv(_MaxCycles, OrderEnforcingWrapper):
    """PettingZoo's order-enforcing wrapper around :class:`MultiArmAECEnv`, with the parallel
    env's errors (``RuntimeError``) in place of its assertions and a step after the end refused
    rather than warned about."""

    def step(self, action: Any) -> None:
        if not self._has_reset:
            raise RuntimeError(BEFORE_RESET.format(what="step"))
        if not self.agents:
            raise RuntimeError(AFTER_END)
        super().step(action)

    def observe(self, agent: str):
        if not self._has_reset:
            raise RuntimeError(BEFORE_RESET.format(what="observe"))
        return super().observe(agent)

    def state(self):
        if not self._has_reset:
            raise RuntimeError(BEFORE_RESET.format(what="state"))
        return super().state()

    def render(self):
        if not self._has_reset:
            raise RuntimeError(BEFORE_RESET.format(what="render"))
        return super().render()
