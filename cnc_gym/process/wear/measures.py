"""The thesis's wear indicator (eq. 5.44, ``thesis_tool_wear``) and measures of a VB curve: the
state of health (``soh``), the first time a series reaches a level (``first_crossing_time``) and
the mean rates of the three wear stages (``stage_slopes``).
"""

from __future__ import annotations

import numpy as np

from cnc_gym._util.validation import finite_scalar
from cnc_gym.process.wear._checks import _array

#: ISO 3685:1993 sec. 7.2: tool-life criterion VB_B = 0.3 mm (uniform flank wear, carbide).
DEFAULT_VB_LIMIT = 0.3e-3


#: Thesis eq. 5.44: tool_wear = 1.2 V_t t^n, n = 0.18 ("according to the range of values
#: present in the literature").
THESIS_WEAR_GAIN = 1.2
THESIS_TAYLOR_EXPONENT = 0.18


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
