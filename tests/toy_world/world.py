"""The planner's virtual dynamics at a finer step than the task's, stepped from Python."""

from __future__ import annotations

import numpy as np

from vd_env.planner import Planner, PlannerState
from vd_env.scenario import Scenario
from vd_env.worlds import World, substeps_for


class FineStepWorld(World):
    """``B`` copies integrated by the planner at ``planner_dt / refine``: the virtual world's
    trajectories to RK4's accuracy, but a world the environment steps between its compiled act
    and finish (:attr:`World.steps_in_kernel` False), like any world with its own physics."""

    name = "fine_step"

    @classmethod
    def check_task(cls, task, *, own: bool) -> None:
        if own and task.handover is not None:
            raise ValueError("handover: the fine_step world has no arms that leave and join")

    def __init__(self, scenario: Scenario, batch_size: int, control_period: float, *, planner_dt: float,
                 law: str = "paper", refine: int = 2):
        super().__init__(scenario, batch_size, control_period)
        self.planner = Planner(scenario, law=law, dt=planner_dt / refine)
        self.substeps = substeps_for(control_period, planner_dt / refine)
        self.state: PlannerState = self.planner.initial_state(self.batch_size)
        self._initial_mode = self.state.mode[0].copy()

    def reset(self, index, *, task_pose, q, target, active, rng=None) -> None:
        self.state.restart(np.asarray(index, dtype=np.int64), task_pose=task_pose, q=q, target=target,
                           active=active, mode=self._initial_mode)

    def step(self, torque, *, planner_torque: bool) -> None:
        self.planner.step(self.state, self.substeps, torque_extra=np.ascontiguousarray(torque, dtype=float),
                          planner_torque=planner_torque)

    def lock_joints(self, mask) -> None:
        self.planner.lock_joints(self.state, mask)
