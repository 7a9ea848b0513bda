"""The buffers and Python glue of the compiled step (:mod:`vd_env.env.compiled`).

A :class:`CompiledStep` belongs to a :class:`~vd_env.env.core.MultiArmCore` over the virtual
world.  It allocates every array the kernel writes once, calls
:func:`~vd_env.env.compiled.step_batch_serial` or ``_parallel`` (one numba call per env step for the whole batch) and
:func:`~vd_env.env.compiled.reset_batch`, and turns the kernel's tables into what the core
returns: fresh arrays for the vector env, Python scalars for the PettingZoo and Gymnasium
infos.  The core's snapshot is built from the buffers only when something asks for it.
"""

from __future__ import annotations

import numpy as np

from .. import threads
from ..entry import Bound
from ..worlds import WorldSnapshot
from . import compiled as K
from .layout import AGENT_INFO_KEYS, INFO_BOOL, INFO_FLOAT, PER_ARM_INFO


class CompiledStep:
    """The compiled step of ``core``.  Over a world whose step is the planner's RK4
    (:attr:`World.steps_in_kernel`: the virtual world) the whole step is one call; over any
    other world (pymunk) :meth:`act` before the world's own step and :meth:`finish` after it do
    the rest, from the planner state the world measures (``world.planner``, ``world.state``,
    ``world.grasp_state()``)."""

    def __init__(self, core):
        self.core = core
        world = core.world
        planner = world.planner
        #: the whole step in one compiled call (the world's step is the planner's RK4)
        self.virtual = world.steps_in_kernel
        B, n, M, D = core.batch_size, core.n_agents, core.max_joints, core.obs_size
        task = core.task
        s, r, tm = task.success, task.reward, task.timing
        cf = np.zeros(K.CF_SIZE)
        cf[K.CF_SCALE] = core.scale
        cf[K.CF_PLANNER_WEIGHT] = 1.0 if core.action_mode == "residual" else 0.0
        cf[K.CF_POS_TOL], cf[K.CF_ORI_TOL] = s.position_tolerance, s.orientation_tolerance
        cf[K.CF_MAX_CERR], cf[K.CF_MAX_SPEED] = s.max_constraint_error, s.max_joint_speed
        cf[K.CF_POS_SCALE], cf[K.CF_ORI_SCALE] = r.position_scale, r.orientation_scale
        cf[K.CF_PROGRESS], cf[K.CF_EFFORT] = r.progress, r.effort
        cf[K.CF_BONUS], cf[K.CF_PENALTY], cf[K.CF_REFUND] = r.success_bonus, r.failure_penalty, r.failure_refund
        cf[K.CF_PERIOD] = tm.control_period
        if s.arrival_window is not None:
            cf[K.CF_WIN_LO], cf[K.CF_WIN_HI] = s.arrival_window
        cf[K.CF_ABS_SCALE] = task.action.absolute_scale
        cf[K.CF_DT] = planner.dt
        cf[K.CF_JOIN_POS], cf[K.CF_JOIN_ORI], cf[K.CF_JOIN_SPEED] = planner.join_tolerance
        ci = np.zeros(K.CI_SIZE, dtype=np.int64)
        ci[K.CI_HOLD] = core._hold_steps
        ci[K.CI_SUBSTEPS] = world.substeps if self.virtual else 0  # RK4 steps per env step
        ci[K.CI_WINDOW] = s.arrival_window is not None
        ci[K.CI_PRESENCE] = core.has_presence
        h = core.handover
        ci[K.CI_HANDOVER] = h is not None
        ci[K.CI_HAS_JOIN] = h is not None and h.join is not None
        ci[K.CI_HAS_LEAVE] = h is not None and h.leave is not None
        ci[K.CI_PROJECT] = planner.projection
        ci[K.CI_LAW_PAPER] = planner.law == "paper"
        ci[K.CI_OTHER_ARMS] = core.other_arms > 0
        self.cf, self.ci = cf, ci
        f = lambda *shape: np.zeros(shape)  # noqa: E731
        self.sensed = K.Sensed(
            t=f(B), task_pose=f(B, 3), task_vel=f(B, 3), target=f(B, 3), q=f(B, n, M), qd=f(B, n, M),
            active=f(B, n, M), lam=f(B, n, 3), tau=f(B, n, M), end_pose=f(B, n, 3), pose_error=f(B, 3),
            constraint_error=f(B), energy=f(B), task_acc=f(B, 3), qdd=f(B, n, M), diag=f(B, n, 12),
            zero_torque=f(B, n, M), inertia=np.asarray(planner._inertia, float).copy(),
            gain_per_arm=np.ascontiguousarray(planner._holding_gain_per_arm, float))
        self.torque = np.zeros((B, n, M))
        if self.virtual:
            world._torque = self.torque  # the virtual world's record of its last torque
        self.out = K.Outputs(
            reward=f(B), terminated=np.zeros(B, bool), truncated=np.zeros(B, bool), success=np.zeros(B, bool),
            failed=np.zeros(B, bool), clipped=np.zeros((B, n), np.int64), torque=self.torque, position_error=f(B),
            orientation_error=f(B), info_float=f(B, len(INFO_FLOAT)), info_bool=np.zeros((B, len(INFO_BOOL)), bool),
            info_arm=np.zeros((B, n, 4), bool), obs=np.zeros((B, n, D), np.float32))
        self.obstacle = f(B, 3)  # centre of the first obstacle and a flag, per copy
        self.static = K.Fixed(joint_exists=np.ascontiguousarray(core._joint_exists),
                              base=np.ascontiguousarray(core._base, float),
                              contact=np.ascontiguousarray(core._contact, float), obstacle=self.obstacle,
                              # the other_arms block's kinematics: the planner's own tables of the arms
                              base_angle=np.ascontiguousarray(planner._params.base[:, 2]),
                              links=planner._params.links)
        self.world_failed = np.zeros(B, bool)
        # what the world measures beside the planner's state: per arm (grasp ok, broke, slipped this
        # step), the object lost this step, the grasps' loads
        self.grasps = K.Grasps(state=np.zeros((B, n, 3), bool), lost=np.zeros(B, bool), grip_load=f(B, n))
        self.grasp, self.lost, self.grip_load = self.grasps
        self.grasp[..., 0] = True
        self.effort = f(B)
        self.scratch = f(B, 4 * n * M + 16)  # a row per copy: the kernel's loop over copies may be threaded
        self.arrived = np.zeros((B, n), bool)
        self._ws = planner._workspace(B)
        self._planner = planner
        self._params = planner._params
        self._mode_before = np.zeros((B, n), dtype=np.int64)
        # The kernels' arguments are these persistent buffers (the core and the world update their
        # arrays in place), so each kernel is called through its entry point (vd_env.entry): numba's
        # type dispatch over their ~60-90 arrays cost more than the kernels' work on one copy.
        state, book, p = self._state(), self._book(), self._params
        tables = (p, self.cf, self.ci, self._ws, self.sensed, book, self.grasps, self.static, self.out, self.scratch)
        self._reset_kernel = Bound(K.reset_batch, (state, *tables), ((np.int64, 1),), K.reset_batch_packed)
        after = (self._mode_before, self.arrived)
        self._step_kernels = (
            Bound(K.step_batch_serial, (state, *tables, *after), ((np.float64, 3),), K.step_batch_serial_packed),
            Bound(K.step_batch_parallel, (state, *tables, *after), ((np.float64, 3),), K.step_batch_parallel_packed))
        self._act_kernel = Bound(K.act_batch, (state, p, self.cf, book, self.out, self.scratch, self.effort),
                                 ((np.float64, 3),), K.act_batch_packed)
        self._finish_kernel = Bound(K.finish_batch, (self.effort, state, *tables), (), K.finish_batch_packed)

    # ------------------------------------------------------------------ kernel calls
    def _state(self) -> K.State:
        s = self.core.world.state
        return K.State(t=s.t, task_pose=s.task_pose, task_vel=s.task_vel, q=s.q, qd=s.qd, target=s.target,
                       active=s.active, mode=s.mode, start=s.start, arrival=s.arrival, tank=s.tank)

    def _book(self) -> K.Episodes:
        c = self.core
        return K.Episodes(steps=c.steps, within=c.within, success=c.success, time_to_target=c.time_to_target,
                          failure_step=c.failure_step, failure_joint=c.failure_joint, clipped_total=c.clipped_total,
                          diverged=c._diverged, chain_broken=c._chain_broken, overspeed=c._overspeed,
                          prev_error=c.prev_error, initial_error=c.initial_error, coupled=c.coupled,
                          joined=c._joined, left=c._left, world_failed=self.world_failed,
                          min_clearance=c.min_clearance)

    def set_obstacles(self, index, obstacles) -> None:
        for b, obs in zip(index, obstacles, strict=True):
            self.obstacle[b] = 0.0
            if obs:  # the first obstacle's centre, as the generic path computes it
                self.obstacle[b, :2] = obs[0].mean(axis=0)
                self.obstacle[b, 2] = 1.0

    def reset(self, index: np.ndarray) -> bool:
        """Sense and observe the copies ``index`` after the core reset them; False if any drawn
        state is out of range."""
        if not self.virtual:
            self.observe_world([[] for _ in range(self.core.batch_size)])
        return self._reset_kernel(index) == 0

    def step(self, a: np.ndarray, mode_before: np.ndarray) -> int:
        """One step of every copy with actions ``a`` (B, n, M) float64, C order; returns the flat
        index of the first non-finite action (nothing moved) or -1."""
        self.ci[K.CI_MAX_CYCLES] = self.core.task.timing.max_cycles  # a property of the env: may change
        self._mode_before[:] = mode_before
        with threads.kernel_region(self.core.batch_size, self._planner.num_threads) as parallel:  # the planner's rule
            return self._step_kernels[parallel](a)

    # ------------------------------------------------------------------ a world that steps itself
    def act(self, a: np.ndarray) -> int:
        """The actions ``a`` (B, n, M) float64, C order, as torques in :attr:`torque` (and their
        effort and clip counts); returns the flat index of the first non-finite action or -1."""
        return self._act_kernel(a)

    def observe_world(self, step_events: list[list[dict]]) -> None:
        """Read what the world measures beside the planner's state: its grasps (and this step's
        ``events``: breaks, slips, a lost object), their loads, whether it has failed."""
        grasp = self.grasp
        self.core.world.grasp_state_into(grasp[..., 0], self.grip_load, self.world_failed)
        grasp[..., 1:] = False
        self.lost[:] = False
        for b, events in enumerate(step_events):
            for e in events:
                if e["kind"] == "lost" or e["arm"] < 0:
                    self.lost[b] = True
                else:
                    grasp[b, e["arm"], 1 if e["kind"] == "break" else 2] = True

    def finish(self, step_events: list[list[dict]]) -> None:
        """Everything after the world's step: sensing to infos (:func:`~vd_env.env.compiled.finish_batch`)."""
        self.observe_world(step_events)
        self.ci[K.CI_MAX_CYCLES] = self.core.task.timing.max_cycles  # a property of the env: may change
        self._finish_kernel()

    # ------------------------------------------------------------------ what the core returns
    def result(self):
        """(reward, terminated, truncated, success, failed, clipped) of the last step, fresh arrays."""
        out = self.out
        return out.reward.copy(), out.terminated.copy(), out.truncated.copy(), out.success.copy(), \
            out.failed.copy(), out.clipped.copy()

    def snapshot(self) -> WorldSnapshot:
        sensed = self.sensed
        return WorldSnapshot(t=sensed.t.copy(), task_pose=sensed.task_pose.copy(), task_vel=sensed.task_vel.copy(),
                             target=sensed.target.copy(), q=sensed.q.copy(), qd=sensed.qd.copy(),
                             active=sensed.active.copy(), lam=sensed.lam.copy(), tau=sensed.tau.copy(),
                             end_pose=sensed.end_pose.copy(), pose_error=sensed.pose_error.copy(),
                             constraint_error=sensed.constraint_error.copy(), energy=sensed.energy.copy(),
                             grasp_ok=self.grasp[..., 0].copy(),
                             grip_load=np.where(self.core._diverged[:, None], 0.0, self.grip_load),
                             failed=self.world_failed.copy())

    def errors(self) -> tuple[np.ndarray, np.ndarray]:
        return self.out.position_error.copy(), self.out.orientation_error.copy()

    def observations(self) -> np.ndarray:
        return self.out.obs.copy()

    def info_arrays(self) -> dict[str, np.ndarray]:
        f, bo, arm = self.out.info_float, self.out.info_bool, self.out.info_arm
        out = {key: f[:, j].copy() for j, key in enumerate(INFO_FLOAT[:4])}
        out.update((key, bo[:, j].copy()) for j, key in enumerate(INFO_BOOL[:4]))
        out["time_to_target"] = f[:, 4].copy()
        out["steps"] = self.core.steps.copy()
        out["joint_failed"] = bo[:, 4].copy()
        out.update((key, arm[:, :, j].copy()) for j, key in enumerate(PER_ARM_INFO))
        out["object_lost"] = bo[:, 5].copy()
        out["min_clearance"] = f[:, 5].copy()
        return out

    def _shared(self, b: int) -> tuple[list, list]:
        """Copy ``b``'s infos shared by every agent: the keys before the per-arm ones, and after them."""
        f, bo = self.out.info_float[b].tolist(), self.out.info_bool[b].tolist()
        return [f[0], f[1], f[2], f[3], bo[0], bo[1], bo[2], bo[3], f[4], int(self.core.steps[b]), bo[4]], [bo[5], f[5]]

    def infos(self, b: int) -> dict:
        head, tail = self._shared(b)
        arm = self.out.info_arm[b]
        # every key but the last, "clipped" (the Gymnasium env adds its own total)
        return dict(zip(AGENT_INFO_KEYS[:-1], head + [arm[:, j].copy() for j in range(4)] + tail, strict=True))

    def agent_infos(self, b: int, clipped) -> list[dict]:
        head, tail = self._shared(b)
        rows = self.out.info_arm[b].tolist()
        counts = np.asarray(clipped).tolist()
        # one dict per agent at every step (the keys are AGENT_INFO_KEYS, in order): the first built
        # from one list, the others copies of it with their own per-arm entries and clip count
        # (three agents' dicts: 7 us this way, 17 us each built from its own list, here)
        first = dict(zip(AGENT_INFO_KEYS, [*head, *rows[0], *tail, counts[0]], strict=True))
        infos = [first]
        for row, count in zip(rows[1:], counts[1:], strict=True):
            info = first.copy()
            info.update(zip(PER_ARM_INFO, row, strict=True))  # the columns of info_arm
            info["clipped"] = count
            infos.append(info)
        return infos
