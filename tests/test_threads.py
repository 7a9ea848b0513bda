"""The thread policy of the batched kernels (vd_env.threads): the knob, its errors, and that
threads never change a result.  Speed is measured by ``vd-env bench --suite machine``."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from vd_env import threads
from vd_env.env.gym import MultiArmVectorEnv
from vd_env.planner import Planner
from vd_env.scenario import load_scenario


@pytest.fixture(autouse=True)
def _no_ceiling(monkeypatch):
    monkeypatch.delenv(threads.ENV_VAR, raising=False)
    threads.set_num_threads(None)
    yield
    threads.set_num_threads(None)


def test_small_batches_stay_on_one_thread_and_big_ones_share_the_cores():
    cores = numba.config.NUMBA_NUM_THREADS
    assert threads.threads_for(1) == threads.threads_for(threads.MIN_COPIES_PER_THREAD) == 1
    assert threads.threads_for(2 * threads.MIN_COPIES_PER_THREAD) == min(2, cores)
    assert threads.threads_for(10**6) == cores
    assert threads.threads_for(10**6, num_threads=1) == 1


def test_the_ceiling_comes_from_the_call_the_process_or_the_environment(monkeypatch):
    big = 10**6
    monkeypatch.setenv(threads.ENV_VAR, "1")
    assert threads.get_num_threads() == 1 and threads.threads_for(big) == 1
    threads.set_num_threads(numba.config.NUMBA_NUM_THREADS)  # the process setting wins over the environment
    assert threads.threads_for(big) == numba.config.NUMBA_NUM_THREADS
    threads.set_num_threads(None)
    assert threads.get_num_threads() == 1


@pytest.mark.parametrize("bad", [0, -2, 1.5, True, "2"])
def test_a_bad_thread_count_is_refused_naming_the_knob(bad):
    with pytest.raises(ValueError, match="num_threads must be a whole number of threads >= 1"):
        threads.set_num_threads(bad)
    with pytest.raises(ValueError, match="num_threads must be a whole number"):
        Planner(load_scenario("configs/paper_fig5.yaml"), num_threads=bad)


def test_a_bad_environment_variable_is_refused_naming_it(monkeypatch):
    monkeypatch.setenv(threads.ENV_VAR, "many")
    with pytest.raises(ValueError, match="VD_ENV_NUM_THREADS must be a whole number of threads >= 1, got 'many'"):
        threads.get_num_threads()


def test_the_env_takes_the_knob_through_world_options():
    env = MultiArmVectorEnv(4, task="Carry", world_options={"num_threads": 1})
    assert env.core.world.planner.num_threads == 1
    with pytest.raises(ValueError, match="num_threads"):
        MultiArmVectorEnv(4, task="Carry", world_options={"num_threads": 0})


def test_threads_do_not_change_a_single_bit(monkeypatch):
    """The same copies stepped by the plain-loop entry, the prange entry on one thread and on
    every thread (small chunks, so the copies are dealt out unevenly) give the same bits."""
    monkeypatch.setattr(threads, "MIN_COPIES_PER_THREAD", 4)
    monkeypatch.setattr(threads, "CHUNK_COPIES", 3)
    runs = []
    for n, prange_from in ((1, 10**9), (1, 1), (None, 1)):
        monkeypatch.setattr(threads, "PARALLEL_MIN_THREADS", prange_from)
        env = MultiArmVectorEnv(24, task="CarryFourArm", world_options={"num_threads": n})
        obs, _ = env.reset(seed=5)
        rng = np.random.default_rng(0)
        trace = [obs]
        for _ in range(40):
            obs, reward, term, trunc, _ = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape))
            trace += [obs, reward, term, trunc]
        runs.append(trace)
    for other in runs[1:]:
        for a, b in zip(runs[0], other, strict=True):
            np.testing.assert_array_equal(a, b)


def test_one_thread_never_starts_numbas_threading_layer():
    """A process that only runs small batches must stay fork-safe: the layer is not started."""
    import subprocess
    import sys

    code = ("import numpy as np\nfrom vd_env.env.gym import MultiArmVectorEnv\n"
            "env = MultiArmVectorEnv(8, task='Carry'); env.reset(seed=0)\n"
            "for _ in range(3): env.step(np.zeros(env.action_space.shape))\n"
            "from numba.np.ufunc import parallel\nprint(parallel._is_initialized)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "False"
