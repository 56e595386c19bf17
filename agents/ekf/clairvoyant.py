"""``ClairvoyantEKF``: the reference floor, the same filter told every draw of the tool, part and
sensor chain (``ToolTruth``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cnc_gym.agents.baselines import EstimatorContext
from cnc_gym.agents.ekf.filter import WearEKF
from cnc_gym.agents.ekf.nominal import ToolTruth
from cnc_gym.agents.ekf.settings import (
    AMPLITUDE_STD,
    CLAIRVOYANT_GRID,
    TOLD_VARIANCE,
    TORQUE_STD,
    FilterSettings,
)


class ClairvoyantEKF(WearEKF):
    """The reference floor: ``WearEKF`` told every draw of the tool, part and sensor chain
    (``ToolTruth``). Its pass models are calibrated on this tool (its runout and edge
    factors; strengths over its blanks' range), its clock runs the tool's own wear law (its
    shape) at its multiplier from its initial wear, the blank's strength and the spindle's
    k_t drift of each pass are set, the torque gain divided out. Left unknown: the sensor
    noise, outliers and drift walk (the air-cut reference cancels the walk), the chips (the
    published hazard stays in its process noise) and the pass-to-pass phase.

    ``tell(truth)`` then ``reset(context)`` -- the benchmark hands it the recorded draws of
    the tool it is about to follow; nothing else gets them.
    """

    def __init__(self, torque_std: float = TORQUE_STD, amplitude_std: float = AMPLITUDE_STD,
                 feed_currents: bool = False) -> None:
        super().__init__(torque_std, amplitude_std, FilterSettings.nominal, chip_monitor=False, rul="clock",
                         feed_currents=feed_currents)

    def tell(self, truth: ToolTruth) -> None:
        """The draws of the tool the next ``reset`` starts (the reference's privilege)."""
        if not isinstance(truth, ToolTruth):
            raise ValueError(f"ClairvoyantEKF needs the tool's draws (a ToolTruth), got {truth!r}")
        self._told = truth

    def reset(self, context: EstimatorContext, first_observation=None) -> None:
        truth = getattr(self, "_told", None)
        if truth is None:
            raise ValueError("ClairvoyantEKF needs the tool's draws: call tell(ToolTruth(...)) before reset")
        self._told = None  # one tool's draws serve one life
        if context.scenario is None:
            raise ValueError("ClairvoyantEKF needs the context's nominal scenario (EstimatorContext.from_scenario)")
        self._read_layout(context)
        self.context = context
        self.truth = truth
        base = FilterSettings.nominal(context, *self.noise_floor)
        lo, hi = float(np.min(truth.strength)), float(np.max(truth.strength))
        pad = max(0.02 * (hi + lo) / 2, (hi - lo) * 0.1)
        # told: no strength walk, no blank spread, no edge or shape states (its own tool and law)
        self.settings = replace(base, strength_walk=0.0, part_strength_std=0.0, edge_std=0.0, shape_std=(0.0, 0.0),
                                strength_range=(round(lo - pad, 6), round(hi + pad, 6)))
        self._calibrate(context, self.settings, truth.tool, CLAIRVOYANT_GRID)
        law = context.wear_law
        self._shape_law = truth.tool.wear_law(law)
        self.shapes = None
        self._pass = 0
        told = TOLD_VARIANCE
        self.chips = None
        channels = tuple(context.layout.channels)
        if self._feed and len(truth.sensor_gain) not in (0, len(channels)):
            raise ValueError(f"ClairvoyantEKF: the tool's {len(truth.sensor_gain)} sensor gains do not match the layout's "
                             f"channels {list(channels)}")
        gains = [truth.sensor_gain[channels.index(f.channel)] - 1.0 if truth.sensor_gain else 0.0
                 for f in self._feed]  # the feed channels' gains, told (nominal: none drawn)
        x0, var0 = self._feed_states([truth.initial_vb, truth.rate_multiplier, float(truth.strength[0]), 0, 0, 0, 0],
                                     [told * 1e-6, told, told, told, told, told, told], gains, told, 0.0)
        self._init_filter(np.array(x0, dtype=float), np.array(var0))
        self._q[1:] = 0.0

    def _gain(self) -> float:
        """The torque sensor's gain / the k_t drift of the spindle's rise during the pass
        (its value at the previous pass's end: the simulator warms the spindle after a pass)."""
        t = min(self._pass, self.truth.spindle_rise.size) - 2
        rise = float(self.truth.spindle_rise[t]) if t >= 0 else 0.0
        return self.truth.torque_gain / (1.0 + self.truth.kt_per_kelvin * rise)

    def _before(self, obs: np.ndarray) -> None:
        t = min(self._pass, self.truth.strength.size - 1)
        self._job = int(self.truth.job[t])
        self.kf.x[2] = float(self.truth.strength[t])  # the blank's strength, told
        self._pass += 1
