"""A vector env whose copies step in worker processes: for the physics world, whose copies
(one pymunk space each) step one after another in one process.

:class:`WorkerVectorEnv` splits ``num_envs`` copies into ``workers`` contiguous groups; each
worker process holds one :class:`~vd_env.env.gym.MultiArmVectorEnv` of its group and steps it
when told.  Seeds, autoreset (Gymnasium's ``NEXT_STEP``), observations, rewards and infos are
those of a single ``MultiArmVectorEnv`` of ``num_envs`` copies, which it equals step for step
(copy ``i`` of ``reset(seed=s)`` is seeded with ``s + i`` in whichever worker it lives).

Example::

    from vd_env.env.workers import WorkerVectorEnv
    env = WorkerVectorEnv(8, task="CarryPhysics", workers=2)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
    env.close()

Each step sends every worker its actions and gathers the results through pipes (pickled
arrays): worth it when a worker's share of a step costs far more than that (pymunk copies,
~0.3-0.5 ms each), not for the virtual world, whose whole batch is one compiled call.
"""

from __future__ import annotations

import multiprocessing as mp
import numbers
import os
import traceback
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .view import RENDER_FPS


def _worker(conn, num_envs: int, kwargs: dict) -> None:
    """A worker's loop: build its vector env, then answer commands until told to close.  A
    command that raises is reported to the parent (which raises it) and the worker goes on,
    as an in-process env would; a failure to build ends it."""
    from .gym import MultiArmVectorEnv

    def report(exc):
        conn.send(("error", (type(exc).__name__, str(exc), traceback.format_exc())))

    try:
        env = MultiArmVectorEnv(num_envs, **kwargs)
    except Exception as exc:
        report(exc)
        conn.close()
        return
    conn.send(("ok", (env.single_observation_space, env.single_action_space)))
    try:
        while True:
            cmd, arg = conn.recv()
            if cmd == "close":
                conn.send(("ok", None))
                break
            try:
                if cmd == "step":
                    out = env.step(arg)
                elif cmd == "reset":
                    out = env.reset(seed=arg[0], options=arg[1])
                else:  # "render"
                    out = env.render()
            except Exception as exc:
                report(exc)
            else:
                conn.send(("ok", out))
    except (KeyboardInterrupt, EOFError, BrokenPipeError):  # pragma: no cover - the parent went away
        pass
    finally:
        env.close()
        conn.close()


class WorkerError(RuntimeError):
    """A worker process failed; the message carries its traceback."""


class WorkerVectorEnv(VectorEnv):
    """``num_envs`` copies of a task stepped in ``workers`` processes (see the module docstring).

    Args:
        num_envs: copies.
        workers: processes (default: as many as CPUs, at most ``num_envs``); copies are split
            into contiguous groups as even as possible.
        context: a :mod:`multiprocessing` start method (``"fork"``, ``"spawn"``,
            ``"forkserver"``) or None for the platform's default.
        **kwargs: passed to every worker's :class:`~vd_env.env.gym.MultiArmVectorEnv`
            (``task``, ``world``, ``action_mode``, ``render_mode``, ``max_cycles``, task
            overrides ...); they must pickle.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": RENDER_FPS, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, *, workers: int | None = None, context: str | None = None, **kwargs):
        if isinstance(num_envs, (bool, np.bool_)) or not isinstance(num_envs, numbers.Integral) or num_envs < 1:
            raise ValueError(f"num_envs must be a whole number of copies, at least 1, got {num_envs!r}")
        workers = min(int(num_envs), os.cpu_count() or 1) if workers is None else workers
        if (isinstance(workers, (bool, np.bool_)) or not isinstance(workers, numbers.Integral)
                or not 1 <= workers <= num_envs):
            raise ValueError(f"workers must be a whole number from 1 to num_envs ({num_envs}), got {workers!r}")
        self.num_envs = int(num_envs)
        self.render_mode = kwargs.get("render_mode")
        bounds = np.linspace(0, self.num_envs, int(workers) + 1).round().astype(int)
        #: each worker's copies [lo, hi)
        self.groups: list[tuple[int, int]] = [(int(lo), int(hi))
                                              for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)]
        ctx = mp.get_context(context)
        self._conns: list[Connection] = []
        self._procs: list[BaseProcess] = []
        self.closed = False
        try:
            for lo, hi in self.groups:
                parent, child = ctx.Pipe()
                proc = ctx.Process(target=_worker, args=(child, hi - lo, kwargs), daemon=True)
                proc.start()
                child.close()
                self._conns.append(parent)
                self._procs.append(proc)
            spaces = self._gather()
        except BaseException:
            self.close()
            raise
        self.single_observation_space, self.single_action_space = spaces[0]
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    # ------------------------------------------------------------------ plumbing
    def _gather(self) -> list:
        results, error = [], None
        for conn in self._conns:
            try:
                status, value = conn.recv()
            except EOFError:
                status, value = "error", ("EOFError", "the worker died", "")
            if status == "error" and error is None:
                error = value
            results.append(value)
        if error is not None:
            name, message, trace = error
            raise WorkerError(f"a worker failed: {name}: {message}\n{trace}")
        return results

    def _split_seeds(self, seed) -> list:
        if seed is None:
            return [None] * len(self.groups)
        if isinstance(seed, numbers.Integral) and not isinstance(seed, (bool, np.bool_)):
            return [[int(seed) + i for i in range(lo, hi)] for lo, hi in self.groups]
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != self.num_envs:
                raise ValueError(f"seed list must have {self.num_envs} entries, got {len(seed)}")
            return [list(seed[lo:hi]) for lo, hi in self.groups]
        raise TypeError(f"seed must be None, an int or a list of {self.num_envs} ints (or None), "
                        f"got {type(seed).__name__}")

    @staticmethod
    def _concat_infos(parts: list) -> dict:
        return {key: np.concatenate([p[key] for p in parts]) for key in parts[0]}

    # ------------------------------------------------------------------ VectorEnv API
    def reset(self, *, seed=None, options: dict | None = None):
        for conn, seeds in zip(self._conns, self._split_seeds(seed), strict=True):
            conn.send(("reset", (seeds, options)))
        parts = self._gather()
        return np.concatenate([p[0] for p in parts]), self._concat_infos([p[1] for p in parts])

    def step(self, actions):
        actions = np.asarray(actions)
        if actions.shape[:1] != (self.num_envs,):
            raise ValueError(f"actions must have one row per copy ({self.num_envs}), got shape {actions.shape}")
        for conn, (lo, hi) in zip(self._conns, self.groups, strict=True):
            conn.send(("step", actions[lo:hi]))
        parts = self._gather()
        obs, reward, terminated, truncated = (np.concatenate([p[k] for p in parts]) for k in range(4))
        return obs, reward, terminated, truncated, self._concat_infos([p[4] for p in parts])

    def render(self):
        """An ``rgb_array`` frame of copy 0 (drawn by its worker)."""
        if self.render_mode != "rgb_array":
            gymnasium.logger.warn("render() needs render_mode='rgb_array'")
            return None
        self._conns[0].send(("render", None))
        status, value = self._conns[0].recv()
        if status == "error":
            raise WorkerError(f"a worker failed: {value[0]}: {value[1]}\n{value[2]}")
        return value

    def close_extras(self, **kwargs):
        for conn in self._conns:
            try:
                conn.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for conn in self._conns:
            try:
                if conn.poll(5):
                    conn.recv()
            except (EOFError, OSError):
                pass
            conn.close()
        for proc in self._procs:
            proc.join(5)
            if proc.is_alive():  # pragma: no cover - a stuck worker
                proc.terminate()
                proc.join(1)
        self._conns, self._procs = [], []

    def __del__(self):
        if not getattr(self, "closed", True):
            try:
                self.close()
            except Exception:  # pragma: no cover - interpreter shutdown
                pass
