"""The renewal maintenance oracle (cnc_gym.agents.oracle): Dinkelbach's fixed point is the
least expected long-run cost per good part, and no policy beats it on replayed shifts."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from cnc_gym.agents.baselines import FixedIntervalPolicy
from cnc_gym.agents.episodes import ToolLife, ToolSet
from cnc_gym.agents.oracle import RenewalOracle, cycle_expectations, renewal_plan, wear_ratios
from cnc_gym.benchmarks.soh import run_shift
from cnc_gym.benchmarks.soh_shifts import TrackThreshold
from cnc_gym.env import DEFAULT_COSTS

LIMIT = 0.3e-3


def _lives(n, rng, passes=(6, 10)):
    out = []
    for _ in range(n):
        T = int(rng.integers(*passes))
        vb = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 1.7, T))])
        out.append(SimpleNamespace(vb=vb / vb[-1] * rng.uniform(1.0, 1.15) * LIMIT, vb_limit=LIMIT))
    return out


def test_cycle_expectations_by_hand():
    r = np.array([0.5, 0.9, 1.1])
    p = DEFAULT_COSTS.breakage.probability(r)
    cost, good = cycle_expectations(r)
    s = np.cumprod(1 - p)
    assert good == pytest.approx([s[0], s[0] + s[1], s[0] + s[1]])  # the third pass is worn: no good part
    assert cost[2] == pytest.approx(DEFAULT_COSTS.tool_cost + DEFAULT_COSTS.breakage_penalty * (1 - s[2])
                                    + DEFAULT_COSTS.scrap_penalty * s[2])
    # past the recorded end the ratio grows by the last pass's growth, as the replay extrapolates
    assert wear_ratios(np.array([0, 1, 2.0]) * 1e-4, 3e-4, 4) == pytest.approx([1 / 3, 2 / 3, 1, 4 / 3])


@pytest.mark.parametrize("seed", range(4))
def test_dinkelbach_finds_the_brute_force_optimum(seed):
    lives = _lives(3, np.random.default_rng(seed))
    plan = renewal_plan(lives, horizon=10)
    tables = [cycle_expectations(wear_ratios(life.vb, LIMIT, 10)) for life in lives]
    best = min(sum(c[n] for (c, _), n in zip(tables, ns)) / sum(g[n] for (_, g), n in zip(tables, ns))
               for ns in itertools.product(range(10), repeat=3))
    assert plan.cost_per_good_part == pytest.approx(best, rel=1e-12)
    assert plan.iterations <= 10


def _toollife(life):
    passes = life.vb.size - 1
    obs = np.zeros((passes + 1, 28), np.float32)
    return ToolLife("steel-slot", obs, life.vb, 1 - life.vb / LIMIT, LIMIT, 1.0)


def _plan_of(actor, tools, horizon=400):
    """The replacement pass of a deterministic actor (it reads the replay's tool and pass) per tool."""
    out = []
    for k in range(len(tools)):
        n = next(n for n in range(horizon) if actor.decide(SimpleNamespace(tool_index=k, pass_index=n)))
        out.append(n)
    return np.array(out)


def _ratio(tools, plan):
    tables = [cycle_expectations(wear_ratios(t.vb, LIMIT, 400)) for t in tools]
    return sum(c[n - 1] for (c, _), n in zip(tables, plan)) / sum(g[n - 1] for (_, g), n in zip(tables, plan))


def test_no_policy_beats_the_oracle_on_replayed_lives():
    """Lives whose last passes reach the breakage hazard's steep part. Exactly (expected long-run
    cost per good part of each plan): the renewal oracle is at or below every fixed interval and
    every threshold on the *true* SOH. On 100 replayed shifts (the same shift seeds): no rival's
    mean cost is below the oracle's beyond the paired difference's 95 % interval."""
    from cnc_gym.benchmarks import soh_stats

    rng = np.random.default_rng(7)
    tools = ToolSet([_toollife(life) for life in _lives(5, rng, passes=(30, 60))])
    oracle = RenewalOracle(list(tools))
    assert _ratio(tools, oracle.plan.passes) == pytest.approx(oracle.plan.cost_per_good_part)
    truth = {k: SimpleNamespace(soh=t.soh[1:], soh_std=np.zeros(t.passes)) for k, t in enumerate(tools)}
    rivals = {f"interval {n}": FixedIntervalPolicy(n) for n in (20, 25, 30, 35, 40, 45, 50)}
    rivals |= {f"threshold {h}": TrackThreshold(truth, h) for h in (0.0, 0.02, 0.05, 0.1, 0.2)}
    for name, rival in rivals.items():
        plan = (np.full(len(tools), rival.interval) if name.startswith("interval") else _plan_of(rival, tools))
        assert oracle.plan.cost_per_good_part <= _ratio(tools, plan) + 1e-12, name
    seeds = range(100)
    costs = {"oracle": [run_shift(tools, oracle, None, s, 300)["cost"] for s in seeds]}
    for name in ("interval 40", "threshold 0.05", "threshold 0.0"):
        rival = rivals[name]
        costs[name] = [run_shift(tools, rival, None, s, 300)["cost"] for s in seeds]
        diff = soh_stats.paired(costs["oracle"], costs[name])
        assert diff["low"] <= 0.0, (name, diff)  # the oracle is not worse beyond the interval
