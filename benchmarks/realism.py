"""Shop-floor realism: what it costs per step, and how much it spreads tool lives.

    python -m cnc_gym.benchmarks.realism [--tools 16] [--steps 40]

1. Step cost: ``CNCMill-v0`` single-env steps (features, default settings) with
   ``realism="clean"`` and ``"shop"`` in the same run, steel-slot and nasa-cast-iron: the
   median over ``--steps`` steps after warm-up, and the ratio shop / clean (issue target
   <= 1.2).
2. Tool-life spread at the NASA conditions (``nasa-cast-iron``, ``nasa-steel``): ``--tools``
   whole lives per realism (randomized tools, seeded), the time to VB = 0.3 mm of each, and
   the statistic the NASA data's repeats are measured with: the median over pairs of
   |T_1 - T_2| / mean(T_1, T_2) (the data: 0.148 over its 7 repeated cases, docs/model.md §5),
   over consecutive pairs of tools and over all pairs; plus the coefficient of variation.

Writes ``benchmarks/results/realism.json``.
"""

from __future__ import annotations

import itertools
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import cnc_gym  # noqa: F401
from cnc_gym.agents.episodes import record_tools
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import RESULTS_DIR, machine_info, write_json

RESULTS = "realism.json"
NASA_REPEAT_SPREAD = 0.148  # docs/model.md §5: |T1 - T2| / mean over the 7 repeated NASA cases
WARM_UP_STEPS = 3


def step_cost(scenario: str, realism: str, steps: int, seed: int = 0) -> float:
    """Median wall time of one env.step [s]."""
    env = gym.make("CNCMill-v0", scenario=scenario, realism=realism)
    env.reset(seed=seed)
    action = np.zeros(1, np.float32)
    times = []
    for k in range(WARM_UP_STEPS + steps):
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(action)
        if k >= WARM_UP_STEPS:
            times.append(time.perf_counter() - t0)
        if term or trunc:
            env.reset()
    return float(np.median(times))


def pair_spread(lives: np.ndarray) -> dict:
    """The NASA repeats' statistic on simulated lives."""
    rel = lambda a, b: abs(a - b) / (0.5 * (a + b))  # noqa: E731
    consecutive = [rel(lives[2 * k], lives[2 * k + 1]) for k in range(lives.size // 2)]
    every = [rel(a, b) for a, b in itertools.combinations(lives, 2)]
    return {"median_pair_spread_consecutive": float(np.median(consecutive)),
            "median_pair_spread_all_pairs": float(np.median(every)),
            "cv": float(lives.std(ddof=1) / lives.mean()), "mean_life_s": float(lives.mean()),
            "lives_s": [float(v) for v in lives]}


def life_spread(scenario: str, realism: str, n_tools: int, seed: int) -> dict:
    tools = record_tools(scenario, n_tools, seed, num_envs=min(n_tools, 8), realism=realism)
    lives = []
    for t in tools:
        if t.vb[-1] < t.vb_limit:
            continue  # truncated at the pass budget: no time to the limit
        lives.append(float(t.observations[-1][cnc_gym.machine.features.DEFAULT_LAYOUT.index("cutting_time")]))
    return {"tools": n_tools, "reached_limit": len(lives), **pair_spread(np.array(lives))}


def main(argv=None) -> int:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--tools", type=int, default=16)
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=str(RESULTS_DIR), help=f"folder of realism.json (default {RESULTS_DIR})")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    cost = {}
    for scenario in ("steel-slot", "nasa-cast-iron"):
        clean = step_cost(scenario, "clean", args.steps, args.seed)
        shop = step_cost(scenario, "shop", args.steps, args.seed)
        cost[scenario] = {"clean_ms": 1e3 * clean, "shop_ms": 1e3 * shop, "shop_over_clean": shop / clean}
        print(f"{scenario}: step clean {1e3 * clean:.1f} ms, shop {1e3 * shop:.1f} ms, ratio {shop / clean:.2f}")
    spread = {}
    for scenario in ("nasa-cast-iron", "nasa-steel"):
        spread[scenario] = {}
        for realism in ("clean", "shop"):
            spread[scenario][realism] = life_spread(scenario, realism, args.tools, args.seed)
            s = spread[scenario][realism]
            print(f"{scenario} {realism}: {s['reached_limit']} lives, pair spread {s['median_pair_spread_consecutive']:.3f} "
                  f"(all pairs {s['median_pair_spread_all_pairs']:.3f}), cv {s['cv']:.3f}")
    result = {"step_cost": cost, "life_spread": spread, "nasa_repeat_spread": NASA_REPEAT_SPREAD,
              "target_shop_over_clean": 1.2, "wall_s": time.perf_counter() - started,
              "settings": {"tools": args.tools, "steps": args.steps, "seed": args.seed}, "machine": machine_info()}
    path = write_json(RESULTS, result, Path(args.out))
    print(f"wrote {path} ({result['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
