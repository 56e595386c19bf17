"""The shape of the hidden truth: break-in, steady wear and the end-of-life knee per scenario.

    python -m cnc_gym.benchmarks.wear_shape [--tools 20] [--realism shop] [--scenarios a,b]

For every scenario (default: all registered), ``--tools`` fresh tools (randomized, seeded:
the native vector env's sub-env i is seeded ``seed + i``) cut until their VB reaches VB_lim;
each tool's VB over its cutting time (the reset reading, the tool's initial wear, first) is
split by :func:`cnc_gym.process.wear.stage_slopes`: the mean rate over the first 5 % of the life
(break-in), over 40-60 % (steady) and over the last 15 % (end). Recorded per scenario: the
median break-in / steady and end / steady ratios with 95 % bootstrap intervals of the
median, the share of tools whose end rate exceeds the steady rate, and the same ratios of the
scenario's nominal wear law (no draws, fresh edge). Issue 24's targets: median break-in
ratio >= 1.5, median end ratio >= 1.3, >= 80 % of tools accelerating at the end.

Writes ``benchmarks/results/wear_shape.json`` and ``docs/figures/wear_shape.png`` (the drawn
and nominal curves per scenario over the life fraction, beside the NASA cases).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cnc_gym.agents.episodes import record_tools
from cnc_gym.benchmarks._io import FIGURES_DIR, RESULTS_DIR, machine_info, shown, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.machine.features import DEFAULT_LAYOUT
from cnc_gym.shop.scenarios import SCENARIOS, get_scenario
from cnc_gym.process.wear import first_crossing_time, stage_slopes

RESULTS = "wear_shape.json"
FIGURE = "wear_shape.png"
#: Issue 24's targets (medians over the tools of a scenario; share of tools with end > steady).
TARGETS = {"break_in_ratio": 1.5, "end_ratio": 1.3, "accelerating_share": 0.8}
BOOTSTRAP = 2000


def median_interval(values, rng: np.random.Generator, level: float = 0.95) -> list[float]:
    """Percentile-bootstrap interval of the median of ``values``."""
    values = np.asarray(values, dtype=float)
    medians = np.median(rng.choice(values, size=(BOOTSTRAP, values.size), replace=True), axis=1)
    tail = 0.5 * (1.0 - level)
    return [float(np.quantile(medians, tail)), float(np.quantile(medians, 1.0 - tail))]


def law_stages(law) -> dict:
    """:func:`stage_slopes` of a wear law's fresh-edge curve at constant conditions (the shape
    does not depend on the conditions, which only scale the time), sampled to 1.05 lives."""
    t = np.linspace(0.0, 1.05, 2101) * float(law.tool_life())
    return stage_slopes(t, law.vb(t), law.vb_limit)


def nominal_stages(scenario: str) -> dict:
    """The stage ratios of the scenario's nominal wear law."""
    return law_stages(get_scenario(scenario).wear_law())


def tool_curves(scenario: str, tools: int, seed: int, realism: str) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(cutting time [s], VB [m], VB_lim) of each tool's whole life (lives cut short by the
    pass budget are dropped: they have no life to split)."""
    k_time = DEFAULT_LAYOUT.index("cutting_time")
    lives = record_tools(scenario, tools, seed, num_envs=tools, realism=realism)
    out = []
    for life in lives:
        if life.vb[-1] < life.vb_limit:
            continue
        out.append((life.observations[:, k_time].astype(float), np.asarray(life.vb, float), life.vb_limit))
    return out


def scenario_report(scenario: str, tools: int, seed: int, realism: str) -> tuple[dict, list]:
    curves = tool_curves(scenario, tools, seed, realism)
    stages = [stage_slopes(t, vb, limit) for t, vb, limit in curves]
    rng = np.random.default_rng(seed)
    b = np.array([s["break_in_ratio"] for s in stages])
    e = np.array([s["end_ratio"] for s in stages])
    report = {
        "tools": tools, "reached_limit": len(stages),
        "break_in_ratio_median": float(np.median(b)), "break_in_ratio_ci95": median_interval(b, rng),
        "end_ratio_median": float(np.median(e)), "end_ratio_ci95": median_interval(e, rng),
        "accelerating_share": float(np.mean(e > 1.0)),
        "break_in_ratio": [float(v) for v in b], "end_ratio": [float(v) for v in e],
        "life_s": [float(s["life"]) for s in stages],
        "nominal": {k: nominal_stages(scenario)[k] for k in ("break_in_ratio", "end_ratio")},
    }
    report["meets"] = {
        "break_in_ratio": report["break_in_ratio_median"] >= TARGETS["break_in_ratio"],
        "end_ratio": report["end_ratio_median"] >= TARGETS["end_ratio"],
        "accelerating_share": report["accelerating_share"] >= TARGETS["accelerating_share"],
    }
    return report, curves


def plot(curves: dict, reports: dict, path: Path) -> Path:
    """Per scenario: every tool's VB over its life fraction (thin), the nominal law (thick);
    last panel: the NASA cases over theirs (time to 0.3 mm = 1)."""
    from cnc_gym.viz.figures import pyplot, save_figure

    plt = pyplot()

    from cnc_gym.datasets import load_nasa_labels

    names = list(curves)
    cols = 4
    rows = int(np.ceil((len(names) + 1) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        for t, vb, limit in curves[name]:
            life = first_crossing_time(t, vb, limit) - t[0]  # every kept life reaches the limit
            ax.plot((t - t[0]) / life, 1e3 * vb, lw=0.6, alpha=0.5, color="tab:blue")
        law = get_scenario(name).wear_law()
        life = float(law.tool_life())
        frac = np.linspace(0.0, 1.0, 400)
        ax.plot(frac, 1e3 * law.vb(frac * life), lw=2.2, color="k", label="nominal law")
        r = reports[name]
        ax.set_title(f"{name}: break-in {r['break_in_ratio_median']:.2f}x, end {r['end_ratio_median']:.2f}x", fontsize=9)
        ax.axhline(1e3 * law.vb_limit, ls=":", color="grey")
        for x in (0.05, 0.4, 0.6, 0.85):
            ax.axvline(x, lw=0.5, color="grey", alpha=0.5)
        ax.set_xlim(0, 1.02)
        ax.set_ylim(0, 1e3 * law.vb_limit * 1.1)
        ax.set_xlabel("life fraction (time to VB_lim = 1)")
        ax.set_ylabel("VB [mm]")
        ax.legend(fontsize=7, loc="upper left")
    ax = axes.flat[len(names)]
    try:
        labels = load_nasa_labels()
        for case in labels.cases:
            t, vb = labels.measured(case)
            t03 = labels.time_to(case)
            if t03 is None:
                continue
            material = labels.condition(case)[2]
            ax.plot(t / t03, vb * 1e3, marker="o", ms=2.5, lw=0.8,
                    color="tab:red" if material == "steel" else "tab:green", alpha=0.8)
        ax.plot([], [], color="tab:red", label="NASA steel")
        ax.plot([], [], color="tab:green", label="NASA cast iron")
        ax.set_title("NASA cases 1-16 (time to 0.3 mm = 1)", fontsize=9)
        ax.axhline(0.3, ls=":", color="grey")
        ax.set_xlim(0, 1.6)
        ax.set_ylim(0, 0.6)
        ax.set_xlabel("time / time to 0.3 mm")
        ax.set_ylabel("VB [mm]")
        ax.legend(fontsize=7, loc="upper left")
    except FileNotFoundError:
        ax.set_title("NASA labels not found (CNC_GYM_DATA)", fontsize=9)
    for extra in list(axes.flat)[len(names) + 1:]:
        extra.axis("off")
    fig.tight_layout()
    return save_figure(fig, path)  # atomic: a reader never sees half a PNG


def main(argv=None) -> int:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--tools", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--realism", default="shop")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS), help="comma-separated (default: all)")
    parser.add_argument("--out", default=str(RESULTS_DIR), help=f"folder of {RESULTS} (default {RESULTS_DIR})")
    parser.add_argument("--figure", default=str(FIGURES_DIR / FIGURE))
    args = parser.parse_args(argv)
    started = time.perf_counter()
    reports, curves = {}, {}
    for name in [s for s in args.scenarios.split(",") if s]:
        t0 = time.perf_counter()
        reports[name], curves[name] = scenario_report(name, args.tools, args.seed, args.realism)
        r = reports[name]
        print(f"{name}: {r['reached_limit']}/{r['tools']} lives; break-in {r['break_in_ratio_median']:.2f} "
              f"{r['break_in_ratio_ci95']}, end {r['end_ratio_median']:.2f} {r['end_ratio_ci95']}, "
              f"accelerating {r['accelerating_share']:.2f}; nominal {r['nominal']['break_in_ratio']:.2f} / "
              f"{r['nominal']['end_ratio']:.2f} ({time.perf_counter() - t0:.0f} s)")
    figure = plot(curves, reports, Path(args.figure))
    result = {"scenarios": reports, "targets": TARGETS, "realism": args.realism,
              "all_met": all(all(r["meets"].values()) for r in reports.values()),
              "wall_s": time.perf_counter() - started, "figure": shown(figure),
              "settings": {"tools": args.tools, "seed": args.seed}, "machine": machine_info()}
    path = write_json(RESULTS, result, Path(args.out))
    print(f"wrote {path} and {figure} ({result['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
