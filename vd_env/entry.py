"""Calling a compiled kernel without numba's per-call type dispatch.

Every call of a numba function first works out the numba type of each argument (to pick the
compiled specialisation), then converts the arguments to native values.  For the env's
kernels, whose arguments are named tuples of some 60-90 arrays, the first part costs 8-20 us
a call (measured on ``act_batch`` and ``finish_batch``: 12 and 22 us through the dispatcher,
3.6 and ~6 us through the entry point), more than the kernels' own work on one copy.  A
:class:`Bound` kernel looks its specialisation up once and then calls the machine-code entry
point directly.

The entry point checks nothing: given an array of another dtype, rank or layout it would read
the memory wrongly.  So a bound kernel is only for arguments whose types cannot change: the
persistent buffers a :class:`~vd_env.env.fast.CompiledStep` allocates once (their named tuples
are built once too), plus the per-call arrays listed in ``checked``, whose dtype, rank and
C order are checked at every call (an argument that fails goes through the dispatcher, which
compiles for it as usual).  Entry points are process-local: a bound kernel drops them when it
is pickled and looks them up again on its first call.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np

_INT64 = 2**63


class Bound:
    """``dispatcher`` called with fixed arguments ``fixed`` after the per-call ones.

    Args:
        dispatcher: a numba ``@njit`` function.
        fixed: the arguments that follow the per-call ones, the same objects at every call.
        checked: per per-call argument, ``(dtype, ndim)`` of the array it must be (C ordered,
            aligned and writeable), or ``float``, ``int`` or ``bool`` for a Python scalar of
            that type (an ``int`` within int64, numba's type for it).
    """

    def __init__(self, dispatcher, fixed: tuple, checked: tuple[tuple[Any, int] | type, ...]):
        self.dispatcher = dispatcher
        self.fixed = fixed
        #: per per-call argument: the Python scalar type, else the array's (dtype, ndim)
        self.checked: tuple[tuple[np.dtype, int] | type, ...] = tuple(
            c if c in (float, int, bool) else (np.dtype(c[0]), int(c[1])) for c in checked)  # type: ignore[index]
        self._entry: Callable | None = None

    def _fits(self, head: tuple) -> bool:
        for a, check in zip(head, self.checked, strict=True):
            if type(check) is type:
                if type(a) is not check or (check is int and not -_INT64 <= cast(int, a) < _INT64):
                    return False
            elif not (type(a) is np.ndarray and a.ndim == check[1] and a.dtype == check[0]  # type: ignore[index]
                      and a.flags.carray):  # C ordered, aligned and writeable
                return False
        return True

    def __call__(self, *head):
        if not self._fits(head):
            return self.dispatcher(*head, *self.fixed)
        entry = self._entry
        if entry is None:
            args = head + self.fixed
            sig = tuple(self.dispatcher.typeof_pyval(a) for a in args)
            if sig not in self.dispatcher.overloads:
                self.dispatcher.compile(sig)  # or load it from numba's cache
            entry = self._entry = self.dispatcher.overloads[sig].entry_point
        return entry(*head, *self.fixed)

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_entry": None}
