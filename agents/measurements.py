"""The wear filters' measurement families: which channels a filter measures, read by name.

A **family** is one sensed channel's pair of pass features the filters of
``cnc_gym.agents.ekf`` measure: the in-cut mean (less the part's air-cut mean when
referenced: the channel's offset, its drift and the axis friction of the air moves cancel)
and the amplitude at the tooth-passing frequency, sqrt(``tooth_energy``). The spindle torque
is always measured; the feed-drive currents (``feed_current_x``, ``feed_current_y``) are
measured when the observation's layout has them.

Why the feed currents: the mean spindle torque weighs the cutting (K_tc, K_te) and the
flank-land rubbing with the tangential coefficients only, while the table's force F_x, F_y
weighs the radial ones (K_rc, K_re) too and the rubbing differently -- so with the torque
they separate a tool's wear land from its edge coefficients, which the torque alone
confounds (docs/model.md sec. 9.4: the snapshot VB spread on steel-slot 13.4 -> 7.4 um).
The feed current along a slot's feed rises 4.8 % per 10 um of VB (Altintas, *Manufacturing
Automation*, 2nd ed., 2012, sec. 6.2: the ball-screw drive torque holds the cutting force on
the table; ``cnc_gym.machine.presets.FeedDrive``).

Each family's noise floor is its channel's nominal noise averaged over a pass's samples, in
the torque's proportion (``FLOOR_SHARE`` x the channel's per-sample noise std: the torque's
0.002 N m of 0.05 N m); the shop's floor as a share of each predicted feature
(``ekf.RELATIVE_NOISE``) applies to every family alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym.machine.features import FeatureLayout
from cnc_gym.machine.sensors import CHANNELS

#: The channel every filter measures, and the feed-drive channels measured when present.
TORQUE = "torque"
FEED_CHANNELS = ("feed_current_x", "feed_current_y")
#: Per family: the features read (in this order) -- in-cut mean, tooth-passing energy, air-cut mean.
STATISTICS = ("mean", "tooth_energy", "air_mean")
#: A feed family's noise floor [A] as a share of its channel's per-sample noise std (the
#: torque's floor, ``ekf.TORQUE_STD`` 0.002 N m, is 0.04 of its 0.05 N m).
FLOOR_SHARE = 0.04


@dataclass(frozen=True)
class Family:
    """One channel's measured pair [mean (- air mean), sqrt(tooth energy)] and its floor."""

    channel: str

    def __post_init__(self) -> None:
        if self.channel not in CHANNELS:
            raise ValueError(f"channel must be one of {sorted(CHANNELS)}, got {self.channel!r}")

    @property
    def names(self) -> tuple[str, ...]:
        """The layout features the family reads (``STATISTICS``)."""
        return tuple(f"{self.channel}.{s}" for s in STATISTICS)

    @property
    def floor(self) -> tuple[float, float]:
        """Noise floor of the pair [channel unit]: ``FLOOR_SHARE`` x the per-sample noise."""
        std = FLOOR_SHARE * CHANNELS[self.channel].noise_std
        return std, std


def feed_families(layout: FeatureLayout, use: bool = True) -> tuple[Family, ...]:
    """The feed-drive families ``layout`` has every feature of (none when ``use`` is off)."""
    if not use:
        return ()
    return tuple(Family(c) for c in FEED_CHANNELS if all(n in layout.names for n in Family(c).names))


def columns(layout: FeatureLayout, families) -> np.ndarray:
    """(F, 3) positions of each family's ``STATISTICS`` in ``layout``, by name."""
    return np.array([[layout.index(n) for n in f.names] for f in families], dtype=int).reshape(-1, len(STATISTICS))


def measure(features: np.ndarray, cols: np.ndarray, referenced: bool = False) -> np.ndarray:
    """The measurement of feature rows ``features`` (..., layout.size): per family (``cols``,
    from ``columns``) [mean - (air mean if ``referenced``), sqrt(max(tooth energy, 0))],
    concatenated, shape (..., 2F)."""
    f = np.asarray(features, dtype=float)
    cols = np.atleast_2d(np.asarray(cols, dtype=int))
    mean, energy, air = f[..., cols[:, 0]], f[..., cols[:, 1]], f[..., cols[:, 2]]
    level = mean - air if referenced else mean
    pair = np.stack([level, np.sqrt(np.maximum(energy, 0.0))], axis=-1)  # (..., F, 2)
    return pair.reshape(*pair.shape[:-2], 2 * cols.shape[0])
