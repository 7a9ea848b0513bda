"""Chipmunk's C functions called from compiled (numba) code.

pymunk wraps Chipmunk2D with cffi; its ``lib`` holds every C function and cffi gives their
addresses.  Calling them from a numba function lets a whole control period of substeps
(read the links, compute the torques, write them, step the space, read the grasps'
impulses) run without one Python call per substep, which is where the physics world spent
most of its time.

The addresses are run-time arguments (the array :func:`functions`), called through small
LLVM intrinsics: numba will not cache a function with a baked-in address (the library
loads elsewhere in every process), and these do cache.  Only functions whose arguments are
pointers and doubles and whose result is a double or nothing are used: their calling
convention is the same on every platform (a ``cpVect`` by value would not be).

Pointers are plain ``uint64`` values of the pymunk objects' C structs; the Python objects
must outlive every compiled call that uses them (the world's copies hold them).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import cast

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

try:
    from pymunk._chipmunk import ffi as _ffi, lib as _lib
except ImportError:  # pragma: no cover - pymunk without its cffi module
    _ffi = _lib = None

#: indices into :func:`functions`
GET_ANGLE, GET_ANGULAR_VELOCITY, SET_TORQUE, SPACE_STEP, GET_IMPULSE, GET_BODY = range(6)
_NAMES = ("cpBodyGetAngle", "cpBodyGetAngularVelocity", "cpBodySetTorque", "cpSpaceStep", "cpConstraintGetImpulse",
          "pmSpaceBodyGetIteratorFuncBatched")

_VOIDP = ir.IntType(8).as_pointer()


@cache
def available() -> bool:
    """Whether this pymunk exposes what the compiled path needs (else the world loops in Python)."""
    if _lib is None:
        return False
    try:
        import pymunk

        space = pymunk.Space()
        body = pymunk.Body(1.0, 1.0)
        joint = pymunk.PivotJoint(body, space.static_body, (0.0, 0.0))
        space.add(body)
        space_pointer(space), body_pointer(body), constraint_pointer(joint)
        functions()
        BodyReader()
        return isinstance(space._bodies_to_check, set)
    except (AttributeError, TypeError, KeyError):  # pragma: no cover - another pymunk's internals
        return False


@cache
def functions() -> np.ndarray:
    """The C functions' addresses, uint64, in the order of the index constants (this
    process's: never pickle them)."""
    return np.array([int(_ffi.cast("uintptr_t", _ffi.addressof(_lib, name))) for name in _NAMES], dtype=np.uint64)


def _address(cdata) -> int:
    return int(_ffi.cast("uintptr_t", cdata))


def body_pointer(body) -> int:
    return _address(body._body)


def space_pointer(space) -> int:
    return _address(space._space)


def constraint_pointer(constraint) -> int:
    return _address(constraint._constraint)


class BodyReader:
    """Reads a body's position, angle, velocity and angular velocity from compiled code.

    Chipmunk's own getters of a position or a velocity return a ``cpVect`` by value, whose
    calling convention differs between platforms; pymunk's batch reader
    ``pmSpaceBodyGetIteratorFuncBatched(body, data)`` takes two pointers and appends the
    fields to a float array instead.  This object owns that array (allocated by pymunk's own
    ``pmFloatArrayNew``, so Chipmunk could even grow it) and exposes it to compiled code as
    numpy views: ``count`` (the array's fill, reset to 0 before each read: 6 values never
    reach its capacity of 16, so it is never reallocated under the views) and ``values``;
    ``order`` gives where x, y, angle, vx, vy and w land (pymunk's layout, asked at run time).
    ``data`` is the ``pmBatchedData`` pointer as uint64.  Process-local: never pickle it."""

    CAPACITY = 16

    def __init__(self):
        import pymunk.batch as batch

        fields = (batch.BodyFields.POSITION | batch.BodyFields.ANGLE | batch.BodyFields.VELOCITY
                  | batch.BodyFields.ANGULAR_VELOCITY)
        layout = batch.get_body_layout(fields)
        self._floats = _ffi.gc(_lib.pmFloatArrayNew(self.CAPACITY), _lib.pmFloatArrayFree)
        self._ints = _ffi.gc(_lib.pmIntArrayNew(4), _lib.pmIntArrayFree)  # unused: no BODY_ID asked
        self._data = _ffi.new("pmBatchedData *")
        self._data.fields = fields.value
        self._data.floatArray = self._floats
        self._data.intArray = self._ints
        self.data = np.uint64(_address(self._data))
        self.count = np.frombuffer(_ffi.buffer(_ffi.addressof(self._floats, "num"), 4), dtype=np.int32)
        self.values = np.frombuffer(_ffi.buffer(self._floats.arr, 8 * self.CAPACITY), dtype=np.float64)
        (pos, _), (ang, _), (vel, _), (omega, _) = (layout[f] for f in (
            batch.BodyFields.POSITION, batch.BodyFields.ANGLE, batch.BodyFields.VELOCITY,
            batch.BodyFields.ANGULAR_VELOCITY))
        self.order = np.array([pos, pos + 1, ang, vel, vel + 1, omega], dtype=np.int64)


def prepare(space) -> None:
    """Let a space be stepped from compiled code: ``Space.step`` first checks the bodies
    added since its last call (positive finite mass and moment) and forgets them; a space
    stepped only by ``cpSpaceStep`` would keep them listed, so check and forget them here."""
    for body in space._bodies_to_check:
        if body.body_type == body.DYNAMIC and not (0.0 < body.mass < float("inf") and body.moment > 0.0):
            raise ValueError(f"dynamic bodies must have a finite positive mass and moment: {body}")
    space._bodies_to_check.clear()


@intrinsic
def _call_get(typingctx, fn, ptr):
    """``double fn(void *ptr)``."""
    sig = types.float64(types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.DoubleType(), [_VOIDP])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        return builder.call(f, [builder.inttoptr(args[1], _VOIDP)])

    return sig, codegen


@intrinsic
def _call_set(typingctx, fn, ptr, value):
    """``void fn(void *ptr, double value)``."""
    sig = types.void(types.uint64, types.uint64, types.float64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [_VOIDP, ir.DoubleType()])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], _VOIDP), args[2]])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def _call_pair(typingctx, fn, ptr, data):
    """``void fn(void *ptr, void *data)``."""
    sig = types.void(types.uint64, types.uint64, types.uint64)

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [_VOIDP, _VOIDP])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], _VOIDP), builder.inttoptr(args[2], _VOIDP)])
        return context.get_dummy_value()

    return sig, codegen


# What compiled code calls (numba passes the typing context itself): ``call_get(fn, ptr)`` and
# ``call_set(fn, ptr, value)`` and ``call_pair(fn, ptr, data)``, the functions' addresses and the pointers as uint64.
call_get = cast(Callable[[int, int], float], _call_get)
call_set = cast(Callable[[int, int, float], None], _call_set)
call_pair = cast(Callable[[int, int, int], None], _call_pair)
