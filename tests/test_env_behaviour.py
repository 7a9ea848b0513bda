"""What the environment does: actions (checking, clipping, ignored entries, modes), the
planner underneath, joint failure, success / termination / truncation, reward and overrides."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest

import vd_env  # noqa: F401  (registers the ids)
from vd_env import multi_arm_v0
from vd_env.env.core import observation_layout
from vd_env.env.registration import env_id
from vd_env.planner import Planner
from vd_env.worlds.virtual import substeps_for


def _blocks(M: int) -> dict[str, slice]:
    out, start = {}, 0
    for name, size, _ in observation_layout(M):
        out[name] = slice(start, start + size)
        start += size
    return out


def _zeros(env) -> dict:
    return {a: np.zeros(env.core.max_joints, np.float32) for a in env.agents}


def _stack(env, actions: dict) -> np.ndarray:
    return np.stack([actions[a] for a in env.possible_agents])


def _same_obs(o1: dict, o2: dict) -> bool:
    return o1.keys() == o2.keys() and all(np.array_equal(o1[a], o2[a]) for a in o1)


def _errors(info: dict, task) -> float:
    r = task.reward
    return info["position_error"] / r.position_scale + info["orientation_error"] / r.orientation_scale


# ----------------------------------------------------------------------------- invalid actions
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_naming_the_agent_parallel(bad):
    env = multi_arm_v0.parallel_env(task="CarryFourArm", max_cycles=10)
    env.reset(seed=0)
    for k, agent in enumerate(env.possible_agents):
        actions = _zeros(env)
        actions[agent][k % 3] = bad
        with pytest.raises(ValueError, match=agent):
            env.step(actions)
        assert env.core.steps[0] == 0 and env.agents == env.possible_agents  # nothing was stepped
    env.step(_zeros(env))  # the env is still usable
    assert env.core.steps[0] == 1
    env.close()


def test_non_finite_action_raises_gym_and_vector():
    env = gymnasium.make(env_id("Carry"), max_cycles=10)
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, np.float32)
    a[5] = np.nan  # arm_1 (M = 4), joint 1
    with pytest.raises(ValueError, match=r"(?=.*arm_1)(?=.*not finite)"):
        env.step(a)
    env.close()
    vec = gymnasium.make_vec(env_id("Carry"), num_envs=3, vectorization_mode="vector_entry_point")
    vec.reset(seed=0)
    a = np.zeros(vec.action_space.shape, np.float32)
    a[2, 9] = np.inf  # copy 2, arm_2, joint 1
    with pytest.raises(ValueError, match=r"(?=.*arm_2)(?=.*copy 2)(?=.*not finite)"):
        vec.step(a)
    assert (vec.unwrapped.core.steps == 0).all()
    vec.close()


def test_wrong_action_shape_or_agents_raise():
    env = multi_arm_v0.parallel_env(task="Carry", max_cycles=10)
    env.reset(seed=0)
    bad = _zeros(env)
    bad["arm_1"] = np.zeros(3)
    with pytest.raises(ValueError, match="arm_1"):
        env.step(bad)
    missing = _zeros(env)
    del missing["arm_2"]
    with pytest.raises(KeyError, match="arm_2"):
        env.step(missing)
    extra = {**_zeros(env), "arm_9": np.zeros(4)}
    with pytest.raises(KeyError, match="arm_9"):
        env.step(extra)
    gym_env = gymnasium.make(env_id("Carry"))
    gym_env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        gym_env.step(np.zeros(5))
    gym_env.close()
    env.close()


def test_step_after_episode_end_raises():
    env = multi_arm_v0.parallel_env(task="Carry", max_cycles=2)
    env.reset(seed=0)
    env.step(_zeros(env))
    env.step(_zeros(env))
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.close()


# ----------------------------------------------------------------------------- clipping / ignored entries
def test_out_of_range_actions_are_clipped_and_counted():
    env = multi_arm_v0.parallel_env(task="Carry", max_cycles=10)
    ref = multi_arm_v0.parallel_env(task="Carry", max_cycles=10)
    env.reset(seed=4)
    ref.reset(seed=4)
    big = {"arm_0": np.array([2.0, -3.0, 0.5, 1.0]), "arm_1": np.array([0.0, 0.0, 0.0, -1.0 - 1e-6]),
           "arm_2": np.array([1.0, -1.0, 0.0, 0.0])}  # exactly +-1 is in range
    clipped = {a: np.clip(v, -1, 1) for a, v in big.items()}
    for _ in range(3):
        obs, rew, *_, infos = env.step(big)
        obs_ref, rew_ref, *_, infos_ref = ref.step(clipped)
        assert _same_obs(obs, obs_ref)
        assert rew == rew_ref  # the effort penalty uses the clipped action
        assert [infos[a]["clipped"] for a in env.possible_agents] == [2, 1, 0]
        assert [infos_ref[a]["clipped"] for a in env.possible_agents] == [0, 0, 0]
    assert env.core.clipped_total[0].tolist() == [6, 3, 0]
    env.close()
    ref.close()
    # the gym view sums the team's clipped entries, the vector env per copy
    gym_env = gymnasium.make(env_id("Carry"), max_cycles=10)
    gym_env.reset(seed=4)
    *_, info = gym_env.step(np.concatenate([big[a] for a in ("arm_0", "arm_1", "arm_2")]).astype(np.float32))
    assert info["clipped"] == 3
    gym_env.close()
    vec = gymnasium.make_vec(env_id("Carry"), num_envs=2, vectorization_mode="vector_entry_point", max_cycles=10)
    vec.reset(seed=4)
    a = np.zeros(vec.action_space.shape, np.float32)
    a[1, [0, 3, 7]] = [5.0, -5.0, 1.5]
    *_, info = vec.step(a)
    assert info["clipped"].tolist() == [0, 3]
    vec.close()


def test_padding_entries_are_ignored():
    """CarryFourArm: arms of 4, 3, 5 and 4 joints, M = 5; entries past an arm's joints do nothing."""
    env = multi_arm_v0.parallel_env(task="CarryFourArm", max_cycles=10)
    ref = multi_arm_v0.parallel_env(task="CarryFourArm", max_cycles=10)
    M = env.core.max_joints
    n_joints = [arm.n_joints for arm in env.task.scenario.arms]
    assert M == 5 and sorted(set(n_joints)) == [3, 4, 5]
    b = _blocks(M)
    obs, _ = env.reset(seed=2)
    ref.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        base = {a: rng.uniform(-0.5, 0.5, M) for a in env.agents}
        huge = {a: v.copy() for a, v in base.items()}
        for a, m in zip(env.possible_agents, n_joints, strict=True):
            huge[a][m:] = 1e6
        obs, rew, *_, infos = env.step(huge)
        obs_ref, rew_ref, *_, _ = ref.step({a: np.where(np.arange(M) < m, v, 0.0)
                                            for (a, v), m in zip(base.items(), n_joints, strict=True)})
        assert _same_obs(obs, obs_ref) and rew == rew_ref
        assert all(infos[a]["clipped"] == 0 for a in env.possible_agents)
        for a, m in zip(env.possible_agents, n_joints, strict=True):
            for block in ("sin_q", "cos_q", "qd", "active", "tau"):
                assert np.all(obs[a][b[block]][m:] == 0), (a, block)
            assert np.all(obs[a][b["active"]][:m] == 1)
    env.close()
    ref.close()


def test_locked_joint_actions_are_ignored():
    env = multi_arm_v0.parallel_env(task="CarryLockedJoint", max_cycles=10)
    ref = multi_arm_v0.parallel_env(task="CarryLockedJoint", max_cycles=10)
    M = env.core.max_joints
    b = _blocks(M)
    obs, _ = env.reset(seed=8)
    ref.reset(seed=8)
    locked = [(i, a, j) for i, a in enumerate(env.possible_agents) for j in np.flatnonzero(obs[a][b["active"]] == 0)]
    assert len(locked) == 1  # paper_fig5: 4 joints per arm, one locked
    i, agent, j = locked[0]
    q_locked = env.core.snap.q[0, i, j]
    for _ in range(5):
        acts = _zeros(env)
        acts[agent][j] = 1e6
        obs, rew, *_, infos = env.step(acts)
        obs_ref, rew_ref, *_ = ref.step(_zeros(ref))
        assert _same_obs(obs, obs_ref) and rew == rew_ref
        assert infos[agent]["clipped"] == 0
        assert env.core.snap.q[0, i, j] == q_locked and env.core.snap.qd[0, i, j] == 0.0
        assert obs[agent][b["tau"]][j] == 0.0
    env.close()
    ref.close()


# ----------------------------------------------------------------------------- the planner underneath
def _planner_for(env):
    task = env.task
    ep = env.core.episodes[0]
    planner = Planner(task.scenario, law=task.law, dt=task.timing.planner_dt)
    state = planner.initial_state(1, task_pose=ep.task_pose, target=ep.target, q=ep.q)
    state.active[:] = ep.active
    return planner, state, substeps_for(task.timing.control_period, task.timing.planner_dt)


@pytest.mark.parametrize("task", ["Carry", "CarryLockedJoint", "CarrySlide"])
def test_residual_zero_action_reproduces_the_planner(task):
    env = multi_arm_v0.parallel_env(task=task)
    env.reset(seed=21)
    planner, state, substeps = _planner_for(env)
    assert np.array_equal(env.core.snap.task_pose, state.task_pose)
    assert np.array_equal(env.core.snap.q, state.q)
    b = _blocks(env.core.max_joints)
    steps = 0
    while env.agents:
        obs, *_ = env.step(_zeros(env))
        planner.step(state, substeps)
        steps += 1
        assert np.array_equal(env.core.snap.task_pose, state.task_pose), f"step {steps}"
        assert np.array_equal(env.core.snap.q, state.q) and np.array_equal(env.core.snap.qd, state.qd)
        assert env.core.snap.t[0] == pytest.approx(steps * env.task.timing.control_period, abs=1e-9)
        # and the observation's pose error is that of the planner's state (float32)
        err = (state.target - state.task_pose)[0]
        expected = np.array([err[0] / 0.2, err[1] / 0.2, math.remainder(err[2], 2 * math.pi) / math.pi], np.float32)
        np.testing.assert_allclose(obs["arm_0"][b["pose_error"]], expected, atol=1e-6)
        # tau in the observation is the planner's own tau^i at this state
        sense = planner.sense(state)
        np.testing.assert_allclose(obs["arm_1"][b["tau"]], (sense.tau[0, 1] / env.task.action.absolute_scale)
                                   .astype(np.float32), rtol=1e-6, atol=1e-7)
    assert steps > 20


def test_absolute_mode_torque_is_the_scaled_action_alone():
    env = multi_arm_v0.parallel_env(task="CarryLockedJoint", action_mode="absolute", max_cycles=30)
    env.reset(seed=3)
    planner, state, substeps = _planner_for(env)
    scale = env.task.action.absolute_scale
    active = env.core.snap.active[0]
    rng = np.random.default_rng(5)
    while env.agents:
        a = rng.uniform(-0.1, 0.1, (env.core.n_agents, env.core.max_joints))
        env.step(dict(zip(env.agents, a, strict=True)))
        planner.step(state, substeps, torque_extra=(scale * a * active)[None], planner_torque=False)
        assert np.array_equal(env.core.snap.task_pose, state.task_pose)
        assert np.array_equal(env.core.snap.q, state.q)


def test_absolute_mode_zero_action_does_not_carry_the_object():
    """Without tau^i nothing drives the object: from rest it stays put, the arms just damp."""
    env = multi_arm_v0.parallel_env(task="Carry", action_mode="absolute", max_cycles=40)
    residual = multi_arm_v0.parallel_env(task="Carry", max_cycles=40)
    _, info0 = env.reset(seed=0)
    _, rinfo0 = residual.reset(seed=0)
    pose0 = env.core.snap.task_pose[0].copy()
    e0 = info0["arm_0"]["position_error"]
    assert e0 > 0.05
    while env.agents:
        _, rew, _, _, info = env.step(_zeros(env))
        _, _, _, _, rinfo = residual.step(_zeros(residual))
        assert abs(rew["arm_0"]) < 1e-9  # no progress, no effort
    assert np.abs(env.core.snap.task_pose[0] - pose0).max() < 1e-9
    assert np.abs(env.core.snap.qd).max() < 1e-9
    assert info["arm_0"]["position_error"] == pytest.approx(e0, abs=1e-9)
    assert not info["arm_0"]["success"]
    # while the residual-mode expert (the same zero action) gets well on the way
    assert rinfo["arm_0"]["position_error"] < 0.5 * rinfo0["arm_0"]["position_error"]


def test_bad_action_mode_raises():
    with pytest.raises(ValueError, match="action_mode"):
        multi_arm_v0.parallel_env(task="Carry", action_mode="torque")


# ----------------------------------------------------------------------------- joint failure
@pytest.mark.parametrize("seed", [0, 5])
def test_joint_failure_locks_the_joint(seed):
    env = multi_arm_v0.parallel_env(task="CarryJointFailure")
    env.reset(seed=seed)
    ep = env.core.episodes[0]
    k_fail = ep.failure_step
    i, j = ep.failure_joint
    agent = env.possible_agents[i]
    assert 0 < k_fail < env.task.timing.max_cycles and ep.active[i, j] == 1
    b = _blocks(env.core.max_joints)
    rng = np.random.default_rng(seed)
    q_history, step = [env.core.snap.q[0, i, j]], 0
    while env.agents:
        obs, _, _, _, infos = env.step({a: rng.uniform(-0.3, 0.3, env.core.max_joints) for a in env.agents})
        step += 1
        q_history.append(env.core.snap.q[0, i, j])
        assert all(infos[a]["joint_failed"] == (step >= k_fail) for a in env.possible_agents)
        if step >= k_fail:
            assert env.core.snap.qd[0, i, j] == 0.0
            assert obs[agent][b["qd"]][j] == 0.0 and obs[agent][b["active"]][j] == 0.0
            assert q_history[-1] == q_history[k_fail]
        else:
            assert obs[agent][b["active"]][j] == 1.0
    assert step > k_fail + 5
    assert len(set(q_history[: k_fail + 1])) > k_fail // 2  # it was moving before


# ----------------------------------------------------------------------------- success / termination / truncation
def test_expert_episode_terminates_with_success():
    env = multi_arm_v0.parallel_env(task="Carry")
    _, infos = env.reset(seed=1)
    task = env.task
    e_prev = _errors(infos["arm_0"], task)
    assert infos["arm_0"]["time_to_target"] == np.inf and not infos["arm_0"]["success"]
    step = 0
    while env.agents:
        _, rew, term, trunc, infos = env.step(_zeros(env))
        step += 1
        e = _errors(infos["arm_0"], task)
        if env.agents:
            assert not any(term.values()) and not any(trunc.values())
            assert infos["arm_0"]["time_to_target"] == np.inf
        e_last, e_prev = e_prev, e
    info = infos["arm_0"]
    assert all(term.values()) and not any(trunc.values())
    assert step < task.timing.max_cycles
    assert info["success"] and not info["failed"] and info["steps"] == step
    assert info["position_error"] < task.success.position_tolerance
    assert info["orientation_error"] < task.success.orientation_tolerance
    hold = max(1, round(task.success.hold_time / task.timing.control_period))
    assert info["time_to_target"] == pytest.approx((step - hold + 1) * task.timing.control_period)
    # the success step pays the bonus on top of the progress (zero action: no effort)
    assert rew["arm_0"] == pytest.approx(task.reward.progress * (e_last - e) + task.reward.success_bonus, abs=1e-9)
    assert all(info == infos[a] for a in env.possible_agents)
    env.close()


def test_truncation_at_max_cycles_exactly():
    env = multi_arm_v0.parallel_env(task="Carry", max_cycles=5)
    assert env.max_cycles == 5
    env.reset(seed=0)
    for k in range(1, 6):
        _, _, term, trunc, infos = env.step(_zeros(env))
        assert not any(term.values())
        assert all(trunc.values()) == (k == 5) and any(trunc.values()) == (k == 5)
    assert env.agents == [] and infos["arm_0"]["steps"] == 5 and not infos["arm_0"]["success"]
    env.close()
    gym_env = gymnasium.make(env_id("CarryTwoArm"), max_cycles=5)
    gym_env.reset(seed=0)
    for k in range(1, 6):
        _, _, term, trunc, _ = gym_env.step(np.zeros(gym_env.action_space.shape, np.float32))
        assert not term and trunc == (k == 5)
    gym_env.close()


# ----------------------------------------------------------------------------- reward
@pytest.mark.parametrize("overrides", [{}, {"progress": 3.0, "effort": 0.5, "position_scale": 0.2,
                                            "orientation_scale": 0.25}])
def test_reward_formula(overrides):
    """r = progress (e_prev - e) - effort mean_active(clip(a)^2) + bonus [success] - penalty [failed]."""
    env = multi_arm_v0.parallel_env(task="CarryLockedJoint", max_cycles=10, **overrides)
    _, infos = env.reset(seed=6)
    r = env.task.reward
    for key, value in overrides.items():
        assert getattr(r, key) == value
    rng = np.random.default_rng(1)
    e_prev = _errors(infos["arm_0"], env.task)
    while env.agents:
        active = env.core.snap.active[0] > 0
        a = rng.uniform(-1.5, 1.5, (env.core.n_agents, env.core.max_joints))
        a[~active] = 1e3  # ignored: neither clipped nor in the mean
        _, rew, _, _, infos = env.step(dict(zip(env.agents, a, strict=True)))
        info = infos["arm_0"]
        e = _errors(info, env.task)
        effort = np.mean(np.clip(a[active], -1, 1) ** 2)
        expected = (r.progress * (e_prev - e) - r.effort * effort + r.success_bonus * info["success"]
                    - r.failure_penalty * info["failed"])
        assert len(set(rew.values())) == 1  # shared
        assert rew["arm_0"] == pytest.approx(expected, rel=1e-9, abs=1e-12)
        e_prev = e


# ----------------------------------------------------------------------------- overrides
@pytest.mark.parametrize("make", ["parallel", "gym", "vector"])
def test_unknown_override_raises_type_error_naming_it(make):
    with pytest.raises(TypeError, match="max_cylces"):
        if make == "parallel":
            multi_arm_v0.parallel_env(task="Carry", max_cylces=10)
        elif make == "gym":
            gymnasium.make(env_id("Carry"), max_cylces=10)
        else:
            gymnasium.make_vec(env_id("Carry"), num_envs=2, vectorization_mode="vector_entry_point", max_cylces=10)


@pytest.mark.parametrize(
    "overrides, field",
    [
        ({"max_cycles": -5}, "max_cycles"),
        ({"max_cycles": 0}, "max_cycles"),
        ({"max_cycles": 2.5}, "max_cycles"),
        ({"max_cycles": float("nan")}, "max_cycles"),
        ({"control_period": 0.05, "planner_dt": 0.03}, "control_period"),
        ({"control_period": 0.025, "planner_dt": 0.01}, "control_period"),
        ({"planner_dt": -0.01}, "planner_dt"),
        ({"residual_scale": -1.0}, "residual_scale"),
        ({"position_tolerance": 0.0}, "position_tolerance"),
        ({"hold_time": -1.0}, "hold_time"),
        ({"hold_time": float("nan")}, "hold_time"),
        ({"law": "newton"}, "law"),
    ],
)
def test_bad_override_values_raise_naming_the_field(overrides, field):
    with pytest.raises(ValueError, match=field):
        multi_arm_v0.parallel_env(task="Carry", **overrides)
    with pytest.raises(ValueError, match=field):
        gymnasium.make(env_id("Carry"), **overrides)


def test_overrides_take_effect():
    env = multi_arm_v0.parallel_env(task="Carry", max_cycles=3, control_period=0.1, planner_dt=0.05,
                                    residual_scale=5.0, hold_time=0.2)
    t = env.task.timing
    assert (t.max_cycles, t.control_period, t.planner_dt) == (3, 0.1, 0.05)
    assert env.task.action.residual_scale == 5.0 and env.core.scale == 5.0
    assert env.core.world.substeps == 2 and env.core._hold_steps == 2
    env.reset(seed=0)
    env.step(_zeros(env))
    assert env.core.snap.t[0] == pytest.approx(0.1)
    # the registered task itself is untouched
    assert multi_arm_v0.parallel_env(task="Carry").task.timing.max_cycles == 300
    vec = gymnasium.make_vec(env_id("Carry"), num_envs=2, vectorization_mode="vector_entry_point", max_cycles=4)
    assert vec.unwrapped.task.timing.max_cycles == 4
    vec.close()


# ----------------------------------------------------------------------------- versions
@pytest.mark.parametrize("version", [0, 1])
def test_failed_episode_keeps_its_progress_only_in_v0(version):
    """v1 refunds a failed episode's progress: its return is -failure_penalty - effort."""
    env = multi_arm_v0.parallel_env(task="Carry", action_mode="absolute", version=version)
    r = env.task.reward
    assert r.failure_refund == float(version)
    obs, infos = env.reset(seed=3)
    info = infos["arm_0"]
    e0 = info["position_error"] / r.position_scale + info["orientation_error"] / r.orientation_scale
    push = {a: np.ones(env.action_space(a).shape, np.float32) for a in env.agents}  # full torque: opens the chain
    total, effort = 0.0, 0.0
    while env.agents:
        active = env.core.snap.active[0] > 0
        _, rew, _, _, infos = env.step(push)
        total += rew["arm_0"]
        effort += r.effort * float(active.sum() / max(active.sum(), 1))
    info = infos["arm_0"]
    assert info["failed"] and not info["success"]
    e_end = info["position_error"] / r.position_scale + info["orientation_error"] / r.orientation_scale
    kept = r.progress * (e0 - e_end) if version == 0 else 0.0
    assert total == pytest.approx(kept - r.failure_penalty - effort, rel=1e-9, abs=1e-9)
