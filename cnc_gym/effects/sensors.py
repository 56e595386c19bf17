"""The sensor chain of a real machine: per-tool gain and offset, a random-walk drift,
outliers and dropped samples (drive current-sensor accuracy classes).

Gain x N(1, ``gain_std``) and offset N(0, ``offset_noise`` x the channel's noise std) per
tool; a random-walk offset of ``walk_per_hour`` x (the channel's noise std / the torque's)
per sqrt(hour) -- 0.25 N m per sqrt(h) on the torque; outliers (``outlier_rate`` per sample,
+-``outlier_noise`` noise std) and dropped samples (``dropout_rate``, the last reading held).
A channel on which a real chain does not drift (``Channel.drifts``: the encoder speed counts
lines) has no gain, offset or walk. The chain's arithmetic and its walk state are
``cnc_gym.machine.sensors``'; this effect draws its parameters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym.effects.base import Effect, EffectSpec
from cnc_gym.machine.sensors import CHANNELS

SECONDS_PER_HOUR = 3600.0


@dataclass(frozen=True)
class SensorDrift(EffectSpec):
    """See the module docstring."""

    enabled: bool = True
    gain_std: float = 0.01
    offset_noise: float = 2.0
    walk_per_hour: float = 0.25
    outlier_rate: float = 2e-5
    outlier_noise: float = 20.0
    dropout_rate: float = 1e-4
    _spreads = ("gain_std", "offset_noise", "walk_per_hour", "outlier_rate", "dropout_rate")


class SensorDriftEffect(Effect):
    name = "sensors"
    spec_type = SensorDrift
    tool_draws = {"sensor_gain": None, "sensor_offset": None}  # per channel; None: the nominal chain
    draw_rank = 4

    def draw(self, spec, rng, channels) -> dict:
        names = list(channels)
        drifting = np.array([CHANNELS[n].drifts for n in names])
        gain = 1.0 + spec.gain_std * rng.standard_normal(len(names))
        offset = spec.offset_noise * np.array([CHANNELS[n].noise_std for n in names]) * rng.standard_normal(len(names))
        return {"sensor_gain": tuple(float(v) for v in np.where(drifting, gain, 1.0)),
                "sensor_offset": tuple(float(v) for v in np.where(drifting, offset, 0.0))}

    def sensor_bound(self, spec, channel, drifts, sigmas):
        """A channel that drifts has a gain and an offset too."""
        if not drifts:
            return 1.0, 0.0
        return 1 + sigmas * spec.gain_std, spec.offset_noise * CHANNELS[channel].noise_std

    def sensor_chain(self, spec, draws, channels) -> dict:
        """Walks and outliers scale with each channel's nominal noise."""
        per_sqrt_s = spec.walk_per_hour / np.sqrt(SECONDS_PER_HOUR) / CHANNELS["torque"].noise_std
        walk = tuple(per_sqrt_s * CHANNELS[c].noise_std if CHANNELS[c].drifts else 0.0 for c in channels)
        return dict(gain=draws["sensor_gain"], bias=draws["sensor_offset"], walk_std=walk, outlier_rate=spec.outlier_rate,
                    outlier_size=tuple(spec.outlier_noise * CHANNELS[c].noise_std for c in channels),
                    dropout_rate=spec.dropout_rate)


EFFECT = SensorDriftEffect()
