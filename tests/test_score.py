"""Offline scoring of a release's test split (cnc_gym.datasets.score, ``cnc-gym score``):
exact values on perfect and offset predictions, bootstrap intervals, every refusal by name,
CSV / Parquet / DataFrame inputs and the command."""

import json
import subprocess
import sys

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
pd = pytest.importorskip("pandas")
pl = pytest.importorskip("polars")

from cnc_gym import datasets  # noqa: E402
from cnc_gym.datasets import score as scoring  # noqa: E402

#: 2 lives of x20 wear at 2 kHz in each of 2 scenarios: 1 test tool per scenario (a group
#: of one tool has no interval), 2 in all.
TINY = dict(track="shop", scenarios="steel-slot,job-shop", tools=2, seed=7, wear_scale=20.0, sample_rate=2000.0)
FAST = dict(n_resamples=200)
METRIC_KEYS = ["vb_rmse_um", "vb_mae_um", "soh_mae", "coverage90", "rul_rmse_passes", "phm08_score"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("release") / "tiny"
    datasets.generate(out, **TINY)
    return out, datasets.load(out).test_labels


def _perfect(labels, **extra) -> pd.DataFrame:
    frame = pd.DataFrame({"tool_id": labels["tool_id"], "vb": labels["vb"], "vb_std": 0.0,
                          "rul_passes": labels["rul_passes"]})
    return frame.iloc[::-1].reset_index(drop=True).assign(**extra)  # another row order than the labels'


def test_perfect_predictions_score_zero_error_and_full_coverage(tiny):
    out, labels = tiny
    result = scoring.score(out, _perfect(labels), **FAST)
    assert result["test_tools"] == len(labels) == 2
    assert result["columns"] == ["tool_id", "vb", "vb_std", "rul_passes"]
    assert list(result["scenarios"]) == ["steel-slot", "job-shop"]
    for group in (result["overall"], *result["scenarios"].values()):
        assert list(group) == ["tools", *METRIC_KEYS]
        for key in ("vb_rmse_um", "vb_mae_um", "rul_rmse_passes", "phm08_score"):
            assert group[key]["value"] == 0.0
        assert group["soh_mae"]["value"] == pytest.approx(0.0, abs=1e-12)
        assert group["coverage90"]["value"] == 1.0
    assert result["overall"]["vb_rmse_um"]["interval"] == [0.0, 0.0]
    assert result["overall"]["coverage90"]["interval"] == [1.0, 1.0]
    for group in result["scenarios"].values():  # one tool: no interval
        assert group["tools"] == 1 and all(group[k]["interval"] is None for k in METRIC_KEYS)
    json.dumps(result, allow_nan=False)


def test_a_10_um_offset_scores_10_um_and_intervals_bracket_the_values(tiny):
    out, labels = tiny
    vb_limit = datasets.load(out).manifest["scenarios"]["steel-slot"]["vb_limit"]
    rul = labels["rul_passes"] + np.array([3, -2])
    predictions = {"tool_id": labels["tool_id"].to_numpy(), "vb": labels["vb"].to_numpy() + 10e-6,
                   "vb_std": np.full(2, 5e-6), "rul_passes": rul.to_numpy()}
    result = scoring.score(out, predictions, **FAST)
    overall = result["overall"]
    assert overall["vb_rmse_um"]["value"] == pytest.approx(10.0, rel=1e-9)
    assert overall["vb_mae_um"]["value"] == pytest.approx(10.0, rel=1e-9)
    assert overall["vb_rmse_um"]["interval"] == pytest.approx([10.0, 10.0], rel=1e-9)
    assert overall["soh_mae"]["value"] == pytest.approx(10e-6 / vb_limit, rel=1e-9)
    assert overall["coverage90"]["value"] == 0.0  # 1.645 x 5 um < 10 um
    assert overall["rul_rmse_passes"]["value"] == pytest.approx(np.sqrt((9 + 4) / 2))
    assert overall["phm08_score"]["value"] == pytest.approx(np.exp(0.3) - 1 + np.exp(2 / 13) - 1)
    low, high = overall["rul_rmse_passes"]["interval"]
    assert 2.0 <= low <= overall["rul_rmse_passes"]["value"] <= high <= 3.0
    wide = scoring.score(out, {**predictions, "vb_std": np.full(2, 6.1e-6)}, **FAST)  # 1.645 x 6.1 um > 10 um
    assert wide["overall"]["coverage90"]["value"] == 1.0
    assert scoring.score(out, predictions, **FAST) == result  # the same seed, the same numbers


def test_optional_columns_add_their_metrics(tiny):
    out, labels = tiny
    result = scoring.score(out, {"tool_id": labels["tool_id"], "vb": labels["vb"]}, **FAST)
    assert result["columns"] == ["tool_id", "vb"]
    assert list(result["overall"]) == ["tools", "vb_rmse_um", "vb_mae_um", "soh_mae"]
    table = scoring.format_table(result)
    assert "VB RMSE [um]" in table and "PHM08" not in table and "steel-slot" in table


def test_files_and_frames_give_the_same_result(tiny, tmp_path):
    out, labels = tiny
    frame = _perfect(labels, vb=lambda f: f["vb"] * 1.1)
    expected = scoring.score(out, frame, **FAST)
    frame.to_csv(tmp_path / "p.csv", index=False)
    frame.to_parquet(tmp_path / "p.parquet", index=False)
    assert scoring.score(out, tmp_path / "p.csv", **FAST) == expected
    assert scoring.score(out, str(tmp_path / "p.parquet"), **FAST) == expected
    assert scoring.score(out, pl.from_pandas(frame), **FAST) == expected
    assert scoring.score(out, pa.Table.from_pandas(frame), **FAST) == expected
    assert scoring.score(out, frame.set_index("tool_id"), **FAST) == expected
    with pytest.raises(ValueError, match=r"p\.txt: predictions must be a \.parquet or \.csv file, not '\.txt'"):
        scoring.score(out, tmp_path / "p.txt")
    with pytest.raises(FileNotFoundError, match="nowhere.csv"):
        scoring.score(out, tmp_path / "nowhere.csv")


def _refusals(labels):
    first, second = (int(i) for i in labels["tool_id"])
    good = _perfect(labels)
    return {
        "missing tool": (good[good.tool_id != second], rf"predictions miss tool_id {second} of the test split"),
        "duplicate": (pd.concat([good, good[good.tool_id == first]]), rf"duplicate tool_id {first}\b"),
        "unknown": (pd.concat([good, good.iloc[:1].assign(tool_id=999)]), r"tool_id 999 is not in the test split"),
        "train tool": (pd.concat([good, good.iloc[:1].assign(tool_id=1)]), r"tool_id 1 is not in the test split "
                                                                            r"\(tool_id 1 is a train tool\)"),
        "nan vb": (good.assign(vb=np.where(good.tool_id == second, np.nan, good.vb)),
                   rf"vb is NaN for tool_id {second}$"),
        "inf rul": (good.assign(rul_passes=np.where(good.tool_id == first, np.inf, 1.0)),
                    rf"rul_passes is inf for tool_id {first}$"),
        "nan tool_id": (good.assign(tool_id=[np.nan, first]), r"tool_id is NaN for row 0"),
        "fractional tool_id": (good.assign(tool_id=[first + 0.5, second]), r"tool_id must be integers"),
        "missing column": (good.drop(columns="vb"), r"predictions miss the column\(s\) vb"),
        "unknown column": (good.rename(columns={"vb_std": "vb_sd"}), r"unknown prediction column\(s\) 'vb_sd'"),
        "negative vb_std": (good.assign(vb_std=np.where(good.tool_id == first, -1e-6, 0.0)),
                            rf"vb_std is negative for tool_id {first}\b"),
        "negative vb": (good.assign(vb=-1e-6), r"vb is negative for tool_id"),
        "wrong pass": (good.assign(**{"pass": 10_000}), r"pass of tool_id .* differs from the test labels'"),
        "text vb": (good.assign(vb="worn"), r"vb must hold numbers"),
    }


REFUSALS = ["missing tool", "duplicate", "unknown", "train tool", "nan vb", "inf rul", "nan tool_id",
            "fractional tool_id", "missing column", "unknown column", "negative vb_std", "negative vb", "wrong pass",
            "text vb"]


@pytest.mark.parametrize("case", REFUSALS)
def test_bad_predictions_are_refused_by_name(tiny, case):
    out, labels = tiny
    assert list(_refusals(labels)) == REFUSALS
    predictions, message = _refusals(labels)[case]
    with pytest.raises(ValueError, match=message):
        scoring.score(out, predictions, **FAST)


def test_matching_scenario_and_pass_columns_are_accepted(tiny):
    out, labels = tiny
    frame = _perfect(labels).merge(labels[["tool_id", "scenario", "pass"]], on="tool_id")
    assert scoring.score(out, frame, **FAST)["overall"]["vb_rmse_um"]["value"] == 0.0


def test_cli_score_prints_the_table_and_writes_the_json(tiny, tmp_path, capsys):
    from cnc_gym.cli import COMMANDS, __doc__ as cli_doc, main

    out, labels = tiny
    assert COMMANDS["score"] == ("cnc_gym.datasets.score", "main") and "cnc-gym score" in cli_doc
    _perfect(labels, vb=lambda f: f["vb"] + 10e-6).to_csv(tmp_path / "pred.csv", index=False)
    report = tmp_path / "reports" / "score.json"
    assert main(["score", str(out), str(tmp_path / "pred.csv"), "--out", str(report), "--resamples", "200"]) == 0
    printed = capsys.readouterr().out
    assert "VB RMSE [um]" in printed and "90 % coverage" in printed and "job-shop" in printed and str(report) in printed
    written = json.loads(report.read_text())
    assert written == json.loads(json.dumps(scoring.score(out, tmp_path / "pred.csv", **FAST)))
    assert written["overall"]["vb_rmse_um"]["value"] == pytest.approx(10.0, rel=1e-9)
    assert not list(report.parent.glob(".tmp-*"))
    _perfect(labels).iloc[:1].to_csv(tmp_path / "short.csv", index=False)
    with pytest.raises(SystemExit) as exit_info:
        main(["score", str(out), str(tmp_path / "short.csv")])
    assert exit_info.value.code == 2 and "predictions miss tool_id" in capsys.readouterr().err


@pytest.mark.slow
def test_the_scorer_imports_no_benchmark_or_agent():
    code = ("import sys, cnc_gym.datasets.score; "
            "print([m for m in sys.modules if m.startswith(('cnc_gym.benchmarks', 'cnc_gym.agents'))])")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"
