"""One policy protocol: the built-ins and an exported actor are AgentPolicy objects, called
alike with one agent's observation or the team's observation dict, and every tool plays them."""

from __future__ import annotations

import numpy as np
import pytest

from baselines.evaluation import run_episodes
from vd_env import multi_arm_v0
from vd_env.policies import AgentPolicy, ExpertPolicy, make_policy
from vd_env.policy_files import MLPPolicy, load_policy


def _actor(env, tmp_path):
    rng = np.random.default_rng(0)
    D, M = env.core.obs_size, env.core.max_joints
    meta = {"task": "Carry", "action_mode": "residual", "agents": list(env.possible_agents)}
    actor = MLPPolicy([rng.normal(0, 0.1, (16, D)), rng.normal(0, 0.1, (2 * M, 16))], [np.zeros(16), np.zeros(2 * M)],
                      meta)
    return load_policy(actor.save(tmp_path / "actor.npz"))


@pytest.mark.parametrize("kind", ["expert", "zero", "random", "actor"])
def test_every_policy_answers_an_agent_and_a_team_alike(kind, tmp_path):
    env = multi_arm_v0.parallel_env(task="Carry")
    obs, _ = env.reset(seed=0)
    policy = _actor(env, tmp_path) if kind == "actor" else make_policy(kind, env, seed=3)
    assert isinstance(policy, AgentPolicy)
    team = policy(obs) if kind != "random" else make_policy(kind, env, seed=3)(obs)
    again = policy.act(obs) if kind != "random" else make_policy(kind, env, seed=3).act(obs)
    assert list(team) == list(obs) and all(np.array_equal(team[a], again[a]) for a in obs)
    one = (policy if kind != "random" else make_policy(kind, env, seed=3))(obs["arm_0"])
    assert one.shape == (env.core.max_joints,) and one.dtype == np.float32
    assert np.array_equal(one, team["arm_0"])
    stacked = policy.action(np.stack([obs[a] for a in env.agents]))  # a batch of agents at once
    assert stacked.shape == (len(env.agents), env.core.max_joints)
    results = run_episodes(env, policy, 1, seed=0)  # the evaluation takes the object itself
    assert results[0].steps > 0


def test_the_expert_object_is_the_planner_in_both_modes():
    for mode in ("residual", "absolute"):
        env = multi_arm_v0.parallel_env(task="Carry", action_mode=mode)
        obs, _ = env.reset(seed=1)
        expert = make_policy("expert", env)
        assert isinstance(expert, ExpertPolicy) and expert.action_mode == mode
        if mode == "residual":
            assert all(not a.any() for a in expert(obs).values())
        else:
            assert any(a.any() for a in expert(obs).values())
