"""Time one benchmark command in two revisions of the code, in rounds, and print their ratio.

    python tools/ab_revisions.py HEAD~1 HEAD -- python /tmp/my_bench.py
    python tools/ab_revisions.py main my-branch --rounds 6 --together -- python /tmp/my_bench.py
    python tools/ab_revisions.py main my-branch --bursts 60 -- python /tmp/my_burst_server.py

The command must print its figure (higher is better, e.g. steps/s) as the last number of its
output; it runs in each worktree's root (so a script's path must be absolute) (a peer's interpreter then comes from
``VD_ENV_PEER_<NAME>``, as ``.venvs/`` is not in a worktree). Each revision is checked out in its
own git worktree (under a temporary folder, removed at the end), so each has its own numba cache
beside its sources: the first, untimed run of each compiles. Each round then runs the command
once per revision with that worktree first on ``PYTHONPATH`` (``import vd_env`` takes the
worktree's) and ``NUMBA_NUM_THREADS=1``, in alternating order; with ``--together`` both run at
once, each pinned to its own core (the cores swapped every round), so that both see the same
moment of the machine.

With ``--bursts N`` the command is started once per revision and kept: it must print one figure
for each line it reads on its standard input (a short burst of work, ~0.1-1 s; its first figure,
which pays for the compile, is dropped), as in::

    env = ...  # set up once
    for _ in sys.stdin:
        t0 = time.perf_counter()
        for _ in range(40): env.step(zero)
        print(40 / (time.perf_counter() - t0), flush=True)

Both processes are pinned to one core and asked in turn, ``N`` rounds in alternating order, so that
each ratio compares two bursts a second apart. On 12-24 (this machine's host busy) it resolved a 5%
difference in 50 rounds (quartiles 1.051-1.088) where whole runs alternated (ratios 0.73-1.34 a round)
and ``--together`` (0.69-1.44) did not.

Why: this shared machine's speed drifts by 25% and more within minutes (12-24: VMAS, gym-pusht and
our envs all 1.27x faster an hour apart), so two figures taken a few minutes apart compare the
machine, not the code; only ratios taken round by round do (docs/speed.md).
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path

from vd_env.validation import whole_arg

_NUMBER = re.compile(r"[-+]?\d[\d,]*(?:\.\d+)?(?:[eE][-+]?\d+)?")


def last_number(text: str) -> float:
    """The last number in ``text`` (thousands separators allowed), or a ValueError naming the output."""
    found = _NUMBER.findall(text)
    if not found:
        tail = text.strip()[-200:]
        raise ValueError(f"the command printed no number (its output ends: {tail!r})")
    return float(found[-1].replace(",", ""))


def _pinning(core: int | None):
    """A child's ``preexec_fn`` that pins it to ``core`` (None: no pinning)."""
    return (lambda: os.sched_setaffinity(0, {core})) if core is not None else None  # type: ignore[attr-defined]


def _in_turn(r: int, ask) -> tuple[float, float]:
    """Round ``r``'s figures of revisions a and b, ``ask(0)`` and ``ask(1)``, asked a first in even rounds."""
    got = {k: ask(k) for k in ((0, 1) if r % 2 == 0 else (1, 0))}
    return got[0], got[1]


def _run(command: list[str], tree: Path, core: int | None) -> float:
    out = subprocess.run(command, cwd=tree, env=_environment(tree), capture_output=True, text=True,
                         preexec_fn=_pinning(core))
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed in {tree} (exit {out.returncode}): "
                           f"{out.stderr.strip()[-300:]}")
    return last_number(out.stdout)


@contextmanager
def _worktrees(repo: Path, revs: tuple[str, str]):
    """Each revision checked out in its own temporary worktree (removed again on the way out)."""
    with tempfile.TemporaryDirectory(prefix="ab_revisions_") as tmp:
        trees = [Path(tmp) / "a", Path(tmp) / "b"]
        try:
            for rev, tree in zip(revs, trees, strict=True):
                subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", "-q", str(tree), rev],
                               check=True, capture_output=True, text=True)
            yield trees
        finally:
            for tree in trees:
                subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force", str(tree)],
                               capture_output=True, text=True)


def _checked(count: int, name: str, command: list[str], example: str) -> None:
    """The arguments both modes share: a count of at least 1 and a command."""
    if count < 1:
        raise ValueError(f"{name} must be at least 1, got {count}")
    if not command:
        raise ValueError(f"no command given: put it after --, e.g. -- python {example}")


def _alternating(count: int, pair, word: str, revs: tuple[str, str], log) -> dict:
    """``count`` rounds of ``pair(r)`` -> (a's figure, b's figure), each logged, and their summary."""
    a, b = [], []
    for r in range(count):
        got_a, got_b = pair(r)
        a.append(got_a)
        b.append(got_b)
        log(f"{word} {r + 1}: {revs[0]} {got_a:,.6g}  {revs[1]} {got_b:,.6g}  ratio {got_b / got_a:.3f}")
    return _summary(a, b)


def _summary(a: list[float], b: list[float]) -> dict:
    ratios = [y / x for x, y in zip(a, b, strict=True)]
    ordered = sorted(ratios)
    quartile = lambda f: ordered[round(f * (len(ordered) - 1))]  # noqa: E731
    return {"a": a, "b": b, "ratios": ratios, "median_ratio": statistics.median(ratios),
            "quartiles": (quartile(0.25), quartile(0.75))}


def _environment(tree: Path) -> dict[str, str]:
    path = os.pathsep.join([str(tree), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return {**os.environ, "PYTHONPATH": path, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


class _BurstServer:
    """``command`` running in ``tree``, pinned to ``core``: one figure for each request."""

    def __init__(self, command: list[str], tree: Path, core: int | None):
        self.where = f"{' '.join(command)} in {tree}"
        self.errors = tempfile.TemporaryFile(mode="w+")  # a file, not a pipe: a chatty server never blocks on it
        self.process = subprocess.Popen(command, cwd=tree, env=_environment(tree), stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=self.errors, text=True,
                                        preexec_fn=_pinning(core))

    def burst(self) -> float:
        stdin, stdout = self.process.stdin, self.process.stdout
        assert stdin is not None and stdout is not None
        try:
            stdin.write("burst\n")
            stdin.flush()
        except BrokenPipeError:
            pass  # it has exited: reported below
        line = stdout.readline()
        if not line:
            self.process.wait()
            self.errors.seek(0)
            err = self.errors.read()
            raise RuntimeError(f"{self.where} stopped answering (exit {self.process.returncode}): "
                               f"{err.strip()[-300:]}")
        return last_number(line)

    def close(self) -> None:
        if self.process.stdin:
            try:
                self.process.stdin.close()  # end of input: the server's loop ends
            except BrokenPipeError:
                pass  # it had exited already
        try:
            self.process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.process.kill()
        self.errors.close()


def compare_bursts(rev_a: str, rev_b: str, command: list[str], *, bursts: int = 40, repo: Path | None = None,
                   log=print) -> dict:
    """Figures of a burst server ``command`` (module docstring) in ``rev_a`` and ``rev_b``: both
    kept running on one core, asked in turn for ``bursts`` rounds after one dropped burst each;
    returns them, the per-round ratios b / a, their median and quartiles."""
    _checked(bursts, "bursts", command, "burst_server.py")
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    core = cores[-1] if cores else None
    repo = Path(repo or Path(__file__).resolve().parents[1])
    with _worktrees(repo, (rev_a, rev_b)) as trees:
        servers: list[_BurstServer] = []
        try:
            for tree in trees:
                servers.append(_BurstServer(command, tree, core))
            for server in servers:  # dropped: the first pays for imports and compiles
                server.burst()
            return _alternating(bursts, lambda r: _in_turn(r, lambda k: servers[k].burst()), "burst",
                                (rev_a, rev_b), log)
        finally:
            for server in servers:
                server.close()


def compare(rev_a: str, rev_b: str, command: list[str], *, rounds: int = 4, together: bool = False,
            repo: Path | None = None, log=print) -> dict:
    """Figures of ``command`` in ``rev_a`` and ``rev_b``, ``rounds`` rounds after one untimed run
    each; returns them, the per-round ratios b / a, their median and quartiles."""
    _checked(rounds, "rounds", command, "bench.py")
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    if together and len(cores) < 2:
        raise ValueError("--together needs two cores to pin the two runs to; run without it")
    repo = Path(repo or Path(__file__).resolve().parents[1])
    with _worktrees(repo, (rev_a, rev_b)) as trees:
        for tree in trees:  # untimed: fills each worktree's numba cache
            _run(command, tree, None)

        def at_once(r: int) -> tuple[float, float]:  # each on its own core, the cores swapped every round
            first, second = (cores[0], cores[1]) if r % 2 == 0 else (cores[1], cores[0])
            with ThreadPoolExecutor(2) as pool:
                fa = pool.submit(_run, command, trees[0], first)
                fb = pool.submit(_run, command, trees[1], second)
                return fa.result(), fb.result()

        def in_turn(r: int) -> tuple[float, float]:
            return _in_turn(r, lambda k: _run(command, trees[k], None))

        return _alternating(rounds, at_once if together else in_turn, "round", (rev_a, rev_b), log)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    cut = argv.index("--") if "--" in argv else len(argv)
    parser = argparse.ArgumentParser(prog="python tools/ab_revisions.py", description=__doc__.split("\n\n")[0],
                                     usage="%(prog)s REV_A REV_B [--rounds N] [--together | --bursts N] -- COMMAND ...")
    parser.add_argument("rev_a")
    parser.add_argument("rev_b")
    parser.add_argument("--rounds", type=whole_arg("--rounds", minimum=1), default=4)
    how = parser.add_mutually_exclusive_group()
    how.add_argument("--together", action="store_true", help="run both at once, each pinned to its own core")
    how.add_argument("--bursts", type=whole_arg("--bursts", minimum=1), default=None,
                     help="keep both running on one core and ask each in turn for N bursts (module docstring)")
    args = parser.parse_args(argv[:cut])
    if cut >= len(argv) - 1:
        parser.error("put the command after --, e.g. HEAD~1 HEAD -- python /tmp/my_bench.py")
    if args.bursts is not None:
        r = compare_bursts(args.rev_a, args.rev_b, argv[cut + 1:], bursts=args.bursts)
        what = "bursts"
    else:
        r = compare(args.rev_a, args.rev_b, argv[cut + 1:], rounds=args.rounds, together=args.together)
        what = "rounds"
    low, high = r["quartiles"]
    print(f"{args.rev_b} / {args.rev_a}: median {r['median_ratio']:.3f} over {len(r['ratios'])} {what} "
          f"(quartiles {low:.3f}-{high:.3f}; from {min(r['ratios']):.3f} to {max(r['ratios']):.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
