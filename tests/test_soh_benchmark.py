"""The SOH benchmark's pieces on hand-built tool lives (exact numbers), and its settings."""

import numpy as np
import pytest

from cnc_gym.agents.episodes import ToolLife, ToolSet
from cnc_gym.benchmarks import soh, soh_run
from cnc_gym.envs import DEFAULT_COSTS
from cnc_gym.machine.features import DEFAULT_LAYOUT

LIMIT = 0.3e-3


def _linear_tool(passes: int = 10) -> ToolLife:
    """VB grows by LIMIT / (passes - 0.5) per pass: it reaches the limit half-way through the last pass."""
    vb = np.arange(passes + 1) * LIMIT / (passes - 0.5)
    obs = np.zeros((passes + 1, DEFAULT_LAYOUT.size), np.float32)
    obs[:, DEFAULT_LAYOUT.index("cutting_time")] = np.arange(passes + 1) * 4.0  # 4 s of engaged cutting per pass
    return ToolLife("steel-slot", obs, vb, 1 - vb / LIMIT, LIMIT, 1.0)


def _perfect_track(tool: ToolLife, std: float = 1e-3) -> soh.Track:
    t = np.arange(1, tool.passes + 1, dtype=float)
    return soh.Track(tool.vb[1:].copy(), tool.soh[1:].copy(), np.full(t.size, std), soh.end_of_life(tool) - t)


def test_end_of_life_interpolates_the_crossing():
    assert soh.end_of_life(_linear_tool(10)) == pytest.approx(9.5)
    assert soh.end_of_life(_linear_tool(4)) == pytest.approx(3.5)


def test_metrics_of_a_perfect_track():
    tool = _linear_tool(10)
    m = soh.tool_metrics(_perfect_track(tool), tool)
    assert m["vb_rmse_um"] == 0 and m["vb_mae_um"] == 0 and m["soh_mae"] == 0  # both clipped to [0, 1] as the reward
    assert m["coverage_90"] == 1.0 and m["rul_rmse"] == 0 and m["phm08"] == 0 and m["alpha_lambda"] == 1.0
    assert m["prognostic_horizon"] == pytest.approx((9.5 - 1) / 9.5)  # right from the first pass


def test_metrics_of_a_biased_track():
    tool = _linear_tool(10)
    tr = _perfect_track(tool, std=np.nan)
    tr.vb = tr.vb + 10e-6
    tr.rul_passes = tr.rul_passes + 2.0  # two passes late everywhere
    m = soh.tool_metrics(tr, tool)
    assert m["vb_rmse_um"] == pytest.approx(10.0) and m["coverage_90"] is None
    assert m["rul_rmse"] == pytest.approx(2.0)
    assert m["phm08"] == pytest.approx(np.exp(2.0 / 10) - 1)  # late: a2 = 10, per prediction
    # |d| = 2 <= 0.2 RUL_true for RUL_true >= 10 passes only: none of this short life's last half
    assert m["alpha_lambda"] == 0.0


def test_oracle_and_a_perfect_threshold_policy_replace_before_the_limit():
    from cnc_gym.agents.baselines import FixedIntervalPolicy
    from cnc_gym.agents.oracle import ShiftOracle

    tools = ToolSet([_linear_tool(10)])
    oracle = soh.run_shift(tools, ShiftOracle(list(tools), 40), None, seed=0, shift_passes=40)
    tracks = {0: _perfect_track(tools[0])}
    threshold = soh.run_shift(tools, soh.TrackThreshold(tracks, 0.0), None, seed=0, shift_passes=40)
    for result in (oracle, threshold):
        # at most 9 good passes per tool (the 10th would end past the limit), no scrap, no breakage
        assert result["scrap"] == 0 and result["breaks"] == 0 and result["good"] == 40
        assert result["tools"] == 5 and result["cost"] == pytest.approx(5 * DEFAULT_COSTS.tool_cost / 40)
    assert threshold["planned_soh"] == pytest.approx([1 - 9 / 9.5] * 4)  # 9, 9, 9, 9 and 4 passes
    # the shift oracle knows 40 passes need 5 tools whatever it does, and spreads them (8 each):
    # the same tools, less time at the breakage hazard's 9th pass
    assert oracle["planned_soh"] == pytest.approx([1 - 8 / 9.5] * 4)
    never = soh.run_shift(tools, FixedIntervalPolicy(10**6), None, seed=0, shift_passes=40)
    assert never["scrap"] > 0 and never["cost"] > oracle["cost"]


def test_interval_policy_and_shift_rows():
    from cnc_gym.agents.baselines import FixedIntervalPolicy
    from cnc_gym.agents.oracle import ShiftOracle

    tools = ToolSet([_linear_tool(10)])
    result = soh.run_shift(tools, FixedIntervalPolicy(5), None, seed=0, shift_passes=30)
    assert result["tools"] == 6 and result["scrap"] == 0  # 5 passes a tool
    rows = soh.shift_rows([result], [soh.run_shift(tools, ShiftOracle(list(tools), 30), None, 0, 30)])
    # 30 passes take 4 tools (at most 9 good passes each): the shift oracle cuts 7 or 8 with each
    oracle = soh.run_shift(tools, ShiftOracle(list(tools), 30), None, 0, 30)
    assert oracle["tools"] == 4 and oracle["good"] == 30
    assert all(min(abs(s - (1 - n / 9.5)) for n in (7, 8)) < 1e-12 for s in oracle["planned_soh"])
    assert rows[0]["unused_life"] == pytest.approx((1 - 5 / 9.5) - np.mean(oracle["planned_soh"]))
    assert rows[0]["cost"] == pytest.approx(6 * DEFAULT_COSTS.tool_cost / 30)


def test_config_refuses_bad_settings():
    with pytest.raises(ValueError, match="seeds"):
        soh.BenchmarkConfig(seeds=0)
    with pytest.raises(ValueError, match="methods"):
        soh.BenchmarkConfig(methods=("ekf", "magic"))
    with pytest.raises(ValueError, match="time_budget"):
        soh.BenchmarkConfig(time_budget=-1.0)
    with pytest.raises(ValueError, match="held_out_scenarios"):
        soh.TrackSpec("x", "shop", ("steel-slot",), ("steel-slot",))
    with pytest.raises(KeyError):
        soh.TrackSpec("x", "factory", ("steel-slot",), ())
    with pytest.raises(ValueError, match="distinct"):
        soh.BenchmarkConfig(tracks=(soh.TRACKS[0], soh.TRACKS[0]))


def test_the_tracks_are_the_issue_s():
    clean, shop = soh.TRACKS
    assert (clean.name, clean.realism, shop.name, shop.realism) == ("clean", "clean", "shop", "shop")
    assert "job-shop" in shop.train_scenarios and shop.robustness and not clean.robustness
    for t in soh.TRACKS:  # one held-out scenario per track, never trained on
        assert len(t.held_out_scenarios) == 1 and not set(t.held_out_scenarios) & set(t.train_scenarios)
    assert soh.BenchmarkConfig().seeds == 5
    assert soh.METHODS == ("taylor_prior", "clairvoyant", "ekf_v1", "ekf", "pf", "supervised", "rl_lstm", "rl_stack",
                           "rl_belief", "rl_belief_only")
    assert soh.RL_POLICIES == ("rl_belief_maintenance", "rl_belief_only_maintenance", "rl_maintenance")


def test_gap_closed_by_hand():
    assert soh.gap_closed(20.0, 5.0, 0.0) == pytest.approx(0.75)  # 15 of the 20 um gap
    assert soh.gap_closed(10.0, 12.0, 2.0) == pytest.approx(-0.25)  # worse than the prior
    assert soh.gap_closed(10.0, 2.0, 2.0) == pytest.approx(1.0) and soh.gap_closed(8.0, 8.0, 2.0) == 0.0
    assert soh.gap_closed(3.0, 1.0, 3.0) is None  # no gap to close


SMALL_TRACKS = (soh.TrackSpec("clean", "clean", ("nasa-steel",), ("nasa-cast-iron",)),
                soh.TrackSpec("shop", "shop", ("nasa-steel",), ()))
SMALL = dict(seeds=2, train_tools=2, test_tools=1, shifts=1, shift_passes=60, supervised_epochs=20,
             supervised_calibration_tools=1,
             robustness_tools=1, robustness_scenario="nasa-steel", tracks=SMALL_TRACKS)


@pytest.fixture(scope="module")
def small_results(tmp_path_factory):
    results = soh.run(soh.BenchmarkConfig(**SMALL), progress=False)
    out = tmp_path_factory.mktemp("soh")
    soh.write(results, out)
    return results, out


@pytest.mark.slow
def test_the_benchmark_end_to_end_on_a_small_split(small_results):
    results, out = small_results
    clean, shop = results["tracks"]["clean"], results["tracks"]["shop"]
    assert clean["seeds_completed"] == [0, 1] and clean["splits"]["tool_level"] and shop["realism"] == "shop"
    for method in soh.METHODS:
        for sc in ("nasa-steel", "nasa-cast-iron"):
            cell = clean["estimation"][method][sc]["vb_rmse_um"]
            # the seeds have different test tools: their errors differ, so the interval has a width
            assert np.isfinite(cell["mean"]) and cell["n"] == 2 and cell["low"] < cell["mean"] < cell["high"]
        assert np.isfinite(shop["estimation"][method]["nasa-steel"]["vb_rmse_um"]["mean"])
    ekf = clean["estimation"]["ekf"]
    assert ekf["nasa-steel"]["vb_rmse_um"]["mean"] < 3.0  # um; the physics transfers to the held-out material too
    assert ekf["nasa-cast-iron"]["vb_rmse_um"]["mean"] < 5.0
    assert ekf["nasa-steel"]["coverage_90"]["mean"] > 0.5 and clean["estimation"]["rl_stack"]["nasa-steel"]["coverage_90"] is None
    # gap_closed: the prior 0 and the clairvoyant 1 by construction
    for T in (clean, shop):
        assert T["estimation"]["taylor_prior"]["nasa-steel"]["gap_closed"]["mean"] == pytest.approx(0.0)
        assert T["estimation"]["clairvoyant"]["nasa-steel"]["gap_closed"]["mean"] == pytest.approx(1.0)
    for policy in ("oracle", "fixed_interval", "threshold_ekf", "threshold_ekf_v1", "threshold_pf", "rl_belief_maintenance",
                   "rl_belief_only_maintenance", "rl_maintenance", "threshold_rl_belief"):
        assert results["tracks"]["clean"]["maintenance"][policy]["nasa-steel"]["cost"]["mean"] > 0
    import json

    written = json.loads((out / "soh.json").read_text())
    assert set(written) >= {"config", "tracks", "targets"} and set(written["tracks"]) == {"clean", "shop"}
    assert written["tracks"]["clean"]["estimation"]["ekf"]["nasa-steel"]["vb_rmse_um"] == ekf["nasa-steel"]["vb_rmse_um"]
    assert "| ekf | nasa-cast-iron (held out) |" in (out / "soh.md").read_text()
    from _png import assert_png_drawn

    for name in ("clean", "shop"):
        assert_png_drawn(out / f"soh_{name}.png")  # a real, non-blank PNG
    assert "shop/ekf_coverage_90/nasa-steel" in results["targets"]
    best = results["targets"]["shop/rl_best_estimator_over_prior/nasa-steel"]
    prior = shop["estimation"]["taylor_prior"]["nasa-steel"]["vb_rmse_um"]["mean"]
    assert best["ratio"] == pytest.approx(shop["estimation"][best["method"]]["nasa-steel"]["vb_rmse_um"]["mean"] / prior)
    # the maintenance target: met by one belief-state agent, each agent's verdict from its costs
    # (at most 1.3 x the oracle's and below the fixed interval's on every scenario, issue 15)
    targets, M = results["targets"], shop["maintenance"]
    verdicts = {k[len("shop/"):-len("_target_met")]: v for k, v in targets.items()
                if k.startswith("shop/") and k.endswith("_target_met")
                and k not in ("shop/rl_maintenance_target_met", "shop/rl_estimator_target_met")}
    assert verdicts and targets["shop/rl_maintenance_target_met"] == any(verdicts.values())
    cost = lambda policy, sc: M[policy][sc]["cost"]["mean"]  # noqa: E731
    for policy, verdict in verdicts.items():
        assert verdict == all(cost(policy, sc) / cost("oracle", sc) <= 1.3 and cost(policy, sc) < cost("fixed_interval", sc)
                              for sc in shop["splits"]["train_scenarios"] + shop["splits"]["held_out_scenarios"])


@pytest.mark.slow
def test_the_time_budget_skips_seeds(tmp_path):
    config = soh.BenchmarkConfig(**{**SMALL, "train_tools": 1, "supervised_calibration_tools": 1,
                                    "methods": ("taylor_prior", "ekf"), "tracks": SMALL_TRACKS[1:],
                                    "time_budget": 1e-6})
    results = soh.run(config, progress=False)
    assert results["tracks"]["shop"]["seeds_completed"] == [] and results["tracks"]["shop"]["seeds_skipped"] == [0, 1]
    soh.write(results, tmp_path)
    assert (tmp_path / "soh.json").exists()


def test_cli_passes_its_options_to_the_benchmark(monkeypatch, tmp_path):
    from cnc_gym import cli

    seen = {}

    def fake_run(config, progress=True, **where):
        seen["config"], seen["progress"], seen["where"] = config, progress, where
        return {"config": {}, "tracks": {}, "wall_time_s": 0.0, "targets": {}}

    monkeypatch.setattr(soh, "run", fake_run)
    assert cli.main(["benchmark", "--quick", "--seeds", "3", "--time-budget", "60", "--methods", "ekf,taylor_prior",
                     "--tracks", "shop", "--out", str(tmp_path), "--no-progress"]) == 0
    config = seen["config"]
    assert (config.seeds, config.time_budget, config.methods, config.train_tools) == (3, 60.0, ("ekf", "taylor_prior"),
                                                                                       soh.QUICK.train_tools)
    assert [t.name for t in config.tracks] == ["shop"]
    assert seen["progress"] is False and (tmp_path / "soh.json").exists()
    assert seen["where"] == {"backend": "local", "address": None, "workers": None}
    assert cli.main(["nonsense"]) == 2 and cli.main([]) == 0


def test_no_two_recordings_share_a_seed():
    config = soh.BenchmarkConfig()
    for spec in config.tracks:
        ranges = [(soh.tool_seed(soh.TRAIN_SEED, sc), min(config.train_tools, 8)) for sc in spec.train_scenarios]
        ranges += [(soh.tool_seed(soh.TEST_SEED, sc, k), min(config.test_tools, 8))
                   for sc in spec.test_scenarios for k in range(soh.MAX_SEEDS)]
        ranges += [(soh.tool_seed(soh.ROBUST_SEED, config.robustness_scenario, i), min(config.robustness_tools, 8))
                   for i in range(len(soh.EFFECTS))]
        seeds = [s + i for s, n in ranges for i in range(n)]  # sub-env i of a recording is seeded s + i
        assert len(seeds) == len(set(seeds))
    with pytest.raises(ValueError, match="seeds"):
        soh.BenchmarkConfig(seeds=soh.MAX_SEEDS + 1)


def test_a_truncated_life_has_no_rul_scores():
    tool = _linear_tool(10)
    cut = ToolLife(tool.scenario, tool.observations[:8], tool.vb[:8], tool.soh[:8], LIMIT, 1.0)  # ends before VB_lim
    tr = soh.Track(cut.vb[1:], cut.soh[1:], np.full(7, 1e-3), 9.5 - np.arange(1, 8.0))
    m = soh.tool_metrics(tr, cut)
    assert m["vb_rmse_um"] == 0 and m["rul_rmse"] is None and m["alpha_lambda"] is None


def test_readme_table_is_generated_between_its_markers(tmp_path):
    import json
    from pathlib import Path

    results = json.loads((Path(soh.__file__).parent / "results" / "soh.json").read_text())
    readme = tmp_path / "README.md"
    start, end = soh.README_MARKERS
    readme.write_text(f"intro\n{start}\nstale row\n{end}\noutro\n")
    assert soh.update_readme(results, readme)
    text = readme.read_text()
    assert "stale row" not in text and text.startswith("intro\n") and text.endswith("outro\n")
    ekf = results["tracks"]["shop"]["estimation"]["ekf"]["steel-slot"]["vb_rmse_um"]
    ekf_rows = [line for line in text.splitlines() if line.startswith("| `ekf` |")]
    assert len(ekf_rows) == 2 and f"{ekf['mean']:.1f}" in ekf_rows[1]  # clean first, then shop
    assert "**Track `clean`**" in text and "**Track `shop`**" in text and "clean: cost per good part" in text
    if ekf.get("low") is not None:  # benchmark v3: the interval beside the mean
        assert f"{ekf['mean']:.1f} [{ekf['low']:.1f}, {ekf['high']:.1f}]" in ekf_rows[1]
    plain = tmp_path / "plain.md"
    plain.write_text("no markers\n")
    assert not soh.update_readme(results, plain) and plain.read_text() == "no markers\n"


# --------------------------------------------------------------------------- nominal knowledge and the reference

@pytest.fixture(scope="module")
def shop_life():
    """One recorded shop-floor life of nasa-steel (short: ~25 passes), with its draws."""
    from cnc_gym.agents.episodes import record_tools

    return record_tools("nasa-steel", 1, 31_337, num_envs=1, realism="shop")[0]


@pytest.mark.slow
def test_an_estimator_sees_the_context_and_the_observations_only(shop_life):
    from dataclasses import fields

    from cnc_gym.agents.baselines import EstimatorContext, TaylorPrior
    from cnc_gym.agents.ekf import WearEKF
    from cnc_gym.effects.realism import REALISMS, Realism, ToolDraws
    from cnc_gym.shop.scenarios import EpisodeParams, Scenario, get_scenario

    ctx = EstimatorContext.from_scenario(get_scenario("nasa-steel"), "shop")
    # the context is the catalogue and the published spreads: a function of two names, nothing drawn
    assert [f.name for f in fields(EstimatorContext)] == ["wear_law", "cutting_speed", "feed_per_tooth", "depth_of_cut",
                                                          "vb_limit", "scenario", "realism", "layout"]
    assert ctx == EstimatorContext.from_scenario(get_scenario("nasa-steel"), "shop")
    assert ctx.scenario is get_scenario("nasa-steel") and isinstance(ctx.scenario, Scenario)
    assert ctx.realism == REALISMS["shop"] and isinstance(ctx.realism, Realism)
    for f in fields(EstimatorContext):
        assert not isinstance(getattr(ctx, f.name), (ToolDraws, EpisodeParams, dict))

    class Spy:
        def reset(self, context, first_observation=None):
            self.seen = [("reset", context)]
            assert np.array_equal(first_observation, shop_life.observations[0])  # the env's reset observation

        def update(self, observation):
            self.seen.append(("update", np.array(observation)))

        def estimate(self):
            from cnc_gym.agents.baselines import Estimate

            return Estimate(1.0, 0.1, 0.0, 1.0, 1.0)

    spy = Spy()
    soh.track(spy, ctx, shop_life)
    assert spy.seen[0] == ("reset", ctx) and len(spy.seen) == shop_life.passes + 1
    for (kind, obs), row in zip(spy.seen[1:], shop_life.observations[1:]):
        assert kind == "update" and np.array_equal(obs, row)
    # the hidden truth of the replay (VB, SOH, the draws) cannot change any estimate: scrambled, the same tracks
    rng = np.random.default_rng(0)
    blind = ToolLife(shop_life.scenario, shop_life.observations, rng.uniform(0, 1e-3, shop_life.vb.size),
                     rng.uniform(size=shop_life.soh.size), shop_life.vb_limit, 9.0, None)
    from cnc_gym.agents.pf import WearPF

    for est in (TaylorPrior(), WearEKF.v1(), WearEKF(), WearEKF(chip_monitor=False, rul="clock"), WearPF(particles=200)):
        a, b = soh.track(est, ctx, shop_life), soh.track(est, ctx, blind)
        np.testing.assert_array_equal(a.vb, b.vb)
        np.testing.assert_array_equal(a.soh_std, b.soh_std)
        np.testing.assert_array_equal(a.rul_passes, b.rul_passes)


def test_only_the_clairvoyant_is_told_the_draws(shop_life):
    from cnc_gym.agents.baselines import EstimatorContext
    from cnc_gym.agents.ekf import ClairvoyantEKF
    from cnc_gym.shop.scenarios import get_scenario

    ctx = EstimatorContext.from_scenario(get_scenario("nasa-steel"), "shop")
    with pytest.raises(ValueError, match="draws"):
        ClairvoyantEKF().reset(ctx)
    no_draws = ToolLife(shop_life.scenario, shop_life.observations, shop_life.vb, shop_life.soh, shop_life.vb_limit, 1.0)
    with pytest.raises(ValueError, match="draws"):
        soh.track(ClairvoyantEKF(), ctx, no_draws)
    assert set(shop_life.draws) >= {"rate_multiplier", "edge_factors", "part_strength", "spindle_rise", "job"}


@pytest.mark.slow
def test_the_clairvoyant_is_at_or_below_every_filter_on_a_noiseless_tool():
    """No sensor noise (the shop's other nuisances on): what is left is the model; the filter
    told every draw is the floor of the family."""
    from cnc_gym.agents.baselines import EstimatorContext, TaylorPrior
    from cnc_gym.agents.ekf import ClairvoyantEKF, WearEKF
    from cnc_gym.agents.episodes import record_tools
    from cnc_gym.shop.scenarios import get_scenario

    ctx = EstimatorContext.from_scenario(get_scenario("nasa-steel"), "shop")
    for seed in (5,):
        tool = record_tools("nasa-steel", 1, seed, num_envs=1, realism="shop", noise=0.0)[0]
        tracks = {name: soh.track(est, ctx, tool) for name, est in
                  (("clairvoyant", ClairvoyantEKF()), ("ekf", WearEKF()), ("ekf_v1", WearEKF.v1()), ("prior", TaylorPrior()))}
        rmse = {name: soh.tool_metrics(tr, tool)["vb_rmse_um"] for name, tr in tracks.items()}
        assert all(rmse["clairvoyant"] <= v for v in rmse.values()), rmse
        # until a flute chips (an event no draw tells; seed 5's tool chips in its last pass) it is within 1.5 um
        clean = tool.draws["chips"] == 0
        err = (tracks["clairvoyant"].vb - tool.vb[1:])[clean]
        assert clean.sum() >= 8 and np.sqrt(np.mean(err**2)) < 1.5e-6


def test_the_robustness_profile_has_one_row_per_nuisance(monkeypatch):
    from cnc_gym.agents.baselines import TaylorPrior
    from cnc_gym.effects.realism import EFFECTS, REALISMS

    asked = []

    def fake_tools(scenario, n, seed, cache, progress, realism):
        asked.append((realism.name, seed))
        return ToolSet([_linear_tool(10)])

    monkeypatch.setattr(soh_run, "_tools", fake_tools)  # where robustness_row looks it up
    config = soh.BenchmarkConfig(robustness_scenario="steel-slot", robustness_tools=1)
    profile = soh.robustness_profile({"taylor_prior": TaylorPrior(), "same": TaylorPrior()}, config, REALISMS["shop"])
    assert list(profile) == list(EFFECTS) and all(set(row) == {"taylor_prior", "same"} for row in profile.values())
    assert [name for name, _ in asked] == [f"{e}x2" for e in EFFECTS] and len({s for _, s in asked}) == len(EFFECTS)
    table = soh.robustness_table(profile, "steel-slot")
    rows = [line for line in table.splitlines() if line.startswith("| ") and not line.startswith("| nuisance")]
    assert [r.split(" | ")[0][2:] for r in rows] == list(EFFECTS)


def test_a_non_finite_tool_makes_the_cell_null_and_the_published_json_is_strict():
    import json
    from pathlib import Path

    cells = soh.aggregate_estimation({"ekf": {"steel-slot": {"phm08": [float("inf"), 1.0], "vb_rmse_um": [2.0, 4.0]}}})
    cell = cells["ekf"]["steel-slot"]
    assert cell["phm08"] is None and cell["vb_rmse_um"]["mean"] == 3.0 and cell["vb_rmse_um"]["n"] == 2
    assert cell["vb_rmse_um"]["low"] == pytest.approx(2.0) and cell["vb_rmse_um"]["high"] == pytest.approx(4.0)

    assert soh.strict_json({"a": [float("inf"), 1.5, float("nan")], "b": (2,)}) == {"a": [None, 1.5, None], "b": [2]}

    def refuse(constant):
        raise ValueError(f"soh.json holds {constant}: not JSON")

    json.loads((Path(soh.__file__).parent / "results" / "soh.json").read_text(), parse_constant=refuse)
