"""Run one scenario and record every step: the arrays behind ``vd-env plan`` and the figures."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import cast

import numpy as np

from ..first_use import compile_notice
from ..scenario import Scenario
from .planner import Law, Planner


@dataclass
class Trajectory:
    """A run sampled at every integration step, t = 0 included (N samples).

    Joint arrays are padded to the longest arm: ``q``/``qd`` with NaN, ``lam``/``tau`` with 0.
    """

    t: np.ndarray  # (N,)
    task_pose: np.ndarray  # (N, 3)
    task_vel: np.ndarray  # (N, 3)
    q: np.ndarray  # (N, arms, max joints), NaN-padded
    qd: np.ndarray  # (N, arms, max joints), NaN-padded
    lam: np.ndarray  # (N, arms, 3), zero-padded for point contacts
    tau: np.ndarray  # (N, arms, max joints), zero-padded
    energy: np.ndarray  # (N,) the law's energy function
    paper_energy: np.ndarray  # (N,) the paper's H (eqs. 24-28)
    constraint_error: np.ndarray  # (N,) m, largest end-point-to-object distance
    orientation_error: np.ndarray  # (N,) rad, rigid and relative arms
    internal_force: np.ndarray  # (N, arms, 3) squeeze part of lambda
    sigma_min: np.ndarray  # (N, arms) smallest singular value of H J
    condition: np.ndarray  # (N, arms) condition number of A A^T
    damping: np.ndarray  # (N, arms) mu^2 of the damped inverse
    end_pose: np.ndarray  # (N, arms, 3)
    pose_error: np.ndarray  # (N, 3) target - task pose, angle wrapped
    target: np.ndarray  # (3,)

    def save(self, path: str | Path, **metadata: str) -> None:
        """Write every array to a compressed ``.npz``; string metadata is stored too."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self)}
        arrays.update({k: np.array(v) for k, v in metadata.items()})
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        with np.load(path) as data:
            return cls(**{f.name: data[f.name] for f in fields(cls)})


#: Largest closed-chain error (m) a plan may show and still count as one: a micrometre, ten
#: million times what the projection leaves on the paper's cases (2.4e-13 m) and far below
#: anything physical. A relative arm driven through a singular posture opens the chain by
#: millimetres to centimetres; ``vd-env plan`` then exits non-zero and ``vd-env check`` says so.
CHAIN_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ChainVerdict:
    """What a run did to its closed chains, and the singular postures it passed."""

    worst_error: float  # m
    worst_time: float  # s
    #: per arm, (smallest sigma_min of H J along the run, the time it was reached)
    sigma_min: dict[str, tuple[float, float]]
    #: the planner's singular-value floor (``singularity.threshold``)
    floor: float

    @property
    def held(self) -> bool:
        return self.worst_error <= CHAIN_TOLERANCE

    def singular_arms(self) -> dict[str, tuple[float, float]]:
        """The arms whose ``sigma_min`` fell below the floor somewhere along the run."""
        return {arm: v for arm, v in self.sigma_min.items() if v[0] < self.floor}


def chain_verdict(scenario: Scenario, traj: Trajectory) -> ChainVerdict:
    """The closed-chain error and the singular postures of ``traj``, a run of ``scenario``."""
    k = int(np.argmax(traj.constraint_error))
    sigma = {}
    for i, arm in enumerate(scenario.arms):
        j = int(np.argmin(traj.sigma_min[:, i]))
        sigma[arm.name] = (float(traj.sigma_min[j, i]), float(traj.t[j]))
    return ChainVerdict(float(traj.constraint_error[k]), float(traj.t[k]), sigma, float(scenario.singularity.threshold))


def simulate(
    scenario: Scenario,
    *,
    duration: float | None = None,
    dt: float | None = None,
    law: str = "paper",
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Integrate ``scenario`` for ``duration`` seconds and record diagnostics at every step.

    Args:
        duration: simulated time (default ``scenario.duration``).
        dt: integration step (default ``scenario.dt``).
        law: see :class:`~vd_env.planner.Planner`.
        progress: called as ``progress(done, total)`` every few hundred steps.

    Raises :class:`~vd_env.planner.PlannerDivergence` if the run leaves the finite numbers.
    """
    # law: a caller's string; the Planner refuses one it does not know, naming the laws
    planner = Planner(scenario, law=cast(Law, law), dt=dt)
    duration = float(scenario.duration if duration is None else duration)
    if not np.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    n_steps = int(round(duration / planner.dt))
    if n_steps < 1:
        raise ValueError(f"duration {duration:g} s is shorter than one step of dt = {planner.dt:g} s")
    state = planner.initial_state()
    N, M = n_steps + 1, scenario.max_joints
    pad = np.arange(M)[None, :] >= np.array([a.n_joints for a in scenario.arms])[:, None]

    rec: dict[str, np.ndarray] = {}

    def record(k: int) -> None:
        d = planner.diagnostics(state)
        values = {
            "t": state.t[0],
            "task_pose": state.task_pose[0],
            "task_vel": state.task_vel[0],
            "q": np.where(pad, np.nan, state.q[0]),
            "qd": np.where(pad, np.nan, state.qd[0]),
            "lam": d.lam[0],
            "tau": d.tau[0],
            "energy": d.energy[0],
            "paper_energy": d.paper_energy[0],
            "constraint_error": d.constraint_error[0],
            "orientation_error": d.orientation_error[0],
            "internal_force": d.internal_force[0],
            "sigma_min": d.sigma_min[0],
            "condition": d.condition[0],
            "damping": d.damping[0],
            "end_pose": d.end_pose[0],
            "pose_error": d.pose_error[0],
        }
        for key, value in values.items():
            if key not in rec:
                rec[key] = np.empty((N,) + np.shape(value))
            rec[key][k] = value

    every = max(1, n_steps // 50)
    # a diverging run overflows on its way to inf: record() raises PlannerDivergence (naming
    # the time and the arm) at the first non-finite state, without a trail of warnings
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            if k > 1:
                planner.step(state)
                record(k)
            else:  # the first diagnostics and step compile the kernels (a notice if that takes long)
                with compile_notice():
                    if k:
                        planner.step(state)
                    record(k)
            if k and progress is not None and (k % every == 0 or k == n_steps):
                progress(k, n_steps)
    return Trajectory(target=np.array(scenario.target, dtype=float), **rec)
