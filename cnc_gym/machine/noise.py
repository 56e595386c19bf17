"""Standard normal draws for the sensor noise, generated inside the compiled core.

A pass of one machine needs ~10^5 standard normals (every sample of every sensed channel).
numpy's ``Generator.standard_normal`` costs ~14 ns a draw on the 2-core CI machine, a tenth
of a ``CNCMill-v0`` step; the generator here costs ~7 ns, and it runs in the kernels
without the GIL. Each pass of each machine draws one 64-bit seed from that machine's own
``numpy.random.Generator`` (:func:`seed_from`), so runs stay exactly reproducible per seed
and a machine's numbers do not depend on the batch it runs in.

* Bits: xoshiro256** (Blackman & Vigna 2021, "Scrambled linear pseudorandom number
  generators", ACM TOMS 47(4)), its state seeded from the 64-bit seed by splitmix64 (as the
  authors recommend). Period 2^256 - 1; passes BigCrush and PractRand.
* Normals: the ziggurat of Marsaglia & Tsang (2000, J. Stat. Softw. 5(8)) with 256 layers
  and 52-bit mantissas in the form numpy uses (``random_standard_normal``: layer from the
  low 8 bits, sign from bit 8, magnitude from the next 52, so the three are independent --
  the flaw Doornik 2005 found in the original); tail beyond r = 3.6541528853610088 by
  Marsaglia's exponential method. Tables from Marsaglia & Tsang's recurrence with
  v = 4.92867323399e-3, the area of each layer.

``tests/test_noise.py`` checks the draws against a plain-Python implementation of the same
two algorithms bit for bit, and their distribution (moments, tails, Kolmogorov-Smirnov).
"""

from __future__ import annotations

import numpy as np

from cnc_gym._util.jit import inner, kernel

#: The ziggurat's base-strip boundary r and the area v of each of its 256 layers.
ZIGGURAT_R = 3.6541528853610088
ZIGGURAT_V = 4.92867323399e-3


def _ziggurat_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(k, w, f) of the 256-layer ziggurat for 52-bit magnitudes (Marsaglia & Tsang 2000,
    ``zigset`` with m = 2^52): layer i accepts a magnitude m < k_i at once, x = m w_i, and
    f_i = exp(-x_i^2 / 2) at the layer's edge x_i."""
    scale = 2.0**52
    dn = tn = ZIGGURAT_R
    q = ZIGGURAT_V / np.exp(-0.5 * dn * dn)
    k, w, f = np.zeros(256, np.uint64), np.zeros(256), np.zeros(256)
    k[0], k[1] = np.uint64((dn / q) * scale), 0
    w[0], w[255] = q / scale, dn / scale
    f[0], f[255] = 1.0, np.exp(-0.5 * dn * dn)
    for i in range(254, 0, -1):
        dn = np.sqrt(-2.0 * np.log(ZIGGURAT_V / dn + np.exp(-0.5 * dn * dn)))
        k[i + 1] = np.uint64((dn / tn) * scale)
        tn = dn
        f[i] = np.exp(-0.5 * dn * dn)
        w[i] = dn / scale
    return k, w, f


_K, _W, _F = _ziggurat_tables()
_U = np.uint64


def seed_from(rng: np.random.Generator) -> np.uint64:
    """One 64-bit seed drawn from ``rng`` (advances it by one draw)."""
    return rng.integers(0, 2**64, dtype=np.uint64)


def new_state(seed) -> np.ndarray:
    """The (4,) uint64 xoshiro256** state of ``seed`` (splitmix64, four outputs)."""
    state = np.empty(4, np.uint64)
    _seed_state(np.uint64(seed), state)
    return state


@kernel
def _seed_state(seed, state):  # pragma: no cover - compiled
    z = seed
    for i in range(4):
        z += _U(0x9E3779B97F4A7C15)
        y = z
        y = (y ^ (y >> _U(30))) * _U(0xBF58476D1CE4E5B9)
        y = (y ^ (y >> _U(27))) * _U(0x94D049BB133111EB)
        state[i] = y ^ (y >> _U(31))


@inner
def _next(state):  # pragma: no cover - compiled
    """xoshiro256**'s next 64 bits; ``state`` (4,) advanced in place."""
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    x = s1 * _U(5)
    out = ((x << _U(7)) | (x >> _U(57))) * _U(9)
    t = s1 << _U(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = (s3 << _U(45)) | (s3 >> _U(19))
    state[0], state[1], state[2], state[3] = s0, s1, s2, s3
    return out


@inner
def uniform(state):  # pragma: no cover - compiled
    """A double in [0, 1) from the top 53 bits of the next draw (``state`` advanced)."""
    return (_next(state) >> _U(11)) * (1.0 / 9007199254740992.0)


@inner
def _slow(state, bits, k, w, f):  # pragma: no cover - compiled
    """The ziggurat's rare branches for a draw ``bits`` that missed its layer's rectangle:
    the tail (layer 0) or the wedge test, then fresh draws until one is accepted."""
    r = ZIGGURAT_R
    while True:
        idx = np.int64(bits & _U(0xFF))
        magnitude = (bits >> _U(9)) & _U(0x000FFFFFFFFFFFFF)
        x = magnitude * w[idx]
        if (bits >> _U(8)) & _U(1):
            x = -x
        if magnitude < k[idx]:
            return x
        if idx == 0:  # the tail beyond r (Marsaglia 1964)
            while True:
                xx = -np.log1p(-uniform(state)) / r
                yy = -np.log1p(-uniform(state))
                if yy + yy > xx * xx:
                    return -(r + xx) if (magnitude >> _U(8)) & _U(1) else r + xx
        if (f[idx - 1] - f[idx]) * uniform(state) + f[idx] < np.exp(-0.5 * x * x):
            return x
        bits = _next(state)


@inner
def fill_standard_normal(state, out):  # pragma: no cover - compiled
    """Fill ``out`` (1-D) with standard normals from ``state`` (advanced in place). The
    state lives in registers over the fast path (~99 % of draws)."""
    k, w, f = _K, _W, _F
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    for i in range(out.size):
        x1 = s1 * _U(5)
        bits = ((x1 << _U(7)) | (x1 >> _U(57))) * _U(9)
        t = s1 << _U(17)
        s2 ^= s0
        s3 ^= s1
        s1 ^= s2
        s0 ^= s3
        s2 ^= t
        s3 = (s3 << _U(45)) | (s3 >> _U(19))
        idx = np.int64(bits & _U(0xFF))
        magnitude = (bits >> _U(9)) & _U(0x000FFFFFFFFFFFFF)
        x = magnitude * w[idx]
        if (bits >> _U(8)) & _U(1):
            x = -x
        if magnitude < k[idx]:
            out[i] = x
            continue
        state[0], state[1], state[2], state[3] = s0, s1, s2, s3
        out[i] = _slow(state, bits, k, w, f)
        s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    state[0], state[1], state[2], state[3] = s0, s1, s2, s3


@kernel
def _fill(state, out):  # pragma: no cover - compiled
    fill_standard_normal(state, out)


@kernel
def _fill_uniform(state, out):  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] = uniform(state)


def _checked(state: np.ndarray) -> np.ndarray:
    if not (isinstance(state, np.ndarray) and state.dtype == np.uint64 and state.shape == (4,)):
        raise ValueError(f"state must be a (4,) uint64 array from noise.new_state, got {state!r}")
    return state


def uniforms(state: np.ndarray, size: int) -> np.ndarray:
    """``size`` doubles in [0, 1) from ``state`` (a :func:`new_state`, advanced in place)."""
    out = np.empty(int(size))
    _fill_uniform(_checked(state), out)
    return out


def standard_normal(state: np.ndarray, size: int) -> np.ndarray:
    """``size`` standard normals from ``state`` (a :func:`new_state`, advanced in place)."""
    out = np.empty(int(size))
    _fill(_checked(state), out)
    return out
