"""How many threads the batched planner kernels use.

The kernels spread a batch's copies over numba threads (``prange``).  Threads pay only on big
batches, and they hurt when the machine is shared: numba's default splits the copies into one
equal share per core, so one thread on a core that another process is using holds up every
step (measured: the vector env at 64 copies kept 0.35x of its idle rate beside one busy
process).  So:

* a batch takes the kernels' plain-loop entry, which never starts numba's threading layer,
  unless it is big enough for two threads: at most one thread per :data:`MIN_COPIES_PER_THREAD`
  copies (a 64-copy batch runs on one thread, so a busy core cannot hold it up; a 1024-copy
  batch may use 16).  On one thread the plain loop is as fast as the ``prange`` entry;
* the copies are handed out in chunks of :data:`CHUNK_COPIES` (numba's parallel chunk size),
  so a thread that is slowed down takes fewer chunks instead of holding up the step;
* the ceiling is yours: :func:`set_num_threads` (process-wide), ``VD_ENV_NUM_THREADS`` (the
  environment), or ``num_threads=`` of :class:`vd_env.planner.Planner` / the worlds
  (``world_options={"num_threads": 1}``); by default numba's own thread count
  (``NUMBA_NUM_THREADS``, the number of cores).
"""

from __future__ import annotations

import numbers
import os
from contextlib import contextmanager, nullcontext

import numba

#: Batches given fewer threads than this take the plain-loop entry (no threading layer at all).
PARALLEL_MIN_THREADS = 2
#: Fewest copies worth one more thread.
MIN_COPIES_PER_THREAD = 64
#: Copies per work item handed to a thread (dynamic chunking; 0 would be numba's static split).
CHUNK_COPIES = 16
ENV_VAR = "VD_ENV_NUM_THREADS"

_ceiling: int | None = None


def check_num_threads(value, what: str = "num_threads") -> int | None:
    """``value`` as a thread count (None: no ceiling of ours); refuses anything else, naming ``what``."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 1:
        raise ValueError(f"{what} must be a whole number of threads >= 1 (or None for the default), got {value!r}")
    return int(value)


def _from_environment() -> int | None:
    raw = os.environ.get(ENV_VAR)
    if raw is None or raw.strip() == "":
        return None
    try:
        return check_num_threads(int(raw), ENV_VAR)
    except ValueError:
        raise ValueError(f"{ENV_VAR} must be a whole number of threads >= 1, got {raw!r}") from None


def set_num_threads(n: int | None) -> None:
    """Set the process-wide ceiling (None: back to ``VD_ENV_NUM_THREADS`` or numba's count)."""
    global _ceiling
    _ceiling = check_num_threads(n)


def get_num_threads() -> int:
    """The ceiling in force: :func:`set_num_threads`, else ``VD_ENV_NUM_THREADS``, else numba's."""
    for value in (_ceiling, _from_environment()):
        if value is not None:
            return min(value, numba.config.NUMBA_NUM_THREADS)
    return numba.config.NUMBA_NUM_THREADS


def threads_for(batch: int, num_threads: int | None = None) -> int:
    """Threads for a batch of ``batch`` copies under the ceiling ``num_threads`` (default
    :func:`get_num_threads`): at most one per :data:`MIN_COPIES_PER_THREAD` copies, at least 1."""
    ceiling = get_num_threads() if num_threads is None else min(num_threads, numba.config.NUMBA_NUM_THREADS)
    return max(1, min(ceiling, int(batch) // MIN_COPIES_PER_THREAD))


def use_parallel_entry(batch: int, num_threads: int | None = None) -> bool:
    """Whether a batch of ``batch`` copies takes the kernels' ``prange`` entry: when it gets
    :data:`PARALLEL_MIN_THREADS` threads or more (:func:`threads_for`)."""
    if int(batch) < PARALLEL_MIN_THREADS * MIN_COPIES_PER_THREAD:  # the usual case, decided without the ceiling
        return False
    return threads_for(batch, num_threads) >= PARALLEL_MIN_THREADS


@contextmanager
def parallel_region(threads: int):
    """Run numba's ``prange`` kernels inside with ``threads`` threads and dynamic chunks.  Only
    for batches of :func:`use_parallel_entry`: asking numba about threads starts its
    threading layer, and GNU OpenMP's (numba's pick when libgomp is present) breaks a later
    ``fork()`` (process pools, ``AsyncVectorEnv``), so a process that only ever runs small
    batches never starts it."""
    before_threads = numba.get_num_threads()
    before_chunk = numba.get_parallel_chunksize()
    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    numba.set_parallel_chunksize(CHUNK_COPIES)
    try:
        yield
    finally:
        numba.set_parallel_chunksize(before_chunk)
        numba.set_num_threads(before_threads)


#: The context of a batch on the plain-loop entry: yields False, touches nothing.
_PLAIN_LOOP = nullcontext(False)


@contextmanager
def _parallel_entry(batch: int, num_threads: int | None):
    with parallel_region(threads_for(batch, num_threads)):
        yield True


def kernel_region(batch: int, num_threads: int | None = None):
    """The one rule every batched kernel call follows: a context that yields whether to call the
    ``prange`` entry (:func:`use_parallel_entry`), inside :func:`parallel_region` with
    :func:`threads_for` threads when it is; a small batch touches nothing (and costs no
    generator: this runs at every env step)."""
    if not use_parallel_entry(batch, num_threads):
        return _PLAIN_LOOP
    return _parallel_entry(batch, num_threads)
