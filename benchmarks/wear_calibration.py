"""Calibrate the wear presets on NASA milling cases 1-8 and validate on cases 9-16.

    python -m cnc_gym.benchmarks.wear_calibration [--figure docs/figures/wear_nasa.png]

Steps (all from the training cases only, until the last):
1. Model selection by leave-one-condition-out cross-validation on cases 1-8: the feed/depth
   exponents of the extended Taylor law fitted per material or shared by both materials.
   The variant with the lower median CV error of the time to VB = 0.3 mm is used.
2. Fit that variant on cases 1-8 -> presets (``cnc_gym.process.wear._NASA_PRESETS``).
3. Validate: predicted vs measured time to 0.3 mm on cases 9-16 (matched to their training
   twin by (DOC, feed, material)); baselines: the training twin's measured time, and the
   repeat-to-repeat spread of the data itself.

Writes benchmarks/results/wear_calibration.json and the figure, and (``fit_report``)
benchmarks/results/wear_fit.json: VB fit RMSE per case 1-16, first release (4-parameter
shape, presets of 2026-12-12) vs now (5-parameter shape with break-in amplitude A_b) --
(a) the calibrated presets at each case's conditions, (b) each case fitted on its own.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import FIGURES_DIR, machine_info, write_json
from cnc_gym.process import wear
from cnc_gym.process.wear import fit as wear_fit
from cnc_gym.datasets import (
    NASA_CUTTING_SPEED,
    NASA_TRAIN_CASES,
    NASA_VALIDATION_CASES,
    calibrate_nasa_wear,
    load_nasa_labels,
    predicted_time_to,
)
from cnc_gym.process.wear import TaylorLaw, WearLaw, fit_wear_law

MINUTE = 60.0
MM = 1e-3
UM = 1e-6
FIGURE = FIGURES_DIR / "wear_nasa.png"

#: The first release's presets (4-parameter shape, A_b = 0; calibrated 2026-12-12 with
#: GAIN_MAX = 20 for g_b and no shape prior), kept to report "before" numbers.
FIRST_RELEASE_PRESETS = {
    "cast_iron": dict(
        shape=(20.0, 3.13564e-05, 0.729286, 1.26099),  # g_b, s_b, g_a, m
        taylor=(2234.79, 200.0 / 60.0, 5.89256e-05, 1.06066e-03, 0.0839201, 0.162597),
    ),
    "steel": dict(
        shape=(1.80392, 3.0e-04, 0.0646738, 4.0),
        taylor=(522.116, 200.0 / 60.0, 6.61417e-05, 9.44941e-04, 0.0839201, 0.162597),
    ),
}


def first_release_presets() -> dict[str, WearLaw]:
    out = {}
    for name, p in FIRST_RELEASE_PRESETS.items():
        life, v, f, ap, a, b = p["taylor"]
        taylor = TaylorLaw(life, v, f, ap, n=wear.DEFAULT_SPEED_EXPONENT, feed_exponent=a, depth_exponent=b)
        out[name] = WearLaw(taylor, wear.DEFAULT_VB_LIMIT, *p["shape"])
    return out


def _first_release_fit(t, vb):
    """One series fitted as in the first release: A_b = 0, g_b <= 20, its 3 starts, no prior."""
    saved = wear_fit.BREAK_IN_GAIN_MAX, wear_fit.FIT_STARTS  # the globals the fit looks up
    wear_fit.BREAK_IN_GAIN_MAX, wear_fit.FIT_STARTS = wear_fit.GAIN_MAX, wear_fit.FIT_STARTS[:3]
    try:
        return fit_wear_law(t, vb, fit_break_in_amplitude=False)
    finally:
        wear_fit.BREAK_IN_GAIN_MAX, wear_fit.FIT_STARTS = saved


def _rmse_um(model, vb) -> float:
    return float(np.sqrt(np.mean((np.asarray(model) - vb) ** 2)) / UM)


def fit_report(labels, laws_after, laws_before=None) -> dict:
    """Per case 1-16: VB RMSE [um] of the presets (before/after) and of a per-case fit.

    The per-case fit (time in minutes) needs one point more than free parameters: 6 for the
    4-parameter shape, 7 with A_b; shorter series are reported as None.
    """
    laws_before = first_release_presets() if laws_before is None else laws_before
    rows = {}
    for case in labels.cases:
        t, vb = labels.measured(case)
        material = labels.condition(case)[2]
        k = labels.row(case)
        cond = (NASA_CUTTING_SPEED, float(labels.feed_per_tooth_m[k]), float(labels.doc_m[k]))
        row = {
            "material": material,
            "points": int(t.size),
            "split": "train" if case in NASA_TRAIN_CASES else "validation",
            "preset_rmse_um_before": _rmse_um(laws_before[material].vb(t, *cond), vb),
            "preset_rmse_um_after": _rmse_um(laws_after[material].vb(t, *cond), vb),
            "own_fit_rmse_um_before": None,
            "own_fit_rmse_um_after": None,
        }
        tm = t / MINUTE
        if t.size >= 6 and vb.max() > 0:
            row["own_fit_rmse_um_before"] = _rmse_um(_first_release_fit(tm, vb).vb(tm), vb)
        if t.size >= 7 and vb.max() > 0:
            fit = fit_wear_law(tm, vb)
            row["own_fit_rmse_um_after"] = _rmse_um(fit.vb(tm), vb)
            row["own_fit_after"] = {k: v for k, v in fit.to_dict().items() if k != "taylor"}
        rows[case] = row

    def med(key, split=None):
        vals = [r[key] for r in rows.values() if r[key] is not None and (split is None or r["split"] == split)]
        return float(np.median(vals)) if vals else None

    summary = {
        key: {"median_all": med(key), "median_train": med(key, "train"), "median_validation": med(key, "validation")}
        for key in ("preset_rmse_um_before", "preset_rmse_um_after", "own_fit_rmse_um_before", "own_fit_rmse_um_after")
    }
    return {"cases": rows, "summary": summary}


def print_fit_report(rep: dict) -> None:
    fmt = lambda v: "-" if v is None else f"{v:.1f}"  # noqa: E731
    print("\nVB RMSE [um] per case: presets (cases 1-8 calibration) and each case fitted on its own")
    print(f"{'case':>4} {'n':>3} {'preset before':>13} {'preset after':>12} {'own fit before':>14} {'own fit after':>13}")
    for c, r in rep["cases"].items():
        print(f"{c:>4} {r['points']:>3} {fmt(r['preset_rmse_um_before']):>13} {fmt(r['preset_rmse_um_after']):>12} "
              f"{fmt(r['own_fit_rmse_um_before']):>14} {fmt(r['own_fit_rmse_um_after']):>13}")
    for key, v in rep["summary"].items():
        print(f"  median {key}: all {fmt(v['median_all'])}, train {fmt(v['median_train'])}, "
              f"validation {fmt(v['median_validation'])}")


def rel_err(pred: float, meas: float) -> float:
    return abs(pred - meas) / meas


def cross_validate(labels, share_exponents: bool) -> dict:
    """Leave one training condition out, refit, predict its time to 0.3 mm."""
    out = {}
    for case in NASA_TRAIN_CASES:
        meas = labels.time_to(case)
        if meas is None:
            continue  # case 6: never measured past VB = 0
        rest = [c for c in NASA_TRAIN_CASES if c != case]
        laws = calibrate_nasa_wear(labels, rest, share_exponents=share_exponents)
        pred = predicted_time_to(laws[labels.condition(case)[2]], labels, case)
        out[case] = {"measured_min": meas / MINUTE, "predicted_min": pred / MINUTE, "rel_error": rel_err(pred, meas)}
    return {"cases": out, "median_rel_error": float(np.median([v["rel_error"] for v in out.values()]))}


def validate(labels, laws) -> dict:
    rows = {}
    for case in NASA_VALIDATION_CASES:
        material = labels.condition(case)[2]
        twin = labels.twin(case)
        meas = labels.time_to(case)
        pred = predicted_time_to(laws[material], labels, case)
        twin_t = labels.time_to(twin)
        rows[case] = {
            "material": material,
            "twin": twin,
            "measured_min": meas / MINUTE,
            "predicted_min": pred / MINUTE,
            "rel_error": rel_err(pred, meas),
            "twin_measured_min": None if twin_t is None else twin_t / MINUTE,
            "twin_rel_error": None if twin_t is None else rel_err(twin_t, meas),
            # symmetric repeat spread |T1 - T2| / mean(T1, T2) of the pair
            "repeat_spread": None if twin_t is None else abs(twin_t - meas) / (0.5 * (twin_t + meas)),
        }
    with_twin = [c for c in rows if rows[c]["twin_rel_error"] is not None]
    return {
        "cases": rows,
        "median_rel_error_all": float(np.median([rows[c]["rel_error"] for c in rows])),
        "median_rel_error_with_twin": float(np.median([rows[c]["rel_error"] for c in with_twin])),
        "median_twin_rel_error": float(np.median([rows[c]["twin_rel_error"] for c in with_twin])),
        "median_repeat_spread": float(np.median([rows[c]["repeat_spread"] for c in with_twin])),
        "cases_with_twin": with_twin,
    }


def train_fit(labels, laws) -> dict:
    rows = {}
    for case in NASA_TRAIN_CASES:
        meas = labels.time_to(case)
        pred = predicted_time_to(laws[labels.condition(case)[2]], labels, case)
        t, vb = labels.measured(case)
        model = laws[labels.condition(case)[2]].vb(t, *_conditions(labels, case))
        rows[case] = {
            "measured_min": None if meas is None else meas / MINUTE,
            "predicted_min": pred / MINUTE,
            "rel_error": None if meas is None else rel_err(pred, meas),
            "vb_rms_mm": float(np.sqrt(np.mean((model - vb) ** 2)) / MM),
        }
    return rows


def _conditions(labels, case):
    from cnc_gym.datasets import NASA_CUTTING_SPEED

    k = labels.row(case)
    return NASA_CUTTING_SPEED, float(labels.feed_per_tooth_m[k]), float(labels.doc_m[k])


def plot(labels, laws, path: Path) -> Path:
    from cnc_gym.viz.figures import pyplot, save_figure

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(13, 7.0))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, material, title in zip(axes, ("cast_iron", "steel"), ("cast iron", "steel J45")):
        train = [c for c in NASA_TRAIN_CASES if labels.condition(c)[2] == material]
        t_end = max(labels.measured(c)[0].max() for c in labels.cases if labels.condition(c)[2] == material)
        for j, case in enumerate(train):
            color = colors[j % len(colors)]
            twin = labels.twin(case)
            doc, feed, _ = labels.condition(case)
            tt = np.linspace(0.0, t_end, 400)
            ax.plot(tt / MINUTE, laws[material].vb(tt, *_conditions(labels, case)) / MM, color=color,
                    label=f"model DOC {doc / MM:g} mm, f {feed / MM:g} mm/rev")
            for c, marker, fill in ((case, "o", color), (twin, "s", "none")):
                t, vb = labels.measured(c)
                kind = "train" if c in NASA_TRAIN_CASES else "validation"
                ax.plot(t / MINUTE, vb / MM, marker, color=color, markerfacecolor=fill, linestyle="none",
                        label=f"case {c} ({kind})")
        ax.axhline(laws[material].vb_limit / MM, color="k", linestyle=":", linewidth=1)
        ax.text(0.5, laws[material].vb_limit / MM + 0.02, "VB = 0.3 mm (ISO 3685)", fontsize=8)
        ax.set_title(f"{title}: filled = cases 1-8 (fitted), open = cases 9-16 (validation)", fontsize=9)
        ax.set_xlabel("cutting time [min]")
        ax.set_ylabel("flank wear VB [mm]")
        ax.set_ylim(0, min(1.6, ax.get_ylim()[1]))
        ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.12))
    fig.suptitle("Calibrated wear law (cases 1-8) over NASA milling VB measurements, 200 m/min, KC710")
    return save_figure(fig, path)


def main(argv=None) -> int:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--figure", type=Path, default=FIGURE)
    args = parser.parse_args(argv)
    labels = load_nasa_labels()
    start = time.perf_counter()
    cv = {name: cross_validate(labels, share) for name, share in (("per_material", False), ("shared", True))}
    choice = min(cv, key=lambda k: cv[k]["median_rel_error"])
    print("leave-one-condition-out CV on cases 1-8 (median rel. error of time to 0.3 mm):")
    for name, res in cv.items():
        print(f"  exponents {name:12s}: {res['median_rel_error']:.3f}  "
              + " ".join(f"c{c}:{v['rel_error']:.2f}" for c, v in res["cases"].items()))
    print(f"  -> {choice}")
    laws = calibrate_nasa_wear(labels, share_exponents=(choice == "shared"))
    alt = calibrate_nasa_wear(labels, share_exponents=(choice != "shared"))
    elapsed = time.perf_counter() - start
    val = validate(labels, laws)
    val_alt = validate(labels, alt)
    train = train_fit(labels, laws)

    print("\ncalibrated presets (SI):")
    for m, law in laws.items():
        print(f"  {m}: {law.to_dict()}")
    print("\ntraining cases: time to 0.3 mm [min]")
    print(f"{'case':>4} {'measured':>9} {'model':>7} {'rel.err':>8} {'VB rms mm':>9}")
    for c, r in train.items():
        meas = "-" if r["measured_min"] is None else f"{r['measured_min']:.1f}"
        err = "-" if r["rel_error"] is None else f"{r['rel_error']:.3f}"
        print(f"{c:>4} {meas:>9} {r['predicted_min']:>7.1f} {err:>8} {r['vb_rms_mm']:>9.3f}")
    print("\nvalidation cases 9-16: time to 0.3 mm [min]")
    print(f"{'case':>4} {'twin':>4} {'material':>9} {'measured':>9} {'model':>7} {'rel.err':>8} {'twin':>6} {'twin err':>8}")
    for c, r in val["cases"].items():
        tw = "-" if r["twin_measured_min"] is None else f"{r['twin_measured_min']:.1f}"
        te = "-" if r["twin_rel_error"] is None else f"{r['twin_rel_error']:.3f}"
        print(f"{c:>4} {r['twin']:>4} {r['material']:>9} {r['measured_min']:>9.1f} {r['predicted_min']:>7.1f} "
              f"{r['rel_error']:>8.3f} {tw:>6} {te:>8}")
    print(f"\nmedian rel. error, model, all 8 validation cases:        {val['median_rel_error_all']:.3f}")
    print(f"median rel. error, model, the 7 cases with a twin:       {val['median_rel_error_with_twin']:.3f}")
    print(f"median rel. error, 'predict by training twin' (7 cases): {val['median_twin_rel_error']:.3f}")
    print(f"median repeat spread |T1-T2|/mean (7 pairs):             {val['median_repeat_spread']:.3f}")
    print(f"(other exponent variant, for reference: all {val_alt['median_rel_error_all']:.3f}, "
          f"with twin {val_alt['median_rel_error_with_twin']:.3f})")
    fig = plot(labels, laws, args.figure)
    print(f"figure: {fig}")
    payload = {
        "machine": machine_info(),
        "calibration_seconds": elapsed,
        "cross_validation": cv,
        "chosen_exponents": choice,
        "presets": {m: law.to_dict() for m, law in laws.items()},
        "train": train,
        "validation": val,
        "validation_other_variant": {"exponents": "per_material" if choice == "shared" else "shared", **val_alt},
    }
    print(f"results: {write_json('wear_calibration.json', payload)}")
    before = first_release_presets()
    rep = fit_report(labels, laws, before)
    rep["validation_median_rel_error_before"] = validate(labels, before)["median_rel_error_all"]
    rep["validation_median_rel_error_after"] = val["median_rel_error_all"]
    rep["machine"] = machine_info()
    print_fit_report(rep)
    print(f"validation median rel. error of time to 0.3 mm (cases 9-16): before "
          f"{rep['validation_median_rel_error_before']:.3f}, after {rep['validation_median_rel_error_after']:.3f}")
    print(f"results: {write_json('wear_fit.json', rep)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
