"""The analytic expert (vd_env/policies.py): decentralised, equal to the planner, and good."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import vd_env  # noqa: F401  (registers the ids)
from vd_env import multi_arm_v0
from vd_env.env.core import observation_layout
from vd_env.env.registration import env_id
from vd_env.policies import ExpertPolicy

MODES = ("residual", "absolute")


def _tau_slice(M: int) -> slice:
    start = 0
    for name, size, _ in observation_layout(M):
        if name == "tau":
            return slice(start, start + size)
        start += size
    raise AssertionError("no tau block")


def _observations_along_an_episode(task, mode, steps=(0, 3, 12)):
    """Observation dicts of a few steps of an expert-driven episode."""
    env = multi_arm_v0.parallel_env(task=task, action_mode=mode, max_cycles=max(steps) + 1)
    expert = ExpertPolicy(env.core.max_joints, mode)
    obs, _ = env.reset(seed=17)
    out = []
    for k in range(max(steps) + 1):
        if k in steps:
            out.append({a: o.copy() for a, o in obs.items()})
        obs, *_ = env.step(expert.act(obs))
    env.close()
    return out, env.core.max_joints


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("task", ["Carry", "CarryLockedJoint", "CarryFourArm"])
def test_expert_acts_on_its_own_observation_only(task, mode):
    rng = np.random.default_rng(0)
    snapshots, M = _observations_along_an_episode(task, mode)
    expert = ExpertPolicy(M, mode)
    for obs in snapshots:
        agents = list(obs)
        reference = expert.act(obs)
        assert set(reference) == set(agents)
        for a in agents:
            assert reference[a].shape == (M,) and reference[a].dtype == np.float32
            assert np.array_equal(reference[a], expert(obs[a]))  # the dict form is per agent
        others_variants = []
        # 1. the other agents' observations permuted among themselves (and the dict order shuffled)
        for a in agents:
            others = [b for b in agents if b != a]
            perm = rng.permutation(others)
            variant = {a: obs[a], **{b: obs[p] for b, p in zip(others, perm, strict=True)}}
            order = rng.permutation(agents)
            others_variants.append((a, {b: variant[b] for b in order}))
        # 2. the other agents' observations perturbed / replaced by noise
        for a in agents:
            variant = {b: (obs[b] if b == a else (obs[b] + rng.normal(0, 5, obs[b].shape)).astype(np.float32))
                       for b in agents}
            others_variants.append((a, variant))
            noise = {b: (obs[b] if b == a else rng.uniform(-1e3, 1e3, obs[b].shape).astype(np.float32))
                     for b in agents}
            others_variants.append((a, noise))
        # 3. only this agent present
        for a in agents:
            others_variants.append((a, {a: obs[a]}))
        for a, variant in others_variants:
            assert np.array_equal(expert.act(variant)[a], reference[a]), (a, mode)


@pytest.mark.parametrize("task", ["Carry", "CarryLockedJoint", "CarryFourArm", "CarryJointFailure"])
def test_absolute_expert_action_is_the_tau_block(task):
    snapshots, M = _observations_along_an_episode(task, "absolute")
    absolute, residual = ExpertPolicy(M, "absolute"), ExpertPolicy(M, "residual")
    tau = _tau_slice(M)
    for obs in snapshots:
        for o in obs.values():
            assert np.array_equal(absolute(o), o[tau])
            assert np.array_equal(residual(o), np.zeros(M, np.float32))
    assert any(np.abs(o[tau]).max() > 1e-3 for obs in snapshots[1:] for o in obs.values())  # not trivially 0


def test_expert_batched_and_checked():
    snapshots, M = _observations_along_an_episode("CarryTwoArm", "absolute", steps=(2,))
    obs = snapshots[0]
    expert = ExpertPolicy(M, "absolute")
    batch = np.stack([obs[a] for a in sorted(obs)])[None].repeat(3, axis=0)  # (3, n, D)
    out = expert(batch)
    assert out.shape == (3, len(obs), M)
    for k, a in enumerate(sorted(obs)):
        assert np.array_equal(out[1, k], expert(obs[a]))
    with pytest.raises(ValueError, match="entries"):
        expert(np.zeros(batch.shape[-1] + 2))  # neither a presence flag nor another arm's block
    # the blocks some tasks append: taken unless pinned (as make_policy pins the env's)
    assert expert(np.zeros(batch.shape[-1] + 1)).shape == (M,)
    assert expert(np.zeros(batch.shape[-1] + 2 * M)).shape == (M,)
    with pytest.raises(ValueError, match=f"must have {batch.shape[-1]} entries"):
        ExpertPolicy(M, "absolute", presence=False, other_arms=0)(np.zeros(batch.shape[-1] + 1))
    with pytest.raises(ValueError, match="action_mode"):
        ExpertPolicy(M, "torque")


@pytest.mark.parametrize("mode", MODES)
def test_expert_success_rate_on_carry(mode):
    """100 seeded episodes of Carry (the native vector env, copy i seeded 0 + i): >= 98 % succeed.

    Each copy's first episode counts; the later, autoreset episodes are ignored.
    """
    n = 100
    vec = gymnasium.make_vec(env_id("Carry"), num_envs=n, vectorization_mode="vector_entry_point", action_mode=mode)
    core = vec.unwrapped.core
    expert = ExpertPolicy(core.max_joints, mode)
    obs, _ = vec.reset(seed=0)
    done = np.zeros(n, dtype=bool)
    success = np.zeros(n, dtype=bool)
    time_to_target = np.full(n, np.nan)
    max_cycles = vec.unwrapped.task.timing.max_cycles
    for _ in range(max_cycles):
        actions = expert(obs.reshape(n, core.n_agents, core.obs_size)).reshape(n, -1)
        obs, _, term, trunc, info = vec.step(actions)
        first = (term | trunc) & ~done
        success[first] = info["success"][first]
        time_to_target[first] = info["time_to_target"][first]
        assert not (term & trunc).any()
        assert np.array_equal(term[first], info["success"][first] | info["failed"][first])
        done |= first
        if done.all():
            break
    assert done.all()  # every copy finished its first episode within max_cycles
    assert success.mean() >= 0.98, f"{mode}: success rate {success.mean():.2f}"
    assert np.isfinite(time_to_target[success]).all() and (time_to_target[success] > 0).all()
    assert np.isinf(time_to_target[~success]).all()  # inf until success
    vec.close()
