"""``vd-env bench``: how fast the planner, the environments and the physics world run.

Speed is measured here, never asserted in tests.  Each suite is a function returning a
JSON-ready dict and a Markdown renderer of it; :func:`run` runs the chosen suites and
:func:`write` stores the JSON and the Markdown side by side.  The comparison with the field's
envs (VMAS, gym-pusht, mpe2, each in its own venv) is the repository's tool
``python -m baselines.peers``, which merges its rows into the same two files.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from pathlib import Path

#: suite name -> module (under vd_env.bench) with ``run_<suite>_bench`` and ``markdown``
SUITES: tuple[str, ...] = ("planner", "env", "physics", "machine", "start")
#: What ``--suite peers`` says: the peer bench is not part of the library.
PEERS_MOVED = ("--suite peers: the peer bench runs from a clone of the repository: "
               "python -m baselines.peers --out <the bench JSON>")
#: Longest timing budget per figure (s): a whole bench takes a few dozen figures, so hours already.
MAX_SECONDS = 600.0


def run(
    suites, *, seconds: float = 1.0, quick: bool = False, log: Callable[[str], None] = print
) -> tuple[dict, list[str]]:
    """Run ``suites`` (names from :data:`SUITES`); returns the results and one Markdown table per suite."""
    from ..validation import number

    number(seconds, "--seconds (the timing budget per figure)", positive=True, maximum=MAX_SECONDS)
    if "peers" in suites:
        raise ValueError(PEERS_MOVED)
    unknown = sorted(set(suites) - set(SUITES))
    if unknown:
        raise ValueError(f"--suite: unknown suite(s) {', '.join(unknown)}; choose from {', '.join(SUITES)}, all")
    results: dict = {}
    tables = []
    for name in SUITES:
        if name in suites:
            module = importlib.import_module(f"{__name__}.{name}")
            results.update(getattr(module, f"run_{name}_bench")(seconds=seconds, quick=quick, log=log))
            tables.append(module.markdown(results))
    return results, tables


def write(results: dict, tables: list[str], out: str | Path) -> Path:
    """Write ``out`` (JSON) and ``out`` with ``.md`` (the tables); returns the Markdown path."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    md = out.with_suffix(".md")
    md.write_text("\n".join(tables))
    return md
