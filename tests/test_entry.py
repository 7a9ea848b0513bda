"""Kernels called through their entry points (vd_env.entry.Bound): the same results as through
numba's dispatcher, arguments of another type never misread, and the env's bound buffers always
the arrays the core and the world update."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from numba import njit

from vd_env.entry import Bound
from vd_env.env.core import MultiArmCore
from vd_env.tasks import make_task


@njit(cache=False)
def _weighted_sum(x, w, table, scale):
    out = 0.0
    for i in range(x.shape[0]):
        out += x[i] * w * table[i, 0]
    return out * scale


def _bound():
    return Bound(_weighted_sum, (np.arange(1.0, 4.0)[:, None] * np.ones((3, 2)), 2.0), ((np.float64, 1), float))


def test_bound_call_equals_the_dispatcher():
    bound = _bound()
    x = np.array([0.5, -1.0, 3.0])
    assert bound(x, 1.5) == _weighted_sum(x, 1.5, *bound.fixed) == pytest.approx(2 * 1.5 * (0.5 - 2.0 + 9.0))
    assert bound._entry is not None  # the second call goes through the entry point
    assert bound(x, 1.5) == _weighted_sum(x, 1.5, *bound.fixed)


@pytest.mark.parametrize("x, w", [
    (np.array([1, 2, 3]), 1.0),                      # integers: the entry point would read them as floats
    (np.arange(6.0)[::2], 1.0),                      # not C ordered
    (np.ones((3, 1)), 1.0),                          # another rank
    (np.ones(3, dtype=np.float32), 1.0),             # another float
    (np.ones(3), 2),                                 # an int where a float is bound
], ids=["int64", "strided", "rank2", "float32", "int-scalar"])
def test_an_argument_of_another_type_goes_through_the_dispatcher(x, w):
    bound = _bound()
    bound(np.ones(3), 1.0)  # the entry point is looked up
    if x.ndim == 2:
        with pytest.raises(Exception):  # noqa: B017 - numba's typing error: the kernel takes a vector
            bound(x, w)
        return
    assert bound(x, w) == pytest.approx(float(np.sum(x.astype(float) * w * np.arange(1.0, 4.0))) * 2.0)


@njit(cache=False)
def _weighted_sum_packed(*args):
    return _weighted_sum(*args[:-1], *args[-1].args)


def test_a_packed_kernel_reads_the_live_arrays_through_one_record():
    """With a packed twin the fixed arguments are converted once, into one record that holds the
    same memory: the result equals the dispatcher's, and a later in-place write is seen."""
    table = np.arange(1.0, 4.0)[:, None] * np.ones((3, 2))
    bound = Bound(_weighted_sum, (table, 2.0), ((np.float64, 1), float), _weighted_sum_packed)
    x = np.array([0.5, -1.0, 3.0])
    assert bound(x, 1.5) == _weighted_sum(x, 1.5, table, 2.0)
    assert bound._record is not None and bound._entry is not None
    table[:, 0] = [4.0, 5.0, 6.0]  # in place, as the core and the world write their buffers
    assert bound(x, 1.5) == _weighted_sum(x, 1.5, table, 2.0) == pytest.approx(2 * 1.5 * (2.0 - 5.0 + 18.0))
    clone = pickle.loads(pickle.dumps(bound))
    assert clone._record is None and clone._entry is None  # process-local: packed again on first use
    assert clone(x, 1.5) == bound(x, 1.5)
    clone.fixed[0][:, 0] = 0.0  # the clone's record holds the clone's own arrays
    assert clone(x, 1.5) == 0.0 and bound(x, 1.5) != 0.0


@njit(cache=False)
def _pick(b, flag, table):
    return table[b] if flag else -table[b]


def test_bound_int_and_bool_scalars_are_checked():
    """An int or bool per-call scalar goes through the entry point only when it is that Python type
    (an int within int64): a bool where an int is bound, a numpy integer, or an int beyond int64
    goes through the dispatcher."""
    table = np.array([1.5, 2.5, 3.5])
    bound = Bound(_pick, (table,), (int, bool))
    assert bound(1, True) == 2.5 and bound._entry is not None
    assert bound(2, False) == -3.5
    assert not bound._fits((True, True))  # a bool is not an int here: the dispatcher would take it
    assert not bound._fits((np.int64(1), True)) and bound(np.int64(1), True) == 2.5
    assert not bound._fits((2**63, True)) and not bound._fits((1, 1))


def test_read_only_array_goes_through_the_dispatcher():
    bound = _bound()
    bound(np.ones(3), 1.0)
    x = np.ones(3)
    x.setflags(write=False)
    assert bound(x, 1.0) == pytest.approx(12.0)


def test_a_pickled_bound_kernel_looks_its_entry_up_again():
    bound = _bound()
    bound(np.ones(3), 1.0)
    clone = pickle.loads(pickle.dumps(bound))
    assert clone._entry is None
    assert clone(np.ones(3), 1.0) == bound(np.ones(3), 1.0)


def _bound_buffers_are_live(core: MultiArmCore) -> None:
    """Every array the env's bound kernels hold is the one the core, the world or the planner use."""
    fast, world = core.fast, core.world
    state, book = fast._act_kernel.fixed[0], fast._act_kernel.fixed[3]
    for name in state._fields:
        assert getattr(state, name) is getattr(world.state, name), name
    live_book = fast._book()
    for name in book._fields:
        assert getattr(book, name) is getattr(live_book, name), name
    assert fast._act_kernel.fixed[1] is world.planner._params
    for kernel in (fast._finish_kernel, fast._reset_kernel, *fast._step_kernels):
        assert any(x is state for x in kernel.fixed) and any(x is book for x in kernel.fixed)


@pytest.mark.parametrize("world", ["virtual", "pymunk"])
def test_the_env_kernels_stay_bound_to_the_live_buffers(world):
    core = MultiArmCore(make_task("CarryPhysics"), 2, world=world)
    core.reset(np.arange(2), [np.random.default_rng(s) for s in (1, 2)])
    for _ in range(3):
        core.step(np.zeros((2, core.n_agents, core.max_joints)))
    core.reset(np.array([1]), [np.random.default_rng(3)])
    _bound_buffers_are_live(core)
    clone = pickle.loads(pickle.dumps(core))
    _bound_buffers_are_live(clone)
    a = np.full((2, core.n_agents, core.max_joints), 0.3)
    r1, r2 = core.step(a), clone.step(a)
    np.testing.assert_array_equal(r1.reward, r2.reward)
    np.testing.assert_array_equal(core.observations(), clone.observations())
    if world == "pymunk":
        plan = core.world._planning()
        assert plan.fixed[3] is core.world.state.q and plan.fixed[22] is core.world.planner._params
