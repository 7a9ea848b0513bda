"""The build backend: setuptools', plus the kernels compiled ahead of time at install.

``pip install .`` and ``pip install -e .`` build through here.  Before setuptools builds the
wheel, :mod:`vd_env.precompile` runs once in the build environment and fills numba's cache
(``__pycache__`` beside each kernel's source, keyed by CPU, numba version and source content),
so that the installed package's first ``env.step`` loads machine code instead of compiling it
for minutes.  An editable install uses the cache in place; a wheel carries it as package data.

Why a cache and not a C extension: the step's rules exist once, in numba (``vd_env.env.compiled``
and the planner's kernel); a C++ port would be a second implementation of ~2,000 lines and its
oracles.  Why at install: numba compiles for the host CPU, so the machine that installs is the
one that must compile; the build environment resolves the same numba as the install
(pyproject.toml's ``build-system.requires`` repeats the runtime pins), and a cache built by
another numba or CPU is ignored by numba and rebuilt at first use: slow, never wrong.

``VD_ENV_PRECOMPILE=0`` skips the step (a quick reinstall); a failed precompile warns and the
install goes on (the kernels then compile at first use, as before).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from setuptools import build_meta as _setuptools
from setuptools.build_meta import (  # noqa: F401  (the hooks pip calls, unchanged)
    build_sdist,
    get_requires_for_build_editable,
    get_requires_for_build_sdist,
    get_requires_for_build_wheel,
    prepare_metadata_for_build_editable,
    prepare_metadata_for_build_wheel,
)

ROOT = Path(__file__).resolve().parent.parent


def _precompile() -> None:
    if os.environ.get("VD_ENV_PRECOMPILE", "1").strip() == "0":
        print("vd-env: VD_ENV_PRECOMPILE=0: kernels not compiled at install (first use compiles them)",
              file=sys.stderr)
        return
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}  # the in-tree cache the install ships
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    print("vd-env: compiling the kernels for this CPU ahead of time (a few minutes, once per install)",
          file=sys.stderr, flush=True)
    done = subprocess.run([sys.executable, "-m", "vd_env.precompile"], cwd=ROOT, env=env)
    if done.returncode != 0:
        print(f"vd-env: warning: precompiling failed (exit {done.returncode}); the kernels will compile at "
              "first use instead (python -m vd_env.precompile retries)", file=sys.stderr)


def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    _precompile()
    return _setuptools.build_wheel(wheel_directory, config_settings, metadata_directory)


def build_editable(wheel_directory, config_settings=None, metadata_directory=None):
    _precompile()
    return _setuptools.build_editable(wheel_directory, config_settings, metadata_directory)
