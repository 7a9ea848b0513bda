"""The package as users install it: a plain wheel that holds ``vd_env`` alone (every task and
paper config inside it; no top-level ``baselines``, the name of OpenAI Baselines on PyPI, and no
developer tooling), a library that never imports the baselines, and every documented command
still there: the ``vd-env`` script, ``python -m baselines.*`` from the checkout, ``tools/*.py``."""

from __future__ import annotations

import ast
import importlib.util
import os
import pkgutil
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import vd_env
from vd_env.resources import CONFIG_DIR, PAPER_CASES

ROOT = Path(__file__).resolve().parent.parent


#: What a build reads (and ``baselines/``, to show it stays out); a copy, because setuptools
#: builds in the source's ``build/``, whose leftovers from an older layout would join the wheel.
SOURCES = ["setup.py", "pyproject.toml", "README.md", "_build", "vd_env", "configs", "baselines"]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    source = tmp_path_factory.mktemp("source")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            # numba's cache files stay (the build ships them); Python's bytecode does not
            shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("*.py[cod]"))
        else:
            shutil.copy2(ROOT / name, source / name)
    # the kernels are not compiled again here (the cache copied above is what a build ships)
    env = {**os.environ, "VD_ENV_PRECOMPILE": "0"}
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out),
                    str(source)], check=True, capture_output=True, text=True, timeout=600, cwd=source, env=env)
    (path,) = out.glob("vd_env-*.whl")
    return path


def test_wheel_holds_every_task_and_paper_config(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {f"vd_env/configs/{p.relative_to(CONFIG_DIR).as_posix()}" for p in CONFIG_DIR.rglob("*.yaml")}
    assert shipped and shipped <= names
    for case in PAPER_CASES:
        assert f"vd_env/configs/{case}.yaml" in names
    assert "vd_env/configs/tasks/Carry.yaml" in names and "vd_env/configs/tasks/CarryPhysics.yaml" in names
    assert "vd_env/planner/kernel.py" in names and "vd_env/worlds/pymunk/world.py" in names


def test_wheel_carries_the_kernels_compiled_at_build(wheel):
    """The build backend (_build/backend.py) compiles the kernels before setuptools packs them;
    numba's cache files found in the source go into the wheel beside their modules."""
    names = set(zipfile.ZipFile(wheel).namelist())
    cached = {p.relative_to(ROOT).as_posix() for p in (ROOT / "vd_env").rglob("__pycache__/*.nb[ic]")}
    assert cached, "no compiled kernels in this checkout (the install compiles them; python -m vd_env.precompile)"
    assert cached <= names, sorted(cached - names)[:5]
    assert not [n for n in names if n.endswith(".pyc")]


def test_wheel_holds_vd_env_alone_without_the_developer_tooling(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/", 1)[0] for n in names if not n.split("/", 1)[0].endswith((".dist-info", ".data"))}
    assert top == {"vd_env"}, top  # no baselines/ (nor tests/, tools/)
    # the fault campaign and the peer bench are the repository's tools (baselines.faults, baselines.peers)
    assert not [n for n in names if re.search(r"(^|/)(faults|peers)\.py$", n)]
    assert "vd_env/faults.py" not in names and "vd_env/bench/peers.py" not in names
    assert "vd_env/bench/planner.py" in names  # the rest of vd-env bench ships


def test_wheel_requires_the_env_stack_and_keeps_rendering_optional(wheel):
    meta = next(n for n in zipfile.ZipFile(wheel).namelist() if n.endswith("METADATA"))
    text = zipfile.ZipFile(wheel).read(meta).decode()
    required = [line.split(":", 1)[1].strip() for line in text.splitlines()
                if line.startswith("Requires-Dist:") and "extra ==" not in line]
    names = {r.split(">")[0].split("=")[0].split("<")[0].strip().lower() for r in required}
    assert {"numpy", "numba", "pyyaml", "gymnasium", "pettingzoo", "pymunk"} <= names
    assert not names & {"pygame-ce", "matplotlib", "torch", "stable-baselines3"}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
    return out


def test_vd_env_never_imports_baselines():
    package = Path(vd_env.__file__).parent
    offenders = [str(p.relative_to(package)) for p in package.rglob("*.py")
                 if any(m == "baselines" or m.startswith("baselines.") for m in _imports(p))]
    assert offenders == []
    # and at run time: importing every module of vd_env loads nothing from baselines
    modules = [m.name for m in pkgutil.walk_packages(vd_env.__path__, "vd_env.")]
    code = ("import importlib, sys\n"
            f"for m in {modules!r}: importlib.import_module(m)\n"
            "print(sorted(k for k in sys.modules if k == 'baselines' or k.startswith('baselines.')))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "[]"


# ----------------------------------------------------------------------------- entry points
#: Where commands are documented; every ``python -m M`` and ``python tools/X.py`` in them is checked.
DOCUMENTS = [ROOT / "README.md", ROOT / "baselines" / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
#: Commands that must exist whatever the documents say today.
REQUIRED_MODULES = {"vd_env.cli", "baselines.train", "baselines.evaluation", "baselines.faults", "baselines.peers"}


def documented_commands() -> tuple[set[str], set[str]]:
    """The modules run as ``python -m M`` and the scripts run as ``python tools/X.py`` in the documents."""
    text = "\n".join(p.read_text() for p in DOCUMENTS)
    modules = set(re.findall(r"python3? -m ((?:vd_env|baselines)(?:\.\w+)+)", text))
    scripts = set(re.findall(r"python3? (tools/\w+\.py)", text))
    return modules | REQUIRED_MODULES, scripts


def test_the_wheel_declares_the_vd_env_script(wheel):
    entry = next(n for n in zipfile.ZipFile(wheel).namelist() if n.endswith("entry_points.txt"))
    text = zipfile.ZipFile(wheel).read(entry).decode()
    assert re.search(r"^vd-env\s*=\s*vd_env\.cli:main$", text, re.M), text


#: Runs each command as ``python -m M`` / ``python S`` would (runpy), in one process so torch
#: and numba are imported once; prints ``@@ name exit-status saw-usage`` a line.
HELP_RUNNER = """
import contextlib, io, runpy, sys
for kind, name in COMMANDS:
    sys.argv = [name, "--help"]
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out):
            if kind == "module":
                runpy.run_module(name, run_name="__main__", alter_sys=True)
            else:
                runpy.run_path(name, run_name="__main__")
        code = 0
    except SystemExit as exc:
        code = exc.code or 0
    print("@@", name, code, "usage:" in out.getvalue())
"""


def test_every_documented_entry_point_answers_help():
    """From the checkout's root, as the documents run them: the ``vd-env`` script, each
    ``python -m`` module (the baselines are not installed, they run from the clone) and each
    ``tools/`` script prints its usage and exits 0."""
    modules, scripts = documented_commands()
    assert {"baselines.suite", "vd_env.paper.extensions"} <= modules and scripts  # the scan finds them
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    script = subprocess.run([str(Path(sys.executable).with_name("vd-env")), "--help"], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=300)
    assert script.returncode == 0 and "usage: vd-env" in script.stdout, script.stderr
    commands = [("module", m) for m in sorted(modules)] + [("script", s) for s in sorted(scripts)]
    code = f"COMMANDS = {commands!r}\n{HELP_RUNNER}"
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, result.stderr[-3000:]
    answers = {}
    for line in result.stdout.splitlines():
        if line.startswith("@@ "):
            _, name, status, usage = line.split(" ")
            answers[name] = (status, usage)
    assert set(answers) == {name for _, name in commands}, result.stdout[-3000:]
    assert {name: a for name, a in answers.items() if a != ("0", "True")} == {}


def test_the_campaign_and_the_peer_bench_left_the_library():
    assert importlib.util.find_spec("vd_env.faults") is None
    assert importlib.util.find_spec("vd_env.bench.peers") is None
    for doc in DOCUMENTS:
        assert "vd_env.faults" not in doc.read_text(), f"{doc.relative_to(ROOT)} still runs python -m vd_env.faults"
