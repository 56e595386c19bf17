"""The filters' measurement families (cnc_gym.agents.measurements): the feed-drive currents read
by name, their pass model, their edge responses, and the filter that uses what the layout has."""

from dataclasses import replace

import numpy as np
import pytest

from cnc_gym.agents.baselines import EstimatorContext
from cnc_gym.agents.ekf import EDGE_STEP, STATES, WearEKF, calibrate_pass_model, edge_models
from cnc_gym.agents.measurements import FEED_CHANNELS, Family, columns, feed_families, measure
from cnc_gym.machine.features import DEFAULT_LAYOUT, layout
from cnc_gym.effects.realism import get_realism
from cnc_gym.shop.scenarios import get_scenario

from _lives import live_passes

FEED = ("torque", "speed", "current", "feed_current_x", "feed_current_y")


def test_measure_reads_each_family_by_name():
    lay = layout(FEED)
    fams = (Family("torque"),) + feed_families(lay)
    obs = np.zeros(lay.size)
    for k, f in enumerate(fams):
        mean, energy, air = f.names
        obs[lay.index(mean)], obs[lay.index(energy)], obs[lay.index(air)] = 5.0 + k, 4.0 * (k + 1) ** 2, 1.0
    z = measure(obs, columns(lay, fams), referenced=True)
    np.testing.assert_allclose(z, [4.0, 2.0, 5.0, 4.0, 6.0, 6.0])
    np.testing.assert_allclose(measure(obs, columns(lay, fams)), [5.0, 2.0, 6.0, 4.0, 7.0, 6.0])
    obs[lay.index("feed_current_y.tooth_energy")] = -1e-12  # a rounding below zero reads as no line
    assert measure(obs, columns(lay, fams))[-1] == 0.0
    batch = np.stack([obs, obs])
    assert measure(batch, columns(lay, fams)).shape == (2, 6)


def test_feed_families_only_where_the_layout_has_them():
    assert feed_families(DEFAULT_LAYOUT) == ()
    assert [f.channel for f in feed_families(layout(FEED))] == list(FEED_CHANNELS)
    assert [f.channel for f in feed_families(layout(("torque", "feed_current_y")))] == ["feed_current_y"]
    assert feed_families(layout(FEED), use=False) == ()
    with pytest.raises(ValueError, match="channel"):
        Family("spindle_vibration")
    # the floor is the channel's per-sample noise in the torque's proportion (0.002 of 0.05 N m)
    assert Family("feed_current_x").floor == pytest.approx((0.04 * 0.02, 0.04 * 0.02))


def test_the_feed_pass_model_keeps_the_torque_and_sees_the_wear():
    sc = get_scenario("steel-slot")
    torque = calibrate_pass_model(sc, True, strength_range=(0.8, 1.2))
    both = calibrate_pass_model(sc, True, strength_range=(0.8, 1.2), feed=FEED_CHANNELS)
    assert both.coefficients.shape == (6, torque.coefficients.shape[1])
    np.testing.assert_allclose(both.coefficients[:2], torque.coefficients, rtol=1e-9)  # the same passes, more channels
    h, h10 = both.features(100e-6, 1.0), both.features(110e-6, 1.0)
    rise = (h10 - h) / np.abs(h)
    # per 10 um of VB: the referenced torque +1.9 %, its tooth line ~0; the slot's feed (x)
    # current's mean and tooth line ~ +4.8 % (docs/model.md sec. 9.4), the cross current's mean like the torque
    assert 0.015 < rise[0] < 0.025 and abs(rise[1]) < 1e-3
    assert 0.035 < abs(rise[2]) < 0.065 and 0.035 < rise[3] < 0.065
    assert 0.01 < rise[4] < 0.025
    assert max(both.residual_std[2:]) < 0.01  # A, against currents of 0.1-1 A


@pytest.mark.slow
def test_the_table_force_holds_the_radial_coefficients():
    sc = get_scenario("steel-slot")
    base = calibrate_pass_model(sc, True, strength_range=(0.8, 1.2), feed=FEED_CHANNELS)
    models = edge_models(sc, (0.8, 1.2), 0, FEED_CHANNELS)
    assert len(models) == 4 and len(edge_models(sc, (0.8, 1.2))) == 2
    h0 = base.features(100e-6, 1.0)
    k_rc, k_re = ((m.features(100e-6, 1.0) - h0) / np.abs(h0) for m in models[2:])
    # K_rc and K_re x 1.07 leave the spindle torque alone and move the table's currents: K_rc
    # the feed (x) current's mean by ~1.5 %, K_re that and the cross current's tooth line by ~2.4 %
    assert np.all(np.abs(k_rc[:2]) < 1e-3) and np.all(np.abs(k_re[:2]) < 1e-3)
    assert 0.01 < -k_rc[2] < 0.02 and 0.01 < -k_re[2] < 0.03 and 0.015 < k_re[5] < 0.035
    assert np.max(np.abs(k_rc[2:])) < EDGE_STEP


def _life(channels, seed=3, passes=40):
    return live_passes(seed, passes, scenario="steel-slot", realism="shop", channels=channels, wear_scale=4.0)


@pytest.mark.slow
def test_the_filter_uses_what_the_layout_has():
    sc = get_scenario("steel-slot")
    lay = layout(FEED)
    ctx = EstimatorContext.from_scenario(sc, "shop", lay)
    feed, blind, v1 = WearEKF(feed_currents=True, chip_monitor=False), WearEKF(chip_monitor=False), WearEKF.v1()
    chip = WearEKF(feed_currents=True)
    for f in (feed, blind, v1, chip):
        f.reset(ctx)
    # 7 states, then the radial edge factors, the two feed gains and the torque's own gain
    assert feed.kf.x.size == len(STATES) + 5 and feed.kf.dim_z == 6
    assert chip.kf.x.size == len(STATES) + 6 and chip._edge_index == [3, 4, 8, 9]
    assert blind.kf.x.size == len(STATES) and blind.kf.dim_z == 2 and v1.kf.dim_z == 2
    # without feed channels the filter is the torque's, whatever it was asked
    plain = WearEKF(feed_currents=True, chip_monitor=False)
    plain.reset(EstimatorContext.from_scenario(sc, "shop"))
    assert plain.kf.x.size == len(STATES)
    with pytest.raises(ValueError, match="feed_currents"):
        WearEKF(feed_currents="yes")


@pytest.mark.slow
def test_the_torque_track_is_the_same_whichever_channels_are_recorded():
    """The chip-blind, feed-blind filter on a life recorded with the feed channels equals the
    one on the same life's default-layout columns: extra channels change nothing it reads."""
    sc = get_scenario("steel-slot")
    obs, _ = _life(FEED, passes=25)
    full = layout(FEED)
    cols = [full.index(n) for n in DEFAULT_LAYOUT.names]
    a, b = WearEKF(feed_currents=False), WearEKF(feed_currents=True)
    a.reset(EstimatorContext.from_scenario(sc, "shop", full))
    b.reset(EstimatorContext.from_scenario(sc, "shop"))
    for row in obs[1:]:
        a.update(row)
        b.update(row[cols])
        ea, eb = a.estimate(), b.estimate()
        assert (ea.vb, ea.soh_std, ea.rul_seconds) == (eb.vb, eb.soh_std, eb.rul_seconds)


@pytest.mark.slow
def test_the_feed_currents_separate_the_edge_from_the_wear():
    """Edge-coefficient spread alone (every other nuisance off): on six steel-slot tools the
    filter with the feed currents tracks VB closer than the torque's own filter, pooled
    (4.6 against 5.7 um: a fifth, not the half of the snapshot study, docs/model.md sec. 9.4)."""
    shop = get_realism("shop")
    edge_only = replace(shop, name="edge-only", **{name: replace(getattr(shop, name), enabled=False)
                                                     for name in ("runout", "material", "thermal", "sensors",
                                                                  "wear_shape", "chipping")})
    from cnc_gym.agents.episodes import record_tools

    tools = record_tools("steel-slot", 6, 700, num_envs=3, workers=1, realism=edge_only, channels=FEED)
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"), edge_only, layout(FEED))
    errors = {True: [], False: []}
    for life in tools:
        for use in errors:
            f = WearEKF(feed_currents=use)
            f.reset(ctx)
            for t in range(1, life.observations.shape[0]):
                f.update(life.observations[t])
                errors[use].append(f.estimate().vb - life.vb[t])
    rmse = {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in errors.items()}
    assert rmse[True] < 0.85 * rmse[False], rmse
