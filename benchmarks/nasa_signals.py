"""The twin's spindle current beside NASA case 1's, pass for run (issue 25's comparison).

    python -m cnc_gym.benchmarks.nasa_signals

The data: ``smcDC`` of case 1, runs 1 and 2 (``cnc_gym.datasets.nasa_signals``): PyPHM's
in-cut window, and the spans the signal itself gives (``in_cut_statistics``: in the cut, out of
it, idle), and the lines of its spectrum where the data has them (Welch, 4-s segments; each
line's frequency is the spectrum's peak within +-15 % of the nominal one): the slow in-cut swing
(~2 Hz), the spindle revolution, the tooth passing (6 inserts) and the 60 Hz mains.

The twin: the first pass of ``CNCMill-v0`` with ``scenario="nasa-cast-iron"`` and
``acquisition="nasa"`` as a user makes it, ``shop`` and ``clean``: ``TOOLS`` drawn tools (seeds
0..TOOLS-1; median and the 10-90 % range) and the nominal tool (``randomize=False``), each
split by the data's rule. For seed 0 also the sensed current at the simulation rate
(``record_signals=True``): the revolution and tooth lines of its full engagement, and the
first-order low-pass time constant that would bring its tooth line down to the data's.

Writes ``benchmarks/results/nasa_signals.json`` and ``docs/figures/nasa_signals.png``.
"""

from __future__ import annotations

import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import cnc_gym  # noqa: F401  (registers the envs)
from cnc_gym.shop.scenarios import get_scenario
from cnc_gym.machine.acquisition import get_acquisition
from cnc_gym.benchmarks._io import FIGURES_DIR, RESULTS_DIR, machine_info, shown, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.machine.acquisition import Acquisition
from cnc_gym.datasets.nasa_signals import NASA_IDLE, NASA_SAMPLE_RATE, current_statistics, in_cut_statistics, load_nasa_runs

RESULTS = "nasa_signals.json"
FIGURE = "nasa_signals.png"
SCENARIO = "nasa-cast-iron"
TOOLS = 12
#: Nominal line frequencies [Hz]: the data's slow in-cut swing, the spindle revolution (15.16 Hz
#: at 200 m/min on the 70 mm cutter), the tooth passing (6 inserts), the US mains.
LINES = {"2 Hz": 2.1, "revolution": 15.16, "tooth": 90.95, "mains 60 Hz": 60.0}
SEARCH = 0.15  # a line's peak is searched within +-15 % of its nominal frequency
BAND_HALF_WIDTH = 1.5  # [Hz] either side of the peak
#: The issue's targets: in-cut mean within 5 % of 7.03 A, out of the cut within 10 % of 3.0 A,
#: in-cut std within a factor 1.5 of 0.21 A, time in the cut within 20 % of 17.9 s.
TARGETS = {"in_cut_mean": (7.03, 0.05), "out_of_cut_mean": (3.0, 0.10), "in_cut_s": (17.9, 0.20)}
STD_TARGET = (0.21, 1.5)


def line(x, fs: float, nominal: float) -> dict:
    """The peak of ``x``'s spectrum (mean removed; Welch, 4-s segments) within +-SEARCH of
    ``nominal`` [Hz], and the RMS [A] within +-BAND_HALF_WIDTH of it."""
    from scipy.integrate import trapezoid
    from scipy.signal import welch

    x = np.asarray(x, dtype=float)
    f, p = welch(x - x.mean(), fs=fs, nperseg=min(x.size, int(4 * fs)))
    near = (f > nominal * (1 - SEARCH)) & (f < nominal * (1 + SEARCH))
    if nominal >= fs / 2 or not near.any():
        return {"frequency": None, "rms": None}
    peak = float(f[near][np.argmax(p[near])])
    band = (f > peak - BAND_HALF_WIDTH) & (f < peak + BAND_HALF_WIDTH)
    return {"frequency": peak, "rms": float(np.sqrt(trapezoid(p[band], f[band])))}


def implied_tau(twin_rms: float, twin_frequency: float, data_rms: float) -> float | None:
    """The time constant [s] of the first-order low-pass (``Acquisition.gain``) that brings
    ``twin_rms`` at ``twin_frequency`` down to ``data_rms`` (None if the twin has less)."""
    return Acquisition.tau_for_gain(data_rms / twin_rms, twin_frequency)


def first_pass(realism: str, seed: int, randomize: bool = True, record_signals: bool = False) -> dict:
    env = gym.make("CNCMill-v0", scenario=SCENARIO, realism=realism, acquisition="nasa", randomize=randomize,
                   record_signals=record_signals)
    env.reset(seed=seed)
    return env.step(np.zeros(1, np.float32))[-1]


def twin(realism: str, tools: int) -> dict:
    """The in-cut statistics of ``tools`` drawn tools' and the nominal tool's first passes, and
    seed 0's lines before and after the acquisition."""
    rate = get_acquisition("nasa").rate
    passes = [first_pass(realism, seed, record_signals=seed == 0) for seed in range(tools)]  # seed 0 also at 5 kHz
    stats = [in_cut_statistics(p["acquired"]["current"], rate) for p in passes]
    summary = {key: {"median": float(np.median([s[key] for s in stats])),
                     "p10": float(np.percentile([s[key] for s in stats], 10)),
                     "p90": float(np.percentile([s[key] for s in stats], 90))} for key in stats[0]}
    nominal = first_pass(realism, 0, randomize=False)
    info = passes[0]
    fs = get_scenario(SCENARIO).sample_rate
    factor = get_acquisition("nasa").factor(fs)
    acquired = info["acquired"]
    cut = in_cut_statistics(acquired["current"], rate)
    a, b = cut["in_cut_start"], cut["in_cut_stop"]  # the same span at 5 kHz: samples factor * a to factor * b
    raw = {name: line(info["signals"]["current"][factor * a:factor * b], fs, LINES[name]) for name in ("revolution", "tooth")}
    onset = float(acquired["current"][a:a + int(rate)].mean())  # the first second of full engagement
    recorded = {name: line(acquired["current"][a:b], rate, f) for name, f in LINES.items()}
    return {"realism": realism, "tools": tools, "drawn": summary, "per_tool_in_cut_mean": [s["in_cut_mean"] for s in stats],
            "nominal": in_cut_statistics(nominal["acquired"]["current"], rate), "vb_after_pass_um": info["vb"] / 1e-6,
            "seed0_onset_mean": onset,
            "seed0_lines_sensed": raw, "seed0_lines_recorded": recorded, "sample_rate": fs,
            "_t": acquired["t"], "_current": acquired["current"], "_nominal": nominal["acquired"]["current"],
            "_start": cut["in_cut_start_s"]}


def targets(summary: dict) -> dict:
    """Each of issue 25's targets against the twin's medians (``summary``: key -> {"median": ...})."""
    out = {}
    for key, (value, rel) in TARGETS.items():
        got = summary[key]["median"]
        out[key] = {"target": value, "tolerance": rel, "median": got, "met": bool(abs(got / value - 1) <= rel)}
    value, factor = STD_TARGET
    got = summary["in_cut_std"]["median"]
    out["in_cut_std"] = {"target": value, "factor": factor, "median": got, "met": bool(value / factor <= got <= value * factor)}
    return out


def same_rule(data: dict, summary: dict) -> dict:
    """The twin's medians over the data's mean of both runs, each split by ``in_cut_statistics``'
    one rule (the issue's targets compare with PyPHM's window and its 3.0 A instead)."""
    return {key: summary[key]["median"] / float(np.mean([run["found"][key] for run in data.values()])) - 1.0
            for key in ("in_cut_mean", "in_cut_std", "in_cut_s", "out_of_cut_mean", "idle_mean")}


def plot(runs, twins, path: Path) -> Path:
    from cnc_gym.viz.figures import pyplot, save_figure

    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.8), sharex=True, sharey=True)
    for run in runs:
        x = run.signals["smcDC"]
        start = in_cut_statistics(x)["in_cut_start_s"]
        axes[0].plot(np.arange(x.size) / NASA_SAMPLE_RATE - start, x, lw=0.6,
                     label=f"NASA case 1 run {run.run} (smcDC, 250 Hz)")
    for t in twins:
        axes[1].plot(t["_t"] - t["_start"], t["_current"], lw=0.6,
                     label=f"twin {SCENARIO}, {t['realism']}, seed 0, pass 1 (acquisition='nasa')")
    t = twins[0]
    axes[1].plot(t["_t"] - t["_start"], t["_nominal"], lw=0.6, color="k", alpha=0.6,
                 label=f"twin, {t['realism']}, nominal tool (randomize=False)")
    value, rel = TARGETS["in_cut_mean"]
    for ax in axes:
        ax.axhspan(value * (1 - rel), value * (1 + rel), color="grey", alpha=0.2,
                   label=f"{value} A ± {100 * rel:.0f} % (run 1, in the cut)")
        ax.set_ylabel("spindle motor current [A]")
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time from the start of full engagement [s]")
    axes[0].set_title("Spindle current: NASA case 1 (cast iron, a_p 1.5 mm, 0.5 mm/rev, 200 m/min) and the twin at "
                      "its conditions, same sampling", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)  # atomic: a reader never sees half a PNG


def main(argv=None) -> int:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--out", default=str(RESULTS_DIR), help=f"folder of {RESULTS} (default {RESULTS_DIR})")
    parser.add_argument("--figure", default=str(FIGURES_DIR / FIGURE))
    parser.add_argument("--tools", type=int, default=TOOLS, help=f"drawn tools per realism (default {TOOLS})")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    runs = load_nasa_runs()
    data = {}
    for r in runs:
        x = r.signals["smcDC"]
        cut = in_cut_statistics(x)
        a, b = cut["in_cut_start"], cut["in_cut_stop"]
        data[f"run {r.run}"] = {"pyphm_window": current_statistics(x), "found": cut,
                                "onset_mean": float(x[a:a + int(NASA_SAMPLE_RATE)].mean()),
                                "lines_in_cut": {name: line(x[a:b], NASA_SAMPLE_RATE, f) for name, f in LINES.items()},
                                "mains_idle": line(x[NASA_IDLE[0]:NASA_IDLE[1]], NASA_SAMPLE_RATE, LINES["mains 60 Hz"])}
    twins = [twin(realism, args.tools) for realism in ("shop", "clean")]
    figure = plot(runs, twins, Path(args.figure))
    tooth = data["run 1"]["lines_in_cut"]["tooth"]["rms"]
    implied = {t["realism"]: implied_tau(t["seed0_lines_sensed"]["tooth"]["rms"], t["seed0_lines_sensed"]["tooth"]["frequency"],
                                         tooth) for t in twins}
    result = {"data": data, "twin": {t["realism"]: {k: v for k, v in t.items() if not k.startswith("_")} for t in twins},
              "targets": {t["realism"]: targets(t["drawn"]) for t in twins},
              "twin_over_data_same_rule": {t["realism"]: same_rule(data, t["drawn"]) for t in twins},
              "implied_first_order_tau_s_from_tooth_line": implied, "acquisition": repr(get_acquisition("nasa")),
              "figure": shown(figure), "wall_s": time.perf_counter() - started, "machine": machine_info()}
    for name, d in data.items():
        f, lines = d["found"], d["lines_in_cut"]
        print(f"NASA {name}: in the cut {f['in_cut_mean']:.2f} ± {f['in_cut_std']:.2f} A over {f['in_cut_s']:.1f} s, "
              f"out {f['out_of_cut_mean']:.2f} A, idle {f['idle_mean']:.2f} A; lines "
              + ", ".join(f"{k} {v['frequency']:.2f} Hz {v['rms']:.3f} A" for k, v in lines.items()))
    for name, t in result["twin"].items():
        d = t["drawn"]
        print(f"twin {name} ({t['tools']} tools, median [p10, p90]): " + ", ".join(
            f"{k} {d[k]['median']:.2f} [{d[k]['p10']:.2f}, {d[k]['p90']:.2f}]"
            for k in ("in_cut_mean", "in_cut_std", "in_cut_s", "out_of_cut_mean", "idle_mean"))
            + f"; nominal tool in the cut {t['nominal']['in_cut_mean']:.2f} A; recorded lines "
            + ", ".join(f"{k} {v['rms']:.3f}" for k, v in t["seed0_lines_recorded"].items() if v["rms"] is not None))
        print(f"  targets: {result['targets'][name]}")
        print(f"  twin / data - 1, both split by one rule: {result['twin_over_data_same_rule'][name]}")
    print(f"first-order tau the tooth line implies [s]: {implied}")
    path = write_json(RESULTS, result, Path(args.out))
    print(f"wrote {path} and {figure} ({result['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
