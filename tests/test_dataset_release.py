"""Parquet releases (cnc_gym.datasets.generate / load, ``cnc-gym dataset``): schema, truth,
splits, byte-identical determinism, resume after a kill, corrupt or foreign directories, and
pandas / polars reads."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")
pd = pytest.importorskip("pandas")
pl = pytest.importorskip("polars")

from cnc_gym import datasets  # noqa: E402
from cnc_gym.datasets import release  # noqa: E402
from cnc_gym.envs import CNCMillingEnv  # noqa: E402
from cnc_gym.machine.features import layout  # noqa: E402
from cnc_gym.process.materials import get_tool  # noqa: E402
from cnc_gym.shop.scenarios import get_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: Short lives (x20 wear) at 2 kHz: a few seconds for the whole release.
SMALL = dict(track="shop", scenarios="steel-slot,job-shop", tools=3, seed=7, wear_scale=20.0, sample_rate=2000.0,
             signals=True, signal_rate=500.0)


def _files(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("release") / "small"
    manifest = datasets.generate(out, **SMALL)
    return out, manifest


@pytest.mark.slow
def test_layout_schema_units_and_manifest(small):
    out, manifest = small
    names = layout().names
    train = pq.read_table(out / "train/passes.parquet")
    expected = ["tool_id", "scenario", "pass", "job", "tool", "material", "feed_per_tooth", *names,
                "vb", "soh", "rul_passes", "rul_seconds"]
    assert train.column_names == expected
    units = {f.name: f.metadata[b"unit"].decode() for f in train.schema}
    assert units["vb"] == "m" and units["rul_seconds"] == "s" and units["torque.mean"] == "N m"
    assert units["speed.tooth_energy"] == "(rad/s)^2" and units["feed_per_tooth"] == "m"
    assert train.schema.field("torque.mean").type == pa.float32() and train.schema.field("vb").type == pa.float64()
    assert train.schema.metadata[b"cnc_gym.table"] == b"train"
    test = pq.read_table(out / "test/passes.parquet")
    assert test.column_names == expected[:-4]  # no truth in the test split
    labels = pq.read_table(out / "test_labels.parquet")
    assert labels.column_names == ["tool_id", "scenario", "pass", "vb", "soh", "rul_passes", "rul_seconds"]
    # the manifest: every file with its checksum and rows, the spec, versions and scenario parameters
    on_disk = sorted(p.relative_to(out).as_posix() for p in out.rglob("*.parquet"))
    assert sorted(manifest["files"]) == on_disk and not (out / ".partial").exists()
    assert manifest["rows"]["train/passes.parquet"] == train.num_rows
    assert manifest["files"]["test_labels.parquet"]["rows"] == labels.num_rows == 4  # round(3 x 0.5) = 2 per scenario
    assert manifest["spec"]["scenarios"] == ["steel-slot", "job-shop"] and manifest["versions"]["pyarrow"] == pa.__version__
    assert manifest["scenarios"]["steel-slot"]["vb_limit"] == get_tool("carbide-4f-d20").vb_limit
    assert manifest["scenarios"]["job-shop"]["pass_budget"] == get_scenario("job-shop").pass_budget
    assert manifest["realism"]["name"] == "shop" and manifest["columns"]["vb"]["unit"] == "m"
    assert manifest["tools"]["job-shop"] == {"train_ids": [4], "test_ids": [5, 6],
                                             "seeds": [release.DatasetSpec(**SMALL).tool_seed("job-shop", k)
                                                       for k in range(3)]}
    written = json.loads((out / "manifest.json").read_text())
    assert "generation" not in written and manifest["generation"] == {"simulated": 6, "reused": 0}


def test_rows_are_the_envs_lives_with_consistent_truth(small):
    out, _ = small
    spec = release.DatasetSpec(**SMALL)
    train = pd.read_parquet(out / "train/passes.parquet")
    names = list(layout().names)
    for (scenario, tool_id), life in train.groupby(["scenario", "tool_id"], sort=False):
        k = tool_id - 1 - spec.scenarios.index(scenario) * spec.tools
        assert k < spec.train_tools
        # the same env, seeded the same, observes exactly these features and this truth
        env = CNCMillingEnv(scenario=scenario, realism="shop", wear_scale=20.0, sample_rate=2000.0, pass_budget=20_000)
        env.reset(seed=spec.tool_seed(scenario, k))
        obs, vb, cut = [], [], []
        for _ in range(len(life)):
            o, _, terminated, _, info = env.step(np.zeros(1, np.float32))
            obs.append(o), vb.append(info["vb"]), cut.append(info["cutting_time"])
        assert terminated  # the life's last row is the pass that reaches VB_lim
        np.testing.assert_array_equal(life[names].to_numpy(), np.array(obs))
        np.testing.assert_array_equal(life["vb"].to_numpy(), vb)
        limit = get_tool(get_scenario(scenario).tool).vb_limit
        assert life["vb"].iloc[-1] >= limit > life["vb"].iloc[-2]
        np.testing.assert_allclose(life["soh"], 1 - life["vb"] / limit, rtol=0, atol=1e-15)
        assert life["pass"].tolist() == list(range(1, len(life) + 1))
        assert life["rul_passes"].tolist() == list(range(len(life) - 1, -1, -1))
        np.testing.assert_allclose(life["rul_seconds"], cut[-1] - np.array(cut), rtol=0, atol=1e-12)
        assert np.all(np.diff(life["rul_seconds"]) < 0) and life["rul_seconds"].iloc[-1] == 0
        assert (life["job"].str.startswith(scenario)).all() and (life["material"] == "C45").all()
    assert train["job"].nunique() > 1  # the job-shop mix: programmed conditions change part to part
    assert train.groupby("job")["feed_per_tooth"].nunique().max() == 1


def test_test_split_is_a_cut_life_and_labels_hold_its_truth(small):
    out, _ = small
    spec = release.DatasetSpec(**SMALL)
    test = pd.read_parquet(out / "test/passes.parquet")
    labels = pd.read_parquet(out / "test_labels.parquet")
    assert sorted(test["tool_id"].unique()) == sorted(labels["tool_id"]) == [2, 3, 5, 6]
    for _, label in labels.iterrows():
        k = label["tool_id"] - 1 - spec.scenarios.index(label["scenario"]) * spec.tools
        full = release.simulate_tool(spec, label["scenario"], k)["columns"]
        T = full["pass"].size
        rows = test[test["tool_id"] == label["tool_id"]]
        assert 1 <= label["pass"] <= T - 1 and len(rows) == label["pass"] == rows["pass"].max()
        np.testing.assert_array_equal(rows["torque.mean"].to_numpy(), full["torque.mean"][:label["pass"]])
        at = label["pass"] - 1
        assert label["vb"] == full["vb"][at] and label["rul_passes"] == T - label["pass"] > 0
        assert label["rul_seconds"] == full["rul_seconds"][at] and label["soh"] == full["soh"][at]
    # the cut is drawn per tool: not every test life is cut at the same share of its life
    assert labels["pass"].nunique() > 1


def test_signals_files_block_average_the_sensed_samples(small):
    out, manifest = small
    data = datasets.load(out)
    sig = data.signals(1)
    assert list(sig.columns) == ["pass", "t", "torque", "speed", "current"]
    schema = pq.read_schema(out / "train/signals/tool_00001.parquet")
    assert schema.field("torque").metadata[b"unit"] == b"N m" and schema.field("t").metadata[b"unit"] == b"s"
    # one pass: the env's sensed torque at 2 kHz, averaged over blocks of 4 samples (500 Hz)
    spec = release.DatasetSpec(**SMALL)
    env = CNCMillingEnv(scenario="steel-slot", realism="shop", wear_scale=20.0, sample_rate=2000.0, pass_budget=20_000,
                        record_signals=True)
    env.reset(seed=spec.tool_seed("steel-slot", 0))
    _, _, _, _, info = env.step(np.zeros(1, np.float32))
    torque = info["signals"]["torque"]
    n = torque.size // 4
    first = sig[sig["pass"] == 1]
    np.testing.assert_allclose(first["torque"], torque[:4 * n].reshape(n, 4).mean(axis=1).astype(np.float32))
    np.testing.assert_allclose(first["t"].iloc[:2], [1.5 / 2000, 5.5 / 2000])
    assert sig["pass"].max() == len(data.train[data.train["tool_id"] == 1])
    # a test tool's samples stop at its cut
    label = data.test_labels.set_index("tool_id").loc[2]
    assert data.signals(2)["pass"].max() == label["pass"]
    with pytest.raises(KeyError, match="no tool_id 99"):
        data.signals(99)


@pytest.mark.slow
def test_same_seed_gives_byte_identical_files_and_another_seed_does_not(small, tmp_path):
    out, _ = small
    again = tmp_path / "again"
    datasets.generate(again, **SMALL)
    assert _files(again) == _files(out)
    other = tmp_path / "other"
    datasets.generate(other, **{**SMALL, "seed": 8, "signals": False})
    assert (other / "train/passes.parquet").read_bytes() != (out / "train/passes.parquet").read_bytes()
    # rerunning a complete release checks it and rewrites nothing
    before = {p: p.stat().st_mtime_ns for p in again.rglob("*") if p.is_file()}
    manifest = datasets.generate(again, **SMALL)
    assert manifest["spec"] == release.DatasetSpec(**SMALL).as_dict()
    assert {p: p.stat().st_mtime_ns for p in again.rglob("*") if p.is_file()} == before


def test_pandas_and_polars_read_the_files_unchanged(small):
    out, _ = small
    for rel in ("train/passes.parquet", "test/passes.parquet", "test_labels.parquet",
                "train/signals/tool_00001.parquet"):
        arrow = pq.read_table(out / rel)
        frame = pd.read_parquet(out / rel)
        polars = pl.read_parquet(out / rel)
        assert list(frame.columns) == list(polars.columns) == arrow.column_names
        assert len(frame) == polars.height == arrow.num_rows
        for name in arrow.column_names:
            np.testing.assert_array_equal(frame[name].to_numpy(), polars[name].to_numpy())
            np.testing.assert_array_equal(frame[name].to_numpy(), arrow.column(name).to_numpy(zero_copy_only=False))
    data = datasets.load(out, library="polars")
    assert isinstance(data.train, pl.DataFrame) and data.train.height == pd.read_parquet(out / "train/passes.parquet").shape[0]
    assert isinstance(datasets.load(out, library="arrow").test_labels, pa.Table)
    with pytest.raises(ValueError, match="library must be one of"):
        datasets.load(out, library="excel")


def test_corrupt_foreign_and_conflicting_directories_get_errors_naming_the_file(small, tmp_path):
    out, _ = small
    copy = tmp_path / "copy"
    for rel, data in _files(out).items():
        (copy / rel).parent.mkdir(parents=True, exist_ok=True)
        (copy / rel).write_bytes(data)
    datasets.load(copy)
    # one flipped byte in a data file
    target = copy / "test_labels.parquet"
    raw = bytearray(target.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    target.write_bytes(bytes(raw))
    with pytest.raises(datasets.DatasetError, match="test_labels.parquet: checksum mismatch"):
        datasets.load(copy)
    target.write_bytes(bytes(raw[: len(raw) // 2]))  # half a file, hashes not checked: still named
    with pytest.raises(datasets.DatasetError, match="test_labels.parquet: not a readable Parquet file"):
        datasets.load(copy, verify=False)
    (copy / "test_labels.parquet").unlink()
    with pytest.raises(datasets.DatasetError, match="test_labels.parquet: listed in the manifest but missing"):
        datasets.load(copy)
    # a damaged or foreign manifest
    manifest = copy / "manifest.json"
    manifest.write_text("{not json")
    with pytest.raises(datasets.DatasetError, match="manifest.json: not valid JSON"):
        datasets.load(copy)
    manifest.write_text(json.dumps({"format": "something-else"}))
    with pytest.raises(datasets.DatasetError, match="manifest.json: not a cnc-gym release manifest"):
        datasets.load(copy)
    good = json.loads((out / "manifest.json").read_text())
    manifest.write_text(json.dumps({**good, "format_version": release.FORMAT_VERSION + 1}))
    with pytest.raises(datasets.DatasetError, match="format_version 2 is not readable"):
        datasets.load(copy)
    # a directory that is not a release
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(datasets.DatasetError, match=r"manifest.json: missing; .* is not a cnc-gym release"):
        datasets.load(foreign)
    with pytest.raises(datasets.DatasetError, match="not empty and not a cnc-gym release"):
        datasets.generate(foreign, **SMALL)
    with pytest.raises(datasets.DatasetError, match="no such directory"):
        datasets.load(tmp_path / "nowhere")
    # other arguments into a complete release
    with pytest.raises(datasets.DatasetError, match="already holds a different release"):
        datasets.generate(out, **{**SMALL, "tools": 4})


def test_bad_arguments_name_the_field(tmp_path):
    bad = [({"tools": 0}, "tools"), ({"test_fraction": 1.0}, "test_fraction"), ({"test_fraction": -0.1}, "test_fraction"),
           ({"scenarios": "steel-slot,mars"}, "mars"), ({"track": "lab"}, "lab"), ({"seed": -1}, "seed"),
           ({"signal_rate": 300.0}, "signal_rate"), ({"signal_rate": 4000.0}, "signal_rate"),
           ({"wear_scale": 0.0}, "wear_scale"), ({"scenarios": "job-shop,job-shop"}, "distinct"),
           ({"signals": "yes"}, "signals")]
    for change, field in bad:
        with pytest.raises((ValueError, KeyError), match=field):
            datasets.generate(tmp_path / "never", **{**SMALL, **change})
    assert not (tmp_path / "never").exists()


def test_without_pyarrow_the_error_says_how_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)
    with pytest.raises(ImportError, match=r"cnc-gym\[data\]"):
        datasets.generate(tmp_path / "x", **SMALL)


def _command(out: Path, tools: int) -> list[str]:
    return [sys.executable, "-m", "cnc_gym.datasets", "--out", str(out), "--track", "shop", "--scenarios", "steel-slot",
            "--tools", str(tools), "--seed", "3", "--wear-scale", "20", "--sample-rate", "2000", "--no-progress"]


@pytest.mark.slow
def test_a_killed_generation_resumes_without_redoing_finished_tools(tmp_path):
    reference = tmp_path / "reference"
    datasets.generate(reference, track="shop", scenarios="steel-slot", tools=8, seed=3, wear_scale=20.0,
                      sample_rate=2000.0)
    out = tmp_path / "killed"
    proc = subprocess.Popen(_command(out, 8), cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    partial = out / ".partial"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list(partial.glob("tool_*.parquet"))) >= 2:
            break
        time.sleep(0.02)
    assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read().decode()[-2000:]}"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / "manifest.json").exists()
    with pytest.raises(datasets.DatasetError, match="interrupted generation"):
        datasets.load(out)
    finished = {p.name: p.stat().st_mtime_ns for p in partial.glob("tool_*.parquet")}
    assert 2 <= len(finished) < 8
    for name in finished:  # every kept life is whole (a reader opens it)
        pq.read_metadata(partial / name)
    (partial / ".tmp-half.parquet").write_bytes(b"PAR1 half a file")  # what a kill inside a write leaves
    with pytest.raises(datasets.DatasetError, match="started with other arguments"):
        datasets.generate(out, track="shop", scenarios="steel-slot", tools=9, seed=3, wear_scale=20.0, sample_rate=2000.0)
    manifest = datasets.generate(out, track="shop", scenarios="steel-slot", tools=8, seed=3, wear_scale=20.0,
                                 sample_rate=2000.0)
    assert manifest["generation"] == {"simulated": 8 - len(finished), "reused": len(finished)}
    assert _files(out) == _files(reference)  # byte-identical to the uninterrupted run, no temporary left


def test_cli_dataset_command(tmp_path, capsys):
    from cnc_gym.cli import main

    out = tmp_path / "cli"
    assert main(["dataset", "--out", str(out), "--scenarios", "steel-slot", "--tools", "2", "--seed", "1",
                 "--wear-scale", "20", "--sample-rate", "2000", "--no-progress"]) == 0
    assert "2 lives simulated" in capsys.readouterr().out
    data = datasets.load(out)
    assert data.manifest["spec"]["tools"] == 2 and len(data.test_labels) == 1


def test_readme_snippet_plots_a_release(small, tmp_path, monkeypatch):
    """README's "Datasets" snippet, as written there, on a release at data/shop-v1."""
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    text = (ROOT / "README.md").read_text().split("## Datasets", 1)[1]
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    assert 'pd.read_parquet("data/shop-v1/train/passes.parquet")' in code
    out, _ = small
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "shop-v1").symlink_to(out)
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    from _png import assert_png_drawn

    assert_png_drawn(tmp_path / "docs" / "figures" / "dataset_vb.png")  # a real, non-blank PNG


def test_a_release_without_test_tools_has_empty_test_tables_of_the_same_schema(tmp_path):
    out = tmp_path / "train_only"
    datasets.generate(out, track="clean", scenarios="steel-slot", tools=1, seed=2, test_fraction=0.0, wear_scale=20.0,
                      sample_rate=2000.0)
    data = datasets.load(out, library="arrow")
    assert data.train.num_rows > 0 and data.test.num_rows == data.test_labels.num_rows == 0
    assert data.test.schema.names == [n for n in data.train.schema.names if n not in release.TRUTH_COLUMNS]
    assert data.test.schema.field("torque.mean").metadata[b"unit"] == b"N m"
    assert data.test_labels.schema.names == ["tool_id", "scenario", "pass", "vb", "soh", "rul_passes", "rul_seconds"]
    assert data.test.schema.metadata[b"cnc_gym.table"] == b"test"


def test_an_interrupted_generation_of_another_version_is_not_resumed(tmp_path):
    """A partial release started by another cnc-gym (other numbers per seed) is refused by
    name and version, not mixed into this version's tools."""
    import json

    import cnc_gym
    from cnc_gym.datasets import release

    out = tmp_path / "old"
    spec_kwargs = dict(track="shop", scenarios="steel-slot", tools=2, seed=3, wear_scale=20.0, sample_rate=2000.0)
    assert release._prepare(out, release.DatasetSpec(**spec_kwargs)) == "new"
    request_file = out / release.PARTIAL / release.REQUEST
    request = json.loads(request_file.read_text())
    assert request["cnc_gym"] == cnc_gym.__version__
    request["cnc_gym"] = "0.3.0"
    request_file.write_text(json.dumps(request))
    with pytest.raises(datasets.DatasetError, match=r"started by cnc-gym 0\.3\.0, this is " + cnc_gym.__version__):
        datasets.generate(out, **spec_kwargs)
