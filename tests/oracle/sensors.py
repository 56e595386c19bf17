"""The numpy sensor chain of cnc-gym 0.1: the test oracle of ``SensorModel.measure``.

Since cnc-gym 0.4 a machine's draws come from ``cnc_gym.machine.noise`` (one seed drawn from its
Generator, then xoshiro256**: a ziggurat for the normals, geometric gaps between outliers
and between dropped samples) instead of ``Generator.standard_normal``/``poisson``/
``integers``; the oracle draws them the same way (the generator itself is checked against a
plain-Python implementation in tests/test_noise.py) and keeps 0.1's numpy arithmetic.
``legacy_noise()`` switches it back to 0.1's draws.
"""

import contextlib
import math

import numpy as np

from cnc_gym.machine import noise

_LEGACY = [False]


@contextlib.contextmanager
def legacy_noise():
    """While the block runs, the oracle draws its noise as 0.1 did (``Generator.standard_normal``
    per channel, no seed draw): with the rest of the oracle, 0.1's episodes exactly."""
    _LEGACY[0] = True
    try:
        yield
    finally:
        _LEGACY[0] = False


def measure(self, true, time, rng, walk=None):
    """``SensorModel.measure`` in numpy (``self`` a SensorModel): one seed per machine from
    ``rng``, machine after machine, then ``measure_machines``'s draws and arithmetic; under
    :func:`legacy_noise`, cnc-gym 0.1's chain and draws exactly."""
    true = np.asarray(true, dtype=float)
    if true.ndim != 3 or true.shape[0] != self.n_channels:
        raise ValueError(f"true must have shape ({self.n_channels}, N, S), got {true.shape}")
    if _LEGACY[0]:
        return _measure_0_1(self, true, time, rng, walk)
    n, n_samp = true.shape[1], true.shape[2]
    time = np.broadcast_to(np.asarray(time, dtype=float), (n, n_samp))
    states = [noise.new_state(noise.seed_from(rng)) for _ in range(n)]
    out = np.empty_like(true)
    walk_start = np.zeros((n, self.n_channels)) if walk is None else np.array(walk, dtype=float, copy=True)
    walk_end = walk_start.copy()
    for k in range(n):
        state = states[k]
        t = time[k]
        duration = max(t[-1] - t[0], 0.0) if n_samp > 1 else 0.0
        share = (t - t[0]) / (duration if duration > 0 else 1.0)
        for c in range(self.n_channels):
            if walk is not None and self.walk_std[c] > 0:
                z = noise.standard_normal(state, 1)[0]
                walk_end[k, c] = walk_start[k, c] + self.walk_std[c] * np.sqrt(duration) * z
        for c in range(self.n_channels):
            sig = true[c, k] if self.gain[c] == 1.0 else self.gain[c] * true[c, k]
            sig = sig + self.bias[c] + self.drift[c] * t
            if self.noise_std[c] > 0:
                sig = sig + self.noise_std[c] * noise.standard_normal(state, n_samp)
            if walk is not None and self.walk_std[c] > 0:
                sig = sig + (walk_start[k, c] + (walk_end[k, c] - walk_start[k, c]) * share)
            elif walk is not None:
                sig = sig + walk_start[k, c]
            sig = np.array(sig, dtype=float)
            if self.outlier_rate > 0:
                for i in _hits(state, self.outlier_rate, -1, n_samp):
                    sig[i] += -self.outlier_size[c] if noise.uniforms(state, 1)[0] < 0.5 else self.outlier_size[c]
            if self.dropout_rate > 0 and n_samp > 1:
                kept = np.ones(n_samp, dtype=bool)
                kept[list(_hits(state, self.dropout_rate, 0, n_samp))] = False
                sig = sig[np.maximum.accumulate(np.where(kept, np.arange(n_samp), 0))]
            if self.quantization[c] > 0:
                sig = np.round(sig / self.quantization[c]) * self.quantization[c]
            out[c, k] = sig
    return out if walk is None else (out, walk_end)


def _hits(state, p, start, n_samp):
    """The samples after ``start`` hit by a per-sample event of probability p (geometric gaps)."""
    i = start
    while True:
        i = i + 1 + int(min(math.floor(math.log1p(-noise.uniforms(state, 1)[0]) / math.log1p(-p)), 9.0e18))
        if i >= n_samp:
            return
        yield i


def _measure_0_1(self, true, time, rng, walk=None):
    """``SensorModel.measure`` of cnc-gym 0.1 (its draws straight from ``rng``)."""
    out = np.empty_like(true)
    for c in range(self.n_channels):
        sig = true[c] if self.gain[c] == 1.0 else self.gain[c] * true[c]
        sig = sig + self.bias[c] + self.drift[c] * time
        if self.noise_std[c] > 0:
            sig = sig + self.noise_std[c] * rng.standard_normal(sig.shape)
        out[c] = sig
    walk_end = None if walk is None else np.array(walk, dtype=float, copy=True)
    if walk is not None and any(w > 0 for w in self.walk_std):
        duration = np.maximum(time[:, -1] - time[:, :1].ravel(), 0.0) if time.shape[1] > 1 else np.zeros(time.shape[0])
        share = (time - time[:, :1]) / np.where(duration > 0, duration, 1.0)[:, None]
        for c in range(self.n_channels):
            if self.walk_std[c] > 0:
                start = walk_end[:, c].copy()
                walk_end[:, c] = start + self.walk_std[c] * np.sqrt(duration) * rng.standard_normal(start.shape)
                out[c] += start[:, None] + (walk_end[:, c] - start)[:, None] * share
    elif walk is not None:
        out += walk_end.T[:, :, None]
    if self.outlier_rate > 0 or self.dropout_rate > 0:
        size = out[0].size
        for c in range(self.n_channels):
            flat = out[c].reshape(-1)
            if self.outlier_rate > 0:
                hits = rng.integers(0, size, rng.poisson(self.outlier_rate * size))
                flat[hits] += self.outlier_size[c] * rng.choice((-1.0, 1.0), hits.size)
            if self.dropout_rate > 0:
                lost = rng.integers(1, size, rng.poisson(self.dropout_rate * size)) if size > 1 else []
                kept = np.ones(size, dtype=bool)
                kept[lost] = False
                # each dropped sample holds the last reading that arrived (a run of drops too)
                last_good = np.maximum.accumulate(np.where(kept, np.arange(size), 0))
                flat[:] = flat[last_good]
    for c in range(self.n_channels):
        if self.quantization[c] > 0:
            out[c] = np.round(out[c] / self.quantization[c]) * self.quantization[c]
    return out if walk is None else (out, walk_end)
