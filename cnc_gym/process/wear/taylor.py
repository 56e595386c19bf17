"""The extended Taylor tool life ``v T^n f^a a_p^b = C`` (``TaylorLaw``; eq. 4 of the package
docstring).
"""

from __future__ import annotations

from dataclasses import dataclass

from cnc_gym._util.validation import finite_scalar
from cnc_gym.process.wear._checks import _array, _number

#: Taylor speed exponent n for (coated) carbide tools: Groover, *Fundamentals of Modern
#: Manufacturing*, 4th ed., Table 23.2 (cemented/coated carbide, n = 0.25).
DEFAULT_SPEED_EXPONENT = 0.25


@dataclass(frozen=True)
class TaylorLaw:
    """Extended Taylor tool life ``v T^n f^a a_p^b = C`` (eq. 5.43 with feed and depth terms).

    Stored in reference form (SI): at (``speed_ref``, ``feed_ref``, ``depth_ref``) the life is
    ``life_ref``; elsewhere

        T = life_ref (v/v_ref)^(-1/n) (f/f_ref)^(-a/n) (a_p/a_p,ref)^(-b/n)

    which is eq. 4 solved for T (Groover 2010, eq. 23.4).

    Parameters
    ----------
    life_ref : float
        Tool life T at the reference conditions [s] (to the wear law's VB_lim), > 0.
    speed_ref, feed_ref, depth_ref : float
        Reference cutting speed [m/s], feed per tooth [m], depth of cut [m], > 0.
    n : float
        Speed exponent, > 0.
    feed_exponent, depth_exponent : float
        Exponents a, b of feed and depth, >= 0 (0 = life independent of it).
    """

    life_ref: float
    speed_ref: float
    feed_ref: float = 1e-3
    depth_ref: float = 1e-3
    n: float = DEFAULT_SPEED_EXPONENT
    feed_exponent: float = 0.0
    depth_exponent: float = 0.0

    def __post_init__(self):
        for name in ("life_ref", "speed_ref", "feed_ref", "depth_ref", "n"):
            object.__setattr__(self, name, _number(name, getattr(self, name), positive=True))
        for name in ("feed_exponent", "depth_exponent"):
            object.__setattr__(self, name, _number(name, getattr(self, name), nonnegative=True))

    @classmethod
    def from_handbook(cls, C: float, n: float, feed_exponent: float = 0.0, depth_exponent: float = 0.0) -> "TaylorLaw":
        """From handbook units: ``v [m/min] T [min]^n f [mm]^a a_p [mm]^b = C``.

        C is the cutting speed giving a 1-minute life at f = a_p = 1 mm (Groover 2010,
        sec. 23.1.2), so that point is the reference: T = 60 s at v = C/60 m/s, 1 mm, 1 mm.
        """
        C = finite_scalar("C", C, positive=True)
        return cls(
            life_ref=60.0,  # 1 min, by the definition of C
            speed_ref=C / 60.0,  # m/min -> m/s
            feed_ref=1e-3,  # 1 mm
            depth_ref=1e-3,  # 1 mm
            n=n,
            feed_exponent=feed_exponent,
            depth_exponent=depth_exponent,
        )

    @property
    def C(self) -> float:
        """Taylor constant in SI units: v [m/s] T [s]^n f [m]^a a_p [m]^b (eq. 4)."""
        return (
            self.speed_ref
            * self.life_ref**self.n
            * self.feed_ref**self.feed_exponent
            * self.depth_ref**self.depth_exponent
        )

    def conditions(self, cutting_speed=None, feed_per_tooth=None, depth_of_cut=None):
        """Validated (v, f, a_p) arrays; a ``None`` is the reference value."""
        v = self.speed_ref if cutting_speed is None else cutting_speed
        f = self.feed_ref if feed_per_tooth is None else feed_per_tooth
        ap = self.depth_ref if depth_of_cut is None else depth_of_cut
        return (
            _array("cutting_speed", v, positive=True),
            _array("feed_per_tooth", f, positive=True),
            _array("depth_of_cut", ap, positive=True),
        )

    def tool_life(self, cutting_speed=None, feed_per_tooth=None, depth_of_cut=None):
        """Tool life T [s] at the given conditions (broadcast; ``None`` = reference)."""
        v, f, ap = self.conditions(cutting_speed, feed_per_tooth, depth_of_cut)
        # eq. 4 solved for T
        return self.life_ref * (
            (v / self.speed_ref) ** (-1.0 / self.n)
            * (f / self.feed_ref) ** (-self.feed_exponent / self.n)
            * (ap / self.depth_ref) ** (-self.depth_exponent / self.n)
        )
