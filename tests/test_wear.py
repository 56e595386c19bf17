"""Flank wear law, Taylor life, fitting, NASA loader and calibrated presets (cnc_gym.process.wear, cnc_gym.datasets)."""


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc_gym import datasets
from cnc_gym.process import wear
from cnc_gym.process.wear import (
    DEFAULT_VB_LIMIT,
    TaylorLaw,
    WearLaw,
    WearSeries,
    first_crossing_time,
    fit_wear_conditions,
    fit_wear_law,
    soh,
    thesis_tool_wear,
)

MM = 1e-3
MIN = 60.0
V_NASA = 200.0 / 60.0  # m/s


def law(gb=2.0, sb=0.03e-3, ga=0.8, m=2.0, life=1800.0, a=0.2, b=0.3, amp=0.0):
    taylor = TaylorLaw(life, V_NASA, 0.06e-3, 1.0e-3, n=0.25, feed_exponent=a, depth_exponent=b)
    return WearLaw(taylor, DEFAULT_VB_LIMIT, gb, sb, ga, m, amp)


# --------------------------------------------------------------------------- thesis eq. 5.44, SOH

def test_thesis_tool_wear_eq_5_44():
    assert thesis_tool_wear(2.0, 32.0, n=0.2) == pytest.approx(1.2 * 2.0 * 2.0)  # 32^0.2 = 2
    assert thesis_tool_wear(1.0, 1.0) == pytest.approx(1.2)
    out = thesis_tool_wear(np.array([1.0, 2.0]), np.array([[1.0], [2.0**(1 / 0.18)]]))
    np.testing.assert_allclose(out, [[1.2, 2.4], [2.4, 4.8]])
    with pytest.raises(ValueError, match="time"):
        thesis_tool_wear(1.0, -1.0)
    with pytest.raises(ValueError, match="cutting_speed"):
        thesis_tool_wear(np.nan, 1.0)


def test_soh():
    np.testing.assert_allclose(soh([0.0, 0.15e-3, 0.3e-3, 0.45e-3]), [1.0, 0.5, 0.0, -0.5])  # no clip
    assert soh(0.1e-3, vb_limit=0.2e-3) == pytest.approx(0.5)
    assert law().soh(0.075e-3) == pytest.approx(0.75)
    with pytest.raises(ValueError, match="vb"):
        soh(-1e-6)
    with pytest.raises(ValueError, match="vb_limit"):
        soh(0.1e-3, vb_limit=0.0)


def test_first_crossing_time():
    # case 1 of the NASA data: 0.29 mm at 29 min, 0.38 mm at 32 min -> 29 + 3/9 min
    t = [22.0, 26.0, 29.0, 32.0]
    vb = [0.29, 0.28, 0.29, 0.38]
    assert first_crossing_time(t, vb, 0.3) == pytest.approx(29.0 + 1.0 / 3.0)
    assert first_crossing_time(t, vb, 0.5) is None
    assert first_crossing_time(t, vb, 0.1) == 22.0
    with pytest.raises(ValueError, match="time"):
        first_crossing_time([1.0, 1.0], [0.1, 0.2], 0.15)


# --------------------------------------------------------------------------- Taylor

def test_taylor_handbook_units():
    # v T^n = C, C = 500 m/min, n = 0.25: at 250 m/min, T = 2^4 = 16 min
    tl = TaylorLaw.from_handbook(500.0, 0.25)
    assert tl.tool_life(250.0 / 60.0) == pytest.approx(16 * MIN)
    assert tl.C == pytest.approx(500.0 / 60.0 * 60.0**0.25)  # SI constant
    # extended: f^0.5 at 0.25 mm halves the speed term -> T = (500/125)^4 = 256 min
    te = TaylorLaw.from_handbook(500.0, 0.25, feed_exponent=0.5, depth_exponent=0.2)
    assert te.tool_life(250.0 / 60.0, 0.25e-3, 1e-3) == pytest.approx(256 * MIN)
    assert te.tool_life(250.0 / 60.0, 0.25e-3, 1e-3 * 2.0**5) == pytest.approx(16 * MIN)  # (2^5)^0.2 = 2
    with pytest.raises(ValueError, match="n"):
        TaylorLaw.from_handbook(500.0, 0.0)
    with pytest.raises(ValueError, match="feed_exponent"):
        TaylorLaw(100.0, 1.0, feed_exponent=-0.1)
    with pytest.raises(ValueError, match="depth_of_cut"):
        tl.tool_life(1.0, 1e-4, 0.0)


@settings(max_examples=40, deadline=None)
@given(
    v=st.floats(0.5, 10.0), f=st.floats(1e-5, 5e-4), ap=st.floats(1e-4, 5e-3),
    n=st.floats(0.1, 0.6), a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0),
)
def test_taylor_invariant(v, f, ap, n, a, b):
    tl = TaylorLaw(1000.0, 3.0, 1e-4, 1e-3, n=n, feed_exponent=a, depth_exponent=b)
    T = tl.tool_life(v, f, ap)
    assert v * T**n * f**a * ap**b == pytest.approx(tl.C, rel=1e-9)  # eq. 5.43, extended


# --------------------------------------------------------------------------- wear law, exact cases

def test_steady_only_is_linear_taylor():
    w = WearLaw(TaylorLaw(1000.0, V_NASA), DEFAULT_VB_LIMIT)  # h = 1
    assert w.vb(500.0) == pytest.approx(0.15e-3, rel=1e-12)
    assert w.rate(0.1e-3) == pytest.approx(0.3e-3 / 1000.0)
    assert w.time_to(0.3e-3) == pytest.approx(1000.0)
    # speed exponent 0.25: doubling v cuts life by 2^4
    assert w.time_to(0.3e-3, 2 * V_NASA) == pytest.approx(1000.0 / 16)


def test_clock_matches_closed_form_integrals():
    vb = np.linspace(0.0, 1.0e-3, 41)
    s, g = 0.03e-3, 5.0  # break-in only: int dv / (1 + g e^{-v/s}) = s ln((e^{v/s} + g) / (1 + g))
    w = WearLaw(TaylorLaw(1000.0, V_NASA), DEFAULT_VB_LIMIT, g, s, 0.0, 1.0)
    np.testing.assert_allclose(w.clock(vb), s * np.log((np.exp(vb / s) + g) / (1 + g)), rtol=1e-5, atol=1e-12)
    a, L = 2.0, DEFAULT_VB_LIMIT  # accelerated, m = 1: int dv / (1 + a v / L) = (L / a) ln(1 + a v / L)
    w = WearLaw(TaylorLaw(1000.0, V_NASA), L, 0.0, s, a, 1.0)
    np.testing.assert_allclose(w.clock(vb), L / a * np.log1p(a * vb / L), rtol=1e-6)
    # and vb_at_clock inverts clock
    np.testing.assert_allclose(w.vb_at_clock(w.clock(vb)), vb, rtol=1e-12, atol=1e-18)


def test_default_amplitude_is_the_first_release_law():
    # a law built with the first release's arguments gives the first release's numbers
    old = WearLaw(TaylorLaw(1800.0, V_NASA), DEFAULT_VB_LIMIT, 5.0, 0.02e-3, 1.0, 3.0)
    assert old.break_in_amplitude == 0.0
    vb = np.linspace(0.0, 1.0e-3, 57)
    h = 1.0 + 5.0 * np.exp(-vb / 0.02e-3) + 1.0 * (vb / DEFAULT_VB_LIMIT) ** 3.0  # eq. 2 of the first release
    np.testing.assert_array_equal(old.shape(vb), h)
    assert old == WearLaw(TaylorLaw(1800.0, V_NASA), DEFAULT_VB_LIMIT, 5.0, 0.02e-3, 1.0, 3.0, 0.0)


def test_break_in_amplitude_closed_form():
    # h = 1 + g e^{-max(v - A, 0)/s}: clock = v / (1 + g) up to A, then
    # A / (1 + g) + s ln((e^{(v - A)/s} + g) / (1 + g))
    g, s, A = 30.0, 0.02e-3, 0.05e-3
    w = WearLaw(TaylorLaw(1000.0, V_NASA), DEFAULT_VB_LIMIT, g, s, 0.0, 1.0, A)
    vb = np.linspace(0.0, 1.0e-3, 81)
    past = np.maximum(vb - A, 0.0)
    exact = np.minimum(vb, A) / (1 + g) + s * np.log((np.exp(past / s) + g) / (1 + g))
    # trapezoid error ~ (node spacing 0.35 um / s)^2 / 12 ~ 3e-5 where 1/h rises past A_b
    np.testing.assert_allclose(w.clock(vb), exact, rtol=1e-4, atol=1e-12)
    np.testing.assert_allclose(w.vb_at_clock(w.clock(vb)), vb, rtol=1e-12, atol=1e-18)
    assert w.rate(0.5 * A) == pytest.approx(w.rate(0.0), rel=1e-12)  # rate held until A_b
    assert w.rate(A + 5 * s) < 0.05 * w.rate(0.0)  # then the break-in has decayed
    assert w.time_to(DEFAULT_VB_LIMIT) == pytest.approx(1000.0, rel=1e-12)  # Taylor life


def test_parameters_refuse_strings_and_bools():
    tl = TaylorLaw(1000.0, V_NASA)
    for name in ("break_in_gain", "break_in_scale", "accel_gain", "accel_exponent", "break_in_amplitude", "vb_limit"):
        for bad in ("1.0", True, np.bool_(False), None, np.nan, [1.0, 2.0]):
            with pytest.raises(ValueError, match=name):
                WearLaw(tl, **{name: bad})
    with pytest.raises(ValueError, match="break_in_amplitude"):
        WearLaw(tl, break_in_amplitude=-1e-6)
    with pytest.raises(ValueError, match="life_ref"):
        TaylorLaw("1000", V_NASA)
    with pytest.raises(ValueError, match="n"):
        TaylorLaw(1000.0, V_NASA, n=True)
    with pytest.raises(ValueError, match="break_in_factor"):
        law().with_shape(break_in_factor="2")
    with pytest.raises(ValueError, match="accel_factor"):
        law().with_shape(accel_factor=-0.5)
    with pytest.raises(ValueError, match="accel_factor"):
        law().with_shape(accel_factor=True)


def test_three_stages():
    w = law(gb=5.0, sb=0.02e-3, ga=1.0, m=3.0)
    r = w.rate(np.array([0.0, 0.1e-3, 0.2e-3, 0.3e-3, 0.6e-3]))
    assert r[0] > 4 * r[1]  # break-in: (1 + 5) vs ~1
    assert r[1] < r[2] < r[3] < r[4]  # accelerated
    assert r[4] / r[3] == pytest.approx((1 + 8.0) / (1 + 1.0), rel=1e-3)  # h = 1 + (VB/VB_lim)^3


def test_past_table_end_rate_is_held():
    w = law(ga=0.5, m=3.0)
    end = w.vb_table_end
    assert end == pytest.approx(wear.TABLE_SPAN * DEFAULT_VB_LIMIT)
    r_end = w.rate(end)
    assert w.rate(3 * end) == pytest.approx(r_end, rel=1e-12)
    dt = 7.0
    assert w.advance(1.5 * end, dt) == pytest.approx(1.5 * end + r_end * dt, rel=1e-12)
    t_end = w.time_to(end)
    assert w.vb(t_end + dt) == pytest.approx(end + r_end * dt, rel=1e-9)
    assert np.isfinite(w.vb(1e9))


def test_rate_is_derivative_of_vb():
    w = law()
    t = np.linspace(30.0, 3000.0, 25)
    h = 1e-3
    fd = (w.vb(t + h) - w.vb(t - h)) / (2 * h)
    np.testing.assert_allclose(fd, w.rate(w.vb(t)), rtol=2e-3)


def test_batched_tools_and_multiplier():
    w = law()
    n = 5
    vb0 = np.zeros(n)
    v = np.full(n, V_NASA)
    f = np.linspace(0.04e-3, 0.08e-3, n)
    k = np.array([0.7, 0.85, 1.0, 1.15, 1.3])
    vb1 = w.advance(vb0, 600.0, v, f, 1.0e-3, rate_multiplier=k)
    assert vb1.shape == (n,)
    np.testing.assert_allclose(vb1, [w.vb(600.0, V_NASA, f[i], 1.0e-3, k[i]) for i in range(n)], rtol=1e-12)
    life = w.tool_life(V_NASA, f, 1.0e-3)
    np.testing.assert_allclose(w.time_to(DEFAULT_VB_LIMIT, V_NASA, f, 1.0e-3, k), life / k, rtol=1e-12)
    # varying conditions: two segments add on the wear clock
    r1 = w.clock_rate(V_NASA, 0.05e-3, 1.0e-3)
    r2 = w.clock_rate(V_NASA, 0.08e-3, 1.5e-3)
    two = w.advance(w.advance(0.0, 300.0, V_NASA, 0.05e-3, 1.0e-3), 200.0, V_NASA, 0.08e-3, 1.5e-3)
    assert two == pytest.approx(w.vb_at_clock(r1 * 300.0 + r2 * 200.0), rel=1e-12)


def test_refusals():
    w = law()
    with pytest.raises(ValueError, match="break_in_gain"):
        law(gb=-1.0)
    with pytest.raises(ValueError, match="accel_exponent"):
        law(m=0.5)
    with pytest.raises(ValueError, match="taylor"):
        WearLaw(1000.0)
    with pytest.raises(ValueError, match="dt"):
        w.advance(0.0, -1.0)
    with pytest.raises(ValueError, match="cutting_speed"):
        w.rate(0.0, np.nan)
    with pytest.raises(ValueError, match="rate_multiplier"):
        w.vb(10.0, rate_multiplier=0.0)
    with pytest.raises(ValueError, match="vb"):
        w.advance(-1e-6, 1.0)


# --------------------------------------------------------------------------- properties

law_params = dict(
    gb=st.floats(0.0, wear.BREAK_IN_GAIN_MAX), sb=st.floats(3e-6, 3e-4), ga=st.floats(0.0, wear.GAIN_MAX),
    m=st.floats(*wear.ACCEL_EXPONENT_RANGE), life=st.floats(10.0, 1e5), amp=st.floats(0.0, 3e-4),
)
conditions = dict(v=st.floats(0.5, 8.0), f=st.floats(1e-5, 4e-4), ap=st.floats(1e-4, 5e-3), k=st.floats(0.5, 1.5))


@settings(max_examples=60, deadline=None)
@given(**law_params, **conditions, t=st.lists(st.floats(0.0, 1e6), min_size=2, max_size=20))
def test_property_positive_monotone_finite(gb, sb, ga, m, life, amp, v, f, ap, k, t):
    w = law(gb, sb, ga, m, life, amp=amp)
    t = np.sort(np.asarray(t))
    vb = w.vb(t, v, f, ap, k)
    assert np.all(np.isfinite(vb)) and np.all(vb >= 0)
    assert np.all(np.diff(vb) >= 0)
    r = w.rate(vb, v, f, ap, k)
    assert np.all(np.isfinite(r)) and np.all(r > 0)


@settings(max_examples=40, deadline=None)
@given(**law_params, **conditions, frac=st.floats(0.05, 3.0), steps=st.integers(10, 400))
def test_property_small_steps_equal_vb_and_taylor_life(gb, sb, ga, m, life, amp, v, f, ap, k, frac, steps):
    w = law(gb, sb, ga, m, life, amp=amp)
    T = w.tool_life(v, f, ap, k)
    assert w.time_to(DEFAULT_VB_LIMIT, v, f, ap, k) == pytest.approx(T, rel=1e-9)  # Taylor at VB_lim
    assert w.vb(T, v, f, ap, k) == pytest.approx(DEFAULT_VB_LIMIT, rel=1e-9)
    total = frac * T
    vb = np.zeros(3)
    for _ in range(steps):
        vb = w.advance(vb, total / steps, v, f, ap, k)
    np.testing.assert_allclose(vb, w.vb(total, v, f, ap, k), rtol=1e-9)


@settings(max_examples=40, deadline=None)
@given(**law_params, **conditions, kb=st.floats(0.0, 3.0), ka=st.floats(0.0, 3.0))
def test_property_with_shape_keeps_taylor_life(gb, sb, ga, m, life, amp, v, f, ap, k, kb, ka):
    w = law(gb, sb, ga, m, life, amp=amp).with_shape(break_in_factor=kb, accel_factor=ka)
    assert w.break_in_gain == pytest.approx(gb * kb) and w.accel_gain == pytest.approx(ga * ka)
    assert w.break_in_amplitude == pytest.approx(amp * kb)
    T = w.taylor.tool_life(v, f, ap) / k
    assert w.time_to(DEFAULT_VB_LIMIT, v, f, ap, k) == pytest.approx(T, rel=1e-9)
    assert w.vb(T, v, f, ap, k) == pytest.approx(DEFAULT_VB_LIMIT, rel=1e-9)


def test_with_shape_changes_the_curve_not_the_life():
    base = law(gb=20.0, sb=0.01e-3, ga=2.0, m=3.0, amp=0.02e-3)
    assert base.with_shape() == base
    T = base.tool_life()
    vb20 = {}
    for kb, ka in ((1.0, 1.0), (2.0, 1.0), (0.5, 1.0), (1.0, 3.0), (1.0, 0.3)):
        w = base.with_shape(break_in_factor=kb, accel_factor=ka)
        assert w.tool_life() == T and w.time_to(DEFAULT_VB_LIMIT) == pytest.approx(T, rel=1e-9)
        assert w.break_in_scale == base.break_in_scale and w.accel_exponent == base.accel_exponent
        vb20[kb, ka] = float(w.vb(0.2 * T))
    assert vb20[2.0, 1.0] > vb20[1.0, 1.0] * 1.1 > vb20[0.5, 1.0] * 1.2  # harsher break-in: more early wear
    # a stronger late rise uses less of the life, so (same life) the early wear is slower
    assert vb20[1.0, 3.0] * 1.1 < vb20[1.0, 1.0] < vb20[1.0, 0.3] / 1.05
    assert base.with_shape(break_in_factor=0.0).break_in_gain == 0.0


# --------------------------------------------------------------------------- fitting

def synthetic(w, t, sigma=0.0, seed=0):
    vb = w.vb(t)
    if sigma:
        vb = np.abs(vb + np.random.default_rng(seed).normal(0.0, sigma, t.shape))
    return vb


@pytest.mark.slow
def test_fit_recovers_noise_free_curve():
    true = WearLaw(TaylorLaw(30.0, 1.0, 1.0, 1.0), DEFAULT_VB_LIMIT, 4.0, 0.03e-3, 0.5, 2.5)  # life 30 "min"
    t = np.linspace(1.0, 45.0, 16)  # minutes: any consistent time unit
    fit = fit_wear_law(t, synthetic(true, t))
    grid = np.linspace(0.0, 45.0, 100)
    assert np.max(np.abs(fit.vb(grid) - true.vb(grid))) < 0.005 * MM
    assert fit.tool_life() == pytest.approx(30.0, rel=0.01)
    assert fit.time_to(0.3e-3) == pytest.approx(30.0, rel=0.01)


@pytest.mark.slow
def test_fit_with_noise_and_bounds():
    true = WearLaw(TaylorLaw(1800.0, 1.0, 1.0, 1.0), DEFAULT_VB_LIMIT, 4.0, 0.03e-3, 0.5, 2.5)
    t = np.linspace(60.0, 2700.0, 20)
    fit = fit_wear_law(t, synthetic(true, t, sigma=0.01 * MM, seed=1))
    assert fit.tool_life() == pytest.approx(1800.0, rel=0.05)
    # an outlier (a misread VB) barely moves the robust fit
    vb = synthetic(true, t)
    vb[10] += 0.2 * MM
    assert fit_wear_law(t, vb).tool_life() == pytest.approx(1800.0, rel=0.03)
    # pure noise: everything stays inside the bounds
    noise = np.abs(np.random.default_rng(2).normal(0.1 * MM, 0.05 * MM, 12))
    f = fit_wear_law(np.arange(1.0, 13.0), noise)
    assert 0 <= f.break_in_gain <= wear.BREAK_IN_GAIN_MAX and 0 <= f.accel_gain <= wear.GAIN_MAX
    assert 0 <= f.break_in_amplitude <= wear.BREAK_IN_AMPLITUDE_RANGE[1] * DEFAULT_VB_LIMIT
    assert wear.ACCEL_EXPONENT_RANGE[0] <= f.accel_exponent <= wear.ACCEL_EXPONENT_RANGE[1]
    assert 12.0 / wear.LIFE_RANGE <= f.tool_life() <= 12.0 * wear.LIFE_RANGE


@pytest.mark.slow
def test_fit_recovers_three_stage_curve():
    # fast break-in (~30 um in the first minutes), a slow plateau, a sharp rise to VB_lim at
    # 30 min; A_b = 15 um, s_b = 5 um, g_b = 40: break-in ~ 15 + 5 ln 41 = 34 um
    true = WearLaw(TaylorLaw(30.0, 1.0, 1.0, 1.0), DEFAULT_VB_LIMIT, 40.0, 0.005e-3, 6.0, 4.0, 0.015e-3)
    t = np.linspace(0.25, 31.0, 24)  # minutes
    vb = true.vb(t)
    assert 0.025 * MM < vb[t <= 1.0].max() and vb[t <= 3.0].max() < 0.06 * MM  # the break-in
    assert vb[np.searchsorted(t, 20.0)] < 0.16 * MM  # the plateau ...
    assert true.vb(31.0) > 0.34 * MM  # ... and the sharp rise
    fit = fit_wear_law(t, vb)
    assert np.sqrt(np.mean((fit.vb(t) - vb) ** 2)) < 0.005 * MM  # RMSE < 5 um
    assert fit.time_to(DEFAULT_VB_LIMIT) == pytest.approx(30.0, rel=0.01)
    # with 2 um measurement noise the fit still follows the curve to a few um
    noisy = synthetic(true, t, sigma=0.002 * MM, seed=3)
    fit = fit_wear_law(t, noisy)
    assert np.sqrt(np.mean((fit.vb(t) - vb) ** 2)) < 0.005 * MM


def test_fit_with_given_shape_needs_two_points():
    true = law()
    t = np.array([600.0, 1500.0])
    fit = fit_wear_law(t, true.vb(t), shape=true, cutting_speed=V_NASA, feed_per_tooth=0.06e-3, depth_of_cut=1e-3)
    assert fit.tool_life() == pytest.approx(1800.0, rel=1e-4)
    assert fit.accel_exponent == true.accel_exponent


def test_fit_refusals():
    t = np.arange(1.0, 9.0)
    vb = 0.04e-3 * t
    with pytest.raises(ValueError, match="time"):
        fit_wear_law(t[:6], vb[:6])  # 6 points for 6 parameters (life + 5 shape)
    with pytest.raises(ValueError, match="time"):
        fit_wear_law(t[:5], vb[:5], fit_break_in_amplitude=False)  # 5 points for 5 parameters
    with pytest.raises(ValueError, match="fit_break_in_amplitude"):
        fit_wear_law(t, vb, fit_break_in_amplitude="yes")
    with pytest.raises(ValueError, match="shape_prior_weight"):
        fit_wear_law(t, vb, shape_prior_weight=-1.0)
    with pytest.raises(ValueError, match="time"):
        fit_wear_law(t[::-1], vb)
    with pytest.raises(ValueError, match="time"):
        fit_wear_law(np.array([1, 2, 3, 3, 4, 5, 6.0]), vb[:7])
    bad = vb.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="vb"):
        fit_wear_law(t, bad)
    with pytest.raises(ValueError, match="vb"):
        fit_wear_law(t, np.zeros(8))
    with pytest.raises(ValueError, match="time"):
        fit_wear_law(np.array([1.0]), np.array([0.1e-3]), shape=law())  # 1 point for 1 parameter


@pytest.mark.slow
def test_fit_conditions_recovers_exponents():
    true = law(gb=2.0, sb=0.03e-3, ga=0.8, m=2.0, life=1800.0, a=0.2, b=0.3)
    conds = [(0.04e-3, 0.75e-3), (0.08e-3, 0.75e-3), (0.04e-3, 1.5e-3)]
    series = []
    for f, ap in conds:
        T = true.tool_life(V_NASA, f, ap)
        t = np.linspace(0.05, 1.5, 10) * T
        series.append(WearSeries(t, true.vb(t, V_NASA, f, ap), V_NASA, f, ap))
    fit = fit_wear_conditions({"x": series})["x"]
    assert fit.taylor.feed_exponent == pytest.approx(0.2, abs=0.01)
    assert fit.taylor.depth_exponent == pytest.approx(0.3, abs=0.01)
    # the unseen fourth corner
    assert fit.tool_life(V_NASA, 0.08e-3, 1.5e-3) == pytest.approx(true.tool_life(V_NASA, 0.08e-3, 1.5e-3), rel=0.02)


@pytest.mark.slow
def test_fit_conditions_shares_named_shape_parameters():
    """Two groups of one true break-in scale and exponent, different gains and lives: with
    ``shared_shape`` the fit returns one s_b and m for both, at the truth, each group its own
    g_a and life (g_b held at each truth to keep the fit small); names outside the fit's shape
    are refused."""
    truths = {"a": law(gb=4.0, sb=0.02e-3, ga=1.5, m=3.0, life=1800.0),
              "b": law(gb=1.0, sb=0.02e-3, ga=4.0, m=3.0, life=600.0)}
    groups = {}
    for name, true in truths.items():
        t = np.linspace(0.0, 1.3, 12) * true.tool_life()
        groups[name] = [WearSeries(t, true.vb(t), 1.0, 1e-3, 1e-3)]
    fits = wear._fit(groups, vb_limit=DEFAULT_VB_LIMIT, speed_exponent=0.25, fit_shape=True, fit_exponents=False,
                     share_exponents=True, fit_amplitude=False, shared_shape=("break_in_scale", "accel_exponent"),
                     held_shape={name: {"break_in_gain": true.break_in_gain} for name, true in truths.items()})
    assert fits["a"].break_in_scale == fits["b"].break_in_scale == pytest.approx(0.02e-3, rel=1e-4)
    assert fits["a"].accel_exponent == fits["b"].accel_exponent == pytest.approx(3.0, rel=1e-4)
    for name, true in truths.items():
        assert fits[name].break_in_gain == true.break_in_gain
        assert fits[name].accel_gain == pytest.approx(true.accel_gain, rel=1e-4)
        assert fits[name].tool_life() == pytest.approx(true.tool_life(), rel=1e-6)
    with pytest.raises(ValueError, match="shared_shape"):
        fit_wear_conditions(groups, shared_shape=("break_in_amplitude",), fit_break_in_amplitude=False)
    for bad in ("accel_exponent", None, 3):
        with pytest.raises(ValueError, match="shared_shape"):
            fit_wear_conditions(groups, shared_shape=bad)


def test_fit_holds_named_shape_parameters_of_a_group():
    """held_shape keeps a group's named parameters at their values (natural units) and fits
    the rest; unknown groups, names outside the fit and shared names are refused."""
    true = law(gb=4.0, sb=0.02e-3, ga=1.5, m=3.0, life=1800.0)
    t = np.linspace(0.0, 1.3, 14) * true.tool_life()
    groups = {"a": [WearSeries(t, true.vb(t), 1.0, 1e-3, 1e-3)]}
    held = {"a": {"break_in_scale": 0.02e-3, "accel_exponent": 3.0, "break_in_amplitude": 0.0}}
    fit = wear._fit(groups, vb_limit=DEFAULT_VB_LIMIT, speed_exponent=0.25, fit_shape=True, fit_exponents=False,
                    share_exponents=True, held_shape=held)["a"]
    assert fit.break_in_scale == pytest.approx(0.02e-3, rel=1e-12) and fit.accel_exponent == 3.0
    assert fit.break_in_amplitude == 0.0
    assert fit.break_in_gain == pytest.approx(4.0, rel=0.02) and fit.accel_gain == pytest.approx(1.5, rel=0.02)
    kwargs = dict(vb_limit=DEFAULT_VB_LIMIT, speed_exponent=0.25, fit_shape=True, fit_exponents=False, share_exponents=True)
    with pytest.raises(ValueError, match="not fitted"):
        wear._fit(groups, held_shape={"b": {"accel_exponent": 3.0}}, **kwargs)
    with pytest.raises(ValueError, match="held_shape"):
        wear._fit(groups, held_shape={"a": {"vb_limit": 3.0}}, **kwargs)
    with pytest.raises(ValueError, match="held_shape"):
        wear._fit(groups, held_shape={"a": {"accel_exponent": 3.0}}, shared_shape=("accel_exponent",), **kwargs)
    with pytest.raises(ValueError, match="break_in_scale"):
        wear._fit(groups, held_shape={"a": {"break_in_scale": 0.0}}, **kwargs)
    with pytest.raises(ValueError, match="held_shape"):
        wear._fit(groups, held_shape={"a": [("accel_exponent", 3.0)]}, **kwargs)


# --------------------------------------------------------------------------- NASA data

def test_data_dir_override(tmp_path, monkeypatch):
    monkeypatch.setenv("CNC_GYM_DATA", str(tmp_path))
    assert datasets.nasa_data_dir() == tmp_path / "nasa_milling"
    with pytest.raises(FileNotFoundError, match="nasa_milling"):
        datasets.load_nasa_labels()
    monkeypatch.delenv("CNC_GYM_DATA")
    assert datasets.nasa_data_dir() == datasets.project_root().parent / "shared" / "data" / "nasa_milling"


@pytest.fixture(scope="module")
def labels():
    if not (datasets.nasa_data_dir() / datasets.NASA_LABELS_FILE).is_file():
        pytest.skip(f"NASA milling data absent at {datasets.nasa_data_dir()}")
    return datasets.load_nasa_labels()


def test_nasa_labels(labels):
    assert labels.case.shape == (167,) and labels.cases == tuple(range(1, 17))
    k = np.nonzero((labels.case == 1) & (labels.run == 4))[0][0]
    assert labels.vb_m[k] == pytest.approx(0.11e-3) and labels.time_s[k] == 420.0
    assert labels.doc_m[k] == pytest.approx(1.5e-3) and labels.feed_per_tooth_m[k] == pytest.approx(0.5e-3 / 6)
    assert np.isnan(labels.vb_m[(labels.case == 1) & (labels.run == 2)]).all()
    assert labels.measured(6)[1].tolist() == [0.0]  # case 6: one reading
    assert [labels.twin(c) for c in range(9, 17)] == [1, 4, 3, 2, 7, 8, 6, 5]
    assert labels.time_to(1) / MIN == pytest.approx(29.0 + 1.0 / 3.0)
    assert labels.time_to(6) is None
    assert "case 6" not in [s.label for s in datasets.nasa_wear_series(labels)["steel"]]


@pytest.mark.slow
def test_presets_match_fresh_calibration_and_validate(labels):
    fresh = datasets.calibrate_nasa_wear(labels)
    for name, preset in wear.WEAR_PRESETS.items():
        for case in datasets.NASA_TRAIN_CASES:
            if labels.condition(case)[2] != name:
                continue
            assert datasets.predicted_time_to(preset, labels, case) == pytest.approx(
                datasets.predicted_time_to(fresh[name], labels, case), rel=2e-3
            )
        for key in ("break_in_gain", "break_in_scale", "accel_gain", "accel_exponent", "break_in_amplitude"):
            assert getattr(preset, key) == pytest.approx(getattr(fresh[name], key), rel=2e-3)
    # the validation number of docs/model.md (section 5): median rel. error of the time to 0.3 mm, cases 9-16
    errs = []
    for case in datasets.NASA_VALIDATION_CASES:
        meas = labels.time_to(case)
        pred = datasets.predicted_time_to(wear.WEAR_PRESETS[labels.condition(case)[2]], labels, case)
        errs.append(abs(pred - meas) / meas)
    assert np.median(errs) == pytest.approx(0.135, abs=0.002)  # first release (4-parameter shape): 0.124
    twin = [abs(labels.time_to(labels.twin(c)) - labels.time_to(c)) / labels.time_to(c) for c in range(9, 17) if c != 15]
    assert np.median(twin) == pytest.approx(0.138, abs=0.002)


def _box_position(value, lo, hi):
    return (value - lo) / (hi - lo)


@pytest.mark.parametrize("name", sorted(wear.WEAR_PRESETS))
def test_presets_sit_inside_their_bounds(name):
    # every calibrated parameter at least 1 % of its box width away from both bounds
    p = wear.WEAR_PRESETS[name]
    L = p.vb_limit
    pos = {
        "break_in_gain": _box_position(p.break_in_gain, 0.0, wear.BREAK_IN_GAIN_MAX),
        "break_in_scale": _box_position(np.log(p.break_in_scale), *np.log(np.multiply(wear.BREAK_IN_SCALE_RANGE, L))),
        "break_in_amplitude": _box_position(p.break_in_amplitude / L, *wear.BREAK_IN_AMPLITUDE_RANGE),
        "accel_gain": _box_position(p.accel_gain, 0.0, wear.GAIN_MAX),
        "accel_exponent": _box_position(p.accel_exponent, *wear.ACCEL_EXPONENT_RANGE),
        "feed_exponent": _box_position(p.taylor.feed_exponent, 0.0, wear.TAYLOR_EXPONENT_MAX),
        "depth_exponent": _box_position(p.taylor.depth_exponent, 0.0, wear.TAYLOR_EXPONENT_MAX),
    }
    for key, x in pos.items():
        assert 0.01 < x < 0.99, f"{name}.{key} at {x:.4f} of its fit range"
    # life: the fit's box is [t_max / LIFE_RANGE, t_max * LIFE_RANGE], t_max >= 12 min (case 8)
    assert 12 * MIN / wear.LIFE_RANGE < p.taylor.life_ref < 12 * MIN * wear.LIFE_RANGE
