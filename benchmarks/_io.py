"""Shared helpers for benchmarks: atomic JSON results and machine facts."""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

from cnc_gym._util.atomic import atomic_write, atomic_write_json

_HERE = Path(__file__).resolve().parents[1]
#: The source checkout this runs from (the folder holding pyproject.toml, benchmarks/ and
#: docs/), or None when cnc-gym is installed from its wheel.
CHECKOUT: Path | None = _HERE if (_HERE / "pyproject.toml").is_file() and (_HERE / "benchmarks").is_dir() else None
#: Published results: the checkout's benchmarks/results/ (README's tables are generated from
#: them); installed, ``cnc-gym-results`` under the working directory.
RESULTS_DIR = CHECKOUT / "benchmarks" / "results" if CHECKOUT else Path("cnc-gym-results")
#: Published figures: the checkout's docs/figures/; installed, the results folder.
FIGURES_DIR = CHECKOUT / "docs" / "figures" if CHECKOUT else RESULTS_DIR
#: The checkout's README.md (its generated tables); None when installed.
README: Path | None = CHECKOUT / "README.md" if CHECKOUT else None


def shown(path: Path) -> str:
    """``path`` as results files name it: relative to the checkout where it lies inside it."""
    path = Path(path).resolve()
    return str(path.relative_to(CHECKOUT)) if CHECKOUT and path.is_relative_to(CHECKOUT) else str(path)


def is_published(directory: Path) -> bool:
    """Whether ``directory`` is the checkout's published results folder."""
    return CHECKOUT is not None and Path(directory).resolve() == RESULTS_DIR.resolve()


def parser(spec, doc: str, prog: str | None = None) -> argparse.ArgumentParser:
    """A benchmark's argument parser: ``python -m <module>`` in its usage (``spec``: the
    module's ``__spec__``, whose name is the real one under ``-m`` too) and the first paragraph
    of its docstring as the description."""
    name = prog or (f"python -m {spec.name}" if spec is not None else None)
    return argparse.ArgumentParser(prog=name, description=" ".join((doc or "").strip().split("\n\n")[0].split()))


def require(module: str, extra: str):
    """``import module``, or an ImportError naming the cnc-gym extra that installs it."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"this benchmark needs {module!r}, which is not installed: "
                          f'pip install "cnc-gym[{extra}]"') from None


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
