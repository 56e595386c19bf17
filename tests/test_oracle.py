"""The maintenance oracles (cnc_gym.agents.oracle): Dinkelbach's fixed point is the least
expected long-run cost per good part; the shift oracle's backward induction is exact on the
replayed shift, at or below every plan, and no policy beats it on replayed shifts."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

from cnc_gym.agents.baselines import FixedIntervalPolicy
from cnc_gym.agents.episodes import ToolLife, ToolSet
from cnc_gym.agents.oracle import (RenewalOracle, ShiftOracle, cycle_expectations, renewal_plan, shift_expectations,
                                   shift_plan, wear_ratios)
from cnc_gym.benchmarks.soh import run_shift
from cnc_gym.benchmarks.soh_shifts import TrackThreshold
from cnc_gym.envs import DEFAULT_COSTS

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


@pytest.mark.slow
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


def _table(tools, shift_passes, passes):
    """The replacement table of a per-tool plan: replace tool i once it has cut passes[i]."""
    ages = np.arange(shift_passes + 1)
    per_tool = ages[None, :] >= np.asarray(passes)[:, None]
    return np.broadcast_to(per_tool, (shift_passes, len(tools), shift_passes + 1)).copy()


@pytest.mark.slow
def test_shift_expectations_match_the_replayed_shifts():
    """The exact recursion against the replay env's own draws: 2,000 shifts of 40 passes on
    tools whose hazard is high (kept to 1.3 x VB_lim), mean total cost and good parts within
    4 standard errors of E[cost], E[good]."""
    rng = np.random.default_rng(3)
    tools = ToolSet([_toollife(life) for life in _lives(2, rng, passes=(8, 12))])
    h, plan = 40, [14, 12]
    cost, good = shift_expectations(list(tools), h, _table(tools, h, plan))
    oracle_like = SimpleNamespace(decide=lambda env: int(env.pass_index >= plan[env.tool_index]))
    runs = [run_shift(tools, oracle_like, None, s, h) for s in range(2000)]
    totals = np.array([r["cost"] * max(r["good"], 1) for r in runs])
    goods = np.array([r["good"] for r in runs], dtype=float)
    assert np.mean([r["breaks"] for r in runs]) > 0.3 and np.mean([r["scrap"] for r in runs]) > 1.0  # both matter
    for mc, exact in ((totals, cost), (goods, good)):
        assert abs(mc.mean() - exact) < 4 * mc.std() / np.sqrt(mc.size), (mc.mean(), exact)


@pytest.mark.slow
def test_the_shift_oracle_s_own_expectations_match_its_replayed_shifts():
    """The shift oracle's table depends on the step (it lets the last tool run out the shift):
    its plan's E[cost] and E[good] against 3,000 replays of the oracle itself, within 4
    standard errors -- an off-by-one between the recursion's step and the replay's
    ``shift_step`` would move the end-of-shift decisions and show here."""
    rng = np.random.default_rng(4)
    tools = ToolSet([_toollife(life) for life in _lives(2, rng, passes=(8, 12))])
    h = 30
    oracle = ShiftOracle(list(tools), h)
    table = oracle.plan.replace
    assert not all(np.array_equal(table[0], table[s]) for s in range(h))  # step-dependent indeed
    runs = [run_shift(tools, oracle, None, s, h) for s in range(3000)]
    totals = np.array([r["cost"] * max(r["good"], 1) for r in runs])
    goods = np.array([r["good"] for r in runs], dtype=float)
    for mc, exact in ((totals, oracle.plan.expected_cost), (goods, oracle.plan.expected_good)):
        assert abs(mc.mean() - exact) < 4 * mc.std() / np.sqrt(mc.size), (mc.mean(), exact)


@pytest.mark.slow
def test_the_shift_oracle_is_at_or_below_every_plan():
    """600-pass shifts of 250-400-pass tools (the benchmark's sizes): the shift plan's expected
    cost per good part is strictly below the renewal plan's (which buys a tool for the last
    parts of the shift) and at or below every fixed interval's and every renewal-like plan
    shifted by a few passes; it is Dinkelbach's fixed point (lambda = its own ratio)."""
    rng = np.random.default_rng(5)
    lives = _lives(4, rng, passes=(250, 400))
    h = 600
    plan = shift_plan(lives, h)
    renewal = renewal_plan(lives)
    ratio = lambda passes: np.divide(*shift_expectations(lives, h, _table(lives, h, passes)))  # noqa: E731
    assert plan.cost_per_good_part < ratio(renewal.passes) * (1 - 1e-3)
    for n in range(150, 420, 10):
        assert plan.cost_per_good_part <= ratio(np.full(len(lives), n)) + 1e-12, n
    for shift in (-20, -5, 5):
        assert plan.cost_per_good_part <= ratio(renewal.passes + shift) + 1e-12, shift
    again = shift_plan(lives, h)
    assert again.cost_per_good_part == plan.cost_per_good_part and plan.iterations <= 20
    cost, good = shift_expectations(lives, h, plan.replace)
    assert cost / good == pytest.approx(plan.cost_per_good_part, rel=1e-12)


@pytest.mark.slow
def test_the_shift_oracle_is_not_beaten_on_replayed_shifts():
    """100 replayed shifts (common random numbers): no fixed interval and no threshold on the true
    SOH has a mean cost per good part below the shift oracle's beyond the 95 % interval of their
    ratio (``soh_stats.ratio_summary``, the benchmark's own test)."""
    from cnc_gym.benchmarks import soh_stats

    rng = np.random.default_rng(7)
    tools = ToolSet([_toollife(life) for life in _lives(5, rng, passes=(30, 60))])
    oracle = ShiftOracle(list(tools), 300)
    truth = {k: SimpleNamespace(soh=t.soh[1:], soh_std=np.zeros(t.passes)) for k, t in enumerate(tools)}
    seeds = range(100)
    base = [run_shift(tools, oracle, None, s, 300)["cost"] for s in seeds]
    for name, rival in {"interval 35": FixedIntervalPolicy(35), "interval 40": FixedIntervalPolicy(40),
                        "threshold 0.05": TrackThreshold(truth, 0.05), "threshold 0.0": TrackThreshold(truth, 0.0)}.items():
        costs = [run_shift(tools, rival, None, s, 300)["cost"] for s in seeds]
        ratio = soh_stats.ratio_summary(costs, base)
        assert ratio["high"] >= 1.0, (name, ratio)


def test_the_shift_oracle_refuses_a_longer_shift_and_bad_tables():
    lives = _lives(2, np.random.default_rng(1))
    oracle = ShiftOracle(lives, 10)
    with pytest.raises(ValueError, match="planned for 10-pass shifts of 2 tools"):
        oracle.decide(SimpleNamespace(shift_passes=12, tools=lives, shift_step=0, tool_index=0, pass_index=0))
    with pytest.raises(ValueError, match="3 tools"):
        oracle.decide(SimpleNamespace(shift_passes=10, tools=lives + lives[:1], shift_step=0, tool_index=0,
                                      pass_index=0))
    with pytest.raises(ValueError, match="replace must have shape"):
        shift_expectations(lives, 10, np.zeros((10, 2, 10), bool))
    with pytest.raises(ValueError, match="shift_passes"):
        shift_plan(lives, 0)
    with pytest.raises(ValueError, match="at least one tool life"):
        shift_plan([], 10)
    worn = [SimpleNamespace(vb=np.array([2 * LIMIT, 3 * LIMIT]), vb_limit=LIMIT)]  # past the limit from new
    with pytest.raises(ValueError, match="no replacement plan makes a good part"):
        shift_plan(worn, 10)


def test_percentile_ratio_interval_keeps_a_tie_dominated_sample_honest():
    """20 paired shifts equal but one (the reference broke a tool there): most resamples give a
    ratio of exactly 1, so the interval must reach 1 -- BCa's acceleration moved it below."""
    from cnc_gym.benchmarks import soh_stats

    den = np.full(20, 0.0433)
    den[1] = 0.20
    ratio = soh_stats.ratio_summary(den * 0 + 0.0433, den)
    assert ratio["mean"] < 1.0 and ratio["high"] == pytest.approx(1.0) and ratio["low"] < ratio["mean"]
