"""The recording chain (cnc_gym.machine.acquisition): textbook first-order low-pass, exact decimation."""

import numpy as np
import pytest

from cnc_gym.machine.acquisition import ACQUISITIONS, Acquisition, get_acquisition


def test_step_response_is_the_first_order_exponential():
    acq = Acquisition("x", rate=1000.0, tau=0.05)
    fs = 5000.0
    x = np.r_[np.zeros(100), np.ones(2000)]
    y = acq.record(x, fs)
    # eq. A1 at 5 kHz from the step: y after k samples = 1 - a^(k+1); kept every 5th sample
    a = np.exp(-1.0 / (fs * 0.05))
    k = np.arange(100, 2100, 5) - 100
    assert np.allclose(y[20:], 1.0 - a ** (k + 1), rtol=0, atol=1e-12)
    assert y[:20].tolist() == [0.0] * 20
    # after one tau (250 samples) the step has risen 1 - 1/e to within the discretisation
    assert y[20 + 50] == pytest.approx(1.0 - np.exp(-1.0), abs=2e-3)


def test_sinusoid_is_attenuated_by_the_gain():
    acq = get_acquisition("nasa")
    fs = 5000.0
    t = np.arange(int(20 * fs)) / fs
    for f in (2.0, 15.16, 90.95):
        y = acq.record(np.sin(2 * np.pi * f * t), fs)
        amplitude = np.sqrt(2.0) * y[y.size // 2:].std()  # past the start-up transient
        assert amplitude == pytest.approx(float(acq.gain(f)), rel=0.02)
    # the corner frequency 1 / (2 pi tau) passes 1 / sqrt(2)
    assert float(acq.gain(1.0 / (2 * np.pi * acq.tau))) == pytest.approx(2 ** -0.5)
    # the inverse: the tau whose gain at f is g
    tau = Acquisition.tau_for_gain(0.1, 91.0)
    assert float(Acquisition("t", 250.0, tau).gain(91.0)) == pytest.approx(0.1, rel=1e-12)
    assert Acquisition.tau_for_gain(1.0, 91.0) is None


def test_steady_state_start_constant_and_batch_shapes():
    acq = ACQUISITIONS["nasa"]
    x = np.full((3, 2, 5000), 7.0)
    y = acq.record(x, 5000.0)
    assert y.shape == (3, 2, 250) and np.allclose(y, 7.0, rtol=0, atol=1e-12)  # no start-up transient
    assert Acquisition("raw", 250.0).record(np.arange(20.0), 5000.0).tolist() == [0.0]  # tau 0: plain sampling
    assert Acquisition("raw", 250.0).record(np.arange(40.0), 5000.0).tolist() == [0.0, 20.0]


def test_channels_get_the_mains_line_after_the_filter():
    acq = get_acquisition("nasa")
    fs = 5000.0
    x = np.full(5 * int(fs), 1.4)
    out = acq.record_channels({"current": x, "torque": x}, fs)
    assert out["t"].tolist() == (np.arange(1250) / 250.0).tolist()
    assert np.allclose(out["torque"], 1.4, rtol=0, atol=1e-12)  # the line is on the current only
    line = out["current"] - 1.4
    # 60 Hz sampled at 250 Hz over 5 s (300 whole periods): its RMS is the preset's 0.087 A
    assert np.sqrt(np.mean(line ** 2)) == pytest.approx(0.087, rel=1e-9)
    spectrum = np.abs(np.fft.rfft(line))
    assert np.fft.rfftfreq(line.size, 1 / 250.0)[np.argmax(spectrum)] == pytest.approx(60.0)
    assert Acquisition("raw", 250.0).record_channels({"current": x}, fs)["current"].tolist() == [1.4] * 1250
    assert get_acquisition(acq) is acq


def test_refusals_name_the_field():
    with pytest.raises(ValueError, match="hum must be non-negative, got -0.1"):
        Acquisition("x", rate=250.0, hum=-0.1)
    with pytest.raises(ValueError, match="hum_frequency=130"):
        Acquisition("x", rate=250.0, hum_frequency=130.0)
    with pytest.raises(ValueError, match="hum_channels"):
        Acquisition("x", rate=250.0, hum_channels="current")
    with pytest.raises(ValueError, match="hum_channels.*'Current'"):
        Acquisition("x", rate=250.0, hum_channels=("Current",))  # a typo is refused, not ignored
    with pytest.raises(ValueError, match="hum_channels"):
        Acquisition("x", rate=250.0, hum_channels=5)
    with pytest.raises(ValueError, match="signals\\['current'\\]"):
        Acquisition("x", rate=250.0).record_channels({"current": np.r_[1.0, np.nan]}, 500.0)
    with pytest.raises(ValueError, match="signals must be"):
        Acquisition("x", rate=250.0).record_channels({}, 5000.0)
    with pytest.raises(ValueError, match="rate"):
        Acquisition("x", rate=0.0)
    with pytest.raises(ValueError, match="tau"):
        Acquisition("x", rate=250.0, tau=-1.0)
    with pytest.raises(ValueError, match="integer multiple"):
        Acquisition("x", rate=250.0).record(np.ones(100), 1000.5)
    with pytest.raises(ValueError, match="integer multiple"):
        Acquisition("x", rate=250.0).record(np.ones(100), 100.0)
    with pytest.raises(ValueError, match="signal"):
        Acquisition("x", rate=250.0).record(np.r_[1.0, np.nan], 500.0)
    with pytest.raises(ValueError, match="acquisition must be one of"):
        get_acquisition("phm")
