"""``vd_env.multi_arm_v0``: the PettingZoo module of the multi-arm task (PettingZoo's
``<name>_v<version>`` convention).  The environment itself lives in :mod:`vd_env.env.parallel`;
its docstring tables the spaces, rewards, termination, arguments and version history.

    from vd_env import multi_arm_v0
    env = multi_arm_v0.parallel_env(task="Carry")             # the latest rules: Carry-v3
    old = multi_arm_v0.parallel_env(task="Carry", version=0)  # the rules of Carry-v0

**Two version numbers, two meanings.**  As in PettingZoo (``pistonball_v6``) the module's
suffix versions the environment *API*: the functions here (``env``, ``parallel_env``,
``raw_env``), the agents' names, how observations, actions and infos are laid out. Code
written against ``multi_arm_v0`` keeps working until a change breaks it, which would ship as
``multi_arm_v1`` (with ``multi_arm_v0`` kept beside it).  The ids' suffix (``Carry-v1``,
Gymnasium's and PettingZoo's registry convention) versions a *task's rules*: reward,
success, termination, anything that changes the numbers a policy gets for the same actions
(:data:`vd_env.tasks.load.VERSIONS`; ``v1`` refunds a failed episode's progress, ``v2``
changes two tasks' draws, ``v3`` Carry's expert, :data:`vd_env.tasks.load.TASK_VERSIONS`).  So one
API serves every version of every task: ``multi_arm_v0`` makes ``Carry-v0`` to ``Carry-v3``
alike, and a new task rule bumps the ids, not this module.
"""

from .env.parallel import MultiArmParallelEnv, env, parallel_env, raw_env

__all__ = ["MultiArmParallelEnv", "env", "parallel_env", "raw_env"]
