"""Fitting wear laws to measured VB series (``WearSeries``): one curve (``fit_wear_law``) or one
law per group at several conditions (``fit_wear_conditions``), by bounded, robust, multi-start
least squares with a weak shape prior.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from scipy.optimize import least_squares

from cnc_gym._util.validation import finite_scalar
from cnc_gym.process.wear._checks import _array, _number
from cnc_gym.process.wear.law import _SHAPE_NAMES, ACCEL_EXPONENT_RANGE, WearLaw
from cnc_gym.process.wear.measures import DEFAULT_VB_LIMIT
from cnc_gym.process.wear.taylor import DEFAULT_SPEED_EXPONENT, TaylorLaw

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
