"""The reliability campaign: generated bad input, random valid configs and adversarial
actions, checked for tracebacks, non-finite outputs and silent accepts.

    python -m baselines.faults --cases 2000 --seed 0 --out docs/reliability.md

It lives beside the baselines, not in ``vd_env``: it drives the command line, writes
``docs/reliability.md`` and mutates the baselines' training configs too, which the library
never imports.

Each case belongs to one category and ends in one of these outcomes:

* ``ok``: a valid input ran (every value leaving ``reset``/``step`` finite in its own
  dtype: float32 observations, rewards and info numbers), or a bad input was refused with
  the project's own error (:class:`~vd_env.scenario.ConfigError`, ``TypeError``,
  ``ValueError``, ``RuntimeError`` for misuse; exit status 2 and a one-line
  ``vd-env: error`` for the command line), in under :data:`SLOW_SECONDS` and with a message of
  at most :data:`vd_env.yamlio.MAX_MESSAGE` characters (plus the file name);
* ``crash``: any other exception (a traceback a user would see);
* ``non-finite``: NaN or inf (or a value beyond float32) left the env;
* ``silent``: an input that must be refused (a bool where a number is meant, a repeated key,
  an action of strings...) was accepted;
* ``slow``: an answer took longer than :data:`SLOW_SECONDS` (or a message was too long).

Categories: ``bad files`` (mutated scenario and task YAML and the baselines' training
configs (:func:`training_configs`), plus alias bombs,
deep nesting, huge lists, binary and UTF-16 files), ``random configs`` (random feasible
teams and task settings, run with random actions), ``actions`` (adversarial values and
badly typed actions through all three env interfaces), ``long runs`` (a vector env for
thousands of steps under adversarial actions), ``api misuse`` and ``command line``; and the
edges of what a number, a time or a count can be: ``special files`` (FIFOs, devices, folders
and links to FIFOs as configs and outputs), ``huge numbers`` (whole numbers too large for a
float in every override and scenario field), ``durations`` (times far below their step and far
beyond any episode), ``work bounds`` (settings that would make a step take minutes or a batch
exhaust memory), ``singular paths`` (random teams with a relative arm: ``vd-env check`` and
``plan`` agree), ``physics steps`` (the expert at physics steps from 1e-4 to 1/200 s keeps its
grasps) and ``aec env`` (misuse of the AEC env).
The fast part of this campaign runs in the default test suite (``tests/test_faults.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import math
import sys
import tempfile
import time
import traceback
from collections import Counter, defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vd_env.resources import CONFIG_DIR, TASK_DIR
from vd_env.yamlio import MAX_MESSAGE, read_yaml

#: An answer slower than this (s) counts as ``slow``.
SLOW_SECONDS = 1.0
OUTCOMES = ("ok", "crash", "non-finite", "silent", "slow")
CATEGORIES = ("bad files", "random configs", "actions", "long runs", "api misuse", "command line", "special files",
              "huge numbers", "durations", "work bounds", "singular paths", "physics steps", "aec env")
_F32_MAX = float(np.finfo(np.float32).max)


@dataclass
class Report:
    """Outcome counts per category, and the first few failures of each kind."""

    counts: dict = field(default_factory=lambda: defaultdict(Counter))
    examples: dict = field(default_factory=lambda: defaultdict(list))

    def add(self, category: str, outcome: str, detail: str = "") -> None:
        self.counts[category][outcome] += 1
        if outcome != "ok" and len(self.examples[outcome]) < 20:
            self.examples[outcome].append(f"[{category}] {detail}")

    def total(self, outcome: str) -> int:
        return sum(c[outcome] for c in self.counts.values())

    def table(self) -> str:
        rows = ["| category | cases | crashes (tracebacks) | non-finite outputs | silent accepts | slow answers |",
                "|---|---:|---:|---:|---:|---:|"]
        for cat in CATEGORIES:
            c = self.counts.get(cat, Counter())
            rows.append(
                f"| {cat} | {sum(c.values())} | {c['crash']} | {c['non-finite']} | {c['silent']} | {c['slow']} |"
            )
        allc = Counter()
        for c in self.counts.values():
            allc.update(c)
        rows.append(f"| **all** | {sum(allc.values())} | {allc['crash']} | {allc['non-finite']} | {allc['silent']} "
                    f"| {allc['slow']} |")
        return "\n".join(rows)


# ----------------------------------------------------------------------------- checks
def _finite_value(x: Any) -> bool:
    """Every number in ``x`` (arrays, dicts, lists, scalars) finite in its own dtype."""
    if isinstance(x, dict):
        return all(_finite_value(v) for v in x.values())
    if isinstance(x, (list, tuple)):
        return all(_finite_value(v) for v in x)
    if x is None or isinstance(x, (bool, str, np.bool_)):
        return True
    if isinstance(x, (int, np.integer)):
        return True
    if isinstance(x, (float, np.floating)):
        return math.isfinite(float(x)) and abs(float(x)) <= _F32_MAX
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "biu":
            return True
        if x.dtype.kind == "f":
            return bool(np.isfinite(x).all() and (np.abs(x) <= _F32_MAX).all())
        return all(_finite_value(v) for v in x.ravel())
    return True


def _finite_outputs(*values) -> bool:
    """Observations, rewards and infos finite; ``time_to_target`` may be NaN (not reached)."""
    out = []
    for v in values:
        if isinstance(v, dict):
            v = {k: w for k, w in v.items() if "time_to_target" not in str(k)}
            v = {k: ({kk: ww for kk, ww in w.items() if kk != "time_to_target"} if isinstance(w, dict) else w)
                 for k, w in v.items()}
        out.append(v)
    return all(_finite_value(v) for v in out)


_REFUSALS: tuple[type[Exception], ...] = (ValueError, TypeError, RuntimeError)


class AcceptedThenFailed(Exception):
    """An input was accepted, and running it then raised: counted as a crash."""


def _run_case(report: Report, category: str, name: str, fn: Callable[[], Any], *, must_refuse: bool,
              refusals: tuple[type[Exception], ...] = _REFUSALS) -> None:
    """Run ``fn``; it returns True for 'ran and finite', False for 'non-finite', or raises."""
    start = time.perf_counter()
    try:
        with warnings_as_nothing():
            result = fn()
    except refusals as exc:
        elapsed = time.perf_counter() - start
        message = str(exc)
        if elapsed > SLOW_SECONDS:
            report.add(category, "slow", f"{name}: refused in {elapsed:.2f} s")
        elif len(message) > MAX_MESSAGE + 300:
            report.add(category, "slow", f"{name}: a {len(message)}-character message")
        elif "Traceback" in message:
            report.add(category, "crash", f"{name}: {message[:300]}")
        else:
            report.add(category, "ok")
        return
    except Exception as exc:  # noqa: BLE001 - counting them is the point
        tb = traceback.format_exception(type(exc), exc, exc.__traceback__)
        where = "".join(tb[-3:])[-600:]
        report.add(category, "crash", f"{name}: {type(exc).__name__}: {str(exc)[:200]}\n{where}")
        return
    elapsed = time.perf_counter() - start
    if isinstance(result, str) and result.startswith("slow"):
        report.add(category, "slow", f"{name}: {result}")
    elif result is False:
        report.add(category, "non-finite", name)
    elif must_refuse:
        report.add(category, "silent", name)
    elif result != "ran" and elapsed > SLOW_SECONDS and category in ("bad files", "api misuse"):
        report.add(category, "slow", f"{name}: {elapsed:.2f} s")
    else:
        report.add(category, "ok")


@contextlib.contextmanager
def warnings_as_nothing():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


# ----------------------------------------------------------------------------- bad files
def _load_yaml(path: Path) -> Any:
    return yaml.safe_load(path.read_text())


def _leaves(node, path=()):
    """Every (path, value) of a nested dict/list."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, path + (i,))
    yield path, node


def _set(node, path, value):
    node = copy.deepcopy(node)
    target = node
    for k in path[:-1]:
        target = target[k]
    target[path[-1]] = value
    return node


#: Values that no numeric field may accept.
_NOT_NUMBERS = [True, False, None, "abc", "1e400", ".nan", [1.0, 2.0], {"a": 1}, "", "pi pi", "4pi/0", 10**400]
#: Values that no boolean field may accept.
_NOT_BOOLS = ["false", "no", "yes", 0, 1, None, 1.0, [True]]


def _mutations(base: dict, rng: np.random.Generator, *, bool_fields: set, optional_structs: set,
               nullable: set = frozenset()) -> tuple[dict, bool, str]:
    """A mutated copy of ``base``, whether it must be refused, and what was done (``nullable``:
    paths where null means "the default")."""
    leaves = [(p, v) for p, v in _leaves(base) if p]
    kind = rng.integers(6)
    if kind == 0:  # a numeric leaf gets a non-number
        nums = [(p, v) for p, v in leaves if isinstance(v, (int, float)) and not isinstance(v, bool)]
        p, _ = nums[rng.integers(len(nums))]
        bad = _NOT_NUMBERS[rng.integers(len(_NOT_NUMBERS))]
        if isinstance(bad, str) and bad == ".nan":
            bad = float("nan")
        return _set(base, p, bad), not (bad is None and p in nullable), f"{'.'.join(map(str, p))} = {str(bad)[:30]}"
    if kind == 1 and bool_fields:  # a boolean field gets a non-boolean
        p = sorted(bool_fields)[rng.integers(len(bool_fields))]
        bad = _NOT_BOOLS[rng.integers(len(_NOT_BOOLS))]
        try:
            return _set(base, p, bad), True, f"{'.'.join(map(str, p))} = {bad!r}"
        except (KeyError, IndexError, TypeError):
            pass
    if kind == 2:  # a list becomes a scalar, or a mapping becomes a number
        structs = [(p, v) for p, v in leaves if isinstance(v, (list, dict)) and p not in optional_structs]
        if structs:
            p, v = structs[rng.integers(len(structs))]
            bad = [0, 5, 0.4, "x"][rng.integers(4)]
            return _set(base, p, bad), True, f"{'.'.join(map(str, p))} = {bad!r} (was a {type(v).__name__})"
    if kind == 3:  # an unknown key in some mapping
        maps = [(p, v) for p, v in _leaves(base) if isinstance(v, dict)]
        p, v = maps[rng.integers(len(maps))]
        new = copy.deepcopy(base)
        target = new
        for k in p:
            target = target[k]
        target["unknwn_key"] = 1
        return new, True, f"unknown key under {'.'.join(map(str, p)) or 'top level'}"
    if kind == 4:  # a numeric leaf scaled or negated: may be valid, may be refused
        nums = [(p, v) for p, v in leaves if isinstance(v, (int, float)) and not isinstance(v, bool)]
        p, v = nums[rng.integers(len(nums))]
        factor = float(rng.choice([-1.0, 0.0, 0.5, 2.0, 1e3, 1e-3]))
        new = v * factor if isinstance(v, float) else int(v * factor) if factor == int(factor) else v * factor
        return _set(base, p, new), False, f"{'.'.join(map(str, p))} = {new!r}"
    # a list entry dropped or repeated
    lists = [(p, v) for p, v in leaves if isinstance(v, list) and v]
    p, v = lists[rng.integers(len(lists))]
    new = v[:-1] if rng.random() < 0.5 else v + v[-1:]
    return _set(base, p, new), False, f"{'.'.join(map(str, p))} has {len(new)} entries"


def _raw_files(tmp: Path) -> list[tuple[str, Path, bool]]:
    """Hand-made bad files: (name, path, must be refused)."""
    files = []

    def add(name, content: bytes | str, must=True):
        path = tmp / f"raw_{len(files)}.yaml"
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        files.append((name, path, must))

    fig5 = (CONFIG_DIR / "paper_fig5.yaml").read_text()
    bomb = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    prev = "a"
    for c in "bcdefghi":
        bomb += f"{c}: &{c} [" + ",".join([f"*{prev}"] * 9) + "]\n"
        prev = c
    add("alias bomb (1 KB)", bomb)
    add("deep nesting", "arms: " + "[" * 5000 + "]" * 5000 + "\n")
    add("deep mapping nesting", "a:\n" + "".join("  " * i + "b:\n" for i in range(1, 400)))
    add(
        "20,000-link arm",
        fig5.replace("links: [0.4, 0.4, 0.4, 0.4]", "links: [" + ", ".join(["0.01"] * 20000) + "]", 1),
    )
    add("50 MB links list", "arms:\n  - links: [" + "0.1, " * (50 * 1024 * 1024 // 5) + "0.1]\n")
    add("top-level list", "[" + "1, " * 2_000_000 + "1]\n")
    add("long name", fig5.replace("name: paper-fig5", "name: " + "x" * 200_000))
    add("50 MB name", "name: " + "x" * (50 * 1024 * 1024) + "\n")
    add("huge integer dt", fig5.replace("dt: 0.01", "dt: 1" + "0" * 400))
    add("binary file", bytes(range(256)) * 8)
    add("UTF-16 file", fig5.encode("utf-16"))
    add("latin-1 file", fig5.replace("paper-fig5", "papér").encode("latin-1"))
    add("not YAML", "arms: [1, 2\n  - : ]]\n")
    add("repeated key", fig5 + "dt: 0.02\n")
    add("empty file", "")
    add("self-referencing alias", "arms: &a [*a]\n")
    add(
        "long expression",
        fig5.replace(
            "target: [0.2, 0.25, 0.5235987755982988]", "target: [0.2, 0.25, '" + "(" * 300 + "pi" + ")" * 300 + "']"
        ),
    )
    add(
        "huge power expression",
        fig5.replace("target: [0.2, 0.25, 0.5235987755982988]", "target: [0.2, 0.25, '9**9**9']"),
    )
    add(
        "4pi/3 written as in docs/custom-tasks.md",
        fig5.replace("target: [0.2, 0.25, 0.5235987755982988]", "target: [0.2, 0.25, pi/6]").replace(
            "grasp: [0.1, 0.0, 3.141592653589793]", "grasp: [0.1, 0.0, 1pi]"
        ),
        must=False,
    )
    return files


@dataclass(frozen=True)
class FileKind:
    """Another kind of YAML file to mutate (e.g. the baselines' training configs, added by
    ``python -m baselines.faults``; vd_env itself knows only scenarios and tasks): a valid
    ``base`` mapping, its ``loader``, and which fields are booleans, may take a bare value,
    or may be null."""

    base: dict
    loader: Callable[[Path], Any]
    bool_fields: frozenset = frozenset()
    optional_structs: frozenset = frozenset()
    nullable: frozenset = frozenset()


def bad_files(
    report: Report, rng: np.random.Generator, n: int, tmp: Path, extra_kinds: Sequence[FileKind] = ()
) -> None:
    """Mutated scenario, task and training files, and the hand-made ones."""
    from vd_env.scenario import load_scenario
    from vd_env.tasks.load import load_task

    cat = "bad files"
    for name, path, must in _raw_files(tmp):
        for loader, what in ((load_scenario, "scenario"), (load_task, "task")):
            _run_case(report, cat, f"{name} as a {what}", lambda p=path, f=loader: (f(p), True)[1],
                      must_refuse=must or what == "task")
    scenarios = {p.stem: _load_yaml(p) for p in sorted(CONFIG_DIR.glob("*.yaml"))}
    tasks = {p.stem: _load_yaml(p) for p in sorted(TASK_DIR.glob("*.yaml"))}
    for t in tasks.values():
        t["scenario"] = str((TASK_DIR / t["scenario"]).resolve())
    task_bools = {("randomise", "locked_joint"), ("randomise", "collision_free")}
    for k in range(n):
        path = tmp / f"mut_{k}.yaml"
        which = rng.integers(2 + len(extra_kinds))
        if which == 0:
            base = scenarios[sorted(scenarios)[rng.integers(len(scenarios))]]
            optional = {("arms", i, "fixed_joints") for i in range(8)}
            new, must, what = _mutations(base, rng, bool_fields=set(), optional_structs=optional,
                                         nullable={("task_point", "arrival_time")})  # null: no arrival time
            loader = load_scenario
        elif which == 1:
            name = sorted(tasks)[rng.integers(len(tasks))]
            base = tasks[name]
            bools = {p for p in task_bools if p[1] in base.get("randomise", {})} or task_bools
            # a range given as one number is a fixed range, by design
            scalar_ok = {("randomise", r, ax) for r in ("target", "initial_pose") for ax in ("x", "y", "phi")}
            scalar_ok |= {("physics", "obstacle", "along"), ("physics", "disturbance", "force"),
                          ("physics", "disturbance", "torque")}
            new, must, what = _mutations(base, rng, bool_fields=bools, optional_structs=scalar_ok,
                                         nullable={("arrival_time",)})  # documented: null = none
            loader = load_task
        else:
            kind = extra_kinds[which - 2]
            new, must, what = _mutations(copy.deepcopy(kind.base), rng, bool_fields=kind.bool_fields,
                                         optional_structs=kind.optional_structs, nullable=kind.nullable)
            loader = kind.loader
        text = yaml.safe_dump(new, sort_keys=False, allow_unicode=True)
        if rng.random() < 0.1 and isinstance(new, dict) and new:  # repeat a top-level key
            key = sorted(map(str, new))[0]
            text += f"{key}: {yaml.safe_dump(new[key], default_flow_style=True).strip()}\n" if key in new else ""
            must = must or key in new
            what += f"; repeated key {key}"
        path.write_text(text)
        if loader is load_task and not must:  # an accepted task must also run: a few steps, finite outputs
            def fn(p=path):
                start = time.perf_counter()
                spec = load_task(p)  # a refusal here is a clean answer ...
                if time.perf_counter() - start > SLOW_SECONDS:
                    return f"slow: loaded in {time.perf_counter() - start:.2f} s"
                try:  # ... but once accepted, any exception is a crash
                    return (
                        "ran" if _episode_parallel(spec, rng, 10, str(rng.choice(["residual", "absolute"]))) else False
                    )
                except Exception as exc:  # noqa: BLE001
                    raise AcceptedThenFailed(f"accepted, then {type(exc).__name__}: {exc}") from exc
        else:
            def fn(p=path, f=loader):
                return (f(p), True)[1]
        _run_case(report, cat, f"{loader.__module__.split('.')[-1]} {what}", fn, must_refuse=must)


# ----------------------------------------------------------------------------- running envs
def _random_task(rng: np.random.Generator):
    """A random task on a random feasible team (or None if none was drawn)."""
    from vd_env.scenario import scenario_from_dict
    from vd_env.scenario.generators import random_scenario
    from vd_env.tasks.load import check_reach
    from vd_env.tasks.spec import ActionScale, Randomise, Success, TaskSpec, Timing

    try:
        sc = random_scenario(rng)
    except RuntimeError:
        return None
    sc = scenario_from_dict(scenario_to_dict(sc), "random")  # and through the loader
    t = np.array(sc.target)
    w = rng.uniform(0.0, 0.05, 3)
    period = float(rng.choice([0.02, 0.05, 0.1]))
    spec = TaskSpec(
        name="Random",
        description="",
        scenario=sc,
        timing=Timing(
            control_period=period, planner_dt=period / float(rng.choice([1, 2])), max_cycles=int(rng.integers(5, 60))
        ),
        randomise=Randomise(
            target=tuple((float(a - b), float(a + b)) for a, b in zip(t, w, strict=True)),
            initial_pose=((0.0, 0.0),) * 3,
            locked_joint=bool(rng.random() < 0.2),
        ),
        success=Success(hold_time=float(rng.choice([0.0, 0.5]))),
        action=ActionScale(
            residual_scale=float(10 ** rng.uniform(-6, 6)), absolute_scale=float(10 ** rng.uniform(-6, 6))
        ),
    )
    try:
        from vd_env.tasks.spec import validate_task

        validate_task(spec, "random")
        check_reach(spec, "random")
    except ValueError:
        return None
    return spec


def scenario_to_dict(sc) -> dict:
    """A :class:`~vd_env.scenario.Scenario` as the mapping its YAML would hold."""
    arms = []
    for a in sc.arms:
        d = {"name": a.name, "base": list(a.base), "links": list(a.links), "contact": a.contact, "q0": list(a.q0),
             "fixed_joints": list(a.fixed_joints), "K": list(a.K), "B": list(a.B)}
        if a.relative_motion is not None:
            m = a.relative_motion
            d["relative_motion"] = {"start": list(m.start), "end": list(m.end), "t0": m.t0, "duration": m.duration,
                                    "profile": m.profile}
        arms.append(d)
    return {"name": sc.name, "duration": sc.duration, "dt": sc.dt,
            "task_point": {"pose": list(sc.task_pose), "target": list(sc.target), "inertia": list(sc.inertia)},
            "object": {"size": list(sc.object_size)}, "arms": arms}


def _adversarial(rng: np.random.Generator, shape, k: int) -> np.ndarray:
    """Finite but hostile actions: huge, bang-bang, alternating, tiny, noise."""
    kind = rng.integers(6)
    if kind == 0:
        return np.full(shape, float(rng.choice([-1e300, 1e300, -1e30, 1e30])))
    if kind == 1:
        return np.sign(rng.standard_normal(shape)) * (1.0 if k % 2 else -1.0)
    if kind == 2:
        return rng.standard_normal(shape) * 1e6
    if kind == 3:
        return np.full(shape, 5e-324)
    if kind == 4:
        return rng.uniform(-1, 1, shape)
    return np.zeros(shape)


def _episode_parallel(spec, rng, steps: int, action_mode: str, world=None) -> bool:
    from vd_env.env.parallel import parallel_env

    env = parallel_env(task=spec, action_mode=action_mode, world=world)
    try:
        obs, infos = env.reset(seed=int(rng.integers(2**31)))
        ok = _finite_outputs(obs, infos)
        for k in range(steps):
            if not env.agents:
                obs, infos = env.reset(seed=int(rng.integers(2**31)))
                ok &= _finite_outputs(obs, infos)
            acts = {a: _adversarial(rng, env.action_space(a).shape, k) for a in env.agents}
            obs, rew, term, trunc, infos = env.step(acts)
            ok &= _finite_outputs(obs, rew, infos) and all(np.float32(r) == np.float32(r) and abs(r) < _F32_MAX
                                                           for r in rew.values())
        ok &= bool(np.isfinite(env.state()).all())
        return ok
    finally:
        env.close()


def _episode_gym(spec, rng, steps: int, action_mode: str) -> bool:
    from vd_env.env.gym import MultiArmGymEnv

    env = MultiArmGymEnv(task=spec, action_mode=action_mode)
    try:
        obs, info = env.reset(seed=int(rng.integers(2**31)))
        ok = _finite_outputs(obs, info)
        for k in range(steps):
            obs, r, term, trunc, info = env.step(_adversarial(rng, env.action_space.shape, k))
            ok &= _finite_outputs(obs, np.float32(r) if abs(r) < _F32_MAX else r, info) and math.isfinite(r)
            if term or trunc:
                obs, info = env.reset()
                ok &= _finite_outputs(obs, info)
        return ok
    finally:
        env.close()


def _run_vector(spec, rng, steps: int, num_envs: int, action_mode: str) -> bool:
    from vd_env.env.gym import MultiArmVectorEnv

    env = MultiArmVectorEnv(num_envs=num_envs, task=spec, action_mode=action_mode)
    try:
        obs, infos = env.reset(seed=int(rng.integers(2**31)))
        ok = _finite_outputs(obs, infos)
        for k in range(steps):
            obs, r, term, trunc, infos = env.step(_adversarial(rng, env.action_space.shape, k))
            ok &= _finite_outputs(obs, r.astype(np.float32), infos) and bool(np.isfinite(r).all())
        return ok
    finally:
        env.close()


def random_configs(report: Report, rng: np.random.Generator, n: int) -> None:
    cat = "random configs"
    for k in range(n):
        mode = str(rng.choice(["residual", "absolute"]))

        def run(m=mode):
            spec = _random_task(rng)  # None: refused or infeasible, the loader's clean answer
            return True if spec is None else _episode_parallel(spec, rng, 40, m)

        _run_case(report, cat, f"random config {k}, {mode}", run, must_refuse=False, refusals=())


def _shipped(rng, physics: bool):
    from vd_env.tasks import PHYSICS_TASKS, TASK_NAMES, make_task

    names = [t for t in TASK_NAMES if (t in PHYSICS_TASKS) == physics]
    return make_task(names[rng.integers(len(names))])


#: Actions that must be refused: (name, value builder from the expected shape).
_BAD_ACTIONS: list[tuple[str, Callable[[tuple], Any]]] = [
    ("a dict", lambda s: {"a": np.zeros(s)}),
    ("an object array", lambda s: np.zeros(s, dtype=object)),
    ("booleans", lambda s: np.ones(s, dtype=bool)),
    ("numeric strings", lambda s: np.full(s, "0.5")),
    ("complex numbers", lambda s: np.zeros(s, dtype=complex) + 1j),
    ("a string", lambda s: "0.5"),
    ("None", lambda s: None),
    ("a ragged list", lambda s: [[0.0], [0.0, 1.0]]),
    ("NaN", lambda s: np.full(s, np.nan)),
    ("inf", lambda s: np.full(s, -np.inf)),
    ("one entry too many", lambda s: np.zeros(s[:-1] + (s[-1] + 1,))),
    ("an extra leading axis", lambda s: np.zeros((1,) + s)),
    ("an extra trailing axis", lambda s: np.zeros(s + (1,))),
    ("a scalar", lambda s: 0.0),
]


def _bad_action_case(rng, iface: str, bad: Callable) -> bool:
    from vd_env.env.gym import MultiArmGymEnv, MultiArmVectorEnv
    from vd_env.env.parallel import parallel_env

    spec = _shipped(rng, physics=False)
    if iface == "parallel":
        env = parallel_env(task=spec)
        env.reset(seed=0)
        shape = env.action_space(env.agents[0]).shape
        acts = {a: np.zeros(shape) for a in env.agents}
        acts[env.agents[int(rng.integers(len(env.agents)))]] = bad(shape)
        env.step(acts)
    elif iface == "parallel-list":
        env = parallel_env(task=spec)
        env.reset(seed=0)
        env.step([np.zeros(env.action_space(a).shape) for a in env.agents])
    elif iface == "gym":
        env = MultiArmGymEnv(task=spec)
        env.reset(seed=0)
        env.step(bad(env.action_space.shape))
    else:
        env = MultiArmVectorEnv(num_envs=2, task=spec)
        env.reset(seed=0)
        env.step(bad(env.action_space.shape))
    return True


def actions(report: Report, rng: np.random.Generator, n: int) -> None:
    cat = "actions"
    for _ in range(n):
        r = rng.random()
        if r < 0.4:
            iface = str(rng.choice(["parallel", "gym", "vector", "parallel-list"]))
            name, bad = _BAD_ACTIONS[rng.integers(len(_BAD_ACTIONS))]
            _run_case(report, cat, f"{iface} env given {name if iface != 'parallel-list' else 'a list of actions'}",
                      lambda i=iface, b=bad: _bad_action_case(rng, i, b), must_refuse=True)
        else:
            physics = rng.random() < 0.15
            spec = _shipped(rng, physics)
            mode = str(rng.choice(["residual", "absolute"]))
            iface = str(rng.choice(["parallel", "gym", "vector"]))
            steps = 15 if physics else 40
            if iface == "parallel":
                fn = partial(_episode_parallel, spec, rng, steps, mode)
            elif iface == "gym":
                fn = partial(_episode_gym, spec, rng, steps, mode)
            else:
                fn = partial(_run_vector, spec, rng, steps, 3, mode)
            _run_case(report, cat, f"{spec.name} ({iface}, {mode}) under adversarial actions", fn, must_refuse=False,
                      refusals=())


def long_runs(report: Report, rng: np.random.Generator, n: int, steps: int) -> None:
    cat = "long runs"
    for _ in range(n):
        spec = _shipped(rng, physics=False)
        mode = str(rng.choice(["residual", "absolute"]))
        _run_case(report, cat, f"{spec.name} vector env, {steps} steps, {mode}",
                  lambda s=spec, m=mode: _run_vector(s, rng, steps, 4, m), must_refuse=False, refusals=())


# ----------------------------------------------------------------------------- API misuse
def _misuse_cases() -> list[tuple[str, Callable[[], Any], bool]]:
    """(name, call, must be refused)."""
    from vd_env.env.gym import MultiArmGymEnv, MultiArmVectorEnv
    from vd_env.env.parallel import parallel_env

    def gym_after_end():
        env = MultiArmGymEnv(max_cycles=1)
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape))
        env.step(np.zeros(env.action_space.shape))

    def parallel_after_end():
        env = parallel_env(max_cycles=1)
        env.reset(seed=0)
        env.step({a: np.zeros(4) for a in env.agents})
        env.step({a: np.zeros(4) for a in env.agents})

    def vector_seed(seed):
        def run():
            env = MultiArmVectorEnv(num_envs=2)
            env.reset(seed=seed)
            return True
        return run

    cases = [
        ("gym step before reset", lambda: MultiArmGymEnv().step(np.zeros(12)), True),
        ("gym step after the end", gym_after_end, True),
        ("parallel step before reset", lambda: parallel_env().step({}), True),
        ("parallel step after the end", parallel_after_end, True),
        ("vector step before reset", lambda: MultiArmVectorEnv(num_envs=2).step(np.zeros((2, 12))), True),
        ("vector reset(seed=np.int64(5))", vector_seed(np.int64(5)), False),
        ("vector reset(seed=[1, None])", vector_seed([1, None]), False),
        ("vector reset(seed='a')", vector_seed("a"), True),
        ("vector reset(seed=1.5)", vector_seed(1.5), True),
        ("vector reset(seed=[1])", vector_seed([1]), True),
    ]
    for value in (None, 1.5, True, "2", 0, -3, [2]):
        cases.append((f"num_envs={value!r}", lambda v=value: MultiArmVectorEnv(num_envs=v), True))
    for value in (5, None, 1.5, ["Carry"], "Cary", "/nonexistent.yaml", "", b"Carry"):
        cases.append((f"parallel_env(task={value!r})", lambda v=value: parallel_env(task=v), True))
        cases.append((f"MultiArmGymEnv(task={value!r})", lambda v=value: MultiArmGymEnv(task=v), True))
    overrides = [("residual_scale", 1e40), ("absolute_scale", 1e-37), ("residual_scale", float("nan")),
                 ("max_cycles", 1.7), ("max_cycles", True), ("max_cycles", 0), ("position_tolerance", True),
                 ("position_tolerance", "0.1"), ("hold_time", -1), ("planner_dt", 0.5), ("control_period", 0.033),
                 ("progress", 1e300), ("position_scale", 1e-300), ("law", 5), ("law", "bogus"), ("residual_scael", 1.0)]
    for key, value in overrides:
        cases.append((f"parallel_env({key}={value!r})", lambda k=key, v=value: parallel_env(**{k: v}), True))
    cases.append(("parallel_env(control_period=planner_dt=0.5)",
                  lambda: parallel_env(control_period=0.5, planner_dt=0.5), True))
    for key, value in (("world", "bogus"), ("world", 5), ("action_mode", "delta"), ("render_mode", "video")):
        cases.append((f"parallel_env({key}={value!r})", lambda k=key, v=value: parallel_env(**{k: v}), True))
    return cases


def api_misuse(report: Report) -> None:
    # build each env kind once first: a process's first env loads the compiled kernels from
    # numba's cache (1-3 s), which is start-up, not the refusal being timed
    from vd_env.env.gym import MultiArmGymEnv, MultiArmVectorEnv
    from vd_env.env.parallel import parallel_env

    for make in (MultiArmGymEnv, parallel_env, lambda: MultiArmVectorEnv(num_envs=2)):
        make().close()
    for name, fn, must in _misuse_cases():
        _run_case(report, "api misuse", name, fn, must_refuse=must)


# ----------------------------------------------------------------------------- command line
def _cli_cases(tmp: Path) -> list[tuple[list[str], bool]]:
    """(argv, must exit 2)."""
    out = str(tmp / "x.npz")
    png = str(tmp / "x.png")
    cases = [
        (["plan", "paper_fig5", "--dt", "1e-9", "--out", out], True),
        (["plan", "paper_fig5", "--duration", "1e12", "--out", out], True),
        (["plan", "paper_fig5", "--duration", "-1", "--out", out], True),
        (["plan", "paper_fig5", "--dt", "nan", "--out", out], True),
        (["plan", "paper_fig5", "--out", str(tmp / "x.txt")], True),
        (["plan", "no_such_file", "--out", out], True),
        (["plan", "paper_fig5", "--duration", "0.2", "--out", out], False),
        (["check", "paper_fig5"], False),
        (["render", "Carry", "--seed", "-1", "--out", png], True),
        (["render", "Carry", "--frame", "-1000", "--out", png], True),
        (["render", "Carry", "--frame", "-1", "--out", png], True),
        (["render", "Carry", "--max-steps", "-5", "--out", png], True),
        (["render", "Carry", "--out", str(tmp / "x.avi")], True),
        (["render", "Cary", "--out", png], True),
        (["bench", "--suite", "bogus"], True),
        (["bench", "--seconds", "-1"], True),
        (["nonsense"], True),
    ]
    for name, path, _ in _raw_files(tmp):
        cases.append((["check", str(path)], not name.startswith("4pi")))
    return cases


def _run_cli(argv: list[str]) -> tuple[int, str]:
    from vd_env.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse
            rc = exc.code if isinstance(exc.code, int) else 1
    return rc, err.getvalue()


def command_line(report: Report, tmp: Path) -> None:
    for argv, must in _cli_cases(tmp):
        _cli_case(report, "command line", argv, must_refuse=must)


# ----------------------------------------------------------------------------- edges
#: Values at the edges of what a number, a time or a count can be: whole numbers too large for
#: a float, the smallest subnormal, times far below any step and far beyond any episode.
HUGE_WHOLE = (10**309, -(10**309), 10**400, 10**4000)
TINY_TIMES = (5e-324, 1e-300, 1e-162, 1e-9)
HUGE_TIMES = (1e6, 1e300)


def _fifo(tmp: Path, name: str) -> Path | None:
    import os

    if not hasattr(os, "mkfifo"):  # pragma: no cover - not POSIX
        return None
    path = tmp / name
    if not path.exists():
        os.mkfifo(path)
    return path


def special_files(report: Report, tmp: Path) -> None:
    """FIFOs, folders and devices given as configs or outputs: refused before ``open()``
    (a FIFO blocks it until a writer comes, forever in a script)."""
    from vd_env.scenario import load_scenario
    from vd_env.tasks import load_task

    fifo, out_fifo = _fifo(tmp, "fifo.yaml"), _fifo(tmp, "fifo.npz")
    if fifo is None:  # pragma: no cover
        return
    link = tmp / "link.yaml"
    if not link.exists():
        link.symlink_to(fifo)
    specials = [fifo, link, tmp, Path("/dev/null"), Path("/dev/zero")]
    for path in specials:
        _run_case(report, "special files", f"load_scenario({path.name or path})", lambda p=path: load_scenario(p),
                  must_refuse=True)
        _run_case(report, "special files", f"load_task({path.name or path})", lambda p=path: load_task(p),
                  must_refuse=True)
    argvs = [["check", str(fifo)], ["plan", str(link), "--out", str(tmp / "x.npz")],
             ["render", str(fifo), "--out", str(tmp / "x.png")],
             ["plan", "paper_fig5", "--duration", "0.1", "--out", str(out_fifo)],
             ["render", "Carry", "--max-steps", "1", "--out", str(_fifo(tmp, "fifo.png"))]]
    for argv in argvs:
        _cli_case(report, "special files", argv, must_refuse=True)


def huge_numbers(report: Report, rng: np.random.Generator) -> None:
    """Whole numbers too large for a float in every numeric override, in all three env kinds,
    and in the scenario's fields: refused by name, never ``OverflowError``."""
    from vd_env.env.gym import MultiArmGymEnv, MultiArmVectorEnv
    from vd_env.env.parallel import parallel_env
    from vd_env.tasks.spec import override_names

    kinds = {"parallel_env": lambda **kw: parallel_env(task="Carry", **kw),
             "MultiArmGymEnv": lambda **kw: MultiArmGymEnv(task="Carry", **kw),
             "MultiArmVectorEnv": lambda **kw: MultiArmVectorEnv(num_envs=2, task="Carry", **kw)}
    for name in sorted(override_names() - {"law", "arrival_window"}):
        value = HUGE_WHOLE[int(rng.integers(len(HUGE_WHOLE)))]
        value = [value, 50, 50] if name == "inertia" else value
        for kind, make in kinds.items():
            _run_case(report, "huge numbers", f"{kind}({name}=<{len(str(value))} digits>)",
                      lambda m=make, n=name, v=value: m(**{n: v}), must_refuse=True)
    for value in (["50", "50", "50"], [True] * 3, [1e300] * 3, [1e-300] * 3, ["auto"] * 3):
        _run_case(report, "huge numbers", f"parallel_env(inertia={value!r})",
                  lambda v=value: parallel_env(task="Carry", inertia=v), must_refuse=True)
    fig5 = (CONFIG_DIR / "paper_fig5.yaml").read_text()
    for field_text in ("dt: 0.01 ", "duration: 10.0 ", "target: [0.2,", "links: [0.4,", "K: [100,", "B: [10,",
                       "grasp: [-0.1,", "size: [0.2,", "base: [-0.8,"):
        key, rest = field_text.split(": ", 1)
        digits = HUGE_WHOLE[int(rng.integers(len(HUGE_WHOLE)))]
        text = fig5.replace(field_text, f"{key}: {'[' if rest.startswith('[') else ''}{digits}"
                            f"{',' if rest.startswith('[') else ' '}", 1)
        _run_case(report, "huge numbers", f"scenario {key}: <{len(str(digits))} digits>",
                  lambda t=text: _load_text(t), must_refuse=True)


def _load_text(text: str):
    from vd_env.scenario import scenario_from_dict

    return scenario_from_dict(yaml.safe_load(text), "case.yaml")


def durations(report: Report) -> None:
    """Times far below the step that integrates them and far beyond any episode: arrival times,
    relative motions, the scenario's dt and duration, the task's timing, through the loaders
    and the planner built in code."""
    import dataclasses

    from vd_env.env.parallel import parallel_env
    from vd_env.planner import Planner
    from vd_env.scenario import load_scenario

    fig5 = (CONFIG_DIR / "paper_fig5.yaml").read_text()
    fig6c = (CONFIG_DIR / "paper_fig6c.yaml").read_text()
    sc5, sc6c = load_scenario(CONFIG_DIR / "paper_fig5.yaml"), load_scenario(CONFIG_DIR / "paper_fig6c.yaml")
    for value in TINY_TIMES + HUGE_TIMES + (0.0, -1.0):
        edits = [("arrival_time", fig5.replace("  inertia: [50.0", f"  arrival_time: {value!r}\n  inertia: [50.0", 1)),
                 ("dt", fig5.replace("dt: 0.01 ", f"dt: {value!r} ", 1)),
                 ("duration", fig5.replace("duration: 10.0 ", f"duration: {value!r} ", 1)),
                 ("relative duration", fig6c.replace("duration: 2.0", f"duration: {value!r}", 1))]
        if value in HUGE_TIMES or value < 0:  # a start time of 0 or a few ns is fine
            edits.append(("relative t0", fig6c.replace("t0: 0.0", f"t0: {value!r}", 1)))
        for name, text in edits:
            _run_case(
                report, "durations", f"scenario {name}: {value!r}", lambda t=text: _load_text(t), must_refuse=True
            )
        if value > 0:
            _run_case(
                report,
                "durations",
                f"Planner(arrival_time={value!r})",
                lambda v=value: Planner(dataclasses.replace(sc5, arrival_time=v)),
                must_refuse=value < 1e-2 or value > 1e5,
            )
            motion = dataclasses.replace(sc6c.arms[2].relative_motion, duration=value)
            arms = sc6c.arms[:2] + (dataclasses.replace(sc6c.arms[2], relative_motion=motion),)
            _run_case(
                report,
                "durations",
                f"Planner(relative duration={value!r})",
                lambda a=arms: Planner(dataclasses.replace(sc6c, arms=a)),
                must_refuse=value < 1e-2 or value > 1e5,
            )
        for key in ("hold_time", "control_period", "planner_dt"):
            if key == "hold_time" and 0 <= value < 1e5:  # holding for no time at all is a valid rule
                continue
            _run_case(report, "durations", f"parallel_env({key}={value!r})",
                      lambda k=key, v=value: parallel_env(task="Carry", **{k: v}), must_refuse=True)


def work_bounds(report: Report, tmp: Path) -> None:
    """Settings that would make one step take minutes or a batch exhaust memory: refused at
    construction, by name, in well under a second."""
    from vd_env.env.gym import MultiArmVectorEnv
    from vd_env.env.parallel import parallel_env
    from vd_env.tasks import load_task

    for key, value in (("planner_dt", 1e-9), ("planner_dt", 1e-5), ("control_period", 1e6), ("control_period", 11.0)):
        _run_case(report, "work bounds", f"parallel_env({key}={value!r})",
                  lambda k=key, v=value: parallel_env(task="Carry", **{k: v}), must_refuse=True)
    for copies in (10**8, 10**12):
        _run_case(report, "work bounds", f"MultiArmVectorEnv(num_envs={copies})",
                  lambda c=copies: MultiArmVectorEnv(num_envs=c), must_refuse=True)
    _run_case(report, "work bounds", "MultiArmVectorEnv(num_envs=10**6, world='pymunk')",
              lambda: MultiArmVectorEnv(num_envs=10**6, task="CarryPhysics"), must_refuse=True)
    physics = (
        (TASK_DIR / "CarryPhysics.yaml").read_text().replace("../paper_fig5.yaml", str(CONFIG_DIR / "paper_fig5.yaml"))
    )
    for dt in (1e-9, 1e-6, 0.0, 1.0):
        path = tmp / f"physics_dt_{dt!r}.yaml"
        path.write_text(physics.replace("torque_limit: 30.0", f"torque_limit: 30.0, dt: {dt!r}"))
        _run_case(
            report, "work bounds", f"task physics.params.dt: {dt!r}", lambda p=path: load_task(p), must_refuse=True
        )
    for argv in (["bench", "--suite", "planner", "--seconds", "1e300"], ["bench", "--seconds", "601"],
                 ["plan", "paper_fig5", "--dt", "1e-300", "--out", str(tmp / "x.npz")]):
        _cli_case(report, "work bounds", argv, must_refuse=True)


def singular_paths(report: Report, rng: np.random.Generator, n: int, tmp: Path) -> None:
    """Random valid teams with a relative arm: ``vd-env check`` and ``vd-env plan`` agree (a
    plan that opens its closed chain exits 1, and check has said so); a check that passes a
    plan which then fails counts as a silent accept."""
    from vd_env.scenario.generators import random_scenario

    done = 0
    for _ in range(20 * n):
        if done >= n:
            break
        try:
            sc = random_scenario(rng)
        except RuntimeError:
            continue
        if not any(a.relative_motion is not None for a in sc.arms):
            continue
        done += 1
        path = tmp / f"team_{done}.yaml"
        path.write_text(yaml.safe_dump(scenario_to_dict(sc)))
        name = f"team {done}"
        try:
            check_rc, check_err = _run_cli(["check", str(path)])
            plan_rc, plan_err = _run_cli(["plan", str(path), "--out", str(path.with_suffix(".npz"))])
        except Exception as exc:  # noqa: BLE001
            report.add("singular paths", "crash", f"{name}: {type(exc).__name__}: {str(exc)[:200]}")
            continue
        if "Traceback" in check_err + plan_err or plan_rc not in (0, 1) or check_rc not in (0, 1, 2):
            report.add(
                "singular paths", "crash", f"{name}: check {check_rc}, plan {plan_rc}: {(check_err + plan_err)[-200:]}"
            )
        elif plan_rc == 1 and check_rc == 0:
            report.add("singular paths", "silent", f"{name}: check passed, plan opened its chain: {plan_err[-200:]}")
        else:
            report.add("singular paths", "ok")


def physics_steps(report: Report, steps: int = 30) -> None:
    """The expert (zero residual) in the physics world at physics steps from 1e-4 to 1/250 s:
    it keeps every grasp (a torn grasp here is the world's doing, counted as a crash)."""
    from vd_env.env.parallel import parallel_env
    from vd_env.worlds.pymunk.params import PhysicsParams

    for dt in (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 4e-3):
        def run(dt=dt):
            env = parallel_env(task="CarryPhysics", world_options={"params": PhysicsParams(dt=dt)}, max_cycles=steps)
            obs, infos = env.reset(seed=0)
            finite = _finite_outputs(obs, infos)
            while env.agents:
                obs, rewards, _, _, infos = env.step({a: np.zeros(env.action_space(a).shape, np.float32)
                                                      for a in env.agents})
                finite = finite and _finite_outputs(obs, rewards, infos)
            info = next(iter(infos.values()))
            if info.get("failed"):
                raise AcceptedThenFailed(f"the expert failed at physics dt {dt:g} s (a grasp tore)")
            return finite
        _run_case(report, "physics steps", f"CarryPhysics expert at dt {dt:g} s", run, must_refuse=False)


def aec_env(report: Report) -> None:
    """Misuse of the AEC env: the parallel env's clear errors, never an ``AttributeError`` or a
    bare ``KeyError`` from PettingZoo's wrapper."""
    from vd_env.env.parallel import env as aec, raw_env

    def zero(e):
        return np.zeros(e.action_space("arm_0").shape, np.float32)

    def finished(make):
        e = make(task="Carry", max_cycles=1)
        e.reset(seed=0)
        for _ in e.agent_iter():
            _, _, term, trunc, _ = e.last()
            e.step(None if term or trunc else zero(e))
        return e

    def dead_with_action(make):
        e = make(task="Carry", max_cycles=1)
        e.reset(seed=0)
        for _ in range(3):
            e.step(zero(e))
        e.step(zero(e))  # the first agent is done: its turn takes None

    for label, make in (("env", aec), ("raw_env", raw_env)):
        cases = [
            ("step before reset", lambda m=make: (lambda e: e.step(zero(e)))(m(task="Carry"))),
            ("observe before reset", lambda m=make: m(task="Carry").observe("arm_0")),
            ("step after the end", lambda m=make: (lambda e: e.step(zero(e)))(finished(m))),
            ("step(None) after the end", lambda m=make: finished(m).step(None)),
            ("an action for a done agent", lambda m=make: dead_with_action(m)),
            ("NaN action", lambda m=make: _aec_bad_action(m, np.full(4, np.nan, np.float32))),
            ("wrong shape", lambda m=make: _aec_bad_action(m, np.zeros(3, np.float32))),
            ("string action", lambda m=make: _aec_bad_action(m, "up")),
            ("max_cycles=0", lambda m=make: setattr(m(task="Carry"), "max_cycles", 0)),
        ]
        for name, fn in cases:
            _run_case(report, "aec env", f"{label}: {name}", fn, must_refuse=True)


def _aec_bad_action(make, action) -> None:
    e = make(task="Carry")
    e.reset(seed=0)
    for _ in range(3):
        e.step(action)


def _cli_case(report: Report, category: str, argv: list[str], *, must_refuse: bool) -> None:
    """One command line: refused (``must_refuse``) with exit 2 and a last line from ``vd-env``,
    quickly and briefly; otherwise exit 0. A traceback is a crash either way."""
    name = "vd-env " + " ".join(a if len(a) < 40 else "..." + a[-20:] for a in argv)
    start = time.perf_counter()
    try:
        rc, err = _run_cli(argv)
    except Exception as exc:  # noqa: BLE001
        report.add(category, "crash", f"{name}: {type(exc).__name__}: {str(exc)[:200]}")
        return
    elapsed = time.perf_counter() - start
    last = err.strip().splitlines()[-1] if err.strip() else ""
    if "Traceback" in err:
        report.add(category, "crash", f"{name}: {err[-300:]}")
    elif must_refuse and rc != 2:
        report.add(category, "silent" if rc == 0 else "crash", f"{name}: exit {rc}")
    elif must_refuse and not last.startswith("vd-env"):
        report.add(category, "crash", f"{name}: {err[-200:]}")
    elif not must_refuse and rc != 0:
        report.add(category, "crash", f"{name}: exit {rc}: {err[-200:]}")
    elif must_refuse and len(err) > MAX_MESSAGE + 1500:
        report.add(category, "slow", f"{name}: a {len(err)}-character message")
    elif must_refuse and elapsed > SLOW_SECONDS * 5:
        report.add(category, "slow", f"{name}: refused in {elapsed:.1f} s")
    else:
        report.add(category, "ok")


# ----------------------------------------------------------------------------- driver
def campaign(cases: int = 2000, seed: int = 0, *, long_steps: int = 3000, log=print,
             extra_kinds: Sequence[FileKind] = ()) -> Report:
    """Run about ``cases`` cases (split over the categories) and return the report;
    ``extra_kinds`` are more kinds of file for the "bad files" category."""
    rng = np.random.default_rng(seed)
    report = Report()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        log("api misuse ...")
        api_misuse(report)
        log("command line ...")
        command_line(report, tmp)
        log("bad files ...")
        bad_files(report, rng, max(1, int(cases * 0.55)), tmp, extra_kinds)
        log("random configs ...")
        random_configs(report, rng, max(1, int(cases * 0.12)))
        log("actions ...")
        actions(report, rng, max(1, int(cases * 0.25)))
        log("long runs ...")
        long_runs(report, rng, max(1, cases // 400), long_steps)
        log("special files ...")
        special_files(report, tmp)
        log("huge numbers ...")
        huge_numbers(report, rng)
        log("durations ...")
        durations(report)
        log("work bounds ...")
        work_bounds(report, tmp)
        log("singular paths ...")
        singular_paths(report, rng, max(1, cases // 100), tmp)
        log("physics steps ...")
        physics_steps(report)
        log("aec env ...")
        aec_env(report)
    return report


def markdown(report: Report, command: str) -> str:
    lines = ["# Reliability campaign", "", f"`{command}`", "", report.table(), ""]
    for outcome in OUTCOMES[1:]:
        if report.examples.get(outcome):
            lines += [f"## {outcome}", ""] + [f"- {e.splitlines()[0]}" for e in report.examples[outcome]] + [""]
    return "\n".join(lines)


def training_configs() -> FileKind:
    """Mutations of ``configs/train/smoke.yaml`` for :func:`baselines.train.load_config`."""
    # validation imports Stable-Baselines3 (and torch) on first use: pay that once here, not
    # inside the first timed case
    import stable_baselines3.sac.policies  # noqa: F401

    from .train import DEFAULTS, load_config

    base = copy.deepcopy(read_yaml(CONFIG_DIR / "train" / "smoke.yaml"))
    base.pop("run_name", None)
    return FileKind(
        base=base,
        loader=load_config,
        bool_fields=frozenset({("team",), ("progress_bar",), ("tensorboard",), ("checkpoint_replay_buffer",)}),
        optional_structs=frozenset({("task_overrides",), ("hyperparameters",), ("policy_kwargs",)}),
        nullable=frozenset((k,) for k, v in DEFAULTS.items() if v is None),
    )


def main(argv: list[str] | None = None) -> int:
    prog = "python -m baselines.faults"
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=2000, help="about this many cases (default 2000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--long-steps", type=int, default=3000, help="steps of each long run (default 3000)")
    parser.add_argument("--out", default=None, help="also write the table (and failures) to this Markdown file")
    parser.add_argument("--verbose", action="store_true", help="print every failure in full")
    args = parser.parse_args(argv)
    if args.cases < 1 or args.long_steps < 1:
        parser.error("--cases and --long-steps must be at least 1")
    start = time.perf_counter()
    report = campaign(args.cases, args.seed, long_steps=args.long_steps, log=lambda m: print(m, file=sys.stderr),
                      extra_kinds=[training_configs()])
    command = f"{prog} --cases {args.cases} --seed {args.seed}"
    print(report.table())
    print(f"({time.perf_counter() - start:.0f} s)")
    for outcome in OUTCOMES[1:]:
        for e in report.examples.get(outcome, []):
            print(f"{outcome}: {e if args.verbose else e.splitlines()[0]}")
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(markdown(report, command))
    bad = sum(report.total(o) for o in OUTCOMES[1:])
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
