"""The one timing loop every suite of ``vd-env bench`` uses."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_rate(step: Callable[[], int], seconds: float, repeats: int = 3) -> float:
    """Best of ``repeats`` rates (units per second of wall time) of calling ``step`` (which
    returns how many units it did: env steps, scenario-steps, ...) for at least ``seconds``
    each time (at least one call).  The best, not the mean: other processes only ever slow
    a run down."""
    best = 0.0
    for _ in range(repeats):
        count, start = 0, time.perf_counter()
        while True:
            count += step()
            elapsed = time.perf_counter() - start
            if elapsed >= seconds:
                break
        best = max(best, count / elapsed)
    return best
