"""The interface every world of the environment implements (batched, batch dimension first).

A *world* owns ``B`` independent copies of one scenario and advances them by one control
period at a time.  The environment (:mod:`vd_env.env`) only talks to this interface, so the
planner's own virtual dynamics (:class:`~vd_env.worlds.virtual.VirtualWorld`) and pymunk
contact physics (:class:`~vd_env.worlds.pymunk.PymunkWorld`) are interchangeable.

What the tasks and the environment need of a world is declared here, so they never import a
world's module, test its type or probe its attributes:

* **the plan it measures**: every world keeps the planner (:attr:`World.planner`) and its
  state as the world measures it (:attr:`World.state`, a :class:`~vd_env.planner.PlannerState`);
  the environment's compiled step (:mod:`vd_env.env.compiled`) senses, rewards and observes
  from them, the same rules in every world;
* **who integrates it**: :attr:`World.steps_in_kernel` is True for a world whose step *is* the
  planner's RK4 (the virtual world): the environment then runs the whole step in one compiled
  call; any other world's :meth:`World.step` runs between the compiled act and finish;
* **its grasps**: :meth:`World.grasp_state` (every grasp holds in a world without bodies);
* **its part of a task file**: :meth:`World.check_task` refuses what the world would refuse
  when built from a task, naming the field, and :meth:`World.task_options` turns the task's
  ``physics`` section into the world's keyword arguments;
* **capabilities** with defaults that mean "this world has none": :attr:`World.has_bodies`
  (obstacles, external pushes, grasp events, contact points, physical grasp types).

A new world is a module with a :class:`World` subclass and one line in
:data:`vd_env.worlds.WORLDS` (or :func:`vd_env.worlds.register_world`).

Torque convention (both worlds): the environment passes a joint torque ``u`` per copy, arm
and joint, and a flag ``planner_torque``.  With ``planner_torque=True`` (residual mode) the
virtual joint torque is ``tau^i + u`` (``tau^i`` of eq. 22, re-evaluated by the world as it
integrates); with ``False`` (absolute mode) it is ``u`` alone.  ``u`` is held constant over
the control period.  Locked joints and padding ignore it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..scenario import Scenario

if TYPE_CHECKING:
    from ..planner import Planner, PlannerState
    from ..tasks.spec import TaskSpec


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
                     failed: np.ndarray) -> WorldSnapshot:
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
    """``B`` copies of one scenario, advanced one control period per :meth:`step`.

    The environment builds a world as ``cls(scenario, batch_size, control_period, *,
    planner_dt, law, **options)`` (the options: :meth:`task_options` and the env's
    ``world_options``); every world takes ``planner_dt`` and ``law`` for its planner.
    """

    #: short name used in ``world=`` arguments and task ids
    name: str = ""
    #: the world's step is the planner's own RK4 (:meth:`~vd_env.planner.Planner.step`) and
    #: nothing else, so the environment integrates it inside its compiled step
    steps_in_kernel: bool = False
    #: the world has bodies: obstacles collide, pushes move the object, grasps can break or
    #: slip, contacts can be drawn (a task's ``physics`` section means something to it)
    has_bodies: bool = False
    #: the planner whose state :attr:`state` is; its parameters are the compiled step's
    planner: Planner
    #: the planner's state as the world measures it (B copies), updated by :meth:`step`
    state: PlannerState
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

    @classmethod  # noqa: B027 - an optional hook: by default a world refuses nothing
    def check_task(cls, task: TaskSpec, *, own: bool) -> None:
        """Raise a ValueError naming the task's field (e.g. ``physics.params.dt: ...``) for what
        this world would refuse when built from ``task``.  ``own``: the task names this world;
        otherwise check only what the task's file gives every world (``world=`` may pick any)."""

    @classmethod
    def task_options(cls, task: TaskSpec) -> dict[str, Any]:
        """The keyword arguments this world takes from ``task`` (its ``physics`` section)."""
        return {}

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

    def set_obstacles(self, index: np.ndarray, obstacles) -> None:  # noqa: B027 - an optional hook: no bodies, nothing to place
        """Place static polygons (world frame) in the copies ``index``; a world without
        bodies ignores them, its planner sees them as discs where the scenario has avoidance."""
        if getattr(self, "planner", None) is not None:  # issue 21 (design doc §13)
            self.planner.set_obstacles(index, obstacles)

    def grasp_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the world measures beside the planner's state: ``grasp_ok`` (B, n) bool,
        ``grip_load`` (B, n) as a fraction of each grasp's strength, ``failed`` (B,) bool (a
        grasp broke, the object was lost).  A world without bodies: every grasp holds, no load."""
        B, n = self.batch_size, self.n_arms
        grasp_ok, grip_load, failed = np.empty((B, n), dtype=bool), np.empty((B, n)), np.empty(B, dtype=bool)
        self.grasp_state_into(grasp_ok, grip_load, failed)
        return grasp_ok, grip_load, failed

    def grasp_state_into(self, grasp_ok: np.ndarray, grip_load: np.ndarray, failed: np.ndarray) -> None:
        """:meth:`grasp_state` written into the arrays given (the env's buffers, at every step)."""
        grasp_ok[:] = True
        grip_load[:] = 0.0
        failed[:] = False

    def contact_points(self, b: int) -> np.ndarray | None:
        """World points (k, 2) where bodies of copy ``b`` touch now; None if the world has no contacts."""
        return None

    @abstractmethod
    def reset(self, index: np.ndarray, *, task_pose: np.ndarray, q: np.ndarray, target: np.ndarray,
              active: np.ndarray, rng: np.random.Generator | None = None) -> None:
        """Restart the copies ``index`` (int array, k entries) at rest with the given task
        pose (k, 3), joints (k, n, M), target (k, 3) and active mask (k, n, M).  ``rng`` (the
        copy's generator when one copy restarts, else None) is the only source of randomness
        the world may use for these copies."""

    @abstractmethod
    def step(self, torque: np.ndarray, *, planner_torque: bool) -> None:
        """Advance every copy by one control period with joint torque ``torque`` (B, n, M)."""

    @abstractmethod
    def lock_joints(self, mask: np.ndarray) -> None:
        """Lock the joints where ``mask`` (B, n, M) is True from now on (joint failure)."""

    def snapshot(self) -> WorldSnapshot:
        """The observable state of every copy (fresh arrays the caller may keep): the measured
        planner state, the planner's sensing of it (``tau^i`` and ``lambda^i`` with no residual:
        what each arm's own subsystem computes and what the expert would apply) and the grasps."""
        grasp_ok, grip_load, failed = self.grasp_state()
        return WorldSnapshot.from_planner(self.state, self.planner.sense(self.state), grasp_ok=grasp_ok,
                                          grip_load=grip_load, failed=failed)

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

    def close(self) -> None:  # noqa: B027 - an optional hook: nothing held by default
        """Release resources (windows, spaces)."""
