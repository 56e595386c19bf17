"""The nasa-cast-iron scenario as a user makes it, beside NASA case 1 (issue 25's targets).

The data (``mill_case1_runs1-2.mat``, runs 1-2; tests/test_nasa_signals.py): in the cut 7.03 A
with a std of 0.21 A over PyPHM's 17.9-s window; 3.0 A out of the cut (the issue's number; by
``in_cut_statistics``' rule the records give 3.27 / 3.36 A). The twin: the first pass of a fresh
drawn tool through the ``nasa`` acquisition, split by the same rule as the data
(``in_cut_statistics``), the medians over twelve tools (one tool's draws move its level by
+-6 %; the nominal tool of ``randomize=False`` reads 7.55 A, docs/model.md sec. 6.4).
"""

import gymnasium as gym
import numpy as np
import pytest

import cnc_gym  # noqa: F401  (registers the envs)
from cnc_gym.acquisition import ACQUISITIONS
from cnc_gym.datasets.nasa_signals import in_cut_statistics
from cnc_gym.env import CNCMillingVectorEnv

TOOLS = 12


@pytest.fixture(scope="module")
def first_passes():
    env = gym.make("CNCMill-v0", scenario="nasa-cast-iron", acquisition="nasa")
    passes = []
    for seed in range(TOOLS):
        env.reset(seed=seed)
        _, _, _, _, info = env.step(np.zeros(1, np.float32))
        passes.append(info)
    return passes


def test_acquired_channels_are_the_nasa_recording(first_passes):
    acquired = first_passes[0]["acquired"]
    assert set(acquired) == {"torque", "speed", "current", "t"}
    assert np.allclose(np.diff(acquired["t"]), 1.0 / 250.0)
    # a 34.2-s pass (the 178 mm blank, 70 mm cutter, 7.58 mm/s) recorded at 250 Hz
    assert acquired["current"].shape == (8554,) and acquired["t"][-1] == pytest.approx(34.21, abs=0.01)
    assert "acquired" not in gym.make("CNCMill-v0", scenario="nasa-cast-iron").reset(seed=0)[1]


def test_in_cut_current_reads_like_case_1(first_passes):
    stats = [in_cut_statistics(info["acquired"]["current"], ACQUISITIONS["nasa"].rate) for info in first_passes]
    median = {key: float(np.median([s[key] for s in stats])) for key in stats[0]}
    assert median["in_cut_mean"] == pytest.approx(7.03, rel=0.05)
    assert median["out_of_cut_mean"] == pytest.approx(3.0, rel=0.10)
    assert 0.21 / 1.5 <= median["in_cut_std"] <= 0.21 * 1.5
    assert median["in_cut_s"] == pytest.approx(17.9, rel=0.20)
    # the no-load current of the MC-510V preset against the data's 1.42 A before the cut
    assert median["idle_mean"] == pytest.approx(1.42, rel=0.05)
    assert all(info["vb"] < 0.1e-3 for info in first_passes)  # VB ~ 0: the first pass of a fresh tool


def test_vector_env_records_the_same_acquisition(first_passes):
    vec = CNCMillingVectorEnv(2, scenario="nasa-cast-iron", acquisition="nasa")
    vec.reset(seed=[0, 1])
    info = vec.step(np.zeros((2, 1), np.float32))[-1]
    for k in (0, 1):
        assert np.array_equal(info["acquired"]["current"][k], first_passes[k]["acquired"]["current"])


def test_acquisition_refusals_name_the_field():
    with pytest.raises(ValueError, match="acquisition must be one of"):
        gym.make("CNCMill-v0", scenario="nasa-cast-iron", acquisition="phm")
    with pytest.raises(ValueError, match="integer multiple"):
        gym.make("CNCMill-v0", scenario="nasa-cast-iron", acquisition="nasa", sample_rate=4100.0)


def test_nasa_acquisition_reproduces_the_data_lines():
    """The ``nasa`` acquisition's two parameters against the data they come from: the tooth
    line of a ``clean`` pass (tau) and the 60 Hz line (the pickup), within the span in the cut;
    the data: 0.033 / 0.034 A at 81.75 Hz and 0.086 A at 60 Hz (runs 1 / 2)."""
    from cnc_gym.benchmarks.nasa_signals import line

    env = gym.make("CNCMill-v0", scenario="nasa-cast-iron", realism="clean", acquisition="nasa", record_signals=True)
    env.reset(seed=0)
    info = env.step(np.zeros(1, np.float32))[-1]
    current = info["acquired"]["current"]
    cut = in_cut_statistics(current)
    a = int(cut["in_cut_start_s"] * 250)
    span = current[a:a + int(cut["in_cut_s"] * 250)]
    tooth, mains = line(span, 250.0, 90.95), line(span, 250.0, 60.0)
    assert tooth["frequency"] == pytest.approx(91.0, abs=0.5) and tooth["rms"] == pytest.approx(0.0335, rel=0.15)
    assert mains["frequency"] == 60.0 and mains["rms"] == pytest.approx(0.086, rel=0.05)
    # without the filter (the sensed current at 5 kHz over the same span) the line is ~6x the data's
    assert 0.15 < line(info["signals"]["current"][a * 20:(a + span.size) * 20], 5000.0, 90.95)["rms"] < 0.25


def test_line_search_and_the_implied_low_pass():
    """A sinusoid's line is found where it is (within +-15 % of the nominal frequency) with
    RMS amplitude / sqrt(2); the implied low-pass gives the ratio back; the targets' arithmetic."""
    from cnc_gym.acquisition import Acquisition
    from cnc_gym.benchmarks.nasa_signals import implied_tau, line, targets

    fs = 250.0
    t = np.arange(int(20 * fs)) / fs
    x = 0.5 * np.sin(2 * np.pi * 81.75 * t) + 0.1 * np.sin(2 * np.pi * 13.5 * t)
    tooth, rev = line(x, fs, 90.95), line(x, fs, 15.16)
    assert tooth["frequency"] == 81.75 and tooth["rms"] == pytest.approx(0.5 / np.sqrt(2), rel=0.02)
    assert rev["frequency"] == 13.5 and rev["rms"] == pytest.approx(0.1 / np.sqrt(2), rel=0.02)
    assert line(x, fs, 2.1)["rms"] < 1e-3
    assert line(x, fs, 200.0) == {"frequency": None, "rms": None}  # above Nyquist
    tau = implied_tau(0.35, 91.0, 0.033)
    assert 0.35 * float(Acquisition("t", 250.0, tau).gain(91.0)) == pytest.approx(0.033, rel=1e-9)
    assert implied_tau(0.02, 91.0, 0.033) is None
    med = lambda v: {"median": v}  # noqa: E731
    got = targets({"in_cut_mean": med(7.4), "out_of_cut_mean": med(3.2), "in_cut_s": med(21.0), "in_cut_std": med(0.13)})
    assert [got[k]["met"] for k in ("in_cut_mean", "out_of_cut_mean", "in_cut_s", "in_cut_std")] == [False, True, True, False]
