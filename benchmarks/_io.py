"""Shared helpers for benchmarks: atomic JSON results and machine facts."""

from __future__ import annotations

import os
import platform
import time
from pathlib import Path

import numpy as np

from cnc_gym._atomic import atomic_write, atomic_write_json

RESULTS_DIR = Path(__file__).resolve().parent / "results"


def machine_info() -> dict:
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def write_json(name: str, payload: dict, directory: Path = RESULTS_DIR) -> Path:
    """Write ``payload`` as ``directory/name`` atomically (temporary file, then rename)."""
    return atomic_write_json(Path(directory) / name, payload)


def best_of(func, repeats: int) -> float:
    """Best wall time [s] of ``repeats`` calls (the least disturbed run)."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        func()
        best = min(best, time.perf_counter() - start)
    return best


def replace_between_markers(path: Path, markers: tuple[str, str], body: str) -> bool:
    """Replace the text between the two ``markers`` lines of the file at ``path`` with
    ``body`` (atomically); False, and nothing written, if a marker is missing."""
    text = Path(path).read_text()
    start, end = markers
    if start not in text or end not in text:
        return False
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    new = f"{head}{start}\n{body}{end}{tail}"
    atomic_write(Path(path), lambda handle: handle.write(new.encode()))
    return True
