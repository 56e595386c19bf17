"""The hazard of a sudden edge failure, one model for chipping and the maintenance env's breakage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import finite_scalar

#: exp(50) x any base above 2e-22 exceeds probability 1.
MAX_HAZARD_EXPONENT = 50.0


@dataclass(frozen=True)
class EdgeHazard:
    """Per-pass probability of a sudden edge failure at wear ratio r = VB / VB_lim:
    p(r) = min(base exp(growth (r - 1)), 1) -- ``base`` at the limit, x e every 1/growth of
    VB_lim past it. One model for chipping (simulator) and breakage (maintenance env)."""

    base: float = 0.002
    growth: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "base", finite_scalar("base", self.base, nonnegative=True))
        object.__setattr__(self, "growth", finite_scalar("growth", self.growth, nonnegative=True))
        if self.base > 1.0:
            raise ValueError(f"base must be a probability, got {self.base}")

    def probability(self, wear_ratio):
        r = np.asarray(wear_ratio, dtype=float)
        # the exponent is capped where p is 1 anyway (no overflow for a tool far past its limit)
        return np.minimum(self.base * np.exp(np.minimum(self.growth * (r - 1.0), MAX_HAZARD_EXPONENT)), 1.0)
