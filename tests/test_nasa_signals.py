"""The NASA case-1 signals as measured (issue 25's reference numbers) and their statistics."""

import numpy as np
import pytest

from cnc_gym.datasets import nasa_data_dir
from cnc_gym.datasets.nasa_signals import NASA_SIGNALS_FILE, current_statistics, in_cut_statistics, load_nasa_runs


@pytest.fixture(scope="module")
def runs():
    if not (nasa_data_dir() / NASA_SIGNALS_FILE).is_file():
        pytest.skip(f"NASA milling signals absent at {nasa_data_dir()}")
    return load_nasa_runs()


def test_case_1_runs_as_the_data_set_describes_them(runs):
    assert [(r.case, r.run) for r in runs] == [(1, 1), (1, 2)]
    assert runs[0].vb == 0.0 and np.isnan(runs[1].vb)
    assert runs[0].time == 120.0 and runs[1].time == 240.0  # 2 and 4 min of cutting so far
    assert all(r.signals["smcDC"].shape == (9000,) for r in runs)


def test_current_statistics_of_the_two_runs(runs):
    s1, s2 = (current_statistics(r.signals["smcDC"]) for r in runs)
    assert s1["window_mean"] == pytest.approx(7.026, abs=0.002) and s2["window_mean"] == pytest.approx(7.169, abs=0.002)
    assert s1["window_std"] == pytest.approx(0.209, abs=0.002) and s2["window_std"] == pytest.approx(0.206, abs=0.002)
    assert s1["window_s"] == pytest.approx(17.92)
    # the spindle turning before the cut: the no-load current, the same in both runs
    assert s1["idle_mean"] == pytest.approx(1.416, abs=0.002) and s2["idle_mean"] == pytest.approx(1.414, abs=0.002)
    assert s1["idle_std"] < 0.11
    # outside the window: idle, entry and exit ramps together -- not a no-load level
    assert s1["outside_window_mean"] == pytest.approx(3.864, abs=0.002)
    assert 25.5 < s1["engaged_s"] < 26.5 and 25.9 < s2["engaged_s"] < 26.7


def test_in_cut_statistics_find_the_cut_from_the_signal(runs):
    s1, s2 = (in_cut_statistics(r.signals["smcDC"]) for r in runs)
    assert s1["in_cut_mean"] == pytest.approx(7.026, abs=0.005) and s2["in_cut_mean"] == pytest.approx(7.166, abs=0.005)
    assert s1["in_cut_std"] == pytest.approx(0.209, abs=0.003) and s2["in_cut_std"] == pytest.approx(0.206, abs=0.003)
    # PyPHM's window (samples 2496-6976: 9.98-27.9 s) lies inside the span found
    for s in (s1, s2):
        assert s["in_cut_start_s"] <= 2496 / 250 and s["in_cut_start_s"] + s["in_cut_s"] >= 6976 / 250
        assert 20.5 < s["in_cut_s"] < 21.2
    assert s1["out_of_cut_mean"] == pytest.approx(3.267, abs=0.005) and s2["out_of_cut_mean"] == pytest.approx(3.360, abs=0.005)
    assert s1["idle_mean"] == pytest.approx(1.426, abs=0.005) and s1["idle_std"] < 0.11


def test_in_cut_statistics_of_a_synthetic_trapezoid():
    fs = 250.0
    t = np.arange(9000) / fs
    x = np.interp(t, [0, 4, 8, 28, 32, 36], [1.0, 1.0, 5.0, 5.0, 1.0, 1.0])  # ramps of 4 s, 20 s at 5 A
    s = in_cut_statistics(x, fs)
    # the centred 1-s mean reaches 95 % of 5 A at ~7.79 s (the ramp's own 4.75 A point: 7.75 s;
    # the window's half in the plateau lifts the mean)
    assert s["in_cut_mean"] == pytest.approx(5.0, abs=0.01) and s["full_engagement_mean"] == pytest.approx(5.0)
    assert s["in_cut_start_s"] == pytest.approx(7.8, abs=0.01) and s["in_cut_s"] == pytest.approx(20.4, abs=0.02)
    assert s["in_cut_stop"] - s["in_cut_start"] == round(s["in_cut_s"] * fs) and abs(s["in_cut_start"] - 7.8 * fs) <= 1
    assert s["idle_mean"] == pytest.approx(1.0, abs=0.02) and s["idle_std"] < 0.05
    with pytest.raises(ValueError, match="no cut"):
        in_cut_statistics(np.ones(9000))
    with pytest.raises(ValueError, match="at least 3 s"):
        in_cut_statistics(np.ones(500))
    with pytest.raises(ValueError, match="level"):
        in_cut_statistics(x, fs, level=1.2)
    with pytest.raises(ValueError, match="sample_rate must be at least 1 Hz"):
        in_cut_statistics(x, 0.4)
    with pytest.raises(ValueError, match="positive level"):
        in_cut_statistics(-x, fs)


def test_statistics_of_a_synthetic_trapezoid():
    fs = 250.0
    x = np.full(9000, 1.0)
    x[2000:8000] = 5.0  # 24 s at 5 A
    s = current_statistics(x, fs)
    assert s["idle_mean"] == 1.0 and s["window_mean"] == 5.0 and s["window_std"] == 0.0
    assert s["engaged_s"] == pytest.approx(24.0)
    assert s["outside_window_mean"] == pytest.approx((1.0 * 3000 + 5.0 * (6000 - 4480)) / (9000 - 4480))
    # the end of a span is exclusive: a signal exactly as long as the window's end is enough
    assert current_statistics(np.ones(6976))["outside_window_mean"] == 1.0


@pytest.mark.parametrize("kwargs, match", [
    ({"current": np.ones(100)}, "window must be integer indices"),
    ({"current": np.ones((2, 9000))}, "1-D"),
    ({"current": np.r_[np.ones(8999), np.nan]}, "current"),
    ({"current": "7 A"}, "current"),
    ({"sample_rate": 0.0}, "sample_rate"),
    ({"sample_rate": float("nan")}, "sample_rate"),
    ({"window": (6976, 2496)}, "window"),
    ({"window": (2496.0, 6976.0)}, "window"),
    ({"window": 5}, "window"),
    ({"idle": (0, 0)}, "idle"),
])
def test_statistics_refuse_bad_input_by_name(kwargs, match):
    args = {"current": np.ones(9000), **kwargs}
    with pytest.raises(ValueError, match=match):
        current_statistics(args.pop("current"), **args)


def test_missing_signals_file_names_the_path(tmp_path):
    with pytest.raises(FileNotFoundError, match="mill_case1_runs1-2.mat"):
        load_nasa_runs(tmp_path)
