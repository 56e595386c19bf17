"""Sensor channels as data: what a machine's controller measures, and its sensor chain.

A :class:`Channel` names a signal, its unit, how a real controller obtains it and the
default noise and resolution of that measurement. ``CHANNELS`` is the registry; the
channel also carries its true signal (``truth``: a function of the pass's :class:`PassSignals`,
which the simulator calls for every selected channel) and whether a real sensor chain drifts
on it (``drifts``: the encoder counts lines, so speed has no gain, offset or walk). A channel
added to ``CHANNELS`` is complete: nothing else decides by its name. :class:`SensorModel` turns
the true signal into the sensed one (gain, offset, linear drift, random-walk drift, noise, outliers,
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
from typing import Any, Callable, NamedTuple

import numpy as np

from cnc_gym._util.jit import inner, kernel
from cnc_gym.machine.noise import fill_standard_normal, new_state, seed_from, uniform

from cnc_gym._util.validation import finite_scalar, lookup


class PassSignals(NamedTuple):
    """What a channel's true signal is computed from, over one pass of N machines and S samples:
    the spindle drive's response (``motor_torque``, ``speed``, ``current``, ``voltage``; (N, S)
    each), the cutting forces (``fx``, ``fy``, ... (N, S) [N]), the commanded samples
    (``velocity``, ``acceleration``: (S, 3)) and the machine (its ``feed_drive``)."""

    response: Any
    forces: dict
    samples: Any
    machine: Any


# The channels' true signals: module-level functions, so that a Channel pickles (process and Ray
# backends) and compares by identity of its function.
def _drive_torque(p: PassSignals) -> np.ndarray:
    return p.response.motor_torque


def _spindle_speed(p: PassSignals) -> np.ndarray:
    return p.response.speed


def _armature_current(p: PassSignals) -> np.ndarray:
    return p.response.current


def _electrical_power(p: PassSignals) -> np.ndarray:
    return p.response.voltage * p.response.current  # armature electrical power V i [W]


def _feed_current(p: PassSignals, axis: int) -> np.ndarray:
    """A feed drive's motor current on ``axis`` (0: X, 1: Y) from its cutting-force component and
    the axis's commanded motion (``FeedDrive.current``: force + friction + inertia)."""
    return p.machine.feed_drive.current(p.forces[("fx", "fy")[axis]], p.samples.velocity[None, :, axis],
                                        p.samples.acceleration[None, :, axis])


def _feed_current_x(p: PassSignals) -> np.ndarray:
    return _feed_current(p, 0)


def _feed_current_y(p: PassSignals) -> np.ndarray:
    return _feed_current(p, 1)


@dataclass(frozen=True)
class Channel:
    """One measured signal: name, unit, how it is measured, default noise std and
    quantisation step (both in the channel's unit), its true signal over a pass (``truth``,
    (N, S) from a :class:`PassSignals`) and whether a sensor chain drifts on it (``drifts``:
    per-tool gain and offset, random walk; ``cnc_gym.effects.sensors``)."""

    name: str
    unit: str
    measured: str
    noise_std: float
    quantization: float
    truth: Callable[[PassSignals], np.ndarray]
    drifts: bool = True

    def __post_init__(self) -> None:
        for name in ("noise_std", "quantization"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))
        if not callable(self.truth):
            raise ValueError(f"truth must be a function of PassSignals, got {self.truth!r}")
        if not isinstance(self.drifts, bool):
            raise ValueError(f"drifts must be a bool, got {self.drifts!r}")


#: Noise and resolution: a 12-bit current ADC over +-40 A (0.02 A steps), the torque from the
#: same current (k_t x, 1.2 N m/A), a 2048-line encoder differentiated at 5 kHz (~0.02 rad/s
#: after filtering); noise of a few quantisation steps (assumption, typical drive data). The
#: power monitor: V i at 16 bits over 25 kW (~0.4 W steps) with ~1 % of a light cut's power
#: as noise; feed drives: 12-bit ADCs over +-20 A (0.01 A) (assumptions of the same kind).
CHANNELS: dict[str, Channel] = {
    c.name: c
    for c in (
        Channel("torque", "N m", "drive's torque estimate k_t i from its current sensor", 0.05, 0.024,
                _drive_torque),
        # the encoder counts lines: no gain, offset or drift
        Channel("speed", "rad/s", "2048-line spindle encoder differentiated at the sample rate", 0.05, 0.02,
                _spindle_speed, drifts=False),
        Channel("current", "A", "spindle armature current, 12-bit ADC over +-40 A", 0.04, 0.02,
                _armature_current),
        Channel("power", "W", "spindle electrical power V i from the drive's power monitor", 10.0, 0.4,
                _electrical_power),
        Channel("feed_current_x", "A", "X feed-drive motor current (cutting force + axis friction)", 0.02, 0.01,
                _feed_current_x),
        Channel("feed_current_y", "A", "Y feed-drive motor current (cutting force + axis friction)", 0.02, 0.01,
                _feed_current_y),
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

    The draws of one pass come from the noise stream of one seed drawn from the machine's
    Generator (``cnc_gym.machine.noise``), in a fixed order (:func:`measure_machines`); an effect
    whose parameter is zero draws nothing, so a chain without them reproduces a plain one
    exactly.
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

        Machine k's draws come from one 64-bit seed drawn from ``rng`` (machine after
        machine, ``cnc_gym.machine.noise.seed_from``); the chain is :func:`measure_machines`.
        """
        true = np.asarray(true, dtype=float)
        if true.ndim != 3 or true.shape[0] != self.n_channels:
            raise ValueError(f"true must have shape ({self.n_channels}, N, S), got {true.shape}")
        seeds = np.array([seed_from(rng) for _ in range(true.shape[1])], dtype=np.uint64)
        return measure_machines([self] * true.shape[1], true, time, seeds, walk)


def measure_machines(models, true, time, seeds, walk=None):
    """The sensor chains of N machines in one compiled pass: machine k's chain ``models[k]``
    (one channel list for all), its draws from the noise stream of ``seeds[k]``
    (``cnc_gym.machine.noise``), so a machine's numbers are those of a run of it alone.

    true (C, N, S) and time (N, S) as in :meth:`SensorModel.measure`; returns ``sensed`` or,
    with ``walk`` (N, C), ``(sensed, walk_end)``. Per machine the stream gives, in order: the
    random-walk step of each channel with ``walk_std`` > 0 (only with ``walk``), then per
    channel its white noise (every sample, if ``noise_std`` > 0), its outliers and its
    dropped samples. Outliers and drops hit each sample independently with their rate (the
    gaps between hits are geometric: a few uniforms, not one per sample); an outlier adds
    +-``outlier_size`` (fair sign), a dropped sample (never the first) holds the reading
    before it. Then y = g x + b + d t + sigma z + walk, outliers added, drops held, quantised
    to the nearest step (ties to even). A parameter that is zero draws nothing, so a chain
    without an effect reproduces one that never had it.
    """
    true = np.asarray(true, dtype=float)
    n_ch, n, n_samp = true.shape
    models = list(models)
    if len(models) != n or not all(isinstance(m, SensorModel) for m in models):
        raise ValueError(f"models must be {n} SensorModels, one per machine")
    channels = models[0].channels
    if n_ch != len(channels) or any(m.channels != channels for m in models):
        raise ValueError(f"every machine's chain must measure the channels of true ({n_ch}), got "
                         f"{sorted({m.channels for m in models})}")
    seeds = np.asarray(seeds)
    if seeds.shape != (n,) or seeds.dtype != np.uint64:
        raise ValueError(f"seeds must be {n} uint64 noise seeds, got {seeds!r}")
    time = np.ascontiguousarray(np.broadcast_to(np.asarray(time, dtype=float), (n, n_samp)))
    params = np.empty((n, 7, n_ch))
    rates = np.empty((n, 2))
    for k, m in enumerate(models):
        params[k] = (m.gain, m.bias, m.drift, m.noise_std, m.quantization, m.walk_std, m.outlier_size)
        rates[k] = (m.outlier_rate, m.dropout_rate)
    states = np.empty((n, 4), np.uint64)
    for k in range(n):
        states[k] = new_state(seeds[k])
    walk_start = np.zeros((n, n_ch)) if walk is None else np.array(walk, dtype=float, copy=True)
    if walk_start.shape != (n, n_ch) or not np.all(np.isfinite(walk_start)):
        raise ValueError(f"walk must be finite ({n}, {n_ch}) offsets, got {np.shape(walk)}")
    walk_end = walk_start.copy()
    out = np.empty_like(true)
    _sensor_chain(np.ascontiguousarray(true), time, params, rates, states, walk is not None, walk_start, walk_end, out)
    return out if walk is None else (out, walk_end)


@kernel
def _sensor_chain(true, time, params, rates, states, walking, walk_start, walk_end, out):  # pragma: no cover
    """:func:`measure_machines`'s arithmetic and draws. params (N, 7, C): gain, bias, drift,
    noise std, quantisation step, walk std, outlier size; rates (N, 2): outlier and dropout
    probabilities per sample; states (N, 4): each machine's noise stream (advanced)."""
    n_ch, n, n_samp = true.shape
    noise = np.zeros(n_samp)
    kept = np.ones(n_samp, dtype=np.bool_)
    for k in range(n):
        state = states[k]
        t0 = time[k, 0]
        duration = max(time[k, n_samp - 1] - t0, 0.0) if n_samp > 1 else 0.0
        span = duration if duration > 0 else 1.0
        for c in range(n_ch):  # the walks' steps first
            if walking and params[k, 5, c] > 0:
                walk_end[k, c] = walk_start[k, c] + params[k, 5, c] * np.sqrt(duration) * _normal_one(state)
        for c in range(n_ch):
            gain, bias, drift, sigma, step = params[k, 0, c], params[k, 1, c], params[k, 2, c], params[k, 3, c], params[k, 4, c]
            w0 = walk_start[k, c]
            dw = walk_end[k, c] - w0
            interpolate = walking and params[k, 5, c] > 0
            if sigma > 0:
                fill_standard_normal(state, noise)
            for s in range(n_samp):
                v = true[c, k, s]
                if gain != 1.0:
                    v = gain * v
                v = v + bias + drift * time[k, s]
                if sigma > 0:
                    v = v + sigma * noise[s]
                if interpolate:
                    v += w0 + dw * ((time[k, s] - t0) / span)
                elif walking:
                    v += w0
                out[c, k, s] = v
            p = rates[k, 0]
            if p > 0:  # outliers: geometric gaps between the hit samples
                size = params[k, 6, c]
                i = _next_hit(state, p, -1)
                while i < n_samp:
                    out[c, k, i] += -size if uniform(state) < 0.5 else size
                    i = _next_hit(state, p, i)
            p = rates[k, 1]
            if p > 0 and n_samp > 1:  # dropped samples hold the last reading that arrived
                i = _next_hit(state, p, 0)
                while i < n_samp:
                    kept[i] = False
                    i = _next_hit(state, p, i)
                last = 0
                for s in range(n_samp):
                    if kept[s]:
                        last = s
                    else:
                        out[c, k, s] = out[c, k, last]
                        kept[s] = True
            if step > 0:
                for s in range(n_samp):
                    out[c, k, s] = np.rint(out[c, k, s] / step) * step


@inner
def _next_hit(state, p, i):  # pragma: no cover - compiled
    """The next sample after ``i`` hit by a per-sample event of probability p: i + 1 + a
    geometric number of misses, floor(log(1 - u) / log(1 - p))."""
    gap = np.floor(np.log1p(-uniform(state)) / np.log1p(-p))
    return i + 1 + np.int64(min(gap, 9.0e18))


@inner
def _normal_one(state):  # pragma: no cover - compiled
    one = np.empty(1)
    fill_standard_normal(state, one)
    return one[0]


NOISELESS = SensorModel((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
