"""The interface every world of the environment implements (batched, batch dimension first).

A *world* owns ``B`` independent copies of one scenario and advances them by one control
period at a time.  The environment (:mod:`vd_env.env`) only talks to this interface, so the
planner's own virtual dynamics (:class:`~vd_env.worlds.virtual.VirtualWorld`) and pymunk
contact physics (:class:`~vd_env.worlds.pymunk.PymunkWorld`) are interchangeable.

Optional features (obstacles, external pushes, grasp events, contact points, physical grasp
types) are declared here with defaults that mean "this world has none", so the environment
never probes a world with ``hasattr``.

Torque convention (both worlds): the environment passes a joint torque ``u`` per copy, arm
and joint, and a flag ``planner_torque``.  With ``planner_torque=True`` (residual mode) the
virtual joint torque is ``tau^i + u`` (``tau^i`` of eq. 22, re-evaluated by the world as it
integrates); with ``False`` (absolute mode) it is ``u`` alone.  ``u`` is held constant over
the control period.  Locked joints and padding ignore it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..scenario import Scenario


@dataclass
class WorldSnapshot:
    """What the environment may observe of every copy, batch dimension first (float64).

    Attributes:
        t: time since the episode began (B,).
        task_pose, task_vel: the task point's pose ``oX^c`` and velocity (B, 3); in a physics
            world, the measured object pose.
        target: the target pose of each copy (B, 3).
        q, qd: joint angles and velocities (B, n, M), zero at padding.
        active: 1 for a free joint, 0 for a locked joint or padding (B, n, M).
        lam: each arm's ``lambda^i`` (B, n, 3) at the current state.
        tau: each arm's planner torque ``tau^i`` (eq. 22) at the current state (B, n, M).
        end_pose: each end point's world pose (B, n, 3).
        pose_error: ``target - task_pose``, angle wrapped (B, 3).
        constraint_error: closed-chain error (m) (B,).
        energy: the planner's energy function (B,).
        grasp_ok: False once an arm's grasp has broken or slipped off (B, n).
        grip_load: load on each grasp as a fraction of its strength (B, n); 0 in the virtual world.
        failed: the copy has failed (a grasp broke, the object was dropped) (B,).
    """

    t: np.ndarray
    task_pose: np.ndarray
    task_vel: np.ndarray
    target: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    active: np.ndarray
    lam: np.ndarray
    tau: np.ndarray
    end_pose: np.ndarray
    pose_error: np.ndarray
    constraint_error: np.ndarray
    energy: np.ndarray
    grasp_ok: np.ndarray
    grip_load: np.ndarray
    failed: np.ndarray

    @classmethod
    def from_planner(cls, state, sense, *, grasp_ok: np.ndarray, grip_load: np.ndarray,
                     failed: np.ndarray) -> "WorldSnapshot":
        """A snapshot of a :class:`~vd_env.planner.PlannerState` (copied) and its
        :meth:`~vd_env.planner.Planner.sense` (taken as is), plus the world's grasp state."""
        return cls(
            t=state.t.copy(), task_pose=state.task_pose.copy(), task_vel=state.task_vel.copy(),
            target=state.target.copy(), q=state.q.copy(), qd=state.qd.copy(), active=state.active.copy(),
            lam=sense.lam, tau=sense.tau, end_pose=sense.end_pose, pose_error=sense.pose_error,
            constraint_error=sense.constraint_error, energy=sense.energy,
            grasp_ok=grasp_ok, grip_load=grip_load, failed=failed,
        )


class World(ABC):
    """``B`` copies of one scenario, advanced one control period per :meth:`step`."""

    #: short name used in ``world=`` arguments and task ids
    name: str = ""
    #: estimated memory of one copy (bytes): a fixed part and a part per joint slot (arms x
    #: the most joints), measured with ``tracemalloc`` over batches of 64 and 2048 copies of
    #: the shipped tasks (the virtual world: 5.9-9.3 KB per copy) and rounded up; the env
    #: refuses a batch that would not fit before allocating it
    copy_bytes_fixed: float = 4096.0
    copy_bytes_per_joint: float = 400.0

    @classmethod
    def copy_bytes(cls, scenario: Scenario) -> float:
        """Estimated memory (bytes) one copy of ``scenario`` takes in this world."""
        return cls.copy_bytes_fixed + cls.copy_bytes_per_joint * scenario.n_arms * scenario.max_joints

    def __init__(self, scenario: Scenario, batch_size: int, control_period: float):
        self.scenario = scenario
        self.batch_size = int(batch_size)
        self.control_period = float(control_period)
        self.n_arms = scenario.n_arms
        self.max_joints = scenario.max_joints
        #: each arm's physical grasp; a physics world may override the scenario's contact
        #: (e.g. ``"friction"``)
        self.grasp_types: tuple[str, ...] = tuple(a.contact for a in scenario.arms)
        #: force and moment (B, 3) applied to each object, or None where the world has no
        #: bodies to push
        self.external_wrench: np.ndarray | None = None
        #: per copy, the grasp events (dicts with ``t``, ``arm``, ``kind``, ``load``) since reset
        self.events: list[list[dict]] = [[] for _ in range(self.batch_size)]

    def set_obstacles(self, index: np.ndarray, obstacles) -> None:
        """Place static polygons (world frame) in the copies ``index``; a world without
        bodies ignores them, its planner sees them as discs where the scenario has avoidance."""
        if getattr(self, "planner", None) is not None:  # issue 21 (design doc §13)
            self.planner.set_obstacles(index, obstacles)

    def contact_points(self, b: int) -> np.ndarray | None:
        """World points (k, 2) where bodies of copy ``b`` touch now; None if the world has no contacts."""
        return None

    @abstractmethod
    def reset(self, index: np.ndarray, *, task_pose: np.ndarray, q: np.ndarray, target: np.ndarray,
              active: np.ndarray, rng: np.random.Generator) -> None:
        """Restart the copies ``index`` (int array, k entries) at rest with the given task
        pose (k, 3), joints (k, n, M), target (k, 3) and active mask (k, n, M).  ``rng`` is
        the only source of randomness the world may use for these copies."""

    @abstractmethod
    def step(self, torque: np.ndarray, *, planner_torque: bool) -> None:
        """Advance every copy by one control period with joint torque ``torque`` (B, n, M)."""

    @abstractmethod
    def lock_joints(self, mask: np.ndarray) -> None:
        """Lock the joints where ``mask`` (B, n, M) is True from now on (joint failure)."""

    @abstractmethod
    def snapshot(self) -> WorldSnapshot:
        """The observable state of every copy (fresh arrays the caller may keep)."""

    # arms that leave and join (design doc §12); a world without them refuses
    def coupling(self) -> np.ndarray:
        """Each arm's coupling state (B, n) int64: 0 coupled, 1 released, 2 approaching
        (:data:`vd_env.planner.COUPLED` ...).  Joining happens inside :meth:`step`."""
        B, n = self.batch_size, self.n_arms
        return np.zeros((B, n), dtype=np.int64)

    def release(self, mask: np.ndarray) -> None:
        """Coupled arms where ``mask`` (B, n) is True let go and retreat."""
        raise NotImplementedError(f"the {self.name} world has no arms that leave and join")

    def approach(self, mask: np.ndarray) -> None:
        """Free arms where ``mask`` (B, n) is True start towards their grasp; they join on arrival."""
        raise NotImplementedError(f"the {self.name} world has no arms that leave and join")

    def close(self) -> None:
        """Release resources (windows, spaces)."""
