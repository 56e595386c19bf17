"""The Gymnasium environments: API checks, seeding, pickling, the native vector env against
SyncVectorEnv, hidden wear, the maintenance task, rendering and bad input."""

import pickle
import tracemalloc
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cnc_gym  # noqa: F401  (registers the envs)
from cnc_gym.envs import N_FEATURES, CNCMillingVectorEnv
from cnc_gym.machine.features import DEFAULT_LAYOUT
from cnc_gym.shop.scenarios import SCENARIOS, Scenario
from cnc_gym.process.wear import TaylorLaw, WearLaw

FAST = dict(scenario="steel-slot", pass_budget=4)


CHECKED = [
    ("CNCMill-v0", {"obs_mode": "features"}),
    ("CNCMill-v0", {"obs_mode": "signals"}),
    ("CNCMillMaintenance-v0", {"shift_passes": 5}),
    ("CNCMillMaintenance-v0", {"shift_passes": 5, "obs_mode": "signals"}),
    pytest.param("CNCMill-v0", {"scenario": "job-shop", "pass_budget": 6}, marks=pytest.mark.slow),
    ("CNCMill-v0", {"realism": "clean"}),
]


@pytest.mark.parametrize("env_id, kwargs", CHECKED)
def test_gymnasium_check_env_without_warnings(env_id, kwargs):
    env = gym.make(env_id, **kwargs).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id, kwargs", CHECKED)
def test_sb3_check_env(env_id, kwargs):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(env_id, **kwargs).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env, warn=True)
    messages = [str(w.message) for w in caught]
    allowed = "unconventional shape" if kwargs.get("obs_mode") == "signals" else None
    unexpected = [m for m in messages if not (allowed and allowed in m)]
    assert unexpected == []


def test_registration_and_module_prefix():
    env = gym.make("cnc_gym:CNCMill-v0")
    assert env.spec.max_episode_steps == cnc_gym.MAX_EPISODE_STEPS
    assert env.unwrapped._core.scenario.pass_budget == 1000  # the env truncates itself first
    assert env.observation_space.shape == (DEFAULT_LAYOUT.size,) and env.action_space.shape == (1,)
    assert DEFAULT_LAYOUT.names[:N_FEATURES] == tuple(
        f"{c}.{s}" for c in ("torque", "speed", "current") for s in ("mean", "std", "rms", "peak", "tooth_energy")
    ) + ("spindle_speed", "feed", "depth", "material_id", "cutting_time")
    venv = gym.make_vec("CNCMill-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert isinstance(venv, CNCMillingVectorEnv)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP


def _rollout(env, seed, steps, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions[:steps]:
        obs, reward, term, trunc, info = env.step(a)
        out += [obs, np.array([reward, term, trunc, info["vb"]])]
        if term or trunc:
            obs, _ = env.reset()
            out.append(obs)
    return out


def test_seeded_rollouts_are_bit_identical():
    actions = np.random.default_rng(0).uniform(-1, 1, (6, 1)).astype(np.float32)
    a = _rollout(gym.make("CNCMill-v0", **FAST), 11, 6, actions)
    b = _rollout(gym.make("CNCMill-v0", **FAST), 11, 6, actions)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    c = _rollout(gym.make("CNCMill-v0", **FAST), 12, 6, actions)
    assert not np.array_equal(a[1], c[1])


@pytest.mark.parametrize("scenario", ["steel-slot", pytest.param("job-shop", marks=pytest.mark.slow)])
def test_pickle_mid_episode_continues_identically(scenario):
    env = gym.make("CNCMill-v0", scenario=scenario)
    env.reset(seed=3)
    env.step(np.array([0.5], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for a in (0.2, -0.4):
        x = env.step(np.array([a], np.float32))
        y = clone.step(np.array([a], np.float32))
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:4] == y[1:4] and x[4]["vb"] == y[4]["vb"]


def test_native_vector_env_equals_sync_vector_env():
    n, steps = 3, 9
    sync = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode="sync", **FAST, wear_scale=30.0)
    native = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode="vector_entry_point", **FAST, wear_scale=30.0)
    o1, _ = sync.reset(seed=21)
    o2, _ = native.reset(seed=21)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(steps):
        act = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
        r1, r2 = sync.step(act), native.step(act)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        ended += int(np.sum(r1[2] | r1[3]))
    assert ended >= n  # the comparison crossed episode ends and autoresets


@pytest.mark.slow
def test_job_shop_parts_differ_and_vector_equals_sync():
    """Sub-envs on different parts of the job mix: native == SyncVectorEnv exactly; every
    part's programmed conditions are in the observation."""
    n, steps = 4, 6
    kwargs = dict(scenario="job-shop", pass_budget=4, wear_scale=2.0)  # no tool ends within its 4-pass budget (the contour job wears ~25 µm a part)
    sync = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode="sync", **kwargs)
    native = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    np.testing.assert_array_equal(sync.reset(seed=2)[0], native.reset(seed=2)[0])
    lay = DEFAULT_LAYOUT
    programmed = [lay.index(name) for name in ("spindle_speed", "feed", "depth", "radial_depth", "path_id")]
    mixed = 0
    seen = set()
    for _ in range(steps):
        act = np.zeros((n, 1), np.float32)
        r1, r2 = sync.step(act), native.step(act)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        conditions = {tuple(row) for row in r1[0][:, programmed]}
        mixed += len(conditions) > 1  # sub-envs on different parts in the same step
        seen |= conditions
    assert mixed >= 3 and len(seen) >= 4  # several jobs, and sub-envs on different ones
    assert {c[-1] for c in seen} >= {0.0, 1.0}  # slots and side milling at least
    assert np.all(r1[0][:, lay.index("torque.air_mean")] > 0)  # the air-cut level: spindle friction


def test_sb3_adapter_semantics():
    pytest.importorskip("stable_baselines3")
    from cnc_gym.agents.sb3_vec import SB3VecEnv

    venv = SB3VecEnv(2, seed=0, pass_budget=2)
    obs = venv.reset()
    assert obs.shape == (2, DEFAULT_LAYOUT.size)
    venv.step(np.zeros((2, 1), np.float32))
    obs, rewards, dones, infos = venv.step(np.zeros((2, 1), np.float32))
    assert dones.all() and all("terminal_observation" in i and i["TimeLimit.truncated"] for i in infos)
    assert not np.array_equal(obs[0], infos[0]["terminal_observation"])  # the reset observation is returned
    assert rewards.dtype == np.float32 and np.all(rewards <= 0)


def test_soak_random_steps_no_nan_no_memory_growth():
    """CI-sized soak: randomized scenarios, random actions, episodes ending often."""
    env = gym.make("CNCMill-v0", scenario="thesis", pass_budget=5)
    env.reset(seed=0)
    tracemalloc.start()
    for step in range(120):
        obs, reward, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.isfinite(reward) and -1.0 <= reward <= 0.0
        assert env.observation_space.contains(obs)
        if term or trunc:
            env.reset()
        if step == 40:
            baseline = tracemalloc.get_traced_memory()[0]
    growth = tracemalloc.get_traced_memory()[0] - baseline
    tracemalloc.stop()
    assert growth < 20e6  # bytes: no accumulation across episodes


def test_wear_is_hidden_but_shows_in_the_features():
    # (a) with randomize=True the observable cutting time does not determine VB
    vbs, times = [], []
    for seed in range(4):
        env = gym.make("CNCMill-v0", **FAST)
        env.reset(seed=seed)
        for _ in range(3):
            obs, _, _, _, info = env.step(np.zeros(1, np.float32))
        vbs.append(info["vb"])
        times.append(obs[DEFAULT_LAYOUT.index("cutting_time")])
    assert np.ptp(times) < 1e-6 * max(times) and np.ptp(vbs) > 0.1 * np.mean(vbs)
    # (b) at fixed conditions the torque and current features rise with VB
    env = gym.make("CNCMill-v0", scenario="steel-slot", randomize=False, noise=0.0, wear_scale=40.0, pass_budget=50,
                   realism="clean")
    env.reset(seed=0)
    rows = []
    for _ in range(8):
        obs, _, term, _, info = env.step(np.zeros(1, np.float32))
        rows.append((info["vb"], obs[0], obs[10], obs[2], obs[12]))
        if term:
            break
    rows = np.array(rows)
    assert rows[-1, 0] > 2 * rows[0, 0]
    for col in (1, 2, 3, 4):
        assert np.all(np.diff(rows[:, col]) > 0)


def test_maintenance_oracle_beats_never_replacing():
    def run(policy, seed=5):
        env = gym.make("CNCMillMaintenance-v0", scenario="steel-slot", wear_scale=60.0, shift_passes=40)
        obs, info = env.reset(seed=seed)
        total, last_vb, growth = 0.0, info["vb"], 0.0
        for _ in range(40):
            action = policy(info, growth)
            obs, reward, term, trunc, new = env.step(action)
            growth = new["vb"] - (last_vb if action == 0 else new["vb"] - growth)
            last_vb, info = new["vb"], new
            total += reward
            if trunc:
                break
        return total

    def oracle(info, growth):
        # replace when the next pass would end past the limit (perfect knowledge of VB)
        return int(info["vb"] + max(growth, 0.0) >= 0.3e-3)

    never = run(lambda info, growth: 0)
    best = run(oracle)
    assert best > never


def test_render_and_bad_input():
    env = gym.make("CNCMill-v0", render_mode="rgb_array", **FAST)
    env.reset(seed=0)
    env.step(np.zeros(1, np.float32))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 0
    with pytest.raises(KeyError, match="steel-slot"):
        env.reset(options={"scenario": "titanium-dream"})
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"speed": 3})
    with pytest.raises(ValueError, match="obs_mode"):
        gym.make("CNCMill-v0", obs_mode="pixels")
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([np.nan], np.float32))
    with pytest.raises(ValueError, match="noise"):
        gym.make("CNCMill-v0", noise=-1.0)
    for field, value in (("window", float("nan")), ("pass_budget", 0), ("noise", "abc")):
        with pytest.raises(ValueError, match=field):
            gym.make("CNCMill-v0", obs_mode="signals", **{field: value})
    with pytest.raises(ValueError, match="shift_passes"):
        gym.make("CNCMillMaintenance-v0", shift_passes=float("nan"))
    other = gym.make("CNCMill-v0", scenario="nasa-cast-iron", scenarios=("nasa-steel",))
    space = other.observation_space
    single = gym.make("CNCMill-v0", scenario="nasa-cast-iron").observation_space
    assert np.all(space.high >= single.high) and np.any(space.high > single.high)  # the union of both
    obs, info = other.reset(seed=0, options={"scenario": "nasa-steel"})
    assert other.observation_space == space and space.contains(obs)
    assert info["scenario"]["name"] == "nasa-steel" and set(SCENARIOS) >= {"thesis", "steel-slot", "aluminium-side",
                                                                             "nasa-cast-iron", "nasa-steel"}
    with pytest.raises(ValueError, match="scenarios"):  # not covered by this env's space
        other.reset(options={"scenario": "thesis"})


def test_step_and_render_before_reset_raise():
    with pytest.raises(RuntimeError, match="reset"):
        gym.make("CNCMillMaintenance-v0").unwrapped.step(0)
    with pytest.raises(RuntimeError, match="reset"):
        gym.make("CNCMill-v0").unwrapped.step(np.zeros(1, np.float32))
    with pytest.raises(RuntimeError, match="reset"):
        gym.make("CNCMill-v0", render_mode="rgb_array").unwrapped.render()


@pytest.mark.parametrize("field, value", [("randomize", "no"), ("randomize", 1), ("record_signals", "yes"),
                                          ("noise", True), ("noise", "1"), ("wear_scale", "2"), ("sample_rate", "5000"),
                                          ("pass_budget", True), ("realism", "factory"), ("channels", ("torque", "vibration")),
                                          ("channels", "torque")])
def test_strings_and_bools_are_refused(field, value):
    with pytest.raises((ValueError, KeyError), match=field if field != "realism" else "realism"):
        gym.make("CNCMill-v0", **{field: value})


def test_sizes_are_bounded_before_allocation():
    # 1e7 Hz over a ~6 s pass is 6e7 samples per signal: refused before any array exists
    with pytest.raises(ValueError, match="sample_rate"):
        gym.make("CNCMill-v0", sample_rate=1e7)
    with pytest.raises(ValueError, match="sample_rate"):
        CNCMillingVectorEnv(num_envs=64, sample_rate=2e5)


def test_maintenance_reward_weights_are_arguments():
    env = gym.make("CNCMillMaintenance-v0", part_value=2.0, tool_cost=3.0, scrap_penalty=7.0, breakage_penalty=11.0,
                   shift_passes=3, realism="clean")
    env.reset(seed=0)
    _, reward, *_ = env.step(1)  # a replacement, then a good pass of a new tool
    assert reward == pytest.approx(2.0 - 3.0)
    assert env.unwrapped.costs.scrap_penalty == 7.0 and env.unwrapped.tool_cost == 3.0
    with pytest.raises(ValueError, match="tool_cost"):
        gym.make("CNCMillMaintenance-v0", tool_cost="10")


def _law(ref, key):
    t = ref[f"{key}_taylor"]
    vb_limit, g_b, s_b, g_a, m = ref[f"{key}_law"]
    return WearLaw(TaylorLaw(*t), vb_limit, g_b, s_b, g_a, m)


@pytest.mark.slow
def test_clean_realism_reproduces_the_0_1_episodes(monkeypatch):
    """``realism="clean"`` gives cnc-gym 0.1's episodes: observations recorded with 0.1
    (tests/data, seed 7, five steps) on the same wear law, VB to 1e-9 relative. The
    observations agree to 1e-5, the tooth-frequency energies to 1e-3: 0.1 evaluated the edge
    points in float32, the compiled core in float64 (docs/model.md sec. 7.2). The energies
    are the small residue of four flutes' cancelling harmonics (0.03 against a 20 N m mean
    torque), so that rounding shows there at 3e-4 relative.

    Since 0.4 the sensor noise is another stream (cnc_gym.machine.noise), so the episodes run on the
    numpy oracle of every stage with 0.1's noise draws (oracle.sensors.legacy_noise): the
    env, the simulator's bookkeeping and the effects around the stages are today's, and
    tests/test_compiled.py ties the compiled stages to the oracle at 1e-9."""
    from pathlib import Path

    from oracle.pipeline import numpy_oracle
    from oracle.sensors import legacy_noise

    with numpy_oracle() as calls, legacy_noise():
        _reproduce_0_1(monkeypatch, Path)
    assert calls["sensors"] >= 8 and calls["engagement"] >= 8  # the oracle ran


def _reproduce_0_1(monkeypatch, Path):

    ref = np.load(Path(__file__).parent / "data" / "clean_reference_0.1.npz")
    laws = {"steel-slot": _law(ref, "steel_slot"), "nasa-cast-iron": _law(ref, "nasa_cast_iron")}
    monkeypatch.setattr(Scenario, "wear_law", lambda self: laws[self.name])
    # 0.1's nasa-cast-iron blank was 60 mm long (0.4: NASA's 178 mm side)
    from dataclasses import replace

    from cnc_gym.shop import scenarios
    monkeypatch.setitem(scenarios.SCENARIOS, "nasa-cast-iron",
                        replace(scenarios.SCENARIOS["nasa-cast-iron"], length=60e-3))
    for name in laws:
        key = name.replace("-", "_")
        env = gym.make("CNCMill-v0", scenario=name, realism="clean")
        obs, info = env.reset(seed=7)
        rows, vbs = [obs[:N_FEATURES]], [info["vb"]]
        for _ in range(4):
            obs, *_, info = env.step(np.array([0.0], np.float32))
            rows.append(obs[:N_FEATURES])
            vbs.append(info["vb"])
        got, want = np.array(rows, dtype=float), ref[f"{key}_obs"]
        energy = [DEFAULT_LAYOUT.index(f"{c}.tooth_energy") for c in DEFAULT_LAYOUT.channels]
        rest = np.setdiff1d(np.arange(N_FEATURES), energy)
        np.testing.assert_allclose(got[:, rest], want[:, rest], rtol=1e-5, atol=0)
        np.testing.assert_allclose(got[:, energy], want[:, energy], rtol=1e-3, atol=0)
        np.testing.assert_allclose(vbs, ref[f"{key}_vb"], rtol=1e-9, atol=0)


@pytest.mark.parametrize("scenario", ["steel-slot", "aluminium-side", *(pytest.param(s, marks=pytest.mark.slow)
                                                                     for s in ("nasa-cast-iron", "nasa-steel")), "thesis"])
def test_observation_bounds_hold_and_fit_the_scenario(scenario):
    """Finite bounds that hold every observation of randomized (shop) episodes, and lie
    within ~10x of the largest values the scenario produces."""
    env = gym.make("CNCMill-v0", scenario=scenario, wear_scale=10.0, pass_budget=8)
    space = env.observation_space
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    largest = np.zeros(space.shape)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, term, trunc, _ = env.step(np.zeros(1, np.float32))
            assert space.contains(obs), np.flatnonzero((obs < space.low) | (obs > space.high))
            largest = np.maximum(largest, np.abs(obs))
            done = term or trunc
    # the default env's bounds (wear_scale 1: a last pass overshoots the limit far less than at
    # 10x) against the largest values of these short lives; the channels' features only (the
    # noise-driven speed energies and the clock hardly reach their bounds in 3 short lives);
    # energies are squares, so their ratio is the square of an amplitude's
    high = gym.make("CNCMill-v0", scenario=scenario).observation_space.high
    lay = env.unwrapped.feature_layout
    for stats, limit in ((("mean", "rms", "peak"), 12.0), (("tooth_energy",), 25.0)):
        checked = [lay.index(f"{c}.{s}") for c in ("torque", "current") for s in stats]
        ratio = high[checked] / np.maximum(largest[checked], 1e-30)
        assert np.all(ratio < limit), dict(zip([lay.names[k] for k in checked], ratio))


def test_optional_channels():
    channels = ("torque", "speed", "current", "power", "feed_current_x", "feed_current_y")
    env = gym.make("CNCMill-v0", channels=channels, realism="clean", **FAST)
    lay = env.unwrapped.feature_layout
    assert env.observation_space.shape == (lay.size,) == (6 * 5 + 5 + 6 * 2 + 2,)
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(1, np.float32))
    assert env.observation_space.contains(obs)
    # the electrical power is about the mechanical power omega T plus the copper loss R i^2
    power, torque, current = (obs[lay.index(f"{c}.mean")] for c in ("power", "torque", "current"))
    motor = env.unwrapped._core.sim.sims[0].motor
    assert power == pytest.approx(200.0 * torque + motor.resistance * current**2, rel=0.03)
    # X feed drive: it pushes against the cutting force along the feed plus table friction
    assert obs[lay.index("feed_current_x.mean")] != obs[lay.index("feed_current_y.mean")]


def test_lower_sample_rate_option():
    env = gym.make("CNCMill-v0", sample_rate=1000.0, **FAST)
    obs, info = env.reset(seed=0)
    assert info["scenario"]["sample_rate"] == 1000.0
    obs, reward, *_ , info = env.step(np.zeros(1, np.float32))
    assert env.observation_space.contains(obs) and np.isfinite(reward)
    assert 3.0 < obs[0] < 20.0  # the same cut: in-cut torque of the order of the 5 kHz one
    with pytest.raises(ValueError, match="sample_rate"):
        gym.make("CNCMill-v0", sample_rate=-5.0)


@pytest.mark.parametrize("scenario", ["aluminium-side", *(pytest.param(s, marks=pytest.mark.slow)
                                                        for s in ("nasa-cast-iron", "nasa-steel")), "thesis"])
def test_every_scenario_checked_seeded_pickled_and_vectorised(scenario):
    """The checks of the default scenario and job-shop, short, on every other scenario (shop)."""
    kwargs = dict(scenario=scenario, pass_budget=3, wear_scale=20.0)
    env = gym.make("CNCMill-v0", **kwargs).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert [str(w.message) for w in caught] == []
    env.reset(seed=1)
    env.step(np.zeros(1, np.float32))
    clone = pickle.loads(pickle.dumps(env))
    np.testing.assert_array_equal(env.step(np.zeros(1, np.float32))[0], clone.step(np.zeros(1, np.float32))[0])
    n = 2
    sync = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode="sync", **kwargs)
    native = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    np.testing.assert_array_equal(sync.reset(seed=3)[0], native.reset(seed=3)[0])
    for _ in range(4):  # across an autoreset (pass_budget 3)
        act = np.zeros((n, 1), np.float32)
        for x, y in zip(sync.step(act)[:4], native.step(act)[:4]):
            np.testing.assert_array_equal(x, y)
