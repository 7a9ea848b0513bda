"""API conformance of the RL interfaces: PettingZoo (parallel and AEC), Gymnasium (single env,
native vector env), SB3's checker, seeding/determinism, rendering and registration."""

from __future__ import annotations

import os
import warnings

import gymnasium
import numpy as np
import pytest

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import vd_env  # noqa: F401  (registers the ids)
from vd_env import multi_arm_v0
from vd_env.env.registration import env_id
from vd_env.tasks import TASK_NAMES

GYM_IDS = [env_id(t) for t in TASK_NAMES]
SHORT = 40  # max_cycles where a property does not need a whole episode


def _pettingzoo_test():
    """``pettingzoo.test``; importing it warns (DeprecationWarning) in PettingZoo 1.27/1.28."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import pettingzoo.test as pzt
    return pzt


def _infinite_bounds_filter():
    """The observation Box is unbounded by design; the checkers warn about it."""
    warnings.filterwarnings("ignore", message=r".*observation space.*infinity")


def _random_actions(env, rng, scale=1.0):
    M = env.core.max_joints
    return {a: (scale * rng.uniform(-1.0, 1.0, M)).astype(np.float32) for a in env.agents}


# ----------------------------------------------------------------------------- registration
def test_every_task_registered_in_both_registries():
    import pettingzoo

    for task in TASK_NAMES:
        assert env_id(task) == f"vd_env/{task}-v3"  # the latest version
        for version in (0, 1, 2, 3):
            i = env_id(task, version)
            assert i == f"vd_env/{task}-v{version}"
            assert i in gymnasium.registry
            assert i in pettingzoo.parallel_registry
            assert i in pettingzoo.aec_registry
    par = pettingzoo.make("parallel", env_id("CarryTwoArm"), max_cycles=7)
    assert isinstance(par, multi_arm_v0.MultiArmParallelEnv)
    assert par.task.name == "CarryTwoArm" and par.task.timing.max_cycles == 7
    assert par.task.reward.failure_refund == 1.0
    par.close()
    old = pettingzoo.make("parallel", env_id("CarryTwoArm", 0))
    assert old.task.reward.failure_refund == 0.0
    assert gymnasium.make(env_id("Carry", 0)).unwrapped.task.reward.failure_refund == 0.0
    old.close()


# ----------------------------------------------------------------------------- PettingZoo
@pytest.mark.parametrize("task", TASK_NAMES)
def test_parallel_api_test(task):
    pzt = _pettingzoo_test()
    env = multi_arm_v0.parallel_env(task=task, max_cycles=SHORT)
    pzt.parallel_api_test(env, num_cycles=SHORT + 10)  # crosses the end of an episode
    env.close()


def test_aec_api_test():
    pzt = _pettingzoo_test()
    env = multi_arm_v0.env(task="Carry", max_cycles=SHORT)
    with warnings.catch_warnings():
        _infinite_bounds_filter()
        pzt.api_test(env, num_cycles=SHORT + 10)
    env.close()


def test_parallel_api_test_at_1000_cycles():
    pzt = _pettingzoo_test()
    env = multi_arm_v0.parallel_env(task="Carry")
    pzt.parallel_api_test(env, num_cycles=1000)  # PettingZoo's default: several whole episodes
    env.close()


def test_raw_env_is_the_aec_env_and_passes_api_test():
    from pettingzoo import AECEnv

    pzt = _pettingzoo_test()
    raw = multi_arm_v0.raw_env(task="CarryTwoArm", max_cycles=SHORT)
    assert isinstance(raw, AECEnv) and not isinstance(raw, multi_arm_v0.MultiArmParallelEnv)
    assert isinstance(multi_arm_v0.env(), AECEnv)
    with warnings.catch_warnings():
        _infinite_bounds_filter()
        pzt.api_test(raw, num_cycles=SHORT + 10)
    raw.close()


def test_pettingzoo_max_cycles_and_seed_tests():
    pzt = _pettingzoo_test()
    pzt.max_cycles_test(multi_arm_v0)
    with warnings.catch_warnings():
        _infinite_bounds_filter()
        pzt.parallel_seed_test(lambda: multi_arm_v0.parallel_env(task="CarryTwoArm", max_cycles=SHORT), num_cycles=60)
        pzt.seed_test(lambda: multi_arm_v0.env(task="CarryTwoArm", max_cycles=SHORT), num_cycles=60)


def test_setting_max_cycles_is_honoured_and_checked():
    env = multi_arm_v0.parallel_env(task="Carry")
    assert env.max_cycles == 300
    env.max_cycles = 5
    assert env.max_cycles == env.task.timing.max_cycles == 5
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, _, trunc, _ = env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents})
        steps += 1
    assert steps == 5 and all(trunc.values())
    env.reset(seed=0)
    env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents})
    env.max_cycles = 2  # mid-episode: at once
    env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents})
    assert not env.agents
    for bad in (0, -3, 2.5, "10", True):
        with pytest.raises(ValueError):
            env.max_cycles = bad
    assert env.max_cycles == 2
    env.close()


def _parallel_episode(task, seed, action_seed, *, scale=0.5, **kw):
    """A whole episode of seeded random actions: the list of every step's outputs."""
    env = multi_arm_v0.parallel_env(task=task, **kw)
    rng = np.random.default_rng(action_seed)
    obs, infos = env.reset(seed=seed)
    trace = [(obs, infos)]
    while env.agents:
        out = env.step(_random_actions(env, rng, scale))
        trace.append(out)
    episode = env.core.episodes[0]
    env.close()
    return trace, episode


def _assert_same_trace(t1, t2):
    assert len(t1) == len(t2)
    for k, (s1, s2) in enumerate(zip(t1, t2, strict=True)):
        assert len(s1) == len(s2)
        obs1, obs2 = s1[0], s2[0]
        assert obs1.keys() == obs2.keys()
        for a in obs1:
            assert obs1[a].dtype == obs2[a].dtype
            assert np.array_equal(obs1[a], obs2[a]), f"step {k}, {a}: observations differ"
        for part1, part2 in zip(s1[1:], s2[1:], strict=True):  # rewards, terminations, truncations, infos
            assert _nan_equal(part1) == _nan_equal(part2), f"step {k}: {part1} != {part2}"


def _nan_equal(x):
    """``x`` with arrays (per-arm infos) as comparable tuples."""
    if isinstance(x, dict):
        return {k: _nan_equal(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return ("array", x.dtype.str, x.shape, x.tolist())
    return x


@pytest.mark.parametrize("task", ["Carry", "CarryJointFailure", "CarryLockedJoint"])
def test_parallel_episode_is_deterministic(task):
    """Same seed and same seeded actions: every step of the whole episode is bit-identical."""
    t1, ep1 = _parallel_episode(task, seed=123, action_seed=7)
    t2, ep2 = _parallel_episode(task, seed=123, action_seed=7)
    assert len(t1) > 50  # a whole episode, not one step
    last_obs, rewards, terms, truncs, infos = t1[-1]
    assert all(terms.values()) or all(truncs.values())
    _assert_same_trace(t1, t2)
    assert ep1.failure_step == ep2.failure_step and ep1.failure_joint == ep2.failure_joint
    assert np.array_equal(ep1.active, ep2.active)
    if task == "CarryJointFailure":
        assert ep1.failure_step > 0
        assert len(t1) - 1 > ep1.failure_step  # the failure happened inside the compared episode
        assert infos["arm_0"]["joint_failed"]
    if task == "CarryLockedJoint":
        from vd_env.tasks import base_active, load_task

        newly_locked = (base_active(load_task(task).scenario) == 1) & (ep1.active == 0)
        assert newly_locked.sum() == 1


@pytest.mark.parametrize("task", ["Carry", "CarryJointFailure", "CarryLockedJoint"])
def test_different_seeds_give_different_episodes(task):
    t1, ep1 = _parallel_episode(task, seed=1, action_seed=7, max_cycles=SHORT)
    t2, ep2 = _parallel_episode(task, seed=2, action_seed=7, max_cycles=SHORT)
    assert not np.array_equal(t1[0][0]["arm_0"], t2[0][0]["arm_0"])
    assert not np.array_equal(ep1.target, ep2.target)
    # over several seeds the random parts of the task vary too
    eps = [_parallel_episode(task, seed=s, action_seed=0, max_cycles=1)[1] for s in range(6)]
    if task == "CarryJointFailure":
        assert len({e.failure_step for e in eps}) > 1
        assert len({e.failure_joint for e in eps}) > 1
    if task == "CarryLockedJoint":
        assert len({tuple(np.argwhere(e.active == 0)[0]) for e in eps}) > 1


def test_reseeding_one_instance_repeats_and_unseeded_reset_continues():
    env = multi_arm_v0.parallel_env(task="CarryJointFailure", max_cycles=SHORT)
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (len(env.possible_agents), env.core.max_joints)) for _ in range(SHORT)]

    def run(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in actions:
            if not env.agents:
                break
            out.append(env.step(dict(zip(env.agents, a, strict=True)))[0])
        return out

    first = run(5)
    again = run(5)  # same instance, re-seeded after an episode
    for o1, o2 in zip(first, again, strict=True):
        assert all(np.array_equal(o1[a], o2[a]) for a in o1)
    env.reset(seed=5)
    cont = run(None)  # continues the seeded stream: a different episode
    assert not np.array_equal(cont[0]["arm_0"], first[0]["arm_0"])
    env.close()


@pytest.mark.parametrize("task", TASK_NAMES)
def test_state_is_concatenated_observations(task):
    env = multi_arm_v0.parallel_env(task=task, max_cycles=5)
    with pytest.raises(RuntimeError):
        env.state()
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(3):
        state = env.state()
        assert state.dtype == np.float32
        # an absent agent (CarryHandover: a free arm) has no observation; its block of the state is 0
        absent = np.zeros(env.core.obs_size, np.float32)
        assert np.array_equal(state, np.concatenate([obs.get(a, absent) for a in env.possible_agents]))
        assert env.state_space.contains(state)
        for a in obs:
            assert env.observation_space(a).contains(obs[a])
        obs, *_ = env.step(_random_actions(env, rng))
    env.close()


def test_gym_observation_is_parallel_state():
    par = multi_arm_v0.parallel_env(task="CarryFourArm", max_cycles=10)
    gym_env = gymnasium.make(env_id("CarryFourArm"), max_cycles=10)
    par.reset(seed=9)
    obs, _ = gym_env.reset(seed=9)
    rng = np.random.default_rng(2)
    for _ in range(5):
        assert np.array_equal(obs, par.state())
        a = _random_actions(par, rng, scale=1.5)
        par.step(a)
        obs, *_ = gym_env.step(np.concatenate([a[x] for x in par.possible_agents]))
    par.close()
    gym_env.close()


# ----------------------------------------------------------------------------- Gymnasium
@pytest.mark.parametrize("gym_id", GYM_IDS)
def test_gymnasium_check_env(gym_id):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(gym_id, max_cycles=SHORT)
    with warnings.catch_warnings():
        _infinite_bounds_filter()
        check_env(env.unwrapped)
    env.close()


def test_sb3_check_env():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    env = gymnasium.make(env_id("Carry"), max_cycles=SHORT)
    with warnings.catch_warnings():
        _infinite_bounds_filter()
        warnings.simplefilter("error", UserWarning)  # anything else SB3 complains about fails the test
        _infinite_bounds_filter()
        check_env(env.unwrapped, warn=True)
    env.close()


def test_gym_spaces_and_episode():
    env = gymnasium.make(env_id("CarryTwoArm"), max_cycles=5)
    u = env.unwrapped
    n, M, D = u.core.n_agents, u.core.max_joints, u.core.obs_size
    assert env.action_space == gymnasium.spaces.Box(-1.0, 1.0, (n * M,), np.float32)
    assert env.observation_space.shape == (n * D,) and env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=0)
    assert obs.shape == (n * D,) and obs.dtype == np.float32
    for k in range(1, 6):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert isinstance(r, float) and isinstance(term, bool) and isinstance(trunc, bool)
        assert info["steps"] == k
    assert trunc and not term
    env.close()


# ----------------------------------------------------------------------------- vector env
def _native_and_sync(gym_id, n, **kw):
    native = gymnasium.make_vec(gym_id, num_envs=n, vectorization_mode="vector_entry_point", **kw)
    sync = gymnasium.vector.SyncVectorEnv(
        [lambda: gymnasium.make(gym_id, **kw)] * n, autoreset_mode=gymnasium.vector.AutoresetMode.NEXT_STEP
    )
    return native, sync


def _info_array(value):
    return np.asarray(value).astype(float)


def test_vector_env_metadata():
    from gymnasium.vector import AutoresetMode

    native = gymnasium.make_vec(env_id("Carry"), num_envs=2, vectorization_mode="vector_entry_point")
    assert native.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert native.num_envs == 2
    assert native.single_action_space == gymnasium.make(env_id("Carry")).action_space
    assert native.single_observation_space == gymnasium.make(env_id("Carry")).observation_space
    assert native.action_space.shape == (2,) + native.single_action_space.shape
    native.close()
    with pytest.raises(ValueError):
        gymnasium.make_vec(env_id("Carry"), num_envs=0, vectorization_mode="vector_entry_point")


@pytest.mark.parametrize(
    "task, n, kw, scale",
    [
        # random, partly out-of-range actions: every episode truncates at 15
        ("Carry", 16, {"max_cycles": 15}, 1.5),  # 16 copies: the planner's parallel (prange) path
        ("CarryJointFailure", 4, {"max_cycles": 15}, 1.5),
        ("CarryFourArm", 3, {"max_cycles": 15}, 1.5),
        # a loose success rule: copies terminate at different steps, mixed with truncations
        ("Carry", 5, {"max_cycles": 15, "position_tolerance": 0.1, "orientation_tolerance": 0.3,
                      "hold_time": 0.1}, 0.2),
    ],
)
def test_native_vector_env_equals_separate_envs(task, n, kw, scale):
    """``make_vec(..., "vector_entry_point")`` matches ``SyncVectorEnv`` over n separate envs,
    step for step across several autoresets.

    The comparison is exact: every copy runs the same compiled per-copy integrator and the
    same element-wise array code; nothing mixes copies.
    """
    native, sync = _native_and_sync(env_id(task), n, **kw)
    assert native.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"]
    o1, i1 = native.reset(seed=11)
    o2, i2 = sync.reset(seed=11)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(4)
    ends = terms = 0
    for step in range(50):
        a = (scale * rng.uniform(-1.0, 1.0, native.action_space.shape)).astype(np.float32)
        o1, r1, te1, tr1, i1 = native.step(a)
        o2, r2, te2, tr2, i2 = sync.step(a)
        assert o1.dtype == o2.dtype == np.float32
        assert np.array_equal(o1, o2), f"step {step}: observations differ"
        assert np.array_equal(r1, r2), f"step {step}: rewards differ {r1} {r2}"
        assert np.array_equal(te1, te2) and np.array_equal(tr1, tr2), f"step {step}"
        for key in ("position_error", "orientation_error", "energy", "success", "failed", "steps",
                    "joint_failed", "clipped", "time_to_target"):
            assert np.array_equal(_info_array(i1[key]), _info_array(i2[key]), equal_nan=True), (step, key)
        ends += int((te1 | tr1).sum())
        terms += int(te1.sum())
    assert ends >= 2 * n  # several autoresets per copy
    if scale < 1:
        assert 0 < terms < ends  # both kinds of ends were crossed
    native.close()
    sync.close()


def test_vector_reset_seeds_copy_i_with_seed_plus_i():
    native = gymnasium.make_vec(env_id("CarryLockedJoint"), num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = native.reset(seed=40)
    for i in range(3):
        single = gymnasium.make(env_id("CarryLockedJoint"))
        o, _ = single.reset(seed=40 + i)
        assert np.array_equal(obs[i], o)
        single.close()
    obs2, _ = native.reset(seed=[41, None, 40])
    assert np.array_equal(obs2[0], obs[1]) and np.array_equal(obs2[2], obs[0])
    native.close()


def test_vector_autoreset_step_ignores_action_and_returns_first_observation():
    native = gymnasium.make_vec(env_id("Carry"), num_envs=2, vectorization_mode="vector_entry_point", max_cycles=3)
    native.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, _ = native.step(np.zeros(native.action_space.shape, np.float32))
    assert trunc.all() and not term.any()
    obs, reward, term, trunc, info = native.step(np.full(native.action_space.shape, 100.0, np.float32))
    assert np.array_equal(reward, [0.0, 0.0]) and not term.any() and not trunc.any()
    assert np.array_equal(info["steps"], [0, 0]) and np.array_equal(info["clipped"], [0, 0])
    fresh = gymnasium.make(env_id("Carry"))
    rng_obs = []
    # the restarted copies continue their own seeded streams (seed 0 + i, second episode)
    for i in range(2):
        fresh.reset(seed=i)
        rng_obs.append(fresh.reset()[0])
    assert np.array_equal(obs, np.stack(rng_obs))
    native.close()
    fresh.close()


# ----------------------------------------------------------------------------- infos
def _signature(info: dict) -> dict:
    """Each info entry's type, dtype and shape: what a tensor library needs fixed."""
    return {k: (type(v).__name__, np.asarray(v).dtype.str, np.shape(v)) for k, v in info.items()}


@pytest.mark.parametrize("world", ["virtual", "pymunk"])
def test_infos_have_the_same_keys_shapes_and_dtypes_every_step(world):
    """Reset included, through a grasp break: numbers (NaN, never None), per-agent scalars, no lists."""
    env = multi_arm_v0.parallel_env(task="CarryPhysics", world=world, max_cycles=25)
    _, infos = env.reset(seed=0)
    ref = _signature(infos["arm_0"])
    assert all(_signature(i) == ref for i in infos.values())
    assert all(t in ("float", "bool", "int") for t, _, _ in ref.values()), ref
    assert infos["arm_0"]["time_to_target"] == np.inf  # a number (not None, not NaN) until success
    if world == "pymunk":
        env.core.world.external_wrench[0] = (400.0, 0.0, 0.0)  # tears the grasps
    broke = False
    while env.agents:
        _, _, _, _, infos = env.step({a: np.zeros(env.core.max_joints, np.float32) for a in env.agents})
        assert all(_signature(i) == ref for i in infos.values())
        broke |= any(i["grasp_broke"] for i in infos.values())
    assert broke == (world == "pymunk")
    env.close()

    gym_env = gymnasium.make(env_id("CarryPhysics"), world=world, max_cycles=3)
    _, info = gym_env.reset(seed=0)
    n = len(env.possible_agents)
    ref = _signature(info)
    assert ref["grasp_ok"][1:] == ("|b1", (n,)) and ref["grasp_broke"][1:] == ("|b1", (n,))
    for _ in range(3):
        assert _signature(gym_env.step(gym_env.action_space.sample())[4]) == ref
    gym_env.close()

    vec = gymnasium.make_vec(env_id("CarryPhysics"), num_envs=2, vectorization_mode="vector_entry_point", world=world,
                             max_cycles=2)
    _, info = vec.reset(seed=0)
    ref = _signature(info)
    assert ref["grasp_ok"][1:] == ("|b1", (2, n)) and ref["time_to_target"][1:] == ("<f8", (2,))
    for _ in range(4):  # across an autoreset
        assert _signature(vec.step(vec.action_space.sample())[4]) == ref
    vec.close()


# ----------------------------------------------------------------------------- rendering
def _assert_frame(frame):
    assert isinstance(frame, np.ndarray)
    assert frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 0 and frame.shape[1] > 0
    assert frame.min() != frame.max()  # something is drawn


def test_render_rgb_array_parallel():
    env = multi_arm_v0.parallel_env(task="CarryFourArm", render_mode="rgb_array", max_cycles=5)
    env.reset(seed=0)
    first = env.render()
    _assert_frame(first)
    env.step({a: np.ones(env.core.max_joints, np.float32) for a in env.agents})
    second = env.render()
    _assert_frame(second)
    assert second.shape == first.shape
    env.close()
    with pytest.raises(ValueError):
        multi_arm_v0.parallel_env(task="Carry", render_mode="bogus")


def test_render_rgb_array_gym():
    env = gymnasium.make(env_id("Carry"), render_mode="rgb_array", max_cycles=5)
    env.reset(seed=0)
    _assert_frame(env.render())
    env.step(env.action_space.sample())
    _assert_frame(env.render())
    env.close()


def test_record_video(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gymnasium.make(env_id("Carry"), render_mode="rgb_array", max_cycles=10), str(tmp_path / "videos"),
                      episode_trigger=lambda e: True)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(env.action_space.shape, np.float32))
        done = term or trunc
    env.close()
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 0
