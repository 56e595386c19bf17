"""Offline scoring of predictions on a release's test split (the command ``cnc-gym score``).

``score(release_dir, predictions)`` (the command ``cnc-gym score RELEASE_DIR PREDICTIONS
[--out FILE.json]``) compares predictions with ``test_labels.parquet`` of a release written by
``cnc_gym.datasets.generate`` and returns a JSON-able dict; the command prints it as a table.

Predictions are a ``.parquet`` or ``.csv`` file, a pandas or polars DataFrame, a pyarrow Table
or a dict of columns, with one row per test tool: the prediction at the tool's last observed
pass of ``test/passes.parquet`` (the pass that ``test_labels.parquet`` labels). Columns, in
the release's SI units:

    tool_id      required   the test tool (every test tool once, no other)
    vb           required   estimated flank wear VB [m] (>= 0)
    vb_std       optional   standard deviation of that estimate [m] (>= 0)
    rul_passes   optional   estimated remaining useful life [passes]
    scenario, pass          optional; when given they must equal the labels' (a check that
                            the prediction is for that tool at that pass)

Any other column, a missing or duplicated test tool, a tool that is not in the test split,
NaN or inf values and negative ``vb`` / ``vb_std`` are refused with a ``ValueError`` that names
them.

Metrics (``cnc_gym.metrics``), over the test tools of each scenario and of all scenarios:

    vb_rmse_um, vb_mae_um   VB error [um]
    soh_mae                 SOH error, SOH = 1 - VB / VB_lim (the scenario tool's VB_lim,
                            ``cnc_gym.process.wear.soh``) against the labels' SOH
    coverage90              (vb_std given) share of true VB inside vb +- 1.645 vb_std, the
                            central 90 % interval of a normal estimate
    rul_rmse_passes         (rul_passes given) RUL error [passes]
    phm08_score             (rul_passes given) the PHM08 / C-MAPSS score, a sum over tools
                            (so it grows with their number; 0 is perfect)

Every value comes with a 95 % bootstrap interval over test tools (``scipy.stats.bootstrap``,
the tools resampled with their labels; percentile method; ``n_resamples`` = 2000 resamples
from a generator seeded with ``seed`` = 0, so the same inputs give the same numbers). A group
of fewer than 2 tools has ``"interval": None``. The result::

    {"release": DIR, "test_tools": n, "columns": [...],
     "bootstrap": {"confidence_level": 0.95, "method": "percentile", "n_resamples": N, "seed": s},
     "overall":   {"tools": n, "vb_rmse_um": {"value": x, "interval": [low, high]}, ...},
     "scenarios": {name: {"tools": n_s, ...}, ...}}

The release's manifest is checked (``cnc_gym.datasets.load``) and so is the SHA-256 of its
test labels (the other files are not read for their checksums: scoring needs only the labels).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from cnc_gym import metrics
from cnc_gym._util.atomic import atomic_write_json
from cnc_gym.datasets import release

REQUIRED = ("tool_id", "vb")
OPTIONAL = ("vb_std", "rul_passes")
CHECKED = ("scenario", "pass")
SUFFIXES = (".parquet", ".csv")
#: z of a central 90 % normal interval (scipy.stats.norm.ppf(0.95) = 1.6449).
Z90 = 1.6448536269514722
CONFIDENCE = 0.95
METHOD = "percentile"
N_RESAMPLES = 2000
SEED = 0
#: result key -> the table's label
METRICS = {"vb_rmse_um": "VB RMSE [um]", "vb_mae_um": "VB MAE [um]", "soh_mae": "SOH MAE",
           "coverage90": "90 % coverage", "rul_rmse_passes": "RUL RMSE [passes]", "phm08_score": "PHM08 score"}
_SHOWN = 10  # ids named in a message before "... (n in all)"


def _ids(ids) -> str:
    ids = [int(i) for i in ids]
    text = ", ".join(str(i) for i in ids[:_SHOWN])
    return text + (f", ... ({len(ids)} in all)" if len(ids) > _SHOWN else "")


def _columns(predictions) -> dict:
    """The predictions as {name: 1-D numpy array}."""
    pa, pq = release._pyarrow()
    if isinstance(predictions, (str, Path)):
        path = Path(predictions)
        if path.suffix.lower() not in SUFFIXES:
            raise ValueError(f"{path}: predictions must be a .parquet or .csv file, not {path.suffix or 'no suffix'!r}")
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no such predictions file")
        try:
            if path.suffix.lower() == ".csv":
                import pyarrow.csv

                predictions = pyarrow.csv.read_csv(path)
            else:
                predictions = pq.read_table(path)
        except pa.ArrowException as error:
            raise ValueError(f"{path}: unreadable predictions ({error})") from None
    if isinstance(predictions, Mapping):
        columns = {str(k): np.atleast_1d(np.asarray(v)) for k, v in predictions.items()}
        lengths = {k: v.shape for k, v in columns.items()}
        if any(len(s) != 1 for s in lengths.values()) or len({s[0] for s in lengths.values()}) > 1:
            raise ValueError(f"predictions' columns must be 1-D and of one length, got shapes {lengths}")
        return columns
    if type(predictions).__module__.startswith("pandas"):
        if getattr(predictions.index, "name", None) == "tool_id":  # df.set_index("tool_id")
            predictions = predictions.reset_index()
        predictions = pa.Table.from_pandas(predictions, preserve_index=False)
    elif hasattr(predictions, "to_arrow"):  # polars
        predictions = predictions.to_arrow()
    if not isinstance(predictions, pa.Table):
        raise ValueError(f"predictions must be a .parquet/.csv path, a DataFrame, a pyarrow Table or a dict of "
                         f"columns, got {type(predictions).__name__}")
    return {name: predictions.column(name).to_numpy() for name in predictions.column_names}


def _numbers(name: str, values: np.ndarray, tool_id=None) -> np.ndarray:
    """``values`` as finite float64, or ``ValueError`` naming the column and the tools."""
    try:
        values = values.astype(np.float64) if values.dtype.kind in "iufO" else None  # O: None -> NaN
    except (TypeError, ValueError):
        values = None
    if values is None:
        raise ValueError(f"{name} must hold numbers")
    for what, bad in (("NaN", np.isnan(values)), ("inf", np.isinf(values))):
        if bad.any():
            where = f"tool_id {_ids(tool_id[bad])}" if tool_id is not None else f"row {_ids(np.flatnonzero(bad))}"
            raise ValueError(f"{name} is {what} for {where}")
    return values


def _aligned(columns: dict, labels: dict, train_ids) -> dict:
    """The predictions' columns in the labels' tool order, after every refusal."""
    missing = [c for c in REQUIRED if c not in columns]
    if missing:
        raise ValueError(f"predictions miss the column(s) {', '.join(missing)} (required: {', '.join(REQUIRED)})")
    unknown = [c for c in columns if c not in REQUIRED + OPTIONAL + CHECKED]
    if unknown:
        raise ValueError(f"unknown prediction column(s) {', '.join(map(repr, unknown))}; the columns are "
                         f"{', '.join(REQUIRED + OPTIONAL)} (and scenario, pass, checked against the labels)")
    raw = _numbers("tool_id", columns["tool_id"])
    if np.any(raw != np.round(raw)):
        raise ValueError(f"tool_id must be integers, got {raw[raw != np.round(raw)][:_SHOWN].tolist()}")
    ids = raw.astype(np.int64)
    unique, counts = np.unique(ids, return_counts=True)
    if np.any(counts > 1):
        raise ValueError(f"duplicate tool_id {_ids(unique[counts > 1])} in the predictions")
    truth = labels["tool_id"]
    strangers = np.setdiff1d(ids, truth)
    if strangers.size:
        train = np.intersect1d(strangers, train_ids)
        hint = f" (tool_id {_ids(train)} {'is a train tool' if train.size == 1 else 'are train tools'})"
        raise ValueError(f"tool_id {_ids(strangers)} {'is' if strangers.size == 1 else 'are'} not in the test split"
                         f"{hint if train.size else ''}")
    absent = np.setdiff1d(truth, ids)
    if absent.size:
        raise ValueError(f"predictions miss tool_id {_ids(absent)} of the test split ({truth.size} test tools)")
    order = np.argsort(ids)[np.searchsorted(np.sort(ids), truth)]
    out = {"tool_id": truth}
    for name in CHECKED:
        if name in columns:
            given = columns[name][order]
            expected = labels[name]
            same = given.astype(str) == expected.astype(str) if name == "scenario" else (
                _numbers(name, given, truth) == expected)
            if not np.all(same):
                raise ValueError(f"{name} of tool_id {_ids(truth[~same])} differs from the test labels' "
                                 f"({given[~same][:_SHOWN].tolist()} vs {expected[~same][:_SHOWN].tolist()})")
    for name in REQUIRED[1:] + OPTIONAL:
        if name in columns:
            out[name] = _numbers(name, columns[name][order], truth)
    for name in ("vb", "vb_std"):
        if name in out and np.any(out[name] < 0):
            raise ValueError(f"{name} is negative for tool_id {_ids(truth[out[name] < 0])} (it must be >= 0 m)")
    return out


def _rows(function):
    """``function`` (a ``cnc_gym.metrics`` metric of 1-D arrays) as a vectorized statistic:
    one call per resample, along the last axis (``scipy.stats.bootstrap``'s batches)."""
    def statistic(*samples, axis=-1):
        lead, n = samples[0].shape[:-1], samples[0].shape[-1]
        rows = [np.reshape(sample, (-1, n)) for sample in samples]
        return np.array([function(*(r[j] for r in rows)) for j in range(rows[0].shape[0])]).reshape(lead)
    return statistic


def _interval(function, data: tuple, n_resamples: int, seed: int):
    """The bootstrap interval of ``function(*data)`` over the tools (paired), or None (n < 2)."""
    from scipy.stats import bootstrap

    if data[0].size < 2:
        return None
    rng = np.random.default_rng(seed)
    key = "rng" if "rng" in inspect.signature(bootstrap).parameters else "random_state"  # scipy < 1.15
    result = bootstrap(data, _rows(function), n_resamples=n_resamples, paired=True, vectorized=True,
                       confidence_level=CONFIDENCE, method=METHOD, **{key: rng})
    low, high = result.confidence_interval
    return [float(low), float(high)]


def _group(pred: dict, labels: dict, keep: np.ndarray, n_resamples: int, seed: int) -> dict:
    vb, true = pred["vb"][keep], labels["vb"][keep]
    data = {
        "vb_rmse_um": (metrics.vb_rmse_um, (vb, true)),
        "vb_mae_um": (metrics.vb_mae_um, (vb, true)),
        "soh_mae": (metrics.soh_mae, (pred["soh"][keep], labels["soh"][keep])),
    }
    if "vb_std" in pred:
        half = Z90 * pred["vb_std"][keep]
        data["coverage90"] = (metrics.coverage, (vb - half, vb + half, true))
    if "rul_passes" in pred:
        rul = (pred["rul_passes"][keep], labels["rul_passes"][keep].astype(np.float64))
        data["rul_rmse_passes"] = (metrics.rul_rmse, rul)
        data["phm08_score"] = (metrics.phm08_score, rul)
    out = {"tools": int(keep.sum())}
    for key, (function, args) in data.items():
        out[key] = {"value": function(*args), "interval": _interval(function, args, n_resamples, seed)}
    return out


def score(release_dir, predictions, *, n_resamples: int = N_RESAMPLES, seed: int = SEED) -> dict:
    """The metrics of ``predictions`` on the test split of the release in ``release_dir``
    (module docstring); ``ValueError`` names whatever is refused."""
    from cnc_gym._util.validation import integer
    from cnc_gym.process.wear import soh

    n_resamples = integer("n_resamples", n_resamples, minimum=1)
    seed = integer("seed", seed, minimum=0)
    path = Path(release_dir)
    data = release.load(path, library="arrow", verify=False)
    if release._sha256(path / release.TEST_LABELS) != data.manifest["files"][release.TEST_LABELS].get("sha256"):
        raise release.DatasetError(f"{path / release.TEST_LABELS}: checksum mismatch (the file changed or is "
                                   f"corrupt since the release was written)")
    labels = {name: data.test_labels.column(name).to_numpy() for name in data.test_labels.column_names}
    if labels["tool_id"].size == 0:
        raise ValueError(f"{path}: the release has no test tools (generated with test_fraction=0)")
    train_ids = [i for tools in data.manifest["tools"].values() for i in tools["train_ids"]]
    pred = _aligned(_columns(predictions), labels, train_ids)
    pred["soh"] = np.empty_like(pred["vb"])
    for sc, parameters in data.manifest["scenarios"].items():  # the scenario tool's VB_lim
        here = labels["scenario"] == sc
        pred["soh"][here] = soh(pred["vb"][here], parameters["vb_limit"])
    everything = np.ones(labels["tool_id"].size, bool)
    scenarios = [sc for sc in data.manifest["spec"]["scenarios"] if np.any(labels["scenario"] == sc)]
    return {
        "release": str(path),
        "test_tools": int(labels["tool_id"].size),
        "columns": [c for c in REQUIRED + OPTIONAL if c in pred],
        "bootstrap": {"confidence_level": CONFIDENCE, "method": METHOD, "n_resamples": n_resamples, "seed": seed},
        "overall": _group(pred, labels, everything, n_resamples, seed),
        "scenarios": {sc: _group(pred, labels, labels["scenario"] == sc, n_resamples, seed) for sc in scenarios},
    }


def format_table(result: dict) -> str:
    """``score``'s result as a text table: a row per metric, a column per group."""
    groups = {"overall": result["overall"], **result["scenarios"]}
    boot = result["bootstrap"]
    head = (f"{result['release']}: {result['test_tools']} test tools; values with their "
            f"{boot['confidence_level']:.0%} bootstrap interval ({boot['n_resamples']} resamples, seed {boot['seed']})")

    def cell(entry) -> str:
        if entry is None:
            return "-"
        interval = entry["interval"]
        return f"{entry['value']:.4g}" + (f" [{interval[0]:.4g}, {interval[1]:.4g}]" if interval else "")

    rows = [["", *groups], ["tools", *(str(g["tools"]) for g in groups.values())]]
    rows += [[label, *(cell(g.get(key)) for g in groups.values())]
             for key, label in METRICS.items() if key in result["overall"]]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))).rstrip()
             for r in rows]
    return "\n".join([head, *lines])


def main(argv=None) -> dict:
    """``cnc-gym score``: see ``--help``."""
    import argparse

    parser = argparse.ArgumentParser(prog="cnc-gym score", description=__doc__.split("\n")[0])
    parser.add_argument("release", help="release directory (with manifest.json)")
    parser.add_argument("predictions", help=".parquet or .csv: tool_id, vb [m], optional vb_std [m], rul_passes")
    parser.add_argument("--out", default=None, help="also write the result to this JSON file")
    parser.add_argument("--resamples", type=int, default=N_RESAMPLES, help="bootstrap resamples")
    parser.add_argument("--seed", type=int, default=SEED, help="seed of the bootstrap's resampling")
    args = parser.parse_args(argv)
    try:
        result = score(args.release, args.predictions, n_resamples=args.resamples, seed=args.seed)
    except (ValueError, OSError) as error:
        parser.exit(2, f"cnc-gym score: error: {error}\n")
    print(format_table(result))
    if args.out is not None:
        atomic_write_json(args.out, result, allow_nan=False)
        print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
