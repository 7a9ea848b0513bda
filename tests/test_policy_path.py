"""One path from training to sharing: every ``--policy`` takes a built-in, an SB3 zip or an
exported actor; ``zero``/``random``/``expert`` mean the same in every tool; run names do not
collide silently; the first use says it compiles."""

from __future__ import annotations

import io
import subprocess
import sys
import time
from contextlib import redirect_stderr

import numpy as np
import pytest

from baselines.policies import MLPPolicy
from vd_env.policies import DEFAULT_MODES, choose_action_mode
from vd_env.resources import CONFIG_DIR

SMOKE = str(CONFIG_DIR / "train" / "smoke.yaml")
CARRY_AGENTS = ["arm_0", "arm_1", "arm_2"]


def _run(*argv, timeout=600):
    return subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def actor(tmp_path_factory):
    """An exported actor (baselines.benchmarl's format) whose residual is zero: the expert."""
    path = tmp_path_factory.mktemp("actor") / "actor.npz"
    meta = {"task": "Carry", "action_mode": "residual", "world": "virtual", "agents": CARRY_AGENTS,
            "algo": "benchmarl-mappo"}
    return MLPPolicy([np.zeros((8, _carry_obs_size()))], [np.zeros(8)], meta).save(path)


def _carry_obs_size() -> int:
    """One Carry agent's observation size (57 from task version 3: the other_arms block)."""
    from vd_env import multi_arm_v0

    env = multi_arm_v0.parallel_env(task="Carry")
    try:
        return int(env.observation_space("arm_0").shape[0])
    finally:
        env.close()


@pytest.fixture(scope="module")
def sb3_model(tmp_path_factory):
    """A tiny residual PPO model trained by baselines.train (its untrained residual is zero)."""
    runs = tmp_path_factory.mktemp("runs")
    result = _run("-m", "baselines.train", SMOKE, "--set", f"log_dir={runs}", "--set", "run_name=tiny",
                  "--set", "eval_freq=0", "--set", "checkpoint_freq=0")
    assert result.returncode == 0, result.stderr
    return runs / "tiny" / "final_model.zip"


# ----------------------------------------------------------------------------- names and modes
def test_built_ins_mean_the_same_everywhere():
    from baselines.benchmark import BUILTINS

    assert DEFAULT_MODES == {"expert": "residual", "zero": "absolute", "random": "absolute"}
    for name, mode in DEFAULT_MODES.items():
        assert BUILTINS[name] == (name, mode)  # the benchmark table's rows
        assert choose_action_mode(name) == mode
    assert choose_action_mode("zero", "residual") == "residual"  # asked for: the expert in residual mode
    assert choose_action_mode("run.zip", None, "absolute") == "absolute"
    with pytest.raises(ValueError, match="trained in absolute mode; it cannot act in residual mode"):
        choose_action_mode("run.zip", "residual", "absolute")


def test_zero_is_no_torque_unless_residual_is_asked_for():
    absolute = _run("-m", "baselines.evaluation", "Carry", "--policy", "zero", "--episodes", "1")
    residual = _run("-m", "baselines.evaluation", "Carry", "--policy", "zero", "--action-mode", "residual",
                    "--episodes", "1")
    assert absolute.returncode == residual.returncode == 0, absolute.stderr + residual.stderr
    assert "Carry / zero (absolute): success 0%" in absolute.stdout
    assert "Carry / zero (residual): success 100%" in residual.stdout


# ----------------------------------------------------------------------------- evaluate and render any policy
def test_an_exported_actor_evaluates_and_renders_with_one_command(actor, tmp_path):
    result = _run("-m", "baselines.evaluation", "Carry", "--policy", str(actor), "--episodes", "2")
    assert result.returncode == 0, result.stderr
    assert "(residual): success 100%" in result.stdout and "warning" not in result.stderr
    out = tmp_path / "actor.png"
    result = _run("-m", "vd_env.cli", "render", "Carry", "--policy", str(actor), "--out", str(out), "--max-steps", "3",
                  "--frame", "2")
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 0 and "(residual mode)" in result.stdout


def test_a_model_on_another_task_is_warned_about(actor):
    result = _run("-m", "baselines.evaluation", "CarryLockedJoint", "--policy", str(actor), "--episodes", "1")
    assert result.returncode == 0, result.stderr
    assert "warning: the policy was trained on Carry and runs on CarryLockedJoint" in result.stderr
    from baselines.evaluation import evaluate_parallel
    from baselines.policies import load_policy

    with pytest.warns(UserWarning, match="trained on Carry and runs on CarryLockedJoint"):
        evaluate_parallel(load_policy(actor), "CarryLockedJoint", 1)


def test_an_sb3_model_evaluates_and_renders_with_one_command(sb3_model, tmp_path):
    result = _run("-m", "baselines.evaluation", "Carry", "--policy", str(sb3_model), "--episodes", "2")
    assert result.returncode == 0, result.stderr
    assert "residual" in result.stdout
    out = tmp_path / "model.gif"
    result = _run("-m", "vd_env.cli", "render", "Carry", "--policy", str(sb3_model), "--out", str(out),
                  "--max-steps", "3")
    assert result.returncode == 0, result.stderr
    assert out.read_bytes()[:3] == b"GIF"
    bad = _run("-m", "vd_env.cli", "render", "Carry", "--policy", str(sb3_model), "--action-mode", "absolute",
               "--out", str(out))
    assert bad.returncode == 2 and "trained in residual mode; it cannot act in absolute mode" in bad.stderr


@pytest.mark.parametrize("policy, match", [
    ("nonsense", "is neither a built-in policy"),
    ("missing.zip", "cannot read the file"),
    ("broken.zip", "not a Stable-Baselines3 model zip"),
    ("broken.npz", "not an exported actor .npz"),
])
def test_a_bad_policy_is_one_line(tmp_path, policy, match):
    for name in ("broken.zip", "broken.npz"):
        (tmp_path / name).write_bytes(b"not a zip")
    spec = policy if policy == "nonsense" else str(tmp_path / policy)
    for argv in (["-m", "baselines.evaluation", "Carry", "--policy", spec, "--episodes", "1"],
                 ["-m", "vd_env.cli", "render", "Carry", "--policy", spec, "--out", str(tmp_path / "x.png")]):
        result = _run(*argv)
        assert result.returncode == 2, (argv, result.stderr)
        assert match in result.stderr and "Traceback" not in result.stderr, result.stderr


# ----------------------------------------------------------------------------- training runs
def test_a_run_name_says_its_budget(tmp_path):
    from baselines.train import budget_label, load_config

    assert [budget_label(n) for n in (768, 20_000, 200_000, 2_000_000, 1_500_000)] == \
        ["768", "20k", "200k", "2M", "1500k"]
    cfg = load_config(CONFIG_DIR / "train" / "ppo_residual_carry.yaml", ["total_timesteps=20000"])
    assert cfg["run_name"] == "ppo_residual_carry_20k"
    named = load_config(CONFIG_DIR / "train" / "ppo_residual_carry.yaml", ["total_timesteps=20000", "run_name=mine"])
    assert named["run_name"] == "mine"
    assert load_config(SMOKE, ["total_timesteps=1000"])["run_name"] == "smoke_1k"
    assert load_config(SMOKE)["run_name"] == "smoke"  # the file's own budget: its own name


def test_training_says_what_it_trains_and_refuses_to_collide(tmp_path):
    argv = ["-m", "baselines.train", SMOKE, "--set", f"log_dir={tmp_path}", "--set", "run_name=r",
            "--set", "eval_freq=0", "--set", "checkpoint_freq=0", "--set", "eval_episodes=1"]
    first = _run(*argv, "--set", "total_timesteps=500", "--set", "run_name=r")
    assert first.returncode == 0, first.stderr
    # 2 copies x 3 arms = 6 envs x n_steps 64 = 384 timesteps per rollout: 500 trains 768
    assert "PPO collects 384 timesteps per rollout (n_steps 64 x 6 envs), so total_timesteps 500 trains 768" \
        in first.stdout
    again = _run(*argv)
    assert again.returncode == 2
    assert "pass --overwrite to replace it" in again.stderr and "--set run_name=NEW_NAME" in again.stderr
    bc = _run(*argv, "--set", "run_name=from_r", "--set", f"init_from={tmp_path / 'r' / 'final_model.zip'}")
    assert bc.returncode == 0, bc.stderr
    assert f"init_from: the policy starts from the weights of {tmp_path / 'r' / 'final_model.zip'} (ppo on Carry" \
        in bc.stdout


def test_the_benchmark_never_writes_over_the_shipped_table_by_default():
    from baselines.benchmark import DEFAULT_OUT

    assert DEFAULT_OUT.parts[0] != "docs"


# ----------------------------------------------------------------------------- first use
def test_a_long_first_call_says_it_compiles(monkeypatch):
    from vd_env import first_use

    monkeypatch.setattr(first_use, "NOTICE_AFTER", 0.05)
    monkeypatch.setattr(first_use, "_said", type(first_use._said)())
    err = io.StringIO()
    with redirect_stderr(err):
        with first_use.compile_notice():
            pass  # quick: nothing said
        assert err.getvalue() == ""
        with first_use.compile_notice():
            time.sleep(0.3)
        with first_use.compile_notice():
            time.sleep(0.3)  # said once per process
    assert err.getvalue().count("vd-env: compiling the kernels for this CPU") == 1


def test_a_model_that_does_not_fit_the_task_is_refused(actor, tmp_path):
    """The actor was trained on Carry (3 arms x 4 joints, 57 entries: v3's other arms); CarryFourArm has 5."""
    for argv in (
        ["-m", "baselines.evaluation", "CarryFourArm", "--policy", str(actor), "--episodes", "1"],
        ["-m", "vd_env.cli", "render", "CarryFourArm", "--policy", str(actor), "--out", str(tmp_path / "x.png")],
    ):
        result = _run(*argv)
        assert result.returncode == 2, result.stderr
        assert "the policy takes observations of 57 entries and gives actions of 4 (trained on Carry); " \
               "CarryFourArm's are 46 and 5: it cannot act there" in result.stderr
        assert "Traceback" not in result.stderr
