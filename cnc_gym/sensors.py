"""Sensor channels as data: what a machine's controller measures, and its sensor chain.

A :class:`Channel` names a signal, its unit, how a real controller obtains it and the
default noise and resolution of that measurement. ``CHANNELS`` is the registry; the
simulator computes the true value of every selected channel and :class:`SensorModel` turns
it into the sensed one (gain, offset, linear drift, random-walk drift, noise, outliers,
dropped samples, quantisation -- in that order, see :meth:`SensorModel.measure`).

| channel | unit | measured as |
|---|---|---|
| ``torque`` | N m | the drive's torque estimate k_t i from its current sensor |
| ``speed`` | rad/s | a 2048-line spindle encoder differentiated at the sample rate |
| ``current`` | A | spindle armature current, 12-bit ADC over +-40 A |
| ``power`` | W | spindle electrical power V i from the drive's power monitor |
| ``feed_current_x`` | A | X feed-drive motor current (ball screw; cutting force + axis friction) |
| ``feed_current_y`` | A | Y feed-drive motor current |

The default channels are ``DEFAULT_CHANNELS`` = torque, speed, current.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._jit import kernel
from cnc_gym.noise import fill_standard_normal, new_state, seed_from

from cnc_gym._validation import finite_scalar, lookup


@dataclass(frozen=True)
class Channel:
    """One measured signal: name, unit, how it is measured, default noise std and
    quantisation step (both in the channel's unit)."""

    name: str
    unit: str
    measured: str
    noise_std: float
    quantization: float

    def __post_init__(self) -> None:
        for name in ("noise_std", "quantization"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))


#: Noise and resolution: a 12-bit current ADC over +-40 A (0.02 A steps), the torque from the
#: same current (k_t x, 1.2 N m/A), a 2048-line encoder differentiated at 5 kHz (~0.02 rad/s
#: after filtering); noise of a few quantisation steps (assumption, typical drive data). The
#: power monitor: V i at 16 bits over 25 kW (~0.4 W steps) with ~1 % of a light cut's power
#: as noise; feed drives: 12-bit ADCs over +-20 A (0.01 A) (assumptions of the same kind).
CHANNELS: dict[str, Channel] = {
    c.name: c
    for c in (
        Channel("torque", "N m", "drive's torque estimate k_t i from its current sensor", 0.05, 0.024),
        Channel("speed", "rad/s", "2048-line spindle encoder differentiated at the sample rate", 0.05, 0.02),
        Channel("current", "A", "spindle armature current, 12-bit ADC over +-40 A", 0.04, 0.02),
        Channel("power", "W", "spindle electrical power V i from the drive's power monitor", 10.0, 0.4),
        Channel("feed_current_x", "A", "X feed-drive motor current (cutting force + axis friction)", 0.02, 0.01),
        Channel("feed_current_y", "A", "Y feed-drive motor current (cutting force + axis friction)", 0.02, 0.01),
    )
}
DEFAULT_CHANNELS = ("torque", "speed", "current")


def get_channel(name: str) -> Channel:
    """Channel by name; ``KeyError`` listing the known names otherwise."""
    return lookup(CHANNELS, name, "channel")


def check_channels(channels) -> tuple[str, ...]:
    """A validated tuple of distinct channel names (``ValueError`` naming the bad one)."""
    if isinstance(channels, str) or not isinstance(channels, (tuple, list)):
        raise ValueError(f"channels must be a tuple of channel names from {sorted(CHANNELS)}, got {channels!r}")
    names = tuple(channels)
    if not names:
        raise ValueError("channels must name at least one channel")
    for name in names:
        if not isinstance(name, str) or name not in CHANNELS:
            raise ValueError(f"channels: unknown channel {name!r}; known: {sorted(CHANNELS)}")
    if len(set(names)) != len(names):
        raise ValueError(f"channels must be distinct, got {names}")
    return names


def _per_channel(name: str, values, n: int, *, nonnegative: bool = False, positive: bool = False) -> tuple:
    if isinstance(values, (str, bytes)) or not hasattr(values, "__len__"):
        raise ValueError(f"{name} must be {n} numbers, one per channel, got {values!r}")
    out = tuple(finite_scalar(f"{name}[{k}]", v, nonnegative=nonnegative, positive=positive) for k, v in enumerate(values))
    if len(out) != n:
        raise ValueError(f"{name} must be {n} numbers, one per channel, got {values!r}")
    return out


@dataclass(frozen=True)
class SensorModel:
    """Sensor chain of C channels (default: torque [N m], speed [rad/s], current [A]).

    noise_std : white Gaussian noise per channel
    quantization : ADC / encoder step per channel (0 = none)
    bias : constant offset per channel
    drift : offset growth per second of machine time per channel
    gain : calibration gain per channel (1 = exact)
    walk_std : random-walk offset drift, std per sqrt(s) of machine time (0 = none)
    outlier_rate : probability per sample of an outlier (a spike of ``outlier_scale`` x the
        channel's full-scale ``outlier_size``, random sign)
    outlier_size : spike amplitude per channel
    dropout_rate : probability per sample that the sample is dropped (the controller holds
        the previous reading: zero-order hold)
    channels : the channel names, in order (``sensors.CHANNELS``)

    The draws of one pass happen in a fixed order from the machine's Generator: the noise
    of each channel, then the random-walk steps, then outliers and dropouts; an effect whose
    parameter is zero draws nothing, so a chain without them reproduces a plain one exactly.
    """

    noise_std: tuple = tuple(CHANNELS[c].noise_std for c in DEFAULT_CHANNELS)
    quantization: tuple = tuple(CHANNELS[c].quantization for c in DEFAULT_CHANNELS)
    bias: tuple | None = None
    drift: tuple | None = None
    gain: tuple | None = None
    walk_std: tuple | None = None
    outlier_rate: float = 0.0
    outlier_size: tuple | None = None
    dropout_rate: float = 0.0
    channels: tuple = DEFAULT_CHANNELS

    def __post_init__(self) -> None:
        channels = check_channels(self.channels)
        object.__setattr__(self, "channels", channels)
        n = len(channels)
        defaults = {"bias": 0.0, "drift": 0.0, "gain": 1.0, "walk_std": 0.0, "outlier_size": 0.0}
        for name in ("noise_std", "quantization", "bias", "drift", "gain", "walk_std", "outlier_size"):
            value = getattr(self, name)
            if value is None:
                value = (defaults[name],) * n
            nonneg = name in ("noise_std", "quantization", "walk_std", "outlier_size")
            object.__setattr__(self, name, _per_channel(name, value, n, nonnegative=nonneg, positive=name == "gain"))
        for name in ("outlier_rate", "dropout_rate"):
            rate = finite_scalar(name, getattr(self, name), nonnegative=True)
            if rate >= 1.0:
                raise ValueError(f"{name} must be a probability below 1, got {rate}")
            object.__setattr__(self, name, rate)

    @classmethod
    def for_channels(cls, channels=DEFAULT_CHANNELS, noise_scale: float = 1.0, **kwargs) -> "SensorModel":
        """The registry's noise (times ``noise_scale``) and resolution for ``channels``."""
        channels = check_channels(channels)
        scale = finite_scalar("noise_scale", noise_scale, nonnegative=True)
        return cls(noise_std=tuple(scale * CHANNELS[c].noise_std for c in channels),
                   quantization=tuple(CHANNELS[c].quantization for c in channels), channels=channels, **kwargs)

    @property
    def n_channels(self) -> int:
        return len(self.channels)

    def measure(self, true: np.ndarray, time: np.ndarray, rng: np.random.Generator, walk=None):
        """Sensed signals (C, N, S) from the true ones (C, N, S) at machine times (N, S).

        ``walk``: (N, C) random-walk offsets at the pass's start; with it, returns
        ``(sensed, walk_end)``. The walk is drawn once per pass and channel at the pass's end
        (std ``walk_std`` sqrt(duration)) and interpolated linearly over the pass.

        The draws come from ``rng`` in a fixed order (one seed of the noise's stream, walk
        steps, then per channel the outliers and the dropouts); the white noise of every
        channel and sample is drawn from that seed's stream inside the compiled chain
        (``cnc_gym.noise``: xoshiro256** and a ziggurat, ~2x numpy's speed); the arithmetic is one compiled pass
        (:func:`_sensor_chain`): y = g x + b + d t + sigma z + walk, outliers added (a
        sample hit twice takes the last spike), dropped samples holding the last reading,
        then quantised to the nearest step (ties to even).
        """
        true = np.asarray(true, dtype=float)
        if true.ndim != 3 or true.shape[0] != self.n_channels:
            raise ValueError(f"true must have shape ({self.n_channels}, N, S), got {true.shape}")
        n_ch, n, n_samp = true.shape
        time = np.ascontiguousarray(np.broadcast_to(np.asarray(time, dtype=float), (n, n_samp)))
        state = new_state(seed_from(rng))  # the noise's stream (cnc_gym.noise), drawn in the kernel
        walk_start = np.zeros((n, n_ch)) if walk is None else np.array(walk, dtype=float, copy=True)
        walk_end = walk_start.copy()
        walking = walk is not None and any(w > 0 for w in self.walk_std)
        if walking:
            duration = np.maximum(time[:, -1] - time[:, 0], 0.0) if n_samp > 1 else np.zeros(n)
            for c in range(n_ch):
                if self.walk_std[c] > 0:
                    walk_end[:, c] = walk_start[:, c] + self.walk_std[c] * np.sqrt(duration) * rng.standard_normal(n)
        size = n * n_samp
        hits, spikes, lost = [], [], []
        for c in range(n_ch):
            if self.outlier_rate > 0:
                h = rng.integers(0, size, rng.poisson(self.outlier_rate * size))
                hits.append(h)
                spikes.append(self.outlier_size[c] * rng.choice((-1.0, 1.0), h.size))
            else:
                hits.append(np.zeros(0, np.int64))
                spikes.append(np.zeros(0))
            if self.dropout_rate > 0 and size > 1:
                lost.append(rng.integers(1, size, rng.poisson(self.dropout_rate * size)))
            else:
                lost.append(np.zeros(0, np.int64))
        out = np.empty_like(true)
        params = np.array([self.gain, self.bias, self.drift, self.noise_std, self.quantization], dtype=float)
        walk_mode = 2 if walking else (1 if walk is not None else 0)
        hit_values, hit_at = _ragged(hits, np.int64)
        spike_values, _ = _ragged(spikes, float)  # one spike per hit: the hits' offsets
        lost_values, lost_at = _ragged(lost, np.int64)
        _sensor_chain(np.ascontiguousarray(true), time, params, state, walk_start, walk_end, walk_mode,
                      hit_values, hit_at, spike_values, lost_values, lost_at, out)
        return out if walk is None else (out, walk_end)


def _ragged(parts, dtype):
    """(values, offsets) of a list of 1-D arrays: part c is values[offsets[c]:offsets[c + 1]]."""
    sizes = [len(p) for p in parts]
    values = np.concatenate([np.asarray(p, dtype=dtype) for p in parts]) if sum(sizes) else np.zeros(0, dtype=dtype)
    return values, np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)


@kernel
def _sensor_chain(true, time, params, state, walk_start, walk_end, walk_mode, hits, hit_at, spikes, lost, lost_at,
                  out):  # pragma: no cover - compiled
    """The sensor chain's arithmetic for C channels of N machines (``SensorModel.measure``).
    params (5, C): gain, bias, drift, noise std, quantisation step; ``state``: the noise's
    xoshiro256** state (``cnc_gym.noise``), standard normals drawn channel by channel,
    machine by machine, sample by sample (channels without noise draw none). walk_mode 0: no walk
    argument, 1: constant offsets ``walk_start``, 2: from ``walk_start`` to ``walk_end``
    linearly over each machine's pass. Outliers ``hits``/``spikes`` and dropped samples
    ``lost`` index a channel's (N S) samples flattened, channel c at [at[c], at[c + 1])."""
    n_ch, n, n_samp = true.shape
    noise = np.zeros(n_samp)
    for c in range(n_ch):
        gain, bias, drift, sigma, step = params[0, c], params[1, c], params[2, c], params[3, c], params[4, c]
        for k in range(n):
            if sigma > 0:
                fill_standard_normal(state, noise)
            t0 = time[k, 0]
            duration = max(time[k, n_samp - 1] - t0, 0.0) if n_samp > 1 else 0.0
            span = duration if duration > 0 else 1.0
            w0 = walk_start[k, c]
            dw = walk_end[k, c] - w0
            for s in range(n_samp):
                v = true[c, k, s]
                if gain != 1.0:
                    v = gain * v
                v = v + bias + drift * time[k, s]
                if sigma > 0:
                    v = v + sigma * noise[s]
                if walk_mode == 2:
                    v += w0 + dw * ((time[k, s] - t0) / span)
                elif walk_mode == 1:
                    v += w0
                out[c, k, s] = v
        flat = out[c].reshape(n * n_samp)
        before = np.empty(hit_at[c + 1] - hit_at[c])
        for i in range(before.size):  # spikes add to the values before any spike (numpy's a[i] += x)
            before[i] = flat[hits[hit_at[c] + i]]
        for i in range(before.size):
            flat[hits[hit_at[c] + i]] = before[i] + spikes[hit_at[c] + i]
        if lost_at[c + 1] > lost_at[c]:
            kept = np.ones(n * n_samp, dtype=np.bool_)
            for i in range(lost_at[c], lost_at[c + 1]):
                kept[lost[i]] = False
            last = 0
            for s in range(n * n_samp):  # a dropped sample holds the last reading that arrived
                if kept[s]:
                    last = s
                else:
                    flat[s] = flat[last]
        if step > 0:
            for s in range(n * n_samp):
                flat[s] = np.rint(flat[s] / step) * step


NOISELESS = SensorModel((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
