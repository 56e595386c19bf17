"""Channels are data (issue 28): a channel carries its true signal and whether a sensor chain
drifts on it, so a channel added to ``CHANNELS`` is sensed with no other change."""

import pickle

import numpy as np
import pytest

from cnc_gym.effects.realism import draw_tool, get_realism
from cnc_gym.machine import sensors
from cnc_gym.machine.sensors import CHANNELS, Channel, PassSignals, SensorModel
from cnc_gym.process.materials import get_material, get_tool
from cnc_gym.process.wear import nasa_steel_wear
from cnc_gym.machine.spindle import get_motor
from cnc_gym.shop.programs import block, feed_rate, slot_program
from cnc_gym.sim.simulator import MachiningSimulator, SimulationConfig

MM = 1e-3
TOOL = get_tool("carbide-4f-d10")


def _twice_the_torque(p: PassSignals) -> np.ndarray:
    return 2.0 * p.response.motor_torque


def _sim(channels):
    omega = 400.0
    program = slot_program(40 * MM, 20 * MM, 20 * MM, 2 * MM, TOOL.geometry.diameter,
                           feed_rate(0.05 * MM, TOOL.geometry.flutes, omega), omega, slots=1)
    noiseless = SensorModel((0.0,) * len(channels), (0.0,) * len(channels), channels=channels)
    return MachiningSimulator(program, block(40 * MM, 20 * MM, 20 * MM, 0.25 * MM), TOOL, get_material("C45"),
                              nasa_steel_wear(), get_motor("machining-centre"), sensors=noiseless,
                              config=SimulationConfig(channels=channels))


def test_a_new_channel_is_sensed_from_its_truth_function(monkeypatch):
    monkeypatch.setitem(CHANNELS, "torque_x2", Channel("torque_x2", "N m", "test: twice the drive torque", 0.0, 0.0,
                                                       _twice_the_torque))
    res = _sim(("torque", "torque_x2", "power")).run_pass(np.random.default_rng(3))
    torque, doubled, power = (res.signals[c][0] for c in ("torque", "torque_x2", "power"))
    np.testing.assert_allclose(res.true_signals["torque_x2"], 2.0 * res.true_signals["torque"], rtol=1e-12)
    assert np.abs(torque).max() > 0.1  # a real cut
    np.testing.assert_allclose(doubled, 2.0 * torque, rtol=1e-12, atol=1e-12)
    # the built-in power channel is V i of the drive: P = V i >= the mechanical power T omega
    mech = res.true_torque[0] * res.true_speed[0]
    assert np.mean(power) >= np.mean(mech) > 0


def test_each_builtin_channel_reads_its_own_signal():
    res = _sim(("torque", "speed", "current")).run_pass(np.random.default_rng(0))
    np.testing.assert_allclose(res.signals["torque"], res.true_torque, rtol=1e-12)
    np.testing.assert_allclose(res.signals["speed"], res.true_speed, rtol=1e-12)
    np.testing.assert_allclose(res.signals["current"], res.true_current, rtol=1e-12)


def test_drift_is_the_channels_flag_not_its_name(monkeypatch):
    """The shop's sensor effect gives a gain and an offset exactly to the channels that drift."""
    assert not CHANNELS["speed"].drifts and CHANNELS["torque"].drifts
    monkeypatch.setitem(CHANNELS, "encoder_b", Channel("encoder_b", "rad/s", "test: a second encoder", 0.05, 0.02,
                                                       CHANNELS["speed"].truth, drifts=False))
    draws = draw_tool(get_realism("shop"), np.random.default_rng(1), ("torque", "encoder_b", "speed", "current"))
    gain, offset = draws.sensor_gain, draws.sensor_offset
    assert gain[1] == 1.0 and offset[1] == 0.0 and gain[2] == 1.0 and offset[2] == 0.0
    assert gain[0] != 1.0 and offset[0] != 0.0 and gain[3] != 1.0


def test_channels_pickle_and_refuse_bad_fields():
    assert pickle.loads(pickle.dumps(CHANNELS["feed_current_y"])) == CHANNELS["feed_current_y"]
    with pytest.raises(ValueError, match="truth"):
        Channel("x", "A", "test", 0.0, 0.0, truth=3.0)
    with pytest.raises(ValueError, match="drifts"):
        Channel("x", "A", "test", 0.0, 0.0, _twice_the_torque, drifts="no")
    with pytest.raises(ValueError, match="noise_std"):
        Channel("x", "A", "test", -1.0, 0.0, _twice_the_torque)
    assert sensors.check_channels(("torque",)) == ("torque",)
