"""Register every task with Gymnasium and PettingZoo.

Ids are ``vd_env/<Task>-v<N>`` (N = 0 ... 3; see ``vd_env.tasks.load.VERSIONS``) in both registries
(see :data:`vd_env.tasks.TASK_NAMES`: every file in ``configs/tasks/``)::

    import gymnasium, vd_env
    env = gymnasium.make("vd_env/Carry-v1")                       # one agent, the whole team
    vec = gymnasium.make_vec("vd_env/Carry-v1", num_envs=1024, vectorization_mode="vector_entry_point")
    import pettingzoo
    par = pettingzoo.make("parallel", "vd_env/Carry-v1")          # every arm an agent

Any keyword (``world="pymunk"``, ``action_mode="absolute"``, task overrides such as
``max_cycles=100``) passes through to the env.  Importing :mod:`vd_env` registers them.
"""

from __future__ import annotations

import warnings

import gymnasium
import pettingzoo

from ..tasks import TASK_NAMES
from ..tasks.load import LATEST_VERSION, VERSIONS

NAMESPACE = "vd_env"


def env_id(task: str, version: int = LATEST_VERSION) -> str:
    """``vd_env/<Task>-v<version>``."""
    return f"{NAMESPACE}/{task}-v{version}"


def register_all() -> None:
    """Register every task in both registries (idempotent)."""
    for task in TASK_NAMES:
        for version in VERSIONS:
            if env_id(task, version) not in gymnasium.registry:
                gymnasium.register(
                    id=env_id(task, version),
                    entry_point="vd_env.env.gym:MultiArmGymEnv",
                    vector_entry_point="vd_env.env.gym:MultiArmVectorEnv",
                    kwargs={"task": task, "version": version},
                    disable_env_checker=False,
                )
    with warnings.catch_warnings():  # pettingzoo's registry warns about re-registration
        warnings.simplefilter("ignore")
        for task in TASK_NAMES:
            for version in VERSIONS:
                kwargs = {"task": task, "version": version}
                name = env_id(task, version)
                if name not in pettingzoo.parallel_registry:
                    pettingzoo.register("parallel", name, "vd_env.multi_arm_v0:parallel_env", kwargs=kwargs)
                if name not in pettingzoo.aec_registry:
                    pettingzoo.register("aec", name, "vd_env.multi_arm_v0:env", kwargs=kwargs)
