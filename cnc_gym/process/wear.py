"""Flank wear VB as the hidden state of the tool (thesis sec. 5.3, eq. 5.43-5.44, extended).

The thesis introduces Taylor's law ``V_t t^n = C1`` (eq. 5.43) and then a wear indicator
``tool_wear = 1.2 V_t t^n`` (eq. 5.44), kept here as :func:`thesis_tool_wear` for the
``thesis`` model only. The state of the twin is the flank wear land width VB [m] with a
wear-rate law

    dVB/dt = R(v, f, a_p) * h(VB)                                                  (1)
    h(VB)  = 1 + g_b exp(-max(VB - A_b, 0) / s_b) + g_a (VB / VB_lim)^m            (2)

h has a break-in term (fast initial wear of a fresh edge), the constant steady term 1 and a
growing accelerated term -- the three stages of the classical flank wear curve (Trent &
Wright, *Metal Cutting*, 4th ed., 2000, sec. 7.3; ISO 3685:1993 Annex G). The break-in
keeps the fresh-edge rate (1 + g_b) R until the land has grown to the break-in amplitude
A_b, then decays over s_b: a run-in that saturates at an amplitude, as in the transient
(running-in) wear law W = W_0 (1 - exp(-t/t_0)) + k t of Queener, Smith & Mitchell,
"Transient wear of machine parts", Wear 8 (1965) 391-400 (cited from memory), whose
amplitude W_0 and duration t_0 are independent. A_b = 0 (the default) is the plain
exponential break-in g_b exp(-VB/s_b), whose amplitude s_b ln(1 + g_b) and duration
~ s_b / R are tied together (a fast ~0.1 mm break-in needs g_b ~ e^25).
R is set so that the time to VB_lim is the extended-Taylor tool life T(v, f, a_p):

    R = H / T(v, f, a_p),   H = integral_0^VB_lim dVB / h(VB)                      (3)
    v T^n f^a a_p^b = C      (extended Taylor law, eq. 5.43 with feed and depth)   (4)

(Taylor, "On the art of cutting metals", Trans. ASME 28, 1907; extended form: Groover,
*Fundamentals of Modern Manufacturing*, 4th ed., 2010, eq. 23.4.)

Integration uses a *wear clock* tau with d tau = R dt, so VB = Phi(tau) with
Phi^-1(VB) = integral_0^VB dv / h(v). Phi^-1 is tabulated once per law (cumulative
trapezoid on a fine VB grid, plus a node at A_b); ``np.interp`` evaluates Phi and Phi^-1 as
exact inverses of each other, so a step under changing conditions is tau += R dt and is exact and cheap.
Past the table end (``TABLE_SPAN`` x VB_lim) the rate is held at its value there.

Tool-to-tool shape variation: :meth:`WearLaw.with_shape` scales the break-in (g_b, A_b) and
the accelerated gain g_a; R is recomputed from the new H (eq. 3), so the life to VB_lim
stays Taylor's exactly while the curve between 0 and VB_lim changes.

Units: SI inside -- VB [m], time [s], cutting speed [m/s], feed per tooth [m],
depth of cut [m]. Every method broadcasts over a leading batch axis (N tools).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Mapping, Sequence

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.optimize import least_squares

from cnc_gym._util.validation import finite_scalar

#: ISO 3685:1993 sec. 7.2: tool-life criterion VB_B = 0.3 mm (uniform flank wear, carbide).
DEFAULT_VB_LIMIT = 0.3e-3
#: Taylor speed exponent n for (coated) carbide tools: Groover, *Fundamentals of Modern
#: Manufacturing*, 4th ed., Table 23.2 (cemented/coated carbide, n = 0.25).
DEFAULT_SPEED_EXPONENT = 0.25
#: Phi^-1 is tabulated on VB in [0, TABLE_SPAN * VB_lim]; beyond, the rate is constant.
#: 8 x 0.3 mm = 2.4 mm covers every NASA measurement (max 1.53 mm, case 13).
TABLE_SPAN = 8.0
#: Table nodes; VB_k = VB_max (k / (N-1))^TABLE_POWER clusters them at small VB, where the
#: break-in term varies on the scale s_b >= VB_lim / 100 (see BREAK_IN_SCALE_RANGE).
TABLE_POINTS = 2049
TABLE_POWER = 3.0

#: Thesis eq. 5.44: tool_wear = 1.2 V_t t^n, n = 0.18 ("according to the range of values
#: present in the literature").
THESIS_WEAR_GAIN = 1.2
THESIS_TAYLOR_EXPONENT = 0.18

#: Bounds of the fit (design choices, not data): break-in/accelerated gains in [0, 20]
#: (up to 21x the steady rate), break-in scale in [VB_lim/100, VB_lim], break-in amplitude
#: A_b in [0, VB_lim] (a run-in longer than the whole life is not a run-in), accelerated
#: exponent in [1, 4] (a larger m blows VB up almost vertically just past the data: with
#: m > 1 the accelerated term reaches infinite VB in finite time), tool life in
#: [t_max/100, 100 t_max] of the fitted series, extended-Taylor feed/depth exponents a, b
#: in [0, 1] (life falls with feed and depth; Groover Table 23.2 and sec. 23.1.2 give a, b
#: well below 1 for carbide).
GAIN_MAX = 20.0
#: Break-in gain bound: the data demand more than GAIN_MAX. NASA case 2 (cast iron) wears
#: 0.08 mm in the first 3 min and then ~0.001 mm/min from 9 to 22 min (0.14 -> 0.15 mm),
#: i.e. a fresh-edge rate >= 27x the steady one; case 3: 0.13 mm in 3 min, then flat to
#: 9 min. 100 leaves a margin above that (the first release used GAIN_MAX = 20).
BREAK_IN_GAIN_MAX = 100.0
BREAK_IN_SCALE_RANGE = (0.01, 1.0)  # x VB_lim
BREAK_IN_AMPLITUDE_RANGE = (0.0, 1.0)  # x VB_lim
ACCEL_EXPONENT_RANGE = (1.0, 4.0)
LIFE_RANGE = 100.0
TAYLOR_EXPONENT_MAX = 1.0
#: Robust loss: soft-L1 with scale 0.1 VB_lim (= 0.03 mm, about the spread of repeated
#: microscope readings in the NASA data, e.g. case 1 runs 8-10: 0.29, 0.28, 0.29 mm).
ROBUST_SCALE = 0.1
#: Starting shapes (g_b, s_b/VB_lim, g_a, m) of the multi-start fit (the first three are
#: the first release's; the fourth is a fast break-in with a sharp late rise), each tried
#: with every break-in amplitude of FIT_AMPLITUDE_STARTS (x VB_lim: none, ~30 um, ~0.1 mm)
#: when A_b is fitted.
FIT_STARTS = ((1.0, 0.2, 0.5, 3.0), (5.0, 0.05, 0.2, 4.0), (0.2, 0.3, 2.0, 2.0), (50.0, 0.02, 5.0, 3.5))
FIT_AMPLITUDE_STARTS = (0.0, 0.1, 0.35)
#: Weak prior of the shape fit (ridge regression toward the middle of the box): each shape
#: coordinate z of the fit (g_b, ln s_b, g_a, m, A_b/VB_lim) adds the residual
#: w (z - z_mid) / z_halfwidth, so a coordinate at its bound costs as much as one VB residual
#: of w VB_lim = 0.03 mm (= ROBUST_SCALE). It decides the directions the data do not
#: identify (a handful of series at few conditions: e.g. NASA steel, 3 usable conditions,
#: where the unregularised fit runs to s_b = VB_lim and m = 4), instead of leaving them on
#: a bound. Tikhonov regularisation, i.e. a MAP estimate with a Gaussian prior (Hastie,
#: Tibshirani & Friedman, *The Elements of Statistical Learning*, 2nd ed., 2009, sec. 3.4.1).
#: Default of :func:`fit_wear_conditions`; :func:`fit_wear_law` (one densely measured
#: curve, where the data identify the shape) defaults to 0.
SHAPE_PRIOR_WEIGHT = 0.1
#: A series needs at least one point more than free parameters (one residual d.o.f.).
MIN_EXTRA_POINTS = 1


# --------------------------------------------------------------------------- validation

def _number(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A real scalar parameter; refuses bools and strings (``float("2")`` would accept them)."""
    if isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    return finite_scalar(name, value, positive=positive, nonnegative=nonnegative)


def _array(name: str, value, *, positive: bool = False, nonnegative: bool = False) -> np.ndarray:
    """``value`` as a float array, or ``ValueError`` naming ``name`` and the bad value."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be real numbers, got {value!r}") from None
    bad = ~np.isfinite(arr)
    if bad.any():
        raise ValueError(f"{name} must be finite, got {arr[bad].flat[0]!r}")
    if positive and (arr <= 0).any():
        raise ValueError(f"{name} must be positive, got {arr[arr <= 0].flat[0]!r}")
    if nonnegative and (arr < 0).any():
        raise ValueError(f"{name} must be non-negative, got {arr[arr < 0].flat[0]!r}")
    return arr


# --------------------------------------------------------------------------- thesis and SOH

def thesis_tool_wear(cutting_speed, time, n: float = THESIS_TAYLOR_EXPONENT, gain: float = THESIS_WEAR_GAIN):
    """The thesis's wear indicator ``tool_wear = gain * V_t * t^n`` (eq. 5.44).

    Kept only for the ``thesis`` model. The thesis plugs V_t and t in "as they are", so the
    result has units of speed x time^n and no physical meaning (it is not a length and does
    not vanish on the Taylor curve); it is used as a dimensionless force factor in eq. 5.45.
    Batched: ``cutting_speed`` and ``time`` broadcast.
    """
    v = _array("cutting_speed", cutting_speed, nonnegative=True)
    t = _array("time", time, nonnegative=True)
    n = finite_scalar("n", n, positive=True)
    gain = finite_scalar("gain", gain)
    return gain * v * t**n  # eq. 5.44


def soh(vb, vb_limit: float = DEFAULT_VB_LIMIT):
    """State of health ``1 - VB / VB_lim``: 1 for a fresh edge, 0 at the tool-life criterion.

    Not clipped: a tool worn past the criterion has a negative SOH. ``vb_limit`` defaults to
    ISO 3685's 0.3 mm. Batched over ``vb``.
    """
    vb = _array("vb", vb, nonnegative=True)
    vb_limit = finite_scalar("vb_limit", vb_limit, positive=True)
    return 1.0 - vb / vb_limit


def first_crossing_time(time, vb, level: float) -> float | None:
    """First time a measured series reaches ``level``, by linear interpolation; None if never.

    Used for the measured "time to VB = 0.3 mm" of a test series. ``time`` must increase.
    """
    t = _array("time", time)
    y = _array("vb", vb)
    level = finite_scalar("level", level)
    if t.ndim != 1 or t.shape != y.shape:
        raise ValueError(f"time and vb must be 1-D of equal length, got {t.shape} and {y.shape}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError(f"time must be strictly increasing, got {t.tolist()}")
    above = np.nonzero(y >= level)[0]
    if above.size == 0:
        return None
    k = int(above[0])
    if k == 0:
        return float(t[0])
    # linear interpolation between the last point below and the first at/above the level
    return float(t[k - 1] + (level - y[k - 1]) * (t[k] - t[k - 1]) / (y[k] - y[k - 1]))


#: Life fractions of the three stages in :func:`stage_slopes` (issue 24's measure): the
#: break-in over the first 5 % of the life, the steady stage over 40-60 %, the end over the
#: last 15 % (the stages of ISO 8688-2 / Trent & Wright 2000 sec. 7.3 read off a curve).
BREAK_IN_WINDOW = (0.0, 0.05)
STEADY_WINDOW = (0.4, 0.6)
END_WINDOW = (0.85, 1.0)


def stage_slopes(time, vb, level: float = DEFAULT_VB_LIMIT) -> dict:
    """Mean wear rates of the three stages of one curve, and their ratios to the steady rate.

    The life L is the first time ``vb`` reaches ``level`` (linear interpolation, as
    :func:`first_crossing_time`); the rate of a window (a, b) of life fractions is
    (VB(b L) - VB(a L)) / ((b - a) L), VB linearly interpolated in ``time`` from the curve's
    start (time[0], the tool's first reading; a worn-in initial VB counts as it is).
    Returns {"life", "break_in_rate", "steady_rate", "end_rate", "break_in_ratio",
    "end_ratio"} (SI: s, m/s); ``ValueError`` if the curve never reaches ``level`` or its
    steady rate is not positive.
    """
    t = _array("time", time)
    y = _array("vb", vb)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"time must be 1-D with at least 2 points, got shape {t.shape}")
    life_end = first_crossing_time(t, y, level)
    if life_end is None:
        raise ValueError(f"vb never reaches level={level} (max {float(np.max(y))})")
    t0 = float(t[0])
    life = life_end - t0
    if life <= 0:
        raise ValueError(f"vb starts at or above level={level}: no life to split into stages")
    at = lambda frac: float(np.interp(t0 + frac * life, t, y))  # noqa: E731
    rate = lambda w: (at(w[1]) - at(w[0])) / ((w[1] - w[0]) * life)  # noqa: E731
    steady = rate(STEADY_WINDOW)
    if steady <= 0:
        raise ValueError(f"the steady rate (life fractions {STEADY_WINDOW}) is {steady}, not positive")
    b, e = rate(BREAK_IN_WINDOW), rate(END_WINDOW)
    return {"life": life, "break_in_rate": b, "steady_rate": steady, "end_rate": e,
            "break_in_ratio": b / steady, "end_ratio": e / steady}


# --------------------------------------------------------------------------- Taylor law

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


# --------------------------------------------------------------------------- wear law

@dataclass(frozen=True)
class WearLaw:
    """Flank wear law dVB/dt = R(v, f, a_p) h(VB) (eq. 1-3 of this module).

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


# --------------------------------------------------------------------------- fitting

@dataclass(frozen=True)
class WearSeries:
    """A measured VB series of one tool at constant conditions.

    ``time`` strictly increasing, >= 0 (any consistent unit; SI = s); ``vb`` [m], >= 0,
    no NaN (drop unmeasured points first); conditions in SI, > 0.
    """

    time: np.ndarray
    vb: np.ndarray
    cutting_speed: float = 1.0
    feed_per_tooth: float = 1.0
    depth_of_cut: float = 1.0
    label: str = ""

    def __post_init__(self):
        t = _array("time", self.time, nonnegative=True)
        y = _array("vb", self.vb, nonnegative=True)
        if t.ndim != 1 or y.shape != t.shape:
            raise ValueError(f"time and vb must be 1-D of equal length, got shapes {t.shape} and {y.shape}")
        if t.size < 1:
            raise ValueError("time must hold at least one point, got an empty series")
        if t.size > 1 and np.any(np.diff(t) <= 0):
            raise ValueError(f"time must be strictly increasing, got {t.tolist()}")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "vb", y)
        for name in ("cutting_speed", "feed_per_tooth", "depth_of_cut"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))


_SHAPE_NAMES = ("break_in_gain", "break_in_scale", "accel_gain", "accel_exponent", "break_in_amplitude")


def _geomean(values) -> float:
    return float(np.exp(np.mean(np.log(np.asarray(values, dtype=float)))))


def _fit(
    groups: Mapping[str, Sequence[WearSeries]],
    *,
    vb_limit: float,
    speed_exponent: float,
    fit_shape: bool,
    fit_exponents: bool,
    share_exponents: bool,
    fit_amplitude: bool = True,
    prior_weight: float = 0.0,
    fixed_shape: Mapping[str, float] | None = None,
    fixed_exponents: tuple[float, float] = (0.0, 0.0),
    shared_shape: Sequence[str] = (),
    held_shape: Mapping[str, Mapping[str, float]] | None = None,
) -> dict[str, WearLaw]:
    """Least-squares fit of wear laws, one per group, to the groups' series (soft-L1 loss).

    Per group: log tool life at the group's reference conditions (geometric means), and if
    ``fit_shape`` the shape (g_b, log s_b, g_a, m, and A_b / VB_lim if ``fit_amplitude``,
    else A_b = 0: the 4-parameter family); the shape coordinates named in ``shared_shape``
    are one value for every group; ``held_shape[group]`` holds named shape parameters of a
    group at given values (natural units: s_b and A_b in m), the rest fitted. Extended-Taylor exponents a, b (as rate exponents a/n,
    b/n) are fitted if ``fit_exponents``, shared by all groups or per group.
    """
    vb_limit = _number("vb_limit", vb_limit, positive=True)
    n = _number("speed_exponent", speed_exponent, positive=True)
    if not isinstance(fit_amplitude, (bool, np.bool_)):
        raise ValueError(f"fit_break_in_amplitude must be True or False, got {fit_amplitude!r}")
    prior_weight = _number("shape_prior_weight", prior_weight, nonnegative=True)
    coords = _SHAPE_NAMES if fit_amplitude else _SHAPE_NAMES[:4]
    if isinstance(shared_shape, (str, bytes)) or shared_shape is None:
        raise ValueError(f"shared_shape must be a sequence of shape parameter names, got {shared_shape!r}")
    try:
        shared_shape = tuple(shared_shape)
    except TypeError:
        raise ValueError(f"shared_shape must be a sequence of shape parameter names, got {shared_shape!r}") from None
    if any(name not in coords for name in shared_shape):
        raise ValueError(f"shared_shape must name shape parameters of the fit {coords}, got {shared_shape!r}")
    shared = tuple(name for name in coords if name in shared_shape) if fit_shape else ()
    names = list(groups)
    if held_shape is not None and not isinstance(held_shape, Mapping):
        raise ValueError(f"held_shape must map group names to {{parameter: value}}, got {held_shape!r}")
    held = {}
    for g in names:
        values = (held_shape or {}).get(g, {})
        if not isinstance(values, Mapping):
            raise ValueError(f"held_shape[{g!r}] must map shape parameters to values, got {values!r}")
        clash = [c for c in values if c not in coords or c in shared]
        if clash:
            raise ValueError(f"held_shape[{g!r}] may hold the unshared shape parameters {coords}, got {clash}")
        held[g] = {c: _number(f"held_shape[{g!r}][{c!r}]", v, positive=c == "break_in_scale", nonnegative=c != "break_in_scale")
                   for c, v in values.items()}
    unknown = sorted(set(held_shape or {}) - set(names))
    if unknown:
        raise ValueError(f"held_shape names groups {unknown} that are not fitted ({names})")
    own = {g: tuple(c for c in coords if c not in shared and c not in held[g]) if fit_shape else () for g in names}
    refs, life0, life_bounds = {}, {}, {}
    for g in names:
        series = list(groups[g])
        if not series:
            raise ValueError(f"group {g!r} has no series")
        refs[g] = tuple(_geomean([getattr(s, a) for s in series]) for a in ("cutting_speed", "feed_per_tooth", "depth_of_cut"))
        t_max = max(float(s.time[-1]) for s in series)
        if t_max <= 0:
            raise ValueError(f"time must span a positive interval, got t_max = {t_max}")
        y_max = max(float(s.vb.max()) for s in series)
        if y_max <= 0:
            raise ValueError(f"vb must have a positive measurement, got max vb = {y_max}")
        # crude life guess: linear wear to the limit
        life0[g] = float(np.clip(t_max * vb_limit / y_max, t_max / LIFE_RANGE * 1.01, t_max * LIFE_RANGE * 0.99))
        life_bounds[g] = (np.log(t_max / LIFE_RANGE), np.log(t_max * LIFE_RANGE))

    # the fit's coordinates of a shape parameter (g_b, ln s_b, g_a, m, A_b / VB_lim) and their box
    box = {"break_in_gain": (0.0, BREAK_IN_GAIN_MAX),
           "break_in_scale": tuple(np.log(np.array(BREAK_IN_SCALE_RANGE) * vb_limit)),
           "accel_gain": (0.0, GAIN_MAX), "accel_exponent": ACCEL_EXPONENT_RANGE,
           "break_in_amplitude": BREAK_IN_AMPLITUDE_RANGE}
    # layout of x: per group [log life, own shape...], then the shared shape, then the exponents
    starts_at = np.cumsum([0] + [1 + len(own[g]) for g in names])
    n_exp = (2 if share_exponents else 2 * len(names)) if fit_exponents else 0
    shared_at = int(starts_at[-1])
    exp_at = shared_at + len(shared)
    n_free = exp_at + n_exp
    n_points = sum(s.time.size for g in names for s in groups[g])
    if n_points < n_free + MIN_EXTRA_POINTS:
        raise ValueError(
            f"time has {n_points} points, need at least {n_free + MIN_EXTRA_POINTS} to fit {n_free} parameters"
        )
    lo, hi = [], []
    for g in names:
        lo.append(life_bounds[g][0])
        hi.append(life_bounds[g][1])
        lo += [box[c][0] for c in own[g]]
        hi += [box[c][1] for c in own[g]]
    lo += [box[c][0] for c in shared]
    hi += [box[c][1] for c in shared]
    lo += [0.0] * n_exp
    hi += [TAYLOR_EXPONENT_MAX / n] * n_exp
    lo, hi = np.array(lo), np.array(hi)

    def coordinate(x, j, name):
        """Shape coordinate ``name`` of group j in x (or held)."""
        g = names[j]
        if name in held[g]:
            value = held[g][name]
            return np.log(value) if name == "break_in_scale" else value / vb_limit if name == "break_in_amplitude" else value
        if name in shared:
            return x[shared_at + shared.index(name)]
        return x[starts_at[j] + 1 + own[g].index(name)]

    def unpack(x):
        laws = {}
        for j, g in enumerate(names):
            life = np.exp(x[starts_at[j]])
            if fit_shape:
                z = {c: coordinate(x, j, c) for c in coords}
                shape = {"break_in_gain": z["break_in_gain"], "break_in_scale": np.exp(z["break_in_scale"]),
                         "accel_gain": z["accel_gain"], "accel_exponent": z["accel_exponent"],
                         "break_in_amplitude": z["break_in_amplitude"] * vb_limit if fit_amplitude else 0.0}
            else:
                shape = dict(fixed_shape)
            if fit_exponents:
                e = exp_at + (0 if share_exponents else 2 * j)
                p_f, p_ap = x[e], x[e + 1]
            else:
                p_f, p_ap = fixed_exponents[0] / n, fixed_exponents[1] / n
            v0, f0, ap0 = refs[g]
            taylor = TaylorLaw(life, v0, f0, ap0, n=n, feed_exponent=p_f * n, depth_exponent=p_ap * n)
            laws[g] = WearLaw(taylor, vb_limit, **shape)
        return laws

    # weak prior: each shape coordinate pulled toward the middle of its box (see SHAPE_PRIOR_WEIGHT)
    shape_coord = np.zeros(lo.size, dtype=bool)
    shape_coord[:exp_at] = True
    shape_coord[starts_at[:-1]] = False  # the log lives
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)

    def residuals(x):
        laws = unpack(x)
        out = []
        for g in names:
            for s in groups[g]:
                model = laws[g].vb(s.time, s.cutting_speed, s.feed_per_tooth, s.depth_of_cut)
                out.append((model - s.vb) / vb_limit)
        if prior_weight > 0 and shape_coord.any():  # Tikhonov term, see SHAPE_PRIOR_WEIGHT
            out.append(prior_weight * (x[shape_coord] - mid[shape_coord]) / half[shape_coord])
        return np.concatenate(out)

    if not fit_shape:
        starts = [FIT_STARTS[0] + (0.0,)]
    elif fit_amplitude:
        starts = [shape + (amp,) for amp in FIT_AMPLITUDE_STARTS for shape in FIT_STARTS]
    else:
        starts = [shape + (0.0,) for shape in FIT_STARTS]
    best = None
    for gb, sb, ga, m, amp in starts:
        start = dict(zip(_SHAPE_NAMES, (gb, np.log(sb * vb_limit), ga, m, amp)))
        x0 = []
        for g in names:
            x0.append(np.log(life0[g]))
            x0 += [start[c] for c in own[g]]
        x0 += [start[c] for c in shared]
        x0 += [0.5 * TAYLOR_EXPONENT_MAX / n] * n_exp
        x0 = np.clip(np.array(x0), lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))
        res = least_squares(residuals, x0, bounds=(lo, hi), loss="soft_l1", f_scale=ROBUST_SCALE, x_scale="jac")
        if best is None or res.cost < best.cost:
            best = res
    return unpack(best.x)


def fit_wear_law(
    time,
    vb,
    *,
    vb_limit: float = DEFAULT_VB_LIMIT,
    shape: WearLaw | None = None,
    cutting_speed: float = 1.0,
    feed_per_tooth: float = 1.0,
    depth_of_cut: float = 1.0,
    speed_exponent: float = DEFAULT_SPEED_EXPONENT,
    fit_break_in_amplitude: bool = True,
    shape_prior_weight: float = 0.0,
) -> WearLaw:
    """Fit a :class:`WearLaw` to one measured VB series at constant conditions.

    ``time`` in any consistent unit (the fitted law's times are in that unit), strictly
    increasing, >= 0; ``vb`` [m], >= 0, no NaN. Free parameters: the life to ``vb_limit``
    and, unless ``shape`` gives a law whose shape (g_b, s_b, g_a, m, A_b) to reuse, the
    shape; ``fit_break_in_amplitude=False`` fixes A_b = 0 (the 4-parameter family of the
    first release). At least one point more than free parameters is needed (7; 6 without
    the amplitude; 2 with ``shape``). ``shape_prior_weight`` > 0 adds the weak prior of
    :data:`SHAPE_PRIOR_WEIGHT` (for sparse series).
    Bounded, robust (soft-L1) least squares, multi-start; see the ``*_RANGE``/``*_MAX``
    constants for the bounds. The result's reference conditions are the ones given (default
    1, i.e. unspecified), so ``law.vb(t)`` with no conditions evaluates the fitted curve.
    """
    series = WearSeries(np.asarray(time), np.asarray(vb), cutting_speed, feed_per_tooth, depth_of_cut)
    if series.time.size < 2:
        raise ValueError(f"time must hold at least 2 points to fit a law, got {series.time.size}")
    if shape is not None and not isinstance(shape, WearLaw):
        raise ValueError(f"shape must be a WearLaw or None, got {shape!r}")
    fixed = None if shape is None else {k: getattr(shape, k) for k in _SHAPE_NAMES}
    laws = _fit(
        {"series": [series]},
        vb_limit=vb_limit,
        speed_exponent=speed_exponent,
        fit_shape=shape is None,
        fit_exponents=False,
        share_exponents=True,
        fit_amplitude=fit_break_in_amplitude,
        prior_weight=shape_prior_weight,
        fixed_shape=fixed,
    )
    return laws["series"]


def fit_wear_conditions(
    groups: Mapping[str, Sequence[WearSeries]],
    *,
    vb_limit: float = DEFAULT_VB_LIMIT,
    speed_exponent: float = DEFAULT_SPEED_EXPONENT,
    share_exponents: bool = False,
    fit_break_in_amplitude: bool = True,
    shape_prior_weight: float = SHAPE_PRIOR_WEIGHT,
    shared_shape: Sequence[str] = (),
) -> dict[str, WearLaw]:
    """Fit one wear law per group (e.g. per work material) to series at several conditions.

    Each group gets its own shape (but for the parameters named in ``shared_shape``: one value
    for every group, e.g. one insert's break-in scale across work materials) and life; the
    extended-Taylor feed and depth exponents are
    fitted per group, or shared by all groups if ``share_exponents`` (same tool, machine and
    speed; pools the evidence when a group has few conditions). The speed exponent is fixed
    (``speed_exponent``): a data set at one cutting speed cannot identify it.
    ``fit_break_in_amplitude=False`` fixes A_b = 0 (the 4-parameter shape family);
    ``shape_prior_weight`` is the weak prior of :data:`SHAPE_PRIOR_WEIGHT` (0 = none; a shared
    parameter gets one prior term, not one per group).
    """
    if not isinstance(groups, Mapping) or not groups:
        raise ValueError(f"groups must be a non-empty mapping of name -> series, got {groups!r}")
    return _fit(
        groups,
        vb_limit=vb_limit,
        speed_exponent=speed_exponent,
        fit_shape=True,
        fit_exponents=True,
        share_exponents=share_exponents,
        fit_amplitude=fit_break_in_amplitude,
        prior_weight=shape_prior_weight,
        shared_shape=shared_shape,
    )


# --------------------------------------------------------------------------- presets

#: NASA milling data (cases 1-8), KC710 coated carbide, 200 m/min, feed/depth exponents
#: shared by both materials (chosen by cross-validation), 5-parameter shape with the weak
#: shape prior (SHAPE_PRIOR_WEIGHT). Produced by ``python -m cnc_gym.benchmarks.wear_calibration``
#: (see docs/model.md, section 5); the literals keep the package usable without the data
#: folder. SI: times in s, lengths in m. The reference conditions are the geometric means of
#: the training conditions (feed per tooth = feed per rev / 6 inserts). No parameter is on a
#: bound of the fit; tests/test_wear.py checks that and checks the literals against a fresh
#: calibration. (First release, 4-parameter family, no prior: cast iron g_b = 20 and steel
#: s_b = VB_lim, m = 4 sat on their bounds; kept in benchmarks/wear_calibration.py.)
_NASA_PRESETS: dict[str, dict] = {
    "cast_iron": {
        "vb_limit": 0.3e-3,
        "break_in_gain": 47.0914,  # fresh-edge rate 48x steady up to A_b, then decays over s_b
        "break_in_scale": 1.24836e-05,
        "break_in_amplitude": 2.91744e-05,  # break-in ~ A_b + s_b ln(1 + g_b) = 0.077 mm
        "accel_gain": 0.339396,
        "accel_exponent": 1.87823,
        "taylor": {
            "life_ref_s": 2234.31,
            "speed_ref": 200.0 / 60.0,
            "feed_ref": 5.89256e-05,
            "depth_ref": 1.06066e-03,
            "n": DEFAULT_SPEED_EXPONENT,
            "feed_exponent": 0.0825966,
            "depth_exponent": 0.162731,
        },
    },
    "steel": {
        "vb_limit": 0.3e-3,
        "break_in_gain": 51.4697,  # with s_b ~ A_b ~ 0.2 mm: a nearly linear first ~0.3 mm
        "break_in_scale": 1.75587e-04,
        "break_in_amplitude": 1.84988e-04,
        "accel_gain": 9.62732,
        "accel_exponent": 2.33275,
        "taylor": {
            "life_ref_s": 504.202,
            "speed_ref": 200.0 / 60.0,
            "feed_ref": 6.61417e-05,
            "depth_ref": 9.44941e-04,
            "n": DEFAULT_SPEED_EXPONENT,
            "feed_exponent": 0.0825966,
            "depth_exponent": 0.162731,
        },
    },
}


def _preset(name: str) -> WearLaw:
    p = _NASA_PRESETS[name]
    t = dict(p["taylor"])
    taylor = TaylorLaw(life_ref=t.pop("life_ref_s"), **t)
    return WearLaw(taylor, p["vb_limit"], **{k: p[k] for k in _SHAPE_NAMES})


def nasa_cast_iron_wear() -> WearLaw:
    """Wear law of KC710 carbide in cast iron, calibrated on NASA milling cases 1-4."""
    return _preset("cast_iron")


def nasa_steel_wear() -> WearLaw:
    """Wear law of KC710 carbide in steel J45, calibrated on NASA milling cases 5-8."""
    return _preset("steel")


#: The calibrated presets by work-material name.
WEAR_PRESETS: dict[str, WearLaw] = {"cast_iron": nasa_cast_iron_wear(), "steel": nasa_steel_wear()}
