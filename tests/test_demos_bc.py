"""Expert demonstrations (Minari + per-agent arrays) and behaviour cloning."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("minari")
pytest.importorskip("h5py")  # Minari's storage backend
th = pytest.importorskip("torch")

from baselines.bc import behaviour_cloning, discounted_returns  # noqa: E402
from baselines.collect_demos import collect, dataset_id, load_demos, load_minari  # noqa: E402
from baselines.evaluation import evaluate_parallel  # noqa: E402
from baselines.policies import SB3AgentPolicy  # noqa: E402
from baselines.train import build_model, make_vec_env, validate_config  # noqa: E402
from vd_env.policies import ExpertPolicy  # noqa: E402


@pytest.fixture(autouse=True)
def _one_thread():
    old = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(old)


@pytest.fixture(scope="module")
def carry_demos(tmp_path_factory):
    """30 expert episodes of Carry in absolute mode (per-agent arrays only)."""
    out = tmp_path_factory.mktemp("demos")
    return collect("Carry", 30, out, seed=0, action_mode="absolute", minari_dataset=False, verbose=False)


def test_minari_and_npz_round_trip(tmp_path):
    res = collect("Carry", 3, tmp_path, seed=5, action_mode="absolute", verbose=False, max_cycles=150)
    assert res["dataset_id"] == dataset_id("Carry", "absolute") == "vd_env/Carry-virtual-expert-absolute-v0"
    ds = load_minari(res["minari_root"], "Carry", "absolute")
    assert ds.total_episodes == 3
    spec = ds.env_spec
    assert spec.id == "vd_env/Carry-v3"  # the latest version
    assert spec.kwargs["action_mode"] == "absolute" and spec.kwargs["max_cycles"] == 150
    assert spec.kwargs["world"] == "virtual" and ds.storage.metadata["world"] == "virtual"
    demos = load_demos(res["npz"])
    n, D, M = 3, demos["obs"].shape[2], demos["actions"].shape[2]
    T = len(demos["rewards"])
    assert demos["obs"].shape == (T, n, D) and demos["next_obs"].shape == (T, n, D)
    assert demos["actions"].shape == (T, n, M)
    assert demos["terminations"].shape == demos["truncations"].shape == demos["episode"].shape == (T,)
    assert demos["agents"] == ["arm_0", "arm_1", "arm_2"] and demos["meta"]["action_mode"] == "absolute"
    assert list(demos["episode_seeds"]) == [5, 6, 7]
    # the two views hold the same data
    episodes = list(ds.iterate_episodes())
    minari_obs = np.concatenate([ep.observations[:-1] for ep in episodes])
    minari_act = np.concatenate([ep.actions for ep in episodes])
    np.testing.assert_array_equal(minari_obs, demos["obs"].reshape(T, n * D))
    np.testing.assert_array_equal(minari_act, demos["actions"].reshape(T, n * M))
    np.testing.assert_array_equal(np.concatenate([ep.rewards for ep in episodes]), demos["rewards"])
    for k, ep in enumerate(episodes):  # every episode ends by success or the time limit
        assert ep.terminations[-1] or ep.truncations[-1]
        assert bool(ep.terminations[-1]) == bool(demos["success"][k])
    # recover_environment rebuilds the env; replaying episode 1 with its seed reproduces it
    env = ds.recover_environment()
    assert env.unwrapped.core.action_mode == "absolute"
    ep = episodes[1]
    obs, _ = env.reset(seed=int(demos["episode_seeds"][1]))
    np.testing.assert_array_equal(obs, ep.observations[0])
    for t, a in enumerate(ep.actions):
        obs, r, *_ = env.step(a)
        np.testing.assert_array_equal(obs, ep.observations[t + 1])
        assert r == pytest.approx(ep.rewards[t])
    env.close()
    with pytest.raises(FileExistsError):
        collect("Carry", 1, tmp_path, seed=5, action_mode="absolute", verbose=False)


def test_demos_are_recorded_in_the_tasks_own_world_and_go_where_minari_looks(tmp_path, monkeypatch):
    """CarryPhysics records in pymunk by default; the id and metadata say so; without ``out``
    the dataset lands in Minari's default location and ``minari.load_dataset(id)`` finds it."""
    import minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari_home"))
    monkeypatch.chdir(tmp_path)
    res = collect("CarryPhysics", 1, seed=0, action_mode="absolute", verbose=False, max_cycles=8)
    assert res["world"] == "pymunk" and res["dataset_id"] == "vd_env/CarryPhysics-pymunk-expert-absolute-v0"
    assert res["minari_root"] == str((tmp_path / "minari_home").resolve())
    assert (tmp_path / "demos" / "CarryPhysics_expert_absolute.npz").exists()
    assert load_demos(res["npz"])["meta"]["world"] == "pymunk"
    ds = minari.load_dataset(res["dataset_id"])
    assert ds.storage.metadata["world"] == "pymunk" and "pymunk world" in ds.storage.metadata["description"]
    env = ds.recover_environment()
    assert env.unwrapped.core.world_name == "pymunk"
    ep = next(iter(ds.iterate_episodes()))
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, ep.observations[0])
    obs, *_ = env.step(ep.actions[0])
    np.testing.assert_array_equal(obs, ep.observations[1])
    env.close()
    # another world on request: its own id, next to the first
    res2 = collect("CarryPhysics", 1, seed=0, world="virtual", action_mode="absolute", minari_dataset=False,
                   verbose=False, max_cycles=8)
    assert res2["npz"].endswith("CarryPhysics_virtual_expert_absolute.npz")
    assert dataset_id("CarryPhysics", "absolute", "virtual") == "vd_env/CarryPhysics-virtual-expert-absolute-v0"


def test_expert_demos_actions_are_the_tau_block(carry_demos):
    demos = load_demos(carry_demos["npz"])
    M = demos["actions"].shape[2]
    np.testing.assert_allclose(demos["actions"], ExpertPolicy(M, "absolute")(demos["obs"]))
    assert carry_demos["success_rate"] == 1.0


def test_discounted_returns_restart_per_episode():
    r = np.array([1.0, 1.0, 1.0, 2.0, 2.0])
    ep = np.array([0, 0, 0, 1, 1])
    np.testing.assert_allclose(discounted_returns(r, ep, 0.5), [1.75, 1.5, 1.0, 3.0, 2.0])


def test_bc_absolute_carry_close_to_expert(carry_demos, tmp_path):
    """Cloning the absolute-mode expert (action = observed tau / absolute_scale) on 30
    episodes gets most of its success on held-out episodes."""
    res = behaviour_cloning(carry_demos["npz"], out=tmp_path, epochs=100, seed=0, verbose=0)
    assert res.path.exists() and res.val_loss < 5e-4
    policy = SB3AgentPolicy.load(res.path)
    assert policy.action_mode == "absolute" and policy.meta["algo"] == "ppo"
    seeds = 10_000  # not the demonstrations' seeds
    bc = evaluate_parallel(policy, "Carry", 6, seed=seeds, action_mode="absolute")
    expert = evaluate_parallel(ExpertPolicy(4, "absolute"), "Carry", 6, seed=seeds, action_mode="absolute")
    assert np.mean(expert.successes) == 1.0
    assert np.mean(bc.successes) >= 0.6 * np.mean(expert.successes)
    # a BC model starts PPO (init_from): same actor, log std from the training config
    cfg = validate_config({"task": "Carry", "action_mode": "absolute", "num_copies": 1, "init_from": str(res.path),
                           "policy_kwargs": {"net_arch": [128, 128], "activation_fn": "relu"}, "init_log_std": -1.5,
                           "verbose": 0})
    model = build_model(cfg, make_vec_env(cfg, 1))
    src = policy.model.policy.state_dict()
    for k, v in model.policy.state_dict().items():
        if k != "log_std":
            assert th.equal(v, src[k]), k
    assert float(model.policy.log_std.detach().max()) == pytest.approx(-1.5)
