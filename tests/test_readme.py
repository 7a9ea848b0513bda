"""The README is a front door: at most 300 lines, its two commands, CI running its test command
verbatim and building the docs site strictly, its task table (every registered task, linked to
its page) and links that lead somewhere.  What the README held before lives on the site's pages,
pinned by tests/test_docs.py."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def readme_commands() -> list[str]:
    block = re.search(r"## Quick start.*?```(?:bash|sh)?\n(.*?)```", README, re.S)
    assert block, "README needs a '## Quick start' section with one code block"
    return [line.strip() for line in block.group(1).splitlines() if line.strip() and not line.strip().startswith("#")]


def test_readme_is_at_most_300_lines():
    assert len(README.splitlines()) <= 300, "the README is a front door: move the detail into docs/"


def test_readme_has_exactly_two_commands():
    commands = readme_commands()
    assert len(commands) == 2, commands
    assert "vd-env reproduce" in commands[0]
    assert "pytest" in commands[1]


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text()
    assert readme_commands()[1] in ci.splitlines()


def test_ci_builds_the_docs_strictly_with_the_docs_extra():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    build = [line for line in ci if "mkdocs build" in line]
    assert build and all("--strict" in line and '.[docs]"' in line for line in build), build
    extra = re.search(r"^docs = \[(.*)\]$", (ROOT / "pyproject.toml").read_text(), re.M)  # tomllib is 3.11+
    assert extra, "pyproject.toml needs a docs extra"
    names = {re.split(r"[<>=]", r.strip().strip('"'))[0] for r in extra.group(1).split(",")}
    assert {"mkdocs-material", "mkdocstrings[python]"} <= names, names


def test_readme_task_table_is_every_task_linked_to_its_page():
    from vd_env.env.registration import env_id
    from vd_env.tasks import TASK_NAMES

    ids = re.findall(r"^\| \[`(vd_env/\w+-v\d+)`\]\(docs/tasks/(\w+)\.md\) \|", README, re.M)
    assert [i for i, _ in ids] == [env_id(t) for t in TASK_NAMES]
    assert all(i == env_id(page) for i, page in ids)


def test_readme_links_lead_somewhere():
    """Every relative link and image of the README is a file of the repository."""
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README) + re.findall(r'src="([^"]+)"', README)
    local = [t for t in targets if not re.match(r"\w+://", t)]
    assert local, "no links"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, missing


def test_readme_shows_the_animation():
    gif = re.search(r"(docs/figures/\S+\.gif)", README)
    assert gif and (ROOT / gif.group(1)).is_file()
