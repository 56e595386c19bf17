"""Parquet tables of a release: Arrow tables with each field's unit in its metadata, written
atomically with fixed settings, read with a ``DatasetError`` naming the file, and checksums.
"""

from __future__ import annotations

import hashlib
import io
from pathlib import Path

import numpy as np

from cnc_gym._util.atomic import atomic_write
from cnc_gym.datasets.release.schema import (
    DESCRIPTIONS,
    FORMAT,
    FORMAT_VERSION,
    PARQUET_OPTIONS,
    DatasetError,
    _pyarrow,
)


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
