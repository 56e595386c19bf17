"""The compiled core's decorator: numba ``@njit(cache=True)`` with a clear error and timing.

Every per-sample loop of the physics (engagement lookup, edge forces, the spindle's closed
loop, the sensor chain, the pass features) is a kernel compiled by numba (LLVM) on first use
and cached on disk (``__pycache__`` beside the module, or ``NUMBA_CACHE_DIR``), so an
environment pays the compile time once, not once per process. ``compile_times()`` reports
what each kernel cost in this process (a cache hit loads in milliseconds).

A kernel that fails to build raises :class:`KernelBuildError` naming the kernel, the numba
and numpy versions and numba's own message -- never a bare numba traceback deep inside a step.
"""

from __future__ import annotations

import functools
import time

try:
    import numba
except ImportError as exc:  # pragma: no cover - numba is a hard dependency
    raise ImportError("cnc-gym's physics core needs numba (pip install 'numba>=0.60'); "
                      f"importing it failed: {exc}") from exc

#: Seconds spent compiling (or loading from the disk cache) each kernel in this process.
_COMPILE_TIMES: dict[str, float] = {}


class KernelBuildError(RuntimeError):
    """A compiled kernel of the physics core could not be built."""


def kernel(function):
    """``numba.njit(cache=True, nogil=True)``. Kernels run serially and release the GIL:
    parallelism over machines comes from threads running blocks of machines (the simulator's
    ``MachinePool``), which on a busy 2-core machine beats numba's ``parallel`` (an OpenMP
    barrier waiting on a descheduled thread cost ~7 ms per call in the measurements).

    The first call compiles for its argument types (or loads the cached machine code) and
    records the time; a failure there is re-raised as :class:`KernelBuildError`. Later calls
    go straight to numba's dispatcher (new argument types compile there, untimed).
    """
    compiled = numba.njit(cache=True, nogil=True)(function)
    name = f"{function.__module__}.{function.__name__}"

    built = []  # argument types compiled (or loaded) through this wrapper

    @functools.wraps(function)
    def call(*args):
        if built:
            return compiled(*args)
        start = time.perf_counter()
        try:
            out = compiled(*args)
        except (numba.core.errors.TypingError, numba.core.errors.LoweringError,
                numba.core.errors.UnsupportedError) as exc:
            import numpy as np

            raise KernelBuildError(
                f"compiled kernel {name} failed to build (numba {numba.__version__}, numpy {np.__version__}): "
                f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from exc
        _COMPILE_TIMES[name] = _COMPILE_TIMES.get(name, 0.0) + time.perf_counter() - start
        built.append(True)
        return out

    call.compiled = compiled
    return call


def inner(function=None, *, inline: bool = False):
    """A kernel called only from other kernels (a numba dispatcher, compiled with its caller;
    a failure surfaces as the caller's :class:`KernelBuildError`). ``inline=True`` inlines
    it into every caller at numba's level (per-sample bodies shared by two kernels)."""
    if function is None:
        return lambda f: inner(f, inline=inline)
    options = {"inline": "always"} if inline else {}
    return numba.njit(cache=True, nogil=True, **options)(function)


def compile_times() -> dict[str, float]:
    """Seconds each kernel took to compile or load from the cache in this process
    (first call, including that call's own work)."""
    return dict(_COMPILE_TIMES)

