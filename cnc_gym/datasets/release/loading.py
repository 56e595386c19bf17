"""Loading a release (``load``, ``Dataset``): the manifest checked (format, version, checksums)
and the tables as pandas, polars or pyarrow.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from cnc_gym.datasets.release.parquet import _read_table, _sha256
from cnc_gym.datasets.release.schema import (
    FORMAT,
    FORMAT_VERSION,
    MANIFEST,
    PARTIAL,
    SIGNALS_DIR,
    TEST_LABELS,
    TEST_PASSES,
    TRAIN_PASSES,
    DatasetError,
    _tool_name,
)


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
