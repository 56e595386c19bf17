"""The wear EKF: the generic step against filterpy's linear KalmanFilter, the finite-difference
Jacobian, tracking a nominal tool, and sanity over random tools."""

import gymnasium as gym
import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter, KalmanFilter

import cnc_gym  # noqa: F401
from cnc_gym.agents.baselines import EstimatorContext, TaylorPrior
from cnc_gym.agents.ekf import FD_STEP, WearEKF, calibrate_pass_model, finite_difference_jacobian, predict_update
from cnc_gym.shop.scenarios import get_scenario


def test_predict_update_equals_linear_kalman_filter():
    rng = np.random.default_rng(0)
    F = np.array([[1.0, 0.1], [0.0, 1.0]])
    H = np.array([[1.0, 0.0]])
    kf = KalmanFilter(dim_x=2, dim_z=1)
    ekf = ExtendedKalmanFilter(dim_x=2, dim_z=1)
    for f in (kf, ekf):
        f.x = np.array([0.5, -0.2]) if f is ekf else np.array([[0.5], [-0.2]])
        f.P = np.diag([2.0, 1.0])
        f.Q = np.diag([1e-3, 1e-4])
        f.R = np.array([[0.05]])
    kf.F, kf.H = F, H
    for _ in range(30):
        z = rng.normal()
        kf.predict()
        kf.update(np.array([[z]]))
        predict_update(ekf, lambda x: F @ x, lambda x: F, z, lambda x: H @ x, lambda x: H)
        np.testing.assert_allclose(ekf.x, kf.x.ravel(), atol=1e-9, rtol=0)
        np.testing.assert_allclose(ekf.P, kf.P, atol=1e-9, rtol=0)


def test_finite_difference_jacobian_step():
    def f(x):
        return np.array([np.sin(x[0]) * x[1], x[1] ** 2 + x[2], np.exp(x[2])])

    x = np.array([0.3e-3, 1.1, 25.0 / 30])
    exact = np.array([[np.cos(x[0]) * x[1], np.sin(x[0]), 0.0], [0.0, 2 * x[1], 1.0], [0.0, 0.0, np.exp(x[2])]])
    np.testing.assert_allclose(finite_difference_jacobian(f, x, FD_STEP), exact, rtol=1e-6, atol=1e-9)


def _track(seed, passes=None, realism="clean", **env_kwargs):
    """The EKF (and the prior) along a steel-slot tool life; ``clean`` by default: the
    filter's own world (its limits under the shop nuisances are issue 11's benchmark)."""
    env = gym.make("CNCMill-v0", scenario="steel-slot", realism=realism, **env_kwargs)
    env.reset(seed=seed)
    ekf, prior = WearEKF(), TaylorPrior()
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"))
    ekf.reset(ctx)
    prior.reset(ctx)
    out = []
    while passes is None or len(out) < passes:
        obs, _, term, trunc, info = env.step(np.zeros(1, np.float32))
        ekf.update(obs)
        prior.update(obs)
        out.append((info["vb"], ekf.estimate(), ekf.kf.P.copy(), prior.estimate()))
        if term or trunc:
            break
    return out


def test_pass_model_reproduces_the_simulator():
    model = calibrate_pass_model(get_scenario("steel-slot"))
    law = get_scenario("steel-slot").wear_law()
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"))
    # the wear clock of a nominal pass is the nominal law's rate (full engagement in a slot)
    assert model.clock_rate == pytest.approx(float(law.clock_rate(ctx.cutting_speed, ctx.feed_per_tooth,
                                                                  ctx.depth_of_cut)), rel=1e-6)
    sharp, worn = model.features(0.0, 1.0), model.features(ctx.vb_limit, 1.0)
    # wear-land rubbing: the mean torque grows by tens of per cent at VB_lim (cutting tests: +69 %
    # at 0.3 mm in this slot); the tooth-passing amplitude hardly moves; both scale with strength
    assert 1.4 < worn[0] / sharp[0] < 1.9 and abs(worn[1] / sharp[1] - 1) < 0.02
    np.testing.assert_allclose(model.features(1e-4, 1.05) / model.features(1e-4, 1.0), 1.05, rtol=0.01)
    assert max(model.residual_std) < 0.01  # N m, against a torque of ~7-13 N m


@pytest.mark.slow
def test_ekf_converges_on_a_noiseless_nominal_tool():
    out = _track(0, randomize=False, noise=0.0)
    errors = np.array([est.vb - vb for vb, est, _, _ in out])
    assert out[-1][0] >= 0.3e-3  # a whole life, to VB_lim
    assert np.abs(errors[len(errors) // 2:]).max() < 2e-6  # the 2 um


def test_ekf_learns_a_fast_tool_the_prior_misses():
    out = _track(3, passes=120)
    vb_true, est, _, prior = out[-1]
    assert abs(prior.vb - vb_true) > 10e-6  # this tool wears off-nominal
    assert abs(est.vb - vb_true) < 3e-6 and abs(est.vb - vb_true) < 0.2 * abs(prior.vb - vb_true)


@pytest.mark.parametrize("rul", ["clock", "predictive"])
def test_ekf_rul_interval_brackets_the_mean_and_narrows(rul):
    env = gym.make("CNCMill-v0", scenario="steel-slot")
    env.reset(seed=5)
    ekf = WearEKF(rul=rul)
    ekf.reset(EstimatorContext.from_scenario(get_scenario("steel-slot")))
    widths = []
    for _ in range(40):
        obs, *_ = env.step(np.zeros(1, np.float32))
        ekf.update(obs)
        est = ekf.estimate()
        low, high = ekf.rul_interval()
        low_p, high_p = ekf.rul_interval_passes()
        assert low <= est.rul_seconds <= high and low_p <= est.rul_passes <= high_p
        assert low_p == pytest.approx(low / (est.rul_seconds / est.rul_passes))
        widths.append((high - low) / est.rul_seconds)
    assert widths[-1] < 0.5 * widths[0]  # the wear rate is learned pass after pass


@pytest.mark.parametrize("seed", [1, 2])
def test_ekf_covariance_is_the_joseph_update_and_the_band_is_honest(seed, monkeypatch):
    """Each measurement update of WearEKF against the textbook EKF update computed here from
    the predicted x, P, R and H: K = P H^T S^-1, x+ = x + K (z - h(x)), and P+ in Joseph form
    (I - K H) P (I - K H)^T + K R K^T; over a fast-wearing clean tool the error stays within
    a few of the filter's own sigmas."""
    import cnc_gym.agents.ekf.filter as ekf_module  # where WearEKF.update looks correct up

    correct, checked = ekf_module.correct, []

    def joseph_checked(kf, z, hx, h_jacobian):
        x, P, R = kf.x.copy(), kf.P.copy(), kf.R.copy()
        H = h_jacobian(x)
        S = H @ P @ H.T + R
        K = np.linalg.solve(S, H @ P).T  # P H^T S^-1 (P, S symmetric)
        I_KH = np.eye(x.size) - K @ H
        P_joseph = I_KH @ P @ I_KH.T + K @ R @ K.T
        x_post = x + K @ (np.atleast_1d(z) - hx(x))
        correct(kf, z, hx, h_jacobian)
        scale = np.sqrt(np.outer(np.diag(P_joseph), np.diag(P_joseph)))  # per-entry sigma_i sigma_j
        np.testing.assert_allclose(kf.P / scale, P_joseph / scale, atol=1e-10, rtol=0)
        np.testing.assert_allclose((kf.x - x_post) / np.sqrt(np.diag(P)), 0.0, atol=1e-10)
        # a measurement never adds variance (P+ = P - K S K^T), and it informs VB
        assert np.all(np.diag(kf.P) <= np.diag(P) * (1 + 1e-12)) and kf.P[0, 0] < P[0, 0]
        checked.append(np.linalg.eigvalsh(P_joseph).min() / np.diag(P_joseph).max())
        return None

    monkeypatch.setattr(ekf_module, "correct", joseph_checked)
    z, ctx = [], EstimatorContext.from_scenario(get_scenario("steel-slot"))
    for vb_true, est, P, _ in _track(seed, passes=60, wear_scale=4.0):
        assert np.isfinite(est.soh) and np.isfinite(est.rul_seconds)
        z.append((est.vb - vb_true) / (est.soh_std * ctx.vb_limit))
    assert len(checked) == 60 and min(checked) > -1e-12  # the Joseph form keeps P positive semi-definite
    z = np.abs(z)
    assert z.max() < 4.0 and np.mean(z <= 1.645) > 0.8  # 0.93 / 1.0 and 2.8 / 0.97 when written


def test_ekf_refuses_bad_noise_and_a_context_without_scenario():
    with pytest.raises(ValueError, match="torque_std"):
        WearEKF(torque_std=-1.0)
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"))
    with pytest.raises(ValueError, match="scenario"):
        WearEKF().reset(EstimatorContext(ctx.wear_law, ctx.cutting_speed, ctx.feed_per_tooth, ctx.depth_of_cut,
                                         ctx.vb_limit))


def test_measurement_jacobian_at_zero_wear_is_not_halved():
    ekf = WearEKF()
    ekf.reset(EstimatorContext.from_scenario(get_scenario("steel-slot")))
    at_zero = ekf._H(np.array([0.0, 1.0, 1.0]))
    nearby = ekf._H(np.array([2e-6, 1.0, 1.0]))
    # the torque row (d torque / d VB ~ 15.7 N m/mm): a clamped x - h would halve its first entry
    np.testing.assert_allclose(at_zero[0], nearby[0], rtol=0.01)


# --------------------------------------------------------------------------- the honest filter (issue 11)

from cnc_gym.agents.ekf import (EDGE_STEP, RELATIVE_NOISE, STATES, FilterSettings, edge_models,  # noqa: E402
                        shape_modes)


def test_nominal_settings_cover_the_published_spreads():
    clean = FilterSettings.nominal(EstimatorContext.from_scenario(get_scenario("steel-slot"), "clean"))
    shop = FilterSettings.nominal(EstimatorContext.from_scenario(get_scenario("steel-slot"), "shop"))
    # clean: only the scenario's own randomisation (strength U(0.95, 1.05): std 0.1 / sqrt(12))
    assert clean.strength_std == pytest.approx(0.1 / np.sqrt(12))
    assert (clean.edge_std, clean.shape_std, clean.strength_walk, clean.chip_hazard) == (0.0, (0.0, 0.0), 0.0, None)
    # shop: batches U(570, 720) / 645 -> walk sqrt(2 var / 50); blanks U(1 -+ 0.03) -> 0.06 / sqrt(12)
    var_batch = ((720 - 570) / 645) ** 2 / 12
    assert shop.strength_walk == pytest.approx(np.sqrt(2 * var_batch / 50))
    assert shop.part_strength_std == pytest.approx(0.06 / np.sqrt(12))
    assert shop.edge_std == 0.07 and shop.shape_std == (0.3, 0.3) and shop.relative_noise == RELATIVE_NOISE
    lo, hi = 20e-6, 60e-6
    assert shop.chip_mean_square == pytest.approx((lo**2 + lo * hi + hi**2) / 3)  # E[j^2] of U(lo, hi)
    assert shop.strength_std > clean.strength_std
    v1 = FilterSettings.v1(EstimatorContext.from_scenario(get_scenario("steel-slot"), "shop"))
    assert not (v1.referenced or v1.per_job or v1.blank_strength) and v1.edge_std == 0.0  # 0.1's filter, unchanged
    with pytest.raises(ValueError, match="edge_std"):
        FilterSettings(True, True, True, 2e-5, 0.1, 0.1, (0.9, 1.1), edge_std=-1.0)


def test_shape_modes_vanish_at_a_new_edge_and_at_the_limit():
    law = get_scenario("steel-slot").wear_law()
    modes = shape_modes(law, 0.3, 0.3)
    at = lambda phi: modes(phi)  # noqa: E731
    np.testing.assert_allclose(at(0.0), 0.0, atol=1e-12)
    np.testing.assert_allclose(at(1.0), 0.0, atol=1e-7)  # every shape has the same Taylor life (VB_lim at phi = 1)
    mid = at(0.5)
    # mid-life the shape moves VB by micrometres (steel: ~12 um per sigma of the break-in gain), not millimetres
    assert 5e-6 < abs(mid[0]) < 50e-6 and 1e-6 < abs(mid[1]) < 50e-6
    # the mode is the half-difference of the +-sigma laws at the same clock fraction
    hi, lo = law.with_shape(np.exp(0.3), 1.0), law.with_shape(np.exp(-0.3), 1.0)
    assert mid[0] == pytest.approx(0.5 * float(hi.vb_at_clock(0.5 * hi.clock_to_limit) - lo.vb_at_clock(0.5 * lo.clock_to_limit)),
                                   rel=1e-3)


@pytest.mark.slow
def test_edge_models_respond_as_the_coefficients_do():
    sc = get_scenario("steel-slot")
    base = calibrate_pass_model(sc, True, strength_range=(0.8, 1.2))
    cutting, edge = edge_models(sc, (0.8, 1.2))
    h0 = base.features(0.0, 1.0)
    d_cut, d_edge = cutting.features(0.0, 1.0) - h0, edge.features(0.0, 1.0) - h0
    # K_tc x 1.07 raises the torque and the tooth-passing amplitude ~ in proportion; K_te x 1.07
    # raises the mean torque only (a constant force along the engaged edge, like the wear land)
    assert 0.03 < d_cut[0] / h0[0] < EDGE_STEP and 0.03 < d_cut[1] / h0[1] < EDGE_STEP
    assert 0.005 < d_edge[0] / h0[0] < 0.05 and abs(d_edge[1] / h0[1]) < 1e-3


def test_job_of_recognises_each_job_of_the_mix_and_refuses_a_stranger():
    from cnc_gym.machine.features import conditions_vector

    sc = get_scenario("job-shop")
    ctx = EstimatorContext.from_scenario(sc, "shop")
    for k, job in enumerate(sc.job_scenarios()):
        assert ctx.job_of(conditions_vector(job.part(), 12.0)[0]) == k
    stranger = conditions_vector(get_scenario("nasa-steel").part(), 0.0)[0]
    with pytest.raises(ValueError, match="match no job"):
        ctx.job_of(stranger)
    assert EstimatorContext.from_scenario(get_scenario("steel-slot")).job_of(stranger) == 0  # one job: no question


@pytest.mark.slow
def test_honest_filter_tracks_shop_tools_and_v1_does_not():
    """Six shop-floor steel-slot tools (every nuisance on), 120 passes each: the honest
    filter's error pooled over the tools stays within a few of its own sigmas (RMS < 12 um,
    90 % interval covering > 70 % of the passes); cnc-gym 0.1's filter is worse by more than
    2x on average over the tools (one tool alone can go either way: on some, both track)."""
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"), "shop")
    errs, sig, rmse, rmse_v1 = [], [], [], []
    for seed in range(6):
        env = gym.make("CNCMill-v0", scenario="steel-slot", realism="shop")
        env.reset(seed=seed)
        honest, v1 = WearEKF(), WearEKF.v1()
        honest.reset(ctx)
        v1.reset(ctx)
        tool, tool_v1 = [], []
        for _ in range(120):
            obs, *_, info = env.step(np.zeros(1, np.float32))
            for f in (honest, v1):
                f.update(obs)
            e = honest.estimate()
            tool.append(e.vb - info["vb"])
            sig.append(e.soh_std * ctx.vb_limit)
            tool_v1.append(v1.estimate().vb - info["vb"])
        assert honest.kf.x.size == len(STATES) + 1  # the chip state: the shop publishes chipping
        errs += tool
        rmse.append(np.sqrt(np.mean(np.square(tool))))
        rmse_v1.append(np.sqrt(np.mean(np.square(tool_v1))))
    errs, sig = np.array(errs), np.array(sig)
    assert np.sqrt(np.mean(errs**2)) < 12e-6 and np.mean(np.abs(errs) <= 1.645 * sig) > 0.7
    assert np.mean(rmse_v1) > 2 * np.mean(rmse), (rmse, rmse_v1)


def test_predictive_rul_agrees_with_the_clock_and_widens_with_vb_uncertainty():
    """``rul="predictive"`` on a clean steel-slot tool: the median of the predictive RUL is
    within 3 % of the clock RUL at the mean state (the RUL is near-linear in the state over
    its spread), its 90 % interval brackets it and is at least as wide as the multiplier-only
    interval (it also carries VB_n's and s's variance), the samples are the same on a repeated
    call (fixed draws); a one-state check: with P = diag(0, var_k, 0, ...) the quantiles are
    the clock RUL at k -+ 1.645 sigma_k, as the clock interval says."""
    env = gym.make("CNCMill-v0", scenario="steel-slot")
    env.reset(seed=5)
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"))
    clock, pred = WearEKF(rul="clock"), WearEKF(rul="predictive")
    clock.reset(ctx)
    pred.reset(ctx)
    for t in range(60):
        obs, *_ = env.step(np.zeros(1, np.float32))
        clock.update(obs)
        pred.update(obs)
        if t in (10, 30, 59):
            a, b = clock.estimate(), pred.estimate()
            assert a.soh == b.soh and a.soh_std == b.soh_std  # the RUL mode changes nothing else
            assert b.rul_seconds == pytest.approx(a.rul_seconds, rel=0.03)
            (lo_c, hi_c), (lo_p, hi_p) = clock.rul_interval(), pred.rul_interval()
            assert lo_p <= b.rul_seconds <= hi_p and hi_p - lo_p >= 0.95 * (hi_c - lo_c)
    np.testing.assert_array_equal(pred.rul_samples(), pred.rul_samples())
    P = np.zeros_like(pred.kf.P)
    P[1, 1] = 0.02**2
    pred.kf.P = P
    lo, hi = pred.rul_interval()
    k = float(pred.kf.x[1])
    exact = (pred._rul(float(pred.kf.x[0]), k + 1.6449 * 0.02), pred._rul(float(pred.kf.x[0]), k - 1.6449 * 0.02))
    assert lo == pytest.approx(exact[0], rel=0.02) and hi == pytest.approx(exact[1], rel=0.02)
    with pytest.raises(ValueError, match="rul"):
        WearEKF(rul="trend")


#: (VB [m], SOH std, RUL [s]) after passes 1, 6 and 12 of a shop steel-slot tool (seed 11),
#: computed with the filters of commit f7da30a (before the chip state's default, the feed
#: families and the predictive RUL's default); cnc-gym 0.1's filter and the chip-blind,
#: clock-RUL honest filter must still give them.
GOLDEN_TORQUE_ONLY = {
    "v1": [(1.2231807021853082e-05, 0.0051787731319390285, 1654.4066570739708),
           (2.266067975921779e-05, 0.002772875776111413, 517.1769139468262),
           (2.6547254533878192e-05, 0.0025294249067576713, 895.2185247695757)],
    "nominal": [(1.3181089994676338e-05, 0.017412495336210906, 1648.4647347482235),
                (1.8595202741013608e-05, 0.01791291798426836, 1571.544157815237),
                (2.2708800883865055e-05, 0.01815256509751298, 1729.956142767939)],
}


def test_the_torque_only_filters_keep_their_numbers():
    env = gym.make("CNCMill-v0", scenario="steel-slot", realism="shop")
    env.reset(seed=11)
    obs = [env.step(np.zeros(1, np.float32))[0] for _ in range(12)]
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"), "shop")
    for name, ekf in (("v1", WearEKF.v1()), ("nominal", WearEKF(chip_monitor=False, rul="clock"))):
        ekf.reset(ctx)
        rows = []
        for o in obs:
            ekf.update(o)
            e = ekf.estimate()
            rows.append((e.vb, e.soh_std, e.rul_seconds))
        np.testing.assert_allclose([rows[i] for i in (0, 5, 11)], GOLDEN_TORQUE_ONLY[name], rtol=1e-9, err_msg=name)
