"""The flank wear law dVB/dt = R(v, f, a_p) h(VB) (``WearLaw``; eq. 1-3 of the package docstring),
integrated on its wear clock tau (the tabulated Phi^-1).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.integrate import cumulative_trapezoid

from cnc_gym.process.wear._checks import _array, _number
from cnc_gym.process.wear.measures import DEFAULT_VB_LIMIT, soh
from cnc_gym.process.wear.taylor import TaylorLaw

#: Phi^-1 is tabulated on VB in [0, TABLE_SPAN * VB_lim]; beyond, the rate is constant.
#: 8 x 0.3 mm = 2.4 mm covers every NASA measurement (max 1.53 mm, case 13).
TABLE_SPAN = 8.0
#: Table nodes; VB_k = VB_max (k / (N-1))^TABLE_POWER clusters them at small VB, where the
#: break-in term varies on the scale s_b >= VB_lim / 100 (see BREAK_IN_SCALE_RANGE).
TABLE_POINTS = 2049
TABLE_POWER = 3.0
#: Accelerated exponent m in [1, 4]: a law refuses m < 1; the box of the fit (``fit``).
ACCEL_EXPONENT_RANGE = (1.0, 4.0)


@dataclass(frozen=True)
class WearLaw:
    """Flank wear law dVB/dt = R(v, f, a_p) h(VB) (eq. 1-3 of the package docstring).

    Parameters
    ----------
    taylor : TaylorLaw
        Tool life to ``vb_limit``: the time to reach ``vb_limit`` at any constant
        conditions equals ``taylor.tool_life`` there, exactly.
    vb_limit : float
        Tool-life criterion VB_lim [m] (ISO 3685: 0.3 mm), > 0.
    break_in_gain : float
        g_b >= 0: the rate of a fresh edge is (1 + g_b + ...) x the steady rate.
    break_in_scale : float
        s_b > 0 [m]: VB over which the break-in term decays by 1/e.
    accel_gain : float
        g_a >= 0: extra rate at VB = VB_lim in units of the steady rate.
    accel_exponent : float
        m >= 1: growth of the accelerated term with VB / VB_lim.
    break_in_amplitude : float
        A_b >= 0 [m]: the break-in rate (1 + g_b) R is kept until VB = A_b and decays over
        s_b after it (eq. 2). 0 (default) = the plain exponential break-in.
    """

    taylor: TaylorLaw
    vb_limit: float = DEFAULT_VB_LIMIT
    break_in_gain: float = 0.0
    break_in_scale: float = 0.1 * DEFAULT_VB_LIMIT
    accel_gain: float = 0.0
    accel_exponent: float = 1.0
    break_in_amplitude: float = 0.0
    _grid: np.ndarray = field(init=False, repr=False, compare=False)
    _clock: np.ndarray = field(init=False, repr=False, compare=False)
    _clock_limit: float = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.taylor, TaylorLaw):
            raise ValueError(f"taylor must be a TaylorLaw, got {self.taylor!r}")
        set_ = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        set_("vb_limit", _number("vb_limit", self.vb_limit, positive=True))
        set_("break_in_gain", _number("break_in_gain", self.break_in_gain, nonnegative=True))
        set_("break_in_scale", _number("break_in_scale", self.break_in_scale, positive=True))
        set_("accel_gain", _number("accel_gain", self.accel_gain, nonnegative=True))
        set_("break_in_amplitude", _number("break_in_amplitude", self.break_in_amplitude, nonnegative=True))
        m = _number("accel_exponent", self.accel_exponent, positive=True)
        if m < ACCEL_EXPONENT_RANGE[0]:
            raise ValueError(f"accel_exponent must be >= {ACCEL_EXPONENT_RANGE[0]}, got {m}")
        set_("accel_exponent", m)
        grid = TABLE_SPAN * self.vb_limit * np.linspace(0.0, 1.0, TABLE_POINTS) ** TABLE_POWER
        if 0.0 < self.break_in_amplitude < grid[-1]:  # a node at the kink of h (eq. 2) keeps
            grid = np.union1d(grid, [self.break_in_amplitude])  # the trapezoid 2nd order there
        clock = cumulative_trapezoid(1.0 / self.shape(grid), grid, initial=0.0)  # Phi^-1, eq. 3
        set_("_grid", grid)
        set_("_clock", clock)
        set_("_clock_limit", float(np.interp(self.vb_limit, grid, clock)))  # H of eq. 3

    # ------------------------------------------------------------------ shape and clock
    def shape(self, vb):
        """h(VB) of eq. 2 (dimensionless, >= 1), without the hold past the table end."""
        vb = np.asarray(vb, dtype=float)
        past_run_in = np.maximum(vb - self.break_in_amplitude, 0.0)  # 0 until VB = A_b, eq. 2
        return (
            1.0
            + self.break_in_gain * np.exp(-past_run_in / self.break_in_scale)
            + self.accel_gain * (vb / self.vb_limit) ** self.accel_exponent
        )  # eq. 2

    def with_shape(self, break_in_factor: float = 1.0, accel_factor: float = 1.0) -> "WearLaw":
        """A law with the same Taylor life and a scaled shape: per-tool wear-curve variation.

        g_b and A_b are multiplied by ``break_in_factor`` (a harsher or milder run-in), g_a by
        ``accel_factor`` (an earlier or later accelerated stage); s_b, m, VB_lim and the
        Taylor law are kept. R = H / T is recomputed from the new shape (eq. 3), so the time
        to VB_lim at any constant conditions is still ``taylor.tool_life`` exactly; VB at a
        given fraction of the life changes (unless the scaled terms are 0). Factors >= 0;
        (1, 1) returns an equal law.
        """
        kb = _number("break_in_factor", break_in_factor, nonnegative=True)
        ka = _number("accel_factor", accel_factor, nonnegative=True)
        return replace(
            self,
            break_in_gain=self.break_in_gain * kb,
            break_in_amplitude=self.break_in_amplitude * kb,
            accel_gain=self.accel_gain * ka,
        )

    @property
    def vb_table_end(self) -> float:
        """VB [m] past which the rate is held constant (TABLE_SPAN x VB_lim)."""
        return float(self._grid[-1])

    @property
    def clock_to_limit(self) -> float:
        """H = Phi^-1(VB_lim) [m] (eq. 3): wear-clock time from a fresh edge to VB_lim."""
        return self._clock_limit

    def clock(self, vb):
        """Phi^-1(VB) [m]: wear-clock time to reach VB from a fresh edge (linear past the table)."""
        vb = _array("vb", vb, nonnegative=True)
        end = self._grid[-1]
        past = self._clock[-1] + (vb - end) / self.shape(end)  # constant rate past the table
        return np.where(vb <= end, np.interp(vb, self._grid, self._clock), past)

    def vb_at_clock(self, tau):
        """Phi(tau) [m]: VB after wear-clock time tau >= 0 (inverse of :meth:`clock`)."""
        tau = _array("tau", tau, nonnegative=True)
        end = self._clock[-1]
        past = self._grid[-1] + (tau - end) * self.shape(self._grid[-1])
        return np.where(tau <= end, np.interp(tau, self._clock, self._grid), past)

    def clock_rate(self, cutting_speed=None, feed_per_tooth=None, depth_of_cut=None, rate_multiplier=1.0):
        """R [m/s] of eq. 3: d tau / dt = k H / T(v, f, a_p), k = ``rate_multiplier``."""
        k = _array("rate_multiplier", rate_multiplier, positive=True)
        return k * self._clock_limit / self.taylor.tool_life(cutting_speed, feed_per_tooth, depth_of_cut)  # eq. 3

    # ------------------------------------------------------------------ public evaluation
    def tool_life(self, cutting_speed=None, feed_per_tooth=None, depth_of_cut=None, rate_multiplier=1.0):
        """Time [s] from a fresh edge to VB_lim at constant conditions (= Taylor life / k)."""
        k = _array("rate_multiplier", rate_multiplier, positive=True)
        return self.taylor.tool_life(cutting_speed, feed_per_tooth, depth_of_cut) / k

    def rate(self, vb, cutting_speed=None, feed_per_tooth=None, depth_of_cut=None, rate_multiplier=1.0):
        """dVB/dt [m/s] at wear ``vb`` (eq. 1); held constant past :attr:`vb_table_end`."""
        vb = _array("vb", vb, nonnegative=True)
        r = self.clock_rate(cutting_speed, feed_per_tooth, depth_of_cut, rate_multiplier)
        return r * self.shape(np.minimum(vb, self._grid[-1]))  # eq. 1

    def advance(self, vb, dt, cutting_speed=None, feed_per_tooth=None, depth_of_cut=None, rate_multiplier=1.0):
        """VB [m] after cutting for ``dt`` [s] at the given conditions, from wear ``vb``.

        Exact for conditions constant over the step: Phi(Phi^-1(VB) + R dt). Batched: all
        arguments broadcast (e.g. N tools with their own conditions and multipliers).
        """
        dt = _array("dt", dt, nonnegative=True)
        r = self.clock_rate(cutting_speed, feed_per_tooth, depth_of_cut, rate_multiplier)
        return self.vb_at_clock(self.clock(vb) + r * dt)

    def vb(self, time, cutting_speed=None, feed_per_tooth=None, depth_of_cut=None, rate_multiplier=1.0):
        """VB [m] of a fresh edge after cutting ``time`` [s] at constant conditions.

        With no conditions given: at the Taylor law's reference conditions (what
        :func:`fit_wear_law` fits).
        """
        t = _array("time", time, nonnegative=True)
        return self.vb_at_clock(self.clock_rate(cutting_speed, feed_per_tooth, depth_of_cut, rate_multiplier) * t)

    def time_to(self, vb_target, cutting_speed=None, feed_per_tooth=None, depth_of_cut=None, rate_multiplier=1.0):
        """Cutting time [s] for a fresh edge to reach ``vb_target`` at constant conditions."""
        tau = self.clock(vb_target)
        return tau / self.clock_rate(cutting_speed, feed_per_tooth, depth_of_cut, rate_multiplier)

    def soh(self, vb):
        """State of health 1 - VB / VB_lim (see :func:`soh`)."""
        return soh(vb, self.vb_limit)

    def to_dict(self) -> dict:
        """Plain numbers (SI) for JSON output."""
        t = self.taylor
        return {
            "vb_limit_m": self.vb_limit,
            "break_in_gain": self.break_in_gain,
            "break_in_scale_m": self.break_in_scale,
            "accel_gain": self.accel_gain,
            "accel_exponent": self.accel_exponent,
            "break_in_amplitude_m": self.break_in_amplitude,
            "taylor": {
                "life_ref_s": t.life_ref,
                "speed_ref_m_per_s": t.speed_ref,
                "feed_ref_m": t.feed_ref,
                "depth_ref_m": t.depth_ref,
                "n": t.n,
                "feed_exponent": t.feed_exponent,
                "depth_exponent": t.depth_exponent,
            },
        }


_SHAPE_NAMES = ("break_in_gain", "break_in_scale", "accel_gain", "accel_exponent", "break_in_amplitude")
