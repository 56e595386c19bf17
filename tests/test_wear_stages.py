"""The stage measure of issue 24 (``wear.stage_slopes``) on curves whose rates are known."""

import numpy as np
import pytest

from cnc_gym.benchmarks.wear_shape import median_interval, nominal_stages
from cnc_gym.process.wear import TaylorLaw, WearLaw, stage_slopes


def test_straight_line_has_every_ratio_one():
    t = np.linspace(0.0, 100.0, 51)
    s = stage_slopes(t, 3e-6 * t, 0.3e-3)
    assert s["life"] == pytest.approx(100.0)
    assert s["steady_rate"] == pytest.approx(3e-6)
    assert s["break_in_ratio"] == pytest.approx(1.0)
    assert s["end_ratio"] == pytest.approx(1.0)


def test_piecewise_curve_gives_the_rates_of_its_pieces():
    # 0.06 mm in the first 5 s of a 100 s life, then 2 um/s to 85 s, then 6 um/s
    t = np.array([0.0, 5.0, 85.0, 100.0])
    vb = np.array([0.0, 60e-6, 60e-6 + 80 * 2e-6, 60e-6 + 80 * 2e-6 + 15 * 6e-6])
    limit = vb[-1]
    s = stage_slopes(t, vb, limit)
    assert s["life"] == pytest.approx(100.0)
    assert s["break_in_rate"] == pytest.approx(60e-6 / 5.0)
    assert s["steady_rate"] == pytest.approx(2e-6)
    assert s["end_rate"] == pytest.approx(6e-6)
    assert s["break_in_ratio"] == pytest.approx(6.0)
    assert s["end_ratio"] == pytest.approx(3.0)


def test_life_starts_at_the_first_reading_and_ends_at_the_crossing():
    # a tool with 20 um initial wear, first reading at t = 10 s; crosses 0.3 mm at 10 + 140 s
    t = np.linspace(10.0, 200.0, 96)
    vb = 20e-6 + 2e-6 * (t - 10.0)
    s = stage_slopes(t, vb, 0.3e-3)
    assert s["life"] == pytest.approx(140.0)
    assert s["break_in_ratio"] == pytest.approx(1.0)


def test_wear_law_stages_follow_its_shape():
    """A law with a strong late term accelerates at the end; its ratios agree with h(VB)."""
    law = WearLaw(TaylorLaw(life_ref=600.0, speed_ref=1.0), break_in_gain=5.0, break_in_scale=10e-6,
                  accel_gain=3.0, accel_exponent=4.0)
    t = np.linspace(0.0, 1.1, 4001) * 600.0
    s = stage_slopes(t, law.vb(t), law.vb_limit)
    assert s["life"] == pytest.approx(600.0, rel=1e-6)
    # the end rate is the mean of R h over the last 15 %: between h at its start and at VB_lim
    r = float(law.clock_rate())
    vb_85 = float(law.vb(0.85 * 600.0))
    assert r * float(law.shape(vb_85)) < s["end_rate"] < r * float(law.shape(law.vb_limit))
    assert s["end_ratio"] > 1.5 and s["break_in_ratio"] > 1.5


def test_refusals_name_the_problem():
    t = np.linspace(0.0, 10.0, 11)
    with pytest.raises(ValueError, match="never reaches"):
        stage_slopes(t, 1e-6 * t, 0.3e-3)
    with pytest.raises(ValueError, match="starts at or above"):
        stage_slopes(t, 0.3e-3 + 1e-6 * t, 0.3e-3)
    with pytest.raises(ValueError, match="at least 2 points"):
        stage_slopes([], [], 0.3e-3)
    with pytest.raises(ValueError, match="steady rate"):
        stage_slopes(t, np.where(t < 9.5, 1e-6, 0.4e-3), 0.3e-3)


def test_nominal_stages_of_a_scenario_and_the_bootstrap_interval():
    s = nominal_stages("nasa-cast-iron")
    assert s["break_in_ratio"] > 3.0  # the cast-iron preset's fast break-in (docs/model.md sec. 5)
    lo, hi = median_interval(np.arange(1.0, 21.0), np.random.default_rng(0))
    assert lo < 10.5 < hi and 5.0 < lo and hi < 16.0
