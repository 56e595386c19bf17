"""The numpy oracle of the compiled core (tests/oracle/) for benchmarks that time both side
by side: ``numpy_oracle()`` swaps every compiled stage for cnc-gym 0.1's numpy version. It
lives in a source checkout's tests/, which the wheel does not ship: installed, the
benchmarks run without it (``wanted``)."""

from __future__ import annotations

import sys

from cnc_gym.benchmarks._io import CHECKOUT

TESTS = CHECKOUT / "tests" if CHECKOUT else None


def available() -> bool:
    """Whether the oracle is here (a source checkout with tests/oracle/)."""
    return TESTS is not None and (TESTS / "oracle" / "pipeline.py").is_file()


def wanted(no_oracle: bool) -> bool:
    """Whether a benchmark runs the oracle: not refused by ``--no-oracle`` and available
    (says so, once, when it is not)."""
    if no_oracle:
        return False
    if not available():
        print("numpy oracle: not in this installation (a source checkout's tests/oracle/); timing the compiled core "
              "alone (--no-oracle says so quietly)")
        return False
    return True


def numpy_oracle():
    """The context manager of ``tests/oracle/pipeline.py`` (a source checkout is needed)."""
    if not available():
        raise FileNotFoundError(f"the numpy oracle lives in a source checkout's tests/oracle/; not found "
                                f"(under {TESTS}); run the benchmark with --no-oracle")
    if str(TESTS) not in sys.path:
        sys.path.insert(0, str(TESTS))
    from oracle.pipeline import numpy_oracle as oracle

    return oracle()
