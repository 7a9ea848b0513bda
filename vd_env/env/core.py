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

The rules above exist once, in compiled code (:mod:`vd_env.env.compiled`, through
:class:`vd_env.env.fast.CompiledStep`), and every world runs the same sequence: act (actions
to torques), the world's step, finish (sensing, guard, success, reward, termination,
observation, infos).  In a world whose step is the planner's RK4 (the virtual world) the three
are one compiled call over the whole batch; in any other (pymunk) the world's own step runs
between the compiled act and finish.  ``tests/oracles/numpy_step.py`` writes the same rules
in numpy over the world's snapshot, and the tests hold the two to the same bits.

Nothing non-finite leaves: a copy any of whose observed quantities (pose, velocities, joints,
forces, torques, errors, energy) is not finite or exceeds :data:`STATE_LIMIT` in magnitude
is failed ("diverged") and observed as zeros, and the task's scales are bounded
(:data:`vd_env.tasks.spec.SCALE_RANGE`), so every observation and reward is finite in float32.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..first_use import compile_notice
from ..geometry import pose_errors
from ..kinematics import joint_positions
from ..tasks import Episode, EpisodeDrawer, TaskSpec, joint_mask
from ..validation import copies_fit, mapping, whole
from ..worlds import World, WorldSnapshot, world_class, world_names
from .compiled import first_bad_action as _first_bad_action
from .fast import CompiledStep
from .layout import CONTACT_TYPES, PER_ARM_INFO, STATE_LIMIT, observation_layout, observation_size

ACTION_MODES = ("residual", "absolute")
# the observation's scales live in .layout alone; these names are the core's own or what users import from it
__all__ = ["ACTION_MODES", "CONTACT_TYPES", "MultiArmCore", "PER_ARM_INFO", "STATE_LIMIT", "StepResult", "action_array",
           "observation_layout", "observation_size"]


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


def _world_options(world: str, options) -> dict:
    """``world_options`` checked against the keywords the world's class takes, but those the
    core passes from the task itself (``planner_dt``, ``law``: set them on the task)."""
    options = mapping(options, "world_options")
    takes = sorted(name for name, p in inspect.signature(world_class(world).__init__).parameters.items()
                   if p.kind is inspect.Parameter.KEYWORD_ONLY and name not in ("planner_dt", "law"))
    for key in options:
        if key not in takes:
            raise TypeError(f"world_options: {key!r} is not an option of the {world} world; "
                            f"it takes {', '.join(takes)}")
    return options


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
        world: a world's name (:func:`vd_env.worlds.world_names`: ``"virtual"``, ``"pymunk"``);
            default the task's ``world``.
        action_mode: ``"residual"`` (default) or ``"absolute"``.
        world_options: extra keyword arguments of the world class (over what it takes from the
            task, :meth:`vd_env.worlds.World.task_options`).
    """

    def __init__(self, task: TaskSpec, batch_size: int = 1, *, world: str | None = None, action_mode: str = "residual",
                 world_options: dict | None = None):
        world = task.world if world is None else world
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {ACTION_MODES}, got {action_mode!r}")
        if world not in world_names():
            raise ValueError(f"world must be one of {world_names()}, got {world!r}")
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
        #: the other arms whose joints each agent observes (the ``other_arms`` block): all of them
        #: where the planner keeps the arms apart (the scenario's avoidance, design doc §13), else none
        self.other_arms = n - 1 if sc.avoidance is not None else 0
        self.obs_size = observation_size(M, self.has_presence, self.other_arms)
        tm = task.timing
        options = {**world_class(world).task_options(task), **_world_options(world, world_options)}
        #: every world takes the planner's step and law (World's constructor contract) and its own options
        make_world: Callable[..., World] = world_class(world)
        with compile_notice():  # building a world may compile its kernels
            self.world = make_world(sc, B, tm.control_period, planner_dt=tm.planner_dt, law=task.law, **options)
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
        self._failure_pending = False  # some copy's episode schedules a joint failure (set at reset)
        self.time_to_target = np.full(B, np.nan)
        self.min_clearance = np.full(B, np.inf)  # smallest clearance so far (design doc §13): the info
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
        #: the compiled step: the whole step in a world whose step is the planner's RK4, around the
        #: world's own step in any other
        with compile_notice():
            self.fast: CompiledStep = CompiledStep(self)
        self._warm_reset = self._warm_step = False  # the first of each may compile (vd_env.first_use)

    @property
    def snap(self) -> WorldSnapshot | None:
        """The world's snapshot after the last reset or step (None before the first reset), built
        from the compiled step's buffers when first asked for."""
        if self._snap is None and self._ready:
            self._snap = self.fast.snapshot()
        return self._snap

    @snap.setter
    def snap(self, value: WorldSnapshot | None) -> None:
        self._snap = value

    def _snapshot(self) -> WorldSnapshot:
        """:attr:`snap` where one is needed (drawing): there is one once :meth:`reset` has run."""
        snap = self.snap
        if snap is None:
            raise RuntimeError("no snapshot before reset(); call reset() first")
        return snap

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
        self._push_left[index] = 0.0
        for b in index:
            self._step_events[b] = []
        self.world.reset(index, task_pose=stack("task_pose"), q=stack("q"), target=stack("target"),
                         active=stack("active"), rng=rngs[0] if len(rngs) == 1 else None)
        self.steps[index] = 0
        self.within[index] = 0
        self.success[index] = False
        self.time_to_target[index] = np.nan
        self.min_clearance[index] = np.inf
        self.clipped_total[index] = 0
        self._diverged[index] = False
        self._chain_broken[index] = False
        self._overspeed[index] = False
        self.failure_step[index] = [e.failure_step for e in eps]
        self.failure_joint[index] = [e.failure_joint if e.failure_step >= 0 else (-1, -1) for e in eps]
        self._failure_pending = bool((self.failure_step >= 0).any())
        self.coupled[index] = self.world.coupling()[index] == 0
        self._joined[index] = False
        self._left[index] = False
        for b in index:
            self.coupling_events[b] = []
        self._ready = True
        self._sense_reset(index)

    def _sense_reset(self, index: np.ndarray) -> None:
        """Sense, observe and score the copies ``index`` just reset (the initial error ``e_0``)."""
        self.fast.set_obstacles(index, [self.obstacles[b] for b in index])
        self._snap = None
        if not self.fast.reset(index):
            raise ValueError(self._bad_draw())

    def _bad_draw(self) -> str:
        return (f"task {self.task.name}: the drawn initial state is not finite or beyond {STATE_LIMIT:g} "
                f"in magnitude; check the scenario's and the task's numbers")

    # ------------------------------------------------------------------ stepping
    def _action_array(self, actions) -> np.ndarray:
        if not self._ready:
            raise RuntimeError("step() called before reset(); call reset() first")
        return action_array(actions, "actions (copies, agents, joints)",
                            (self.batch_size, self.n_agents, self.max_joints))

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
        return self._compiled_step(actions) if self.world.steps_in_kernel else self._around_world_step(actions)

    def _step_world(self, torque: np.ndarray) -> None:
        """The world's step with ``torque`` and what surrounds it in a world that steps itself:
        pushes, the handover schedule and its events, the step count, the world's events of this
        step, a scheduled joint failure."""
        self._disturb()
        before = [len(ev) for ev in self.world.events]
        if self.handover is not None:
            mode_before = self.world.coupling()
            self._schedule()
        self.world.step(torque, planner_torque=self.action_mode == "residual")
        self.steps += 1  # in place: the compiled step holds this array
        if self.handover is not None:  # only handover tasks change who holds the object
            self._record_coupling(mode_before)
        self._step_events = [ev[k:] for ev, k in zip(self.world.events, before, strict=True)]
        if not self._failure_pending:  # most tasks: no joint fails (spares two array operations a step)
            return
        fail_now = self.steps == self.failure_step
        if fail_now.any():
            failing = [(b, *self.failure_joint[b]) for b in np.flatnonzero(fail_now)]
            self.world.lock_joints(joint_mask(self.batch_size, self.n_agents, self.max_joints, failing))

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
        :meth:`CompiledStep.finish`), the world's step between them (:meth:`_step_world`)."""
        fast = self.fast
        a = np.ascontiguousarray(self._action_array(actions))
        bad = fast.act(a)
        if bad >= 0:
            self._refuse_action(a, np.unravel_index(bad, a.shape))
        # A diverging copy (caught by finish and reported as failed) must not spam overflow
        # warnings from inside the world.
        with np.errstate(over="ignore", invalid="ignore"):
            self._step_world(fast.torque)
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
        for b, i in zip(*np.nonzero(changed), strict=True):
            kind = "join" if mode[b, i] == 0 else "leave"
            self.coupling_events[b].append({"t": round(float(self.steps[b] * self.task.timing.control_period), 9),
                                            "arm": int(i), "kind": kind})
            (self._joined if kind == "join" else self._left)[b] = True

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
            assert rng is not None  # every copy has its generator once reset() has run
            if rng.random() < p_start:
                angle = 2 * np.pi * rng.random()
                force = spec.force[0] + (spec.force[1] - spec.force[0]) * rng.random()
                moment = (spec.torque[0] + (spec.torque[1] - spec.torque[0]) * rng.random())
                moment *= 1 if rng.random() < 0.5 else -1
                wrench[b] = (force * np.cos(angle), force * np.sin(angle), moment)
                self._push_left[b] = spec.duration

    @property
    def failed(self) -> np.ndarray:
        """Copies whose episode has failed: a grasp broke (physics), the closed chain opened
        past ``max_constraint_error``, a joint exceeded ``max_joint_speed``, or the state
        diverged (B,)."""
        return self.fast.world_failed | self._diverged | self._chain_broken | self._overspeed

    # ------------------------------------------------------------------ observing
    def observations(self) -> np.ndarray:
        """Every agent's observation, (B, n, obs_size) float32 (see :func:`observation_layout`)."""
        return self.fast.observations()

    def info_arrays(self) -> dict[str, np.ndarray]:
        """Every copy's diagnostics as arrays: the same keys, shapes and dtypes at every step,
        reset included.  (B,) float64, bool or int64, and (B, n) bool for :data:`PER_ARM_INFO`.
        ``time_to_target`` is ``inf`` until success: a number, and not NaN, because the
        checkers that compare the infos of two runs (Gymnasium's ``check_env``, PettingZoo's
        seed tests: ``data_equivalence``) never take NaN as equal to NaN.  Grasp events are
        flags *on the step they happen*: ``grasp_broke`` / ``grasp_slipped`` (per arm) and
        ``object_lost``; the full log with substep times is ``world.events[b]``."""
        return self.fast.info_arrays()

    def infos(self, b: int) -> dict:
        """The diagnostics of copy ``b``: :meth:`info_arrays` at ``b`` as Python scalars
        (``float``, ``bool``, ``int``) and bool arrays (n,) for :data:`PER_ARM_INFO`."""
        return self.fast.infos(b)

    def agent_infos(self, b: int, clipped) -> list[dict]:
        """Each agent's ``infos`` of copy ``b`` (the parallel env's): :meth:`infos` with the agent's
        own entries of :data:`PER_ARM_INFO` as bools and its ``clipped`` count (``clipped`` (n,))."""
        return self.fast.agent_infos(b, clipped)

    # ------------------------------------------------------------------ drawing
    def scene(self, b: int, trail: np.ndarray):
        """A :class:`vd_env.render.SceneDrawing` of copy ``b``."""
        from ..render import ArmDrawing, SceneDrawing

        s = self._snapshot()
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
            text.append(", ".join(
                f"{self.agents[e['arm']]} {'joined' if e['kind'] == 'join' else 'left'} at {e['t']:.2f} s"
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

        s = self._snapshot()
        pts = [np.asarray(arm.base[:2])[None] for arm in self.scenario.arms]
        for i, arm in enumerate(self.scenario.arms):
            pts.append(joint_positions(arm.base, np.asarray(arm.links), s.q[0, i, : arm.n_joints]))
        pts.append(s.task_pose[:1, :2] + np.array([[0.3, 0.3], [-0.3, -0.3]]))
        pts.append(s.target[:1, :2] + np.array([[0.3, 0.3], [-0.3, -0.3]]))
        return auto_view(np.concatenate(pts), margin=0.1)
