"""Running the SOH benchmark: training each seed's methods on the training tools, evaluating
them on the test tools, the robustness rows, a track's results and the whole run with its
provenance (``run``, ``code_hash``, ``tracks_hash``).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path


from cnc_gym.agents.baselines import EstimatorContext
from cnc_gym.agents.episodes import ToolSet
from cnc_gym.agents.oracle import ShiftOracle
from cnc_gym.agents.protocols import FitContext, is_trainable
from cnc_gym._util.backends import LocalBackend, get_backend
from cnc_gym.benchmarks import soh_methods, soh_stats
from cnc_gym.benchmarks._io import machine_info
from cnc_gym.benchmarks.soh_shifts import (TrackThreshold, fixed_interval, run_shift,
                                           shift_rows, tune_interval,
                                           tune_threshold)
from cnc_gym.benchmarks.soh_results import (SHIFT_METRICS, aggregate_estimation,
                                            aggregate_maintenance, lives_hash, targets)
from cnc_gym.benchmarks.soh_tracks import (CACHE_VERSION, ROBUST_SEED,
                                           SCENARIO_STRIDE, SEED_STRIDE, TEST_SEED, TOOL_METRICS, TRAIN_SEED, _tools, cache_path, tool_metrics, tool_seed, track)
from cnc_gym.effects.realism import EFFECTS, Realism, get_realism

from cnc_gym.benchmarks.soh_config import BenchmarkConfig, ROBUSTNESS_FACTOR, TrackSpec


def _built(name: str, known: dict):
    """A fresh object of method ``name`` and its kind (``soh_methods.kind``)."""
    obj = soh_methods.build(name, known)
    return obj, soh_methods.kind(name, obj)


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
