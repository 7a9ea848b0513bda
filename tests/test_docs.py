"""Every documented command works as written.

Every fenced block of ``README.md``, ``baselines/README.md`` and ``docs/**/*.md`` (but the
generated tables, :data:`GENERATED`) is a test with the id ``<file>:<line>``:

* ``bash`` / ``sh``: line by line, each line a command (``a && b`` is two), through ``bash -c``;
* ``python``: the block as a script, in a subprocess (its line numbers are the document's);
  a line ``print(...)  # prints X`` must print ``X``;
* ``yaml``: the file its first line names (``# my_task.yaml``) is written and loaded by the
  loader its keys say it is for (a task, a scenario or a training config);
* ``text``: not code (diagrams), not run.

A document's blocks run in order in one temporary folder that stands in for the checkout
(``configs/``, ``baselines/`` and ``tools/`` are linked into it, ``policies/`` and the
benchmark's tables copied, :data:`COPIED`; everything a command writes stays there), so a
block may use what an earlier block of the same document made: a test run on its own first
runs the earlier blocks of its document.  Nothing is changed in a
command but what :data:`BUDGET` says, and nothing is left out but what :data:`SKIP` says,
each with its reason (a skipped python block is still compiled); a rule that no documented
command uses is a failure (:func:`test_every_rule_is_used`).  Blocks that take more than ~20 s
are marked ``docs_slow`` (:data:`SLOW`): with them the default suite took 14.7 min on 2 cores,
so they are left out of it (``pyproject.toml``) and CI runs them (``.ci/run``:
``python -m pytest -q -m docs_slow tests/test_docs.py``).

The environment of every command: the project's venv first on ``PATH``, ``MPLBACKEND=Agg``,
``SDL_VIDEODRIVER=dummy``, ``OMP_NUM_THREADS=1`` and ``MINARI_DATASETS_PATH`` inside the
folder; the document's own ``export`` lines add to it.
"""

from __future__ import annotations

import dataclasses
import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent

#: Pages written by tools, never by hand (tables only: they hold no code blocks, checked below).
GENERATED = {
    "docs/bench.md",                    # vd-env bench
    "docs/reliability.md",              # python -m baselines.faults
    "docs/reproduction_summary.md",     # vd-env reproduce
    "docs/benchmark/table.md",          # python -m baselines.suite
    "docs/benchmark/headline.md",       # python -m baselines.suite
    "docs/benchmark/training.md",       # python -m baselines.suite
    "docs/results/expert_table.md",     # python -m baselines.evaluation --table
} | {str(p.relative_to(ROOT)) for p in (ROOT / "docs/tasks").glob("*.md")}  # python tools/task_pages.py

def _train_budget(match: re.Match) -> str:
    """``--set total_timesteps=512 --set checkpoint_freq=6144 --set run_name=<the run the command
    as written makes>`` (a ``--set total_timesteps`` alone would rename the run by its budget)."""
    from baselines.train import load_config

    args = shlex.split(match.group(1))[3:]
    sets = [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--set"]
    run_name = load_config(ROOT / args[0], sets)["run_name"]
    return f"{match.group(1)} --set total_timesteps=512 --set checkpoint_freq=6144 --set run_name={run_name}"


#: The budget: the only changes made to a documented command before it runs, each with its
#: reason.  ``(pattern, replacement, why)``, applied with ``re.sub`` to one command at a time
#: (its comment removed).
BUDGET: list[tuple[str, str | Callable[[re.Match], str], str]] = [
    (r"^(python -m baselines\.train (?!.*--check).*)$", _train_budget,
     "one PPO rollout (SB3 stops at the first whole rollout past 512 timesteps: 6144 on these configs) "
     "instead of 0.2-10 M timesteps, a checkpoint at 6144 timesteps for --resume, and the run folder "
     "the command as written makes"),
    (r"checkpoints/model_\d+_steps\.zip", "checkpoints/model_6144_steps.zip",
     "the checkpoint the budgeted run above wrote"),
    (r"--episodes \d+", "--episodes 2", "2 episodes instead of 20-100"),
    (r"^(python -m baselines\.bc .*)$", r"\1 --epochs 2", "2 epochs of behaviour cloning instead of 100"),
    (r"^(vd-env reproduce.*)$", r"\1 --no-animation", "the figures and tables without the four GIFs"),
    (r"^(vd-env render \S+ .*\.(gif|mp4)\b.*)$", r"\1 --max-steps 20", "a 20-step animation instead of the episode"),
    (r"--cases \d+", "--cases 20", "20 generated cases instead of 2000 (the fixed cases all run)"),
]

#: What is not run, and why: ``(pattern, why)``.  A bash command matching ``pattern``
#: (``re.search``, its comment removed) or a python block containing it is skipped.
SKIP: list[tuple[str, str]] = [
    (r"^python3 -m venv ", "installs"),
    (r"(^|/)pip install ", "installs"),
    (r"^\. \.venv/bin/activate$", "installs (activates the venv it made; the tests run in the project's venv)"),
    (r"^python -m pytest", "the test suite these tests belong to"),
    (r"^\.venvs/benchmarl/", "BenchMARL lives in its own venv (.venvs/benchmarl)"),
    (r"^\.venvs/rllib/", "RLlib lives in its own venv (.venvs/rllib)"),
    (r"^\.venvs/torchrl/", "TorchRL lives in its own venv (.venvs/torchrl)"),
    (r"from torchrl", "TorchRL lives in its own venv (.venvs/torchrl)"),
    (r"from benchmarl", "BenchMARL lives in its own venv (.venvs/benchmarl)"),
    (r"--policy runs/benchmarl\S*/actor\.npz", "evaluates the actor of the BenchMARL run above (BenchMARL's venv)"),
    (r"^tensorboard ", "a server: it runs until stopped"),
    (r"^python -m baselines\.suite \S+$", "trains every learned row of the table: hours on 2 cores"),
    (r"^python -m baselines\.suite .*--no-train", "evaluates the runs of the whole table (hours to train)"),
    (r"^mkdocs build", "builds this site from the checkout's mkdocs.yml (.ci/run builds it, --strict)"),
    (r"^mkdocs serve", "a server: it runs until stopped (the site it serves is built by .ci/run)"),
]

#: Blocks marked ``docs_slow``: a pattern found in the block (``re.search``, multiline), and what
#: takes the time (2 cores, warm numba cache, another job on the other core); a block that needs
#: a slow one (:data:`NEEDS`) is slow too.  Every process that loads torch costs ~10 s.
SLOW: list[tuple[str, str]] = [
    (r"^python -m baselines\.train configs/(?!.*--check)", "trains: ~10-13 s per run (torch and SB3, one rollout, "
                                                           "an evaluation); the blocks with runs take 39-100 s"),
    (r"--policy runs/\S+\.zip", "loads an SB3 model: ~10 s per command (torch)"),
    (r"vd-env reproduce", "the paper's four cases and their figures: ~21 s without the GIFs"),
    (r"python -m baselines\.faults", "the fault campaign's fixed cases: ~27 s"),
    (r"^python -m baselines\.benchmark --from-policies --out", "re-plays every shipped model on its row's 100 "
                                                               "episodes: 83 s with 2 shipped rows, minutes with 15"),
]

#: What a block builds on: ``(document, pattern in the block, pattern in the earlier block it
#: needs, why)``.  A test run on its own (``-k``), or with ``docs_slow`` left out, first runs
#: the blocks its block needs; in a full run the document's blocks run in order anyway.
NEEDS: list[tuple[str, str, str, str]] = [
    ("baselines/README.md", r"runs/ppo_residual_carry/final_model\.zip",
     r"^python -m baselines\.train configs/train/ppo_residual_carry\.yaml +#", "the model the Train block makes"),
    ("docs/guide/trained_policy.md", r'load_policy\("runs/my_carry/', r"--set run_name=my_carry$",
     "the run the block above makes"),
    ("docs/custom-tasks.md", r'task="my_task\.yaml"|render my_task\.yaml', r"^# my_task\.yaml",
     "the task file the block above writes"),
    ("docs/custom-tasks.md", r"vd-env check my_scenario\.yaml", r"^# my_scenario\.yaml",
     "the scenario file the block above writes"),
]

#: Folders of the checkout a document's commands read, copied into its folder (so that what a
#: command writes there, e.g. a row added to ``docs/benchmark/table.json``, never reaches the checkout).
COPIED = ("policies", "docs/benchmark", "docs/results")
LANGS = {"bash", "sh", "python", "yaml", "text"}
TIMEOUT = 600  # s per command
FENCE = re.compile(r"^(\s*)```\s*([\w-]*)\s*$")
COMMENT = re.compile(r"\s+#\s.*$|^#.*$")


@dataclasses.dataclass(frozen=True)
class Block:
    doc: str  # path relative to the repository
    line: int  # 1-based line of the block's first line of code
    lang: str
    text: str

    @property
    def id(self) -> str:
        return f"{self.doc}:{self.line}"

    def commands(self) -> list[str]:
        """The block's commands: one per line, ``a && b`` split, comments removed."""
        out = []
        for line in self.text.replace("\\\n", " ").splitlines():  # a line continued with \ is one command
            line = COMMENT.sub("", line).strip()
            out += [part.strip() for part in line.split(" && ") if part.strip()]
        return out


def doc_files() -> list[str]:
    docs = ["README.md", "baselines/README.md"]
    docs += sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").rglob("*.md"))
    return [d for d in docs if d not in GENERATED]


def fenced_blocks(doc: str) -> list[Block]:
    lines = (ROOT / doc).read_text().splitlines()
    blocks, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, lang = m.group(1), m.group(2)
        j = i + 1
        while j < len(lines) and lines[j].strip() != "```":
            j += 1
        assert j < len(lines), f"{doc}:{i + 1}: a code fence that is never closed"
        body = "\n".join(line[len(indent):] if line.startswith(indent) else line for line in lines[i + 1:j])
        blocks.append(Block(doc, i + 2, lang, body + "\n"))
        i = j + 1
    return blocks


ALL_BLOCKS = [b for doc in doc_files() for b in fenced_blocks(doc)]
RUN_BLOCKS = [b for b in ALL_BLOCKS if b.lang != "text"]


def skip_reason(command: str) -> str | None:
    return next((why for pattern, why in SKIP if re.search(pattern, command)), None)


def budgeted(command: str) -> str:
    for pattern, replacement, _ in BUDGET:
        command = re.sub(pattern, replacement, command)
    return command


def needs(block: Block) -> list[Block]:
    """The earlier blocks of its document that ``block`` builds on (:data:`NEEDS`)."""
    out = []
    for doc, mine, theirs, _ in NEEDS:
        if doc == block.doc and re.search(mine, block.text, re.M):
            out += [b for b in RUN_BLOCKS if b.doc == doc and b.line < block.line and re.search(theirs, b.text, re.M)]
    return out


def is_slow(block: Block) -> bool:
    return any(re.search(pattern, block.text, re.M) for pattern, _ in SLOW) or any(is_slow(b) for b in needs(block))


# ---------------------------------------------------------------------------- running
class Workspace:
    """One document's folder: its blocks run here, in order."""

    def __init__(self, path: Path):
        self.path = path
        for name in ("configs", "baselines", "tools"):
            (path / name).symlink_to(ROOT / name, target_is_directory=True)
        for name in COPIED:  # what commands read and may rewrite (a table, a shipped policy): copies
            if (ROOT / name).is_dir():
                shutil.copytree(ROOT / name, path / name)
        self.env = dict(os.environ)
        self.env.update({
            "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
            "MPLBACKEND": "Agg",
            "SDL_VIDEODRIVER": "dummy",
            "MINARI_DATASETS_PATH": str(path / "minari-home"),  # Minari's default location, kept out of ~
            # torch on one thread, as docs/benchmark/README.md runs it: on 2 shared cores its default
            # (every core) made an SB3 model's evaluation 8x slower (10 Carry episodes: 16.7 s, not 2.0 s)
            "OMP_NUM_THREADS": "1",
        })
        self.outcome: dict[str, str] = {}  # block id -> "passed" / "skipped: ..." / "failed: ..."

    def run(self, block: Block) -> list[str]:
        """Run ``block``; returns the skip reasons of what it did not run (a failure raises)."""
        self.outcome[block.id] = "failed"
        runner = {"bash": self._bash, "sh": self._bash, "python": self._python, "yaml": self._yaml}[block.lang]
        skipped = runner(block)
        self.outcome[block.id] = "passed"
        return skipped

    def _exec(self, args: list[str], what: str, block: Block) -> subprocess.CompletedProcess:
        start = time.perf_counter()
        try:
            done = subprocess.run(args, cwd=self.path, env=self.env, capture_output=True, text=True, timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{block.id}: {what} did not finish within {TIMEOUT} s")
        print(f"{block.id}: {what}: exit {done.returncode} in {time.perf_counter() - start:.1f} s")
        if done.returncode != 0:
            pytest.fail(f"{block.id}: {what} exited with {done.returncode}\n--- stdout (end)\n{done.stdout[-3000:]}"
                        f"\n--- stderr (end)\n{done.stderr[-3000:]}", pytrace=False)
        return done

    def _bash(self, block: Block) -> list[str]:
        skipped = []
        for command in block.commands():
            why = skip_reason(command)
            if why:
                skipped.append(f"{command}  [skipped: {why}]")
                continue
            m = re.fullmatch(r"export ((?:\w+=\S*\s*)+)", command)
            if m:  # the environment of the lines that follow
                self.env.update(item.split("=", 1) for item in m.group(1).split())
                continue
            run = budgeted(command)
            shown = command if run == command else f"{command}  [run as: {run}]"
            self._exec(["bash", "-c", run], shown, block)
        return skipped

    def _python(self, block: Block) -> list[str]:
        why = skip_reason(block.text)
        if why:
            compile("\n" * (block.line - 1) + block.text, block.doc, "exec")  # still valid Python
            return [f"python block  [skipped: {why}]"]
        script = self.path / f"_doc_{re.sub(r'[^A-Za-z0-9]+', '_', block.doc)}_{block.line}.py"
        script.write_text("\n" * (block.line - 1) + block.text)  # tracebacks give the document's lines
        done = self._exec([sys.executable, script.name], "python block", block)
        for expected in re.findall(r"^\s*print\(.*\)\s+# prints (.+?)\s*$", block.text, re.M):
            assert expected in done.stdout, \
                f"{block.id}: expected {expected!r} in its output, got:\n{done.stdout[-2000:]}"
        return []

    def _yaml(self, block: Block) -> list[str]:
        m = re.match(r"#\s*(\S+\.ya?ml)\b", block.text)
        assert m, f"{block.id}: a yaml block must be a file the reader writes, named on its first line (# name.yaml)"
        path = self.path / m.group(1)
        path.write_text(block.text)
        data = yaml.safe_load(block.text)
        assert isinstance(data, dict), f"{block.id}: not a YAML mapping"
        if "scenario" in data:
            loader = "from vd_env.tasks import make_task as load"
        elif "arms" in data:
            loader = "from vd_env import load_scenario as load"
        elif "algo" in data or "hyperparameters" in data:
            loader = "from baselines.train import load_config as load"
        else:
            pytest.fail(f"{block.id}: neither a task, a scenario nor a training config: {sorted(data)}")
        self._exec([sys.executable, "-c", f"{loader}; load({str(path)!r})"], f"load {m.group(1)}", block)
        return []


@pytest.fixture(scope="session")
def workspaces(tmp_path_factory):
    made: dict[str, Workspace] = {}

    def get(doc: str) -> Workspace:
        if doc not in made:
            made[doc] = Workspace(tmp_path_factory.mktemp(re.sub(r"[^A-Za-z0-9]+", "_", doc)))
        return made[doc]

    return get


def _run_needs(ws: Workspace, block: Block) -> None:
    """Run what ``block`` builds on, if this session has not (a failure fails ``block``)."""
    for earlier in needs(block):
        if earlier.id in ws.outcome:
            continue
        _run_needs(ws, earlier)
        try:
            ws.run(earlier)
        except (Exception, pytest.fail.Exception) as exc:
            pytest.fail(f"{block.id}: the block {earlier.id} it builds on failed: {exc}", pytrace=False)


def _param(block: Block):
    return pytest.param(block, id=block.id, marks=[pytest.mark.docs_slow] if is_slow(block) else [])


@pytest.mark.parametrize("block", [_param(b) for b in RUN_BLOCKS])
def test_documented_block_works(block: Block, workspaces):
    ws = workspaces(block.doc)
    _run_needs(ws, block)
    skipped = ws.run(block)
    for line in skipped:
        print(f"{block.id}: {line}")
    if skipped and len(skipped) == len(block.commands() if block.lang in ("bash", "sh") else [block]):
        pytest.skip(f"{block.id}: " + "; ".join(sorted({s.split("[skipped: ", 1)[1].rstrip("]") for s in skipped})))


# ---------------------------------------------------------------------------- the tables themselves
def test_blocks_are_found():
    docs = {b.doc for b in ALL_BLOCKS}
    assert {"README.md", "baselines/README.md"} <= docs
    assert len(RUN_BLOCKS) >= 20


def test_every_fence_has_a_known_language():
    """An untagged or unknown fence would not be run: every fence says what it is."""
    bad = [f"{b.id} ```{b.lang}" for b in ALL_BLOCKS if b.lang not in LANGS]
    assert not bad, f"fences without a known language ({', '.join(sorted(LANGS))}): {bad}"


def test_generated_pages_exist_and_hold_no_code():
    for doc in sorted(GENERATED):
        assert (ROOT / doc).is_file(), f"{doc} is listed as generated but does not exist"
        assert "```" not in (ROOT / doc).read_text(), f"{doc} holds a code block: it must be tested, not excluded"


def test_every_rule_is_used():
    """A budget, skip or slow rule that no documented command uses is stale."""
    commands = [c for b in RUN_BLOCKS if b.lang in ("bash", "sh") for c in b.commands()]
    python = [b.text for b in RUN_BLOCKS if b.lang == "python"]
    for pattern, _, why in BUDGET:
        assert any(re.search(pattern, c) for c in commands), f"BUDGET rule {pattern!r} ({why}) matches no command"
    for pattern, why in SKIP:
        assert any(re.search(pattern, c) for c in commands + python), f"SKIP rule {pattern!r} ({why}) matches nothing"
    for pattern, why in SLOW:
        assert any(re.search(pattern, b.text, re.M) for b in RUN_BLOCKS), \
            f"SLOW rule {pattern!r} ({why}) matches no block"
    for doc, mine, theirs, why in NEEDS:
        users = [b for b in RUN_BLOCKS if b.doc == doc and re.search(mine, b.text, re.M)]
        assert users, f"NEEDS rule {mine!r} ({why}) matches no block of {doc}"
        for b in users:
            if not re.search(theirs, b.text, re.M):
                assert len(needs(b)) >= 1, f"{b.id}: NEEDS rule {why!r}: no earlier block matches {theirs!r}"


def test_commands_are_concrete():
    """A command with a placeholder (CONFIG, NAME, TASK ...) cannot work as written."""
    commands = [c for b in RUN_BLOCKS if b.lang in ("bash", "sh") for c in b.commands()]
    bad = [c for c in commands if re.search(r"\b(CONFIG|NAME|TASK|PATH|FILE|DIR)\b", c) and not skip_reason(c)]
    assert not bad, bad


def test_budget_rules_change_what_they_say():
    assert budgeted("python -m baselines.train configs/train/smoke.yaml --check") == \
        "python -m baselines.train configs/train/smoke.yaml --check"
    assert budgeted("python -m baselines.train configs/train/ppo_residual_carry.yaml --set total_timesteps=20000") == (
        "python -m baselines.train configs/train/ppo_residual_carry.yaml --set total_timesteps=20000 "
        "--set total_timesteps=512 --set checkpoint_freq=6144 --set run_name=ppo_residual_carry_20k")
    assert budgeted("python -m baselines.evaluation Carry --episodes 100 --seed 3") == \
        "python -m baselines.evaluation Carry --episodes 2 --seed 3"
    assert budgeted("vd-env render Carry --out x.png") == "vd-env render Carry --out x.png"
    assert budgeted("vd-env render Carry --out x.gif") == "vd-env render Carry --out x.gif --max-steps 20"
    assert skip_reason("pip install -e .") == "installs"
    assert skip_reason("python -m baselines.suite configs/benchmark/learned.yaml")
    assert not skip_reason("python -m baselines.suite configs/benchmark/learned.yaml --print-commands")


# ---------------------------------------------------------------------------- generated tables are current
def _tool(name: str):
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import importlib

        return importlib.import_module(name)
    finally:
        sys.path.remove(str(ROOT / "tools"))


def test_task_sizes_table_is_current():
    """docs/guide/spaces.md's table is what tools/task_sizes.py prints now."""
    page = ROOT / "docs/guide/spaces.md"
    assert _tool("doc_tables").read_between(page, "task_sizes") == _tool("task_sizes").table(), \
        "stale: python tools/task_sizes.py --write docs/guide/spaces.md"


def test_hyperparameter_tables_are_current():
    """docs/guide/hyperparameters.md's tables are what tools/hyperparameters.py prints now."""
    page = ROOT / "docs/guide/hyperparameters.md"
    assert _tool("doc_tables").read_between(page, "hyperparameters") == _tool("hyperparameters").tables(), \
        "stale: python tools/hyperparameters.py --write docs/guide/hyperparameters.md"


def _markdown_table(text: str, first_header: str) -> list[list[str]]:
    """The body rows of the Markdown table whose first header cell is ``first_header``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if re.match(rf"\|\s*{re.escape(first_header)}\s*\|", line))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip().strip("|").split("|")])
    return rows


def _literal(cell: str):
    import ast

    assert re.fullmatch(r"`[^`]+`", cell), f"a default must be a Python literal in backticks, got {cell!r}"
    return ast.literal_eval(cell.strip("`"))


def test_env_keyword_table_is_complete_and_right():
    """docs/guide/env_keywords.md: every keyword exists where the table says (and only there),
    with the default it says; every task override is in it, with Carry's value (its latest version)."""
    import inspect

    from vd_env import multi_arm_v0
    from vd_env.env.gym import MultiArmGymEnv, MultiArmVectorEnv
    from vd_env.env.parallel import MultiArmParallelEnv
    from vd_env.tasks import make_task
    from vd_env.tasks.spec import override_names

    text = (ROOT / "docs/guide/env_keywords.md").read_text()
    envs = {"parallel_env": MultiArmParallelEnv, "gymnasium.make": MultiArmGymEnv, "make_vec": MultiArmVectorEnv}
    task_keywords = inspect.signature(make_task).parameters  # version and max_cycles reach the task
    rows = _markdown_table(text, "keyword")
    for name, *marks, default, _ in rows:
        name = name.strip("`")
        for (where, cls), mark in zip(envs.items(), marks, strict=True):
            params = inspect.signature(cls).parameters
            if mark == "yes":
                assert name in params or name in task_keywords, f"{name}: not a keyword of {where}"
                expected = (params[name] if name in params else task_keywords[name]).default
                assert _literal(default) == expected, \
                    f"{name}: {where}'s default is {expected!r}, the table says {default}"
            else:
                assert mark == "-" and name not in params, f"{name}: the table says {mark!r} for {where}"
    fields = {name.strip("`"): default for name, default, _ in _markdown_table(text, "task field")}
    assert set(fields) | {"max_cycles"} == override_names(), "the task fields table and override_names() differ"
    assert "max_cycles" in {r[0].strip("`") for r in rows}
    carry = make_task("Carry")
    for name, default in fields.items():
        group = next((g for g in (carry.timing, carry.success, carry.reward, carry.action) if hasattr(g, name)), None)
        if group:
            actual = getattr(group, name)
        else:
            actual = (getattr(carry.scenario, name) if name in ("inertia", "avoidance", "arrival_feedforward")
                      else getattr(carry, name, None))
        if name == "collision_free":
            actual = carry.randomise.collision_free
        if name == "scenario":  # a file's name: the scenario it loads is Carry's
            from vd_env.resources import config_path
            from vd_env.scenario import load_scenario
            loaded = load_scenario(config_path(_literal(default)))
            import dataclasses

            # the file's; Carry's avoidance and arrival_feedforward are a task version's overrides (their rows)
            same = dataclasses.replace(carry.scenario, avoidance=loaded.avoidance,
                                       arrival_feedforward=loaded.arrival_feedforward)
            assert loaded == same, "scenario: not Carry's"
            continue
        if name == "obstacle_passable":  # Carry has no post: its default is False
            actual = carry.physics.obstacle is not None and carry.physics.obstacle.passable
        if name == "avoidance" and isinstance(_literal(default), dict):  # the fields it names, the rest defaults
            import dataclasses

            from vd_env.scenario import Avoidance
            assert dataclasses.replace(Avoidance(), **_literal(default)) == actual, \
                f"avoidance: Carry has {actual!r}, the table says {default}"
            continue
        assert _literal(default) == actual, f"{name}: Carry has {actual!r}, the table says {default}"
    env = multi_arm_v0.parallel_env(task="Carry", **{name: _literal(d) for name, d in fields.items()})  # all accepted
    env.close()


# ---------------------------------------------------------------------------- the site's task pages
def test_every_task_has_a_current_page():
    """docs/tasks/: one page per registered task with its picture, the index, mkdocs.yml's task
    nav, each what tools/task_pages.py writes now (from the registry and the benchmark's tables)."""
    from vd_env.tasks import TASK_NAMES

    pages = _tool("task_pages")
    for task in TASK_NAMES:
        page = ROOT / "docs/tasks" / f"{task}.md"
        assert page.is_file(), f"no page for {task}: python tools/task_pages.py"
        text = page.read_text()
        assert text.startswith(f"# {task}\n")
        picture = re.search(rf"!\[[^\]]*\]\(\.\./figures/tasks/({task}\.(?:png|gif))\)", text)
        assert picture and (ROOT / "docs/figures/tasks" / picture.group(1)).is_file(), f"{task}: no picture"
        assert f"tasks/{task}.md" in pages.read_nav(), f"{task}: not in mkdocs.yml's nav"
    assert pages.stale() == [], "stale: python tools/task_pages.py"


def test_task_pages_report_the_benchmark():
    """A task page's expert rows are table.json's and expert_table.md's (both worlds), not a copy."""
    import json

    rows = json.loads((ROOT / "docs/benchmark/table.json").read_text())["rows"]
    carry = (ROOT / "docs/tasks/CarryPhysics.md").read_text()
    expert = next(r for r in rows if r["task"] == "CarryPhysics" and r["policy"] == "expert")
    assert f"| expert (residual) | {expert['world']} | {100 * expert['success_rate']:.0f}% " in carry
    for world in ("virtual", "pymunk"):
        assert re.search(rf"^\| {world} \| \d+% \(\d+-\d+%\) \|", carry, re.M), f"no {world} row of the expert table"
