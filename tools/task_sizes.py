"""Observation and action sizes of every registered task, as a Markdown table.

    python tools/task_sizes.py                                # print the table
    python tools/task_sizes.py --write docs/guide/spaces.md   # put it in the page

The sizes are read off the envs themselves: the PettingZoo parallel env and the Gymnasium
env of each task's latest version (``CarryObstacle``'s v0 and v1 lack v2's ``other_arms`` block, ``Carry``'s
v0-v2 lack v3's; every other task's versions have the same spaces).  ``tests/test_docs.py``
checks that the page's table is what this prints.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import doc_tables  # noqa: E402


def table() -> str:
    import gymnasium

    from vd_env import multi_arm_v0
    from vd_env.env.registration import env_id
    from vd_env.tasks import TASK_NAMES

    rows = ["| id | world | agents | joints per arm | M | observation per agent | action per agent "
            "| state = Gymnasium observation | Gymnasium action |",
            "|---|---|---:|---|---:|---:|---:|---:|---:|"]
    for task in TASK_NAMES:
        par = multi_arm_v0.parallel_env(task=task)
        gym = gymnasium.make(env_id(task))
        agent = par.possible_agents[0]
        joints = ", ".join(str(arm.n_joints) for arm in par.task.scenario.arms)
        presence = " (with `present`)" if par.core.has_presence else ""
        state, team_obs, team_act = par.state_space.shape[0], gym.observation_space.shape[0], gym.action_space.shape[0]
        if state != team_obs:  # the table states they are equal
            raise RuntimeError(f"{task}: state {state} != Gymnasium observation {team_obs}")
        rows.append(f"| `{env_id(task)}` | {par.core.world_name} | {len(par.possible_agents)} | {joints} "
                    f"| {par.core.max_joints} | {par.observation_space(agent).shape[0]}{presence} "
                    f"| {par.action_space(agent).shape[0]} | {state} | {team_act} |")
        par.close()
        gym.close()
    return "\n".join(rows) + "\n"


def main(argv: list[str] | None = None) -> int:
    return doc_tables.main("task_sizes", __doc__.split("\n\n")[0], table, argv)


if __name__ == "__main__":
    raise SystemExit(main())
