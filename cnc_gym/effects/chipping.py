"""Edge chipping: after each pass a chip with a hazard at the pass's wear ratio; a chip adds
U(``jump_range``) [m] of flank wear to one random flute (ISO 8688-2:1989 counts chipping as a
tool-life criterion). The tool's VB (its SOH truth) is the largest flute's: a sudden
flute-to-flute imbalance."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from cnc_gym.effects.base import Effect, EffectSpec
from cnc_gym.effects.hazard import EdgeHazard


@dataclass(frozen=True)
class Chipping(EffectSpec):
    """``jump_range`` [m] of a chip; ``hazard`` an :class:`EdgeHazard`."""

    enabled: bool = True
    jump_range: tuple = (20e-6, 60e-6)
    hazard: EdgeHazard = EdgeHazard(base=0.005, growth=8.0)
    _ranges = ("jump_range",)
    _spreads = ("jump_range",)

    def __post_init__(self) -> None:
        if not isinstance(self.hazard, EdgeHazard):
            raise ValueError(f"hazard must be an EdgeHazard, got {self.hazard!r}")
        super().__post_init__()

    def scaled(self, factor: float):
        out = super().scaled(factor)
        return replace(out, hazard=EdgeHazard(min(self.hazard.base * factor, 1.0), self.hazard.growth))


class ChippingEffect(Effect):
    name = "chipping"
    spec_type = Chipping
    pass_draws = ("chips",)

    def state(self, n, flutes, channels) -> dict:
        return {"chips": np.zeros(n, dtype=np.int64)}  # chipping events of the tool

    def after_pass(self, spec, st, rngs, duration) -> None:
        """A chip with the hazard at the pass's wear ratio (one uniform per machine), on a
        random flute, of a random size."""
        p = spec.hazard.probability(st.vb_max / st.vb_limit)
        chips = st.effects["chips"]
        for k in range(st.n):
            if rngs[k].uniform() < p[k]:
                flute = rngs[k].integers(st.flute_wear.shape[1])
                st.flute_wear[k, flute] += rngs[k].uniform(*spec.jump_range)
                chips[k] += 1

    def pass_info(self, st) -> dict:
        return {"chips": int(st.effects["chips"][0])}

    def bound_state(self, spec, st) -> None:
        st.flute_wear[0, 0] = 2 * spec.jump_range[1]


EFFECT = ChippingEffect()
