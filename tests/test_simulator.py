"""The machining simulator: reproducibility, batching, wear carry-over, energy consistency,
run-to-failure, sensors, the thesis's load model and the NASA current range."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc_gym.process.materials import get_material, get_tool
from cnc_gym.shop.programs import block, feed_rate, slot_program, thesis_program, thesis_stock
from cnc_gym.sim.simulator import NOISELESS, MachiningSimulator, SensorModel, SimulationConfig
from cnc_gym.machine.spindle import get_motor
from cnc_gym.process.wear import nasa_cast_iron_wear, nasa_steel_wear

MM = 1e-3
TOOL = get_tool("carbide-4f-d10")
OMEGA = 400.0  # 3820 rpm: v_c = 120 m/min with the 10 mm cutter
TOP = 20 * MM


def small_sim(n=1, materials=None, sensors=SensorModel(), rate_multiplier=1.0, initial_vb=0.0, depth=2 * MM,
              f_z=0.05 * MM, omega=OMEGA, slots=2, length=40 * MM, motor="machining-centre"):
    program = slot_program(length, 20 * MM, TOP, depth, TOOL.geometry.diameter,
                           feed_rate(f_z, TOOL.geometry.flutes, omega), omega, slots=slots)
    stock = block(length, 20 * MM, TOP, 0.25 * MM)
    materials = materials or get_material("C45")
    return MachiningSimulator(program, stock, TOOL, materials, nasa_steel_wear(), get_motor(motor), n_machines=n,
                              sensors=sensors, rate_multiplier=rate_multiplier, initial_vb=initial_vb)


FIELDS = ("torque", "speed", "current", "true_torque", "load_torque", "vb", "contact", "depth", "tangential")


def test_same_seed_gives_bit_identical_passes():
    runs = []
    for _ in range(2):
        sim = small_sim()
        rng = np.random.default_rng(42)
        runs.append([sim.run_pass(rng) for _ in range(2)])
    for a, b in zip(*runs):
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    other = small_sim().run_pass(np.random.default_rng(43))
    assert not np.array_equal(other.torque, runs[0][0].torque)  # the noise does depend on the seed


def test_batch_equals_separate_runs():
    materials = [get_material("C45"), get_material("GG25"), get_material("C45")]
    sensors = [SensorModel(), NOISELESS, SensorModel(noise_std=(0.1, 0.1, 0.1), bias=(0.2, 0.0, 0.1))]
    multipliers = [0.8, 1.0, 1.3]
    vb0 = [0.0, 20e-6, 5e-6]
    batch = small_sim(3, materials, sensors, multipliers, vb0)
    rngs = [np.random.default_rng(s) for s in (1, 2, 3)]
    out = [batch.run_pass(rngs) for _ in range(2)]
    for k in range(3):
        single = small_sim(1, materials[k], sensors[k], multipliers[k], vb0[k])
        rng = np.random.default_rng(k + 1)
        for res in out:
            one = single.run_pass(rng)
            for name in FIELDS:
                np.testing.assert_array_equal(getattr(res, name)[k], getattr(one, name)[0], err_msg=name)


def test_wear_carries_over_and_shows_in_the_signals():
    sim = small_sim(rate_multiplier=40.0)  # fast-wearing tool, to see the trend in two passes
    rng = np.random.default_rng(0)
    first, second = sim.run_pass(rng), sim.run_pass(rng)
    assert np.all(np.diff(first.vb[0]) >= 0) and first.vb[0, -1] > 0
    assert second.vb[0, 0] == first.vb[0, -1]  # the pass starts in air: nothing is lost in between
    assert second.vb[0, -1] > first.vb[0, -1]
    s1, s2 = first.summary(), second.summary()
    assert s2["mean_torque_in_cut"][0] > s1["mean_torque_in_cut"][0]
    assert s2["mean_current_in_cut"][0] > s1["mean_current_in_cut"][0]
    assert 0 < s1["tool_life_used_end"][0] < s2["tool_life_used_end"][0]


def test_energy_and_current_consistency():
    """At constant commanded speed the mean motor torque over a pass equals the mean load plus
    friction within 1 %, and the current is torque / k_t plus the friction current."""
    sim = small_sim(sensors=NOISELESS)
    res = sim.run_pass(np.random.default_rng(0))
    motor = sim.motor
    friction = motor.viscous_friction * res.true_speed[0] + motor.coulomb_friction
    assert res.true_torque[0].mean() == pytest.approx((res.load_torque[0] + friction).mean(), rel=0.01)
    cut = res.contact[0]
    expected = (res.load_torque[0, cut].mean() + friction[cut].mean()) / motor.torque_constant
    assert res.true_current[0, cut].mean() == pytest.approx(expected, rel=0.01)
    assert np.abs(res.true_speed[0] - OMEGA).max() < 0.005 * OMEGA  # the drive holds the speed
    assert not res.saturated[0] and not res.stalled[0]


def test_material_is_removed_and_a_new_part_follows_the_program():
    sim = small_sim(slots=1)
    rng = np.random.default_rng(0)
    first = sim.run_pass(rng)
    assert first.removed_volume[0] == pytest.approx(40 * MM * TOOL.geometry.diameter * 2 * MM, rel=0.03)
    second = sim.run_pass(rng)  # a fresh part: the same cut again, not air
    assert second.removed_volume[0] == pytest.approx(first.removed_volume[0], rel=1e-9)
    assert second.contact.sum() == first.contact.sum()


def test_run_to_failure_reaches_the_vb_limit(capsys):
    sim = small_sim(n=2, rate_multiplier=[300.0, 500.0])
    run = sim.run_to_failure([np.random.default_rng(1), np.random.default_rng(2)], max_passes=40, progress=True)
    assert np.all(run.failed_at_pass >= 0)
    assert run.failed_at_pass[1] <= run.failed_at_pass[0]  # the faster-wearing tool fails first
    vb = run.summaries["vb_end"]
    assert vb[run.failed_at_pass[0], 0] >= TOOL.vb_limit > vb[run.failed_at_pass[0] - 1, 0]
    assert np.all(np.diff(vb, axis=0) >= 0)
    per_pass = sim.program.passes[0].sample(sim.config.sample_rate).t.size
    assert run.samples == vb.shape[0] * per_pass  # every sample of every pass was computed
    assert run.simulated_time == pytest.approx(run.samples / sim.config.sample_rate, rel=1e-12)
    assert "passes" in capsys.readouterr().err  # the tqdm bar


def test_sensor_model_noise_quantisation_bias_drift():
    model = SensorModel(noise_std=(0.5, 0.0, 0.0), quantization=(0.0, 0.1, 0.0), bias=(0.0, 0.0, 1.0), drift=(0.0, 0.0, 0.01))
    true = np.stack([np.zeros((1, 20000)), np.full((1, 20000), 200.04), np.zeros((1, 20000))])
    time = np.linspace(0, 100, 20000)[None]
    out = model.measure(true, time, np.random.default_rng(0))
    assert out[0].std() == pytest.approx(0.5, rel=0.03)
    np.testing.assert_allclose(out[1], 200.0)  # quantised to 0.1 rad/s steps
    np.testing.assert_allclose(out[2], 1.0 + 0.01 * time)
    with pytest.raises(ValueError, match="noise_std"):
        SensorModel(noise_std=(-1.0, 0.0, 0.0))


def test_thesis_load_model_run():
    """The thesis's 2-D trajectory (Table 4.1) into an inclined stock with its beta model:
    contact from the start, penetration falling from 0.25 s on, beta above beta_0 while cutting
    and rising between 0.2 and 0.4 s although the penetration falls (thesis sec. 5.5)."""
    tool = get_tool("thesis-d20")
    sim = MachiningSimulator(thesis_program(200.0), thesis_stock(), tool, get_material("C45"), nasa_steel_wear(),
                             get_motor("thesis"), config=SimulationConfig(load_model="thesis"), sensors=NOISELESS)
    res = sim.run_pass(np.random.default_rng(0))
    cut = res.contact[0]
    assert cut[1:].all()
    depth, beta, t = res.depth[0], res.beta[0], res.t
    assert depth[1] == pytest.approx(0.02, abs=1e-4) and depth[-1] < 0.015  # cm-scale penetration, falling
    window = (t > 0.26) & (t < 0.4)
    assert np.all(np.diff(depth[window]) <= 0) and depth[window][-1] < depth[window][0]
    assert beta[window][-1] > beta[window][0]  # the thesis's wear term wins over the falling dh
    assert np.all(beta[cut] > sim.motor.viscous_friction)
    assert np.all(np.isfinite(res.true_torque))


def test_nasa_case_1_current():
    """NASA milling case 1 (cast iron, 70 mm face mill with 6 inserts, a_p 1.5 mm, 0.5 mm/rev,
    200 m/min) on the calibrated MC-510V spindle: mean in-cut current 7.03 A measured (run 1,
    mill_case1_runs1-2.mat). The calibration used this number, so this checks the chain."""
    tool = get_tool("face-mill-70-6")
    omega = 200.0 / 60.0 / tool.geometry.radius  # 200 m/min
    feed = 0.5 * MM * omega / (2 * np.pi)
    length = 120 * MM
    program = slot_program(length, 70 * MM, TOP, 1.5 * MM, tool.geometry.diameter, feed, omega, slots=1)
    stock = block(length, 70 * MM, TOP, 0.5 * MM)
    # a fresh tool, as the calibration's model torque assumed: the wear rate is held near 0
    # (the calibrated break-in would wear ~50 um within this 16 s pass)
    sim = MachiningSimulator(program, stock, tool, get_material("nasa-cast-iron"),
                             nasa_cast_iron_wear(), get_motor("nasa-mc510v"), sensors=NOISELESS, rate_multiplier=1e-9)
    res = sim.run_pass(np.random.default_rng(0))
    # full immersion: the whole leading half in the stock, centre x in [0, L - R]
    steady = (res.position[:, 0] > 10 * MM) & (res.position[:, 0] < length - tool.geometry.radius - 5 * MM)
    assert res.true_current[0, steady].mean() == pytest.approx(7.03, rel=0.05)
    steel = MachiningSimulator(program, stock, tool, get_material("nasa-steel"),
                               nasa_steel_wear(), get_motor("nasa-mc510v"), sensors=NOISELESS).run_pass(np.random.default_rng(0))
    assert 5.0 < steel.true_current[0, steady].mean() < 9.0


@pytest.mark.slow
@settings(max_examples=6, deadline=None)
@given(
    depth=st.floats(0.3 * MM, 6 * MM),
    f_z=st.floats(0.01 * MM, 0.15 * MM),
    omega=st.floats(150.0, 440.0),
    material=st.sampled_from(["C45", "GG25", "AlMg", "brass"]),
    vb0=st.floats(0.0, 0.2 * MM),
)
def test_property_no_nan_over_random_programs(depth, f_z, omega, material, vb0):
    sim = small_sim(materials=get_material(material), depth=depth, f_z=f_z, omega=omega, slots=1, length=20 * MM,
                    initial_vb=vb0)
    res = sim.run_pass(np.random.default_rng(0))
    for name in FIELDS + ("beta", "tool_life_used", "voltage"):
        assert np.all(np.isfinite(getattr(res, name))), name
    assert np.all(res.vb >= vb0 * (1 - 1e-9) - 1e-15) and np.all(res.load_torque >= 0)


def test_bad_input():
    sim = small_sim()
    with pytest.raises(ValueError, match="rng"):
        sim.run_pass(42)
    with pytest.raises(ValueError, match="tools"):
        MachiningSimulator(sim.program, sim.stock, [TOOL, get_tool("carbide-4f-d20")], get_material("C45"),
                           nasa_steel_wear(), get_motor("machining-centre"), n_machines=2)
    with pytest.raises(ValueError, match="load_model"):
        SimulationConfig(load_model="magic")
    with pytest.raises(ValueError, match="rate_multiplier"):
        small_sim(rate_multiplier=-1.0)
    with pytest.raises(ValueError, match="no-load speed"):
        small_sim(omega=480.0)


def test_machine_preset_poses_the_stock():
    from cnc_gym.machine.kinematics import workpiece_chain
    from cnc_gym.sim.simulator import Machine, get_machine

    base = get_machine("machining-centre")
    tilted = Machine("tilted", base.motor, workpiece_joints=(0.02, 0.0, 0.3))
    sim = small_sim()
    posed = MachiningSimulator(sim.program, sim.stock, TOOL, get_material("C45"), nasa_steel_wear(), tilted)
    res = posed.run_pass(np.random.default_rng(0))
    pose = workpiece_chain(0.10, 0.05, 0.05).fkine([0.02, 0.0, 0.3])
    np.testing.assert_allclose(res.position_base, res.position @ pose[:3, :3].T + pose[:3, 3], atol=1e-15)
    plain = sim.run_pass(np.random.default_rng(0))
    np.testing.assert_array_equal(res.true_torque, plain.true_torque)  # the pose moves the part, not the cut
    with pytest.raises(KeyError, match="machining-centre"):
        get_machine("lathe")


def test_side_program_is_up_milling_at_the_given_radial_depth():
    from cnc_gym.process.contact import engagement_profile
    from cnc_gym.shop.programs import side_program

    a_e, d = 2 * MM, TOOL.geometry.diameter
    prog = side_program(40 * MM, 20 * MM, TOP, 3 * MM, a_e, d, 0.01, OMEGA, passes=3)
    zmap = block(40 * MM, 20 * MM, TOP, 0.1 * MM)
    for tp in prog.passes:
        cut = tp.segments[1].trajectory.path
        mid = cut.point(cut.length / 2)
        prof = engagement_profile(zmap, TOOL.geometry, [mid[:2]], [mid[2]], [cut.direction[:2]])
        assert prof.entry[0, 0] == 0.0
        assert prof.exit[0, 0] == pytest.approx(np.arccos(1 - 2 * a_e / d), abs=0.06)
        from cnc_gym.process.contact import cut_line
        cut_line(zmap, TOOL.geometry, cut.p_start[:2], cut.p_end[:2], cut.p_start[2])


@pytest.mark.slow
def test_a_job_of_the_mix_cuts_as_its_own_program():
    """Each job of a mix engages its own a_p: the edge cloud is sliced per program (a cloud
    sliced over the deepest job's 8 mm engaged slot-light's 2 mm as 1.6 mm, -20 %)."""
    from dataclasses import replace as _replace

    from cnc_gym.shop.scenarios import build_simulator, episode, get_scenario

    mix = get_scenario("job-shop")
    for j, job in enumerate(mix.job_scenarios()):
        alone = build_simulator(job, [episode(job, noise=0.0)])
        inside = build_simulator(mix, [_replace(episode(mix, noise=0.0), job=j)])
        a, b = (sim.run_pass([np.random.default_rng(0)]) for sim in (alone, inside))
        np.testing.assert_allclose(b.tangential, a.tangential, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(b.true_torque, a.true_torque, rtol=1e-9, atol=1e-12)


def test_a_batch_uses_the_part_cache_and_equals_its_machines_alone():
    """Machines on one part share its engagement profile and cut (computed once, ``_parts``);
    each machine of a batch of 5 (two engagement chunks) gives what it gives alone."""
    from cnc_gym.effects.realism import get_realism
    from cnc_gym.shop.scenarios import build_simulator, draw_episode, get_scenario

    sc = get_scenario("steel-slot")
    episodes = [draw_episode(sc, np.random.default_rng(s), True, 1.0, get_realism("shop")) for s in range(5)]
    batch = build_simulator(sc, episodes, realism="shop")
    alone = [build_simulator(sc, [p], realism="shop") for p in episodes]
    for _ in range(2):
        res = batch.run_pass([np.random.default_rng(10 + k) for k in range(5)])
        singles = [sim.run_pass([np.random.default_rng(10 + k)]) for k, sim in enumerate(alone)]
        assert batch._parts, "the part cache was not used"
        for k, one in enumerate(singles):
            np.testing.assert_array_equal(res.torque[k], one.torque[0])
            np.testing.assert_array_equal(res.vb[k], one.vb[0])


def test_segment_plans_tile_the_pass_or_refuse():
    """The simulator allocates depth, VB and the wear clock uninitialised and writes them
    segment by segment: a plan whose segments do not tile the pass is refused."""
    from types import SimpleNamespace

    from cnc_gym.sim.pass_plan import segment_plans
    from cnc_gym.process.trajectory import CUT

    seg = SimpleNamespace(kind=CUT)
    toolpath = SimpleNamespace(segments=[seg, seg])
    pos = np.column_stack([np.linspace(0, 4e-3, 6), np.zeros(6), np.zeros(6)])
    vel = np.tile([0.01, 0.0, 0.0], (6, 1))
    whole = SimpleNamespace(t=np.arange(6) * 2e-4, segment=np.array([0, 0, 0, 1, 1, 1]), position=pos, velocity=vel)
    plans = segment_plans(whole, toolpath, flutes=4, omega=200.0, resolution=1e-3)
    assert [(p.cols.start, p.cols.stop) for p in plans] == [(0, 3), (3, 6)]
    np.testing.assert_allclose(plans[0].feed_per_tooth, 0.01 * 2 * np.pi / (4 * 200.0))  # f_z = v 2 pi / (F omega)
    short = SimpleNamespace(t=np.arange(7) * 2e-4, segment=whole.segment, position=pos, velocity=vel)
    with pytest.raises(RuntimeError, match=r"do not tile the pass's 7 samples"):
        segment_plans(short, toolpath, flutes=4, omega=200.0, resolution=1e-3)
