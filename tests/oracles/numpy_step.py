"""The environment step's rules in numpy, around any world's own ``step`` and ``snapshot``.

The package computes success, reward, termination, the divergence guard, observations and
infos once, in compiled code (:mod:`vd_env.env.compiled`).  This is the same arithmetic written
plainly over the world's :class:`~vd_env.worlds.WorldSnapshot`, in numpy, operation for
operation, so the two give the same bits (``tests/test_compiled_step.py``).  It is the compiled
step's specification, not a second path: nothing in the package imports it.

    core = NumpyStepCore(task, batch_size)            # a MultiArmCore whose step is this one
    with numpy_step(monkeypatch): env = parallel_env(...)   # envs built on it
"""

from __future__ import annotations

import contextlib

import numpy as np

from vd_env.env import core as core_module
from vd_env.env.core import MultiArmCore, StepResult
from vd_env.env.layout import (
    ANGULAR_VELOCITY_SCALE,
    BASE_SCALE,
    ERROR_SCALE,
    FORCE_SCALE,
    OFFSET_SCALE,
    PER_ARM_INFO,
    QD_SCALE,
    STATE_LIMIT,
    VELOCITY_SCALE,
)
from vd_env.geometry import pose_errors, wrap_angle
from vd_env.kinematics import joint_positions
from vd_env.worlds import WorldSnapshot

#: What the divergence guard checks, and zeroes in a diverged copy.
OBSERVED = ("task_pose", "task_vel", "q", "qd", "lam", "tau", "end_pose", "pose_error", "constraint_error", "energy",
            "grip_load")


def out_of_range(snap: WorldSnapshot) -> np.ndarray:
    """Copies (B,) with any observed quantity non-finite or beyond :data:`STATE_LIMIT`."""
    B = snap.task_pose.shape[0]
    x = np.concatenate([getattr(snap, name).reshape(B, -1) for name in OBSERVED], axis=1)
    if -STATE_LIMIT <= x.min() and x.max() <= STATE_LIMIT:  # the usual case: two reductions (NaN fails them)
        return np.zeros(B, dtype=bool)
    with np.errstate(invalid="ignore"):
        return ~(np.abs(x) <= STATE_LIMIT).all(axis=1)


class NumpyStepCore(MultiArmCore):
    """:class:`~vd_env.env.core.MultiArmCore` with the step's rules in numpy over the world's
    snapshot: the world steps itself (the virtual world through the planner's Python entry)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.fast = None  # every rule below, none compiled
        self._min_clearance = np.full(self.batch_size, np.inf)

    @property
    def snap(self) -> WorldSnapshot | None:
        return self._snap

    @snap.setter
    def snap(self, value: WorldSnapshot | None) -> None:
        self._snap = value

    def _sense_reset(self, index: np.ndarray) -> None:
        self.snap = self.world.snapshot()
        if out_of_range(self.snap)[index].any():
            raise ValueError(self._bad_draw())
        self._errors = pos, ori = pose_errors(self.snap.target, self.snap.task_pose)
        self.prev_error[index] = self._error(pos[index], ori[index])
        self.initial_error[index] = self.prev_error[index]
        # the clearance is the planner's geometry (as the snapshot's energy is): its running minimum
        self._min_clearance[index] = self.world.planner.smallest_clearance(self.world.state)[index]

    def _error(self, pos: np.ndarray, ori: np.ndarray) -> np.ndarray:
        r = self.task.reward
        return pos / r.position_scale + ori / r.orientation_scale

    def _step(self, actions) -> StepResult:
        a = self._action_array(actions)
        bad = ~np.isfinite(a)
        if bad.any():
            self._refuse_action(a, np.argwhere(bad)[0])
        active = (self.snap.active > 0) & self.coupled[..., None]  # a free arm follows its own dynamics (§12)
        a = np.where(active, a, 0.0)
        over = (a > 1.0) | (a < -1.0)
        clipped = over.sum(axis=2)
        self.clipped_total += clipped
        a = np.clip(a, -1.0, 1.0)
        with np.errstate(over="ignore", invalid="ignore"):  # as the core's step (a diverging copy warns nothing)
            self._step_world(self.scale * a)
            snap = self.world.snapshot()
        diverged = out_of_range(snap)
        if diverged.any():  # never let NaN or inf out: report the copy as failed, observe zeros
            self._diverged |= diverged
            for name in OBSERVED:
                getattr(snap, name)[diverged] = 0.0
        self.snap = snap
        self._min_clearance = np.minimum(self._min_clearance, self.world.planner.smallest_clearance(self.world.state))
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
            self.time_to_target[newly] = np.round(
                (self.steps[newly] - self._hold_steps + 1) * self.task.timing.control_period, 9
            )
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

    @property
    def failed(self) -> np.ndarray:
        return self.snap.failed | self._diverged | self._chain_broken | self._overspeed

    def _other_arm_joints(self, s) -> np.ndarray:
        """The ``other_arms`` block (B, n, 2 M (n - 1)): every other arm's joint positions after its
        base, minus the task point, / OFFSET_SCALE, zero at padding."""
        B, n, M = self.batch_size, self.n_agents, self.max_joints
        joints = np.zeros((B, n, M, 2))
        for b in range(B):
            for j, arm in enumerate(self.scenario.arms):
                pts = joint_positions(arm.base, np.asarray(arm.links), s.q[b, j, : arm.n_joints])[1:]
                joints[b, j, : arm.n_joints] = (pts - s.task_pose[b, :2]) / OFFSET_SCALE
        return np.stack([joints[:, [j for j in range(n) if j != i]].reshape(B, -1) for i in range(n)], axis=1)

    def observations(self) -> np.ndarray:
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
            ] + ([self._other_arm_joints(s)] if self.other_arms else []),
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
            "min_clearance": self._min_clearance.copy(),
        }

    def infos(self, b: int) -> dict:
        return {key: value[b].copy() if key in PER_ARM_INFO else value[b].item()
                for key, value in self.info_arrays().items()}

    def agent_infos(self, b: int, clipped) -> list[dict]:
        base = self.infos(b)
        return [{**base, **{key: bool(base[key][i]) for key in PER_ARM_INFO}, "clipped": int(clipped[i])}
                for i in range(self.n_agents)]


@contextlib.contextmanager
def numpy_step(monkeypatch):
    """Within it, the PettingZoo, Gymnasium and vector envs are built on :class:`NumpyStepCore`."""
    from vd_env.env import gym, parallel

    with monkeypatch.context() as m:
        for module in (core_module, gym, parallel):
            m.setattr(module, "MultiArmCore", NumpyStepCore)
        yield
