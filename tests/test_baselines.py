"""The open-loop Taylor prior and the maintenance policies."""

import gymnasium as gym
import numpy as np
import pytest

from cnc_gym.features import DEFAULT_LAYOUT

import cnc_gym  # noqa: F401
from cnc_gym.agents.baselines import (
    CUT_TIME_FEATURE,
    EstimatorContext,
    FixedIntervalPolicy,
    OraclePolicy,
    TaylorPrior,
    ThresholdPolicy,
)
from cnc_gym.scenarios import get_scenario


def test_taylor_prior_follows_the_nominal_law_and_spreads_with_the_rate():
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"))
    prior = TaylorPrior()
    prior.reset(ctx)
    life = float(ctx.wear_law.tool_life(ctx.cutting_speed, ctx.feed_per_tooth, ctx.depth_of_cut))
    obs = np.zeros(DEFAULT_LAYOUT.size)
    for k in (1, 2):
        obs[CUT_TIME_FEATURE] = k * life / 4
        prior.update(obs)
    est = prior.estimate()
    expected_vb = float(ctx.wear_law.vb(life / 2, ctx.cutting_speed, ctx.feed_per_tooth, ctx.depth_of_cut))
    assert est.vb == pytest.approx(expected_vb)
    assert est.soh == pytest.approx(1 - expected_vb / ctx.vb_limit)
    assert est.rul_seconds == pytest.approx(life / 2)
    assert est.rul_passes == pytest.approx(2.0)  # half the life left, a quarter of it per pass
    assert 0.02 < est.soh_std < 0.3
    obs[CUT_TIME_FEATURE] = life
    prior.update(obs)
    assert prior.estimate().soh == pytest.approx(0.0, abs=1e-9)  # the law reaches VB_lim at the Taylor life


def test_prior_on_the_env_uses_observations_only():
    env = gym.make("CNCMill-v0", scenario="steel-slot", wear_scale=20.0)
    obs, info = env.reset(seed=0)
    prior = TaylorPrior()
    prior.reset(EstimatorContext.from_scenario(get_scenario("steel-slot")))
    for _ in range(3):
        obs, *_ = env.step(np.zeros(1, np.float32))
        prior.update(obs)
    est = prior.estimate()
    assert 0 < est.soh < 1 and est.vb > 0  # wear_scale is unknown to the prior: it underestimates
    assert est.vb < env.unwrapped._core.sim.vb[0]


def test_policies():
    fixed = FixedIntervalPolicy(3)
    assert [fixed.act() for _ in range(8)] == [0, 0, 0, 1, 0, 0, 0, 1]
    threshold = ThresholdPolicy(0.1)
    prior_est = type("E", (), {"soh": 0.05})()
    assert threshold.act(prior_est) == 1
    oracle = OraclePolicy(0.3e-3)
    actions = [oracle.act(vb) for vb in (0.1e-3, 0.15e-3, 0.25e-3)]
    assert actions == [0, 0, 1]  # 0.25 + 0.10 would pass the limit on the next pass
    with pytest.raises(ValueError, match="interval"):
        FixedIntervalPolicy(0)
    with pytest.raises(ValueError, match="threshold"):
        ThresholdPolicy(1.5)
