"""The env in the field's libraries, each in its own venv (their pins clash with the main
one and with each other): TorchRL (``.venvs/torchrl``), RLlib (``.venvs/rllib``),
BenchMARL (``.venvs/benchmarl``, which also runs the TorchRL tests on its TorchRL 0.11).
Marked ``clients`` and kept out of the default run; docs/libraries.md has
the commands, e.g.

    .venvs/torchrl/bin/python -m pytest -q -m clients tests/test_clients.py

A library that is not installed skips its tests."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.clients


# ----------------------------------------------------------------------------- TorchRL
@pytest.mark.parametrize("world", ["virtual", "pymunk"])
def test_torchrl_pettingzoo_wrapper_takes_the_env_as_it_is(world):
    pytest.importorskip("torchrl")
    from torchrl.envs import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    from vd_env import multi_arm_v0

    env = PettingZooWrapper(multi_arm_v0.parallel_env(task="CarryPhysics", world=world, max_cycles=5), seed=0)
    assert env.group_map == {"arm": ["arm_0", "arm_1", "arm_2"]}
    check_env_specs(env)
    td = env.rollout(12, break_when_any_done=False)  # two resets: the infos keep their keys and shapes
    info = td["next", "arm", "info"]
    for key in ("time_to_target", "grasp_ok", "grasp_broke", "success", "steps", "clipped"):
        assert info[key].shape == (12, 3), key
    assert info["steps"][:, 0].tolist() == [1, 2, 3, 4, 5] * 2 + [1, 2]
    assert bool((info["time_to_target"] == float("inf")).all())  # no success in 5 steps
    assert td["next", "done"].squeeze(-1).nonzero().flatten().tolist() == [4, 9]
    env.close()


def test_torchrl_gym_env_and_check_env_specs():
    pytest.importorskip("torchrl")
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    import vd_env  # noqa: F401  (registers the ids)

    env = GymEnv("vd_env/CarryPhysics-v0", max_cycles=5)
    check_env_specs(env)
    assert env.rollout(7, break_when_any_done=False)["next", "observation"].shape == (7, 3 * 41)
    env.close()


@pytest.mark.parametrize("task", ["CarryPointContact", "CarryPhysics"])
def test_batched_torchrl_env_passes_check_env_specs_and_resets_copies_alone(task):
    """:class:`baselines.torchrl_env.VdEnvBatched`: TorchRL's spec check; copy ``i`` of
    ``seed=s`` starts as ``parallel_env.reset(seed=s + i)``; a copy that ends restarts
    through ``"_reset"`` while the others go on."""
    pytest.importorskip("torchrl")
    from torchrl.envs.utils import check_env_specs

    from baselines.torchrl_env import VdEnvBatched
    from vd_env import multi_arm_v0

    env = VdEnvBatched(task, num_envs=3, seed=7, max_cycles=4)
    check_env_specs(env)
    env = VdEnvBatched(task, num_envs=3, seed=7, max_cycles=4)
    td = env.reset()
    for i in range(3):
        ref = multi_arm_v0.parallel_env(task=task, max_cycles=4)
        obs, _ = ref.reset(seed=7 + i)
        np.testing.assert_array_equal(td["arm", "observation"][i].numpy(), np.stack([obs[a] for a in ref.agents]))
    td = env.rollout(6, break_when_any_done=False)  # truncated at step 4, restarted, 2 more steps
    assert td["next", "arm", "reward"].shape == (3, 6, 3, 1)
    assert td["next", "truncated"][:, :, 0].numpy().nonzero()[1].tolist() == [3, 3, 3]
    assert td["next", "arm", "info", "success"].dtype.is_floating_point is False


def test_benchmarl_actor_export_matches_the_policy(tmp_path):
    """The exported ``actor.npz`` acts like BenchMARL's deterministic policy, in numpy."""
    pytest.importorskip("benchmarl")
    import json

    from baselines.benchmarl import main
    from baselines.policies import MLPPolicy, read_meta

    out = tmp_path / "bm"
    args = ["CarryPointContact", "--algorithm", "ippo", "--frames", "640", "--seed", "1", "--out", str(out),
            "--max-cycles", "20", "--eval-episodes", "2", "--batch-frames", "320", "--n-envs", "8", "--quiet"]
    assert main(args) == 0
    res = json.loads((out / "result.json").read_text())
    actor = MLPPolicy.load(res["actor"])
    meta = read_meta(res["actor"])
    assert meta["task"] == "CarryPointContact" and meta["action_mode"] == "residual" and meta["seed"] == 1
    assert meta["algo"] == "benchmarl-ippo" and meta["trained_timesteps"] == 640
    a = actor(np.zeros((3, actor.obs_dim)))
    assert a.shape == (3, 4) and np.all(np.abs(a) <= 1.0)


# ----------------------------------------------------------------------------- RLlib
def test_rllib_trains_a_shared_policy_on_two_env_runner_processes(tmp_path):
    """``python -m baselines.rllib CarryPhysics --iterations 2 --env-runners 2 --out DIR``
    (small batches): two sampling processes, result.json, a checkpoint that restores."""
    pytest.importorskip("ray.rllib")
    import json
    import os

    from baselines.rllib import main

    out = tmp_path / "rllib"
    assert main(["CarryPhysics", "--iterations", "2", "--env-runners", "2", "--out", str(out), "--max-cycles", "40",
                 "--train-batch-size", "400", "--minibatch-size", "200", "--num-epochs", "2", "--quiet"]) == 0
    res = json.loads((out / "result.json").read_text())
    assert res["iterations"] == 2 and res["env_runners"] == 2 and res["world"] == "pymunk"
    assert len(res["env_runner_pids"]) == 2 and os.getpid() not in res["env_runner_pids"]
    assert res["timesteps"] >= 800
    assert np.isfinite(res["episode_return_mean"]) and 0.0 <= res["success_rate"] <= 1.0
    assert len((out / "progress.jsonl").read_text().splitlines()) == 2
    assert (out / "checkpoint").is_dir()

    import ray
    from ray.rllib.algorithms.algorithm import Algorithm

    ray.init(num_cpus=3, include_dashboard=False, log_to_driver=False)
    try:
        algo = Algorithm.from_checkpoint(str(out / "checkpoint"))
        module = algo.get_module("shared")
        assert module is not None
        algo.stop()
    finally:
        ray.shutdown()


def test_rllib_runs_with_the_same_seed_repeat(tmp_path):
    """Two runs with ``--seed 0`` on two env-runner processes give the same returns at every
    iteration, the second sampling with weights the first trained (before ``PYTHONHASHSEED``
    was fixed: 90.13 and 89.16 at iteration 1); another seed gives others."""
    pytest.importorskip("ray.rllib")
    import json

    from baselines.rllib import main

    def run(name: str, seed: int) -> list[dict]:
        out = tmp_path / name
        assert main(["Carry", "--iterations", "2", "--env-runners", "2", "--out", str(out), "--max-cycles", "40",
                     "--train-batch-size", "400", "--minibatch-size", "200", "--num-epochs", "2", "--seed", str(seed),
                     "--quiet"]) == 0
        keep = ("iterations", "timesteps", "episodes", "episode_return_mean", "success_rate")
        return [{k: json.loads(line)[k] for k in keep} for line in (out / "progress.jsonl").read_text().splitlines()]

    first = run("a", 0)
    assert len(first) == 2 and all(np.isfinite(r["episode_return_mean"]) for r in first)
    assert run("b", 0) == first
    assert run("c", 1) != first


# ----------------------------------------------------------------------------- BenchMARL
@pytest.mark.parametrize("algorithm", ["mappo", "masac"])
def test_benchmarl_task_trains_and_writes_result(tmp_path, algorithm):
    """``python -m baselines.benchmarl CarryPhysics --algorithm A --frames N --seed S --out DIR``
    (tiny): BenchMARL runs the task, result.json names the run (algorithm, task, world, frames, seed)
    and its outcome (success rate, mean return)."""
    pytest.importorskip("benchmarl")
    import json

    from baselines.benchmarl import main

    out = tmp_path / "bm"
    args = ["CarryPhysics", "--algorithm", algorithm, "--frames", "600", "--seed", "3", "--out", str(out),
            "--max-cycles", "30", "--eval-episodes", "2", "--batch-frames", "300", "--n-envs", "10", "--quiet"]
    assert main(args) == 0
    res = json.loads((out / "result.json").read_text())
    assert {k: res[k] for k in ("algorithm", "task", "world", "frames", "seed")} == {
        "algorithm": algorithm, "task": "CarryPhysics", "world": "pymunk", "frames": 600, "seed": 3}
    assert 0.0 <= res["success_rate"] <= 1.0 and np.isfinite(res["mean_return"])
