"""The batched heart of the environment: ``B`` copies of a task, stepped together.

:class:`MultiArmCore` holds a world (:mod:`vd_env.worlds`) and everything an RL interface
needs on top: episode sampling, actions to torques, observations, reward, success,
termination and truncation, all as arrays with the batch dimension first.  The PettingZoo
env (:mod:`vd_env.env.parallel`) is a core of one copy; the Gymnasium vector env
(:mod:`vd_env.env.gym`) a core of ``N``.  Keeping one implementation makes "the vector env
equals N separate envs" true by construction, and is tested anyway.

Formulas (the env docstrings table them for users):

* torque ``u = residual_scale * clip(a, -1, 1)`` added to the planner's ``tau^i`` (residual
  mode), or ``u = absolute_scale * clip(a, -1, 1)`` alone (absolute mode); locked joints and
  padding ignore ``a``.
* error ``e = |p* - p| / position_scale + |wrap(phi* - phi)| / orientation_scale``;
* reward ``r = progress * (e_prev - e) - effort * mean_active(a^2)
  + success_bonus * [success] - failure_penalty * [failed]
  - failure_refund * progress * (e_0 - e) * [failed]``, shared by all agents (``e_0`` at
  reset; ``failure_refund`` 0 in task version 0, 1 from version 1: a failed episode's
  progress is taken back);
* success: position error < ``position_tolerance`` and orientation error <
  ``orientation_tolerance`` for ``hold_time`` seconds in a row (with ``arrival_window``, a run
  that begins inside it); failure: a grasp broke
  (physics), the closed-chain error exceeded ``max_constraint_error`` or the state
  diverged; terminated on success or failure; truncated after ``max_cycles`` steps.

Arms that leave and join (task ``handover``, design doc §12): :attr:`MultiArmCore.coupled`
(B, n) says which arms hold the object; the schedule's approach and release start at their
times (the release not before the join), a free arm ignores its action, and success counts
only once the schedule is done (the hold time runs from then).

Two paths compute all this: compiled code (:mod:`vd_env.env.compiled`, through
:class:`vd_env.env.fast.CompiledStep`), for the virtual world one call per step over the
whole batch, for the pymunk world one call before and one after the world's own step; and
the numpy code below around the world's ``step`` and ``snapshot``, for any world.  They give
the same bits (``tests/test_compiled_step.py``); ``compiled=False`` or :data:`COMPILED` picks
the numpy code everywhere.

Nothing non-finite leaves: a copy any of whose observed quantities (pose, velocities, joints,
forces, torques, errors, energy) is not finite or exceeds :data:`STATE_LIMIT` in magnitude
is failed ("diverged") and observed as zeros, and the task's scales are bounded
(:data:`vd_env.tasks.spec.SCALE_RANGE`), so every observation and reward is finite in float32.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..first_use import compile_notice
from ..geometry import pose_errors, wrap_angle
from ..kinematics import joint_positions
from ..tasks import Episode, EpisodeDrawer, TaskSpec, joint_mask
from ..worlds import WORLD_NAMES, VirtualWorld, WorldSnapshot, world_class
from ..validation import copies_fit, mapping, whole
from .compiled import first_bad_action as _first_bad_action
from .fast import CompiledStep

#: Contact types in the one-hot of the observation, in this order.
CONTACT_TYPES: tuple[str, ...] = ("rigid", "point", "relative", "friction")
#: Normalisation of the observation (divide by these).
QD_SCALE = 2.0  # rad/s
OFFSET_SCALE = 0.5  # m, end point relative to the task point
ERROR_SCALE = 0.2  # m, task-point position error
VELOCITY_SCALE = 0.2  # m/s, task-point linear velocity
ANGULAR_VELOCITY_SCALE = 0.5  # rad/s
FORCE_SCALE = 50.0  # N, lambda
BASE_SCALE = 1.0  # m, the arm's base relative to the task point
ACTION_MODES = ("residual", "absolute")
#: Default of ``MultiArmCore(compiled=None)``: the compiled step for the virtual world.
COMPILED = True
#: info keys with one entry per arm: (B, n) in :meth:`MultiArmCore.info_arrays`, the agent's
#: own entry in the parallel env's ``infos[agent]``
PER_ARM_INFO = ("grasp_ok", "grasp_broke", "grasp_slipped", "coupled")
#: A copy whose observed state exceeds this magnitude (m, rad, rad/s, N, N m) has diverged.
STATE_LIMIT = 1e12
#: What the divergence guard checks, and zeroes in a diverged copy.
_OBSERVED = ("task_pose", "task_vel", "q", "qd", "lam", "tau", "end_pose", "pose_error", "constraint_error", "energy",
             "grip_load")


def action_array(value, what: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float64 array of exactly ``shape``, or a TypeError / ValueError naming
    ``what`` and the expected form.  Real numbers only: a dict, a string, a bool, a complex
    or an object array is refused (``float()`` would drop an imaginary part or read "1" as 1)."""
    form = f"a float array of shape {shape}"
    if isinstance(value, (dict, str, bytes)) or (hasattr(value, "keys") and hasattr(value, "values")):
        raise TypeError(f"{what} must be {form}, got a {type(value).__name__}")
    try:
        a = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged nested lists
        raise ValueError(f"{what} must be {form}; cannot make an array of it ({exc})") from None
    if a.dtype.kind not in "iuf":
        kinds = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "O": "Python objects"}
        raise TypeError(f"{what} must be {form} of real numbers, got an array of {kinds.get(a.dtype.kind, a.dtype)}")
    if a.shape != tuple(shape):
        raise ValueError(f"{what} must be {form}, got shape {a.shape}")
    return a.astype(float, copy=False)


def observation_layout(max_joints: int, presence: bool = False) -> list[tuple[str, int, str]]:
    """``(name, size, meaning)`` of each block of an agent's observation, in order; with
    ``presence`` (tasks whose arms leave and join, design doc §12) a last block flags a coupled
    arm, and every block of an absent (free) arm is zero."""
    M = max_joints
    return [
        ("sin_q", M, "sin of joint angles (0 at padding)"),
        ("cos_q", M, "cos of joint angles (0 at padding)"),
        ("qd", M, f"joint velocities / {QD_SCALE} rad/s"),
        ("active", M, "1 for a free joint, 0 for a locked joint or padding"),
        ("tau", M, "planner torque tau^i (eq. 22) / absolute_scale"),
        ("end_offset", 3, f"end point minus task point: x, y / {OFFSET_SCALE} m, angle (wrapped) / pi"),
        ("pose_error", 3, f"target minus task point: x, y / {ERROR_SCALE} m, angle (wrapped) / pi"),
        ("task_velocity", 3, f"task point velocity: x, y / {VELOCITY_SCALE} m/s, angle / {ANGULAR_VELOCITY_SCALE} rad/s"),
        ("lambda", 3, f"lambda^i: force x, y and moment / {FORCE_SCALE}"),
        ("base_offset", 2, f"arm base minus task point / {BASE_SCALE} m"),
        ("obstacle", 3, f"obstacle centre minus task point / {OFFSET_SCALE} m, and 1 if there is one (else 0, 0, 0)"),
        ("contact", len(CONTACT_TYPES), "one-hot contact type: " + ", ".join(CONTACT_TYPES)),
    ] + ([("present", 1, "1 if the arm is coupled (an agent now), else 0 (and the whole observation 0)")]
         if presence else [])


def observation_size(max_joints: int, presence: bool = False) -> int:
    return sum(size for _, size, _ in observation_layout(max_joints, presence))


@dataclass
class StepResult:
    """Per-copy outcome of :meth:`MultiArmCore.step` (B,) unless noted."""

    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    success: np.ndarray
    failed: np.ndarray
    clipped: np.ndarray  # (B, n): action entries clipped this step per agent


class MultiArmCore:
    """``batch_size`` copies of ``task`` in one world.

    Args:
        task: the task.
        batch_size: number of copies.
        world: ``"virtual"`` or ``"pymunk"``; default the task's ``world``.
        action_mode: ``"residual"`` (default) or ``"absolute"``.
        world_options: extra keyword arguments of the world class.
        compiled: step the virtual world in one compiled call (:mod:`vd_env.env.compiled`);
            default :data:`COMPILED`.  Other worlds always take the generic path.
    """

    def __init__(self, task: TaskSpec, batch_size: int = 1, *, world: str | None = None, action_mode: str = "residual",
                 world_options: dict | None = None, compiled: bool | None = None):
        world = task.world if world is None else world
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        if world not in WORLD_NAMES:
            raise ValueError(f"world must be one of {WORLD_NAMES}, got {world!r}")
        self.task = task
        self.scenario = sc = task.scenario
        self.batch_size = B = whole(batch_size, "batch_size (num_envs)", minimum=1, error=ValueError)
        # memory bounded before anything is allocated: 10^8 copies fail here, not minutes in
        copies_fit(B, world_class(world).copy_bytes(sc), "num_envs")
        self.action_mode = action_mode
        self.world_name = world
        self.n_agents = n = sc.n_arms
        self.max_joints = M = sc.max_joints
        self.agents = list(sc.arm_names)
        #: arms that leave and join (design doc §12): observations get a presence flag
        self.handover = task.handover
        self.has_presence = task.handover is not None or any(a.start == "free" for a in sc.arms)
        self.obs_size = observation_size(M, self.has_presence)
        tm = task.timing
        options = mapping(world_options, "world_options")
        if world != "virtual":  # a physics world takes the task's physical parameters too
            options = {"params": task.physics.physics_params(), "grasp_types": task.physics.grasp_types, **options}
        with compile_notice():  # building a world may compile its kernels
            self.world = world_class(world)(sc, B, tm.control_period, planner_dt=tm.planner_dt, law=task.law, **options)
        self.scale = task.action.residual_scale if action_mode == "residual" else task.action.absolute_scale
        self._hold_steps = max(1, int(round(task.success.hold_time / tm.control_period)))
        # static per-arm parts of the observation
        #: each arm's physical contact: the world's grasp (e.g. friction in pymunk) or the scenario's
        self.contacts = self.world.grasp_types
        contact = np.zeros((n, len(CONTACT_TYPES)))
        for i, kind in enumerate(self.contacts):
            contact[i, CONTACT_TYPES.index(kind)] = 1.0
        self._contact = contact
        self._base = np.array([a.base[:2] for a in sc.arms])
        self._joint_exists = np.zeros((n, M), dtype=bool)
        for i, arm in enumerate(sc.arms):
            self._joint_exists[i, : arm.n_joints] = True
        # per-copy episode bookkeeping
        self.steps = np.zeros(B, dtype=np.int64)
        self.prev_error = np.zeros(B)
        self.initial_error = np.zeros(B)  # e at reset, for the failure refund
        self.within = np.zeros(B, dtype=np.int64)
        self.success = np.zeros(B, dtype=bool)
        self.failure_step = np.full(B, -1, dtype=np.int64)
        self.failure_joint = np.full((B, 2), -1, dtype=np.int64)
        self.time_to_target = np.full(B, np.nan)
        self.clipped_total = np.zeros((B, n), dtype=np.int64)
        self.episodes: list[Episode | None] = [None] * B
        self._snap: WorldSnapshot | None = None
        self._ready = False  # reset() has run
        self._diverged = np.zeros(B, dtype=bool)
        self._chain_broken = np.zeros(B, dtype=bool)
        self._overspeed = np.zeros(B, dtype=bool)
        self._drawer = EpisodeDrawer(task)
        self._rngs: list[np.random.Generator | None] = [None] * B
        self.obstacles: list[list[np.ndarray]] = [[] for _ in range(B)]
        self._push_left = np.zeros(B)  # seconds left of the current push (disturbances)
        self._step_events: list[list[dict]] = [[] for _ in range(B)]  # the world's events of the last step
        #: (B, n) True where an arm is coupled (an agent); per copy the join / leave events since reset
        self.coupled = np.ones((B, n), dtype=bool)
        self.coupling_events: list[list[dict]] = [[] for _ in range(B)]
        self._joined = np.zeros(B, dtype=bool)
        self._left = np.zeros(B, dtype=bool)
        compiled = COMPILED if compiled is None else bool(compiled)
        #: the compiled step, or None for the generic path: the whole step in the virtual world; around
        #: the world's own step in a world that keeps the planner's state of what it measures (pymunk)
        measures_plan = type(self.world) is VirtualWorld or hasattr(self.world, "grasp_state")
        with compile_notice():
            self.fast: CompiledStep | None = CompiledStep(self) if compiled and measures_plan else None
        self._warm_reset = self._warm_step = False  # the first of each may compile (vd_env.first_use)

    @property
    def snap(self) -> WorldSnapshot | None:
        """The world's snapshot after the last reset or step (None before the first reset); on
        the compiled path built from its buffers when first asked for."""
        if self._snap is None and self._ready and self.fast is not None:
            self._snap = self.fast.snapshot()
        return self._snap

    @snap.setter
    def snap(self, value: WorldSnapshot | None) -> None:
        self._snap = value

    def reset(self, index, rngs: list[np.random.Generator]) -> None:
        """Start new episodes in the copies ``index``, drawing copy ``index[k]``'s episode
        from ``rngs[k]``."""
        if self._warm_reset:
            return self._reset(index, rngs)
        with compile_notice():  # the first reset compiles the episode draw's kernels
            self._reset(index, rngs)
        self._warm_reset = True
        return None

    def _reset(self, index, rngs: list[np.random.Generator]) -> None:
        index = np.atleast_1d(np.asarray(index, dtype=np.int64))
        eps = [self._drawer.draw(rng) for rng in rngs]
        stack = lambda name: np.stack([getattr(e, name) for e in eps])  # noqa: E731
        for k, b in enumerate(index):
            self.episodes[b] = eps[k]
            self._rngs[b] = rngs[k]
            self.obstacles[b] = eps[k].obstacles
        self.world.set_obstacles(index, [e.obstacles for e in eps])
        if self.fast is not None:
            self.fast.set_obstacles(index, [e.obstacles for e in eps])
        self._push_left[index] = 0.0
        for b in index:
            self._step_events[b] = []
        self.world.reset(index, task_pose=stack("task_pose"), q=stack("q"), target=stack("target"),
                         active=stack("active"), rng=rngs[0] if len(rngs) == 1 else None)
        self.steps[index] = 0
        self.within[index] = 0
        self.success[index] = False
        self.time_to_target[index] = np.nan
        self.clipped_total[index] = 0
        self._diverged[index] = False
        self._chain_broken[index] = False
        self._overspeed[index] = False
        self.failure_step[index] = [e.failure_step for e in eps]
        self.failure_joint[index] = [e.failure_joint if e.failure_step >= 0 else (-1, -1) for e in eps]
        self.coupled[index] = self.world.coupling()[index] == 0
        self._joined[index] = False
        self._left[index] = False
        for b in index:
            self.coupling_events[b] = []
        self._ready = True
        if self.fast is not None:
            self._snap = None
            if not self.fast.reset(index):
                raise ValueError(self._bad_draw())
            return
        self.snap = self.world.snapshot()
        if self._out_of_range(self.snap)[index].any():
            raise ValueError(self._bad_draw())
        self._errors = pos, ori = pose_errors(self.snap.target, self.snap.task_pose)
        self.prev_error[index] = self._error(pos[index], ori[index])
        self.initial_error[index] = self.prev_error[index]

    def _bad_draw(self) -> str:
        return (f"task {self.task.name}: the drawn initial state is not finite or beyond {STATE_LIMIT:g} "
                f"in magnitude; check the scenario's and the task's numbers")

    def _error(self, pos: np.ndarray, ori: np.ndarray) -> np.ndarray:
        """The reward's dimensionless pose error ``e`` from position and orientation errors."""
        r = self.task.reward
        return pos / r.position_scale + ori / r.orientation_scale

    # ------------------------------------------------------------------ stepping
    def check_actions(self, actions) -> np.ndarray:
        """Actions as a (B, n, M) float array; NaN or inf raises naming the agent."""
        a = self._action_array(actions)
        bad = ~np.isfinite(a)
        if bad.any():
            self._refuse_action(a, np.argwhere(bad)[0])
        return a

    def _action_array(self, actions) -> np.ndarray:
        if not self._ready:
            raise RuntimeError("step() called before reset(); call reset() first")
        return action_array(actions, "actions (copies, agents, joints)", (self.batch_size, self.n_agents, self.max_joints))

    def _refuse_action(self, a: np.ndarray, where) -> None:
        b, i, j = where
        copy = f" in copy {b}" if self.batch_size > 1 else ""
        raise ValueError(f"action of agent {self.agents[i]!r}{copy} is not finite (joint {j}: {a[b, i, j]})")

    def step(self, actions) -> StepResult:
        """Advance every copy by one control period with ``actions`` (B, n, M)."""
        if self._warm_step:
            return self._step(actions)
        with compile_notice():  # the first step compiles the step's kernels
            result = self._step(actions)
        self._warm_step = True
        return result

    def _step(self, actions) -> StepResult:
        if self.fast is not None:
            return self._compiled_step(actions) if self.fast.virtual else self._around_world_step(actions)
        a = self.check_actions(actions)
        active = (self.snap.active > 0) & self.coupled[..., None]  # a free arm follows its own dynamics (§12)
        a = np.where(active, a, 0.0)
        over = (a > 1.0) | (a < -1.0)
        clipped = over.sum(axis=2)
        self.clipped_total += clipped
        a = np.clip(a, -1.0, 1.0)
        self._step_world(self.scale * a)
        with np.errstate(over="ignore", invalid="ignore"):
            snap = self.world.snapshot()
        diverged = self._out_of_range(snap)
        if diverged.any():  # never let NaN or inf out: report the copy as failed, observe zeros
            self._diverged |= diverged
            for name in _OBSERVED:
                getattr(snap, name)[diverged] = 0.0
        self.snap = snap
        self._errors = pos, ori = pose_errors(snap.target, snap.task_pose)
        error = self._error(pos, ori)
        s = self.task.success
        inside = (pos < s.position_tolerance) & (ori < s.orientation_tolerance) & self.handover_done  # held after it
        self.within = np.where(inside, self.within + 1, 0)
        success = self.within >= self._hold_steps
        if s.arrival_window is not None:  # the hold must begin inside the window (early or late is not success)
            begun = np.round((self.steps - self.within + 1) * self.task.timing.control_period, 9)
            success &= (begun >= s.arrival_window[0]) & (begun <= s.arrival_window[1])
        newly = success & ~self.success
        # rounded so that 96 steps of 0.05 s read 4.8 s, not 4.800000000000001
        if newly.any():
            self.time_to_target[newly] = np.round((self.steps[newly] - self._hold_steps + 1) * self.task.timing.control_period, 9)
        self.success |= success
        self._chain_broken |= snap.constraint_error > s.max_constraint_error
        self._overspeed |= np.abs(snap.qd).max(axis=(1, 2)) > s.max_joint_speed
        failed = self.failed
        r = self.task.reward
        n_active = np.maximum(active.sum(axis=(1, 2)), 1)
        effort = (a**2).sum(axis=(1, 2)) / n_active
        progress = np.where(self._diverged, 0.0, self.prev_error - error)  # a zeroed state is no progress
        reward = r.progress * progress - r.effort * effort
        reward = reward + r.success_bonus * success - r.failure_penalty * failed
        # v1: a failed episode gives back (a fraction of) all the progress it was paid
        paid = self.initial_error - self.prev_error + progress
        reward = reward - r.failure_refund * r.progress * paid * failed
        self.prev_error = error
        terminated = success | failed
        truncated = (self.steps >= self.task.timing.max_cycles) & ~terminated
        return StepResult(reward, terminated, truncated, success, failed, clipped)

    def _step_world(self, torque: np.ndarray) -> None:
        """The world's step with ``torque`` and what surrounds it on every path but the virtual
        world's compiled one: pushes, the handover schedule and its events, the step count, the
        world's events of this step, a scheduled joint failure."""
        self._disturb()
        before = [len(ev) for ev in self.world.events]
        if self.handover is not None:
            mode_before = self.world.coupling()
            self._schedule()
        # A diverging copy (caught afterwards and reported as failed) must not spam overflow
        # warnings from inside the world.
        with np.errstate(over="ignore", invalid="ignore"):
            self.world.step(torque, planner_torque=self.action_mode == "residual")
        self.steps += 1  # in place: the compiled step holds this array
        if self.handover is not None:  # only handover tasks change who holds the object
            self._record_coupling(mode_before)
        self._step_events = [ev[k:] for ev, k in zip(self.world.events, before)]
        fail_now = self.steps == self.failure_step
        if fail_now.any():
            self.world.lock_joints(joint_mask(
                self.batch_size, self.n_agents, self.max_joints, [(b, *self.failure_joint[b]) for b in np.flatnonzero(fail_now)]))

    def _compiled_step(self, actions) -> StepResult:
        """:meth:`step` in one compiled call (:mod:`vd_env.env.compiled`); the same results."""
        a = np.ascontiguousarray(self._action_array(actions))
        mode_before = self.world.state.mode
        if self.handover is not None:  # the schedule moves arms before the step: check the actions first
            bad = _first_bad_action(a)
            if bad >= 0:
                self._refuse_action(a, np.unravel_index(bad, a.shape))
            mode_before = mode_before.copy()
            self._schedule()
        bad = self.fast.step(a, mode_before)
        if bad >= 0:
            self._refuse_action(a, np.unravel_index(bad, a.shape))
        self._snap = None
        if self.handover is not None:
            self._record_coupling(mode_before)  # the events (the kernel has set the flags)
        return StepResult(*self.fast.result())

    def _around_world_step(self, actions) -> StepResult:
        """:meth:`step` for a world that steps itself (pymunk): the actions' torques and the
        sensing, guard, reward, observation and infos compiled (:meth:`CompiledStep.act`,
        :meth:`CompiledStep.finish`), the world's step between them as :meth:`step` has it
        (:meth:`_step_world`); the same results."""
        fast = self.fast
        a = np.ascontiguousarray(self._action_array(actions))
        bad = fast.act(a)
        if bad >= 0:
            self._refuse_action(a, np.unravel_index(bad, a.shape))
        self._step_world(fast.torque)
        with np.errstate(over="ignore", invalid="ignore"):
            fast.finish(self._step_events)
        self._snap = None
        return StepResult(*fast.result())

    # ------------------------------------------------------------------ arms that leave and join (§12)
    @property
    def handover_done(self) -> np.ndarray:
        """Copies whose handover schedule is complete (B,): always True without one."""
        h = self.handover
        if h is None:
            return np.ones(self.batch_size, dtype=bool)
        return (self._joined | (h.join is None)) & (self._left | (h.leave is None))

    def _schedule(self) -> None:
        """Start the scheduled approach and release of this step (time at its start)."""
        h = self.handover
        if h is None:
            return
        t = self.steps * self.task.timing.control_period + 1e-9
        B, n = self.batch_size, self.n_agents
        mode = self.world.coupling()
        if h.join is not None:
            i, t_join = h.join
            go = (t >= t_join) & (mode[:, i] == 1) & ~self._joined
            if go.any():
                mask = np.zeros((B, n), dtype=bool)
                mask[go, i] = True
                self.world.approach(mask)
        if h.leave is not None:
            i, t_leave = h.leave
            go = (t >= t_leave) & (mode[:, i] == 0) & ~self._left & (self._joined | (h.join is None))
            if go.any():
                mask = np.zeros((B, n), dtype=bool)
                mask[go, i] = True
                self.world.release(mask)

    def _record_coupling(self, mode_before: np.ndarray) -> None:
        mode = self.world.coupling()
        self.coupled[:] = mode == 0  # in place: the compiled step holds this array
        changed = (mode_before == 0) != (mode == 0)
        for b, i in zip(*np.nonzero(changed)):
            kind = "join" if mode[b, i] == 0 else "leave"
            self.coupling_events[b].append({"t": round(float(self.steps[b] * self.task.timing.control_period), 9),
                                            "arm": int(i), "kind": kind})
            (self._joined if kind == "join" else self._left)[b] = True

    @staticmethod
    def _out_of_range(snap: WorldSnapshot) -> np.ndarray:
        """Copies (B,) with any observed quantity non-finite or beyond :data:`STATE_LIMIT`."""
        B = snap.task_pose.shape[0]
        x = np.concatenate([getattr(snap, name).reshape(B, -1) for name in _OBSERVED], axis=1)
        if -STATE_LIMIT <= x.min() and x.max() <= STATE_LIMIT:  # the usual case: two reductions (NaN fails them)
            return np.zeros(B, dtype=bool)
        with np.errstate(invalid="ignore"):
            return ~(np.abs(x) <= STATE_LIMIT).all(axis=1)

    def _disturb(self) -> None:
        """Start, continue or end random pushes on the objects (task ``physics.disturbance``;
        only worlds with an ``external_wrench``).  Drawn from each copy's episode generator."""
        spec = self.task.physics.disturbance
        wrench = self.world.external_wrench
        if spec is None or wrench is None:
            return
        dt = self.task.timing.control_period
        p_start = 1.0 - np.exp(-spec.rate * dt)
        for b in range(self.batch_size):
            if self._push_left[b] > 0:
                self._push_left[b] -= dt
                if self._push_left[b] <= 1e-12:
                    wrench[b] = 0.0
                continue
            rng = self._rngs[b]
            if rng.random() < p_start:
                angle = 2 * np.pi * rng.random()
                force = spec.force[0] + (spec.force[1] - spec.force[0]) * rng.random()
                moment = (spec.torque[0] + (spec.torque[1] - spec.torque[0]) * rng.random()) * (1 if rng.random() < 0.5 else -1)
                wrench[b] = (force * np.cos(angle), force * np.sin(angle), moment)
                self._push_left[b] = spec.duration

    @property
    def failed(self) -> np.ndarray:
        """Copies whose episode has failed: a grasp broke (physics), the closed chain opened
        past ``max_constraint_error``, a joint exceeded ``max_joint_speed``, or the state
        diverged (B,)."""
        world_failed = self.fast.world_failed if self.fast is not None else self.snap.failed
        return world_failed | self._diverged | self._chain_broken | self._overspeed

    # ------------------------------------------------------------------ observing
    def observations(self) -> np.ndarray:
        """Every agent's observation, (B, n, obs_size) float32 (see :func:`observation_layout`)."""
        if self.fast is not None:
            return self.fast.observations()
        s = self.snap
        B, n = self.batch_size, self.n_agents
        exists = self._joint_exists[None]
        sin_q = np.where(exists, np.sin(s.q), 0.0)
        cos_q = np.where(exists, np.cos(s.q), 0.0)
        offset = s.end_pose - s.task_pose[:, None, :]
        offset[..., :2] /= OFFSET_SCALE
        offset[..., 2] = wrap_angle(offset[..., 2]) / np.pi
        err = s.pose_error.copy()
        err[:, :2] /= ERROR_SCALE
        err[:, 2] /= np.pi
        vel = s.task_vel.copy()
        vel[:, :2] /= VELOCITY_SCALE
        vel[:, 2] /= ANGULAR_VELOCITY_SCALE
        base = (self._base[None] - s.task_pose[:, None, :2]) / BASE_SCALE
        obstacle = np.zeros((B, 3))
        for b in range(B):
            if self.obstacles[b]:
                obstacle[b, :2] = (self.obstacles[b][0].mean(axis=0) - s.task_pose[b, :2]) / OFFSET_SCALE
                obstacle[b, 2] = 1.0
        per_arm_shared = lambda x: np.broadcast_to(x[:, None, :], (B, n, x.shape[1]))  # noqa: E731
        obs = np.concatenate(
            [
                sin_q, cos_q, s.qd / QD_SCALE, s.active, s.tau / self.task.action.absolute_scale,
                offset, per_arm_shared(err), per_arm_shared(vel), s.lam / FORCE_SCALE, base, per_arm_shared(obstacle),
                np.broadcast_to(self._contact[None], (B, n, self._contact.shape[1])),
            ],
            axis=2,
        )
        if self.has_presence:  # absent (free) arms observe zeros and a presence flag 0
            obs = np.concatenate([obs * self.coupled[..., None], self.coupled[..., None].astype(float)], axis=2)
        with np.errstate(over="ignore", invalid="ignore"):
            obs = obs.astype(np.float32)
        bad = ~np.isfinite(obs).all(axis=(1, 2))
        if bad.any():  # a last net (the bounds above make it unreachable): fail the copy, observe zeros
            self._diverged |= bad
            obs[bad] = 0.0
        return obs

    def info_arrays(self) -> dict[str, np.ndarray]:
        """Every copy's diagnostics as arrays: the same keys, shapes and dtypes at every step,
        reset included.  (B,) float64, bool or int64, and (B, n) bool for :data:`PER_ARM_INFO`.
        ``time_to_target`` is ``inf`` until success: a number, and not NaN, because the
        checkers that compare the infos of two runs (Gymnasium's ``check_env``, PettingZoo's
        seed tests: ``data_equivalence``) never take NaN as equal to NaN.  Grasp events are
        flags *on the step they happen*: ``grasp_broke`` / ``grasp_slipped`` (per arm) and
        ``object_lost``; the full log with substep times is ``world.events[b]``."""
        if self.fast is not None:
            return self.fast.info_arrays()
        s = self.snap
        pos, ori = self._errors  # of this snapshot, computed once by reset / step
        B, n = self.batch_size, self.n_agents
        broke, slipped, lost = np.zeros((B, n), dtype=bool), np.zeros((B, n), dtype=bool), np.zeros(B, dtype=bool)
        for b, events in enumerate(self._step_events):
            for e in events:
                if e["kind"] == "lost" or e["arm"] < 0:
                    lost[b] = True
                else:
                    (broke if e["kind"] == "break" else slipped)[b, e["arm"]] = True
        return {
            "position_error": pos,
            "orientation_error": ori,
            "constraint_error": s.constraint_error.copy(),
            "energy": s.energy.copy(),
            "success": self.success.copy(),
            "failed": self.failed,
            "chain_broken": self._chain_broken.copy(),
            "overspeed": self._overspeed.copy(),
            "time_to_target": np.where(np.isnan(self.time_to_target), np.inf, self.time_to_target),
            "steps": self.steps.copy(),
            "joint_failed": (self.failure_step >= 0) & (self.steps >= self.failure_step),
            "grasp_ok": s.grasp_ok.astype(bool),
            "grasp_broke": broke,
            "grasp_slipped": slipped,
            "coupled": self.coupled.copy(),
            "object_lost": lost,
        }

    def infos(self, b: int) -> dict:
        """The diagnostics of copy ``b``: :meth:`info_arrays` at ``b`` as Python scalars
        (``float``, ``bool``, ``int``) and bool arrays (n,) for :data:`PER_ARM_INFO`."""
        if self.fast is not None:
            return self.fast.infos(b)
        return {key: value[b].copy() if key in PER_ARM_INFO else value[b].item()
                for key, value in self.info_arrays().items()}

    def agent_infos(self, b: int, clipped) -> list[dict]:
        """Each agent's ``infos`` of copy ``b`` (the parallel env's): :meth:`infos` with the agent's
        own entries of :data:`PER_ARM_INFO` as bools and its ``clipped`` count (``clipped`` (n,))."""
        if self.fast is not None:
            return self.fast.agent_infos(b, clipped)
        base = self.infos(b)
        return [{**base, **{key: bool(base[key][i]) for key in PER_ARM_INFO}, "clipped": int(clipped[i])}
                for i in range(self.n_agents)]

    # ------------------------------------------------------------------ drawing
    def scene(self, b: int, trail: np.ndarray):
        """A :class:`vd_env.render.SceneDrawing` of copy ``b``."""
        from ..render import ArmDrawing, SceneDrawing

        s = self.snap
        arms = []
        for i, arm in enumerate(self.scenario.arms):
            m = arm.n_joints
            arms.append(ArmDrawing(
                joints=joint_positions(arm.base, np.asarray(arm.links), s.q[b, i, :m]),
                contact=self.contacts[i],
                locked=s.active[b, i, :m] == 0,
                lam=s.lam[b, i],
                grasp_ok=bool(s.grasp_ok[b, i]),
                grip_load=float(s.grip_load[b, i]),
                name=arm.name,
                coupled=bool(self.coupled[b, i]),
            ))
        pos, ori = pose_errors(s.target[b], s.task_pose[b])
        text = [f"{self.task.name} ({self.world_name})  t = {s.t[b]:.2f} s",
                f"error {pos * 100:.1f} cm, {np.degrees(ori):.1f} deg" + ("  SUCCESS" if self.success[b] else "")]
        if self.coupling_events[b]:  # arms that leave and join
            text.append(", ".join(f"{self.agents[e['arm']]} {'joined' if e['kind'] == 'join' else 'left'} at {e['t']:.2f} s"
                                  for e in self.coupling_events[b]))
        contacts = self.world.contact_points(b)
        wrench = self.world.external_wrench
        if wrench is not None and np.any(wrench[b] != 0):
            text.append(f"push {np.hypot(*wrench[b, :2]):.1f} N")
        return SceneDrawing(arms=arms, object_pose=s.task_pose[b], object_size=self.scenario.object_size,
                            target_pose=s.target[b], trail=trail, text=text, obstacles=list(self.obstacles[b]),
                            contacts=contacts)

    def view(self) -> tuple[float, float, float, float]:
        """A square view enclosing every arm's current posture, the object and the target,
        with room for the motion (fixed for the episode by the caller)."""
        from ..render import auto_view

        s = self.snap
        pts = [np.asarray(arm.base[:2])[None] for arm in self.scenario.arms]
        for i, arm in enumerate(self.scenario.arms):
            pts.append(joint_positions(arm.base, np.asarray(arm.links), s.q[0, i, : arm.n_joints]))
        pts.append(s.task_pose[:1, :2] + np.array([[0.3, 0.3], [-0.3, -0.3]]))
        pts.append(s.target[:1, :2] + np.array([[0.3, 0.3], [-0.3, -0.3]]))
        return auto_view(np.concatenate(pts), margin=0.1)
