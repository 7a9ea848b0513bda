"""The command line: `vd-env plan` writes every step of the run (times, poses, joints, torques);
bad input never tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import yaml

from vd_env.cli import main

MIXED = textwrap.dedent(
    """
    name: mixed
    duration: 0.5
    dt: 0.01
    task_point: {target: [0.05, 0.02, 0.1]}
    arms:
      - base: [-0.7, 0.0, 0.0]
        links: [0.4, 0.3, 0.3]
        grasp: [-0.1, 0.0, 0.0]
        q_guess: [0.6, -0.6, -0.6]
      - base: [0.7, 0.0, 0.0]
        links: [0.3, 0.3, 0.3, 0.3, 0.2]
        contact: point
        grasp: [0.1, 0.0, 3.141592653589793]
        q_guess: [2.2, 0.5, 0.5, 0.5, 0.3]
    """
)


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vd_env.cli", *args], capture_output=True, text=True, timeout=300)


def test_plan_writes_every_step_with_padding(tmp_path):
    config = tmp_path / "mixed.yaml"
    config.write_text(MIXED)
    out = tmp_path / "run.npz"
    assert main(["plan", str(config), "--out", str(out)]) == 0
    with np.load(out) as data:
        N = 51  # 0.5 s at 0.01, t = 0 included
        assert data["t"].shape == (N,) and data["t"][0] == 0.0 and data["t"][-1] == pytest.approx(0.5)
        assert data["task_pose"].shape == (N, 3) and data["task_vel"].shape == (N, 3)
        for key in ("q", "qd", "tau"):
            assert data[key].shape == (N, 2, 5)
        assert data["lam"].shape == (N, 2, 3)
        assert data["energy"].shape == (N,) and data["constraint_error"].shape == (N,)
        # arm 0 has 3 joints: q, qd NaN-padded, tau zero-padded; point contact: lam[..., 2] == 0
        assert np.all(np.isnan(data["q"][:, 0, 3:])) and np.all(np.isnan(data["qd"][:, 0, 3:]))
        assert np.all(np.isfinite(data["q"][:, 0, :3])) and np.all(np.isfinite(data["q"][:, 1, :]))
        assert np.all(data["tau"][:, 0, 3:] == 0.0)
        assert np.all(data["lam"][:, 1, 2] == 0.0)
        assert np.max(data["constraint_error"]) < 1e-6
        assert str(data["law"]) == "paper" and str(data["arms"]) == "arm_0,arm_1"


def test_plan_options_change_the_run(tmp_path):
    out_a, out_b = tmp_path / "a.npz", tmp_path / "b.npz"
    assert main(["plan", "paper_fig5", "--out", str(out_a), "--duration", "1", "--dt", "0.02"]) == 0
    assert (
        main(["plan", "paper_fig5", "--out", str(out_b), "--duration", "1", "--dt", "0.02", "--law", "contact-spring"])
        == 0
    )
    with np.load(out_a) as a, np.load(out_b) as b:
        assert a["t"].shape == (51,) and b["t"].shape == (51,)
        assert not np.allclose(a["task_pose"], b["task_pose"])
        assert str(b["law"]) == "contact-spring"


@pytest.mark.parametrize(
    "args,message",
    [
        (["plan", "no_such_config", "--out", "x.npz"], "no scenario file 'no_such_config'"),
        (["plan", "paper_fig5", "--out", "x.txt"], "--out must name a .npz file"),
        (["plan", "paper_fig5", "--out", "missing_dir/x.npz"], "does not exist"),
        (["plan", "paper_fig5", "--out", "x.npz", "--dt", "-0.1"], "--dt: must be positive"),
        (["plan", "paper_fig5", "--out", "x.npz", "--duration", "abc"], "--duration: must be a number, got str 'abc'"),
        (["plan", "paper_fig5", "--out", "x.npz", "--law", "magic"], "invalid choice: 'magic'"),
    ],
)
def test_bad_input_exits_nonzero_without_traceback(tmp_path, args, message):
    result = subprocess.run(
        [sys.executable, "-m", "vd_env.cli", *args], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_plan_refuses_a_step_that_would_diverge(tmp_path, capsys):
    """--dt 0.5 went NaN and ended in 'SVD did not converge'."""
    assert main(["plan", "paper_fig5", "--out", str(tmp_path / "x.npz"), "--dt", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "vd-env: error: dt = 0.5 s is beyond RK4's stability limit of 0.1 s" in err and "SVD" not in err


def test_bad_config_names_the_field(tmp_path):
    config = tmp_path / "bad.yaml"
    config.write_text(MIXED.replace("links: [0.4, 0.3, 0.3]", "links: [0.4, 0.3, -0.3]"))
    result = run("plan", str(config), "--out", str(tmp_path / "x.npz"))
    assert result.returncode == 2
    assert "arms[0] (arm_0).links[2]: must be positive" in result.stderr
    assert "Traceback" not in result.stderr


def test_check_reports_reachability(capsys):
    assert main(["check", "paper_fig6a"]) == 0
    out = capsys.readouterr().out
    assert "arm_0: rigid, 4 joints, fixed [0]" in out and "q0 [1.2, " in out  # locked at its q_guess
    assert out.count("target reachable") == 3 and "CANNOT" not in out


TWO_ARMS = textwrap.dedent(
    """
    name: two
    task_point: {target: [0.1, 0.0, 0.0]}
    arms:
      - base: [-0.8, 0.0, 0.0]
        links: [0.3, 0.3, 0.3]
        grasp: [-0.1, 0.0, 0.0]
        q_guess: [0.3, -0.6, 0.3]
      - base: [0.8, 0.0, 0.0]
        links: [0.3, 0.3, 0.3]
        grasp: [0.1, 0.0, 3.141592653589793]
        q_guess: [2.8, 0.6, -0.3]
    """
)


def _check(tmp_path, capsys, raw, status: int = 0) -> str:
    """``vd-env check`` on ``raw``: its output, after asserting its exit status (1: a check failed)."""
    config = tmp_path / "case.yaml"
    config.write_text(yaml.safe_dump(raw))
    assert main(["check", str(config)]) == status
    return capsys.readouterr().out


def test_check_counts_a_rounding_residual_as_reached(tmp_path, capsys):
    """A target at arm 1's full stretch: the least-squares search ends 1e-6 m away, which the
    old check reported as 'CANNOT reach its grasp (residual 1.01e-06)'."""
    raw = yaml.safe_load(TWO_ARMS)
    raw["task_point"]["target"] = [-0.2, 0.0, 0.0]
    out = _check(tmp_path, capsys, raw)
    assert out.count("target reachable") == 2 and "CANNOT" not in out


def test_check_is_not_fooled_by_a_stretched_start(tmp_path, capsys):
    """Arm 0 starts straight and the target pulls its grasp straight back towards the base:
    the Jacobian has no radial row there, so a search from q0 alone never moves (the old
    check: '0.15 m short'); the target is reachable, and the singular start is reported."""
    from vd_env.kinematics import ik_batch
    from vd_env.scenario import load_scenario

    raw = yaml.safe_load(TWO_ARMS)
    raw["arms"][0] = {"base": [-1.0, 0.0, 0.0], "links": [0.3, 0.3, 0.3], "q0": [0.0, 0.0, 0.0]}
    raw["task_point"]["target"] = [-0.15, 0.0, 0.0]
    out = _check(tmp_path, capsys, raw)
    line = next(row for row in out.splitlines() if "arm_0:" in row)
    assert "target reachable" in line and "starts at a singular posture" in line
    sc = load_scenario(tmp_path / "case.yaml")
    arm = sc.arms[0]
    want = np.array([-0.25, 0.0, 0.0])  # the grasp at the target
    _, residual = ik_batch(arm, want[None], np.array([[0.5, -1.0, 0.5]]))
    assert residual[0] < 1e-9  # really reachable


def test_check_reports_a_relative_arm_that_cannot_follow_its_motion(tmp_path, capsys):
    """Fig. 6(c) with arm 2's motion ending 1.7 m along the top face: the chain opens by 4 cm
    in the run; the old check said nothing about relative arms."""
    from vd_env.resources import config_path

    raw = yaml.safe_load(config_path("paper_fig6c").read_text())
    raw["arms"][2]["relative_motion"]["end"] = [1.6, 0.1, 4.18879020478639]
    out = _check(tmp_path, capsys, raw, status=1)
    line = next(row for row in out.splitlines() if "arm_2:" in row)
    assert "CANNOT follow its relative motion at the start pose (short by 0.171)" in line
    assert "the closed chain OPENS by 0.04" in out
    good = _check(tmp_path, capsys, yaml.safe_load(config_path("paper_fig6c").read_text()))
    assert "arm_2: relative" in good and "follows its relative motion at the start pose and at the target" in good
    assert "the closed chain holds" in good and "singular" not in good


def _mid_path_singular() -> dict:
    """A random valid team (``random_scenario``) whose relative arm passes a singular posture
    mid-path (sigma_min 4e-5 at t = 0.35 s): reachable at both ends of the carry, yet its plan
    opens the closed chain by 2.2 mm. The old check said every arm was fine and plan exited 0."""
    from pathlib import Path

    return yaml.safe_load((Path(__file__).parent / "data" / "mid_path_singular.yaml").read_text())


def test_check_follows_the_plan_through_a_mid_path_singularity(tmp_path, capsys):
    out = _check(tmp_path, capsys, _mid_path_singular(), status=1)
    line = next(row for row in out.splitlines() if "arm_3:" in row)
    assert "follows its relative motion at the start pose and at the target" in line  # both ends are fine...
    assert "passes a singular posture along the plan" in line  # ... the middle is not
    assert "the closed chain OPENS by" in out and "tolerance 1e-06 m" in out


def test_plan_that_opens_its_chain_exits_non_zero(tmp_path):
    config = tmp_path / "case.yaml"
    config.write_text(yaml.safe_dump(_mid_path_singular()))
    result = run("plan", str(config), "--out", str(tmp_path / "x.npz"))
    assert result.returncode == 1, result.stderr
    assert "vd-env: plan failed: the closed chain opened by" in result.stderr
    assert "arm_3's sigma_min fell to" in result.stderr and "Traceback" not in result.stderr
    assert (tmp_path / "x.npz").is_file()  # the run is still written, to look at


def test_bench_quick_writes_json_and_table(tmp_path):
    out = tmp_path / "bench.json"
    result = run("bench", "--quick", "--suite", "planner,env", "--out", str(out))
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert {r["copies"] for r in data["env"]} == {1, 64, 1024}
    assert all(r["env_steps_per_s"] > 0 for r in data["env"])
    assert {r["batch"] for r in data["paper_3x4"]} == {1, 64, 1024}
    assert {r["arms"] for r in data["arms"]} == {2, 3, 6, 12}
    assert all(r["steps_per_s_1_per_call"] > 0 for r in data["paper_3x4"])
    assert {r["dt"] for r in data["accuracy"]} == {0.05, 0.01}
    assert all(r["worst_constraint_error"] <= 1e-6 for r in data["accuracy"])
    table = (tmp_path / "bench.md").read_text()
    assert table.startswith("| batch |") and "| interface | copies | env-steps/s |" in table


def test_bench_rejects_unknown_suite(tmp_path):
    result = run("bench", "--quick", "--suite", "planner,gpu", "--out", str(tmp_path / "b.json"))
    assert result.returncode != 0
    assert "gpu" in result.stderr and "Traceback" not in result.stderr
