"""The native vector envs of both tasks against gymnasium's SyncVectorEnv: results identical
in both autoreset modes over episodes that end, partial resets, rendering and bad input."""

import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import cnc_gym  # noqa: F401  (registers the envs)
from cnc_gym.envs import CNCMillingVectorEnv, CNCMillMaintenanceVectorEnv

# 1 kHz physics (a step ~15 ms) and wear fast enough that tools reach their limit in a few passes
FAST = dict(scenario="steel-slot", sample_rate=1000.0)
ESTIMATION = dict(FAST, pass_budget=4, wear_scale=80.0)  # some tools end, some are cut short
# a short shift; tools past the limit scrap parts and break often (30 % per pass at the limit)
MAINTENANCE = dict(FAST, shift_passes=6, wear_scale=100.0, hazard_base=0.3)
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP]


def assert_same(a, b, path="result"):
    """``a`` and ``b`` equal all the way down: dict keys in order, array dtypes, shapes and values."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), (path, list(a), list(b))
        for key in a:
            assert_same(a[key], b[key], f"{path}[{key!r}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and (a.dtype, a.shape) == (b.dtype, b.shape), (path, a, b)
        if a.dtype == object:
            for k, (x, y) in enumerate(zip(a, b)):
                assert_same(x, y, f"{path}[{k}]")
        else:
            np.testing.assert_array_equal(a, b, err_msg=path)
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), (path, a, b)
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{k}]")
    else:
        assert type(a) is type(b) and a == b, (path, a, b)


def pair(env_id, n, mode=AutoresetMode.NEXT_STEP, **kwargs):
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", vector_kwargs={"autoreset_mode": mode}, **kwargs)
    native = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs)
    return sync, native


def test_make_vec_gives_the_native_envs():
    est = gym.make_vec("CNCMill-v0", num_envs=2, vectorization_mode="vector_entry_point", **FAST)
    maint = gym.make_vec("CNCMillMaintenance-v0", num_envs=4, vectorization_mode="vector_entry_point", **FAST)
    assert type(est) is CNCMillingVectorEnv and type(maint) is CNCMillMaintenanceVectorEnv
    for env in (est, maint):
        assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP and "rgb_array" in env.metadata["render_modes"]
    assert maint.action_space == gym.spaces.MultiDiscrete([2, 2, 2, 2])
    assert maint.single_action_space == gym.spaces.Discrete(2) and maint.shift_passes == 600
    assert est.action_space.shape == (2, 1)
    assert maint.single_observation_space == gym.make("CNCMillMaintenance-v0", **FAST).observation_space
    same = gym.make_vec("CNCMill-v0", num_envs=2, vectorization_mode="vector_entry_point", autoreset_mode="SameStep",
                        **FAST)
    assert same.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP is same.autoreset_mode
    assert CNCMillingVectorEnv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP  # the class's is untouched


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.value)
def test_estimation_vector_env_equals_sync(mode):
    n = 3
    sync, native = pair("CNCMill-v0", n, mode, **ESTIMATION)
    assert_same(sync.reset(seed=21), native.reset(seed=21))
    rng = np.random.default_rng(1)
    terminated = truncated = finals = 0
    for step in range(10):
        act = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        expected, got = sync.step(act), native.step(act)
        assert_same(expected, got, f"step {step}")
        terminated += expected[2].sum()
        truncated += expected[3].sum()
        if mode == AutoresetMode.SAME_STEP and "final_obs" in got[4]:
            ended = got[2] | got[3]
            np.testing.assert_array_equal(got[4]["_final_obs"], ended)
            for k in np.flatnonzero(ended):  # the final observation, and the new tool's reset one
                assert got[4]["final_obs"][k].shape == got[0][k].shape
                assert not np.array_equal(got[4]["final_obs"][k], got[0][k])
                assert got[4]["final_info"]["pass_index"][k] >= 1 and got[4]["pass_index"][k] == 0
            finals += ended.sum()
    assert terminated >= 2 and truncated >= 2  # both ends, each followed by an autoreset
    assert finals == (terminated + truncated if mode == AutoresetMode.SAME_STEP else 0)


@pytest.mark.parametrize("mode", [pytest.param(m, marks=pytest.mark.slow) if m.value == "NextStep" else m for m in MODES],
                         ids=lambda m: m.value)
def test_maintenance_vector_env_equals_sync(mode):
    n = 4
    sync, native = pair("CNCMillMaintenance-v0", n, mode, **MAINTENANCE)
    assert_same(sync.reset(seed=5), native.reset(seed=5))
    rng = np.random.default_rng(0)
    seen = dict(replaced=0, broke=0, scrap=0, truncated=0)
    for step in range(9):
        act = (rng.uniform(size=n) < 0.15).astype(np.int64)
        expected, got = sync.step(act), native.step(act)
        assert_same(expected, got, f"step {step}")
        info = got[4].get("final_info", {}) if mode == AutoresetMode.SAME_STEP and got[3].any() else {}
        for source in (got[4], info):
            if "broke" in source:
                seen["broke"] += source["broke"][source["_broke"]].sum()
                seen["scrap"] += source["scrap"][source["_scrap"]].sum()
        seen["replaced"] += act.sum()
        seen["truncated"] += got[3].sum()
        assert not got[2].any()  # a shift never terminates
    # replacements, breakages, scrapped parts and shift ends (then autoresets) were all compared
    assert seen["replaced"] >= 2 and seen["broke"] >= 2 and seen["scrap"] > seen["broke"]
    assert seen["truncated"] == n  # every shift of 6 passes ended once in 9 steps


def test_partial_reset_equals_sync():
    """``reset(options={"reset_mask": ...})``: the other sub-envs keep their observations;
    infos only of the sub-envs reset."""
    n = 3
    sync, native = pair("CNCMillMaintenance-v0", n, **MAINTENANCE)
    assert_same(sync.reset(seed=2), native.reset(seed=2))
    act = np.array([0, 1, 0])
    assert_same(sync.step(act), native.step(act))
    mask = np.array([False, True, False])
    expected, got = sync.reset(options={"reset_mask": mask.copy()}), native.reset(options={"reset_mask": mask})
    assert_same(expected, got)
    assert got[1]["_tools_used"].tolist() == mask.tolist()
    assert_same(sync.step(act), native.step(act))


@pytest.mark.slow
@pytest.mark.parametrize("env_id, action", [("CNCMill-v0", np.zeros((2, 1), np.float32)),
                                            ("CNCMillMaintenance-v0", np.zeros(2, np.int64))])
def test_render_rgb_array_is_the_single_envs_frames(env_id, action):
    sync, native = (gym.make_vec(env_id, num_envs=2, vectorization_mode=mode, render_mode="rgb_array", **FAST)
                    for mode in ("sync", "vector_entry_point"))
    assert native.render_mode == "rgb_array"
    with pytest.raises(RuntimeError, match="reset"):
        native.render()
    sync.reset(seed=3)
    native.reset(seed=3)
    sync.step(action)
    native.step(action)
    frames = native.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    for frame in frames:
        assert frame.shape == (320, 640, 3) and frame.dtype == np.uint8 and frame.std() > 0
    assert not np.array_equal(frames[0], frames[1])  # each sub-env's own torque trace
    for mine, theirs in zip(frames, sync.render()):
        np.testing.assert_array_equal(mine, theirs)


def test_render_mode_is_checked():
    for cls in (CNCMillingVectorEnv, CNCMillMaintenanceVectorEnv):
        with pytest.raises(ValueError, match=r"render_mode must be one of \['rgb_array'\], got 'human'"):
            cls(2, render_mode="human", **FAST)
    env = CNCMillingVectorEnv(2, **FAST)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


@pytest.mark.parametrize("value", ["sometimes", "next_step", AutoresetMode.DISABLED, "Disabled", 3, None])
def test_bad_autoreset_mode_is_refused(value):
    for cls in (CNCMillingVectorEnv, CNCMillMaintenanceVectorEnv):
        with pytest.raises(ValueError, match="autoreset_mode.*" + re.escape(repr(value))):
            cls(2, autoreset_mode=value, **FAST)


def test_bad_input_is_refused():
    est = CNCMillingVectorEnv(2, **FAST)
    maint = CNCMillMaintenanceVectorEnv(2, **FAST)
    for env, act in ((est, np.zeros((2, 1), np.float32)), (maint, np.zeros(2, np.int64))):
        with pytest.raises(RuntimeError, match="reset"):
            env.step(act)
        with pytest.raises(ValueError, match=r"reset_mask"):
            env.reset(seed=0, options={"reset_mask": np.array([True, False])})  # the first reset is whole
        env.reset(seed=0)
        with pytest.raises(ValueError, match=r"actions must hold one action per sub-env \(num_envs=2\), got shape"):
            env.step(act[:1])
        for mask in (np.array([1, 0]), np.zeros(2, bool), np.ones(3, bool)):
            with pytest.raises(ValueError, match="reset_mask"):
                env.reset(options={"reset_mask": mask})
        with pytest.raises(ValueError, match="options"):
            env.reset(options={"scenario": "thesis"})
        with pytest.raises(ValueError, match="seed"):
            env.reset(seed=[1, 2, 3])
    with pytest.raises(ValueError, match=r"actions\[1\]: action must be 0 \(continue\) or 1 \(replace\), got .*2"):
        maint.step(np.array([0, 2]))
    with pytest.raises(ValueError, match=r"actions\[0\]: action must be one finite number"):
        est.step(np.array([[np.nan], [0.0]], np.float32))
    assert est._core.steps.tolist() == [0, 0] == maint._core.steps.tolist()  # nothing moved
    for field, value in (("num_envs", 0), ("num_envs", 2.5), ("shift_passes", 0), ("tool_cost", "10"),
                         ("max_episode_steps", 0), ("record_signals", "yes")):
        kwargs = {"num_envs": 2, **FAST, field: value}
        with pytest.raises(ValueError, match=field):
            CNCMillMaintenanceVectorEnv(**kwargs)
    with pytest.raises(ValueError, match="unknown arguments"):
        CNCMillingVectorEnv(2, shift_passes=4, **FAST)


def test_max_episode_steps_caps_the_shift_like_time_limit():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the sub-envs' TimeLimit
        sync, native = pair("CNCMillMaintenance-v0", 2, **MAINTENANCE, max_episode_steps=2)
    assert_same(sync.reset(seed=9), native.reset(seed=9))
    for _ in range(3):
        expected, got = sync.step(np.zeros(2, np.int64)), native.step(np.zeros(2, np.int64))
        assert_same(expected, got)
    assert got[0].shape == (2,) + native.single_observation_space.shape and not got[3].any()  # the autoreset
    assert expected[4]["tools_used"].tolist() == [1, 1]


def test_default_workers_are_the_cores_and_do_not_change_the_numbers(monkeypatch):
    """By default the native vector env runs one thread block per core it may use (at most
    one per sub-env); a machine's numbers do not depend on the blocks."""
    import os

    from cnc_gym.envs import core as env_module

    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2}, raising=False)
    assert env_module.default_workers() == 3
    three = CNCMillingVectorEnv(num_envs=5, **ESTIMATION)
    assert CNCMillingVectorEnv(num_envs=2, **ESTIMATION)._core.workers == 2  # at most one block per sub-env
    one = CNCMillingVectorEnv(num_envs=5, workers=1, **ESTIMATION)
    assert_same(three.reset(seed=4), one.reset(seed=4))
    assert three._core.workers == 3 and [s.n for s in three._core.sim.sims] == [2, 1, 2]  # the machines' blocks
    assert [s.n for s in one._core.sim.sims] == [5]
    act = np.linspace(-1, 1, 5, dtype=np.float32)[:, None]
    for step in range(3):
        assert_same(three.step(act), one.step(act), f"step {step}")
    with pytest.raises(ValueError, match="workers"):
        CNCMillingVectorEnv(num_envs=2, workers=0, **ESTIMATION)
