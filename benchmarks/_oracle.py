"""The numpy oracle of the compiled core (tests/oracle/) for benchmarks that time both side
by side: ``numpy_oracle()`` swaps every compiled stage for cnc-gym 0.1's numpy version."""

from __future__ import annotations

import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent.parent / "tests"


def numpy_oracle():
    """The context manager of ``tests/oracle/pipeline.py`` (a source checkout is needed)."""
    if not (TESTS / "oracle" / "pipeline.py").is_file():
        raise FileNotFoundError(f"the numpy oracle lives in the source tree's tests/oracle/; not found under {TESTS}")
    if str(TESTS) not in sys.path:
        sys.path.insert(0, str(TESTS))
    from oracle.pipeline import numpy_oracle as oracle

    return oracle()
