"""The planner's own virtual dynamics as a world: exact, batched, no physics.

Each control period is ``substeps`` RK4 steps of the planner (:class:`~vd_env.planner.Planner`)
over all copies in one compiled call.  Nothing slips, nothing breaks: ``grasp_ok`` is always
True and ``grip_load`` zero.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from ..planner import Planner, PlannerState
from ..scenario import Scenario
from ..validation import MAX_PLANNER_SUBSTEPS, substeps
from .base import World

if TYPE_CHECKING:
    from ..planner.planner import Law


def substeps_for(control_period: float, step: float, *, step_name: str = "planner_dt",
                 limit: int = MAX_PLANNER_SUBSTEPS) -> int:
    """Number of ``step``-second steps (RK4 or physics) per control period: they must divide it
    exactly and be at most ``limit`` (:func:`vd_env.validation.substeps`)."""
    return substeps(control_period, step, step_name=step_name, limit=limit)


class VirtualWorld(World):
    """``B`` copies integrated by the planner.

    Args:
        scenario: the scenario.
        batch_size: number of copies.
        control_period: seconds per :meth:`step`.
        planner_dt: RK4 step; ``control_period`` must be a whole multiple of it.
        law: passed to :class:`~vd_env.planner.Planner`.
        num_threads: ceiling on the planner kernels' threads (:mod:`vd_env.threads`; None: the
            process-wide default).
    """

    name = "virtual"
    steps_in_kernel = True

    def __init__(self, scenario: Scenario, batch_size: int, control_period: float, *, planner_dt: float,
                 law: str = "paper", num_threads: int | None = None):
        super().__init__(scenario, batch_size, control_period)
        self.substeps = substeps_for(control_period, planner_dt)
        # law: a task's string; the Planner refuses one it does not know, naming the laws
        self.planner = Planner(scenario, law=cast("Law", law), dt=planner_dt, num_threads=num_threads)
        self.state: PlannerState = self.planner.initial_state(self.batch_size)
        self._torque = np.zeros_like(self.state.q)
        self._initial_mode = self.state.mode[0].copy()
        self._planner_torque = True

    def reset(self, index, *, task_pose, q, target, active, rng=None) -> None:
        index = np.asarray(index, dtype=np.int64)
        self.state.restart(index, task_pose=task_pose, q=q, target=target, active=active, mode=self._initial_mode)
        self._torque[index] = 0.0

    def step(self, torque, *, planner_torque: bool) -> None:
        self._torque = np.ascontiguousarray(torque, dtype=float)
        self._planner_torque = bool(planner_torque)
        self.planner.step(self.state, self.substeps, torque_extra=self._torque, planner_torque=self._planner_torque)

    def lock_joints(self, mask) -> None:
        self.planner.lock_joints(self.state, mask)

    def coupling(self) -> np.ndarray:
        return self.state.mode.copy()

    def release(self, mask) -> None:
        self.planner.release(self.state, mask)

    def approach(self, mask) -> None:
        self.planner.approach(self.state, mask)
