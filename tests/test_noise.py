"""The sensor noise's generator (cnc_gym.machine.noise): the algorithms bit for bit, the distribution."""

import math

import numpy as np
import pytest
from scipy import stats

from cnc_gym.machine import noise

MASK = (1 << 64) - 1


def _splitmix_state(seed: int) -> list[int]:
    """splitmix64's first four outputs (Vigna's reference splitmix64.c), Python integers."""
    z, out = seed, []
    for _ in range(4):
        z = (z + 0x9E3779B97F4A7C15) & MASK
        y = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        y = ((y ^ (y >> 27)) * 0x94D049BB133111EB) & MASK
        out.append(y ^ (y >> 31))
    return out


def _rotl(x: int, k: int) -> int:
    return ((x << k) | (x >> (64 - k))) & MASK


class _Reference:
    """xoshiro256** (Blackman & Vigna's xoshiro256starstar.c) and numpy's 256-layer ziggurat
    (random_standard_normal), in plain Python integers and floats."""

    def __init__(self, seed: int) -> None:
        self.s = _splitmix_state(seed)
        self.k, self.w, self.f = noise._ziggurat_tables()

    def next(self) -> int:
        s = self.s
        result = (_rotl((s[1] * 5) & MASK, 7) * 9) & MASK
        t = (s[1] << 17) & MASK
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
        return result

    def uniform(self) -> float:
        return (self.next() >> 11) * (1.0 / 9007199254740992.0)

    def normal(self) -> float:
        r = noise.ZIGGURAT_R
        while True:
            bits = self.next()
            idx = bits & 0xFF
            magnitude = (bits >> 9) & 0x000FFFFFFFFFFFFF
            x = magnitude * float(self.w[idx])
            if (bits >> 8) & 1:
                x = -x
            if magnitude < int(self.k[idx]):
                return x
            if idx == 0:
                while True:
                    xx = -math.log1p(-self.uniform()) / r
                    yy = -math.log1p(-self.uniform())
                    if yy + yy > xx * xx:
                        return -(r + xx) if (magnitude >> 8) & 1 else r + xx
            if (float(self.f[idx - 1]) - float(self.f[idx])) * self.uniform() + float(self.f[idx]) < math.exp(-0.5 * x * x):
                return x


def test_state_is_splitmix64_of_the_seed():
    for seed in (0, 1, 12345, 2**64 - 1):
        assert noise.new_state(seed).tolist() == _splitmix_state(seed)


def test_draws_equal_a_plain_python_xoshiro_ziggurat_bit_for_bit():
    """20,000 draws of three seeds, the rare branches (wedges and the tail) included, and the
    state the kernel leaves equals the reference's."""
    branches = 0
    for seed in (3, 2**63 + 11, 987654321):
        state = noise.new_state(seed)
        fast = noise.standard_normal(state, 20_000)
        ref = _Reference(seed)
        slow = np.array([ref.normal() for _ in range(fast.size)])
        np.testing.assert_array_equal(fast, slow)
        assert state.tolist() == ref.s
        branches += int(np.sum(np.abs(fast) > noise.ZIGGURAT_R))
    assert branches > 0  # the tail ran (P(|x| > r) = 2.6e-4: ~15 of 60,000)


def test_a_stream_continues_across_calls():
    one = noise.new_state(5)
    whole = noise.standard_normal(one, 3000)
    two = noise.new_state(5)
    parts = np.concatenate([noise.standard_normal(two, 1000), noise.standard_normal(two, 2000)])
    np.testing.assert_array_equal(whole, parts)
    assert not np.array_equal(whole, noise.standard_normal(noise.new_state(6), 3000))


@pytest.mark.slow
def test_distribution_is_standard_normal():
    """Moments, tail masses beyond 1..4.5 sigma (each within 5 binomial standard deviations)
    and Kolmogorov-Smirnov on 4 million draws."""
    x = noise.standard_normal(noise.new_state(20261219), 4_000_000)
    n = x.size
    assert abs(x.mean()) < 5 / math.sqrt(n)
    assert abs(x.var() - 1.0) < 5 * math.sqrt(2 / n)
    assert abs(stats.skew(x)) < 5 * math.sqrt(6 / n)
    assert abs(stats.kurtosis(x)) < 5 * math.sqrt(24 / n)
    for t in (1.0, 2.0, 3.0, 4.0, 4.5):
        p = 2 * stats.norm.sf(t)
        count = int(np.sum(np.abs(x) > t))
        assert abs(count - n * p) < 5 * math.sqrt(n * p * (1 - p)) + 1, (t, count, n * p)
    assert stats.kstest(x[:1_000_000], "norm").pvalue > 1e-4
    assert np.sum(x > 0) == pytest.approx(n / 2, abs=5 * math.sqrt(n) / 2)


def test_seed_from_draws_one_number_of_the_generator():
    rng, twin = np.random.default_rng(1), np.random.default_rng(1)
    seed = noise.seed_from(rng)
    assert seed == twin.integers(0, 2**64, dtype=np.uint64)
    assert rng.random() == twin.random()


def test_a_bad_state_is_refused():
    with pytest.raises(ValueError, match="state"):
        noise.standard_normal(np.zeros(4), 3)


def test_ziggurat_layers_have_equal_areas():
    """Layer i's rectangle x_i (f_(i-1) - f_i) has the area v of every layer (Marsaglia &
    Tsang's construction), the edges grow to r, and the base strip's k_0 is numpy's
    ki_double[0] (0x000EF33D8025EF6A, numpy/random/src/distributions/ziggurat_constants.h)
    to 1e-10 (their tables came from a longer v)."""
    k, w, f = noise._ziggurat_tables()
    x = w * 2.0**52
    np.testing.assert_allclose(x[1:] * (f[:-1] - f[1:]), noise.ZIGGURAT_V, rtol=2e-9)
    assert np.all(np.diff(x[1:]) > 0) and x[255] == noise.ZIGGURAT_R
    np.testing.assert_allclose(f[1:], np.exp(-0.5 * x[1:] ** 2), rtol=1e-14)
    assert abs(int(k[0]) / 0x000EF33D8025EF6A - 1) < 1e-10


def test_uniforms_are_the_top_53_bits_of_the_stream():
    state = noise.new_state(9)
    u = noise.uniforms(state, 5000)
    ref = _Reference(9)
    np.testing.assert_array_equal(u, [ref.uniform() for _ in range(5000)])
    assert state.tolist() == ref.s and 0.0 <= u.min() and u.max() < 1.0
