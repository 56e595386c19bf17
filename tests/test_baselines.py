"""The open-loop Taylor prior and the maintenance policies."""

import gymnasium as gym
import numpy as np
import pytest

from cnc_gym.machine.features import DEFAULT_LAYOUT

import cnc_gym  # noqa: F401
from cnc_gym.agents.baselines import (
    CUT_TIME_FEATURE,
    EstimatorContext,
    FixedIntervalPolicy,
    TaylorPrior,
    ThresholdPolicy,
    threshold_rule,
)
from cnc_gym.shop.scenarios import get_scenario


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


@pytest.mark.slow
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


class _Scripted:
    """An estimator whose SOH after update k is ``sohs[k - 1]`` (std 0.01)."""

    def __init__(self, sohs):
        self.sohs = list(sohs)

    def reset(self, context, first_observation=None):
        self.k = 0

    def update(self, observation):
        self.k += 1

    def estimate(self):
        from cnc_gym.agents.baselines import Estimate

        return Estimate(self.sohs[self.k - 1], 0.01, 0.0, 1.0, 1.0)


def test_policies():
    ctx = EstimatorContext.from_scenario(get_scenario("steel-slot"))
    fixed = FixedIntervalPolicy(3)
    fixed.reset(ctx)
    obs = np.zeros(DEFAULT_LAYOUT.size)
    # the shift's first observation (0 passes), then passes 1, 2, 3: replace; the new tool's passes 1, 2;
    # it breaks on its pass 2 (a fresh tool waits: never replaced), whose passes 1, 2, 3 follow
    actions = [fixed.act(obs, broke=False) for _ in range(4)]
    actions += [fixed.act(obs, broke=False), fixed.act(obs, broke=True)]
    actions += [fixed.act(obs, broke=False) for _ in range(3)]
    assert actions == [0, 0, 0, 1, 0, 0, 0, 0, 1]
    # the rule: SOH less the last drop less 1.645 std at or below the threshold
    assert threshold_rule(0.2, 0.32, 0.0, 0.1) == 1 and threshold_rule(0.2, 0.25, 0.0, 0.1) == 0
    assert threshold_rule(0.2, None, 0.07, 0.1) == 1 and threshold_rule(0.2, None, 0.05, 0.1) == 0
    scripted = _Scripted([0.5, 0.3, 0.1])
    threshold = ThresholdPolicy(scripted, 0.05)
    threshold.reset(ctx)
    seen = [threshold.act(obs + k, broke=False) for k in (0, 1, 1, 2, 3)]  # reset obs, 0.5, held, 0.3, 0.1
    assert seen == [0, 0, 0, 0, 1] and scripted.k == 3  # a repeated observation (held) is not taken twice
    assert threshold.act(obs + 4, broke=False) == 0 and scripted.k == 1  # the replaced tool: a fresh estimate
    assert threshold.act(obs + 5, broke=True) == 0 and scripted.k == 1  # the broken tool's pass: not taken, no replacement
    assert threshold.act(obs + 6, broke=False) == 0 and scripted.k == 1  # the fresh tool's first pass: a fresh estimate
    with pytest.raises(ValueError, match="interval"):
        FixedIntervalPolicy(0)
    with pytest.raises(ValueError, match="threshold"):
        ThresholdPolicy(_Scripted([1.0]), 1.5)
