"""This benchmark's envs against the field's, in one run, single-threaded, so that the
figures are ratios a reader can trust. After ``vd-env bench --out docs/bench.json``:

    python -m baselines.peers --out docs/bench.json

adds the ``peers`` rows to that JSON and their table to the Markdown beside it
(``docs/bench.md``), keeping the other suites' figures. It lives beside the baselines, not in
``vd_env``: it drives other projects' interpreters, which a user of the library never needs.

Peers, each timed in its own interpreter (their pins clash with ours: gym-pusht pins pymunk 6,
VMAS wants its own torch), found at ``.venvs/peers-<name>/bin/python`` under the current
folder or at the path in ``VD_ENV_PEER_<NAME>`` (set up with the commands in
:data:`SETUP`); a missing peer is skipped with a message:

* ``mpe2``: PettingZoo MPE ``simple_spread`` (3 agents, continuous actions, resets included)
  against our PettingZoo env on ``Carry`` with the expert;
* ``vmas``: VMAS ``transport`` with 1024 envs on the CPU (one torch thread) against our native
  vector env with 1024 copies;
* ``pusht``: gym-pusht ``PushT-v0`` (pymunk, state observations, resets included) against our
  PettingZoo env on ``CarryPhysics`` with the expert, resets included.

Every peer's random actions are drawn before timing, as ours are made before timing (a pool of
1000 for mpe2 and gym-pusht, cycled; one per VMAS agent, a constant force each): the agents
still move, and the figure is the env's, not its action sampler's (gym-pusht's ``sample()``
costs ~13% of its step here).

Every figure is the best of 3 one-second runs (other processes only ever slow a run down),
with ``NUMBA_NUM_THREADS=1`` and ``OMP_NUM_THREADS=1`` for every interpreter, and each pair is
timed in :data:`ROUNDS` alternating rounds (peer, ours, peer, ours, ...) keeping each side's
best: on a shared machine a slow spell lasts seconds, and one round would hand it to whichever
side ran then (seen here: our vector env at 107,000 and 243,000 env-steps/s in two runs minutes
apart, the peer steady).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

#: Alternating rounds per pair (see the module docstring).
ROUNDS = 3

#: How to create each peer's interpreter (run from the repository root).
SETUP = {
    "mpe2": "python3 -m venv .venvs/peers-mpe2 && .venvs/peers-mpe2/bin/pip install mpe2",
    "vmas": "python3 -m venv .venvs/peers-vmas && .venvs/peers-vmas/bin/pip install torch==2.13.0 vmas",
    "pusht": "python3 -m venv .venvs/peers-pusht && .venvs/peers-pusht/bin/pip install gym-pusht",
}

_TIMER = '''
import time
def best_rate(step, seconds=1.0, repeats=3):
    for _ in range(20): step()
    best = 0.0
    for _ in range(repeats):
        c, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds: c += step()
        best = max(best, c / (time.perf_counter() - t0))
    return best
'''

#: peer -> (what it is, the code that prints its env-steps/s)
PEER_CODE = {
    "mpe2": ("mpe2 simple_spread (PettingZoo, 3 agents)", _TIMER + '''
from mpe2 import simple_spread_v4 as simple_spread
env = simple_spread.parallel_env(continuous_actions=True)
env.reset(seed=0)
pool = [{a: env.action_space(a).sample() for a in env.possible_agents} for _ in range(1000)]
turn = [0]
def step():
    act = pool[turn[0] % 1000]; turn[0] += 1
    env.step({a: act[a] for a in env.agents})
    if not env.agents: env.reset()
    return 1
print(best_rate(step))
'''),
    "vmas": ("VMAS transport, 1024 envs, CPU", _TIMER + '''
import torch, vmas
torch.set_num_threads(1)
env = vmas.make_env("transport", num_envs=1024, device="cpu", continuous_actions=True, seed=0)
env.reset()
# random actions drawn once, before timing, as ours are (the agents still move: a constant
# random force each); get_random_action inside the step charged VMAS ~10% for sampling
actions = [env.get_random_action(a) for a in env.agents]
def step():
    env.step(actions)
    return 1024
print(best_rate(step))
'''),
    "pusht": ("gym-pusht PushT-v0 (pymunk, state obs)", _TIMER + '''
import gymnasium, gym_pusht
env = gymnasium.make("gym_pusht/PushT-v0", obs_type="state")
env.reset(seed=0)
pool = [env.action_space.sample() for _ in range(1000)]
turn = [0]
def step():
    _, _, te, tr, _ = env.step(pool[turn[0] % 1000]); turn[0] += 1
    if te or tr: env.reset()
    return 1
print(best_rate(step))
'''),
}

_OUR_PARALLEL_ENV = _TIMER + '''
import numpy as np
from vd_env.env.parallel import parallel_env
env = parallel_env(task="{task}"); env.reset(seed=0)
zero = {{a: np.zeros(env.core.max_joints, np.float32) for a in env.possible_agents}}
def step():
    env.step({{a: zero[a] for a in env.agents}})
    if not env.agents: env.reset()
    return 1
print(best_rate(step))
'''

#: peer -> (our counterpart, the code that prints its env-steps/s)
OURS_CODE = {
    "mpe2": ("vd-env PettingZoo env, Carry, expert", _OUR_PARALLEL_ENV.format(task="Carry")),
    "vmas": ("vd-env native vector env, Carry, 1024 copies", _TIMER + '''
import numpy as np, gymnasium, vd_env
env = gymnasium.make_vec("vd_env/Carry-v1", num_envs=1024, vectorization_mode="vector_entry_point")
env.reset(seed=0)
zero = np.zeros(env.action_space.shape, np.float32)
def step():
    env.step(zero)
    return 1024
print(best_rate(step))
'''),
    "pusht": ("vd-env PettingZoo env, CarryPhysics, expert", _OUR_PARALLEL_ENV.format(task="CarryPhysics")),
}


def peer_python(name: str) -> Path | None:
    """The interpreter of peer ``name``, or None if it is not set up."""
    path = Path(os.environ.get(f"VD_ENV_PEER_{name.upper()}", f".venvs/peers-{name}/bin/python"))
    return path if path.exists() else None


def _rate(python: str | Path, code: str) -> float:
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    out = subprocess.run([str(python), "-c", code], capture_output=True, text=True, env=env, timeout=600)
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"exit {out.returncode}")
    return float(out.stdout.strip().splitlines()[-1])


def machine() -> dict:
    """What the ratios were measured on: they move between CPUs (the same tree on two machines of
    this workplace: the physics pair 1.35-1.49 on one, 1.05 on an AVX-512 one; ``docs/speed.md``)."""
    import llvmlite.binding as llvm  # numba's code generator: the CPU it compiles the kernels for

    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next((line.split(":", 1)[1].strip() for line in info if line.startswith("model name")), cpu)
    except OSError:  # not Linux: platform's name stands (aarch64 Linux has no model name: the same)
        pass
    return {"cpu": cpu or platform.machine() or "unknown", "llvm_cpu": llvm.get_host_cpu_name(),
            "cores": os.cpu_count()}


def run_peers_bench(*, quick: bool = False, log: Callable[[str], None] = print) -> dict:
    """Ours and each set-up peer, alternately in one run (one round if ``quick``); JSON-ready
    (ratios first), under the key ``peers`` of the bench JSON, and the machine they were
    measured on (:func:`machine`) under ``peers_machine``."""
    rows = []
    log(f"against the field's envs (single-threaded, best of {1 if quick else ROUNDS} alternating rounds of the "
        "best of 3 one-second runs, resets included)")
    for name, (peer_what, peer_code) in PEER_CODE.items():
        python = peer_python(name)
        if python is None:
            log(f"  {name}: not set up, skipped ({SETUP[name]})")
            continue
        ours_what, ours_code = OURS_CODE[name]
        peer = ours = 0.0
        try:
            for _ in range(1 if quick else ROUNDS):
                peer = max(peer, _rate(python, peer_code))
                ours = max(ours, _rate(sys.executable, ours_code))
        except (RuntimeError, subprocess.TimeoutExpired) as exc:
            log(f"  {name}: failed ({exc}), skipped")
            continue
        rows.append({"peer": name, "ratio": ours / peer, "ours": ours_what, "ours_steps_per_s": ours,
                     "peer_env": peer_what, "peer_steps_per_s": peer})
        log(f"  {ours_what}: {ours:,.0f}/s against {peer_what}: {peer:,.0f}/s -> ratio {ours / peer:.2f}")
    return {"peers": rows, "peers_machine": machine()}


#: The first line of the peers' table.
HEADER = "| ratio | vd-env | steps/s | peer | steps/s |"


def markdown(results: dict) -> str:
    rows = results.get("peers") or []
    if not rows:
        return ""
    lines = [HEADER, "|---:|---|---:|---|---:|"]
    for r in rows:
        lines.append(f"| {r['ratio']:.2f} | {r['ours']} | {r['ours_steps_per_s']:,.0f} | {r['peer_env']} | "
                     f"{r['peer_steps_per_s']:,.0f} |")
    m = results.get("peers_machine")
    if m:
        lines += ["", f"Measured on {m['cpu']} (numba's target {m['llvm_cpu']}), {m['cores']} cores."]
    return "\n".join(lines) + "\n"


#: Opens the peers' table in the bench's Markdown, so that a later run replaces it.
MARKER = "<!-- python -m baselines.peers -->"


def merge(results: dict, out: str | Path) -> Path:
    """Merge ``results`` into the bench JSON ``out`` (as ``vd-env bench --out`` writes it: one
    object, a key per suite) and replace the peers' table in the Markdown beside it, keeping
    everything else; either file may be missing. Returns the Markdown's path."""
    out = Path(out)
    data = json.loads(out.read_text()) if out.exists() else {}
    if not isinstance(data, dict):
        raise ValueError(f"--out {out}: not a bench JSON (an object with a key per suite, as vd-env bench writes)")
    data.update(results)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(data, indent=2) + "\n")
    md = out.with_suffix(".md")
    kept = md.read_text() if md.exists() else ""
    for start in (MARKER, HEADER):  # an earlier merge's table, or the one vd-env bench wrote with the peers suite
        kept = kept.split(start)[0]
    kept = kept.rstrip("\n")
    md.write_text((kept + "\n\n" if kept else "") + MARKER + "\n" + markdown(results))
    return md


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m baselines.peers", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="bench-results/bench.json",
                        help="the bench JSON to merge into (vd-env bench's --out; the .md beside it gets the table)")
    parser.add_argument("--quick", action="store_true", help=f"one round per pair instead of {ROUNDS}")
    args = parser.parse_args(argv)
    results = run_peers_bench(quick=args.quick, log=lambda m: print(m, file=sys.stderr))
    if not results["peers"]:
        print("python -m baselines.peers: no peer is set up (commands above); nothing written", file=sys.stderr)
        return 1
    md = merge(results, args.out)
    print(markdown(results))
    print(f"merged the peers into {args.out} and {md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
