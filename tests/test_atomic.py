"""The atomic writer: whole files or none, usual permissions."""

import os

import pytest

from cnc_gym._util.atomic import atomic_write


def test_atomic_write_replaces_whole_files_with_umask_permissions(tmp_path):
    target = tmp_path / "sub" / "result.json"
    atomic_write(target, lambda handle: handle.write(b"old"))
    old_umask = os.umask(0o022)
    try:
        atomic_write(target, lambda handle: handle.write(b"new"))
    finally:
        os.umask(old_umask)
    assert target.read_bytes() == b"new" and (target.stat().st_mode & 0o777) == 0o644

    def failing(handle):
        handle.write(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        atomic_write(target, failing)
    assert target.read_bytes() == b"new" and sorted(p.name for p in target.parent.iterdir()) == ["result.json"]
