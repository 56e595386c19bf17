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

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from cnc_gym._util.atomic import atomic_write
from cnc_gym._util.backends import BACKENDS
from cnc_gym.benchmarks import soh_methods, soh_report
from cnc_gym.benchmarks._io import CHECKOUT, RESULTS_DIR, is_published, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks.soh_report import markdown
from cnc_gym.benchmarks.soh_results import (compare)

from cnc_gym.benchmarks.soh_config import BenchmarkConfig, FIGURES, METHODS, QUICK, REFERENCES, RL_POLICIES, TRACKS, USER_OUT
from cnc_gym.benchmarks.soh_run import run

# the benchmark's public names, importable from here as before the split (tests, docs, plug-ins)
from cnc_gym.benchmarks.soh_report import README_MARKERS, readme_table, robustness_table  # noqa: F401
from cnc_gym.benchmarks.soh_shifts import (  # noqa: F401
    INTERVAL_SHARES,
    THRESHOLDS,
    TrackThreshold,
    fixed_interval,
    run_shift,
    shift_rows,
    tune_interval,
    tune_threshold,
)
from cnc_gym.benchmarks.soh_results import (  # noqa: F401
    PROVENANCE_FIELDS,
    SHIFT_METRICS,
    aggregate_estimation,
    aggregate_maintenance,
    gap_closed,
    lives_hash,
    rl_targets,
    targets,
)
from cnc_gym.benchmarks.soh_tracks import (  # noqa: F401
    ALPHA,
    CACHE_VERSION,
    LAMBDA_START,
    MAX_SEEDS,
    ROBUST_SEED,
    SCENARIO_STRIDE,
    SEED_STRIDE,
    TEST_SEED,
    TOOL_METRICS,
    TRAIN_SEED,
    Track,
    Z_90,
    _tools,
    cache_path,
    end_of_life,
    tool_metrics,
    tool_seed,
    track,
)
from cnc_gym.benchmarks.soh_config import (  # noqa: F401
    MAX_SHIFTS,
    ROBUSTNESS_FACTOR,
    TrackSpec,
)
from cnc_gym.benchmarks.soh_run import (  # noqa: F401
    Evaluation,
    SeedModels,
    code_hash,
    evaluate,
    provenance,
    robustness_profile,
    robustness_row,
    run_track,
    tracks_hash,
    train_seed,
    training_tracks,
)
from cnc_gym.effects.realism import EFFECTS  # noqa: F401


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
