"""Generating a release (``generate``): the lives simulated on a backend, kept in ``.partial``
as they finish (an interrupted run resumes), then split into the tables and the manifest.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict, is_dataclass
from pathlib import Path

import numpy as np

from cnc_gym._util.atomic import TEMP_PREFIX, atomic_write_json
from cnc_gym.datasets.release.lives import _signal_units, _units, simulate_tool
from cnc_gym.datasets.release.loading import _read_manifest, load
from cnc_gym.datasets.release.parquet import _read_table, _sha256, _table, _write_table
from cnc_gym.datasets.release.schema import (
    DEFAULT_TEST_FRACTION,
    DESCRIPTIONS,
    FORMAT,
    FORMAT_VERSION,
    MANIFEST,
    PARTIAL,
    REQUEST,
    SIGNAL_COLUMNS,
    SIGNALS_DIR,
    TEST_LABELS,
    TEST_PASSES,
    TRAIN_PASSES,
    TRUTH_COLUMNS,
    DatasetError,
    _pyarrow,
    _tool_name,
)
from cnc_gym.datasets.release.spec import DatasetSpec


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
    """Write the release of these arguments into directory ``out`` (package docstring) and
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
    from cnc_gym.effects.realism import get_realism
    from cnc_gym.machine.features import layout as feature_layout
    from cnc_gym.machine.sensors import DEFAULT_CHANNELS
    from cnc_gym.process.materials import get_tool
    from cnc_gym.shop.scenarios import get_scenario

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
