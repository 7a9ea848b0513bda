"""Scenario YAML: the paper's configs resolve correctly, and every bad input is refused by name."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml

from vd_env import ConfigError, load_scenario, scenario_from_dict, solve_initial_joints
from vd_env.geometry import grasp_to_world
from vd_env.kinematics import forward_kinematics
from vd_env.resources import CONFIG_DIR
from vd_env.scenario import check_posture


@pytest.fixture
def fig6c_raw():
    return yaml.safe_load((CONFIG_DIR / "paper_fig6c.yaml").read_text())


def with_value(raw, path, value):
    """A deep copy of ``raw`` with the entry at ``path`` (keys and indices) set to ``value``."""
    raw = copy.deepcopy(raw)
    node = raw
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return raw


def refuse(raw, *fragments):
    with pytest.raises(ConfigError) as info:
        scenario_from_dict(raw, source="case.yaml")
    message = str(info.value)
    assert message.startswith("case.yaml: ")
    for fragment in fragments:
        assert fragment in message, message
    return message


# ----------------------------------------------------------------------------- resolution
def test_paper_configs_put_every_arm_on_its_grasp(paper):
    for sc in paper.values():
        assert sc.n_arms == 3 and sc.target == pytest.approx((0.2, 0.25, math.pi / 6))
        for arm in sc.arms:
            end = forward_kinematics(arm.base, arm.links, np.array(arm.q0))
            want = grasp_to_world(arm.grasp, sc.task_pose)
            assert np.allclose(end[:2], want[:2], atol=1e-12)
            assert math.isclose(math.remainder(end[2] - want[2], 2 * math.pi), 0.0, abs_tol=1e-12)


def test_ik_returns_the_posture_nearest_the_guess(paper):
    """Scan the one-dimensional self-motion manifold of each 4-link arm analytically."""
    L = 0.4
    raw = yaml.safe_load((CONFIG_DIR / "paper_fig5.yaml").read_text())
    for arm, raw_arm in zip(paper["fig5"].arms, raw["arms"], strict=True):
        guess = np.array(raw_arm["q_guess"], dtype=float)
        target = grasp_to_world(arm.grasp, (0, 0, 0))
        best = np.inf
        for q1 in np.linspace(-np.pi, np.pi, 20001):
            j1 = np.array(arm.base[:2]) + L * np.array([np.cos(q1), np.sin(q1)])
            wrist = target[:2] - L * np.array([np.cos(target[2]), np.sin(target[2])])
            d = wrist - j1
            r = np.hypot(*d)
            if r > 2 * L:
                continue
            for sign in (1, -1):
                q3 = sign * np.arccos(np.clip((r * r - 2 * L * L) / (2 * L * L), -1, 1))
                th2 = np.arctan2(d[1], d[0]) - np.arctan2(np.sin(q3), 1 + np.cos(q3))
                q = np.array([q1, th2 - q1, q3, target[2] - th2 - q3])
                q = guess + np.angle(np.exp(1j * (q - guess)))
                best = min(best, np.linalg.norm(q - guess))
        assert np.linalg.norm(np.array(arm.q0) - guess) <= best + 1e-3


def test_fixed_joints_keep_their_configured_angle(paper):
    """Fig. 6(a): the IK solves the free joints only; a locked joint stays at its q_guess
    (the old IK moved arm 0's joint 0 to 2.229 rad and locked it there, out of reach)."""
    raw = yaml.safe_load((CONFIG_DIR / "paper_fig6a.yaml").read_text())
    for arm, raw_arm in zip(paper["fig6a"].arms, raw["arms"], strict=True):
        for j in arm.fixed_joints:
            assert arm.q0[j] == raw_arm["q_guess"][j]
    assert paper["fig6a"].arms[0].fixed_joints == (0,) and paper["fig6a"].arms[0].q0[0] == 1.2


def test_unreachable_with_a_fixed_joint_names_it(fig6c_raw):
    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][0]["fixed_joints"] = [0]
    raw["arms"][0]["q_guess"][0] = -1.5  # pointing the first link away from the object
    refuse(raw, "arms[0] (arm_0).grasp", "unreachable", "q_guess of the fixed joints [0]")


def test_q0_reads_the_grasp_off_the_posture(paper):
    raw = yaml.safe_load((CONFIG_DIR / "paper_fig5.yaml").read_text())
    for raw_arm, arm in zip(raw["arms"], paper["fig5"].arms, strict=True):
        del raw_arm["grasp"], raw_arm["q_guess"]
        raw_arm["q0"] = list(arm.q0)
    sc = scenario_from_dict(raw)
    for a, b in zip(sc.arms, paper["fig5"].arms, strict=True):
        assert np.allclose(a.grasp[:2], b.grasp[:2], atol=1e-12)
        assert math.isclose(math.remainder(a.grasp[2] - b.grasp[2], 2 * math.pi), 0, abs_tol=1e-12)


def test_defaults_and_pi_expressions(fig6c_raw):
    raw = copy.deepcopy(fig6c_raw)
    for arm in raw["arms"]:
        del arm["K"], arm["B"]
    del raw["task_point"]["inertia"]
    raw["task_point"]["target"] = [0.2, 0.25, "pi/6"]
    raw["arms"][2].pop("grasp")  # a relative arm's grasp defaults to relative_motion.start
    sc = scenario_from_dict(raw)
    assert sc.inertia == (50.0, 50.0, 50.0)
    assert all(a.K == (100.0,) * 3 and a.B == (10.0,) * 4 for a in sc.arms)
    assert sc.target[2] == pytest.approx(math.pi / 6, abs=1e-15)
    assert sc.arms[2].grasp == pytest.approx(sc.arms[2].relative_motion.start)


def test_solve_initial_joints_moves_the_team_with_the_object(paper):
    sc = paper["fig5"]
    pose = (0.05, -0.03, 0.2)
    q = solve_initial_joints(sc, pose)
    assert check_posture(sc, q, pose) < 1e-10


# ----------------------------------------------------------------------------- refusals
def test_relative_arm_not_at_start(fig6c_raw):
    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][2]["relative_motion"]["start"] = [-0.05, 0.1, 4.18879020478639]
    refuse(raw, "arms[2] (arm_2).relative_motion.start", "initial end point", "off by 0.05 m")


def test_relative_arm_from_q0_not_at_start(paper, fig6c_raw):
    raw = copy.deepcopy(fig6c_raw)
    arm = raw["arms"][2]
    del arm["grasp"], arm["q_guess"]
    arm["q0"] = [v + 0.05 for v in paper["fig6c"].arms[2].q0]
    refuse(raw, "arms[2] (arm_2).relative_motion.start", "not at start")


def test_unreachable_grasp(fig6c_raw):
    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][0]["base"] = [-3.0, -0.4, 0.0]
    refuse(raw, "arms[0] (arm_0).grasp", "unreachable", "beyond the arm's reach")


@pytest.mark.parametrize(
    "index,why",
    [
        (4, "out of range"),
        (-1, "out of range"),
        (1.5, "must be a whole number, got 1.5"),
        ("a", "must be a whole number, got str 'a'"),
    ],
)
def test_fixed_joint_index(fig6c_raw, index, why):
    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][1]["fixed_joints"] = [index]
    refuse(raw, "arms[1] (arm_1).fixed_joints[0]", why)


def test_too_many_fixed_joints(fig6c_raw):
    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][0]["fixed_joints"] = [0, 1]
    refuse(raw, "arms[0] (arm_0).fixed_joints", "needs at least 3 free joints")


@pytest.mark.parametrize(
    "path,value,fragment",
    [
        (("arms", 0, "K"), [100, 100], "arms[0] (arm_0).K: must have 3 entries, got 2"),
        (("arms", 1, "B"), [10, 10, 10], "arms[1] (arm_1).B: must have 4 entries, got 3"),
        (("arms", 0, "base"), [0.0, 0.0], "arms[0] (arm_0).base: must have 3 entries"),
        (("arms", 0, "q_guess"), [1.0], "arms[0] (arm_0).q_guess: must have 4 entries"),
        (("arms", 0, "grasp"), [0.1, 0.0], "arms[0] (arm_0).grasp: must have 3 entries"),
        (("task_point", "target"), [0.2, 0.25], "task_point.target: must have 3 entries"),
        (("task_point", "inertia"), [50, 50, 50, 50], "task_point.inertia: must have 3 entries"),
        (("arms", 2, "relative_motion", "end"), [0.1, 0.1], "arms[2] (arm_2).relative_motion.end: must have 3 entries"),
    ],
)
def test_wrong_vector_lengths(fig6c_raw, path, value, fragment):
    refuse(with_value(fig6c_raw, path, value), fragment)


@pytest.mark.parametrize(
    "path,value,fragment",
    [
        (("arms", 0, "K"), [100, 0, 100], "arms[0] (arm_0).K[1]: must be positive"),
        (("arms", 1, "B"), [10, 10, -1, 10], "arms[1] (arm_1).B[2]: must be positive"),
        (("task_point", "inertia"), [50, 50, 0], "task_point.inertia[2]: must be positive"),
        (("arms", 0, "links"), [0.4, 0.0, 0.4, 0.4], "arms[0] (arm_0).links[1]: must be positive"),
        (("dt",), 0, "dt: must be positive"),
        (("duration",), -1, "duration: must be positive"),
        (("arms", 2, "relative_motion", "duration"), 0, "arms[2] (arm_2).relative_motion.duration: must be positive"),
    ],
)
def test_non_positive_gains_inertia_and_times(fig6c_raw, path, value, fragment):
    refuse(with_value(fig6c_raw, path, value), fragment)


@pytest.mark.parametrize(
    "where,fragment",
    [
        ((), "top level: unknown key(s) gravity"),
        (("task_point",), "task_point: unknown key(s) gravity"),
        (("arms", 1), "arms[1] (arm_1): unknown key(s) gravity"),
        (("arms", 2, "relative_motion"), "arms[2] (arm_2).relative_motion: unknown key(s) gravity"),
        (("object",), "object: unknown key(s) gravity"),
    ],
)
def test_unknown_keys(fig6c_raw, where, fragment):
    refuse(with_value(fig6c_raw, (*where, "gravity"), 9.81), fragment, "allowed:")


def test_other_refusals(fig6c_raw):
    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][0]["contact"] = "glue"
    refuse(raw, "arms[0] (arm_0).contact", "rigid, point, relative", "'glue'")

    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][0]["relative_motion"] = raw["arms"][2]["relative_motion"]
    refuse(raw, "arms[0] (arm_0).relative_motion", "only allowed with contact: relative")

    raw = copy.deepcopy(fig6c_raw)
    del raw["arms"][2]["relative_motion"]
    refuse(raw, "arms[2] (arm_2).relative_motion: is required")

    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][0]["q0"] = [0, 0, 0, 0]
    refuse(raw, "arms[0] (arm_0): give either grasp (with q_guess) or q0, not both")

    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][1]["name"] = "arm_0"
    refuse(raw, "arms: arm names must be unique; repeated: arm_0")

    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][0]["K"] = [100, "lots", 100]
    refuse(raw, "arms[0] (arm_0).K[1]: must be a number or an expression of pi")

    raw = copy.deepcopy(fig6c_raw)
    raw["arms"][2]["relative_motion"]["profile"] = "smooth"
    refuse(raw, "arms[2] (arm_2).relative_motion.profile: must be one of bang-bang, quintic")

    raw = copy.deepcopy(fig6c_raw)
    del raw["task_point"]["target"]
    refuse(raw, "task_point.target: is required")

    raw = copy.deepcopy(fig6c_raw)
    for arm in raw["arms"][:2]:
        arm["contact"] = "relative"
        arm["relative_motion"] = {"start": arm["grasp"], "end": arm["grasp"]}
    refuse(raw, "at least one arm must hold the object")


def test_file_errors(tmp_path):
    with pytest.raises(ConfigError, match="cannot read the file"):
        load_scenario(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("arms: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_scenario(bad)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match="empty"):
        load_scenario(empty)


# ----------------------------------------------------------------------------- cannot run
@pytest.mark.parametrize(
    "path,value,fragments",
    [
        (
            ("dt",),
            0.5,
            [
                "dt: 0.5 s is beyond RK4's stability limit of 0.1 s",
                "stabilisation.kp = 400",
                "set dt <= 0.1 or lower those gains",
            ],
        ),
        (
            ("stabilisation",),
            {"kp": 1e12},
            ["dt: 0.01 s is beyond RK4's stability limit of 2e-06 s", "stabilisation.kp = 1e+12"],
        ),
        (
            ("arms", 0, "K"),
            [1e300, 100, 100],
            [
                "dt: 0.01 s is beyond RK4's stability limit",
                "the holding arms' K[0] (sum 1e+300) over task_point.inertia[0] = 50",
            ],
        ),
        (
            ("arms", 1, "B"),
            [10, 10, 1e4, 10],
            ["beyond RK4's stability limit of 0.0002 s", "arms[1] (arm_1).B = 10000"],
        ),
        (("task_point", "target"), [1e300, 0.0, 0.0], ["task_point.target[0]: must be at most 1000 in magnitude"]),
        (
            ("task_point", "target"),
            [50.0, 0.0, 0.0],
            [
                "task_point.target: puts arms[0] (arm_0)'s grasp 50.7 m from its base",
                "beyond its reach of 1.6 m; bring the target within reach",
            ],
        ),
        (("task_point", "target"), [1000.0, 0.0, 0.0], ["task_point.target: puts arms[0] (arm_0)'s grasp 1001 m"]),
        (
            ("arms", 2, "relative_motion", "end"),
            [3.0, 0.1, 4.18879020478639],
            ["task_point.target: puts arms[2] (arm_2)'s final pose", "beyond its reach of 1.6 m"],
        ),
    ],
)
def test_refuses_what_would_diverge(fig6c_raw, path, value, fragments):
    """Each of these loaded, then went NaN within a few steps and ended in 'SVD did not converge'."""
    refuse(with_value(fig6c_raw, path, value), *fragments)


def test_the_stable_range_admits_the_shipped_settings(paper):
    from vd_env.scenario import stable_dt

    for sc in paper.values():
        assert stable_dt(sc) == pytest.approx(0.1)  # 2 / 20 1/s: the Baumgarte terms set it
        assert sc.dt <= stable_dt(sc)


def test_task_planner_dt_beyond_the_limit_is_refused():
    from vd_env.tasks import make_task

    with pytest.raises(ConfigError, match=r"timing.planner_dt: 0.2 s is beyond RK4's stability limit of 0.1 s"):
        make_task("Carry", control_period=0.2, planner_dt=0.2)
