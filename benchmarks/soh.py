"""The SOH-method benchmark (v3): tool-wear estimation, RUL prognostics and tool maintenance,
on two tracks, for the shipped methods and anyone's.

    cnc-gym benchmark [--quick] [--methods ekf,mine] [--method mine=my_pkg.mod:factory ...]
                      [--tracks clean,shop] [--seeds 5] [--test-tools 1] [--time-budget SECONDS]
                      [--backend local|ray [--address ADDRESS] [--workers N]] [--out DIR]
    cnc-gym benchmark --compare a/soh.json b/soh.json [--out DIR]
    python -m cnc_gym.benchmarks.soh   (the same)

**Methods** (``cnc_gym.benchmarks.soh_methods``): a method is a factory returning an
``Estimator`` or a ``MaintenancePolicy`` (``cnc_gym.agents.protocols``), optionally
``Trainable``. The shipped ones are ``taylor_prior`` (open loop), ``clairvoyant``
(``ClairvoyantEKF``: the filter family told every draw of the tool, part and sensor chain --
the floor of what a filter can do with these sensors), ``ekf_v1`` (cnc-gym 0.1's EKF),
``ekf`` (the shipped, honest ``WearEKF``), ``supervised`` (trained per seed on the training
tools), the RL estimators ``rl_lstm``, ``rl_stack``, ``rl_belief``, ``rl_belief_only`` and
the RL maintenance policies ``rl_belief_maintenance``, ``rl_belief_only_maintenance``,
``rl_maintenance`` (``cnc_gym.benchmarks.rl_models``: trained once, on a pool of fresh
``shop`` lives, the same models on both tracks and every seed). Anyone's come in by
``--method NAME=package.module:factory`` or an installed package's ``cnc_gym.methods`` entry
point; ``run(config)`` is the same from Python (``BenchmarkConfig(methods=..., plugins=...)``).
``taylor_prior``, ``clairvoyant`` and ``ekf`` always run (the references of ``gap_closed`` and
of the paired comparisons), as do the maintenance ``oracle`` and ``fixed_interval``.

**Tracks** (``TRACKS``): ``clean`` -- cnc-gym 0.1's physics (``realism="clean"``), training
scenarios ``steel-slot`` and ``nasa-cast-iron``; ``shop`` -- every shop-floor nuisance at its
published spread (``realism="shop"``), training scenarios ``steel-slot``, ``nasa-cast-iron``
and ``job-shop``. Each track has one held-out scenario, ``nasa-steel``.

**Splits** (fixed; tool-level). Training tools: ``train_tools`` lives per training scenario,
seeds ``tool_seed(TRAIN_SEED, scenario)``. Test tools per benchmark seed k: ``test_tools`` new
tools per test scenario, seeds ``tool_seed(TEST_SEED, scenario, k)`` (no two tools share a
seed). A seed trains the learned methods (``fit``) and tunes the thresholds and the interval.

**Rules of the game** (docs/model.md sec. 9): a method gets nominal knowledge only -- the
``EstimatorContext`` (catalogue, nominal wear law, the job mix and its programs, the published
spreads, the observation's ``FeatureLayout``) and the replayed observations; ``fit`` also the
training lives with their truth. Never a test tool's draws or ``info``
(``tests/test_soh_benchmark.py`` proves it); the clairvoyant and the oracle are the references
that are told.

**Metrics** (``cnc_gym.metrics``) per test tool: ``vb_rmse_um``, ``vb_mae_um``, ``soh_mae``,
``coverage_90`` (share of passes with the true VB inside the 90 % interval), on RUL in passes
``rul_rmse``, ``phm08`` (per prediction), ``alpha_lambda`` (alpha = 0.2, last half of life),
``prognostic_horizon``. **Statistics** (``cnc_gym.benchmarks.soh_stats``, after Agarwal et al.
2021): each is reported as the mean over the test tools with its 95 % bootstrap interval;
``gap_closed`` = (prior - method) / (prior - clairvoyant) on the mean VB RMSE, with a paired
interval; per method the paired difference of VB RMSE to ``ekf`` and to ``taylor_prior`` and
the probability of improvement over each. Methods without an interval or an RUL report null.

**Robustness profile** (tracks with ``robustness``): each nuisance alone at 2x its spread,
``robustness_tools`` lives of ``robustness_scenario``; every estimator as trained for the track
(seed 0) with the track's published knowledge: VB RMSE and 90 % coverage.

**Maintenance** (``cnc_gym.benchmarks.soh_shifts``): ``shifts`` replayed shifts of
``shift_passes`` passes per seed and test scenario, the breakage drawn from common random
numbers (the same draws at a step under every policy). ``oracle`` (``cnc_gym.agents.oracle.
ShiftOracle``: the least expected cost per good part over the shift, knowing each tool's
trajectory and the breakage hazard; backward induction, Dinkelbach's method), ``fixed_interval`` (a share of the nominal life tuned on the
training tools), ``threshold_<estimator>`` (a threshold on the estimator's SOH after the next
pass less its 90 % half-interval, tuned on the training tools) and every policy method.
Reported per shift: ``cost`` (per good part, in part values), ``cost_over_oracle`` (paired by
shift seed), ``breaks``, ``scrap``, ``unused_life``.

**Provenance**: results carry the cnc-gym version, a hash of the track definitions and sizes
(``tracks_hash``) and of the recorded test lives (``lives_hash``); ``--compare`` merges results
files only when these agree (and refuses naming the field that differs), so a method run alone
can be set beside the published ones.

**Backends** (``cnc_gym._util.backends``): the pieces run in this process (``--backend local``) or
as Ray tasks (``--backend ray``); the numbers do not depend on it.

Results: ``benchmarks/results/soh.json`` and ``soh.md``, figures ``docs/figures/soh_<track>.png``
and the generated tables (``benchmarks/readme.py``: README's summary, ``docs/benchmark/results.md``,
``docs/model.md`` §9) -- for the published run only; any other run (``--quick``, a subset of
methods, a plug-in, other sizes) writes to ``--out`` (default ``./cnc-gym-benchmark``), never
over the published results.

Version history: v3 (issue 26) methods by protocol and plug-in, bootstrap intervals, the
renewal oracle, provenance; v2 (issue 16) the two tracks; v1 (issue 9).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from cnc_gym._util.atomic import atomic_write
from cnc_gym.agents.baselines import EstimatorContext
from cnc_gym.agents.episodes import ToolSet
from cnc_gym.agents.oracle import ShiftOracle
from cnc_gym.agents.protocols import FitContext, is_trainable
from cnc_gym._util.backends import BACKENDS, LocalBackend, get_backend
from cnc_gym.benchmarks import soh_methods, soh_report, soh_stats
from cnc_gym.benchmarks._io import CHECKOUT, FIGURES_DIR, RESULTS_DIR, is_published, machine_info, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks.soh_report import README_MARKERS, markdown, readme_table, robustness_table  # noqa: F401
from cnc_gym.benchmarks.soh_shifts import (INTERVAL_SHARES, THRESHOLDS, TrackThreshold, fixed_interval, run_shift,  # noqa: F401
                                           shift_rows, tune_interval,
                                           tune_threshold)
from cnc_gym.benchmarks.soh_results import (PROVENANCE_FIELDS, SHIFT_METRICS, aggregate_estimation,  # noqa: F401
                                            aggregate_maintenance, compare, gap_closed, lives_hash, rl_targets,
                                            targets)
from cnc_gym.benchmarks.soh_tracks import (ALPHA, CACHE_VERSION, LAMBDA_START, MAX_SEEDS, ROBUST_SEED,  # noqa: F401
                                           SCENARIO_STRIDE, SEED_STRIDE, TEST_SEED, TOOL_METRICS, TRAIN_SEED, Z_90,
                                           Track, _tools, cache_path, end_of_life, tool_metrics, tool_seed, track)
from cnc_gym.effects.realism import EFFECTS, Realism, get_realism
from cnc_gym.shop.scenarios import get_scenario

#: Shift seeds of benchmark seed k are base + 100 k + j, j < shifts: at most this many shifts.
MAX_SHIFTS = 100
#: The robustness profile's factor on one nuisance's spread.
ROBUSTNESS_FACTOR = soh_report.ROBUSTNESS_FACTOR
#: The shipped estimators and maintenance policies (``soh_methods.BUILTIN``), in the results' order.
METHODS = tuple(soh_methods.BUILTIN_ESTIMATORS)
RL_POLICIES = tuple(soh_methods.BUILTIN_POLICIES)
REFERENCES = soh_methods.REFERENCES
FIGURES = FIGURES_DIR
#: Where a run that is not the published one writes by default.
USER_OUT = Path("cnc-gym-benchmark")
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
    """Sizes and methods of the benchmark (the defaults are the published run).

    ``methods``: names of estimators and policies (shipped, entry points or ``plugins``; the
    references always run besides them); ``plugins``: (name, ``"package.module:factory"``)
    pairs, ``--method``'s."""

    seeds: int = 5
    train_tools: int = 6  # per training scenario
    test_tools: int = 1  # per seed and test scenario
    shifts: int = 4  # maintenance shifts per seed and test scenario
    shift_passes: int = 600
    supervised_epochs: int = 100
    supervised_calibration_tools: int = 3  # whole training lives held out to calibrate its variance
    robustness_tools: int = 2  # per nuisance
    robustness_scenario: str = "steel-slot"
    methods: tuple[str, ...] = METHODS + RL_POLICIES
    plugins: tuple[tuple[str, str], ...] = ()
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
        if self.test_tools > SEED_STRIDE:
            raise ValueError(f"test_tools must be at most {SEED_STRIDE} (the seed layout), got {self.test_tools!r}")
        plugins = tuple(tuple(p) for p in self.plugins)
        for p in plugins:
            if len(p) != 2 or soh_methods.parse(f"{p[0]}={p[1]}") != p:
                raise ValueError(f"plugins must be (name, 'package.module:factory') pairs, got {p!r}")
        object.__setattr__(self, "plugins", plugins)
        known = self.known_methods()
        unknown = [m for m in self.methods if m not in known]
        if unknown:
            raise ValueError(f"methods must be among {', '.join(known)} (or given as plugins); got {unknown}")
        if len(set(self.methods)) != len(self.methods):
            raise ValueError(f"methods must be distinct, got {list(self.methods)}")
        if not self.tracks or not all(isinstance(t, TrackSpec) for t in self.tracks):
            raise ValueError(f"tracks must be one or more TrackSpec, got {self.tracks!r}")
        if len({t.name for t in self.tracks}) != len(self.tracks):
            raise ValueError(f"tracks must have distinct names, got {[t.name for t in self.tracks]}")
        get_scenario(self.robustness_scenario)
        if self.time_budget is not None and not (np.isfinite(self.time_budget) and self.time_budget > 0):
            raise ValueError(f"time_budget must be a positive number of seconds, got {self.time_budget!r}")

    def known_methods(self) -> dict:
        """{name: factory} of every method this configuration can name (``soh_methods.factories``)."""
        return soh_methods.factories(self.plugins, self.supervised_epochs, self.supervised_calibration_tools)

    @property
    def run_methods(self) -> tuple[str, ...]:
        """The methods that run: the references, then ``methods`` in order."""
        return tuple(dict.fromkeys(REFERENCES + tuple(self.methods)))


QUICK = BenchmarkConfig(seeds=2, train_tools=2, test_tools=1, shifts=1, shift_passes=200,
                        supervised_epochs=30, supervised_calibration_tools=1,
                        robustness_tools=1, robustness_scenario="nasa-steel")


# --------------------------------------------------------------------------- methods

def _built(name: str, known: dict):
    """A fresh object of method ``name`` and its kind (``soh_methods.kind``)."""
    obj = soh_methods.build(name, known)
    return obj, soh_methods.kind(name, obj)


# --------------------------------------------------------------------------- the pieces
# run_track's independent work, each piece a module-level function of its arguments only (its
# seeds among them), so that a backend (cnc_gym._util.backends) runs it in this process or as a Ray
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
    """One seed's methods: its estimators and policies (by name; the trainable ones fitted
    on the training tools), each estimator's tuned SOH threshold (all but the clairvoyant's)
    and the fixed interval's tuned share of the nominal life."""

    estimators: dict
    policies: dict
    thresholds: dict
    share: float


def train_seed(config: BenchmarkConfig, realism: Realism, train_by_scenario: dict, fixed_tracks: dict, seed: int,
               deadline: float | None = None) -> SeedModels | None:
    """Seed ``seed``'s methods: each built fresh, the trainable ones fitted on the training
    tools (``fit(training_lives, FitContext)``), and the thresholds and the interval tuned on
    the training tools (``fixed_tracks``: the untrained estimators' tracks of them, the same
    for every seed). ``None`` (skipped) if it starts after ``deadline`` (a ``time.time()``)."""
    if deadline is not None and time.time() > deadline:
        return None
    known = config.known_methods()
    train = ToolSet([t for ts in train_by_scenario.values() for t in ts])
    contexts = {sc: _context(sc, realism) for sc in train_by_scenario}
    estimators, policies = {}, {}
    for name in config.run_methods:
        obj, kind = _built(name, known)
        if is_trainable(obj):
            obj.fit(train, FitContext(contexts, seed))
        (estimators if kind == "estimator" else policies)[name] = obj
    thresholds = {}
    for name, est in estimators.items():
        if name == "clairvoyant":
            continue  # a reference, not a policy's estimator
        tracks = fixed_tracks[name] if name in fixed_tracks else training_tracks(est, train_by_scenario, realism)
        thresholds[name] = tune_threshold(tracks, train_by_scenario, config.shifts, config.shift_passes, TRAIN_SEED, seed)
    share = tune_interval(train_by_scenario, contexts, config.shifts, config.shift_passes, TRAIN_SEED, seed)
    return SeedModels(estimators, policies, thresholds, share)


@dataclass
class Evaluation:
    """One method or maintenance policy on one (seed, test scenario) cell: the estimator's
    tracks of the cell's test tools (by tool index) and its per-tool metrics rows, and the
    policy's replayed shifts (``None`` where there is no estimator or no policy)."""

    tracks: dict | None = None
    rows: list | None = None
    shifts: list | None = None


def _actor(kind: str, value, tracks: dict | None, tools: ToolSet, context: EstimatorContext, shift_passes: int):
    """The maintenance actor of ``evaluate``'s ``policy`` = (kind, value): ``("oracle", None)``
    (told the cell's tools and the shift's length: ``ShiftOracle``), ``("interval", share of the nominal life)``, ``("threshold", SOH
    threshold)`` (on the piece's estimator's tracks) or ``("policy", a MaintenancePolicy)``."""
    if kind == "oracle":
        return ShiftOracle(list(tools), shift_passes)
    if kind == "interval":
        return fixed_interval(value, context, tools)
    if kind == "threshold":
        return TrackThreshold(tracks, value)
    if kind == "policy":
        return value
    raise ValueError(f"policy kind must be one of 'oracle', 'interval', 'threshold', 'policy', got {kind!r}")


def evaluate(estimator, policy: tuple | None, tools: ToolSet, scenario: str, realism: Realism, config: BenchmarkConfig,
             seed: int) -> Evaluation:
    """``estimator`` (or ``None``) replayed over one (seed, test scenario) cell's tools -- its
    tracks and per-tool metrics -- and ``policy`` ((kind, value), ``_actor``; or ``None``) on the
    seed's ``config.shifts`` replayed shifts."""
    context = _context(scenario, realism)
    out = Evaluation()
    if estimator is not None:
        out.tracks = {k: track(estimator, context, t) for k, t in enumerate(tools)}
        out.rows = [tool_metrics(out.tracks[k], t) for k, t in enumerate(tools)]
    if policy is not None:
        out.shifts = [run_shift(tools, _actor(*policy, out.tracks, tools, context, config.shift_passes), context,
                                TEST_SEED + 100 * seed + j, config.shift_passes) for j in range(config.shifts)]
    return out


def _cell_pieces(models: SeedModels) -> list[tuple[str, object, tuple | None]]:
    """(name, estimator, policy) of a seed's evaluations of a cell, in the results' order: the
    oracle, the fixed interval, each estimator (with its threshold policy, but the
    clairvoyant), each policy."""
    pieces = [("oracle", None, ("oracle", None)), ("fixed_interval", None, ("interval", models.share))]
    pieces += [(name, est, ("threshold", models.thresholds[name]) if name in models.thresholds else None)
               for name, est in models.estimators.items()]
    pieces += [(name, None, ("policy", policy)) for name, policy in models.policies.items()]
    return pieces


def robustness_row(index: int, estimators: dict, config: BenchmarkConfig, knowledge: Realism,
                   progress: bool = False) -> dict:
    """{method: {"vb_rmse_um", "coverage_90"}} (summaries over the tools) with nuisance
    ``EFFECTS[index]`` alone at ``ROBUSTNESS_FACTOR`` x its spread (``robustness_profile``)."""
    sc = config.robustness_scenario
    context = _context(sc, knowledge)
    realism = Realism().only(EFFECTS[index], ROBUSTNESS_FACTOR)
    tools = _tools(sc, config.robustness_tools, tool_seed(ROBUST_SEED, sc, index), config.cache, progress, realism)
    out = {}
    for name, est in estimators.items():
        rows = [tool_metrics(track(est, context, t), t) for t in tools]
        out[name] = {key: soh_stats.summary([r[key] for r in rows]) for key in ("vb_rmse_um", "coverage_90")}
    return out


def _gather(backend: LocalBackend, fn, items: list[tuple], desc: str, progress: bool) -> list:
    """``[fn(*item) for item in items]``: the pieces run on ``backend`` (finishing in any
    order), the results put back in index order."""
    from tqdm import tqdm

    out = [None] * len(items)
    for i, result in tqdm(backend.map_unordered(fn, items), total=len(items), desc=desc, disable=not progress):
        out[i] = result
    return out


def _columns(rows: list[dict], keys) -> dict:
    return {key: [r.get(key) for r in rows] for key in keys}


def _collect(cells: list[tuple], models: dict, evaluations: dict, test_tools: dict) -> tuple[dict, dict, dict]:
    """(per_tool, per_shift, examples) of the evaluated cells, in (seed, scenario, method)
    order: per method and scenario each metric's per-tool values (seed-major), per policy and
    scenario each per-shift value (against the oracle's shifts), and seed 0's example tracks."""
    rows: dict = {}
    shifts: dict = {}
    examples: dict = {}
    for seed, sc in cells:
        if seed not in models:
            continue
        methods = models[seed].estimators
        cell = {name: evaluations[seed, sc, name] for name, _, _ in _cell_pieces(models[seed])}
        for name in methods:
            rows.setdefault(name, {}).setdefault(sc, []).extend(cell[name].rows)
        if seed == 0:
            examples[sc] = (test_tools[seed, sc][0], {name: cell[name].tracks[0] for name in methods})
        oracle = cell["oracle"].shifts
        for name, ev in cell.items():
            if ev.shifts is not None:
                policy = f"threshold_{name}" if name in methods else name
                shifts.setdefault(policy, {}).setdefault(sc, []).extend(shift_rows(ev.shifts, oracle))
    per_tool = {m: {sc: _columns(r, TOOL_METRICS) for sc, r in per.items()} for m, per in rows.items()}
    per_shift = {p: {sc: _columns(r, SHIFT_METRICS) for sc, r in per.items()} for p, per in shifts.items()}
    return per_tool, per_shift, examples


def tracks_hash(config: BenchmarkConfig) -> dict:
    """{track: SHA-256} of what defines a track's recorded lives and scores: the track, the
    sizes, the seeds and the cache version (not the methods, the cache folder or the time
    budget). Per track, so that a one-track run compares with a two-track one."""
    keys = ("seeds", "train_tools", "test_tools", "shifts", "shift_passes", "robustness_tools", "robustness_scenario")
    out = {}
    for t in config.tracks:
        payload = {"track": asdict(t), **{k: getattr(config, k) for k in keys},
                   "seeds_layout": [TRAIN_SEED, TEST_SEED, ROBUST_SEED, SEED_STRIDE, SCENARIO_STRIDE],
                   "cache_version": CACHE_VERSION}
        out[t.name] = hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()
    return out


def code_hash() -> str:
    """SHA-256 of the Python sources of cnc_gym, cnc_gym.agents and cnc_gym.benchmarks (by
    module path, the same in a checkout and an installed wheel): results of the same version
    but other code (a development checkout) do not merge."""
    import cnc_gym
    import cnc_gym.agents

    h = hashlib.sha256()
    for package in (cnc_gym, cnc_gym.agents, __import__("cnc_gym.benchmarks", fromlist=["_io"])):
        folder = Path(package.__file__).resolve().parent
        for path in sorted(folder.rglob("*.py")):
            rel = path.relative_to(folder)
            if package is cnc_gym and rel.parts[0] in ("agents", "benchmarks"):
                continue  # installed, they lie inside cnc_gym/: hashed as their own packages
            h.update(f"{package.__name__}/{rel.as_posix()}".encode())
            h.update(path.read_bytes())
    return h.hexdigest()


# --------------------------------------------------------------------------- the run

def run_track(spec: TrackSpec, config: BenchmarkConfig, progress: bool = True, deadline: float | None = None,
              backend: LocalBackend | None = None) -> dict:
    """One track of the benchmark (module docstring): its results dict ``T``.

    Its pieces run on ``backend`` (``cnc_gym._util.backends``; default: in this process), stage by
    stage: the tool lives (the training tools per training scenario, the test tools per
    (seed, test scenario)); the untrained estimators' tracks of the training tools; each
    seed's training (skipped if it starts after ``deadline``, a ``time.time()``); each (seed,
    test scenario, method or policy) evaluation; each nuisance of the robustness profile.
    Then the per-tool and per-shift values are summarised here (``aggregate_*``)."""
    backend = LocalBackend() if backend is None else backend
    track_start = time.perf_counter()
    realism = get_realism(spec.realism)
    seeds = list(range(config.seeds))
    cells = [(seed, sc) for seed in seeds for sc in spec.test_scenarios]
    recordings = [(sc, config.train_tools, tool_seed(TRAIN_SEED, sc)) for sc in spec.train_scenarios]
    recordings += [(sc, config.test_tools, tool_seed(TEST_SEED, sc, seed)) for seed, sc in cells]
    paths = [cache_path(config.cache, realism, sc, n, s) for sc, n, s in recordings]
    cached = sum(1 for p in paths if p is not None and p.exists())  # before the run records any
    lives = _gather(backend, _tools, [(sc, n, s, config.cache, progress, realism) for sc, n, s in recordings],
                    f"{spec.name} tool lives", progress)
    train_by_scenario = dict(zip(spec.train_scenarios, lives))
    test_tools = dict(zip(cells, lives[len(spec.train_scenarios):]))

    known = config.known_methods()
    fixed = {}
    for name in config.run_methods:
        obj, kind = _built(name, known)
        if kind == "estimator" and not is_trainable(obj) and name != "clairvoyant":
            fixed[name] = obj
    items = [(est, train_by_scenario, realism) for est in fixed.values()]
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

    per_tool, per_shift, examples = _collect(cells, models, evaluations, test_tools)
    completed = list(models)
    out = {
        "realism": realism.name, "seeds_completed": completed,
        "seeds_skipped": [seed for seed in seeds if seed not in models],
        "test_tools_per_scenario": len(completed) * config.test_tools,
        "splits": {"train_scenarios": list(spec.train_scenarios), "held_out_scenarios": list(spec.held_out_scenarios),
                   "train_seeds": {sc: tool_seed(TRAIN_SEED, sc) for sc in spec.train_scenarios},
                   "test_seeds": {sc: [tool_seed(TEST_SEED, sc, k) for k in completed] for sc in spec.test_scenarios},
                   "tool_level": True},
        "lives_hash": lives_hash([t for seed, sc in cells if seed in models for t in test_tools[seed, sc]]),
        "estimation": aggregate_estimation(per_tool),
        "maintenance": aggregate_maintenance(per_shift),
        "per_tool": per_tool, "per_shift": per_shift,
    }
    if spec.robustness and 0 in models:
        out["robustness"] = robustness_profile(models[0].estimators, config, realism, progress, backend)
    out["wall_time_s"] = time.perf_counter() - track_start
    out["recordings"] = {"from_cache": cached, "recorded": len(recordings) - cached}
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


def provenance(config: BenchmarkConfig, tracks: dict) -> dict:
    """What a results file must share with another to be set beside it (``compare``)."""
    import cnc_gym

    return {"cnc_gym_version": cnc_gym.__version__, "code_hash": code_hash(), "tracks_hash": tracks_hash(config),
            "lives_hash": {name: T["lives_hash"] for name, T in tracks.items()}}


def run(config: BenchmarkConfig = BenchmarkConfig(), progress: bool = True, backend: str = "local",
        address: str | None = None, workers: int | None = None) -> dict:
    """Run the benchmark's tracks (module docstring); returns the results dict written to soh.json.

    ``backend`` (``cnc_gym._util.backends.BACKENDS``), ``address`` and ``workers`` say where the
    pieces run (``get_backend``); the numbers do not depend on it, the results record it."""
    start = time.perf_counter()
    deadline = None if config.time_budget is None else time.time() + config.time_budget
    with get_backend(backend, address, workers) as pieces:
        tracks = {spec.name: run_track(spec, config, progress, deadline, pieces) for spec in config.tracks}
    results = {"config": _config_dict(config), "provenance": provenance(config, tracks), "machine": machine_info(),
               "backend": pieces.name, "wall_time_s": time.perf_counter() - start, "tracks": tracks}
    results["targets"] = targets(results)
    return results


def _config_dict(config: BenchmarkConfig) -> dict:
    out = asdict(config)
    out["tracks"] = [asdict(t) for t in config.tracks]
    out["plugins"] = [list(p) for p in config.plugins]
    out["run_methods"] = list(config.run_methods)
    return out


# --------------------------------------------------------------------------- writing

def published_run(config: BenchmarkConfig) -> bool:
    """Whether ``config`` is the published run (the defaults, every shipped method, no plug-in)."""
    default = BenchmarkConfig()
    same = ("seeds", "train_tools", "test_tools", "shifts", "shift_passes", "supervised_epochs",
            "supervised_calibration_tools", "robustness_tools", "robustness_scenario", "methods", "plugins", "tracks",
            "time_budget")
    return all(getattr(config, k) == getattr(default, k) for k in same)


def strict_json(value):
    """``value`` with every non-finite float as ``None``: soh.json is strict JSON (RFC 8259 has
    no Infinity). Only per-tool values can be non-finite (PHM08's exponential overflowing on a
    RUL thousands of passes off; the run reports that cell null); ``--compare`` leaves such a
    tool out of the cell it recomputes."""
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def write(results: dict, directory: Path = RESULTS_DIR, figure_dir: Path | None = None) -> None:
    """soh.json, soh.md (atomic) and one figure per track (``docs/figures/soh_<track>.png``
    for the published results folder, else ``directory/soh_<track>.png``)."""
    results = dict(results)
    examples = {name: T.get("_examples", {}) for name, T in results["tracks"].items()}
    results["tracks"] = {name: {k: v for k, v in T.items() if k != "_examples"} for name, T in results["tracks"].items()}
    Path(directory).mkdir(parents=True, exist_ok=True)
    write_json("soh.json", strict_json(results), directory)
    text = markdown(results)
    atomic_write(Path(directory) / "soh.md", lambda handle: handle.write(text.encode()))
    published = is_published(directory)
    if figure_dir is None:
        figure_dir = FIGURES if published else Path(directory)
    for name, ex in examples.items():
        if ex:
            T = results["tracks"][name]
            soh_report.figure(ex, Path(figure_dir) / f"soh_{name}.png", T["splits"]["held_out_scenarios"],
                              f"track {name} (realism {T['realism']}): SOH estimates with 90 % bands, seed 0")
    if published:  # the published results: the generated tables of README and the docs follow them
        from cnc_gym.benchmarks import readme

        readme.update_all()


def update_readme(results: dict, path: Path | None = None) -> bool:
    """The SOH tables between ``README_MARKERS`` regenerated from ``results``
    (``soh_report.update_readme``); by default on the docs' results page
    (``readme.RESULTS_PAGE``), where they moved from README.md."""
    if path is None:
        from cnc_gym.benchmarks import readme

        path = CHECKOUT / readme.RESULTS_PAGE if CHECKOUT else None
    return soh_report.update_readme(results, path)


def benchmark(methods=(), plugins: dict | None = None, quick: bool = False, out: str | Path | None = None,
              progress: bool = False, **changes) -> dict:
    """The benchmark from Python, as ``cnc-gym benchmark`` runs it: ``methods`` (names),
    ``plugins`` ({name: "package.module:factory"}, added to ``methods``), the ``QUICK`` sizes
    when ``quick``, any other ``BenchmarkConfig`` field in ``changes``; written to ``out``
    when given. Returns the results dict."""
    plugins = dict(plugins or {})
    base = QUICK if quick else BenchmarkConfig()
    names = tuple(dict.fromkeys(tuple(methods) + tuple(plugins))) or base.methods
    config = replace(base, methods=names, plugins=tuple(plugins.items()), **changes)
    if out is not None and is_published(Path(out)) and not published_run(config):
        raise ValueError(f"out={out} holds the published results, which only the published run may write")
    results = run(config, progress=progress)
    if out is not None:
        write(results, Path(out))
    return results


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__, prog="cnc-gym benchmark")
    parser.add_argument("--quick", action="store_true", help="a small run (CI smoke test sizes)")
    parser.add_argument("--seeds", type=int, default=None)
    parser.add_argument("--test-tools", type=int, default=None, help="test tools per seed and test scenario")
    parser.add_argument("--time-budget", type=float, default=None, help="seconds; later seeds are skipped")
    parser.add_argument("--methods", default=None,
                        help=f"comma-separated methods (the references {', '.join(REFERENCES)} always run); shipped: "
                             f"{','.join(METHODS + RL_POLICIES)}")
    parser.add_argument("--method", action="append", default=[], metavar="NAME=package.module:factory",
                        help="a method of yours (repeatable): a factory returning an Estimator or MaintenancePolicy "
                             "(cnc_gym.agents.protocols)")
    parser.add_argument("--tracks", default=None, help="comma-separated subset of " + ",".join(t.name for t in TRACKS))
    parser.add_argument("--compare", nargs="+", default=None, metavar="SOH_JSON",
                        help="merge results files of the same tracks and test lives (refused otherwise)")
    parser.add_argument("--cache", default=None, help="folder to keep recorded tool lives in")
    parser.add_argument("--out", default=None,
                        help=f"results folder (default: {RESULTS_DIR} for the published run, ./{USER_OUT} otherwise)")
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
    if args.compare:
        try:
            results = compare([json.loads(Path(p).read_text()) for p in args.compare], list(args.compare))
        except (ValueError, OSError) as err:
            parser.error(str(err))
        out = Path(args.out) if args.out else USER_OUT
        if is_published(out):
            parser.error(f"--out {out} holds the published results, which only the published run may write; "
                         "choose another folder for the comparison")
        write(results, out)
        print(markdown(results))
        print(f"compared {len(args.compare)} results files; written to {out}")
        return results
    config = QUICK if args.quick else BenchmarkConfig()
    changes = {}
    try:
        plugins = tuple(soh_methods.parse(text) for text in args.method)
    except ValueError as err:
        parser.error(str(err))
    if args.seeds is not None:
        changes["seeds"] = args.seeds
    if args.test_tools is not None:
        changes["test_tools"] = args.test_tools
    if args.time_budget is not None:
        changes["time_budget"] = args.time_budget
    names = tuple(m.strip() for m in args.methods.split(",")) if args.methods else None
    if plugins:
        changes["plugins"] = plugins
        names = tuple(dict.fromkeys((names or ()) + tuple(n for n, _ in plugins)))
    if names is not None:
        changes["methods"] = names
    if args.tracks:
        wanted = [t.strip() for t in args.tracks.split(",")]
        known = {t.name: t for t in config.tracks}
        unknown = [n for n in wanted if n not in known]
        if unknown:
            parser.error(f"--tracks must name tracks among {sorted(known)}, got {unknown}")
        changes["tracks"] = tuple(known[n] for n in wanted)
    if args.cache:
        changes["cache"] = args.cache
    try:
        config = replace(config, **changes)
    except ValueError as err:
        parser.error(str(err))
    if args.out is not None:
        out = Path(args.out)
    else:
        out = RESULTS_DIR if published_run(config) else USER_OUT
    if is_published(out) and not published_run(config):
        parser.error(f"--out {out} holds the published results, which only the published run (no --quick, "
                     "--method, --methods, --seeds, --test-tools, --tracks or --time-budget) may overwrite; "
                     "choose another folder")
    results = run(config, progress=not args.no_progress, backend=args.backend, address=args.address,
                  workers=args.workers)
    write(results, out)
    print(markdown(results))
    print(f"wall time {results['wall_time_s']:.0f} s; written to {out}; targets: {results['targets']}")
    return results


if __name__ == "__main__":
    main()
