"""Input checks shared by every module: clear errors that name the field and its value.

Every check raises ``ValueError`` whose message starts with the field's name and shows the
offending value. Numbers are strict: ``str``, ``bytes``, ``bool``/``numpy.bool_``, ``None``,
complex numbers and arrays are refused where a real number is expected (``float("1")`` or
``float(True)`` would otherwise turn them into numbers silently); numpy integer and float
scalars (and 0-d numeric arrays) are accepted. Flags accept only ``bool``/``numpy.bool_``.
Sizes (sample counts, grid cells) are bounded before anything is allocated.
"""

from __future__ import annotations

import numbers
import reprlib

import numpy as np

#: Largest number of samples or grid cells any one call allocates per array: 10^8 float64
#: values are 0.8 GB, beyond which a typo in a rate or a resolution would exhaust memory.
MAX_SIZE = 10**8

_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlist = _REPR.maxtuple = 8


def describe(value) -> str:
    """A short ``repr`` of ``value`` for error messages (long strings and sequences cut)."""
    if isinstance(value, np.ndarray):
        text = np.array2string(value, threshold=8, edgeitems=3)
        return f"array({text}, dtype={value.dtype})"
    return _REPR.repr(value)


def _real(name: str, value, what: str):
    """``value`` if it is a real number (Python or numpy, or a 0-d numeric array), else ``ValueError``."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be {what}, got the bool {value!r}")
    if isinstance(value, np.ndarray):
        if value.ndim != 0 or value.dtype.kind not in "iuf":
            raise ValueError(f"{name} must be {what}, got {describe(value)}")
        return value.item()
    if isinstance(value, numbers.Real):
        return value
    raise ValueError(f"{name} must be {what}, got {describe(value)} ({type(value).__name__})")


def finite_scalar(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """``value`` as a float, or ``ValueError`` naming ``name`` if it is not a finite real number
    (str, bytes, bool, None, complex, NaN, inf ...) or not > 0 / >= 0."""
    raw = _real(name, value, "a real number")
    try:
        out = float(raw)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a real number, got {describe(value)}") from None
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {describe(value)}")
    if positive and out <= 0:
        raise ValueError(f"{name} must be positive, got {out}")
    if nonnegative and out < 0:
        raise ValueError(f"{name} must be non-negative, got {out}")
    return out


def integer(name: str, value, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an int (integral floats such as 3.0 allowed), optionally bounded, or ``ValueError``."""
    what = "an integer"
    raw = _real(name, value, what)
    if isinstance(raw, numbers.Integral):
        as_int = int(raw)
    else:
        try:
            as_float = float(raw)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"{name} must be {what}, got {describe(value)}") from None
        if not np.isfinite(as_float) or as_float != int(as_float):
            raise ValueError(f"{name} must be {what}, got {describe(value)}")
        as_int = int(as_float)
    if minimum is not None and as_int < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {describe(value)}")
    if maximum is not None and as_int > maximum:
        raise ValueError(f"{name} must be at most {maximum}, got {describe(value)}")
    return as_int


def positive_int(name: str, value) -> int:
    """``value`` as a positive int, or ``ValueError`` naming ``name`` (NaN, None, 2.5, 0, "3", True ...)."""
    raw = _real(name, value, "a positive integer")
    try:
        return integer(name, raw, minimum=1)
    except ValueError:
        raise ValueError(f"{name} must be a positive integer, got {describe(value)}") from None


def bounded_size(name: str, value, maximum: int = MAX_SIZE, *, detail: str = "") -> int:
    """``value`` as a positive int no larger than ``maximum``, checked before any allocation.

    ``value`` may be a computed count (a float such as duration * rate + 1, possibly huge or
    inf); ``detail`` says where it comes from, e.g. ``"rate=1e12 Hz over duration=3 s"``.
    """
    maximum = positive_int("maximum", maximum)
    raw = _real(name, value, "a positive integer")
    suffix = f" ({detail})" if detail else ""
    try:
        as_float = float(raw)
    except (TypeError, ValueError, OverflowError):
        as_float = float("inf")
    if as_float > maximum:  # inf too; NaN is refused below
        raise ValueError(f"{name}={describe(value)} exceeds the maximum of {maximum}{suffix}")
    try:
        return integer(name, raw, minimum=1)
    except ValueError:
        raise ValueError(f"{name} must be a positive integer, got {describe(value)}{suffix}") from None


def flag(name: str, value) -> bool:
    """``value`` as a bool if it is a ``bool`` or ``numpy.bool_`` (or a 0-d bool array); else ``ValueError``.

    Integers, strings ("False" is truthy), None and arrays are refused.
    """
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind == "b":
        return bool(value)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"{name} must be a bool (True or False), got {describe(value)} ({type(value).__name__})")


def real_array(name: str, value, *, finite: bool = False, allow_nan: bool = True) -> np.ndarray:
    """``value`` as a new float ndarray, or ``ValueError`` naming ``name``.

    Refused: strings/bytes, string, bool, object, complex and datetime arrays, and ragged
    sequences; ``finite=True`` also refuses NaN and inf, ``allow_nan=False`` NaN alone.
    """
    if isinstance(value, (str, bytes, bytearray)) or value is None:
        raise ValueError(f"{name} must be a numeric array, got {describe(value)}")
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a numeric array, got the bool {value!r}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array, got {describe(value)} ({exc})") from None
    if arr.dtype.kind not in "iuf":
        kind = {"b": "a bool", "U": "a string", "S": "a bytes", "O": "an object", "c": "a complex"}.get(
            arr.dtype.kind, f"a {arr.dtype}")
        raise ValueError(f"{name} must be a numeric (int or float) array, got {kind} array: {describe(value)}")
    out = np.array(arr, dtype=float)
    if finite and not np.all(np.isfinite(out)):
        raise ValueError(f"{name} must be finite, got NaN or inf in {describe(out)}")
    if not allow_nan and np.any(np.isnan(out)):
        raise ValueError(f"{name} must not contain NaN, got {describe(out)}")
    return out


def text(name: str, value, *, optional: bool = False) -> str | None:
    """``value`` if it is a ``str`` (or None when ``optional``), else ``ValueError``."""
    if value is None and optional:
        return None
    if not isinstance(value, str):
        raise ValueError(f"{name} must be a string, got {describe(value)} ({type(value).__name__})")
    return value


def lookup(table: dict, name, what: str):
    """``table[name]``, or ``KeyError`` naming the unknown ``what`` and listing the known names."""
    try:
        return table[name]
    except (KeyError, TypeError):
        raise KeyError(f"unknown {what} {name!r}; known: {sorted(table)}") from None
