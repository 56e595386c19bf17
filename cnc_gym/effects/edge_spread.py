"""Tool-to-tool spread of the linear-edge coefficients (coating thickness, edge radius).

K_tc, K_rc, K_te, K_re each x N(1, ``std``), truncated at +-``clip`` std, per tool (coating
/ edge-preparation spread, e.g. Denkena & Biermann 2014): a sharp tool can cut with a worn
one's torque.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym.effects.base import Effect, EffectSpec


@dataclass(frozen=True)
class EdgeSpread(EffectSpec):
    """``std`` of each factor, truncated at +-``clip`` std."""

    enabled: bool = True
    std: float = 0.07
    clip: float = 3.0
    _spreads = ("std",)


class EdgeSpreadEffect(Effect):
    name = "edge_spread"
    spec_type = EdgeSpread
    tool_draws = {"edge_factors": (1.0, 1.0, 1.0, 1.0)}  # factors on K_tc, K_rc, K_te, K_re
    draw_rank = 1

    def draw(self, spec, rng, channels) -> dict:
        z = np.clip(rng.standard_normal(4), -spec.clip, spec.clip)
        return {"edge_factors": tuple(float(v) for v in 1.0 + spec.std * z)}

    def state(self, n, flutes, channels) -> dict:
        return {"edge_factors": np.ones((n, 4))}

    def coefficient_factors(self, spec, st):
        e = st.effects["edge_factors"]
        if np.all(e == 1.0):
            return None
        return {"K_tc": e[:, 0:1], "K_rc": e[:, 1:2], "K_te": e[:, 2:3], "K_re": e[:, 3:4]}

    def bound_draws(self, spec) -> dict:
        return {"edge_factors": (1 + spec.clip * spec.std,) * 4}


EFFECT = EdgeSpreadEffect()
