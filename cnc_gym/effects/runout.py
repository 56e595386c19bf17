"""Radial runout of tool + holder: flute j cuts at radius R + e cos(lambda - 2 pi j / N).

Kline & DeVor, Int. J. Mach. Tool Des. Res. 23, 1983; Altintas, *Manufacturing Automation*,
2nd ed., 2012, sec. 2.4. Per tool: offset e ~ U(``offset_range``), phase ~ U(0, 2 pi). It
contributes each flute's chip-load change (``contact.runout_chip_load``): a
once-per-revolution line in torque and current.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym.process.contact import runout_chip_load
from cnc_gym.effects.base import Effect, EffectSpec


@dataclass(frozen=True)
class Runout(EffectSpec):
    """``offset_range`` [m]: collet holders 5-25 um, shrink-fit / hydraulic 2-5 um."""

    enabled: bool = True
    offset_range: tuple = (2e-6, 25e-6)
    _ranges = ("offset_range",)
    _spreads = ("offset_range",)


class RunoutEffect(Effect):
    name = "runout"
    spec_type = Runout
    tool_draws = {"runout": (0.0, 0.0)}  # (offset e [m], phase lambda [rad])
    draw_rank = 0
    #: (key, chip loads) of the last call: a tool's runout is the same every pass (read as
    #: one local tuple, so threads sharing the effect never mix a key with another's loads)
    _last = None

    def draw(self, spec, rng, channels) -> dict:
        return {"runout": (float(rng.uniform(*spec.offset_range)), float(rng.uniform(0.0, 2 * np.pi)))}

    def tool_info(self, draws: dict) -> dict:
        return {"runout_offset": draws["runout"][0], "runout_phase": draws["runout"][1]}

    def tool_from_info(self, info: dict) -> dict:
        return {"runout": (float(info.get("runout_offset", 0.0)), float(info.get("runout_phase", 0.0)))}

    def state(self, n, flutes, channels) -> dict:
        return {"runout": np.zeros((n, 2))}  # offset e [m] and phase lambda [rad]

    def flute_chip(self, spec, st, flutes):
        runout = st.effects["runout"]
        if not np.any(runout[:, 0] != 0.0):
            return None
        key = (runout.tobytes(), flutes)
        cached = self._last
        if cached is None or cached[0] != key:
            cached = (key, runout_chip_load(runout[:, 0], runout[:, 1], flutes))
            self._last = cached
        return cached[1].copy()

    def bound_draws(self, spec) -> dict:
        return {"runout": (spec.offset_range[1], 0.0)}


EFFECT = RunoutEffect()
