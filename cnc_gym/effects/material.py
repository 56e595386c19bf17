"""Work-material strength per part: batches of blanks (EN ISO 683-1: C45 R_m 570-720 MPa).

Each batch of ``batch_parts`` blanks has a strength factor ~ U(``batch_range``) about the
grade's 645 MPa mid-range, each blank x U(1 -+ ``part_spread``) within its batch; a new tool
starts a new batch at its next part. The factor scales every cutting and edge coefficient and
the wear-land stress (a harder grade of the same material), as the episode's strength draw
does: the cutting level steps between batches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym.effects.base import Effect, EffectSpec

#: The coefficients a blank's strength scales (all of them, and the wear-land stress).
SCALED = ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae", "flank_stress")


@dataclass(frozen=True)
class MaterialBatches(EffectSpec):
    """``part_spread`` (+- share), ``batch_range`` (strength factors), ``batch_parts``."""

    enabled: bool = True
    part_spread: float = 0.03
    batch_range: tuple = (570.0 / 645.0, 720.0 / 645.0)
    batch_parts: float = 50
    _ranges = ("batch_range",)
    _spreads = ("part_spread", "batch_range")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.batch_parts != int(self.batch_parts) or self.batch_parts < 1:
            raise ValueError(f"batch_parts must be a positive integer, got {self.batch_parts!r}")
        object.__setattr__(self, "batch_parts", int(self.batch_parts))


class MaterialEffect(Effect):
    name = "material"
    spec_type = MaterialBatches
    pass_draws = ("part_strength", "batch_strength")

    def state(self, n, flutes, channels) -> dict:
        return {"strength": np.ones(n),  # strength factor of the part on the machine
                "batch_strength": np.ones(n),  # strength factor of the current batch of blanks
                "batch_left": np.zeros(n, dtype=np.int64)}  # blanks left in the current batch

    def before_pass(self, spec, st, rngs) -> None:
        """The part's blank: its batch's strength x its own; a new batch when the last one
        is used up. Draws from each machine's Generator."""
        strength, batch, left = st.effects["strength"], st.effects["batch_strength"], st.effects["batch_left"]
        for k in range(st.n):
            if left[k] <= 0:
                batch[k] = rngs[k].uniform(*spec.batch_range)
                left[k] = spec.batch_parts
            strength[k] = batch[k] * rngs[k].uniform(1.0 - spec.part_spread, 1.0 + spec.part_spread)
            left[k] -= 1

    def coefficient_factors(self, spec, st):
        s = st.effects["strength"]
        if np.all(s == 1.0):
            return None
        return {name: s[:, None] for name in SCALED}

    def pass_info(self, st) -> dict:
        return {"part_strength": float(st.effects["strength"][0]), "batch_strength": float(st.effects["batch_strength"][0])}

    def bound_strength(self, spec) -> float:
        return spec.batch_range[1] * (1 + spec.part_spread)


EFFECT = MaterialEffect()
