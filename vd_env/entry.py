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

Even through the entry point each array is still converted from Python at every call (~0.2 us
an array: 22 of the 26 us of ``finish_batch`` on one copy, whose work is ~4 us).  So a kernel
with a *packed* entry (a twin compiled function, ``*args`` ending in one :class:`Packed`
record) gets its fixed arguments packed once into that record, and each call converts the
per-call arguments and one record.  The record holds the same arrays (their memory, not copies),
so what the core and the world write in place the kernel reads, as before.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np
from numba import njit, types
from numba.core.extending import overload
from numba.experimental import structref

_INT64 = 2**63


@structref.register
class PackedType(types.StructRef):
    """numba's type of a :class:`Packed` record: one field, ``args``, the tuple of fixed arguments."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(t)) for name, t in fields)


class Packed(structref.StructRefProxy):
    """A kernel's fixed arguments in one compiled record (:func:`pack`): converted from Python as
    one object, not one per array.  Only compiled code reads it (``record.args``)."""


structref.define_boxing(PackedType, Packed)


def _new_packed(args):  # typed by its overload below; never called from Python
    raise NotImplementedError


@overload(_new_packed)
def _new_packed_impl(args):
    record_type = PackedType([("args", args)])

    def impl(args):
        record = structref.new(record_type)  # type: ignore[call-arg,var-annotated]  # numba's intrinsic
        record.args = args
        return record

    return impl


@njit(cache=True)
def pack(args):
    """``args`` (a tuple) as a :class:`Packed` record holding the same arrays."""
    return _new_packed(args)


class Bound:
    """``dispatcher`` called with fixed arguments ``fixed`` after the per-call ones.

    Args:
        dispatcher: a numba ``@njit`` function.
        fixed: the arguments that follow the per-call ones, the same objects at every call.
        checked: per per-call argument, ``(dtype, ndim)`` of the array it must be (C ordered,
            aligned and writeable), or ``float``, ``int`` or ``bool`` for a Python scalar of
            that type (an ``int`` within int64, numba's type for it).
        packed: the kernel's twin that takes the per-call arguments and then ``fixed`` as one
            :class:`Packed` record (``f(*args)`` calling ``dispatcher(*args[:-1], *args[-1].args)``),
            or None to pass ``fixed`` argument by argument.
    """

    def __init__(self, dispatcher, fixed: tuple, checked: tuple[tuple[Any, int] | type, ...], packed=None):
        self.dispatcher = dispatcher
        self.fixed = fixed
        self.packed = packed
        #: per per-call argument: the Python scalar type, else the array's (dtype, ndim)
        self.checked: tuple[tuple[np.dtype, int] | type, ...] = tuple(
            c if c in (float, int, bool) else (np.dtype(c[0]), int(c[1])) for c in checked)  # type: ignore[index]
        self._entry: Callable | None = None
        self._record: Packed | None = None  # fixed, packed at the first call (packed kernels)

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
            entry = self._entry = self._look_up(head)
        if self._record is not None:  # a ``*args`` function's entry point takes them as one tuple
            return entry((*head, self._record))
        return entry(*head, *self.fixed)

    def _look_up(self, head: tuple) -> Callable:
        """The machine-code entry point for these argument types (compiled or loaded from numba's
        cache if need be); with a packed twin, ``fixed`` is packed into :attr:`_record` first."""
        kernel, tail = self.dispatcher, self.fixed
        if self.packed is not None:
            self._record = pack(self.fixed)
            kernel, tail = self.packed, (self._record,)
        sig = tuple(kernel.typeof_pyval(a) for a in head + tail)
        if self.packed is not None:  # numba keys a ``*args`` function on the arguments as one tuple
            sig = tuple(kernel.fold_argument_types(sig, {})[1])
        if sig not in kernel.overloads:
            kernel.compile(sig)
        return kernel.overloads[sig].entry_point

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_entry": None, "_record": None}
