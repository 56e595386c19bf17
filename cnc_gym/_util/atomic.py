"""Atomic file writing: a temporary file in the target's folder, then a rename."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Callable

#: Names of the temporary files (a writer killed before its rename leaves one behind; a
#: resuming writer, e.g. ``cnc_gym.datasets.generate``, removes them).
TEMP_PREFIX = ".tmp-"


def atomic_write(path: str | Path, write: Callable, check: Callable[[Path], None] | None = None) -> Path:
    """``write(handle)`` (a binary file) into a temporary file beside ``path``, then
    ``check(temporary path)`` if given, then rename it to ``path``: a reader sees the old file
    or the whole new one, never a part; on any error the temporary file is removed. The file
    gets the usual permissions (0666 less the umask)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=path.suffix, dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp's 0600 would otherwise survive the rename
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())  # on disk before it replaces the old file
        if check is not None:
            check(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def atomic_write_json(path: str | Path, payload, allow_nan: bool = True) -> Path:
    """``payload`` as indented JSON with sorted keys (the same data, the same bytes), written
    with :func:`atomic_write`; ``allow_nan=False`` refuses NaN and infinities."""
    text = (json.dumps(payload, indent=2, sort_keys=True, allow_nan=allow_nan) + "\n").encode()
    return atomic_write(path, lambda handle: handle.write(text))
