"""WorkerVectorEnv: copies stepped in worker processes equal one in-process vector env."""

from __future__ import annotations

import numpy as np
import pytest

from vd_env.env.gym import MultiArmVectorEnv
from vd_env.env.workers import WorkerError, WorkerVectorEnv


def _same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    else:
        np.testing.assert_array_equal(a, b)


def test_workers_equal_one_vector_env_step_for_step_through_autoresets():
    kwargs = dict(task="CarryPhysics", max_cycles=30)  # short episodes: autoresets inside the run
    ref = MultiArmVectorEnv(5, **kwargs)
    env = WorkerVectorEnv(5, workers=2, **kwargs)
    try:
        assert env.groups == [(0, 2), (2, 5)] or env.groups == [(0, 3), (3, 5)]
        assert env.single_observation_space == ref.single_observation_space
        assert env.action_space.shape == ref.action_space.shape
        for got, want in zip(env.reset(seed=7), ref.reset(seed=7), strict=True):
            _same(got, want)
        rng = np.random.default_rng(0)
        done = 0
        for _ in range(70):
            a = (0.2 * rng.uniform(-1, 1, ref.action_space.shape)).astype(np.float32)
            got, want = env.step(a), ref.step(a)
            for x, y in zip(got, want, strict=True):
                _same(x, y)
            done += int(np.sum(want[2] | want[3]))
        assert done >= 5  # every copy ended at least once and was reset by its worker
        for got, want in zip(env.reset(seed=[1, 2, 3, 4, 5]), ref.reset(seed=[1, 2, 3, 4, 5]), strict=True):
            _same(got, want)
    finally:
        env.close()
        ref.close()
    assert env.closed


def test_workers_refuse_bad_arguments_and_report_a_worker_failure():
    with pytest.raises(ValueError, match="workers"):
        WorkerVectorEnv(2, workers=3, task="CarryPhysics")
    with pytest.raises(ValueError, match="num_envs"):
        WorkerVectorEnv(0, task="CarryPhysics")
    with pytest.raises(WorkerError, match="NoSuchTask"):
        WorkerVectorEnv(2, workers=2, task="NoSuchTask")
    env = WorkerVectorEnv(2, workers=1, task="CarryPhysics")
    try:
        env.reset(seed=0)
        with pytest.raises(ValueError, match="one row per copy"):
            env.step(np.zeros((3,) + env.single_action_space.shape, np.float32))
        with pytest.raises(WorkerError, match="not finite"):
            env.step(np.full(env.action_space.shape, np.nan, np.float32))
    finally:
        env.close()
