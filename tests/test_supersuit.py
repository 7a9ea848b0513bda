"""The route of PettingZoo's SB3 tutorial: SuperSuit's ``pettingzoo_env_to_vec_env_v1`` +
``concat_vec_envs_v1`` (which cloudpickles the env) on every task, and the workarounds the
docs/libraries.md ("SuperSuit") gives for its pitfalls."""

from __future__ import annotations

import numpy as np
import pytest

ss = pytest.importorskip("supersuit")
pytest.importorskip("stable_baselines3")

from vd_env import multi_arm_v0  # noqa: E402
from vd_env.tasks import TASK_NAMES  # noqa: E402


def _supersuit(task, copies=2, **kw):
    env = multi_arm_v0.parallel_env(task=task, **kw)
    return ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), copies, num_cpus=0,
                                 base_class="stable_baselines3")


@pytest.mark.parametrize("task", TASK_NAMES)
def test_supersuit_route_runs_every_task(task):
    if multi_arm_v0.parallel_env(task=task).task.handover is not None:
        # pettingzoo_env_to_vec_env_v1 needs every possible agent present at every step
        pytest.skip("its agents leave and join; SuperSuit's vector route refuses that (use the Gymnasium team view)")
    venv = _supersuit(task, max_cycles=3)
    n = len(multi_arm_v0.parallel_env(task=task).possible_agents)
    assert venv.num_envs == 2 * n
    venv.venv.reset(seed=0)
    obs = venv.reset()
    assert obs.shape == (2 * n,) + venv.observation_space.shape
    ended = np.zeros(2, dtype=bool)
    for _ in range(4):  # across the end of an episode (3 steps): SuperSuit resets the copy itself
        obs, rew, dones, infos = venv.step(np.zeros((venv.num_envs,) + venv.action_space.shape, np.float32))
        assert np.isfinite(obs).all() and np.isfinite(rew).all() and len(infos) == venv.num_envs
        ended |= dones.reshape(2, n).all(axis=1)
    assert ended.all()
    venv.close()


def test_supersuit_copies_of_a_fresh_env_draw_different_episodes_and_seeding_repeats():
    obs = _supersuit("Carry").reset()  # unseeded: each copy draws its own episodes
    assert not np.array_equal(obs[:3], obs[3:])
    first = []
    for _ in range(2):  # docs/libraries.md's workaround: venv.venv.reset(seed=s) seeds copy i with s + i
        venv = _supersuit("Carry")
        venv.venv.reset(seed=0)
        first.append(venv.reset())
    assert np.array_equal(first[0], first[1]) and not np.array_equal(first[0][:3], first[0][3:])


def test_supersuit_ppo_with_the_seeding_workaround_is_reproducible():
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed

    weights = []
    for _ in range(2):
        venv = _supersuit("CarryPhysics", max_cycles=10)
        venv.venv.reset(seed=0)  # PPO(seed=0) raises: SuperSuit's ConcatVecEnv has no seed()
        set_random_seed(0)
        model = PPO("MlpPolicy", venv, n_steps=8, batch_size=24, n_epochs=1, verbose=0, device="cpu")
        model.learn(48)
        weights.append(model.policy.action_net.weight.detach().clone())
        venv.close()
    assert bool((weights[0] == weights[1]).all())
