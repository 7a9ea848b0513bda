"""The rules every input of the project is checked by: numbers, whole numbers, times, files.

One place says what a number is and what bounds the work and memory of a run, so that the
scenario and task loaders, the envs' keywords, the worlds and the command line refuse the
same things the same way, each with one line naming the field and the fix:

* a number is an ``int`` or ``float`` (or a numpy one), never a ``bool`` or a ``str``; its type
  and size are checked *before* any conversion, so a whole number of 400 digits is refused by
  name instead of raising ``OverflowError`` deep inside the code;
* a whole number is an ``int``, or a float with no fractional part: YAML, JSON and ``--set``
  write ``3.0`` for 3, so ``3.0`` is 3 everywhere (tasks, scenarios, training configs, the
  suite, the command line) and ``3.5`` and ``true`` are refused everywhere;
* a choice is one of a fixed set of strings, and a flag only ``true`` or ``false``;
* the command line's text goes through the same rules (:func:`from_text`), so ``--seed 2.5``
  gets the words a config's ``seed: 2.5`` gets;
* a time is finite, at least the step that integrates it and at most :data:`MAX_SECONDS`;
* work per control step is bounded: at most :data:`MAX_PLANNER_SUBSTEPS` RK4 steps and
  :data:`MAX_PHYSICS_SUBSTEPS` physics steps, so that no accepted setting makes one step take
  minutes;
* only regular files are opened as configs (a FIFO or a device would block ``open()``
  forever).

Functions raise ``error`` (default :class:`ValueError`; the loaders pass their
:class:`~vd_env.scenario.ConfigError`, the training config its ``TrainConfigError``, the command
line ``argparse.ArgumentTypeError``) with the message ``"{field}: ..."``.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from .yamlio import brief, regular_file

#: Longest time (s) any duration, arrival time or episode field may give: about 28 hours,
#: far beyond any task (the shipped ones last 15 s) and short enough that every count derived
#: from it stays a small integer.
MAX_SECONDS = 1e5
#: Longest control period (s): one env step of 10 s already spans most of an episode.
MAX_CONTROL_PERIOD = 10.0
#: Shortest integration step (s) of the planner or a scenario: 1 us. Below it a run of one
#: second is over a million steps and rounding of the time itself starts to show.
MIN_STEP = 1e-6
#: Most RK4 steps of the planner per control step (``control_period / planner_dt``): 1000
#: keeps the first step of a 1024-copy env under a second; the shipped tasks take 1.
MAX_PLANNER_SUBSTEPS = 1000
#: Most physics steps per control step (``control_period / physics dt``): 5000 is a 1e-5 s
#: physics step at the default 0.05 s control period; the default takes 25.
MAX_PHYSICS_SUBSTEPS = 5000
#: Largest magnitude of a length or position (m) in a scenario: arms are a few metres; beyond
#: this the kinematics' products overflow long before anything physical happens.
MAX_LENGTH = 1e3
#: Largest magnitude of an inertia or other scalar parameter (the gains K, B, kp and kd have
#: no bound of their own: RK4's stability limit refuses a stiff one, naming it).
MAX_PARAMETER = 1e9
#: Smallest positive gain or inertia: below it the dynamics have no scale left to resolve.
MIN_PARAMETER = 1e-6
#: Largest magnitude of a whole number given where a float is meant; beyond it ``float()``
#: overflows (it is ~1.8e308).
_MAX_WHOLE = 10**300

REAL_TYPES = (int, float, np.integer, np.floating)

_Choice = TypeVar("_Choice", bound=str)


def is_real(value: Any) -> bool:
    """``value`` is a real number type (not a ``bool``, ``str`` or anything else)."""
    return isinstance(value, REAL_TYPES) and not isinstance(value, (bool, np.bool_))


def number(value: Any, field: str, *, minimum: float | None = None, maximum: float | None = None,
           positive: bool = False, magnitude: float | None = None, error: type[Exception] = ValueError) -> float:
    """``value`` as a finite float in ``[minimum, maximum]`` (``positive``: ``> 0`` as well;
    ``magnitude``: ``|value| <= magnitude``), or ``error("{field}: ...")``.  Type and size are
    checked before converting."""
    if not is_real(value):
        raise error(f"{field}: must be a number, got {type(value).__name__} {brief(value)}")
    if isinstance(value, (int, np.integer)) and abs(int(value)) > _MAX_WHOLE:
        raise error(f"{field}: must be a finite number of ordinary size, got a whole number of "
                    f"{len(str(abs(int(value))))} digits")
    x = float(value)
    if not math.isfinite(x):
        raise error(f"{field}: must be finite, got {brief(value)}")
    if magnitude is not None and abs(x) > magnitude:
        raise error(f"{field}: must be at most {magnitude:g} in magnitude, got {x:g}")
    if positive and not x > 0:
        raise error(f"{field}: must be positive, got {x:g}")
    if minimum is not None and x < minimum:
        raise error(f"{field}: must be at least {minimum:g}, got {x:g}")
    if maximum is not None and x > maximum:
        raise error(f"{field}: must be at most {maximum:g}, got {x:g}")
    return x


def whole(value: Any, field: str, *, minimum: int | None = None, maximum: int | None = None,
          error: type[Exception] = ValueError) -> int:
    """``value`` as an ``int`` in ``[minimum, maximum]``: an integer, or a float with no
    fractional part (YAML and JSON write ``3.0`` for 3); never a ``bool`` or ``str``."""
    if not is_real(value):
        raise error(f"{field}: must be a whole number, got {type(value).__name__} {brief(value)}")
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value) or value != int(value):
            raise error(f"{field}: must be a whole number, got {brief(value)}")
        value = int(value)
    n = int(value)
    if minimum is not None and n < minimum:
        raise error(f"{field}: must be at least {minimum}, got {_short_int(n)}")
    if maximum is not None and n > maximum:
        raise error(f"{field}: must be at most {maximum}, got {_short_int(n)}")
    return n


def choice(value: Any, field: str, choices: Sequence[_Choice], *, error: type[Exception] = ValueError) -> _Choice:
    """``value`` if it is one of the strings ``choices`` (returned as that member)."""
    for option in choices:
        if isinstance(value, str) and value == option:
            return option
    raise error(f"{field}: must be one of {', '.join(choices)}, got {brief(value)}")


def from_text(text: str) -> int | float | str:
    """A command-line argument as the value a YAML file would give: ``"3"`` is 3, ``"2.5"`` and
    ``"3.0"`` are floats, anything else stays a string (which the rules then refuse by name)."""
    for parse in (int, float):
        try:
            return parse(text)
        except (ValueError, OverflowError):
            continue
    return text


def whole_arg(field: str, *, minimum: int | None = None, maximum: int | None = None) -> Callable[[str], int]:
    """An ``argparse`` ``type=`` for a whole number: :func:`whole` on :func:`from_text`."""
    def parse(text: str) -> int:
        with _as_argument_error(field):
            return whole(from_text(text), field, minimum=minimum, maximum=maximum)

    return parse


def number_arg(field: str, *, minimum: float | None = None, maximum: float | None = None,
               positive: bool = False) -> Callable[[str], float]:
    """An ``argparse`` ``type=`` for a number: :func:`number` on :func:`from_text`."""
    def parse(text: str) -> float:
        with _as_argument_error(field):
            return number(from_text(text), field, minimum=minimum, maximum=maximum, positive=positive)

    return parse


@contextmanager
def _as_argument_error(field: str) -> Iterator[None]:
    """A refusal as argparse reports it: ``argument --seed: must be ...`` (argparse names the
    option, so the message does not name it twice)."""
    try:
        yield
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{field}: ")) from None


def seconds(value: Any, field: str, *, at_least: float = MIN_STEP, step_name: str = "the integration step",
            maximum: float = MAX_SECONDS, error: type[Exception] = ValueError) -> float:
    """A time or duration (s): finite, at least ``at_least`` (the step that integrates it,
    named ``step_name``) and at most ``maximum``."""
    x = number(value, field, error=error)
    if x <= 0 < at_least:
        raise error(f"{field}: must be positive, got {x:g}")
    if not x >= at_least:
        raise error(f"{field}: {x:g} s is shorter than {step_name} ({at_least:g} s); "
                    f"a time must span at least one step")
    if x > maximum:
        raise error(f"{field}: {x:g} s is beyond the longest time accepted, {maximum:g} s")
    return x


def substeps(period: float, step: float, *, period_name: str = "control_period", step_name: str = "planner_dt",
             limit: int = MAX_PLANNER_SUBSTEPS, error: type[Exception] = ValueError) -> int:
    """Steps of ``step`` seconds per ``period``: a whole number from 1 to ``limit``."""
    ratio = period / step
    if not math.isfinite(ratio) or ratio > 1e15:
        raise error(f"{period_name} / {step_name} = {period:g} / {step:g} s is beyond counting; at most {limit} "
                    f"steps per control step are allowed")
    if ratio > limit + 0.5:
        raise error(f"{period_name} / {step_name} = {period:g} / {step:g} s is {ratio:.0f} steps per control step; "
                    f"at most {limit} are allowed (each costs a full evaluation): lengthen {step_name} or shorten "
                    f"{period_name}")
    n = round(ratio)
    if n < 1 or not math.isclose(n * step, period, rel_tol=1e-9, abs_tol=1e-12):
        raise error(f"{period_name} ({period:g} s) must be a whole multiple of {step_name} ({step:g} s)")
    return n


def mapping(value: Any, field: str, *, error: type[Exception] = TypeError) -> dict:
    """``value`` as a dict of keyword arguments (``None`` is empty)."""
    if value is None:
        return {}
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise error(f"{field}: must be a dict of keyword arguments (names to values) or None, "
                    f"got {type(value).__name__} {brief(value)}")
    return dict(value)


def flag(value: Any, field: str, *, error: type[Exception] = TypeError) -> bool:
    """``value`` as a bool: only ``True`` or ``False`` (numpy's too; YAML's ``true`` and
    ``false``); ``"no"``, ``0`` and ``1`` are refused."""
    if not isinstance(value, (bool, np.bool_)):
        raise error(f"{field}: must be true or false, got {type(value).__name__} {brief(value)}")
    return bool(value)


def writable_target(path: str | Path, field: str, error: type[Exception] = ValueError) -> Path:
    """``path`` as an output file: absent or a regular file (writing into a FIFO blocks)."""
    path = Path(path)
    if path.exists() and not path.is_file():
        raise error(f"{field}: {_name(path)} exists and is not a regular file; name a file to write")
    return path


def copies_fit(copies: int, bytes_per_copy: float, field: str = "num_envs", *,
               error: type[Exception] = ValueError) -> None:
    """Refuse ``copies`` whose estimated memory exceeds half of this machine's, before any of
    it is allocated (an env of 10^8 copies otherwise fails with ``MemoryError`` minutes in)."""
    total = physical_memory()
    need = copies * bytes_per_copy
    if need > total / 2:
        fit = max(1, int(total / 2 // bytes_per_copy))
        each = bytes_per_copy / 1024
        raise error(f"{field}: {copies} copies need about {need / 2**30:.3g} GiB (about {each:.3g} KiB "
                    f"each), more than half of this machine's {total / 2**30:.3g} GiB; use at most {fit} copies")


def physical_memory() -> float:
    """This machine's memory in bytes (16 GiB where it cannot be read)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 16.0 * 2**30


def _short_int(n: int) -> str:
    text = str(n)
    return text if len(text) <= 20 else f"a whole number of {len(text.lstrip('-'))} digits"


def _name(path: Path) -> str:
    text = str(path)
    return text if len(text) <= 300 and text.isprintable() else brief(text)


__all__ = [
    "MAX_CONTROL_PERIOD", "MAX_LENGTH", "MAX_PARAMETER", "MAX_PHYSICS_SUBSTEPS", "MAX_PLANNER_SUBSTEPS",
    "MAX_SECONDS", "MIN_PARAMETER", "MIN_STEP", "choice", "copies_fit", "flag", "from_text", "is_real", "mapping",
    "number", "number_arg", "physical_memory", "regular_file", "seconds", "substeps", "whole", "whole_arg",
    "writable_target",
]
