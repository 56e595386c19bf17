"""Shop-floor nuisances (cnc_gym.effects.realism): each effect's physical signature, its switch, its
draws in info; the shop env passes the checkers, is seeded and equals SyncVectorEnv."""

import gymnasium as gym
import numpy as np
import pytest
from dataclasses import replace

import cnc_gym  # noqa: F401
from cnc_gym.envs import DEFAULT_COSTS
from cnc_gym.effects.realism import EFFECTS, REALISMS, Chipping, EdgeHazard, Realism, ToolDraws, draw_tool, get_realism
from cnc_gym.shop.scenarios import build_simulator, episode, get_scenario
from cnc_gym.machine.sensors import SensorModel

STEEL = get_scenario("steel-slot")


def one_pass(draws=ToolDraws(), realism="clean", vb=0.0, passes=1, strength=1.0, rate=1.0, seed=0):
    """Noise-free passes of one steel-slot tool with the given draws; the last PassResult."""
    ep = episode(STEEL, initial_vb=vb, noise=0.0, tool=draws, strength=strength, rate_multiplier=rate)
    sim = build_simulator(STEEL, [ep], realism=realism)
    rng = np.random.default_rng(seed)
    for _ in range(passes):
        res = sim.run_pass([rng])
    return sim, res


def steady(res):
    """Samples of full engagement (away from entry and exit)."""
    x = res.position[:, 0]
    return res.contact[0] & (x > 12e-3) & (x < 28e-3)


def line(signal, omega, fs, cycles_per_rev=1.0):
    """Amplitude of the component at cycles_per_rev x the spindle frequency."""
    x = signal - signal.mean()
    k = np.arange(x.size)
    phase = 2 * np.pi * cycles_per_rev * omega / (2 * np.pi) / fs * k
    return 2.0 / x.size * abs(np.sum(x * np.exp(-1j * phase)))


def test_runout_once_per_revolution_line_grows_with_the_offset():
    amps, means = [], []
    for e in (0.0, 5e-6, 10e-6, 20e-6):
        _, res = one_pass(ToolDraws(runout=(e, 0.7)))
        cut = steady(res)
        amps.append(line(res.true_torque[0, cut], STEEL.spindle_speed, STEEL.sample_rate))
        means.append(res.true_torque[0, cut].mean())
    assert amps[0] < 0.01 * amps[2]
    # Kline & DeVor: the chip-load change is linear in e, so is the 1 x rev line
    assert amps[2] / amps[1] == pytest.approx(2.0, rel=0.05) and amps[3] / amps[2] == pytest.approx(2.0, rel=0.05)
    assert amps[2] > 0.2  # N m: a real line on a ~8 N m cut
    assert np.ptp(means) < 0.01 * means[0]  # sum_j dc_j = 0: the mean chip load is unchanged


def test_edge_coefficient_spread_shifts_the_sharp_tool_torque():
    _, nominal = one_pass()
    _, coated = one_pass(ToolDraws(edge_factors=(1.1, 1.1, 1.1, 1.1)))
    cut = steady(nominal)
    t0, t1 = nominal.true_torque[0, cut].mean(), coated.true_torque[0, cut].mean()
    # every term of the torque scales by 1.1 (the drive's friction does not): about +10 % of the cut torque
    friction = 0.3 + 1e-3 * 200.0
    assert (t1 - friction) / (t0 - friction) == pytest.approx(1.1, rel=0.01)
    # a sharp tool at the top of the spread cuts with the torque of a worn nominal tool
    _, worn = one_pass(vb=60e-6)
    assert abs(worn.true_torque[0, cut].mean() - t1) < 0.5 * (t1 - t0)
    # the shop draws spread the sharp tools' torque well beyond the clean spread
    rng = np.random.default_rng(3)
    factors = np.array([draw_tool(REALISMS["shop"], rng, ("torque",)).edge_factors for _ in range(400)])
    assert factors.std(axis=0) == pytest.approx([0.07] * 4, rel=0.15)


def test_thermal_warm_up_moves_the_idle_current():
    spec = REALISMS["shop"].thermal
    draws = ToolDraws(thermal_rise=20.0, thermal_tau=1200.0)
    sim, cold = one_pass(draws, realism=Realism.off().only("thermal"))
    duration = cold.t[-1] + 1.0 / STEEL.sample_rate
    assert sim.state.thermal[0, 2] == pytest.approx(20.0 * (1 - np.exp(-duration / 1200.0)), rel=1e-12)
    sim.state.thermal[0, 2] = 20.0  # a warm spindle an hour later
    warm = sim.run_pass([np.random.default_rng(0)])
    start = np.flatnonzero(cold.contact[0])[0]
    idle = np.arange(cold.t.size) < start - 10  # the approach: spindle at speed, tool in the air
    motor = sim.motor
    friction = motor.viscous_friction * 200.0 + motor.coulomb_friction
    expected_cold = friction / motor.torque_constant
    expected_warm = friction * (1 + spec.friction_per_kelvin * 20) / (motor.torque_constant * (1 + spec.kt_per_kelvin * 20))
    assert cold.true_current[0, idle].mean() == pytest.approx(expected_cold, rel=1e-3)
    assert warm.true_current[0, idle].mean() == pytest.approx(expected_warm, rel=1e-3)
    assert warm.true_current[0, idle].mean() < 0.8 * cold.true_current[0, idle].mean()  # -22 % over a warm-up
    # in cut the current rises: the weaker magnets need more current for the same torque
    cut = steady(cold)
    assert warm.true_current[0, cut].mean() > cold.true_current[0, cut].mean() * (1 - 0.01)


def test_chipping_jump_and_flute_imbalance():
    sure = Realism.off().only("chipping")
    sure = replace(sure, chipping=replace(sure.chipping, hazard=EdgeHazard(1.0, 0.0)))  # a chip every pass
    sim, first = one_pass(realism=sure, vb=50e-6, rate=1e-9)
    wear = sim.state.flute_wear[0]
    assert np.count_nonzero(wear) == 1 and 20e-6 <= wear.max() <= 60e-6 and sim.state.chips[0] == 1
    assert sim.vb_max[0] == pytest.approx(sim.vb[0] + wear.max())  # the SOH truth: the worst flute
    second = sim.run_pass([np.random.default_rng(1)])
    cut = steady(first)
    before = line(first.true_torque[0, cut], STEEL.spindle_speed, STEEL.sample_rate)
    after = line(second.true_torque[0, cut], STEEL.spindle_speed, STEEL.sample_rate)
    assert before < 1e-3 and after > 0.05  # N m: a once-per-revolution imbalance appears
    # the hazard rises with VB: the same model as the maintenance env's breakage
    hazard = Chipping().hazard
    assert hazard.probability(1.0) == pytest.approx(0.005) and hazard.probability(0.5) < hazard.probability(0.9)
    assert isinstance(DEFAULT_COSTS.breakage, EdgeHazard) and DEFAULT_COSTS.breakage.probability(1.0) == 0.002
    assert hazard.probability(1e6) == 1.0  # no overflow far past the limit


def test_material_batches_change_every_m_parts():
    spec = replace(Realism.off().only("material").material, batch_parts=3)
    realism = replace(Realism.off().only("material"), material=spec)
    ep = episode(STEEL, noise=0.0)
    sim = build_simulator(STEEL, [ep], realism=realism)
    rng = np.random.default_rng(0)
    batches, parts = [], []
    for _ in range(7):
        sim.run_pass([rng])
        batches.append(sim.state.batch_strength[0])
        parts.append(sim.state.strength[0])
    assert batches[0] == batches[1] == batches[2] != batches[3] == batches[4] == batches[5] != batches[6]
    assert all(spec.batch_range[0] <= b <= spec.batch_range[1] for b in batches)
    ratios = np.array(parts) / np.array(batches)
    assert np.all(np.abs(ratios - 1) <= spec.part_spread) and np.ptp(ratios) > 0


def test_sensor_chain_gain_offset_walk_outliers_drops():
    true = np.zeros((3, 400, 5000)) + np.array([2.0, 100.0, 1.0])[:, None, None]
    time = np.broadcast_to(np.linspace(0.0, 100.0, 5000), (400, 5000))
    chain = SensorModel(noise_std=(0.0, 0.0, 0.0), quantization=(0.0, 0.0, 0.0), gain=(1.02, 1.0, 1.0),
                        bias=(0.1, 0.0, -0.05), walk_std=(0.01, 0.0, 0.0))
    walk = np.zeros((400, 3))
    out, end = chain.measure(true, time, np.random.default_rng(0), walk=walk)
    assert out[0, :, 0] == pytest.approx(2.0 * 1.02 + 0.1)
    assert out[2].mean() == pytest.approx(1.0 - 0.05)
    assert end[:, 0].std() == pytest.approx(0.01 * np.sqrt(100.0), rel=0.1)  # a random walk: sigma sqrt(T)
    np.testing.assert_allclose(out[0, :, -1], 2.0 * 1.02 + 0.1 + end[:, 0])  # the walk reaches its end value
    assert np.all(end[:, 1:] == 0)
    spiky = SensorModel(noise_std=(0.0,), quantization=(0.0,), outlier_rate=1e-3, outlier_size=(5.0,),
                        channels=("torque",))
    sig = spiky.measure(np.ones((1, 1, 200_000)), np.zeros((1, 200_000)), np.random.default_rng(1))
    spikes = np.count_nonzero(np.abs(sig - 1.0) > 4.0)
    assert spikes == pytest.approx(200, rel=0.25)
    ramp = np.arange(100_000, dtype=float)[None, None]
    lossy = SensorModel(noise_std=(0.0,), quantization=(0.0,), dropout_rate=0.01, channels=("torque",))
    held = lossy.measure(ramp, np.zeros((1, 100_000)), np.random.default_rng(2))[0, 0]
    repeats = np.flatnonzero(np.diff(held) == 0)
    assert len(repeats) == pytest.approx(1000, rel=0.15) and np.all(np.diff(held) >= 0)  # the last reading held


def test_wear_shape_draw_keeps_the_taylor_life():
    law = STEEL.wear_law()
    shaped = episode(STEEL, tool=ToolDraws(wear_shape=(3.0, 0.3))).wear_law
    v, f, a = STEEL.spindle_speed * 0.01, STEEL.feed_per_tooth, STEEL.depth
    assert shaped.tool_life(v, f, a) == pytest.approx(law.tool_life(v, f, a), rel=1e-9)
    assert shaped.time_to(law.vb_limit, v, f, a) == pytest.approx(law.time_to(law.vb_limit, v, f, a), rel=1e-6)
    life = law.tool_life(v, f, a)
    assert abs(shaped.vb(0.5 * life, v, f, a) - law.vb(0.5 * life, v, f, a)) > 5e-6


def test_switches_and_draws_in_info():
    env = gym.make("CNCMill-v0", pass_budget=3)
    _, info = env.reset(seed=4)
    sc = info["scenario"]
    assert sc["realism"] == "shop" and all(sc[f"{e}_enabled"] for e in EFFECTS)
    assert 2e-6 <= sc["runout_offset"] <= 25e-6 and len(sc["edge_factors"]) == 4 and 10 <= sc["thermal_rise"] <= 25
    _, _, _, _, info = env.step(np.zeros(1, np.float32))
    assert info["scenario"]["part_strength"] != 1.0 and info["scenario"]["spindle_rise"] > 0
    clean = gym.make("CNCMill-v0", pass_budget=3, realism="clean")
    _, info = clean.reset(seed=4)
    assert not any(info["scenario"][f"{e}_enabled"] for e in EFFECTS) and info["scenario"]["runout_offset"] == 0.0
    # each effect alone, with its spread doubled (the robustness profile's cases)
    assert get_realism("shop").only("runout", 2.0).runout.offset_range == pytest.approx((0.0, 36.5e-6))
    with pytest.raises(ValueError, match="effect"):
        get_realism("shop").only("vibration")
    with pytest.raises(ValueError, match="enabled"):
        replace(REALISMS["shop"].runout, enabled="yes")


def test_shop_env_is_seeded_and_vector_equals_sync():
    kwargs = dict(pass_budget=4, wear_scale=30.0)
    a = gym.make("CNCMill-v0", **kwargs)
    b = gym.make("CNCMill-v0", **kwargs)
    oa, _ = a.reset(seed=9)
    ob, _ = b.reset(seed=9)
    for _ in range(3):
        oa, *_ = a.step(np.zeros(1, np.float32))
        ob, *_ = b.step(np.zeros(1, np.float32))
        np.testing.assert_array_equal(oa, ob)
    n = 3
    sync = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode="sync", **kwargs)
    native = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    np.testing.assert_array_equal(sync.reset(seed=5)[0], native.reset(seed=5)[0])
    ended = 0
    for _ in range(7):
        act = np.zeros((n, 1), np.float32)
        r1, r2 = sync.step(act), native.step(act)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_array_equal(x, y)
        ended += int(np.sum(r1[2] | r1[3]))
    assert ended >= n
