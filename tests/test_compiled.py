"""The compiled physics core against the numpy oracle of cnc-gym 0.1 (tests/oracle/).

Each kernel is compared on random inputs; the whole pipeline on every scenario, clean and
shop, over whole tool lives (features and VB within 1e-9 relative).
"""

import numpy as np
import pytest

from cnc_gym.machine.spindle import MOTORS, SpindleDrive
from oracle.spindle import OracleDrive

SAMPLES = 6000


def _rel(a, b):
    scale = np.maximum(np.abs(b).max(axis=tuple(range(b.ndim - 1)) if b.ndim > 1 else None), 1e-300)
    return np.abs(a - b).max(axis=tuple(range(a.ndim - 1)) if a.ndim > 1 else None) / scale


@pytest.mark.parametrize("motor", sorted(MOTORS))
def test_closed_loop_equals_the_modal_filters(motor):
    m = MOTORS[motor]
    drive = SpindleDrive.design(m, 5000.0, contact_damping=m.design_load / 300.0)
    rng = np.random.default_rng(1)
    omega = min(300.0, 0.5 * m.no_load_speed)
    load = m.design_load * (1 + 0.3 * rng.standard_normal((3, SAMPLES)))
    contact = np.zeros((3, SAMPLES), bool)
    contact[:, 1000:5000] = True
    contact[1, 2000:2050] = False  # a machine whose contact switches elsewhere
    x0 = drive.equilibrium(np.full(3, omega)) * (1 + 0.01 * rng.standard_normal((3, 5)))
    inputs = np.stack([np.full((3, SAMPLES), omega), load + m.coulomb_friction], axis=-1)
    outputs, final = drive._loop(inputs[..., 0], inputs[..., 1], contact, x0)
    out = np.stack(outputs, axis=-1)
    ref, ref_final = OracleDrive(drive)._linear(inputs, contact, x0)
    # the oracle filters modes (eigen-decomposition), the kernel recurs on the states:
    # the same linear map, rounded differently
    assert np.all(_rel(out, ref) < 1e-9), _rel(out, ref)
    np.testing.assert_allclose(final, ref_final, rtol=1e-9, atol=1e-9 * np.abs(ref_final).max())


@pytest.mark.slow
def test_limited_loop_equals_the_numpy_stepwise_loop_bit_for_bit():
    m = MOTORS["machining-centre"]
    drive = SpindleDrive.design(m, 5000.0)
    contact = np.zeros((2, SAMPLES), bool)
    contact[:, 500:] = True
    load = np.stack([np.full(SAMPLES, 0.5 * m.max_torque), np.full(SAMPLES, 3.0 * m.max_torque)])  # second stalls
    inputs = np.stack([np.full((2, SAMPLES), 400.0), load + m.coulomb_friction], axis=-1)
    x0 = drive.equilibrium(np.full(2, 100.0))  # a speed step too: the limits bite
    out, final, stalled = drive._stepwise(inputs, contact, x0)
    ref, ref_final, ref_stalled = OracleDrive(drive)._stepwise(inputs, contact, x0)
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_array_equal(final, ref_final)
    assert stalled.tolist() == ref_stalled.tolist() == [False, True]


def test_sensor_chain_equals_the_numpy_chain_bit_for_bit():
    from cnc_gym.machine.sensors import SensorModel
    from oracle.sensors import measure

    chain = SensorModel.for_channels(("torque", "speed", "current"), gain=(1.01, 1.0, 0.99), bias=(0.1, 0.0, 0.2),
                                     drift=(1e-3, 0.0, 0.0), walk_std=(0.01, 0.0, 0.02), outlier_rate=2e-3,
                                     outlier_size=(5.0, 1.0, 2.0), dropout_rate=1e-2)
    true = 50 + 10 * np.random.default_rng(0).standard_normal((3, 2, SAMPLES))
    time = 100 + np.arange(SAMPLES)[None] / 5000.0 + np.array([[0.0], [7.0]])
    walk = np.array([[0.1, 0.0, 0.3], [-0.2, 0.0, 0.1]])
    rng, ref_rng = np.random.default_rng(5), np.random.default_rng(5)
    out, walk_end = chain.measure(true, time, rng, walk=walk)
    ref, ref_walk = measure(chain, true, time, ref_rng, walk=walk)
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_array_equal(walk_end, ref_walk)
    assert rng.random() == ref_rng.random()  # the Generator is left in the same state
    assert not np.array_equal(out[0], true[0])  # the chain did something
    plain = SensorModel.for_channels(("torque", "speed", "current"))
    np.testing.assert_array_equal(plain.measure(true, time, np.random.default_rng(2)),
                                  measure(plain, true, time, np.random.default_rng(2)))


def test_sensor_chains_of_a_batch_are_each_machine_alone():
    """measure_machines: machines with different chains in one call give what each gives
    alone with its seed (and machine 1's seed changes only machine 1's numbers)."""
    from cnc_gym.machine.sensors import SensorModel, measure_machines

    names = ("torque", "speed", "current")
    chains = [SensorModel.for_channels(names, walk_std=(0.01, 0.0, 0.02), outlier_rate=2e-3, outlier_size=(5.0, 1.0, 2.0),
                                       dropout_rate=1e-2),
              SensorModel.for_channels(names, noise_scale=2.0, gain=(1.02, 1.0, 0.98)),
              SensorModel.for_channels(names)]
    true = 50 + 10 * np.random.default_rng(0).standard_normal((3, 3, SAMPLES))
    time = 100 + np.arange(SAMPLES)[None] / 5000.0 + np.array([[0.0], [7.0], [3.0]])
    walk = np.array([[0.1, 0.0, 0.3], [-0.2, 0.0, 0.1], [0.0, 0.0, 0.0]])
    seeds = np.array([11, 12, 13], dtype=np.uint64)
    batch, end = measure_machines(chains, true, time, seeds, walk=walk)
    for k in range(3):
        alone, alone_end = measure_machines([chains[k]], true[:, k : k + 1], time[k : k + 1], seeds[k : k + 1],
                                            walk=walk[k : k + 1])
        np.testing.assert_array_equal(batch[:, k : k + 1], alone)
        np.testing.assert_array_equal(end[k : k + 1], alone_end)
    other, _ = measure_machines(chains, true, time, np.array([11, 99, 13], dtype=np.uint64), walk=walk)
    assert np.array_equal(other[:, [0, 2]], batch[:, [0, 2]]) and not np.array_equal(other[:, 1], batch[:, 1])
    assert end[0, 0] != walk[0, 0] and end[1, 0] == walk[1, 0]  # only a chain with a walk walks
    with pytest.raises(ValueError, match="seeds"):
        measure_machines(chains, true, time, np.array([1, 2, 3]))


def test_features_equal_the_numpy_features():
    from cnc_gym.machine.features import PartConditions, pass_features
    from oracle.features import pass_features as reference

    class Pass:  # what pass_features reads of a PassResult
        def __init__(self, signals, contact, programmed_cut):
            self.signals, self.contact, self.programmed_cut = signals, contact, programmed_cut

        def signal(self, name):
            return self.signals[name]

    rng = np.random.default_rng(4)
    contact = np.zeros((3, SAMPLES), bool)
    contact[0, 500:5000] = True
    contact[1, 800:5200] = True  # row 2 never touches: the programmed cut is used
    programmed = np.zeros(SAMPLES, bool)
    programmed[600:5500] = True
    t = np.arange(SAMPLES) / 5000.0
    signals = {name: scale * (1 + 0.1 * np.sin(2 * np.pi * 40 * t) + 0.01 * rng.standard_normal((3, SAMPLES)))
               for name, scale in (("torque", 20.0), ("speed", 400.0), ("current", 30.0))}
    part = PartConditions(400.0, 2e-3, 2e-3, 10e-3, 1, "slot", 4)
    res = Pass(signals, contact, programmed)
    got = pass_features(res, [0, 1, 2], part, [1.0, 2.0, 3.0], 5000.0)
    ref = reference(res, [0, 1, 2], part, [1.0, 2.0, 3.0], 5000.0)
    np.testing.assert_allclose(got, ref, rtol=1e-11, atol=0)
    assert np.all(got[:, 4] > 0)


#: Wear-rate factors that end a life within ~40 passes (nasa-steel's passes are long).
WEAR_SCALE = {"nasa-steel": 2.0, "job-shop": 5.0, "nasa-cast-iron": 8.0}  # job-shop: its contour part wears ~25 µm a part (issue 14); nasa-cast-iron: its 178 mm pass ~60 µm


def _life(scenario, realism, seed, steps):
    """The float64 features of every pass (``pass_features`` as the env calls it) and the VB
    after each step of one tool life under random actions."""
    import gymnasium as gym

    import cnc_gym.envs.core as env_module

    features = []
    inner = env_module.pass_features

    def record(*args, **kwargs):
        out = inner(*args, **kwargs)
        features.append(out.copy())
        return out

    env_module.pass_features = record
    try:
        env = gym.make("CNCMill-v0", scenario=scenario, realism=realism, wear_scale=WEAR_SCALE.get(scenario, 25.0),
                       pass_budget=steps)
        _, info = env.reset(seed=seed)
        vb = [info["vb"]]
        rng = np.random.default_rng(seed)
        for _ in range(steps):
            _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            vb.append(info["vb"])
            if terminated or truncated:
                break
        env.close()
    finally:
        env_module.pass_features = inner
    steps_run = len(vb) - 1  # the last calls are the steps' (the env's bounds may call it first, once per process)
    return np.concatenate(features)[-steps_run:], np.array(vb)


@pytest.mark.parametrize("scenario, realism", [
    # the default run: one scenario with edge forces and the thesis model; the rest are slow
    ("aluminium-side", "clean"), ("thesis", "clean"), ("thesis", "shop"),
    *(pytest.param(s, r, marks=pytest.mark.slow) for s, r in [
        ("steel-slot", "clean"), ("steel-slot", "shop"), ("aluminium-side", "shop"), ("nasa-cast-iron", "clean"),
        ("nasa-cast-iron", "shop"), ("nasa-steel", "clean"), ("nasa-steel", "shop"), ("job-shop", "clean"),
        ("job-shop", "shop")]),
])
def test_whole_life_equals_the_numpy_oracle(scenario, realism):
    """A tool life (to the VB limit or 40 passes; wear x25, x2 for nasa-steel) on the compiled core and on the
    numpy oracle of every stage: observations (the features) and VB within 1e-9."""
    from oracle.pipeline import numpy_oracle

    feats, vb = _life(scenario, realism, 3, 40)
    with numpy_oracle() as calls:
        ref_feats, ref_vb = _life(scenario, realism, 3, 40)
    # the oracle ran, every stage of it (the thesis's beta model has no edge forces)
    stages = ("spindle", "sensors", "features") + (() if scenario == "thesis" else ("engagement", "forces"))
    assert all(calls[stage] >= len(vb) - 1 for stage in stages), dict(calls)
    assert feats.shape == ref_feats.shape and len(vb) > 5
    # each feature relative to its largest value over the life (a feature near zero on one
    # pass, e.g. an energy, is compared at the scale it has)
    error = np.abs(feats - ref_feats).max(axis=0) / np.maximum(np.abs(ref_feats).max(axis=0), 1e-300)
    assert np.all(error <= 1e-9), (error.max(), int(error.argmax()))
    np.testing.assert_allclose(vb, ref_vb, rtol=1e-9, atol=0)
    assert vb[-1] > vb[0]  # the tool wore


def test_a_kernel_that_cannot_build_raises_a_clear_error():
    from cnc_gym._util.jit import KernelBuildError, kernel

    @kernel
    def broken(x):  # pragma: no cover - never compiles: arrays have no such attribute
        return x.not_an_attribute

    with pytest.raises(KernelBuildError, match=r"broken failed to build \(numba .*numpy"):
        broken(np.zeros(3))


def test_kernels_record_their_first_call_and_load_from_the_disk_cache():
    """Every kernel of the core is compiled with cache=True (machine code on disk, so a new
    process loads it instead of compiling) and its first call's time is recorded."""
    import cnc_gym.process.contact as contact
    import cnc_gym.process.cutting as cutting
    import cnc_gym.machine.features as features
    import cnc_gym.machine.noise as noise
    import cnc_gym.machine.sensors as sensors
    import cnc_gym.machine.spindle as spindle
    from cnc_gym._util.jit import compile_times

    kernels = [contact._sample_moments, contact._build_tables, cutting._edge_forces, spindle._closed_loop,
               spindle._limited_loop, spindle._extremes, sensors._sensor_chain, noise._fill, contact._combine, features._channel_statistics]
    assert all(k.compiled._cache.__class__.__name__ == "FunctionCache" for k in kernels)
    test_features_equal_the_numpy_features()  # makes sure one kernel ran in this process
    times = compile_times()
    assert times["cnc_gym.machine.features._channel_statistics"] > 0
    # only the first call is timed: running the kernels again records nothing more
    test_features_equal_the_numpy_features()
    assert compile_times() == times
    times.clear()  # a copy: the record stays
    assert compile_times()["cnc_gym.machine.features._channel_statistics"] > 0
