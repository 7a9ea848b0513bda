"""Digests of seeded episodes of every shipped task, in the virtual world and (physics tasks) in
pymunk, with zero and random actions: one line per case, so two versions of the code can be
compared bit for bit (rewards, terminations, observations and every info of 60 steps of 2 copies
with autoresets).

    python tools/episode_hashes.py > before.txt      # ... change the code ...
    python tools/episode_hashes.py | diff before.txt - && echo IDENTICAL
"""

from __future__ import annotations

import hashlib
import sys

import numpy as np

from vd_env.env.core import MultiArmCore
from vd_env.tasks import PHYSICS_TASKS, TASK_NAMES, make_task


def digest(task_name: str, world: str, policy: str, steps: int = 60) -> str:
    """The first 16 hex digits of the SHA-256 of every output of ``steps`` steps of 2 copies."""
    core = MultiArmCore(make_task(task_name), 2, world=world)
    h = hashlib.sha256()
    rng = np.random.default_rng(1)
    shape = (2, core.n_agents, core.max_joints)
    core.reset(np.arange(2), [np.random.default_rng(s) for s in (11, 12)])
    for _ in range(steps):
        r = core.step(np.zeros(shape) if policy == "zero" else rng.uniform(-1.5, 1.5, shape))
        for x in (r.reward, r.terminated, r.truncated, r.success, r.failed, r.clipped, core.observations()):
            h.update(np.ascontiguousarray(x).tobytes())
        for key, value in sorted(core.info_arrays().items()):
            h.update(key.encode())
            h.update(np.ascontiguousarray(value).tobytes())
        done = r.terminated | r.truncated
        if done.any():
            idx = np.flatnonzero(done)
            core.reset(idx, [np.random.default_rng(100 + int(i) + int(core.steps.sum())) for i in idx])
    return h.hexdigest()[:16]


if __name__ == "__main__":
    only = sys.argv[1:]  # task names, or all
    for name in TASK_NAMES:
        if only and name not in only:
            continue
        for world in ["virtual"] + (["pymunk"] if name in PHYSICS_TASKS else []):
            for policy in ("zero", "random"):
                print(name, world, policy, digest(name, world, policy), flush=True)
