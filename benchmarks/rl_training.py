"""A longer RL training run: learning curves and final scores of the PPO baselines.

    python -m benchmarks.rl_training [--timesteps 200000] [--cache DIR]

PPO for SOH estimation and PPO for maintenance (``agents.rl``), trained on the SOH
benchmark's training tools (``benchmarks.soh``: 8 recorded lives each of steel-slot and
nasa-cast-iron) replayed, seed 0; evaluated on the benchmark's seed-0
test tools of the same scenarios (held-out tools). Results -> benchmarks/results/rl_training.json
(learning curves: timesteps vs mean episode reward; final scores) and the figure
docs/figures/rl_learning_curves.png.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from agents import rl
from agents.baselines import EstimatorContext
from agents.episodes import ToolSet
from benchmarks import soh
from benchmarks._io import machine_info, write_json
from cnc_gym._atomic import atomic_write
from cnc_gym.scenarios import get_scenario

FIGURE = Path(__file__).resolve().parents[1] / "docs" / "figures" / "rl_learning_curves.png"
EVAL_SHIFT_SEEDS = 4


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--timesteps", type=int, default=200_000)
    parser.add_argument("--cache", default=None)
    args = parser.parse_args(argv)
    config = soh.BenchmarkConfig()
    start = time.perf_counter()
    train_by = {sc: soh._tools(sc, config.train_tools, soh.tool_seed(soh.TRAIN_SEED, sc), args.cache, True) for sc in soh.TRAIN_SCENARIOS}
    train = ToolSet([t for ts in train_by.values() for t in ts])
    tests = {sc: soh._tools(sc, config.test_tools, soh.tool_seed(soh.TEST_SEED, sc, 0), args.cache, True) for sc in soh.TRAIN_SCENARIOS}
    out: dict = {"timesteps": args.timesteps, "machine": machine_info()}
    t0 = time.perf_counter()
    agent = rl.train(train, task="estimation", algo="ppo", total_timesteps=args.timesteps, seed=0, progress=True)
    out["estimation"] = {"train_time_s": time.perf_counter() - t0, "learning_curve": agent.learning_curve, "test": {}}
    for sc, tools in tests.items():
        ctx = EstimatorContext.from_scenario(get_scenario(sc))
        rows = [soh.tool_metrics(soh.track(agent, ctx, t), t) for t in tools]
        out["estimation"]["test"][sc] = {k: float(np.mean([r[k] for r in rows])) for k in ("vb_rmse_um", "soh_mae")}
        prior = [soh.tool_metrics(soh.track(soh.TaylorPrior(), ctx, t), t)["vb_rmse_um"] for t in tools]
        out["estimation"]["test"][sc]["taylor_prior_vb_rmse_um"] = float(np.mean(prior))
    t0 = time.perf_counter()
    maint = rl.train(train, task="maintenance", algo="ppo", total_timesteps=args.timesteps, seed=0, progress=True)
    out["maintenance"] = {"train_time_s": time.perf_counter() - t0, "learning_curve": maint.learning_curve, "test": {}}
    for sc, tools in tests.items():
        seeds = [soh.TEST_SEED + j for j in range(EVAL_SHIFT_SEEDS)]
        oracle = [soh.run_shift(tools, soh.oracle_decider(), s, config.shift_passes) for s in seeds]
        ppo = [soh.run_shift(tools, soh.rl_decider(maint), s, config.shift_passes) for s in seeds]
        out["maintenance"]["test"][sc] = {"ppo": soh.shift_summary(ppo, oracle), "oracle": soh.shift_summary(oracle, oracle)}
    out["wall_time_s"] = time.perf_counter() - start
    write_json("rl_training.json", out)
    figure(out)
    print({k: out[k]["test"] for k in ("estimation", "maintenance")})
    return out


def figure(out: dict, path: Path = FIGURE) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, task, ylabel in zip(axes, ("estimation", "maintenance"),
                                ("mean episode reward (sum of -|SOH error|)", "mean shift return")):
        curve = np.array(out[task]["learning_curve"], dtype=float)
        if curve.size:
            ax.plot(curve[:, 0], curve[:, 1], lw=1)
        ax.set(title=f"PPO, {task} (replayed training tools)", xlabel="timesteps", ylabel=ylabel)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=110))
    plt.close(fig)
    return path


if __name__ == "__main__":
    main()
