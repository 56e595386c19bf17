"""What measured wear curves say about the three stages, and what the NASA calibration can hold.

    python -m cnc_gym.benchmarks.wear_stages

Issue 24's evidence, recorded in ``benchmarks/results/wear_stages.json`` (docs/model.md §5,
"The stages of the curves"). Stage ratios are :func:`cnc_gym.process.wear.stage_slopes`' (break-in =
first 5 % of the life to 0.3 mm, steady = 40-60 %, end = last 15 %).

1. The NASA curves themselves (a fresh tool at t = 0, VB = 0 put in front where the first
   reading is later) and each case's own smooth fit (``fit_wear_law`` on its readings, cases
   with >= 7 readings that reach 0.3 mm).
2. The NASA calibration (cases 1-8, 9-16 held out) under variants: today's (weak shape prior),
   no prior, no prior with a per-series life (the shape freed of the condition model), and a
   profile over the accelerated exponent m held at 1-6 -- stage ratios of the fitted laws, VB
   RMSE over the training readings, median relative error of the time to 0.3 mm on 9-16.
3. The PHM Society 2010 data challenge's milling curves (c1, c4, c6: 6 mm ball-nose carbide,
   HRC 52 stainless; the largest of the three flutes' wear at nine cuts, PHM_2010 below),
   fitted by the family (shared shape, own life, VB scaled so each curve's last value is
   0.3 mm), and what holding that shape on steel does to the NASA fit.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cnc_gym.process import wear
from cnc_gym.benchmarks._io import RESULTS_DIR, machine_info, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks.wear_shape import law_stages
from cnc_gym.datasets import load_nasa_labels
from cnc_gym.datasets.nasa import NASA_TRAIN_CASES, NASA_VALIDATION_CASES, nasa_wear_series, predicted_time_to

RESULTS = "wear_stages.json"
MM = 1e-3
#: PHM Society 2010 data challenge (milling; Röders RFM760, 6 mm 3-flute ball-nose tungsten
#: carbide, HRC 52 stainless, 10,400 rpm, a_p 0.2 mm, a_e 0.125 mm): the largest flute wear
#: [µm] after the given cuts, read from the challenge's c1/c4/c6 wear tables as a public copy
#: holds them (repository Zhouzheng-Bingo/RcnnPytorch, files c{1,4,6}_wear.csv; the tables
#: are smooth, monotone curves with flat stretches -- interpolated between sparser
#: measurements -- so only stage averages are read from them).
PHM_2010_CUTS = (1, 25, 50, 100, 150, 200, 250, 300, 315)
PHM_2010 = {"c1": (48.9, 87.2, 89.8, 94.6, 101.2, 123.8, 136.9, 166.0, 172.7),
            "c4": (31.4, 65.3, 71.5, 92.3, 97.7, 98.3, 130.4, 193.9, 210.9),
            "c6": (62.8, 87.0, 100.5, 116.0, 120.5, 135.8, 186.0, 232.3, 234.7)}
LIMIT = wear.DEFAULT_VB_LIMIT


def _ratios(law: wear.WearLaw) -> dict:
    s = law_stages(law)
    return {"break_in_ratio": s["break_in_ratio"], "end_ratio": s["end_ratio"]}


def _fresh(t, vb):
    """The curve from the fresh tool: (0, 0) in front when its first reading is later."""
    if t[0] > 0:
        return np.concatenate([[0.0], t]), np.concatenate([[0.0], vb])
    return t, vb


def _shape(law: wear.WearLaw) -> dict:
    return {"g_b": law.break_in_gain, "s_b_um": law.break_in_scale / 1e-6, "A_b_um": law.break_in_amplitude / 1e-6,
            "g_a": law.accel_gain, "m": law.accel_exponent}


def nasa_curves(labels) -> dict:
    out = {}
    for case in labels.cases:
        t_read, vb_read = labels.measured(case)
        t, vb = _fresh(t_read, vb_read)
        if vb.max() < LIMIT:
            continue
        s = wear.stage_slopes(t, vb, LIMIT)
        first_worn = t_read[np.argmax(vb_read > 0)]  # the first reading of a worn edge
        row = {"material": labels.condition(case)[2], "readings": int(t_read.size), "life_s": s["life"],
               "first_worn_reading_life_share": float(first_worn / s["life"]),
               "measured": {k: s[k] for k in ("break_in_ratio", "end_ratio")}}
        if t_read.size >= 7:
            law = wear.fit_wear_law(t_read / 60.0, vb_read)
            row["own_fit"] = {**_ratios(law), **_shape(law),
                              "rmse_um": float(np.sqrt(np.mean((law.vb(t_read / 60.0) - vb_read) ** 2)) / 1e-6)}
        out[str(case)] = row
    return out


def _evaluate(laws, labels, groups) -> dict:
    out = {}
    for material, law in laws.items():
        res = np.concatenate([law.vb(s.time, s.cutting_speed, s.feed_per_tooth, s.depth_of_cut) - s.vb
                              for s in groups[material]])
        out[material] = {**_ratios(law), **_shape(law), "rmse_um": float(np.sqrt(np.mean(res**2)) / 1e-6)}
    errors = [abs(predicted_time_to(laws[labels.condition(c)[2]], labels, c) - labels.time_to(c)) / labels.time_to(c)
              for c in NASA_VALIDATION_CASES]
    out["validation_median_rel_error"] = float(np.median(errors))
    return out


def _fit(groups, **kwargs):
    return wear._fit(groups, vb_limit=LIMIT, speed_exponent=wear.DEFAULT_SPEED_EXPONENT, fit_shape=True,
                     fit_exponents=True, share_exponents=True, **kwargs)


def calibration_variants(labels) -> dict:
    groups = nasa_wear_series(labels, NASA_TRAIN_CASES)
    out = {"prior_0.1 (today)": _evaluate(_fit(groups, prior_weight=wear.SHAPE_PRIOR_WEIGHT), labels, groups),
           "no prior": _evaluate(_fit(groups, prior_weight=0.0), labels, groups)}
    # the shape per material on each series' own life (no condition model in the way)
    own = {}
    for material, series in groups.items():
        per = {s.label: [s] for s in series}
        laws = wear._fit(per, vb_limit=LIMIT, speed_exponent=wear.DEFAULT_SPEED_EXPONENT, fit_shape=True,
                         fit_exponents=False, share_exponents=True, shared_shape=wear._SHAPE_NAMES)
        law = next(iter(laws.values()))
        own[material] = {**_ratios(law), **_shape(law)}
    out["no prior, own life per series"] = own
    profile = {}
    for m in (1.0, 2.0, 3.0, 4.0, 6.0):
        held = {material: {"accel_exponent": m} for material in groups}
        profile[f"m={m:g}"] = _evaluate(_fit(groups, prior_weight=0.0, held_shape=held), labels, groups)
    out["profile over m (no prior)"] = profile
    return out


def phm_2010(labels) -> dict:
    t = np.array((0,) + PHM_2010_CUTS, dtype=float)
    series, measured = {}, {}
    for name, values in PHM_2010.items():
        vb = np.array((0.0,) + values) * 1e-6
        s = wear.stage_slopes(t, vb, vb[-1])
        measured[name] = {"break_in_ratio": s["break_in_ratio"], "end_ratio": s["end_ratio"], "final_um": values[-1]}
        series[name] = [wear.WearSeries(t, vb * (LIMIT / vb[-1]), 1.0, 1e-3, 1e-3, label=name)]
    laws = wear._fit(series, vb_limit=LIMIT, speed_exponent=wear.DEFAULT_SPEED_EXPONENT, fit_shape=True,
                     fit_exponents=False, share_exponents=True, shared_shape=wear._SHAPE_NAMES)
    shape = next(iter(laws.values()))
    rmse = {n: float(np.sqrt(np.mean((laws[n].vb(s[0].time) - s[0].vb) ** 2)) / 1e-6) for n, s in series.items()}
    groups = nasa_wear_series(labels, NASA_TRAIN_CASES)
    held = {"steel": {k: getattr(shape, k) for k in wear._SHAPE_NAMES}}
    return {"measured": measured, "shared_fit": {**_ratios(shape), **_shape(shape), "rmse_um_scaled": rmse},
            "nasa_with_steel_shape_held": _evaluate(_fit(groups, prior_weight=wear.SHAPE_PRIOR_WEIGHT, held_shape=held),
                                                   labels, groups)}


def main(argv=None) -> int:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--out", default=str(RESULTS_DIR), help=f"folder of {RESULTS} (default {RESULTS_DIR})")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    labels = load_nasa_labels()
    result = {"nasa_curves": nasa_curves(labels), "calibration_variants": calibration_variants(labels),
              "phm_2010": phm_2010(labels), "machine": machine_info()}
    result["wall_s"] = time.perf_counter() - started
    for case, row in result["nasa_curves"].items():
        fit = row.get("own_fit")
        print(f"NASA case {case} ({row['material']}): measured {row['measured']['break_in_ratio']:.2f} / "
              f"{row['measured']['end_ratio']:.2f}" + (f", own fit {fit['break_in_ratio']:.2f} / {fit['end_ratio']:.2f}"
                                                      if fit else ""))
    for name, v in result["calibration_variants"].items():
        print(name, {k: (round(x["break_in_ratio"], 2), round(x["end_ratio"], 2)) for k, x in v.items()
                     if isinstance(x, dict) and "end_ratio" in x}, v.get("validation_median_rel_error"))
    print("PHM 2010", result["phm_2010"]["measured"], result["phm_2010"]["shared_fit"])
    print("NASA with the PHM shape on steel", result["phm_2010"]["nasa_with_steel_shape_held"])
    path = write_json(RESULTS, result, Path(args.out))
    print(f"wrote {path} ({result['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
