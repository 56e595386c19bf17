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

Modules: ``measures`` (the thesis indicator, state of health, crossing time, stage slopes),
``taylor`` (the extended Taylor life), ``law`` (the wear law and its clock), ``fit`` (fitting laws
to measured series), ``presets`` (the calibrated NASA presets) and ``_checks`` (argument checks).
Before cnc-gym 0.4 this package was the module ``cnc_gym.wear``.
"""

from cnc_gym.process.wear._checks import _array, _number  # noqa: F401
from cnc_gym.process.wear.fit import (
    BREAK_IN_AMPLITUDE_RANGE,
    BREAK_IN_GAIN_MAX,
    BREAK_IN_SCALE_RANGE,
    FIT_AMPLITUDE_STARTS,
    FIT_STARTS,
    GAIN_MAX,
    LIFE_RANGE,
    MIN_EXTRA_POINTS,
    ROBUST_SCALE,
    SHAPE_PRIOR_WEIGHT,
    TAYLOR_EXPONENT_MAX,
    WearSeries,
    _fit,  # noqa: F401
    fit_wear_conditions,
    fit_wear_law,
)
from cnc_gym.process.wear.law import (
    _SHAPE_NAMES,  # noqa: F401
    ACCEL_EXPONENT_RANGE,
    TABLE_POINTS,
    TABLE_POWER,
    TABLE_SPAN,
    WearLaw,
)
from cnc_gym.process.wear.measures import (
    BREAK_IN_WINDOW,
    DEFAULT_VB_LIMIT,
    END_WINDOW,
    STEADY_WINDOW,
    THESIS_TAYLOR_EXPONENT,
    THESIS_WEAR_GAIN,
    first_crossing_time,
    soh,
    stage_slopes,
    thesis_tool_wear,
)
from cnc_gym.process.wear.presets import (
    _NASA_PRESETS,  # noqa: F401
    WEAR_PRESETS,
    nasa_cast_iron_wear,
    nasa_steel_wear,
)
from cnc_gym.process.wear.taylor import DEFAULT_SPEED_EXPONENT, TaylorLaw

__all__ = [
    "DEFAULT_VB_LIMIT", "THESIS_WEAR_GAIN", "THESIS_TAYLOR_EXPONENT", "thesis_tool_wear",
    "soh", "first_crossing_time", "BREAK_IN_WINDOW", "STEADY_WINDOW", "END_WINDOW",
    "stage_slopes", "DEFAULT_SPEED_EXPONENT", "TaylorLaw", "TABLE_SPAN", "TABLE_POINTS",
    "TABLE_POWER", "ACCEL_EXPONENT_RANGE", "WearLaw", "GAIN_MAX", "BREAK_IN_GAIN_MAX",
    "BREAK_IN_SCALE_RANGE", "BREAK_IN_AMPLITUDE_RANGE", "LIFE_RANGE", "TAYLOR_EXPONENT_MAX",
    "ROBUST_SCALE", "FIT_STARTS", "FIT_AMPLITUDE_STARTS", "SHAPE_PRIOR_WEIGHT",
    "MIN_EXTRA_POINTS", "WearSeries", "fit_wear_law", "fit_wear_conditions",
    "nasa_cast_iron_wear", "nasa_steel_wear", "WEAR_PRESETS",
]
