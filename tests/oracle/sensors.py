"""The numpy sensor chain of cnc-gym 0.1: the test oracle of ``SensorModel.measure``.

Since cnc-gym 0.4 the white noise comes from ``cnc_gym.noise`` (one seed drawn from the
Generator, then xoshiro256** and a ziggurat) instead of ``Generator.standard_normal``; the
oracle draws it the same way (the generator itself is checked against a plain-Python
implementation in tests/test_noise.py), the rest of the chain is 0.1's numpy arithmetic.
"""

import contextlib

import numpy as np

from cnc_gym import noise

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
    """``SensorModel.measure`` of cnc-gym 0.1 (``self`` a SensorModel)."""
    true = np.asarray(true, dtype=float)
    if true.ndim != 3 or true.shape[0] != self.n_channels:
        raise ValueError(f"true must have shape ({self.n_channels}, N, S), got {true.shape}")
    out = np.empty_like(true)
    legacy = _LEGACY[0]
    state = None if legacy else noise.new_state(noise.seed_from(rng))
    for c in range(self.n_channels):
        sig = true[c] if self.gain[c] == 1.0 else self.gain[c] * true[c]
        sig = sig + self.bias[c] + self.drift[c] * time
        if self.noise_std[c] > 0:
            z = rng.standard_normal(sig.shape) if legacy else noise.standard_normal(state, sig.size).reshape(sig.shape)
            sig = sig + self.noise_std[c] * z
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
