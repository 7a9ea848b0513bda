"""``inertia: auto``: near-critical damping per task direction, and Fig. 6(b) settles."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from vd_env.planner.rollout import simulate
from vd_env.resources import CONFIG_DIR
from vd_env.scenario import ConfigError, scenario_from_dict
from vd_env.scenario.tuning import MIN_DAMPING_RATIO, damping_ratios, tune_inertia
from vd_env.tasks import make_task


def _auto(case: str):
    raw = yaml.safe_load((CONFIG_DIR / f"{case}.yaml").read_text())
    raw["task_point"]["inertia"] = "auto"
    return scenario_from_dict(raw, source=f"{case} (auto)")


@pytest.mark.parametrize("case", ["paper_fig5", "paper_fig6b", "paper_fig6c"])
def test_auto_inertia_damps_every_direction_near_critically(case, paper):
    sc = _auto(case)
    assert sc.inertia_auto and all(v > 0 for v in sc.inertia)
    zeta = damping_ratios(sc)
    assert np.all(zeta >= MIN_DAMPING_RATIO - 1e-9) and np.all(zeta <= 1.0 + 1e-9)
    # the paper's 50 kg m^2 leaves Fig. 6(b)'s orientation almost undamped
    assert damping_ratios(paper[case.removeprefix("paper_")])[2] < (0.1 if case == "paper_fig6b" else 1.0)


def test_fig6b_settles_with_auto_inertia_and_contact_springs():
    traj = simulate(_auto("paper_fig6b"), duration=10.0, law="contact-spring")
    err = traj.pose_error[-1]
    assert np.hypot(err[0], err[1]) < 0.01 and abs(err[2]) < 0.03
    assert np.max(np.diff(traj.energy)) <= 1e-9 * traj.energy[0]  # energy never rises
    assert np.max(traj.constraint_error) < 1e-5


def test_fig6b_with_the_papers_inertia_does_not_settle(paper):
    traj = simulate(paper["fig6b"], duration=10.0, law="contact-spring")
    assert abs(traj.pose_error[-1, 2]) > 0.1  # the slow orientation mode the tuning removes


def test_tuning_raises_damping_only_when_the_floor_is_not_enough():
    tuned = _auto("paper_fig6b")
    assert tuned.arms[0].B[0] > 10.0  # y needed more damping than the arms had
    assert _auto("paper_fig5").arms[0].B == (10.0,) * 4


def test_inertia_override_on_a_task():
    spec = make_task("CarryPointContact", inertia="auto")
    assert spec.scenario.inertia_auto and spec.scenario.inertia[2] < 1.0
    assert make_task("CarryPointContact", inertia=[1, 2, 3]).scenario.inertia == (1.0, 2.0, 3.0)
    for bad in ("heavy", [1, 2]):
        with pytest.raises(ConfigError, match="inertia: must be 'auto' or three positive numbers"):
            make_task("Carry", inertia=bad)
    with pytest.raises(ConfigError, match=r"inertia\[1\]: must be at least 1e-06, got -2"):
        make_task("Carry", inertia=[1, -2, 3])


def test_an_undriven_direction_is_refused():
    raw = yaml.safe_load((CONFIG_DIR / "paper_fig6b.yaml").read_text())
    raw["task_point"]["inertia"] = "auto"
    raw["arms"] = raw["arms"][:1]  # one point contact cannot turn the object
    with pytest.raises(ConfigError, match="task_point.inertia: auto"):
        scenario_from_dict(raw, source="one-arm")
    with pytest.raises(ValueError, match="cannot drive every task direction"):
        tune_inertia(scenario_from_dict({**raw, "task_point": {**raw["task_point"], "inertia": [50, 50, 50]}}))
