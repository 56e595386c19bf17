"""The chip monitor (cnc_gym.agents.chip): a two-sided CUSUM on the torque's 1 x rev / tooth-line
log amplitude ratio against a per-job level."""

from dataclasses import replace

import numpy as np
import pytest

from cnc_gym.agents.chip import ChipMonitor, ChipMonitorParams, jump_moments
from cnc_gym.machine.features import DEFAULT_LAYOUT, layout

REV, TOOTH, PATH = (DEFAULT_LAYOUT.index(n) for n in ("torque.rev_energy", "torque.tooth_energy", "path_id"))


def _observations(l, path=None):
    """Observations whose log amplitude ratio 1/2 ln(E_rev / E_tooth) is ``l`` (the rest zero)."""
    obs = np.zeros((len(l), DEFAULT_LAYOUT.size))
    obs[:, TOOTH] = 2.0
    obs[:, REV] = 2.0 * np.exp(2.0 * np.asarray(l))
    if path is not None:
        obs[:, PATH] = path
    return obs


def _alarms(obs, params=None):
    m = ChipMonitor(params)
    m.reset(DEFAULT_LAYOUT)
    for o in obs:
        m.update(o)
    return m.alarms


def test_the_statistic_is_the_log_amplitude_ratio():
    assert ChipMonitor.statistic(4.0 * np.e**2, 4.0) == pytest.approx(1.0)
    assert ChipMonitor.statistic(0.0, 1.0) is None and ChipMonitor.statistic(1.0, np.nan) is None


@pytest.mark.parametrize("sign", [1, -1])
def test_a_level_shift_of_four_spreads_is_declared_within_three_passes_either_way(sign):
    """l at 0.3 +- 0.1 for 100 passes (a shop tool's spread with runout), then 0.3 +- 0.4 (a chip
    on either flute of the runout's pair): each pass adds z - k ~ 3 to the CUSUM, which passes
    h = 6 on the shift's third pass at the latest; on its side, and nothing before."""
    rng = np.random.default_rng(1)
    l = 0.3 + 0.1 * rng.standard_normal(160)
    l[100:] += sign * 0.4
    alarms = _alarms(_observations(l))
    assert alarms and 101 <= alarms[0].pass_index <= 103 and alarms[0].side == sign
    assert alarms[0].level == pytest.approx(0.3, abs=0.025)  # the in-control level: the run's passes left it
    assert all(a.pass_index > 100 for a in alarms)


def test_a_second_chip_is_declared_after_the_first_restart():
    """Two 4-spread shifts 40 passes apart: both declared within 4 passes; the passes between
    the shift and its alarm leave the level, so the spread kept across the restart is the
    in-control one, not one the shift inflated."""
    rng = np.random.default_rng(3)
    l = 0.3 + 0.1 * rng.standard_normal(220)
    l[100:] += 0.4
    l[140:] += 0.4
    m = ChipMonitor()
    m.reset(DEFAULT_LAYOUT)
    for o in _observations(l):
        m.update(o)
    passes = [a.pass_index for a in m.alarms]
    assert len(passes) == 2 and 101 <= passes[0] <= 104 and 141 <= passes[1] <= 144, passes
    kept_variance = next(iter(m._levels.values())).kept[0]  # kept at the second restart
    # three passes of a 4-spread shift left in would make it ~2.5 x 0.1^2
    assert 0.5 * 0.1**2 < kept_variance < 1.5 * 0.1**2, kept_variance / 0.1**2


def test_jobs_keep_levels_of_their_own():
    """Two jobs alternating (path ids 0 and 1) whose levels differ by 20 spreads: no alarm --
    one pooled level would alarm on the first pass of the other job."""
    rng = np.random.default_rng(2)
    path = np.arange(300) % 2
    l = np.where(path == 0, 0.1, 0.5) + 0.02 * rng.standard_normal(300)
    assert _alarms(_observations(l, path)) == []


@pytest.mark.slow
def test_false_alarms_on_in_control_lives_are_rare():
    """300 tool lives of 300 passes, each at a level and spread of its own (Gaussian): at most
    2 alarms in 90,000 passes (measured: 1) -- the in-control run length is hundreds of tool
    lives."""
    rng = np.random.default_rng(0)
    total = 0
    for _ in range(300):
        l = rng.uniform(-0.5, 0.5) + rng.uniform(0.05, 0.3) * rng.standard_normal(300)
        total += len(_alarms(_observations(l)))
    assert total <= 2


@pytest.fixture(scope="module")
def chipped_life():
    """A shop steel-slot life with the chip hazard raised so that a ~40 um chip comes mid-life."""
    from cnc_gym.agents.episodes import record_tools
    from cnc_gym.effects.realism import Chipping, EdgeHazard, Realism

    realism = replace(Realism(), chipping=Chipping(jump_range=(39e-6, 41e-6), hazard=EdgeHazard(0.03, 3.0)))
    return record_tools("steel-slot", 1, 12, num_envs=1, progress=False, realism=realism)[0]


@pytest.mark.slow
def test_a_known_chip_on_a_simulated_shop_life_is_declared_within_three_passes(chipped_life):
    """A shop steel-slot life (every nuisance: runout, edge spread, sensors ...) with the chip
    hazard raised so that a 40 um chip comes mid-life (seed 12: after pass 246, first seen in
    pass 248's signals): declared within 3 passes, and no alarm before it. Not every chip is
    visible so: the 1 x rev amplitude is the length of runout's vector plus the chip's, which a
    chip at right angles to runout hardly changes (of 10 observable 30-50 um chips on 8 lives
    like this one, 7 were declared, 6 of them within 2 passes; one missed came a pass after
    another)."""
    life = chipped_life
    chips = np.asarray(life.draws["chips"])
    first_seen = int(np.flatnonzero(chips > 0)[0]) + 2  # the chip follows pass index + 1; its signals the next
    assert first_seen == 248 and 39 <= 1e6 * (life.vb[first_seen - 1] - life.vb[first_seen - 2]) <= 42
    alarms = _alarms(life.observations[1:])
    assert alarms and 0 <= alarms[0].pass_index - first_seen <= 3, [a.pass_index for a in alarms]


def test_the_monitor_refuses_a_layout_without_its_features_and_bad_parameters():
    m = ChipMonitor()
    with pytest.raises(ValueError, match="torque.rev_energy"):
        m.reset(layout(("speed", "current")))
    with pytest.raises(RuntimeError, match="reset"):
        ChipMonitor().update(np.zeros(DEFAULT_LAYOUT.size))
    m.reset(DEFAULT_LAYOUT)
    with pytest.raises(ValueError, match="features"):
        m.update(np.zeros(5))
    for bad in ({"h": 0.0}, {"k": -1.0}, {"warmup": 2}, {"warmup": 40}, {"window": 0}, {"jump_range": (5e-5, 1e-5)}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            ChipMonitorParams(**bad)


def test_the_jump_prior_is_the_published_chip_size():
    mean, var = ChipMonitor().jump_prior()
    assert mean == pytest.approx(40e-6) and var == pytest.approx((40e-6) ** 2 / 12)


def test_jump_moments_of_a_first_and_a_second_chip():
    """A first chip raises VB by j ~ U(20, 60) um; once the largest flute is 60 um ahead, a chip
    raises it only if it lands there (1 in 4 flutes)."""
    mean, var = jump_moments(0.0, 4, (20e-6, 60e-6))
    assert mean == pytest.approx(40e-6) and var == pytest.approx((40e-6) ** 2 / 12, rel=1e-4)
    mean, var = jump_moments(60e-6, 4, (20e-6, 60e-6))
    assert mean == pytest.approx(10e-6) and var == pytest.approx((40e-6) ** 2 / 12 / 4 + 3 / 16 * (40e-6) ** 2,
                                                                 rel=1e-4)
    assert jump_moments(30e-6, 4, (20e-6, 60e-6))[0] == pytest.approx(
        0.25 * 40e-6 + 0.75 * np.mean(np.maximum(np.linspace(20e-6, 60e-6, 100001) - 30e-6, 0)), rel=1e-4)


@pytest.mark.slow
def test_the_ekf_follows_a_declared_chip(chipped_life):
    """The shipped EKF with ``chip_monitor`` on the life above: one more state (c), raised by the
    published chip's mean (40 um) at the monitor's alarm (36 um at the life's end, the torque's
    pull). Its VB error is the same after the chip as before (it carries a +16 um bias from
    the edge/wear confound through it), while the chip-blind filter's falls by ~3/4 of the chip
    (the mean torque sees a quarter of it: one flute of four). On a context that publishes no
    chipping the monitor is not built (7 states)."""
    from cnc_gym.agents.belief import context_for
    from cnc_gym.agents.ekf import CHIP, STATES, WearEKF
    from cnc_gym.benchmarks.soh_tracks import track

    life = chipped_life
    ctx = context_for("steel-slot", "shop")  # the published chips: U(20, 60) um at the shop's hazard
    on, off = WearEKF(chip_monitor=True), WearEKF(chip_monitor=False)
    tr_on, tr_off = track(on, ctx, life), track(off, ctx, life)
    assert on.kf.x.size == len(STATES) + 1 and off.kf.x.size == len(STATES)
    assert [a.pass_index for a in on.chips.alarms] == [250]
    assert 30e-6 < on.kf.x[CHIP] < 50e-6
    truth = life.vb[1:]
    before, after = slice(219, 246), slice(252, 290)  # passes 220-246 and 253-290 (rows t - 1)
    change = {name: 1e6 * (np.mean(tr.vb[after] - truth[after]) - np.mean(tr.vb[before] - truth[before]))
              for name, tr in (("on", tr_on), ("off", tr_off))}
    assert abs(change["on"]) < 8 and change["off"] < -20, change
    assert np.mean(tr_on.soh_std[after]) > np.mean(tr_off.soh_std[after])  # the jump's variance is in the band
    clean = WearEKF(chip_monitor=True)
    clean.reset(context_for("steel-slot", "clean"))
    assert clean.chips is None and clean.kf.x.size == len(STATES)


@pytest.mark.slow
def test_a_steady_climbing_level_is_not_a_chip():
    """Without runout l is steadier (0.02-0.04 from pass to pass) and climbs ~0.15 per 100
    passes with the wear (measured on steel-slot lives with one nuisance each): the spread's
    floor keeps the window's lag from reading as a shift, on 100 such lives of 400 passes; and
    a chip there (+0.5 in l) is still declared within 3 passes."""
    from cnc_gym.agents.chip import SPREAD_FLOOR

    rng = np.random.default_rng(5)
    total = 0
    for _ in range(100):
        l = -3.1 + 0.0018 * np.arange(400) + rng.uniform(0.02, 0.04) * rng.standard_normal(400)
        total += len(_alarms(_observations(l)))
    assert total == 0 and SPREAD_FLOOR == 0.05
    l = -3.1 + 0.0018 * np.arange(300) + 0.03 * rng.standard_normal(300)
    l[200:] += 0.5
    alarms = _alarms(_observations(l))
    assert [a.pass_index for a in alarms][:1] and 201 <= alarms[0].pass_index <= 203
