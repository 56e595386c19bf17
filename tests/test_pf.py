"""The particle filter (``cnc_gym.agents.pf.WearPF``): the EKF's model on particles, seeded,
nominal knowledge only, tempering that keeps the sample alive, declared chips as jumps."""

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("progpy")

from _lives import live_passes  # noqa: E402

from cnc_gym.agents.baselines import EstimatorContext  # noqa: E402
from cnc_gym.agents.ekf import CHIP, WearEKF  # noqa: E402
from cnc_gym.agents.pf import DISCOUNT, NOISE_SCALE, PF_STATES, WearPF, _temper  # noqa: E402
from cnc_gym.machine.features import layout  # noqa: E402
from cnc_gym.shop.scenarios import get_scenario  # noqa: E402

RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


def _life(seed: int, passes: int, realism: str = "shop", scenario: str = "steel-slot"):
    return live_passes(seed, passes, scenario=scenario, realism=realism)


def _run(est, ctx, obs):
    est.reset(ctx, first_observation=obs[0])
    out = []
    for row in obs[1:]:
        est.update(row)
        out.append(est.estimate())
    return out


@pytest.fixture(scope="module")
def shop():
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"), "shop")
    obs, vb = _life(5, 60)
    return ctx, obs, vb


def test_the_particles_run_the_ekfs_model(shop):
    """One model, two filters: the particle filter runs the EKF's own batch-first model
    (``WearEKF.step``, ``vb_max_of``, ``outputs``) on its cloud and restates none of it, and the
    cloud's values are each particle's as the EKF computes it for one state."""
    ctx, obs, _ = shop
    ekf, pf = WearEKF(), WearPF(particles=16)
    ekf.reset(ctx)
    pf.reset(ctx)
    for row in obs[1:30]:
        ekf.update(row)
        pf.update(row)
    assert not any(hasattr(WearPF, name) for name in ("_vb", "_vb_max", "_step"))
    states = pf.particles()
    cloud = states[:ekf.kf.x.size]
    pf.ekf._job = ekf._job
    vb, stepped, z = ekf.vb_max_of(cloud), ekf.step(cloud, 2.5), ekf.outputs(cloud)
    assert vb.shape == (16,) and stepped.shape == cloud.shape and z.shape == (2, 16)
    np.testing.assert_array_equal(pf._h(states), (pf._W @ z).T)
    for i in (0, 7, 15):
        x = cloud[:, i]
        assert isinstance(ekf.vb_max_of(x), float)
        assert vb[i] == pytest.approx(ekf.vb_max_of(x), rel=1e-14)
        np.testing.assert_allclose(stepped[:, i], ekf.step(x, 2.5), rtol=1e-14)
        np.testing.assert_allclose(z[:, i], ekf.outputs(x), rtol=1e-13)
    assert np.all(stepped[0] > cloud[0])  # 2.5 engaged seconds wear every particle
    assert states.shape == (len(PF_STATES), 16)
    assert np.all(states[0] >= 0) and np.all(states[CHIP] >= 0)  # ProgPy's state limits


def test_seeded(shop):
    """The same life twice gives the same track bit for bit, another seed another one, and
    numpy's global generator (which filterpy's resampler draws from) is left as it was. (A
    scrambled truth leaves the track bit-identical: tests/test_soh_benchmark.py.)"""
    ctx, obs, _ = shop
    a = _run(WearPF(particles=200), ctx, obs[:25])
    b = _run(WearPF(particles=200), ctx, obs[:25])
    c = _run(WearPF(particles=200, seed=7), ctx, obs[:25])
    assert [e.vb for e in a] == [e.vb for e in b] and [e.soh_std for e in a] == [e.soh_std for e in b]
    assert [e.vb for e in a] != [e.vb for e in c]
    np.random.seed(11)
    np.random.random(7)
    state = np.random.get_state()
    _run(WearPF(particles=50), ctx, obs[:5])
    after = np.random.get_state()
    assert after[0] == state[0] and after[2:] == state[2:]  # the position in the stream too
    np.testing.assert_array_equal(after[1], state[1])


def test_tracks_a_shop_tool_with_an_honest_interval(shop):
    """Sixty shop-floor passes: the VB error stays within ~3 of the filter's sigmas and the
    RUL falls as the tool wears; the estimate is a proper SOH."""
    ctx, obs, vb = shop
    out = _run(WearPF(), ctx, obs)
    err = np.array([e.vb for e in out]) - vb[1:]
    sigma = np.array([e.soh_std for e in out]) * ctx.vb_limit
    assert np.sqrt(np.mean(err**2)) < 10e-6
    assert np.mean(np.abs(err) <= 3 * sigma) > 0.9
    assert all(0.0 < e.soh <= 1.0 and e.soh_std > 0 for e in out)
    assert out[-1].rul_passes < out[5].rul_passes
    assert np.isfinite(out[-1].rul_seconds)


@pytest.mark.slow
def test_learns_a_fast_tool_the_prior_misses():
    """A clean steel-slot tool that wears off-nominal (the EKF's test tool, seed 3): after
    120 passes the filter is within 4 um where the prior is > 10 um off."""
    from cnc_gym.agents.baselines import TaylorPrior

    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"))
    obs, vb = _life(3, 120, realism="clean")
    pf, prior = _run(WearPF(), ctx, obs), _run(TaylorPrior(), ctx, obs)
    assert abs(prior[-1].vb - vb[-1]) > 10e-6
    assert abs(pf[-1].vb - vb[-1]) < 4e-6


def test_the_kernel_keeps_the_clouds_mean_and_covariance(shop):
    """Liu & West's kernel: over many draws the cloud's mean and covariance, correlations
    included, are what they were (a per-state kernel would shrink each correlation by a^2)."""
    ctx, _, _ = shop
    pf = WearPF(particles=20000, discount=0.95)
    pf.reset(ctx)
    rng = np.random.default_rng(3)
    x = np.zeros((len(PF_STATES), 20000))
    x[0] = 100e-6 + 10e-6 * rng.standard_normal(20000)
    x[1] = 1.0 + 0.1 * (0.9 * (x[0] - 100e-6) / 10e-6 + np.sqrt(1 - 0.81) * rng.standard_normal(20000))
    x[2] = 1.0 + 0.05 * rng.standard_normal(20000)
    y = pf._kernel(x.copy())
    np.testing.assert_allclose(y[:3].mean(axis=1), x[:3].mean(axis=1), rtol=2e-3)
    np.testing.assert_allclose(y[:3].std(axis=1), x[:3].std(axis=1), rtol=0.02)
    assert np.corrcoef(y[0], y[1])[0, 1] == pytest.approx(np.corrcoef(x[0], x[1])[0, 1], abs=0.01)
    assert np.corrcoef(x[0], y[0])[0, 1] < 0.999  # it moved the particles


def test_tempering_keeps_the_effective_sample_size():
    rng = np.random.default_rng(0)
    log_lik = -0.5 * (rng.standard_normal(1000) * 30.0) ** 2  # an outlier pass: one particle near it
    phi = _temper(log_lik, 1.0, 500.0)
    w = np.exp(phi * (log_lik - log_lik.max()))
    assert 0 < phi < 1 and w.sum() ** 2 / np.sum(w * w) == pytest.approx(500.0, rel=0.01)
    assert _temper(np.zeros(1000), 1.0, 500.0) == 1.0  # a flat likelihood in one step
    assert _temper(-0.5 * rng.standard_normal(1000) ** 2 * 1e-3, 0.25, 500.0) == 0.25  # never past what is left


def test_a_declared_chip_is_a_jump_in_every_particle(shop):
    """The monitor's alarm adds a chip of U(chip range) on one of N flutes to each particle:
    c rises from 0 to between the smallest chip and the largest, and VB_max with it."""
    ctx, obs, _ = shop
    pf = WearPF(particles=400)
    pf.reset(ctx)
    for row in obs[1:20]:
        pf.update(row)
    before = pf.estimate().vb
    lo, hi = pf.ekf.settings.chip_range
    c = pf._jump(np.zeros(4000))
    assert np.all((c >= 0) & (c <= hi)) and np.mean(c >= lo) > 0.99  # from c = 0 every flute chips by j
    pf.ekf.chips.update = lambda obs: object()  # the next pass's alarm (the monitor's own test: test_chip)
    pf.update(obs[20])
    assert pf.alarm is not None
    x = pf.particles()
    assert np.all(x[CHIP] > 0) and lo <= np.median(x[CHIP]) <= hi
    assert pf.estimate().vb > before + 0.5 * lo


def test_refuses_bad_arguments_and_a_layout_without_the_torque():
    for kwargs, name in (({"particles": 5}, "particles"), ({"particles": 10.5}, "particles"), ({"seed": -1}, "seed"),
                         ({"discount": 0.3}, "discount"), ({"noise_scale": 0.0}, "noise_scale"),
                         ({"noise_scale": float("nan")}, "noise_scale"), ({"hazard_chips": 1}, "hazard_chips")):
        with pytest.raises(ValueError, match=name):
            WearPF(**kwargs)
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"), "shop", layout(("speed", "current")))
    with pytest.raises(ValueError, match="torque"):
        WearPF().reset(ctx)
    with pytest.raises(RuntimeError, match="reset"):
        WearPF().update(np.zeros(3))


def test_the_defaults_are_the_tuning_benchmarks_best():
    """``DISCOUNT`` and ``NOISE_SCALE`` are the pair ``benchmarks/pf_tuning.py`` found best on
    the SOH benchmark's training lives (results/pf_tuning.json)."""
    best = json.loads((RESULTS / "pf_tuning.json").read_text())["best"]
    assert (DISCOUNT, NOISE_SCALE) == (best["discount"], best["noise_scale"])
