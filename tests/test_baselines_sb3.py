"""SB3 baselines: the parameter-sharing VecEnv adapter, training, seeding, truncation
bootstrapping, residual initialisation, and trained models as PettingZoo policies."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
th = pytest.importorskip("torch")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.vec_env import VecEnvWrapper  # noqa: E402

from baselines.callbacks import evaluate_vec  # noqa: E402
from baselines.evaluation import evaluate_parallel  # noqa: E402
from baselines.policies import SB3AgentPolicy, load_model, read_meta  # noqa: E402
from baselines.train import TrainConfigError, build_model, load_config, main, make_vec_env, train, validate_config  # noqa: E402
from baselines.vec_env import MultiArmVecEnv  # noqa: E402
from vd_env.env.gym import MultiArmVectorEnv  # noqa: E402
from vd_env.policies import ExpertPolicy  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "configs" / "train" / "smoke.yaml"
# loose tolerances: the expert succeeds within a few steps (for terminations)
EASY = {"position_tolerance": 0.2, "orientation_tolerance": 1.0, "hold_time": 0.0}


@pytest.fixture(autouse=True)
def _one_thread():
    old = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(old)


def _smoke(tmp_path, **changes) -> dict:
    raw = load_config(SMOKE)
    raw.update({"log_dir": str(tmp_path), **changes})
    return validate_config(raw, str(SMOKE))


# ----------------------------------------------------------------------------- adapter
def test_slots_spaces_and_shared_reward():
    env = MultiArmVecEnv("Carry", 2, seed=0)
    n, M, D = env.n_agents, env.max_joints, env.obs_size
    assert env.num_envs == 2 * n
    assert env.observation_space.shape == (D,) and env.action_space.shape == (M,)
    obs = env.reset()
    assert obs.shape == (2 * n, D) and obs.dtype == np.float32
    obs, rew, done, infos = env.step(np.zeros((2 * n, M), dtype=np.float32))
    assert rew.shape == (2 * n,) and rew.dtype == np.float32
    assert np.all(rew[:n] == rew[0]) and np.all(rew[n:] == rew[n])  # shared within a copy
    assert [env.slot_agent(i) for i in range(n)] == env.agents
    team = MultiArmVecEnv("Carry", 2, team=True, seed=0)
    assert team.num_envs == 2 and team.observation_space.shape == (n * D,) and team.action_space.shape == (n * M,)
    env.seed(0)
    np.testing.assert_array_equal(team.reset(), env.reset().reshape(2, n * D))


def test_truncation_sets_timelimit_and_terminal_observation():
    """max_cycles=5: every slot is done at step 5 with TimeLimit.truncated, the terminal
    observation is the episode's last (not the next episode's first), and the returned one is
    the next episode's first, as the Gymnasium vector env (NEXT_STEP) returns it a step later."""
    C, T, seed = 2, 5, 3
    env = MultiArmVecEnv("Carry", C, seed=seed, max_cycles=T)
    ref = MultiArmVectorEnv(C, "Carry", max_cycles=T)
    n, M = env.n_agents, env.max_joints
    obs = env.reset()
    ref_obs, _ = ref.reset(seed=seed)
    np.testing.assert_array_equal(obs.reshape(C, -1), ref_obs)
    rng = np.random.default_rng(0)
    total = np.zeros(C)
    for t in range(T):
        a = rng.uniform(-0.3, 0.3, (C * n, M)).astype(np.float32)
        obs, rew, done, infos = env.step(a)
        ref_obs, ref_rew, ref_term, ref_trunc, _ = ref.step(a.reshape(C, n * M))
        np.testing.assert_allclose(rew[::n], ref_rew, rtol=1e-6)
        total += ref_rew
        if t < T - 1:
            assert not done.any() and all("terminal_observation" not in i for i in infos)
    assert done.all() and ref_trunc.all() and not ref_term.any()
    for i, info in enumerate(infos):
        assert info["TimeLimit.truncated"] is True
        np.testing.assert_array_equal(info["terminal_observation"], ref_obs.reshape(C * n, -1)[i])
        assert not np.array_equal(info["terminal_observation"], obs[i])
        assert ("episode" in info) == (i % n == 0)  # counted once per copy
    for c in range(C):
        ep = infos[c * n]["episode"]
        assert ep["l"] == T and ep["r"] == pytest.approx(total[c], rel=1e-6)
        assert infos[c * n]["is_success"] is False
    ref_next, *_ = ref.step(np.zeros((C, n * M)))  # NEXT_STEP: the reset happens now
    np.testing.assert_array_equal(obs.reshape(C, -1), ref_next)


def test_termination_is_not_truncation():
    env = MultiArmVecEnv("Carry", 2, seed=1, max_cycles=300, **EASY)
    n, M = env.n_agents, env.max_joints
    env.reset()
    for _ in range(300):
        obs, rew, done, infos = env.step(np.zeros((env.num_envs, M)))
        if done.any():
            break
    i = int(np.flatnonzero(done)[0])
    assert infos[i]["TimeLimit.truncated"] is False
    assert infos[i]["final_info"]["success"] is True
    assert infos[(i // n) * n]["is_success"] is True


def test_seed_then_reset_reproduces_episodes():
    def run(seed):
        env = MultiArmVecEnv("Carry", 2, max_cycles=3)
        env.seed(seed)
        seq = [env.reset()]
        for _ in range(7):  # crosses two automatic resets
            seq.append(env.step(np.full((env.num_envs, env.max_joints), 0.1, dtype=np.float32))[0])
        # seeding again on the same env restarts the same sequence
        env.seed(seed)
        again = env.reset()
        np.testing.assert_array_equal(again, seq[0])
        return np.stack(seq)

    a, b, c = run(11), run(11), run(12)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    # copy c is seeded seed + c: copy 1 of seed 11 starts as copy 0 of seed 12
    n = 3
    np.testing.assert_array_equal(a[0, n:2 * n], c[0, :n])


def test_sb3_seed_argument_seeds_the_env():
    """PPO(seed=s) calls env.seed(s) (set_random_seed); learn's first reset must use it
    (SuperSuit's wrappers drop it)."""
    env = MultiArmVecEnv("Carry", 2)
    model = PPO("MlpPolicy", env, seed=21, n_steps=8, batch_size=16, device="cpu")
    model._setup_learn(16)
    expected = MultiArmVecEnv("Carry", 2, seed=21).reset()
    np.testing.assert_array_equal(model._last_obs, expected)


# ----------------------------------------------------------------------------- bootstrapping
class _Recorder(VecEnvWrapper):
    """Keeps each step's raw rewards, dones and infos (before SB3 touches them)."""

    def __init__(self, venv):
        super().__init__(venv)
        self.steps = []

    def reset(self):
        return self.venv.reset()

    def step_wait(self):
        obs, rew, done, infos = self.venv.step_wait()
        self.steps.append((rew.copy(), done.copy(), [dict(i) for i in infos]))
        return obs, rew, done, infos


def test_ppo_rollout_bootstraps_truncations_not_terminations():
    """After a rollout with both truncations (max_cycles) and terminations (success), the
    stored reward at a truncation is r + gamma V(terminal_obs) and at a termination just r.
    Fails if the adapter reports truncations as plain terminations."""
    gamma = 0.9
    # easy success (10 cm): some episodes succeed, others time out (max_cycles 15)
    env = _Recorder(MultiArmVecEnv("Carry", 4, seed=2, max_cycles=15, position_tolerance=0.1,
                                   orientation_tolerance=1.0, hold_time=0.0))
    model = PPO("MlpPolicy", env, n_steps=40, batch_size=40, gamma=gamma, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16]})
    with th.no_grad():  # a value function far from zero, so bootstrapping shows
        model.policy.value_net.bias.fill_(5.0)
    _, callback = model._setup_learn(model.n_steps * env.num_envs)
    callback.on_training_start(locals(), globals())
    model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=model.n_steps)
    stored = model.rollout_buffer.rewards  # (n_steps, n_envs)
    truncs = terms = 0
    for t, (raw, done, infos) in enumerate(env.steps):
        for i in np.flatnonzero(done):
            if infos[i]["TimeLimit.truncated"]:
                with th.no_grad():
                    v = model.policy.predict_values(model.policy.obs_to_tensor(infos[i]["terminal_observation"])[0])
                assert stored[t, i] == pytest.approx(raw[i] + gamma * float(v), rel=1e-5, abs=1e-5)
                assert abs(stored[t, i] - raw[i]) > 1.0
                truncs += 1
            else:
                assert infos[i]["final_info"]["success"]
                assert stored[t, i] == pytest.approx(raw[i], abs=1e-6)
                terms += 1
        not_done = ~done
        np.testing.assert_allclose(stored[t, not_done], raw[not_done], rtol=1e-6)
    assert truncs > 0 and terms > 0


# ----------------------------------------------------------------------------- training
def test_train_saves_loads_and_resumes(tmp_path):
    cfg = _smoke(tmp_path, total_timesteps=1536)
    res = train(cfg)
    run = tmp_path / "smoke"
    assert res.model.num_timesteps == 1536
    for f in ("config.yaml", "final_model.zip", "final_eval.json", "logs/progress.csv", "eval/evaluations.npz",
              "eval/best_model.zip", "checkpoints/model_768_steps.zip"):
        assert (run / f).exists(), f
    saved = load_config(run / "config.yaml")  # the resolved config reads back
    assert saved["hyperparameters"] == cfg["hyperparameters"]
    model = load_model(run / "final_model.zip")
    assert model.num_timesteps == 1536 and read_meta(run / "final_model.zip")["task"] == "Carry"
    obs = make_vec_env(cfg, 1, seed=0).reset()
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0], res.model.predict(obs, deterministic=True)[0])
    # resume from the mid-run checkpoint and train on to 2304: the counter continues
    cfg2 = {**cfg, "total_timesteps": 2304}
    res2 = train(cfg2, resume=run / "checkpoints" / "model_768_steps.zip")
    assert res2.model.num_timesteps == 2304 and res2.timesteps == 2304 - 768
    assert (run / "config_resume_768.yaml").exists()
    with open(run / "logs" / "resume_768" / "progress.csv") as f:
        steps = [int(float(r["time/total_timesteps"])) for r in csv.DictReader(f) if r.get("time/total_timesteps")]
    assert min(steps) > 768 and max(steps) == 2304
    assert load_model(run / "final_model.zip").num_timesteps == 2304
    with pytest.raises(FileExistsError):  # a finished run is not overwritten by accident
        train(cfg)


def test_same_seed_same_parameters(tmp_path):
    def params(seed, name):
        cfg = _smoke(tmp_path, seed=seed, run_name=name, eval_freq=0, checkpoint_freq=0, eval_episodes=1)
        return {k: v.clone() for k, v in train(cfg).model.policy.state_dict().items()}

    a, b, c = params(3, "a"), params(3, "b"), params(4, "c")
    assert a.keys() == b.keys()
    for k in a:
        assert th.equal(a[k], b[k]), k
    assert any(not th.equal(a[k], c[k]) for k in a)


def test_sac_residual_smoke(tmp_path):
    cfg = _smoke(tmp_path, algo="sac", total_timesteps=240, eval_freq=120, checkpoint_freq=120, run_name="sac",
                 hyperparameters={"learning_starts": 60, "batch_size": 32, "buffer_size": 2000, "gradient_steps": 1},
                 policy_kwargs={"net_arch": [32, 32]})
    assert cfg["sac_warmup"] == "policy"
    res = train(cfg)
    assert res.model.num_timesteps == 240 and res.model.warmup_from_policy
    assert (tmp_path / "sac" / "checkpoints" / "model_120_steps.zip").exists()
    policy = SB3AgentPolicy.load(tmp_path / "sac" / "final_model.zip")
    assert policy.meta["algo"] == "sac"
    fresh = build_model(cfg, make_vec_env(cfg, 1))
    obs = make_vec_env(cfg, 1, seed=0).reset()
    assert np.abs(fresh.predict(obs, deterministic=True)[0]).max() == 0.0


# ----------------------------------------------------------------------------- residual init
@pytest.mark.parametrize("init", ["zero", "ortho"])
def test_residual_ppo_at_init_acts_like_expert(init):
    cfg = validate_config({"task": "Carry", "num_copies": 4, "residual_init": init, "verbose": 0,
                           "policy_kwargs": {"net_arch": [64, 64]}})
    env = make_vec_env(cfg, 4, seed=0)
    model = build_model(cfg, env)
    assert float(model.policy.log_std.detach().exp().max()) == pytest.approx(np.exp(-2.0), rel=1e-5)
    obs = env.reset()
    worst = 0.0
    for _ in range(60):
        a, _ = model.predict(obs, deterministic=True)
        worst = max(worst, float(np.abs(a).max()))
        obs, *_ = env.step(a)
    assert worst < 0.05
    if init == "zero":
        assert worst == 0.0
    # one episode on the PettingZoo env: final error close to the expert's
    policy = SB3AgentPolicy(model)
    mine = evaluate_parallel(policy, "Carry", 1, seed=7)
    expert = evaluate_parallel(ExpertPolicy(env.max_joints, "residual", other_arms=env.core.other_arms), "Carry", 1,
                               seed=7)
    assert mine.position_errors[0] == pytest.approx(expert.position_errors[0], abs=2e-3)
    assert mine.successes == expert.successes


# ----------------------------------------------------------------------------- policies / eval
def test_team_model_as_pettingzoo_policy():
    cfg = validate_config({"task": "Carry", "team": True, "num_copies": 1, "verbose": 0})
    env = make_vec_env(cfg, 1)
    policy = SB3AgentPolicy(build_model(cfg, env))
    from vd_env import multi_arm_v0

    pz = multi_arm_v0.parallel_env(task="Carry")
    obs, _ = pz.reset(seed=0)
    actions = policy.act(obs)
    assert set(actions) == set(pz.possible_agents)
    assert all(a.shape == (env.max_joints,) and np.all(a == 0) for a in actions.values())
    with pytest.raises(ValueError, match="action_mode"):
        evaluate_parallel(policy, "Carry", 1, action_mode="absolute")


class _ZeroModel:
    """A model with SB3's ``predict`` that answers zero torques for every copy."""

    def __init__(self, n_joints: int):
        self.n_joints = n_joints

    def predict(self, obs, deterministic=True):
        return np.zeros((len(obs), self.n_joints)), None


def test_evaluate_vec_counts_each_copy_episode_once():
    env = MultiArmVecEnv("Carry", 3, max_cycles=4)
    zero = _ZeroModel(env.max_joints)
    res = evaluate_vec(zero, env, 5, seed=0)
    assert len(res.returns) == 5 and res.lengths == [4] * 5
    again = evaluate_vec(zero, env, 5, seed=0)
    assert again.returns == res.returns


def test_batched_and_pettingzoo_evaluations_see_the_same_episodes():
    """With one episode per copy, evaluate_vec(seed=s) plays the episodes that
    evaluate_parallel(seed=s) plays one by one (copy c = episode c = seed s + c)."""
    env = MultiArmVecEnv("Carry", 3)
    zero = _ZeroModel(env.max_joints)
    batched = evaluate_vec(zero, env, 3, seed=77)
    single = evaluate_parallel(ExpertPolicy(env.max_joints, other_arms=env.core.other_arms), "Carry", 3, seed=77)
    assert batched.lengths == single.lengths
    np.testing.assert_allclose(batched.returns, single.returns, rtol=1e-9)
    np.testing.assert_allclose(batched.position_errors, single.position_errors, rtol=1e-9)


# ----------------------------------------------------------------------------- config
@pytest.mark.parametrize("config", sorted((ROOT / "configs" / "train").glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_configs_validate(config):
    cfg = load_config(config)
    assert cfg["run_name"]


@pytest.mark.parametrize("raw, key", [
    ({"algoo": "ppo"}, "algoo"),
    ({"algo": "dqn"}, "algo"),
    ({"task": "Cary"}, "task"),
    ({"num_copies": 0}, "num_copies"),
    ({"total_timesteps": "many"}, "total_timesteps"),
    ({"hyperparameters": {"n_step": 8}}, "hyperparameters.n_step"),
    ({"hyperparameters": {"seed": 1}}, "hyperparameters.seed"),
    ({"policy_kwargs": {"net_arc": [8]}}, "policy_kwargs.net_arc"),
    ({"policy_kwargs": {"activation_fn": "swish"}}, "policy_kwargs.activation_fn"),
    ({"task_overrides": {"max_cycle": 9}}, "task_overrides.max_cycle"),
    ({"action_mode": "delta"}, "action_mode"),
    ({"sac_warmup": "policy"}, "sac_warmup"),
    ({"init_log_std": -1, "policy_kwargs": {"log_std_init": -1}}, "init_log_std"),
])
def test_config_errors_name_the_key(raw, key):
    with pytest.raises(TrainConfigError, match=rf"cfg.yaml: {key}:"):
        validate_config(raw, "cfg.yaml")


def test_cli_check_and_set(capsys):
    assert main([str(SMOKE), "--check", "--set", "hyperparameters.n_steps=32", "--set", "seed=9"]) == 0
    out = capsys.readouterr().out
    assert "n_steps: 32" in out and "seed: 9" in out
    assert main([str(SMOKE), "--check", "--set", "num_copies=-1"]) == 2
    assert "num_copies" in capsys.readouterr().err


def test_missing_progress_bar_and_tensorboard_fall_back(tmp_path, monkeypatch):
    import baselines.train as train_mod

    monkeypatch.setattr(train_mod, "_progress_bar_available", lambda: False)
    monkeypatch.setattr(train_mod, "_tensorboard_available", lambda: False)
    cfg = _smoke(tmp_path, total_timesteps=384, eval_freq=0, checkpoint_freq=0, eval_episodes=1, progress_bar=True,
                 tensorboard=True, verbose=1)
    with pytest.warns(UserWarning) as record:
        res = train(cfg)
    messages = " ".join(str(w.message) for w in record)
    assert "progress_bar" in messages and "tensorboard" in messages
    assert res.model.num_timesteps == 384
    assert (tmp_path / "smoke" / "logs" / "progress.csv").exists()
    assert not list((tmp_path / "smoke" / "logs").glob("events.out.tfevents*"))
