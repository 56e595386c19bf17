"""C-MAPSS-style dataset releases of simulated tool lives, in Parquet.

``generate(out, track="shop", scenarios=("steel-slot",), tools=100, seed=0)`` (the command
``cnc-gym dataset``) simulates whole tool lives on ``CNCMill-v0`` and writes::

    DIR/manifest.json            format, package versions, realism, scenario parameters,
                                 seeds, row counts, SHA-256 and size of every file below
    DIR/train/passes.parquet     whole lives, one row per pass, with the truth
    DIR/test/passes.parquet      lives cut at a random pass, no truth columns
    DIR/test_labels.parquet      the test truth at each test tool's last pass
    DIR/train/signals/tool_00001.parquet   (signals=True) the sensed samples of every pass,
    DIR/test/signals/tool_00051.parquet     the test tools' up to their cut

A row of ``passes.parquet`` is one part cut by one tool: ``tool_id`` (1-based, unique in the
release), ``scenario``, ``pass`` (1 = the tool's first part), the part's programmed
conditions (``job``, ``tool``, ``material``, ``feed_per_tooth`` and the features'
``spindle_speed``, ``feed``, ``depth``, ``radial_depth``, ``material_id``, ``path_id``),
every feature of ``cnc_gym.machine.features`` under its name (``torque.mean``, ...; float32, as the
env observes it), and the truth: ``vb`` [m] (the most worn flute's flank wear after the pass),
``soh`` = 1 - vb / VB_lim, ``rul_passes`` (passes left until the pass that reaches VB_lim:
0 on the last row) and ``rul_seconds`` (engaged cutting time left until then [s]). Each
field's unit is in the Parquet schema (field metadata ``unit``) and in the manifest. A life
ends at the pass whose wear reaches the tool's VB_lim, as C-MAPSS's run-to-failure units.

The split is per scenario: of its ``tools`` lives the first ``round(tools * (1 -
test_fraction))`` are ``train`` and the others ``test``; a test life is cut at a pass drawn
uniformly in 1 .. T - 1 (T its last pass), and ``test_labels.parquet`` holds ``tool_id``,
``scenario``, ``pass`` (the cut), ``vb``, ``soh``, ``rul_passes``, ``rul_seconds`` there.
A signals file has the columns ``pass``, ``t`` (s since the pass began) and one float32
column per sensed channel (``torque`` N m, ``speed`` rad/s, ``current`` A), block-averaged to
``signal_rate``.

Every tool life is a function of ``(seed, scenario, its index)`` only, so the same arguments
give byte-identical files whichever backend simulates them and in whichever order. Every
file is written atomically; finished lives are kept in ``DIR/.partial`` until the release is
complete, so an interrupted generation, rerun with the same arguments, simulates only the
lives not yet written. ``manifest.json`` is written last: a directory without one is not a
release. ``load(DIR)`` checks the manifest (format version, checksums) and returns the tables.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
import warnings
import zlib
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from pathlib import Path

import numpy as np

from cnc_gym._util.atomic import TEMP_PREFIX, atomic_write, atomic_write_json
from cnc_gym._util.validation import finite_scalar, flag, positive_int

FORMAT = "cnc-gym-dataset"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
PARTIAL = ".partial"
REQUEST = "request.json"
TRAIN_PASSES = "train/passes.parquet"
TEST_PASSES = "test/passes.parquet"
TEST_LABELS = "test_labels.parquet"
SIGNALS_DIR = "signals"
#: A tool life longer than this many passes is an error (every shipped scenario wears out in
#: a few hundred); the scenarios' own pass budgets do not cut a release's lives.
MAX_LIFE_PASSES = 20_000
DEFAULT_TEST_FRACTION = 0.5
#: Parquet writer settings: fixed, so the same tables give the same bytes.
PARQUET_OPTIONS = {"compression": "zstd", "compression_level": 3, "row_group_size": 1 << 20,
                   "write_statistics": True, "use_dictionary": True}
DATA_INSTALL_HINT = 'pip install "cnc-gym[data]"  (or: pip install pyarrow)'

#: Columns before the features, and their units.
KEY_COLUMNS = {"tool_id": "-", "scenario": "-", "pass": "-"}
CONDITION_COLUMNS = {"job": "-", "tool": "-", "material": "-", "feed_per_tooth": "m"}
TRUTH_COLUMNS = {"vb": "m", "soh": "-", "rul_passes": "passes", "rul_seconds": "s"}
SIGNAL_COLUMNS = {"pass": "-", "t": "s"}
DESCRIPTIONS = {
    "tool_id": "tool (1-based, unique in the release); a life's rows share it",
    "scenario": "cnc-gym scenario of the tool's life",
    "pass": "part number in the tool's life (1 = its first part)",
    "job": "the job of this part (the scenario's name, or scenario:job for a job mix)",
    "tool": "catalogue id of the end mill (cnc_gym.process.materials)",
    "material": "workpiece material (cnc_gym.process.materials)",
    "feed_per_tooth": "programmed feed per tooth",
    "vb": "flank wear of the most worn flute after the pass (truth)",
    "soh": "1 - vb / VB_lim (truth)",
    "rul_passes": "passes left until the pass that reaches VB_lim (truth; 0 on a life's last pass)",
    "rul_seconds": "engaged cutting time left until the pass that reaches VB_lim (truth)",
}


class DatasetError(ValueError):
    """A directory that is not a valid cnc-gym release (the message names the file)."""


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ImportError(f"cnc-gym datasets need pyarrow, which is not installed: {DATA_INSTALL_HINT}") from None
    return pa, pq


# --------------------------------------------------------------------------- the request

@dataclass(frozen=True)
class DatasetSpec:
    """What a release holds; equal specs give byte-identical releases.

    track : realism of the lives (``cnc_gym.effects.realism``: "shop" or "clean")
    scenarios : scenario names (``cnc_gym.shop.scenarios``)
    tools : tool lives per scenario
    seed : base seed (tool k of scenario s is seeded from (seed, s, k))
    test_fraction : share of each scenario's tools in the test split (0 <= it < 1)
    signals : also write the per-pass sensed samples
    signal_rate : rate of the written samples [Hz] (None: the simulation's); the simulation's
        rate divided by an integer
    sample_rate : simulation rate [Hz] (None: the scenario's, 5 kHz)
    wear_scale : multiplies every wear rate (shorter lives for quick experiments; 1 = nominal)
    """

    track: str = "shop"
    scenarios: tuple = ("steel-slot",)
    tools: int = 100
    seed: int = 0
    test_fraction: float = DEFAULT_TEST_FRACTION
    signals: bool = False
    signal_rate: float | None = None
    sample_rate: float | None = None
    wear_scale: float = 1.0

    def __post_init__(self) -> None:
        from cnc_gym.effects.realism import get_realism
        from cnc_gym.shop.scenarios import get_scenario

        if isinstance(self.scenarios, str):
            object.__setattr__(self, "scenarios", tuple(s.strip() for s in self.scenarios.split(",") if s.strip()))
        if not isinstance(self.scenarios, (tuple, list)) or not self.scenarios:
            raise ValueError(f"scenarios must name one or more scenarios, got {self.scenarios!r}")
        object.__setattr__(self, "scenarios", tuple(self.scenarios))
        if len(set(self.scenarios)) != len(self.scenarios):
            raise ValueError(f"scenarios must be distinct, got {list(self.scenarios)}")
        for name in self.scenarios:
            get_scenario(name)
        if not isinstance(self.track, str):
            raise ValueError(f"track must be a realism name ('shop' or 'clean'), got {self.track!r}")
        get_realism(self.track)
        object.__setattr__(self, "tools", positive_int("tools", self.tools))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        fraction = finite_scalar("test_fraction", self.test_fraction, nonnegative=True)
        if fraction >= 1.0:
            raise ValueError(f"test_fraction must be in [0, 1), got {self.test_fraction!r}")
        object.__setattr__(self, "test_fraction", fraction)
        flag("signals", self.signals)
        object.__setattr__(self, "wear_scale", finite_scalar("wear_scale", self.wear_scale, positive=True))
        for name in ("signal_rate", "sample_rate"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))
        for sc in self.scenarios:
            self.decimation(sc)  # checks signal_rate against every scenario's rate

    def simulation_rate(self, scenario: str) -> float:
        from cnc_gym.shop.scenarios import get_scenario

        return self.sample_rate if self.sample_rate is not None else get_scenario(scenario).sample_rate

    def decimation(self, scenario: str) -> int:
        """Samples of the simulation per written signal sample."""
        rate = self.simulation_rate(scenario)
        if self.signal_rate is None:
            return 1
        m = rate / self.signal_rate
        if self.signal_rate > rate or abs(m - round(m)) > 1e-9:
            raise ValueError(f"signal_rate must be the simulation rate ({rate:g} Hz) divided by an integer, "
                             f"got {self.signal_rate!r}")
        return int(round(m))

    @property
    def train_tools(self) -> int:
        """Train lives per scenario (the first ones); the rest are test lives."""
        return self.tools - int(round(self.tools * self.test_fraction))

    def tool_id(self, scenario: str, k: int) -> int:
        return self.scenarios.index(scenario) * self.tools + k + 1

    def tool_seed(self, scenario: str, k: int) -> int:
        """The env seed of tool ``k`` of ``scenario``: a function of (seed, scenario, k) only."""
        return int(np.random.SeedSequence([self.seed, zlib.crc32(scenario.encode()), k]).generate_state(1)[0])

    def test_cut(self, scenario: str, k: int, last_pass: int) -> int:
        """The pass at which test tool ``k``'s life is cut: uniform in 1 .. T - 1 (1 if T = 1)."""
        if last_pass < 2:
            return 1
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, zlib.crc32(scenario.encode()), k, 1]))
        return int(rng.integers(1, last_pass))

    def pieces(self) -> list[tuple[str, int]]:
        """Every (scenario, k) of the release, in tool_id order."""
        return [(sc, k) for sc in self.scenarios for k in range(self.tools)]

    def as_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v) for f in fields(self)}


# --------------------------------------------------------------------------- one tool life

def simulate_tool(spec: DatasetSpec, scenario: str, k: int) -> dict:
    """Tool ``k`` of ``scenario``'s whole life: {"columns": {name: array}, "signals": {name:
    array} or None, "last_pass": T}. Runs ``CNCMill-v0``'s env (one machine), seeded
    ``spec.tool_seed(scenario, k)``, until the pass whose wear reaches VB_lim."""
    from cnc_gym.envs import CNCMillingEnv

    env = CNCMillingEnv(scenario=scenario, realism=spec.track, pass_budget=MAX_LIFE_PASSES, wear_scale=spec.wear_scale,
                        sample_rate=spec.sample_rate, record_signals=spec.signals)
    env.reset(seed=spec.tool_seed(scenario, k))
    layout = env.feature_layout
    action = np.zeros(1, np.float32)
    obs, infos = [], []
    while True:
        o, _, terminated, truncated, info = env.step(action)
        obs.append(o)
        infos.append(info)
        if terminated:
            break
        if truncated:
            raise RuntimeError(f"tool {k} of {scenario!r} did not reach VB_lim within {MAX_LIFE_PASSES} passes")
    T = len(obs)
    features = np.stack(obs).astype(np.float32)
    cut_time = np.array([i["cutting_time"] for i in infos])
    parts = [i["scenario"] for i in infos]
    columns = {
        "tool_id": np.full(T, spec.tool_id(scenario, k), np.int32),
        "scenario": [scenario] * T,
        "pass": np.arange(1, T + 1, dtype=np.int32),
        "job": [p["name"] for p in parts],
        "tool": [p["tool"] for p in parts],
        "material": [p["material"] for p in parts],
        "feed_per_tooth": np.array([p["feed_per_tooth"] for p in parts]),
    }
    columns.update({name: features[:, j] for j, name in enumerate(layout.names)})
    columns["vb"] = np.array([i["vb"] for i in infos])
    columns["soh"] = np.array([i["soh"] for i in infos])
    columns["rul_passes"] = (T - columns["pass"]).astype(np.int32)
    columns["rul_seconds"] = cut_time[-1] - cut_time
    signals = None
    if spec.signals:
        signals = _signal_columns(infos, env._core.channels, spec.decimation(scenario),
                                  spec.simulation_rate(scenario))
    return {"columns": columns, "signals": signals, "last_pass": T}


def _signal_columns(infos: list[dict], channels: tuple, m: int, rate: float) -> dict:
    """The sensed samples of every pass, block means of ``m`` samples (a partial last block
    dropped), with the pass number and the block's mid time since the pass began."""
    out = {"pass": [], "t": [], **{c: [] for c in channels}}
    for p, info in enumerate(infos, start=1):
        sig = info["signals"]
        n = sig[channels[0]].size // m
        out["pass"].append(np.full(n, p, np.int32))
        out["t"].append((np.arange(n) * m + (m - 1) / 2.0) / rate)
        for c in channels:
            out[c].append(sig[c][:n * m].reshape(n, m).mean(axis=1).astype(np.float32))
    return {name: np.concatenate(v) for name, v in out.items()}


def _units(layout) -> dict:
    units = dict(KEY_COLUMNS)
    units.update(CONDITION_COLUMNS)
    units.update(dict(zip(layout.names, layout.units)))
    units.update(TRUTH_COLUMNS)
    return units


def _signal_units(channels: tuple) -> dict:
    from cnc_gym.machine.sensors import CHANNELS

    return {**SIGNAL_COLUMNS, **{c: CHANNELS[c].unit for c in channels}}


# --------------------------------------------------------------------------- Parquet

def _table(columns: dict, units: dict, kind: str):
    """An Arrow table of ``columns`` with each field's unit (and description) in its metadata."""
    pa, _ = _pyarrow()
    arrays, schema = [], []
    for name, values in columns.items():
        arr = pa.array(values) if isinstance(values, list) else pa.array(np.asarray(values))
        meta = {"unit": units[name]}
        if name in DESCRIPTIONS:
            meta["description"] = DESCRIPTIONS[name]
        schema.append(pa.field(name, arr.type, metadata=meta))
        arrays.append(arr)
    meta = {"cnc_gym.format": FORMAT, "cnc_gym.format_version": str(FORMAT_VERSION), "cnc_gym.table": kind}
    return pa.Table.from_arrays(arrays, schema=pa.schema(schema, metadata=meta))


def _write_table(path: Path, table) -> Path:
    _, pq = _pyarrow()

    def write(handle):
        buffer = io.BytesIO()
        pq.write_table(table, buffer, **PARQUET_OPTIONS)
        handle.write(buffer.getvalue())

    return atomic_write(path, write, check=lambda tmp: pq.read_metadata(tmp))


def _read_table(path: Path):
    pa, pq = _pyarrow()
    try:
        return pq.read_table(path)
    except (pa.ArrowException, OSError) as error:
        raise DatasetError(f"{path}: not a readable Parquet file ({error})") from None


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _jsonable(value):
    if is_dataclass(value):
        return _jsonable(asdict(value))
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


# --------------------------------------------------------------------------- generation

def _tool_name(tool_id: int) -> str:
    return f"tool_{tool_id:05d}.parquet"


def _clean_temporaries(root: Path) -> None:
    """Remove the temporary files a killed writer left (``atomic_write``'s ``.tmp-`` files)."""
    for path in root.rglob(TEMP_PREFIX + "*"):
        if path.is_file():
            path.unlink()


def _prepare(out: Path, spec: DatasetSpec) -> str:
    """Check ``out``: "complete" (this release is there), "resume" or "new"; ``DatasetError``
    for a directory that holds something else."""
    import cnc_gym

    # the package version too: a generation interrupted under another cnc-gym (other
    # physics, other numbers per seed) is not resumed into this one
    request = {"format": FORMAT, "format_version": FORMAT_VERSION, "spec": spec.as_dict(), "cnc_gym": cnc_gym.__version__}
    if (out / MANIFEST).exists():
        manifest = _read_manifest(out)
        if manifest.get("spec") != spec.as_dict():
            raise DatasetError(f"{out / MANIFEST}: {out} already holds a different release "
                               f"({manifest.get('spec')}); choose another output directory")
        return "complete"
    partial = out / PARTIAL
    if partial.exists():
        try:
            previous = json.loads((partial / REQUEST).read_text())
        except (OSError, ValueError) as error:
            raise DatasetError(f"{partial / REQUEST}: unreadable request of an interrupted generation ({error}); "
                               f"remove {partial} to start over") from None
        if previous.get("cnc_gym") != request["cnc_gym"] and {**previous, "cnc_gym": None} == {**request, "cnc_gym": None}:
            raise DatasetError(f"{partial / REQUEST}: the interrupted generation in {out} was started by cnc-gym "
                               f"{previous.get('cnc_gym')}, this is {request['cnc_gym']} (other numbers per seed); "
                               f"remove {partial} to start over, or finish it with that version")
        if previous != request:
            raise DatasetError(f"{partial / REQUEST}: the interrupted generation in {out} was started with other "
                               f"arguments ({previous.get('spec')}); rerun with those or choose another directory")
        return "resume"
    if out.exists() and any(out.iterdir()):
        raise DatasetError(f"{out}: not empty and not a cnc-gym release (no {MANIFEST} or {PARTIAL}); "
                           f"choose an empty or new output directory")
    atomic_write_json(partial / REQUEST, request, allow_nan=False)
    return "new"


def generate(out, track: str = "shop", scenarios=("steel-slot",), tools: int = 100, seed: int = 0, *,
             test_fraction: float = DEFAULT_TEST_FRACTION, signals: bool = False, signal_rate: float | None = None,
             sample_rate: float | None = None, wear_scale: float = 1.0, backend: str = "local",
             address: str | None = None, workers: int | None = None, progress: bool = False) -> dict:
    """Write the release of these arguments into directory ``out`` (module docstring) and
    return its manifest. ``backend``/``address``/``workers``: where the lives are simulated
    (``cnc_gym._util.backends``; the files do not depend on it). A rerun after an interruption
    simulates only the missing lives; a rerun of a complete release only checks it."""
    from cnc_gym._util.backends import get_backend

    _pyarrow()
    spec = DatasetSpec(track=track, scenarios=scenarios, tools=tools, seed=seed, test_fraction=test_fraction,
                       signals=signals, signal_rate=signal_rate, sample_rate=sample_rate, wear_scale=wear_scale)
    out = Path(out)
    state = _prepare(out, spec)
    if state == "complete":
        return load(out).manifest
    partial = out / PARTIAL
    _clean_temporaries(out)
    todo = [(sc, k) for sc, k in spec.pieces() if not (partial / _tool_name(spec.tool_id(sc, k))).exists()]
    done_before = len(spec.pieces()) - len(todo)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(spec.pieces()), initial=done_before, desc="tool lives", unit="tool")
    with get_backend(backend, address, workers) as runner:
        for i, life in runner.map_unordered(simulate_tool, [(spec, sc, k) for sc, k in todo]):
            _keep_life(out, spec, *todo[i], life)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    manifest = _assemble(out, spec, simulated=len(todo), reused=done_before)
    return manifest


def _keep_life(out: Path, spec: DatasetSpec, scenario: str, k: int, life: dict) -> None:
    """A finished life: its signals in their final place, then its rows in ``.partial`` (the
    mark that the life is done)."""
    from cnc_gym.machine.features import layout as feature_layout
    from cnc_gym.machine.sensors import DEFAULT_CHANNELS

    tool_id = spec.tool_id(scenario, k)
    if life["signals"] is not None:
        signals = life["signals"]
        split = "train" if k < spec.train_tools else "test"
        if split == "test":
            keep = signals["pass"] <= spec.test_cut(scenario, k, life["last_pass"])
            signals = {name: v[keep] for name, v in signals.items()}
        channels = tuple(c for c in signals if c not in SIGNAL_COLUMNS)
        _write_table(out / split / SIGNALS_DIR / _tool_name(tool_id),
                     _table(signals, _signal_units(channels), "signals"))
    _write_table(out / PARTIAL / _tool_name(tool_id),
                 _table(life["columns"], _units(feature_layout(DEFAULT_CHANNELS)), "life"))


def _assemble(out: Path, spec: DatasetSpec, simulated: int, reused: int) -> dict:
    """The split tables and the manifest from the lives in ``.partial``; then ``.partial`` goes."""
    import cnc_gym
    from cnc_gym.machine.features import layout as feature_layout
    from cnc_gym.process.materials import get_tool
    from cnc_gym.effects.realism import get_realism
    from cnc_gym.shop.scenarios import get_scenario
    from cnc_gym.machine.sensors import DEFAULT_CHANNELS

    pa, pq = _pyarrow()
    layout = feature_layout(DEFAULT_CHANNELS)
    units = _units(layout)
    truth = list(TRUTH_COLUMNS)
    label_columns = ["tool_id", "scenario", "pass"] + truth
    splits = {TRAIN_PASSES: [], TEST_PASSES: [], TEST_LABELS: []}
    for sc, k in spec.pieces():
        life = _read_table(out / PARTIAL / _tool_name(spec.tool_id(sc, k)))
        if k < spec.train_tools:
            splits[TRAIN_PASSES].append(life)
            continue
        cut = spec.test_cut(sc, k, life.num_rows)
        head = life.slice(0, cut)
        splits[TEST_PASSES].append(head.drop_columns(truth))
        splits[TEST_LABELS].append(head.slice(cut - 1, 1).select(label_columns))
    none = life.slice(0, 0)  # a split with no tools (test_fraction 0): the same schema, no rows
    empty = {TRAIN_PASSES: none, TEST_PASSES: none.drop_columns(truth), TEST_LABELS: none.select(label_columns)}
    kinds = {TRAIN_PASSES: "train", TEST_PASSES: "test", TEST_LABELS: "test_labels"}
    rows = {}
    for name, parts in splits.items():
        table = pa.concat_tables(parts) if parts else empty[name]
        table = table.replace_schema_metadata({**table.schema.metadata, b"cnc_gym.table": kinds[name].encode()})
        _write_table(out / name, table)
        rows[name] = table.num_rows
    files = {}
    for path in sorted(p for p in out.rglob("*.parquet") if PARTIAL not in p.relative_to(out).parts):
        rel = path.relative_to(out).as_posix()
        meta = pq.read_metadata(path)
        files[rel] = {"sha256": _sha256(path), "bytes": path.stat().st_size, "rows": meta.num_rows}
    realism = get_realism(spec.track)
    manifest = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "versions": _versions(cnc_gym.__version__),
        "spec": spec.as_dict(),
        "realism": {k: v for k, v in _jsonable(realism).items() if k != "extra" or v},
        "scenarios": {sc: {**_jsonable(get_scenario(sc)), "vb_limit": get_tool(get_scenario(sc).tool).vb_limit,
                           "simulation_rate": spec.simulation_rate(sc)} for sc in spec.scenarios},
        "tools": {sc: {"train_ids": [spec.tool_id(sc, k) for k in range(spec.train_tools)],
                       "test_ids": [spec.tool_id(sc, k) for k in range(spec.train_tools, spec.tools)],
                       "seeds": [spec.tool_seed(sc, k) for k in range(spec.tools)]} for sc in spec.scenarios},
        "columns": {name: {"unit": u, **({"description": DESCRIPTIONS[name]} if name in DESCRIPTIONS else {})}
                    for name, u in units.items()},
        "rows": rows,
        "files": files,
    }
    atomic_write_json(out / MANIFEST, manifest, allow_nan=False)
    shutil.rmtree(out / PARTIAL)
    manifest = dict(manifest)
    manifest["generation"] = {"simulated": simulated, "reused": reused}  # not written: it varies with interruptions
    return manifest


def _versions(package: str) -> dict:
    import numba
    import pyarrow

    return {"cnc_gym": package, "numpy": np.__version__, "numba": numba.__version__, "pyarrow": pyarrow.__version__}


# --------------------------------------------------------------------------- loading

@dataclass
class Dataset:
    """A loaded release: ``train``, ``test`` and ``test_labels`` tables (pandas DataFrames, or
    polars / pyarrow per ``library``) and its ``manifest``; ``signals(tool_id)`` reads one
    tool's samples."""

    path: Path
    manifest: dict
    train: object
    test: object
    test_labels: object
    library: str = "pandas"
    _tables: dict = field(default_factory=dict, repr=False)

    def signals(self, tool_id: int):
        """The sensed samples of tool ``tool_id`` (``signals=True`` releases)."""
        if not self.manifest["spec"]["signals"]:
            raise DatasetError(f"{self.path / MANIFEST}: this release has no signals (generated with signals=False)")
        for split in ("train", "test"):
            rel = f"{split}/{SIGNALS_DIR}/{_tool_name(int(tool_id))}"
            if rel in self.manifest["files"]:
                return _convert(_read_table(self.path / rel), self.library)
        raise KeyError(f"no tool_id {tool_id!r} in {self.path}")


LIBRARIES = ("pandas", "polars", "arrow")


def _convert(table, library: str):
    if library == "arrow":
        return table
    if library == "pandas":
        return table.to_pandas()
    import polars as pl

    return pl.from_arrow(table)


def _read_manifest(path: Path) -> dict:
    file = path / MANIFEST
    if not path.is_dir():
        raise DatasetError(f"{path}: no such directory")
    if not file.exists():
        hint = " (an interrupted generation: rerun it to finish)" if (path / PARTIAL).exists() else ""
        raise DatasetError(f"{file}: missing; {path} is not a cnc-gym release{hint}")
    try:
        manifest = json.loads(file.read_text())
    except ValueError as error:
        raise DatasetError(f"{file}: not valid JSON ({error})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise DatasetError(f"{file}: not a cnc-gym release manifest (format {manifest.get('format') if isinstance(manifest, dict) else None!r}, "
                           f"expected {FORMAT!r})")
    version = manifest.get("format_version")
    if not isinstance(version, int) or version > FORMAT_VERSION:
        raise DatasetError(f"{file}: format_version {version!r} is not readable by this cnc-gym "
                           f"(reads up to {FORMAT_VERSION}); upgrade cnc-gym")
    for key in ("spec", "files", "rows"):
        if not isinstance(manifest.get(key), dict):
            raise DatasetError(f"{file}: no {key!r} section")
    return manifest


def load(path, library: str = "pandas", verify: bool = True) -> Dataset:
    """The release in directory ``path``: checks the manifest (format, version) and, with
    ``verify``, every file's size and SHA-256; ``DatasetError`` names the file at fault.
    ``library``: "pandas" (default), "polars" or "arrow" (pyarrow tables)."""
    import cnc_gym

    if library not in LIBRARIES:
        raise ValueError(f"library must be one of {list(LIBRARIES)}, got {library!r}")
    path = Path(path)
    manifest = _read_manifest(path)
    for rel, entry in manifest["files"].items():
        file = path / rel
        if not file.exists():
            raise DatasetError(f"{file}: listed in the manifest but missing")
        if verify and (file.stat().st_size != entry.get("bytes") or _sha256(file) != entry.get("sha256")):
            raise DatasetError(f"{file}: checksum mismatch (the file changed or is corrupt since the release was written)")
    for rel in (TRAIN_PASSES, TEST_PASSES, TEST_LABELS):
        if rel not in manifest["files"]:
            raise DatasetError(f"{path / MANIFEST}: does not list {rel}")
    made_by = manifest.get("versions", {}).get("cnc_gym")
    if made_by != cnc_gym.__version__:
        warnings.warn(f"{path / MANIFEST}: written by cnc-gym {made_by}, read by {cnc_gym.__version__}", stacklevel=2)
    tables = {rel: _read_table(path / rel) for rel in (TRAIN_PASSES, TEST_PASSES, TEST_LABELS)}
    for rel, table in tables.items():
        if table.num_rows != manifest["rows"].get(rel):
            raise DatasetError(f"{path / rel}: {table.num_rows} rows, the manifest says {manifest['rows'].get(rel)}")
    return Dataset(path, manifest, *(_convert(tables[rel], library) for rel in (TRAIN_PASSES, TEST_PASSES, TEST_LABELS)),
                   library=library)


def main(argv=None) -> dict:
    """``cnc-gym dataset``: see ``--help``."""
    import argparse

    parser = argparse.ArgumentParser(prog="cnc-gym dataset", description=__doc__.split("\n")[0])
    parser.add_argument("--format", default="parquet", choices=("parquet", "minari"),
                        help="parquet (default: a release directory) or minari (cnc_gym/datasets/minari_export.py)")
    parser.add_argument("--out", default=None, help="output directory (new, empty, or an interrupted run's); parquet")
    parser.add_argument("--track", default="shop", help="realism of the lives: shop (default) or clean")
    parser.add_argument("--scenarios", default="steel-slot", help="comma-separated scenario names")
    parser.add_argument("--tools", type=int, default=100, help="tool lives per scenario")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--test-fraction", type=float, default=DEFAULT_TEST_FRACTION)
    parser.add_argument("--signals", action="store_true", help="also write every pass's sensed samples")
    parser.add_argument("--signal-rate", type=float, default=None, help="Hz; the simulation rate / an integer")
    parser.add_argument("--sample-rate", type=float, default=None, help="simulation rate, Hz (default the scenario's)")
    parser.add_argument("--wear-scale", type=float, default=1.0, help="x every wear rate (shorter lives)")
    parser.add_argument("--backend", default="local", choices=("local", "ray"))
    parser.add_argument("--address", default=None, help="Ray cluster address (e.g. auto, ray://head:10001)")
    parser.add_argument("--workers", type=int, default=None, help="CPUs of a local Ray cluster")
    parser.add_argument("--no-progress", action="store_true")
    from cnc_gym.datasets import minari_export

    args = minari_export.parse_args(parser, argv)  # adds the minari options; refuses the other format's
    if args.format == "minari":
        return minari_export.main_from_args(args)
    manifest = generate(args.out, track=args.track, scenarios=args.scenarios, tools=args.tools, seed=args.seed,
                        test_fraction=args.test_fraction, signals=args.signals, signal_rate=args.signal_rate,
                        sample_rate=args.sample_rate, wear_scale=args.wear_scale, backend=args.backend,
                        address=args.address, workers=args.workers, progress=not args.no_progress)
    print(f"{args.out}: {manifest['rows']} rows; {len(manifest['files'])} files "
          f"({manifest.get('generation', {}).get('simulated', 0)} lives simulated, "
          f"{manifest.get('generation', {}).get('reused', 0)} reused)")
    return manifest


if __name__ == "__main__":
    main()
