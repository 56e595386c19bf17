"""Argument checks of the wear package: real scalars (``_number``) and finite float arrays
(``_array``), refused with a ``ValueError`` that names the argument and the bad value.
"""

from __future__ import annotations

import numpy as np

from cnc_gym._util.validation import finite_scalar


def _number(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A real scalar parameter; refuses bools and strings (``float("2")`` would accept them)."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    return finite_scalar(name, value, positive=positive, nonnegative=nonnegative)


def _array(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> np.ndarray:
    """``value`` as a float array, or ``ValueError`` naming ``name`` and the bad value."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real numbers, got {value!r}") from None
    bad = ~np.isfinite(arr)
    if bad.any():
        raise ValueError(f"{name} must be finite, got {arr[bad].flat[0]!r}")
    if positive and (arr <= 0).any():
        raise ValueError(f"{name} must be positive, got {arr[arr <= 0].flat[0]!r}")
    if nonnegative and (arr < 0).any():
        raise ValueError(f"{name} must be non-negative, got {arr[arr < 0].flat[0]!r}")
    return arr
