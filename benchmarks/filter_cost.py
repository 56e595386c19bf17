"""Cost of the shipped estimators per pass: ``reset`` once, then ``update`` + ``estimate``.

    python -m cnc_gym.benchmarks.filter_cost [--tools 3] [--scenario steel-slot] [--out DIR]

``--tools`` shop-floor lives of ``--scenario`` are recorded once with the feed-drive currents
among the channels; each estimator replays every life (the benchmark's ``track``: reset, then
update and estimate after every pass) on the layout it reads: the prior, cnc-gym 0.1's EKF,
the shipped EKF (chip state, predictive RUL), its chip-blind clock-RUL variant (``ekf_clock``,
the older belief agents' filter), the EKF with the feed-current family (on the feed layout), the clairvoyant and the particle
filter (``pf``). The
first replay of a filter's settings includes the pass models' calibration (cached after it,
per job and process: the belief variant reuses the EKF's); the figure reported is the median
per-pass time of the lives after the first, in microseconds -- the clairvoyant's includes its
calibration, which it does on every tool. Writes ``filter_cost.json`` to ``--out`` (default the results folder).
"""

from __future__ import annotations

import time

import numpy as np

from cnc_gym.agents.baselines import EstimatorContext, TaylorPrior
from cnc_gym.agents.belief import belief_filter
from cnc_gym.agents.ekf import ClairvoyantEKF, WearEKF
from cnc_gym.agents.episodes import ToolLife, record_tools
from cnc_gym.agents.pf import WearPF
from cnc_gym.agents.measurements import FEED_CHANNELS as FEED
from cnc_gym.benchmarks._io import RESULTS_DIR, machine_info, shown, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks.soh_tracks import track
from cnc_gym.machine.features import DEFAULT_LAYOUT, layout
from cnc_gym.shop.scenarios import get_scenario

FEED_CHANNELS = DEFAULT_LAYOUT.channels + FEED
#: name -> (factory, reads the feed layout)
ESTIMATORS = {
    "taylor_prior": (TaylorPrior, False),
    "ekf_v1": (WearEKF.v1, False),
    "ekf": (WearEKF, False),
    "ekf_clock": (lambda: belief_filter("clock"), False),
    "ekf_feed": (lambda: WearEKF(feed_currents=True), True),
    "clairvoyant": (ClairvoyantEKF, False),
    "pf": (WearPF, False),
}


def _default_columns(life: ToolLife) -> ToolLife:
    full = layout(FEED_CHANNELS)
    cols = [full.index(n) for n in DEFAULT_LAYOUT.names]
    return ToolLife(life.scenario, life.observations[:, cols], life.vb, life.soh, life.vb_limit,
                    life.rate_multiplier, life.draws)


def per_pass_us(make, context: EstimatorContext, lives: list) -> tuple[float, float]:
    """(first life's µs per pass, calibration included; the median of the others')."""
    times = []
    for life in lives:
        start = time.perf_counter()
        track(make(), context, life)
        times.append((time.perf_counter() - start) / life.passes * 1e6)
    return times[0], float(np.median(times[1:])) if len(times) > 1 else times[0]


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--tools", type=int, default=3, help="recorded lives (the first pays the calibration)")
    parser.add_argument("--scenario", default="steel-slot")
    parser.add_argument("--seed", type=int, default=2700)
    parser.add_argument("--out", default=str(RESULTS_DIR))
    args = parser.parse_args(argv)
    if args.tools < 2:
        parser.error(f"--tools must be at least 2 (the first life pays the calibration), got {args.tools}")
    sc = get_scenario(args.scenario)
    feed_lives = list(record_tools(args.scenario, args.tools, args.seed, num_envs=min(args.tools, 4), workers=1,
                                   realism="shop", channels=FEED_CHANNELS))
    plain_lives = [_default_columns(life) for life in feed_lives]
    contexts = {False: EstimatorContext.from_scenario(sc, "shop"),
                True: EstimatorContext.from_scenario(sc, "shop", layout(FEED_CHANNELS))}
    rows = {}
    for name, (make, feed) in ESTIMATORS.items():
        first, steady = per_pass_us(make, contexts[feed], feed_lives if feed else plain_lives)
        rows[name] = {"us_per_pass": steady, "first_life_us_per_pass": first}
        print(f"{name:14s} {steady:9.0f} us per pass (first life, calibration included: {first:9.0f})", flush=True)
    out = {"scenario": args.scenario, "realism": "shop", "tools": args.tools, "seed": args.seed,
           "passes": [life.passes for life in feed_lives], "estimators": rows, "machine": machine_info()}
    path = write_json("filter_cost.json", out, args.out)
    print(f"wrote {shown(path)}")
    return out


if __name__ == "__main__":
    main()
