"""Every dotted ``vd_env.<module>.<name>`` and ``baselines.<module>`` named in a docstring or
a comment (of the package, the baselines, the tools and the tests) and in
``baselines/README.md`` exists: a module of the checkout, then names defined in it (a
function, a class, a constant, a re-export, a class's attribute). A reference left behind by
a move or a rename fails here.

Modules are found as files and names in their source (``ast``), nothing is imported: the
optional extras' modules (``baselines.rllib``, ``baselines.benchmarl``) are checked without
RLlib or BenchMARL, and no kernel is compiled."""

from __future__ import annotations

import ast
import io
import re
import tokenize
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCES = sorted(p for folder in ("vd_env", "baselines", "tools", "tests") for p in (ROOT / folder).rglob("*.py"))
MARKDOWN = [ROOT / "baselines" / "README.md"]
REFERENCE = re.compile(r"(?<![\w./-])((?:vd_env|baselines)(?:\.[A-Za-z_]\w*)+)")
#: A Sphinx role whose target is relative (``:mod:`.spec```, ``:func:`~.native.available```).
RELATIVE = re.compile(r":(?:mod|func|class|data|meth|attr|exc):`~?(\.[A-Za-z_][\w.]*)`")


def docstrings_and_comments(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every docstring (module, class, function) and every comment of ``path``."""
    source = path.read_text()
    out = [(tok.start[0], tok.string) for tok in tokenize.generate_tokens(io.StringIO(source).readline)
           if tok.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc is not None:
                out.append((node.body[0].lineno, doc))
    return out


@cache
def references() -> list[tuple[str, str]]:
    """(``file:line``, dotted name) of every reference in :data:`SOURCES` and :data:`MARKDOWN`."""
    found = []
    for path in SOURCES:
        for line, text in docstrings_and_comments(path):
            found += [(f"{path.relative_to(ROOT)}:{line}", m.rstrip(".")) for m in REFERENCE.findall(text)]
            package = _package_of(path)
            if package:  # relative to the module's package (a sibling), as Sphinx reads it there
                found += [(f"{path.relative_to(ROOT)}:{line}", package + m.rstrip(".")) for m in RELATIVE.findall(text)]
    for path in MARKDOWN:
        for line, text in enumerate(path.read_text().splitlines(), 1):
            found += [(f"{path.relative_to(ROOT)}:{line}", m.rstrip(".")) for m in REFERENCE.findall(text)]
    return found


def _package_of(path: Path) -> str | None:
    """The dotted package ``path`` belongs to (its own name for an ``__init__.py``), if any."""
    rel = path.relative_to(ROOT)
    if rel.parts[0] not in ("vd_env", "baselines"):
        return None
    return ".".join(rel.parts[:-1])


@cache
def _tree(origin: str) -> ast.Module:
    return ast.parse(Path(origin).read_text())


def _names(body: list[ast.stmt]) -> dict[str, ast.AST]:
    """What a module or class body defines at its top level: name -> its node."""
    names: dict[str, ast.AST] = {}
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names[node.name] = node
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                for t in ast.walk(target):
                    if isinstance(t, ast.Name):
                        names[t.id] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names[node.target.id] = node
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            for alias in node.names:
                names[(alias.asname or alias.name).split(".")[0]] = node
        elif isinstance(node, (ast.If, ast.Try, ast.With)):  # definitions under a guard
            names |= _names(node.body + getattr(node, "orelse", []) + getattr(node, "finalbody", []))
            for handler in getattr(node, "handlers", []):
                names |= _names(handler.body)
    return names


def _imported_target(node: ast.Import | ast.ImportFrom, name: str, package: str) -> str | None:
    """The dotted name an ``import`` brings in as ``name`` (relative imports resolved)."""
    for alias in node.names:
        if (alias.asname or alias.name).split(".")[0] != name:
            continue
        if isinstance(node, ast.Import):
            return alias.name if alias.asname else name
        base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
        module = node.module or ""
        if node.level:
            module = f"{base}.{module}" if module else base
        return f"{module}.{alias.name}"
    return None


#: Where each top-level package's modules are (``vd_env.configs`` ships from ``configs/``).
PACKAGES = {"vd_env.configs": ROOT / "configs", "vd_env": ROOT / "vd_env", "baselines": ROOT / "baselines"}


def module_file(module: str) -> tuple[Path | None, bool]:
    """The file of ``module`` in the checkout (a package's ``__init__.py``) and whether it is
    a package; (None, False) if there is no such module."""
    for package, folder in PACKAGES.items():
        if module == package or module.startswith(package + "."):
            path = folder.joinpath(*module[len(package) + 1:].split(".")) if module != package else folder
            if path.is_dir():
                init = path / "__init__.py"
                return (init if init.exists() else path), True
            if path.with_suffix(".py").is_file():
                return path.with_suffix(".py"), False
            return None, False
    return None, False


def resolves(dotted: str, depth: int = 0) -> bool:
    """Whether ``dotted`` names a module, or a name defined in one (see the module docstring)."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        module = ".".join(parts[:i])
        origin, is_package = module_file(module)
        if origin is not None:
            break
    else:
        return False
    rest = parts[i:]
    if not rest:
        return True
    if origin.suffix != ".py":  # a folder without code (configs/)
        return False
    package = module if is_package else module.rpartition(".")[0]
    body = _tree(str(origin)).body
    for k, name in enumerate(rest):
        node = _names(body).get(name)
        if node is None:
            return False
        if isinstance(node, (ast.Import, ast.ImportFrom)):  # a re-export: follow it
            target = _imported_target(node, name, package)
            return target is not None and depth < 5 and resolves(".".join([target, *rest[k + 1:]]), depth + 1)
        if not isinstance(node, ast.ClassDef):
            return k == len(rest) - 1  # a function's or a constant's attributes are not checked
        body = node.body
    return True


def test_the_scan_finds_references_and_the_resolver_refuses_stale_ones():
    found = {name for _, name in references()}
    assert {"vd_env.tasks", "baselines.train"} <= {".".join(n.split(".")[:2]) for n in found}
    for good in ("vd_env.tasks.make_task", "vd_env.env.gym.MultiArmGymEnv", "vd_env.multi_arm_v0.parallel_env",
                 "baselines.train.load_config", "vd_env.planner.Planner", "vd_env.scenario.ConfigError"):
        assert resolves(good), good
    for stale in ("vd_env.metrics", "vd_env.physics.world.PymunkWorld", "vd_env.paths.config_path",
                  "baselines.expert", "vd_env.faults", "vd_env.tasks.no_such_function", "vd_env.gym_env"):
        assert not resolves(stale), stale


@pytest.mark.parametrize("where", ["vd_env", "baselines", "tools", "tests", "baselines/README.md"])
def test_every_reference_resolves(where):
    def inside(at: str) -> bool:
        file = at.rpartition(":")[0]
        return file == where or (file.startswith(where + "/") and file.endswith(".py"))

    stale = [f"{at}: {name}" for at, name in references() if inside(at) and not resolves(name)]
    assert stale == [], "\n".join(stale)
