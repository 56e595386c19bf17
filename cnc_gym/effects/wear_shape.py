"""Wear-curve shape per tool: the break-in and acceleration gains of the wear law x
lognormal(0, ``break_in_std``) and lognormal(0, ``accel_std``); the Taylor life at VB_lim is
unchanged (``wear.WearLaw.with_shape``; Trent & Wright 2000 sec. 7.3): wear curves of
different shape, the same life."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym.effects.base import Effect, EffectSpec


@dataclass(frozen=True)
class WearShape(EffectSpec):
    """Log-standard deviations of the two gains."""

    enabled: bool = True
    break_in_std: float = 0.3
    accel_std: float = 0.3
    _spreads = ("break_in_std", "accel_std")


class WearShapeEffect(Effect):
    name = "wear_shape"
    spec_type = WearShape
    tool_draws = {"wear_shape": (1.0, 1.0)}  # factors on the break-in and acceleration gains
    draw_rank = 2

    def draw(self, spec, rng, channels) -> dict:
        z = rng.standard_normal(2)
        return {"wear_shape": (float(np.exp(spec.break_in_std * z[0])), float(np.exp(spec.accel_std * z[1])))}

    def wear_law(self, draws, law):
        shape = draws["wear_shape"]
        return law if shape == (1.0, 1.0) else law.with_shape(*shape)


EFFECT = WearShapeEffect()
