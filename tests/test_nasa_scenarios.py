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
from cnc_gym.machine.acquisition import ACQUISITIONS
from cnc_gym.datasets.nasa_signals import in_cut_statistics
from cnc_gym.envs import CNCMillingVectorEnv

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
    # a 34.2-s pass recorded at 250 Hz: the 178 mm blank and the 70 mm cutter's entry and exit at
    # 7.58 mm/s (0.5 mm/rev at 15.16 rev/s), 1 s of approach and 4.5 s of retract
    assert acquired["current"].shape == acquired["t"].shape and acquired["t"][-1] == pytest.approx(34.21, abs=0.01)
    assert "acquired" not in gym.make("CNCMill-v0", scenario="nasa-cast-iron").reset(seed=0)[1]


def test_in_cut_current_reads_like_case_1(first_passes):
    """Issue 25's four targets (``benchmarks/nasa_signals.TARGETS``) on the ``shop`` medians. The
    std holds by another composition than the data's (docs/model.md sec. 6.4: the drawn runout's
    revolution line, where the data's largest part is a 2 Hz swing the twin lacks); the in-cut
    mean by 0.4 %."""
    from cnc_gym.benchmarks.nasa_signals import targets

    stats = [in_cut_statistics(info["acquired"]["current"], ACQUISITIONS["nasa"].rate) for info in first_passes]
    median = {key: {"median": float(np.median([s[key] for s in stats]))} for key in stats[0]}
    got = targets(median)
    assert all(t["met"] for t in got.values()), got
    # the no-load current of the MC-510V preset against the data's 1.43 A before the cut
    assert median["idle_mean"]["median"] == pytest.approx(1.43, rel=0.05)
    # the first pass of a fresh tool: VB from 0 to ~60 um (the calibrated break-in)
    assert all(0.03e-3 < info["vb"] < 0.1e-3 for info in first_passes)


@pytest.mark.slow
def test_vector_env_batches_passes_of_other_lengths():
    """A job mix's parts differ in length: the per-sample records of such a step are object
    arrays of each sub-env's own pass (a (num_envs, S) array when the lengths agree)."""
    vec = CNCMillingVectorEnv(3, scenario="job-shop", acquisition="nasa", record_signals=True, sample_rate=1000.0)
    vec.reset(seed=[0, 1, 2])
    lengths = set()
    for _ in range(3):
        info = vec.step(np.zeros((3, 1), np.float32))[-1]
        for key in ("acquired", "signals"):
            rows = info[key]["current"]
            assert info[f"_{key}"].all() and len(rows) == 3
            lengths |= {np.shape(row) for row in rows}
        assert [np.shape(r) for r in info["acquired"]["current"]] == [np.shape(r) for r in info["acquired"]["t"]]
    assert len(lengths) > 2  # the test saw passes of several lengths


def test_vector_env_records_the_same_acquisition(first_passes):
    vec = CNCMillingVectorEnv(2, scenario="nasa-cast-iron", acquisition="nasa")
    vec.reset(seed=[0, 1])
    info = vec.step(np.zeros((2, 1), np.float32))[-1]
    for k in (0, 1):
        assert np.array_equal(info["acquired"]["current"][k], first_passes[k]["acquired"]["current"])


def test_acquisition_refusals_name_the_field():
    with pytest.raises(ValueError, match="acquisition must be one of"):
        gym.make("CNCMill-v0", scenario="nasa-cast-iron", acquisition="phm")
    with pytest.raises(ValueError, match="sample_rate=4100.0 Hz must be an integer multiple"):
        gym.make("CNCMill-v0", scenario="nasa-cast-iron", acquisition="nasa", sample_rate=4100.0)


def test_nasa_acquisition_regression_on_the_pass_it_was_read_from():
    """A regression check, not a validation: tau was read off this very pass (seed 0,
    ``clean``: its tooth line against the data's 0.033 / 0.034 A at 81.75 Hz) and the 60 Hz
    line is the preset's own 0.087 A (the data: 0.086 A). It pins the chain's arithmetic on the
    env: the span's 5 kHz samples, the decimation and where the line is added."""
    from cnc_gym.benchmarks.nasa_signals import line

    env = gym.make("CNCMill-v0", scenario="nasa-cast-iron", realism="clean", acquisition="nasa", record_signals=True)
    env.reset(seed=0)
    info = env.step(np.zeros(1, np.float32))[-1]
    current = info["acquired"]["current"]
    cut = in_cut_statistics(current)
    a, b = cut["in_cut_start"], cut["in_cut_stop"]
    span = current[a:b]
    assert current.size == -(-info["signals"]["t"].size // 20)  # every 20th of the 5 kHz samples, the first kept
    tooth, mains = line(span, 250.0, 90.95), line(span, 250.0, 60.0)
    assert tooth["frequency"] == pytest.approx(91.0, abs=0.5) and tooth["rms"] == pytest.approx(0.0335, rel=0.15)
    assert mains["frequency"] == 60.0 and mains["rms"] == pytest.approx(0.086, rel=0.05)
    # without the filter (the sensed current at 5 kHz over the same span) the line is ~6x the data's
    assert 0.15 < line(info["signals"]["current"][a * 20:b * 20], 5000.0, 90.95)["rms"] < 0.25


def test_line_search_and_the_implied_low_pass():
    """A sinusoid's line is found where it is (within +-15 % of the nominal frequency) with
    RMS amplitude / sqrt(2); the implied low-pass gives the ratio back; the targets' arithmetic."""
    from cnc_gym.machine.acquisition import Acquisition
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
