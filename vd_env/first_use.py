"""One line on stderr while numba compiles the kernels for the first time.

numba compiles the planner's and the worlds' kernels for this CPU at their first call and
caches them in ``__pycache__``; the install does it ahead of time (:mod:`vd_env.precompile`), but
with an empty cache (``VD_ENV_PRECOMPILE=0``, a new CPU, ``NUMBA_CACHE_DIR`` elsewhere) the first
call takes about a minute, silently. :func:`compile_notice` wraps a first call: if it is still running
after :data:`NOTICE_AFTER` seconds, one line says why, once per process. A warm start (about a
second) says nothing.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Iterator

#: Seconds a first call may take before the notice is printed (a warm start takes about one).
NOTICE_AFTER = 3.0
MESSAGE = ("vd-env: compiling the kernels for this CPU (about a minute, then cached in numba's cache: __pycache__ "
           "or $NUMBA_CACHE_DIR); the install compiles them ahead of time, and python -m vd_env.precompile "
           "refills an empty cache")

_said = threading.Event()


@contextlib.contextmanager
def compile_notice() -> Iterator[None]:
    """Print :data:`MESSAGE` to stderr if the block runs longer than :data:`NOTICE_AFTER` s
    (at most once per process)."""
    if _said.is_set():
        yield
        return
    timer = threading.Timer(NOTICE_AFTER, _say)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()


def _say() -> None:
    if not _said.is_set():
        _said.set()
        print(MESSAGE, file=sys.stderr, flush=True)
