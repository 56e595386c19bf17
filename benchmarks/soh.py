"""The SOH-method benchmark (v2): tool-wear estimation, RUL prognostics and tool maintenance,
on two tracks.

    cnc-gym benchmark [--quick] [--time-budget SECONDS] [--seeds 5] [--tracks clean,shop]
                      [--backend local|ray [--address ADDRESS] [--workers N]]
    python -m cnc_gym.benchmarks.soh   (the same)

**Tracks** (``TRACKS``): ``clean`` -- cnc-gym 0.1's physics (``realism="clean"``: tools differ
by wear rate, strength, initial wear and noise level only), training scenarios ``steel-slot``
and ``nasa-cast-iron``; ``shop`` -- every shop-floor nuisance at its published spread
(``realism="shop"``, ``cnc_gym.realism``), training scenarios ``steel-slot``,
``nasa-cast-iron`` and ``job-shop`` (a job mix: slots, side milling, pockets). Each track has one
held-out scenario, ``nasa-steel`` (a material and conditions no learned method saw).

**Splits** (fixed; tool-level: a tool's whole life is either training or test data). Training
tools: ``train_tools`` randomized lives per training scenario, seeds ``tool_seed(TRAIN_SEED,
scenario)``. Test tools per benchmark seed k (k = 0..4): ``test_tools`` new tools per test
scenario, seeds ``tool_seed(TEST_SEED, scenario, k)`` (no two tools of a track share a seed).

**Rules of the game** (docs/model.md sec. 9): an estimator gets nominal knowledge only --
``cnc_gym.agents.baselines.EstimatorContext`` (the catalogue, the nominal wear law, the job mix and
each job's program, the *published spreads* of the nuisances) and, after each pass, what
``CNCMill-v0`` shows (the replayed observation). Never a tool's draws, never ``info``
(``tests/test_soh_benchmark.py`` proves it). The one exception is the reference:

**Methods**: ``taylor_prior`` (open loop), ``clairvoyant`` (``cnc_gym.agents.ekf.ClairvoyantEKF``: the
filter family told every draw of the tool, part and sensor chain -- the floor of what any
filter can do with these sensors), ``ekf_v1`` (cnc-gym 0.1's EKF, ``WearEKF.v1()``), ``ekf``
(the shipped, honest ``WearEKF()``), ``supervised`` (``cnc_gym.agents.supervised``, trained per seed
and track on the training tools), and the RL estimators ``rl_lstm`` (RecurrentPPO on the
features), ``rl_stack`` (PPO on the last 4 passes' features), ``rl_belief`` (PPO on the
features and the EKF's belief) and ``rl_belief_only`` (PPO on the EKF's belief alone) -- models trained once, on a pool of 400 fresh ``shop`` lives,
by ``cnc_gym.benchmarks.rl_training`` and loaded from ``benchmarks/models`` (``cnc_gym.benchmarks.rl_models``);
the same models on both tracks and every seed.

**Metrics** (``cnc_gym.metrics``) per tool, averaged over a seed's tools, then mean and std
over the seeds: ``vb_rmse_um``, ``vb_mae_um``, ``soh_mae``, ``coverage_90`` (share of passes
with the true VB inside the 90 % interval, +-1.645 sigma), ``gap_closed`` = (prior - method)
/ (prior - clairvoyant) on the seed's VB RMSE (1: as good as the clairvoyant; 0: no better
than the prior; negative: worse), and on RUL in passes (end of life = the interpolated pass
where VB reaches VB_lim): ``rul_rmse``, ``phm08`` (per prediction), ``alpha_lambda`` (alpha =
0.2, last half of life), ``prognostic_horizon`` (alpha = 0.2, share of life). Methods without
an interval or an RUL report ``null``.

**Robustness profile** (tracks with ``robustness``): each nuisance alone at 2x its default
spread (``Realism.only(effect, 2)``), ``robustness_tools`` lives of ``robustness_scenario``;
every method as trained for the track (seed 0) and with the track's published knowledge (it
is not told which nuisance is present nor that it doubled): VB RMSE and 90 % coverage.

**Maintenance** (the rules of ``CNCMillMaintenance-v0``, replayed: ``ReplayMaintenanceEnv``):
``shifts`` shifts of ``shift_passes`` passes per seed and test scenario. Policies: ``oracle``
(perfect VB), ``fixed_interval`` (replace after a share of the nominal life, tuned on the
training tools), ``threshold_<method>`` (replace when the predicted SOH after the next pass,
less its 90 % half-interval, is at or below a threshold tuned on the training tools) and the
RL policies ``rl_belief_maintenance`` (PPO on the features and the EKF's SOH, std and RUL),
``rl_belief_only_maintenance`` (on the EKF's three alone) and ``rl_maintenance`` (PPO on the
features), loaded like the RL estimators. Reported: ``cost`` (tool, scrap and breakage cost per good part, in part
values), ``breaks``, ``scrap``, ``unused_life``. The learned estimators' thresholds are tuned
on their own training tools (in-sample: optimistic).

**Backends** (``cnc_gym.backends``): the independent work of a track -- the tool lives, each
seed's training, each (seed, test scenario, method or policy) evaluation, each nuisance of the
robustness profile -- is a set of pieces that run in this process (``--backend local``, the
default) or as Ray tasks (``--backend ray``: a local Ray cluster of ``--workers`` CPUs, every
CPU by default, or the existing cluster at ``--address``; every node needs cnc-gym installed,
and ``--cache`` is a path on each node). The numbers are the same on either; ``soh.json``
records which ran.

Results: ``benchmarks/results/soh.json`` (``{"config", "tracks": {"clean": T, "shop": T},
"targets"}``, T with ``estimation``, ``maintenance``, ``robustness``), ``soh.md``; figures
``docs/figures/soh_<track>.png`` (each method's SOH with its 90 % band against the truth, one
test tool per scenario); the README's table.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from cnc_gym.agents.baselines import EstimatorContext, OraclePolicy, TaylorPrior
from cnc_gym.agents.ekf import ClairvoyantEKF, ToolTruth, WearEKF
from cnc_gym.agents.episodes import ReplayMaintenanceEnv, ToolLife, ToolSet, record_tools
from cnc_gym.benchmarks import rl_models
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import (FIGURES_DIR, README, RESULTS_DIR, is_published, machine_info, replace_between_markers,
                                    write_json)
from cnc_gym import metrics
from cnc_gym._atomic import atomic_write
from cnc_gym.backends import BACKENDS, LocalBackend, get_backend
from cnc_gym.realism import EFFECTS, Realism, get_realism
from cnc_gym.scenarios import get_scenario

TRAIN_SEED, TEST_SEED, ROBUST_SEED = 10_000, 20_000, 30_000
#: Seeds of one recording are s .. s + 7 (one per sub-env): SEED_STRIDE between benchmark seeds,
#: SCENARIO_STRIDE between scenarios, so no two tools of the benchmark share a seed.
SEED_STRIDE, SCENARIO_STRIDE = 10, 1000
MAX_SEEDS = SCENARIO_STRIDE // SEED_STRIDE
#: Shift seeds of benchmark seed k are base + 100 k + j, j < shifts: at most this many shifts.
MAX_SHIFTS = 100
#: Version of the recorded lives in a ``--cache`` folder (part of the file name): bump it when
#: the simulator or the recording changes, so that stale lives are not reused.
CACHE_VERSION = 6  # 4: float64 edge points (issue 12), G-code job-shop (issue 14); 5: cnc_gym.noise (issue 23); 6: the nasa scenarios' 178 mm blank (issue 25)
Z_90 = 1.6449
ALPHA = 0.2  # alpha of the alpha-lambda accuracy and the prognostic horizon
LAMBDA_START = 0.5  # the last half of life
#: Candidate thresholds on SOH and fixed-interval shares of the nominal life, tuned on the
#: training tools.
THRESHOLDS = (0.0, 0.01, 0.02, 0.03, 0.05, 0.08, 0.12, 0.2)
INTERVAL_SHARES = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
#: The robustness profile's factor on one nuisance's spread.
ROBUSTNESS_FACTOR = 2.0
METHODS = ("taylor_prior", "clairvoyant", "ekf_v1", "ekf", "supervised") + tuple(rl_models.ESTIMATORS)
#: The RL maintenance policies (``cnc_gym.benchmarks.rl_models.POLICIES``).
RL_POLICIES = tuple(rl_models.POLICIES)
FIGURES = FIGURES_DIR


@dataclass(frozen=True)
class TrackSpec:
    """One track: its physics (``realism``), training and held-out scenarios, and whether
    it reports the robustness profile."""

    name: str
    realism: str
    train_scenarios: tuple[str, ...]
    held_out_scenarios: tuple[str, ...]
    robustness: bool = False

    def __post_init__(self) -> None:
        get_realism(self.realism)  # KeyError listing the valid names
        for sc in self.train_scenarios + self.held_out_scenarios:
            get_scenario(sc)
        if not self.train_scenarios:
            raise ValueError(f"track {self.name!r}: train_scenarios must name at least one scenario, got none")
        overlap = set(self.train_scenarios) & set(self.held_out_scenarios)
        if overlap:
            raise ValueError(f"track {self.name!r}: held_out_scenarios must not be training scenarios, "
                             f"got {sorted(overlap)} in both")

    @property
    def test_scenarios(self) -> tuple[str, ...]:
        return tuple(self.train_scenarios) + tuple(self.held_out_scenarios)


TRACKS = (
    TrackSpec("clean", "clean", ("steel-slot", "nasa-cast-iron"), ("nasa-steel",)),
    TrackSpec("shop", "shop", ("steel-slot", "nasa-cast-iron", "job-shop"), ("nasa-steel",), robustness=True),
)


@dataclass(frozen=True)
class BenchmarkConfig:
    """Sizes of the benchmark (the defaults are the published run)."""

    seeds: int = 5
    train_tools: int = 6  # per training scenario
    test_tools: int = 1  # per seed and test scenario
    shifts: int = 4  # maintenance shifts per seed and test scenario
    shift_passes: int = 600
    supervised_epochs: int = 100
    supervised_calibration_tools: int = 3  # whole training lives held out to calibrate its variance
    robustness_tools: int = 2  # per nuisance
    robustness_scenario: str = "steel-slot"
    methods: tuple[str, ...] = METHODS
    policies: tuple[str, ...] = RL_POLICIES  # the RL maintenance policies evaluated
    tracks: tuple[TrackSpec, ...] = TRACKS
    time_budget: float | None = None  # s: seeds whose training did not start within it are skipped (reported)
    cache: str | None = None  # folder for recorded tool lives (reused when present)

    def __post_init__(self) -> None:
        for name in ("seeds", "train_tools", "test_tools", "shifts", "shift_passes", "supervised_epochs",
                     "robustness_tools"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        if self.shifts > MAX_SHIFTS:
            raise ValueError(f"shifts must be at most {MAX_SHIFTS} (the seed layout), got {self.shifts!r}")
        if self.seeds > MAX_SEEDS:
            raise ValueError(f"seeds must be at most {MAX_SEEDS} (the seed layout), got {self.seeds!r}")
        unknown = set(self.methods) - set(METHODS)
        if unknown:
            raise ValueError(f"methods must be among {', '.join(METHODS)}; got {sorted(unknown)}")
        unknown = set(self.policies) - set(RL_POLICIES)
        if unknown:
            raise ValueError(f"policies must be among {', '.join(RL_POLICIES)}; got {sorted(unknown)}")
        if not self.tracks or not all(isinstance(t, TrackSpec) for t in self.tracks):
            raise ValueError(f"tracks must be one or more TrackSpec, got {self.tracks!r}")
        if len({t.name for t in self.tracks}) != len(self.tracks):
            raise ValueError(f"tracks must have distinct names, got {[t.name for t in self.tracks]}")
        get_scenario(self.robustness_scenario)
        if self.time_budget is not None and not (np.isfinite(self.time_budget) and self.time_budget > 0):
            raise ValueError(f"time_budget must be a positive number of seconds, got {self.time_budget!r}")


QUICK = BenchmarkConfig(seeds=2, train_tools=2, test_tools=1, shifts=1, shift_passes=200,
                        supervised_epochs=30, supervised_calibration_tools=1,
                        robustness_tools=1, robustness_scenario="nasa-steel")


# --------------------------------------------------------------------------- data

def tool_seed(base: int, scenario: str, seed: int = 0) -> int:
    """First sub-env seed of a recording: ``base`` (train or test) + the scenario's offset +
    the benchmark seed's offset."""
    from cnc_gym.scenarios import SCENARIOS

    return base + SCENARIO_STRIDE * sorted(SCENARIOS).index(scenario) + SEED_STRIDE * seed


def _tools(scenario: str, n: int, seed: int, cache: str | None, progress: bool, realism: Realism | str) -> ToolSet:
    """``n`` recorded lives of ``scenario`` under ``realism`` (from ``cache`` when there)."""
    realism = get_realism(realism)
    path = None if cache is None else Path(cache) / f"{realism.name}_{scenario}_{n}_{seed}_v{CACHE_VERSION}.npz"
    if path is not None and path.exists():
        return ToolSet.load(path)
    tools = record_tools(scenario, n, seed, num_envs=min(n, 8), progress=progress, realism=realism)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tools.save(path)
    return tools


# --------------------------------------------------------------------------- tracks

@dataclass
class Track:
    """One estimator over one tool life: per pass t = 1..T."""

    vb: np.ndarray
    soh: np.ndarray
    soh_std: np.ndarray
    rul_passes: np.ndarray


def track(estimator, context: EstimatorContext, tool: ToolLife) -> Track:
    """Replay ``tool`` to ``estimator``: reset, then update / estimate after every pass.

    The estimator is given ``context`` and the observations only -- except the
    ``ClairvoyantEKF`` reference, which is also told the life's recorded draws."""
    if isinstance(estimator, ClairvoyantEKF):
        if tool.draws is None:
            raise ValueError("the clairvoyant needs recorded draws (ToolLife.draws); this life has none")
        estimator.reset(context, truth=ToolTruth.from_draws(tool.draws, context))
    elif getattr(estimator, "wants_first_observation", False):
        estimator.reset(context, first_observation=tool.observations[0])
    else:
        estimator.reset(context)
    rows = []
    for obs in tool.observations[1:]:
        estimator.update(obs)
        e = estimator.estimate()
        rows.append((e.vb, e.soh, e.soh_std, e.rul_passes))
    vb, soh, std, rul = (np.array(c, dtype=float) for c in zip(*rows))
    return Track(vb, soh, std, rul)


def end_of_life(tool: ToolLife) -> float:
    """Fractional pass index where VB reaches VB_lim (linear between passes); the last pass
    if the recorded life ended before (truncated)."""
    above = np.flatnonzero(tool.vb >= tool.vb_limit)
    if above.size == 0:
        return float(tool.passes)
    k = int(above[0])
    if k == 0:
        return 0.0
    v0, v1 = tool.vb[k - 1], tool.vb[k]
    return float(k - 1 + (tool.vb_limit - v0) / (v1 - v0))


def tool_metrics(tr: Track, tool: ToolLife) -> dict:
    """The estimation and RUL metrics of one track (module docstring)."""
    truth = tool.vb[1:]
    out = {"vb_rmse_um": metrics.vb_rmse_um(tr.vb, truth), "vb_mae_um": metrics.vb_mae_um(tr.vb, truth),
           "soh_mae": metrics.soh_mae(np.clip(tr.soh, 0.0, 1.0), np.clip(tool.soh[1:], 0.0, 1.0))}
    if np.all(np.isfinite(tr.soh_std)):
        half = Z_90 * tr.soh_std * tool.vb_limit
        out["coverage_90"] = metrics.coverage(tr.vb - half, tr.vb + half, truth)
    else:
        out["coverage_90"] = None
    eol = end_of_life(tool)
    t = np.arange(1, tool.passes + 1, dtype=float)
    before = t < eol
    reached = bool(tool.vb[-1] >= tool.vb_limit)  # a truncated life has no end of life to score
    if reached and np.all(np.isfinite(tr.rul_passes[before])) and before.sum() >= 2:
        rul_est, rul_true = tr.rul_passes[before], eol - t[before]
        out["rul_rmse"] = metrics.rul_rmse(rul_est, rul_true)
        out["phm08"] = metrics.phm08_score(rul_est, rul_true) / rul_true.size
        out["alpha_lambda"] = metrics.alpha_lambda_accuracy(t[before], rul_est, eol, ALPHA, LAMBDA_START, t_start=0.0)
        out["prognostic_horizon"] = metrics.prognostic_horizon(t[before], rul_est, eol, ALPHA) / eol
    else:
        out.update(rul_rmse=None, phm08=None, alpha_lambda=None, prognostic_horizon=None)
    return out


# --------------------------------------------------------------------------- maintenance

def nominal_life_passes(context: EstimatorContext, tool: ToolLife) -> float:
    """Nominal life in passes: the wear clock to VB_lim over the nominal clock advance per
    pass of this tool's recorded parts (the nominal law at each part's programmed
    conditions, ``TaylorPrior``; what the controller knows of the programs it ran)."""
    prior = TaylorPrior()
    prior.reset(context)
    for obs in tool.observations[1:]:
        prior.update(obs)
    per_pass = prior.clock / tool.passes
    return float(context.wear_law.clock_to_limit / per_pass)


def run_shift(tools: ToolSet, decide, seed: int, shift_passes: int) -> dict:
    """One replayed shift; ``decide(env, info) -> 0/1`` sees the env (tool index and pass,
    for precomputed estimator tracks) and the last info (true VB, for the oracle only)."""
    env = ReplayMaintenanceEnv(tools, shift_passes)
    obs, info = env.reset(seed=seed)
    info = dict(info, new_tool=True, observation=obs, first=True)
    total, breaks, scrap, good, worn = 0.0, 0, 0, 0, 0
    planned_soh = []
    while True:
        action = decide(env, info)
        if action == 1:  # SOH left at a planned replacement (0 for a tool already past VB_lim)
            planned_soh.append(max(1.0 - env.wear_ratio(), 0.0))
        obs, reward, _, truncated, info = env.step(action)
        total += reward
        breaks += int(info["broke"])
        scrap += int(info["scrap"])
        worn += int(info["scrap"] and not info["broke"])
        good += int(not info["scrap"])
        info = dict(info, new_tool=info["new_tool"] or action == 1, observation=obs, first=False)
        if truncated:
            break
    m = env.costs
    spent = info["tools_used"] * m.tool_cost + worn * m.scrap_penalty + breaks * m.breakage_penalty
    return {"return": total, "cost": spent / max(good, 1), "breaks": breaks, "scrap": scrap, "good": good,
            "tools": info["tools_used"], "planned_soh": planned_soh}


def threshold_decider(tracks: dict[int, Track], threshold: float):
    """Replace when the lower end of the estimator's 90 % interval of the SOH after the next
    pass -- its last SOH less its last pass's drop (as the oracle predicts), less 1.645 of its
    SOH std where it has one -- would be at or below ``threshold``."""
    def decide(env, info):
        tr = tracks[env.tool_index]
        t, soh = env.pass_index, tr.soh
        if t < 1:
            return 0
        k = min(t, soh.size) - 1  # an estimate is held past the record's end
        drop = max(soh[k - 1] - soh[k], 0.0) if k >= 1 else 0.0
        spread = Z_90 * tr.soh_std[k] if np.isfinite(tr.soh_std[k]) else 0.0
        return int(soh[k] - drop - spread <= threshold)
    return decide


def interval_decider(passes: float):
    def decide(env, info):
        return int(env.pass_index >= passes)
    return decide


def oracle_decider():
    """The maintenance oracle on the true wear ratio VB / VB_lim of the tool in the spindle."""
    oracle = OraclePolicy(1.0)

    def decide(env, info):
        if info.get("new_tool"):
            oracle.reset()
        return oracle.act(env.wear_ratio())
    return decide


# --------------------------------------------------------------------------- methods

#: Methods trained per seed on the training tools; the others are the same for every seed
#: (the RL ones are trained once, by cnc_gym.benchmarks.rl_training).
LEARNED = ("supervised",)


def make_estimator(name: str, config: BenchmarkConfig, train: ToolSet | None = None, seed: int = 0):
    """Method ``name``'s estimator (a learned one trained on ``train`` with ``seed``)."""
    if name == "taylor_prior":
        return TaylorPrior()
    if name == "clairvoyant":
        return ClairvoyantEKF()
    if name == "ekf_v1":
        return WearEKF.v1()
    if name == "ekf":
        return WearEKF()
    if name == "supervised":
        from cnc_gym.agents.supervised import fit

        return fit(train, seed=seed, epochs=config.supervised_epochs,
                   calibration_tools=config.supervised_calibration_tools)
    if name in rl_models.ESTIMATORS:
        return rl_models.estimator(name)
    raise ValueError(f"method must be one of {', '.join(METHODS)}, got {name!r}")


def make_estimators(config: BenchmarkConfig, train: ToolSet, seed: int) -> dict:
    """The seed's estimators (learned ones trained on ``train``), by method name."""
    return {name: make_estimator(name, config, train, seed) for name in config.methods}


def rl_decider(agent):
    """A trained maintenance agent on the replayed shift, with its own observation history."""
    def decide(env, info):
        if info["first"]:
            agent.start_history(info["observation"])
            return int(agent.act_first())
        return int(agent.act(info["observation"]))
    return decide


def belief_decider(policy):
    """A belief-state maintenance agent (``cnc_gym.agents.belief.BeliefPolicy``) on the replayed shift,
    told when its last action replaced the tool and when the env reported a breakage, so that
    its filter restarts with each new tool's first pass (``BeliefPolicy``)."""
    last = {"action": 0}

    def decide(env, info):
        if info["first"]:
            policy.start_history(info["observation"])
            action = int(policy.act_first())
        else:
            action = int(policy.act(info["observation"], replaced=last["action"] == 1, broke=bool(info["broke"])))
        last["action"] = action
        return action
    return decide


def tune_threshold(tracks_by_scenario: dict, train_by_scenario: dict, config: BenchmarkConfig, seed: int) -> float:
    """The SOH threshold of least mean cost per good part on ``config.shifts`` replayed shifts
    of each training scenario's tools."""
    best, best_cost = THRESHOLDS[0], np.inf
    for threshold in THRESHOLDS:
        cost = np.mean([run_shift(train_by_scenario[sc], threshold_decider(tracks_by_scenario[sc], threshold),
                                  TRAIN_SEED + 100 * seed + j, config.shift_passes)["cost"]
                        for sc in train_by_scenario for j in range(config.shifts)])
        if cost < best_cost:
            best, best_cost = threshold, cost
    return best


def tune_interval(train_by_scenario: dict, contexts: dict, config: BenchmarkConfig, seed: int) -> float:
    """The share of the nominal life of least mean cost per good part on ``config.shifts``
    replayed shifts of each training scenario's tools."""
    best, best_cost = INTERVAL_SHARES[0], np.inf
    for share in INTERVAL_SHARES:
        cost = np.mean([run_shift(tools, interval_decider(share * nominal_life_passes(contexts[sc], tools[0])),
                                  TRAIN_SEED + 100 * seed + j, config.shift_passes)["cost"]
                        for sc, tools in train_by_scenario.items() for j in range(config.shifts)])
        if cost < best_cost:
            best, best_cost = share, cost
    return best


def shift_summary(shifts: list[dict], oracle_shifts: list[dict]) -> dict:
    planned = [s for sh in shifts for s in sh["planned_soh"]]
    oracle_planned = [s for sh in oracle_shifts for s in sh["planned_soh"]]
    unused = metrics.unused_life(planned, oracle_planned) if planned and oracle_planned else None
    return {"cost": float(np.mean([s["cost"] for s in shifts])), "breaks": float(np.mean([s["breaks"] for s in shifts])),
            "scrap": float(np.mean([s["scrap"] for s in shifts])), "unused_life": unused,
            "return": float(np.mean([s["return"] for s in shifts]))}


# --------------------------------------------------------------------------- aggregation

def _aggregate(per_seed: list[dict]) -> dict:
    """{metric: {"mean", "std"}} over seeds; None where a method has no such number, or where
    a seed's is not finite (a PHM08 score of an RUL thousands of passes off overflows: JSON
    has no infinity, and a mean with one infinite seed says nothing more than null)."""
    out = {}
    for key in per_seed[0]:
        values = [d[key] for d in per_seed if d.get(key) is not None]
        finite = bool(values) and bool(np.all(np.isfinite(values)))
        out[key] = {"mean": float(np.mean(values)), "std": float(np.std(values))} if finite else None
    return out


def _mean_over_tools(rows: list[dict]) -> dict:
    return {k: (None if any(r[k] is None for r in rows) else float(np.mean([r[k] for r in rows]))) for k in rows[0]}


def gap_closed(prior: float, method: float, clairvoyant: float) -> float | None:
    """(prior - method) / (prior - clairvoyant) on VB RMSE; ``None`` when the clairvoyant
    is no better than the prior (no gap to close)."""
    gap = prior - clairvoyant
    return None if not gap > 0 else float((prior - method) / gap)


# --------------------------------------------------------------------------- the pieces
# run_track's independent work, each piece a module-level function of its arguments only (its
# seeds among them), so that a backend (cnc_gym.backends) runs it in this process or as a Ray
# task with the same result; _gather puts the results back in index order.

def _context(scenario: str, realism: Realism) -> EstimatorContext:
    from cnc_gym.agents.belief import context_for

    return context_for(scenario, realism)


def training_tracks(estimator, train_by_scenario: dict, realism: Realism) -> dict:
    """{scenario: {tool index: Track}}: ``estimator`` replayed over the training tools."""
    out = {}
    for sc, tools in train_by_scenario.items():
        context = _context(sc, realism)
        out[sc] = {k: track(estimator, context, t) for k, t in enumerate(tools)}
    return out


@dataclass
class SeedModels:
    """One seed's trained methods: its estimators (by method), its maintenance agents (by
    policy), each estimator's tuned SOH threshold (all but the clairvoyant's) and the fixed
    interval's tuned share of the nominal life."""

    estimators: dict
    agents: dict
    thresholds: dict
    share: float


def train_seed(config: BenchmarkConfig, realism: Realism, train_by_scenario: dict, fixed_tracks: dict, seed: int,
               deadline: float | None = None) -> SeedModels | None:
    """Seed ``seed``'s training: its estimators (the learned ones trained on the training
    tools), the RL maintenance agents (loaded), and the thresholds and the interval tuned on the
    training tools (``fixed_tracks``: the untrained estimators' tracks of them, the same for
    every seed). ``None`` (skipped) if it starts after ``deadline`` (a ``time.time()``)."""
    if deadline is not None and time.time() > deadline:
        return None
    train = ToolSet([t for ts in train_by_scenario.values() for t in ts])
    estimators = make_estimators(config, train, seed)
    agents = {name: rl_models.policy(name) for name in config.policies}
    thresholds = {}
    for name, est in estimators.items():
        if name == "clairvoyant":
            continue  # a reference, not a policy's estimator
        tracks = fixed_tracks[name] if name in fixed_tracks else training_tracks(est, train_by_scenario, realism)
        thresholds[name] = tune_threshold(tracks, train_by_scenario, config, seed)
    contexts = {sc: _context(sc, realism) for sc in train_by_scenario}
    share = tune_interval(train_by_scenario, contexts, config, seed)
    return SeedModels(estimators, agents, thresholds, share)


@dataclass
class Evaluation:
    """One method or maintenance policy on one (seed, test scenario) cell: the estimator's
    tracks of the cell's test tools (by tool index) and its metrics row, and the policy's
    replayed shifts (``None`` where there is no estimator or no policy)."""

    tracks: dict | None = None
    row: dict | None = None
    shifts: list | None = None


def _decider_factory(kind: str, value, tracks: dict | None, tools: ToolSet, context: EstimatorContext):
    """A maker of a fresh ``decide`` per shift for ``evaluate``'s ``policy`` = (kind, value):
    ``("oracle", None)``, ``("interval", share of the nominal life)``, ``("threshold", SOH
    threshold)`` (on the piece's estimator's tracks) or ``("agent", (trained maintenance agent,
    its observation kind))`` -- a ``"belief"`` agent gets its filter with ``context``."""
    if kind == "oracle":
        return oracle_decider
    if kind == "interval":
        passes = value * nominal_life_passes(context, tools[0])
        return lambda: interval_decider(passes)
    if kind == "threshold":
        return lambda: threshold_decider(tracks, value)
    if kind == "agent":
        agent, obs = value
        if obs in rl_models.BELIEF_KINDS:
            from cnc_gym.agents.belief import BeliefPolicy

            return lambda: belief_decider(BeliefPolicy(agent, context))
        return lambda: rl_decider(agent)
    raise ValueError(f"policy kind must be one of 'oracle', 'interval', 'threshold', 'agent', got {kind!r}")


def evaluate(estimator, policy: tuple | None, tools: ToolSet, scenario: str, realism: Realism, config: BenchmarkConfig,
             seed: int) -> Evaluation:
    """``estimator`` (or ``None``) replayed over one (seed, test scenario) cell's tools -- its
    tracks and metrics row (``gap_closed`` is added by run_track) -- and ``policy`` ((kind,
    value), ``_decider_factory``; or ``None``) on the seed's ``config.shifts`` replayed shifts."""
    context = _context(scenario, realism)
    out = Evaluation()
    if estimator is not None:
        out.tracks = {k: track(estimator, context, t) for k, t in enumerate(tools)}
        out.row = _mean_over_tools([tool_metrics(out.tracks[k], t) for k, t in enumerate(tools)])
    if policy is not None:
        make = _decider_factory(*policy, out.tracks, tools, context)
        out.shifts = [run_shift(tools, make(), TEST_SEED + 100 * seed + j, config.shift_passes)
                      for j in range(config.shifts)]
    return out


def _cell_pieces(models: SeedModels) -> list[tuple[str, object, tuple | None]]:
    """(name, estimator, policy) of a seed's evaluations of a cell, in the results' order: the
    oracle, the fixed interval, each method (with its threshold policy, but the clairvoyant),
    each maintenance agent."""
    pieces = [("oracle", None, ("oracle", None)), ("fixed_interval", None, ("interval", models.share))]
    pieces += [(name, est, ("threshold", models.thresholds[name]) if name in models.thresholds else None)
               for name, est in models.estimators.items()]
    pieces += [(name, None, ("agent", agent)) for name, agent in models.agents.items()]
    return pieces


def robustness_row(index: int, estimators: dict, config: BenchmarkConfig, knowledge: Realism,
                   progress: bool = False) -> dict:
    """{method: {"vb_rmse_um", "coverage_90"}} with nuisance ``EFFECTS[index]`` alone at
    ``ROBUSTNESS_FACTOR`` x its spread (``robustness_profile``)."""
    sc = config.robustness_scenario
    context = _context(sc, knowledge)
    realism = Realism().only(EFFECTS[index], ROBUSTNESS_FACTOR)
    tools = _tools(sc, config.robustness_tools, tool_seed(ROBUST_SEED, sc, index), config.cache, progress, realism)
    out = {}
    for name, est in estimators.items():
        mean = _mean_over_tools([tool_metrics(track(est, context, t), t) for t in tools])
        out[name] = {key: mean[key] for key in ("vb_rmse_um", "coverage_90")}
    return out


def _gather(backend: LocalBackend, fn, items: list[tuple], desc: str, progress: bool) -> list:
    """``[fn(*item) for item in items]``: the pieces run on ``backend`` (finishing in any
    order), the results put back in index order."""
    from tqdm import tqdm

    out = [None] * len(items)
    for i, result in tqdm(backend.map_unordered(fn, items), total=len(items), desc=desc, disable=not progress):
        out[i] = result
    return out


# --------------------------------------------------------------------------- the run

def _collect(cells: list[tuple], models: dict, evaluations: dict, test_tools: dict) -> tuple[dict, dict, dict]:
    """(estimation, maintenance, examples) of the evaluated cells, in (seed, scenario, method)
    order: per method and scenario the seeds' metrics rows (with ``gap_closed``, from the
    prior's and the clairvoyant's rows), per policy and scenario the seeds' shift summaries
    (against the oracle's shifts), and seed 0's example tracks."""
    estimation: dict = {}
    maintenance: dict = {}
    examples: dict = {}
    for seed, sc in cells:
        if seed not in models:
            continue
        methods = models[seed].estimators
        cell = {name: evaluations[seed, sc, name] for name, _, _ in _cell_pieces(models[seed])}
        rows = {name: cell[name].row for name in methods}
        prior, clair = rows.get("taylor_prior"), rows.get("clairvoyant")
        for name, row in rows.items():
            row["gap_closed"] = (gap_closed(prior["vb_rmse_um"], row["vb_rmse_um"], clair["vb_rmse_um"])
                                 if prior is not None and clair is not None else None)
            estimation.setdefault(name, {}).setdefault(sc, []).append(row)
        if seed == 0:
            examples[sc] = (test_tools[seed, sc][0], {name: cell[name].tracks[0] for name in methods})
        oracle = cell["oracle"].shifts
        for name, ev in cell.items():
            if ev.shifts is not None:
                policy = f"threshold_{name}" if name in methods else name
                maintenance.setdefault(policy, {}).setdefault(sc, []).append(shift_summary(ev.shifts, oracle))
    return estimation, maintenance, examples


def run_track(spec: TrackSpec, config: BenchmarkConfig, progress: bool = True, deadline: float | None = None,
              backend: LocalBackend | None = None) -> dict:
    """One track of the benchmark (module docstring): its results dict ``T``.

    Its pieces run on ``backend`` (``cnc_gym.backends``; default: in this process), stage by
    stage: the tool lives (the training tools per training scenario, the test tools per
    (seed, test scenario)); the untrained estimators' tracks of the training tools; each
    seed's training (skipped if it starts after ``deadline``, a ``time.time()``); each (seed,
    test scenario, method or policy) evaluation; each nuisance of the robustness profile.
    Then ``gap_closed`` (the prior's and the clairvoyant's rows) and the maintenance summaries
    (the oracle's shifts) are put together here."""
    backend = LocalBackend() if backend is None else backend
    track_start = time.perf_counter()
    realism = get_realism(spec.realism)
    seeds = list(range(config.seeds))
    cells = [(seed, sc) for seed in seeds for sc in spec.test_scenarios]
    recordings = [(sc, config.train_tools, tool_seed(TRAIN_SEED, sc)) for sc in spec.train_scenarios]
    recordings += [(sc, config.test_tools, tool_seed(TEST_SEED, sc, seed)) for seed, sc in cells]
    lives = _gather(backend, _tools, [(sc, n, s, config.cache, progress, realism) for sc, n, s in recordings],
                    f"{spec.name} tool lives", progress)
    train_by_scenario = dict(zip(spec.train_scenarios, lives))
    test_tools = dict(zip(cells, lives[len(spec.train_scenarios):]))

    fixed = [name for name in config.methods if name not in LEARNED and name != "clairvoyant"]
    items = [(make_estimator(name, config), train_by_scenario, realism) for name in fixed]
    fixed_tracks = dict(zip(fixed, _gather(backend, training_tracks, items, f"{spec.name} training tracks", progress)))
    trained = _gather(backend, train_seed, [(config, realism, train_by_scenario, fixed_tracks, seed, deadline)
                                            for seed in seeds], f"{spec.name} seeds", progress)
    models = {seed: m for seed, m in zip(seeds, trained) if m is not None}

    labels, items = [], []
    for seed, sc in cells:
        if seed in models:
            for name, est, policy in _cell_pieces(models[seed]):
                labels.append((seed, sc, name))
                items.append((est, policy, test_tools[seed, sc], sc, realism, config, seed))
    evaluations = dict(zip(labels, _gather(backend, evaluate, items, f"{spec.name} evaluations", progress)))

    estimation, maintenance, examples = _collect(cells, models, evaluations, test_tools)
    completed = list(models)
    out = {
        "realism": realism.name, "seeds_completed": completed,
        "seeds_skipped": [seed for seed in seeds if seed not in models],
        "splits": {"train_scenarios": list(spec.train_scenarios), "held_out_scenarios": list(spec.held_out_scenarios),
                   "train_seeds": {sc: tool_seed(TRAIN_SEED, sc) for sc in spec.train_scenarios},
                   "test_seeds": {sc: [tool_seed(TEST_SEED, sc, k) for k in completed] for sc in spec.test_scenarios},
                   "tool_level": True},
        "estimation": {m: {sc: _aggregate(v) for sc, v in per.items()} for m, per in estimation.items()},
        "maintenance": {m: {sc: _aggregate(v) for sc, v in per.items()} for m, per in maintenance.items()},
    }
    if spec.robustness and 0 in models:
        out["robustness"] = robustness_profile(models[0].estimators, config, realism, progress, backend)
    out["wall_time_s"] = time.perf_counter() - track_start
    out["_examples"] = examples
    return out


def robustness_profile(estimators: dict, config: BenchmarkConfig, knowledge: Realism, progress: bool = False,
                       backend: LocalBackend | None = None) -> dict:
    """{nuisance: {method: {"vb_rmse_um", "coverage_90"}}}: each nuisance of ``EFFECTS`` alone
    at ``ROBUSTNESS_FACTOR`` x its spread on ``config.robustness_tools`` lives of
    ``config.robustness_scenario``; the estimators keep the track's knowledge (``knowledge``:
    the published spreads, not the doubled one). One piece per nuisance on ``backend``."""
    backend = LocalBackend() if backend is None else backend
    items = [(i, estimators, config, knowledge, progress) for i in range(len(EFFECTS))]
    return dict(zip(EFFECTS, _gather(backend, robustness_row, items, "robustness", progress)))


def run(config: BenchmarkConfig = BenchmarkConfig(), progress: bool = True, backend: str = "local",
        address: str | None = None, workers: int | None = None) -> dict:
    """Run the benchmark's tracks (module docstring); returns the results dict written to soh.json.

    ``backend`` (``cnc_gym.backends.BACKENDS``), ``address`` and ``workers`` say where the
    pieces run (``get_backend``); the numbers do not depend on it, the results record it."""
    start = time.perf_counter()
    deadline = None if config.time_budget is None else time.time() + config.time_budget
    with get_backend(backend, address, workers) as pieces:
        tracks = {spec.name: run_track(spec, config, progress, deadline, pieces) for spec in config.tracks}
    results = {"config": _config_dict(config), "machine": machine_info(), "backend": pieces.name,
               "wall_time_s": time.perf_counter() - start, "tracks": tracks}
    results["targets"] = targets(results)
    return results


def _config_dict(config: BenchmarkConfig) -> dict:
    out = asdict(config)
    out["tracks"] = [asdict(t) for t in config.tracks]
    return out


def targets(results: dict) -> dict:
    """The issue's targets, measured (not asserted): per track and scenario."""
    out = {}
    for name, T in results["tracks"].items():
        est, splits = T["estimation"], T["splits"]
        for sc in splits["train_scenarios"] + splits["held_out_scenarios"]:
            cell = lambda m, k: ((est.get(m, {}).get(sc) or {}).get(k) or {}).get("mean")  # noqa: E731
            clair, v1 = cell("clairvoyant", "vb_rmse_um"), cell("ekf_v1", "vb_rmse_um")
            if clair and v1:
                out[f"{name}/ekf_v1_over_clairvoyant/{sc}"] = v1 / clair
            gaps = {m: cell(m, "gap_closed") for m in ("ekf", "supervised", *rl_models.ESTIMATORS)
                    if cell(m, "gap_closed") is not None}
            if gaps:
                best = max(gaps, key=gaps.get)
                out[f"{name}/best_gap_closed/{sc}"] = {"method": best, "gap_closed": gaps[best]}
            prior = cell("taylor_prior", "vb_rmse_um")
            if prior and clair and cell("ekf", "vb_rmse_um"):  # the gap of the seed-mean RMSEs (robust to one lucky prior)
                out[f"{name}/ekf_gap_closed_of_means/{sc}"] = gap_closed(prior, cell("ekf", "vb_rmse_um"), clair)
            for key in ("coverage_90", "alpha_lambda"):
                if cell("ekf", key) is not None:
                    out[f"{name}/ekf_{key}/{sc}"] = cell("ekf", key)
            maint = T["maintenance"]
            oracle = ((maint.get("oracle", {}).get(sc) or {}).get("cost") or {}).get("mean")
            for policy, per in maint.items():
                if policy != "oracle" and oracle and per.get(sc):
                    out[f"{name}/{policy}_cost_over_oracle/{sc}"] = per[sc]["cost"]["mean"] / oracle
        out.update(rl_targets(name, T))
        out[f"{name}/wall_time_s"] = T["wall_time_s"]
    out["wall_time_s"] = results["wall_time_s"]
    return out


#: Issue 15's targets: the best RL estimator's VB RMSE at most this share of the Taylor prior's,
#: a belief-state maintenance agent's cost per good part at most this many times the oracle's
#: (and below the fixed interval's), on every scenario of the track.
RL_ESTIMATOR_OVER_PRIOR_MAX = 0.5
RL_MAINTENANCE_OVER_ORACLE_MAX = 1.3


def rl_targets(name: str, T: dict) -> dict:
    """Issue 15's targets on track ``name``, measured: per scenario the best RL estimator
    (least VB RMSE) over the prior; per belief-state agent its cost over the fixed interval's
    (over the oracle's is in ``targets``) and whether it meets the maintenance target on every
    scenario; ``rl_maintenance_target_met`` if one of them does, ``rl_estimator_target_met``
    if the best RL estimator meets its target on every scenario."""
    est, maint, splits = T["estimation"], T["maintenance"], T["splits"]
    scs = splits["train_scenarios"] + splits["held_out_scenarios"]
    mean = lambda per, sc, k: (((per or {}).get(sc) or {}).get(k) or {}).get("mean")  # noqa: E731
    out: dict = {}
    est_ok = []
    for sc in scs:
        prior = mean(est.get("taylor_prior"), sc, "vb_rmse_um")
        rmse = {m: mean(est.get(m), sc, "vb_rmse_um") for m in rl_models.ESTIMATORS}
        rmse = {m: v for m, v in rmse.items() if v is not None}
        if prior and rmse:
            best = min(rmse, key=rmse.get)
            ratio = rmse[best] / prior
            out[f"{name}/rl_best_estimator_over_prior/{sc}"] = {"method": best, "ratio": ratio}
            est_ok.append(ratio <= RL_ESTIMATOR_OVER_PRIOR_MAX)
    met = {}
    for policy in rl_models.BELIEF_POLICIES:
        ok = []
        for sc in scs:
            cost = mean(maint.get(policy), sc, "cost")
            oracle, interval = mean(maint.get("oracle"), sc, "cost"), mean(maint.get("fixed_interval"), sc, "cost")
            if cost is not None and oracle and interval:
                out[f"{name}/{policy}_over_fixed_interval/{sc}"] = cost / interval
                ok.append(cost / oracle <= RL_MAINTENANCE_OVER_ORACLE_MAX and cost < interval)
        if ok:
            met[policy] = len(ok) == len(scs) and all(ok)  # a scenario without a result is not met
            out[f"{name}/{policy}_target_met"] = met[policy]
    if est_ok:
        out[f"{name}/rl_estimator_target_met"] = len(est_ok) == len(scs) and all(est_ok)
    if met:
        out[f"{name}/rl_maintenance_target_met"] = any(met.values())
    return out


# --------------------------------------------------------------------------- reporting

def _fmt(cell, digits: int = 2) -> str:
    if cell is None:
        return "–"
    return f"{cell['mean']:.{digits}f} ± {cell['std']:.{digits}f}"


def _held(sc: str, T: dict) -> str:
    return " (held out)" if sc in set(T["splits"]["held_out_scenarios"]) else ""


def markdown(results: dict) -> str:
    """The results as Markdown tables: the summary with both tracks side by side (README's),
    then per track estimation, robustness and maintenance."""
    lines = ["## Summary (both tracks side by side)", "", readme_table(results)]
    for name, T in results["tracks"].items():
        lines += [f"## Track `{name}` (realism `{T['realism']}`)", "", "### Estimation and RUL (mean ± std over seeds)", "",
                  "| method | scenario | VB RMSE [µm] | gap closed | coverage 90 % | VB MAE [µm] | RUL RMSE [passes] | "
                  "PHM08 / pred. | α-λ (α=0.2) | PH [share of life] |", "|---|---|---|---|---|---|---|---|---|---|"]
        for method, per in T["estimation"].items():
            for sc, m in per.items():
                lines.append(f"| {method} | {sc}{_held(sc, T)} | {_fmt(m['vb_rmse_um'], 1)} | {_fmt(m.get('gap_closed'))} | "
                             f"{_fmt(m['coverage_90'])} | {_fmt(m['vb_mae_um'], 1)} | {_fmt(m['rul_rmse'], 1)} | "
                             f"{_fmt(m['phm08'])} | {_fmt(m['alpha_lambda'])} | {_fmt(m['prognostic_horizon'])} |")
        if T.get("robustness"):
            lines += ["", robustness_table(T["robustness"], results["config"].get("robustness_scenario", ""))]
        lines += ["", "### Maintenance (per shift; cost = tool, scrap and breakage cost per good part; "
                  "unused life – : no planned replacement)", "",
                  "| policy | scenario | cost | breaks | scrap passes | unused life [SOH] |", "|---|---|---|---|---|---|"]
        for policy, per in T["maintenance"].items():
            for sc, m in per.items():
                lines.append(f"| {policy} | {sc} | {_fmt(m['cost'], 4)} | {_fmt(m['breaks'])} | {_fmt(m['scrap'])} | "
                             f"{_fmt(m['unused_life'], 3)} |")
        lines.append("")
    return "\n".join(lines) + "\n"


def robustness_table(profile: dict, scenario: str) -> str:
    """One row per nuisance (alone at 2x its spread), per method 'VB RMSE / coverage'."""
    methods = list(next(iter(profile.values())))
    lines = [f"### Robustness ({scenario}: each nuisance alone at {ROBUSTNESS_FACTOR:g}x its spread; "
             "VB RMSE [µm] / 90 % coverage)", "",
             "| nuisance | " + " | ".join(f"`{m}`" for m in methods) + " |", "|---|" + "---|" * len(methods)]
    for effect, per in profile.items():
        cells = [f"{per[m]['vb_rmse_um']:.1f} / " + ("–" if per[m]["coverage_90"] is None else f"{per[m]['coverage_90']:.2f}")
                 for m in methods]
        lines.append(f"| {effect} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


README_MARKERS = ("<!-- soh-table: generated by benchmarks/soh.py; do not edit -->", "<!-- /soh-table -->")


def readme_table(results: dict) -> str:
    """The README's summary: per method, both tracks side by side -- VB RMSE per scenario,
    gap closed, 90 % coverage and RUL alpha-lambda; then each maintenance policy's cost per
    good part over the oracle's, per track; then the robustness profile."""
    tracks = results["tracks"]
    order = [m for m in results["config"].get("methods", ()) if any(m in T["estimation"] for T in tracks.values())]
    head, rule = ["method"], ["---"]
    for name, T in tracks.items():
        scs = T["splits"]["train_scenarios"] + T["splits"]["held_out_scenarios"]
        label = " / ".join(f"{sc}{'*' if _held(sc, T) else ''}" for sc in scs)
        head += [f"{name}: VB RMSE [µm] ({label})", f"{name}: gap closed", f"{name}: 90 % coverage",
                 f"{name}: RUL α-λ"]
        rule += ["---"] * 4

    def joined(per, scs, key, digits):
        cells = [(per.get(sc) or {}).get(key) for sc in scs]
        return "–" if all(c is None for c in cells) else " / ".join("–" if c is None else f"{c['mean']:.{digits}f}"
                                                                      for c in cells)
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(rule) + "|"]
    for method in order:
        row = [f"`{method}`"]
        for T in tracks.values():
            scs = T["splits"]["train_scenarios"] + T["splits"]["held_out_scenarios"]
            per = T["estimation"].get(method, {})
            row += [joined(per, scs, "vb_rmse_um", 1), joined(per, scs, "gap_closed", 2),
                    joined(per, scs, "coverage_90", 2), joined(per, scs, "alpha_lambda", 2)]
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "\\* held out. gap closed = (prior − method) / (prior − clairvoyant) on VB RMSE.", "",
              "| maintenance policy | " + " | ".join(f"{n}: cost per good part / × oracle's" for n in tracks) + " |",
              "|---|" + "---|" * len(tracks)]
    policies = []
    for T in tracks.values():
        policies += [p for p in T["maintenance"] if p not in policies]
    for policy in policies:
        cells = []
        for T in tracks.values():
            per, oracle = T["maintenance"].get(policy), T["maintenance"].get("oracle")
            scs = T["splits"]["train_scenarios"] + T["splits"]["held_out_scenarios"]
            if per is None:
                cells.append("–")
                continue
            cost = " / ".join(f"{per[sc]['cost']['mean']:.3f}" for sc in scs)
            ratio = " / ".join(f"{per[sc]['cost']['mean'] / oracle[sc]['cost']['mean']:.2f}" for sc in scs)
            cells.append(f"{cost} (× {ratio})")
        lines.append(f"| `{policy}` | " + " | ".join(cells) + " |")
    for T in tracks.values():
        if T.get("robustness"):
            lines += ["", robustness_table(T["robustness"], results["config"].get("robustness_scenario", "")).rstrip()]
    return "\n".join(lines) + "\n"


def update_readme(results: dict, path: Path | None = README) -> bool:
    """Replace the tables between ``README_MARKERS`` in README.md (atomically); False if the
    markers are missing or there is no README (an installed cnc-gym)."""
    return path is not None and replace_between_markers(path, README_MARKERS, readme_table(results))


def figure(examples: dict, path: Path, held_out=(), title: str = "") -> Path:
    """Each method's SOH estimate (90 % band where it has one) vs the truth over one test
    tool per scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(examples), figsize=(4.6 * len(examples), 4.2), squeeze=False)
    for ax, (sc, (tool, tracks)) in zip(axes[0], examples.items()):
        t = np.arange(1, tool.passes + 1)
        for name, tr in tracks.items():
            (line,) = ax.plot(t, tr.soh, lw=1.1, label=name)
            if np.all(np.isfinite(tr.soh_std)):
                ax.fill_between(t, tr.soh - Z_90 * tr.soh_std, tr.soh + Z_90 * tr.soh_std, color=line.get_color(),
                                alpha=0.15, lw=0)
        ax.plot(t, np.clip(tool.soh[1:], 0, 1), "k--", lw=1.5, label="truth", zorder=5)
        held = " (held out)" if sc in held_out else ""
        ax.set(title=f"{sc}{held}: tool k = {tool.rate_multiplier:.2f}", xlabel="pass", ylabel="SOH = 1 - VB / VB_lim",
               ylim=(-0.1, 1.05))
        ax.grid(alpha=0.3)
    axes[0][0].legend(loc="lower left", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=100))
    plt.close(fig)
    return Path(path)


def write(results: dict, directory: Path = RESULTS_DIR, figure_dir: Path | None = None) -> None:
    """soh.json, soh.md (atomic) and one figure per track (``docs/figures/soh_<track>.png``
    for the published results folder, else ``directory/soh_<track>.png``)."""
    results = dict(results)
    examples = {name: T.get("_examples", {}) for name, T in results["tracks"].items()}
    results["tracks"] = {name: {k: v for k, v in T.items() if k != "_examples"} for name, T in results["tracks"].items()}
    write_json("soh.json", results, directory)
    text = markdown(results)
    atomic_write(Path(directory) / "soh.md", lambda handle: handle.write(text.encode()))
    published = is_published(directory)
    if figure_dir is None:
        figure_dir = FIGURES if published else Path(directory)
    for name, ex in examples.items():
        if ex:
            T = results["tracks"][name]
            figure(ex, Path(figure_dir) / f"soh_{name}.png", T["splits"]["held_out_scenarios"],
                   f"track {name} (realism {T['realism']}): SOH estimates with 90 % bands, seed 0")
    if published:
        update_readme(results)  # the published results: README's table is generated from them


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__, prog="cnc-gym benchmark")
    parser.add_argument("--quick", action="store_true", help="a small run (CI smoke test sizes)")
    parser.add_argument("--seeds", type=int, default=None)
    parser.add_argument("--time-budget", type=float, default=None, help="seconds; later seeds are skipped")
    parser.add_argument("--methods", default=None, help=f"comma-separated subset of {','.join(METHODS)}")
    parser.add_argument("--tracks", default=None, help="comma-separated subset of " + ",".join(t.name for t in TRACKS))
    parser.add_argument("--cache", default=None, help="folder to keep recorded tool lives in")
    parser.add_argument("--out", default=str(RESULTS_DIR), help=f"results folder (default {RESULTS_DIR})")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--backend", choices=BACKENDS, default="local",
                        help="where the pieces run: this process, or Ray tasks (pip install \"cnc-gym[ray]\")")
    parser.add_argument("--address", default=None,
                        help="an existing Ray cluster to join ('auto', 'ray://head:10001'); --backend ray only")
    parser.add_argument("--workers", type=int, default=None,
                        help="CPUs of the local Ray cluster started without --address; --backend ray only")
    args = parser.parse_args(argv)
    if args.backend != "ray":
        for flag, value in (("--address", args.address), ("--workers", args.workers)):
            if value is not None:
                parser.error(f"{flag} is only for --backend ray; got {flag} {value} with --backend {args.backend}")
    config = QUICK if args.quick else BenchmarkConfig()
    changes = {}
    if args.seeds is not None:
        changes["seeds"] = args.seeds
    if args.time_budget is not None:
        changes["time_budget"] = args.time_budget
    if args.methods:
        changes["methods"] = tuple(m.strip() for m in args.methods.split(","))
    if args.tracks:
        names = [t.strip() for t in args.tracks.split(",")]
        known = {t.name: t for t in config.tracks}
        unknown = [n for n in names if n not in known]
        if unknown:
            parser.error(f"--tracks must name tracks among {sorted(known)}, got {unknown}")
        changes["tracks"] = tuple(known[n] for n in names)
    if args.cache:
        changes["cache"] = args.cache
    config = replace(config, **changes)
    results = run(config, progress=not args.no_progress, backend=args.backend, address=args.address,
                  workers=args.workers)
    write(results, Path(args.out))
    print(markdown(results))
    print(f"wall time {results['wall_time_s']:.0f} s; targets: {results['targets']}")
    return results


if __name__ == "__main__":
    main()
