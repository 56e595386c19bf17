"""The particle filter's noise, fitted on the SOH benchmark's training lives (never a test tool).

    python -m cnc_gym.benchmarks.pf_tuning [--cache DIR] [--workers 2] [--out DIR]

``WearPF`` (``cnc_gym.agents.pf``) is the exact Bayesian filter of the EKF's nominal model, and
that model is poorer than the shop floor's truth: run on it as published it is confidently
wrong (docs/model.md sec. 9.5). Two numbers set how much it trusts the model: the scale of R's
standard deviation (``noise_scale``: the pass model's discrepancy on top of the sensor noise) and
Liu & West's discount (``discount``: how far the static states may still move). This replays
the shop track's training lives (``benchmarks.soh``: ``train_tools`` lives of each training
scenario, seeds ``tool_seed(TRAIN_SEED, scenario)``, the benchmark's cache) through every pair
of ``GRID`` (each with the ``FILTER_SEEDS``) and scores each by the mean Gaussian log score of the true VB under the filter's
N(VB, sigma) over all passes (a proper scoring rule: it rewards calibration and sharpness
together; Gneiting & Raftery 2007, JASA 102), with the VB RMSE and the 90 % coverage beside it.
The best pair is ``WearPF``'s default (``DISCOUNT``, ``NOISE_SCALE``; a test checks that the two
agree; the particle count is not tuned). Neighbouring pairs' scores differ by about their
Monte Carlo noise: the choice is the best of a flat top, not a sharp optimum (docs/model.md
sec. 9.5 gives the table).

Writes ``pf_tuning.json`` to ``--out`` (default the results folder).
"""

from __future__ import annotations

import itertools
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from cnc_gym.benchmarks._io import RESULTS_DIR, machine_info, shown, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser

#: (discount, noise_scale) pairs tried.
GRID = tuple(itertools.product((0.98, 0.99, 0.995, 1.0), (3.0, 4.0, 6.0, 8.0)))
#: Each pair runs with these filter seeds and is scored on all their passes together (one seed's
#: Monte Carlo noise moves the log score by ~0.5 between neighbouring pairs).
FILTER_SEEDS = (2027, 1)
TRACK = "shop"


def _lives(cache: str | None) -> dict:
    """{scenario: [ToolLife]}: the shop track's training lives (from the benchmark's cache)."""
    from cnc_gym.benchmarks import soh
    from cnc_gym.benchmarks.soh_tracks import TRAIN_SEED, _tools, tool_seed

    spec = next(t for t in soh.TRACKS if t.name == TRACK)
    n = soh.BenchmarkConfig().train_tools
    return {sc: list(_tools(sc, n, tool_seed(TRAIN_SEED, sc), cache, False, spec.realism)) for sc in spec.train_scenarios}


def score(discount: float | None, noise_scale: float | None, lives: dict) -> dict:
    """The log score, RMSE and coverage of ``WearPF(discount, noise_scale)`` over ``lives``
    (``None``, ``None``: the shipped EKF's, the reference)."""
    from cnc_gym.agents.baselines import EstimatorContext
    from cnc_gym.agents.ekf import WearEKF
    from cnc_gym.agents.pf import WearPF
    from cnc_gym.benchmarks.soh_tracks import track
    from cnc_gym.shop.scenarios import get_scenario

    err, std = [], []
    start = time.perf_counter()
    for sc, tools in lives.items():
        ctx = EstimatorContext.from_scenario(get_scenario(sc), TRACK)
        for life in tools:
            for seed in (FILTER_SEEDS[:1] if discount is None else FILTER_SEEDS):
                est = WearEKF() if discount is None else WearPF(seed=seed, discount=discount, noise_scale=noise_scale)
                tr = track(est, ctx, life)
                err.append(tr.vb - life.vb[1:])
                std.append(tr.soh_std * life.vb_limit)
    e, s = np.concatenate(err), np.concatenate(std)
    log_score = float(np.mean(-0.5 * (e / s) ** 2 - np.log(s) - 0.5 * np.log(2 * np.pi)))
    return {"discount": discount, "noise_scale": noise_scale, "log_score": log_score,
            "vb_rmse_um": float(np.sqrt(np.mean(e**2)) * 1e6), "coverage_90": float(np.mean(np.abs(e) <= 1.6449 * s)),
            "passes": int(e.size), "wall_s": time.perf_counter() - start}


def _score(args):
    return score(*args)


def run(cache: str | None = None, workers: int = 2) -> dict:
    lives = _lives(cache)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        rows = list(pool.map(_score, [(d, s, lives) for d, s in ((None, None),) + GRID]))
    ekf, rows = rows[0], rows[1:]
    best = max(rows, key=lambda r: r["log_score"])
    return {"grid": rows, "best": {"discount": best["discount"], "noise_scale": best["noise_scale"]},
            "ekf": {k: v for k, v in ekf.items() if k not in ("discount", "noise_scale")},
            "lives": {sc: len(t) for sc, t in lives.items()}, "track": TRACK, "machine": machine_info()}


def main(argv=None) -> None:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--cache", default=None, help="the SOH benchmark's recording cache")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=str(RESULTS_DIR))
    args = parser.parse_args(argv)
    result = run(args.cache, args.workers)
    out = write_json("pf_tuning.json", result, args.out)
    e = result["ekf"]
    print(f"the EKF (reference): log score {e['log_score']:7.3f} RMSE {e['vb_rmse_um']:5.1f} um coverage {e['coverage_90']:.2f}")
    for r in result["grid"]:
        print(f"discount {r['discount']:.3f} noise x{r['noise_scale']:.1f}: log score {r['log_score']:7.3f} "
              f"RMSE {r['vb_rmse_um']:5.1f} um coverage {r['coverage_90']:.2f}")
    print(f"best {result['best']} -> {shown(out)}")


if __name__ == "__main__":
    main()
