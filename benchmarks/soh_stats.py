"""Intervals and comparisons of the SOH benchmark, over its test tools (or shifts).

Following Agarwal et al. 2021 (*Deep reinforcement learning at the edge of the statistical
precipice*, NeurIPS): no point estimate without its interval, differences between methods
as paired differences with their own intervals, and the probability of improvement.

* ``summary(values)`` -- {"mean", "low", "high", "n"}: the mean over the test tools and its
  95 % bootstrap interval (``scipy.stats.bootstrap``, BCa, 2,000 resamples, a fixed seed;
  percentile where BCa is degenerate, over the resamples where the statistic is defined if it
  is not on every one; ``low``/``high`` null with fewer than 2 tools).
* ``paired(a, b)`` -- the mean of the per-tool differences a - b with its interval: tool k of
  both methods is the same recorded life.
* ``probability_of_improvement(a, b)`` -- P(a < b) over the paired tools (a lower error is
  better; ties count half) with its interval: rliable's measure on paired runs.
* ``ratio_summary(num, den)`` -- mean(num) / mean(den) with a paired percentile interval (the
  maintenance cost over the oracle's, per shift seed). Percentile, not BCa: with common random
  numbers a policy and the oracle often spend the same on most shifts, and BCa's jackknife
  acceleration, driven by the one or two shifts that differ, can move the whole interval off the
  ratio of 1 that most resamples give (20 shifts, one oracle breakage: BCa [0.31, 0.96] about a
  sample that is 1 on 19 of them). The percentile interval is rliable's default (Agarwal et
  al. 2021) and keeps those resamples' 1 inside.
* ``gap_closed_summary(prior, method, clairvoyant)`` -- (mean prior - mean method) /
  (mean prior - mean clairvoyant) on VB RMSE, with a paired interval.

Results are plain dicts of floats (JSON), ``None`` where there is no number.
"""

from __future__ import annotations

import warnings

import numpy as np

CONFIDENCE = 0.95
RESAMPLES = 2000
SEED = 12345
#: Share of the resamples on which a statistic must be defined for its interval.
MIN_DEFINED = 0.9


def _finite(values) -> np.ndarray | None:
    if values is None or any(v is None for v in values):
        return None
    x = np.asarray(values, dtype=float)
    return x if x.size and np.all(np.isfinite(x)) else None


def _interval(samples: tuple, statistic, paired: bool,
              methods: tuple = ("BCa", "percentile")) -> tuple[float | None, float | None]:
    """(low, high) of ``statistic`` over ``samples`` (one array, or several of one length), by
    the first of ``methods`` that gives a finite interval."""
    from scipy.stats import bootstrap

    n = samples[0].size
    if n < 2 or all(np.ptp(s) == 0 for s in samples):
        point = float(statistic(*samples, axis=-1))
        return (point, point) if n >= 2 else (None, None)
    for method in methods:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = bootstrap(samples, statistic, paired=paired, vectorized=True, confidence_level=CONFIDENCE,
                            n_resamples=RESAMPLES, method=method, random_state=np.random.default_rng(SEED))
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if np.isfinite(low) and np.isfinite(high):
            return low, high
    # a statistic undefined on some resamples (a ratio whose denominator vanishes): the percentile
    # interval of the resamples where it is defined, if they are most of them
    dist = np.asarray(res.bootstrap_distribution, dtype=float)
    defined = dist[np.isfinite(dist)]
    if defined.size >= MIN_DEFINED * dist.size:
        tail = 50.0 * (1.0 - CONFIDENCE)
        low, high = np.percentile(defined, [tail, 100.0 - tail])
        return float(low), float(high)
    return None, None


def _pack(point, low, high, n) -> dict:
    return {"mean": float(point), "low": low, "high": high, "n": int(n)}


def summary(values) -> dict | None:
    """The mean of ``values`` (one per test tool) with its 95 % bootstrap interval; ``None``
    values (a tool without the number: a truncated life's RUL, a shift without a planned
    replacement's unused life) are left out (``n`` counts the rest); None if none is left or
    one is not finite."""
    x = _finite(None if values is None else [v for v in values if v is not None])
    if x is None:
        return None
    low, high = _interval((x,), _mean, paired=False)
    return _pack(x.mean(), low, high, x.size)


def paired(a, b) -> dict | None:
    """mean(a - b) over paired tools with its interval."""
    x, y = _finite(a), _finite(b)
    if x is None or y is None or x.size != y.size:
        return None
    d = x - y
    low, high = _interval((d,), _mean, paired=False)
    return _pack(d.mean(), low, high, d.size)


def _mean(x, axis=-1):
    return np.mean(x, axis=axis)


def _improvement(a, b, axis=-1):
    return np.mean((a < b) + 0.5 * (a == b), axis=axis)


def probability_of_improvement(a, b) -> dict | None:
    """P(a < b) over paired tools (ties half) with its interval."""
    x, y = _finite(a), _finite(b)
    if x is None or y is None or x.size != y.size:
        return None
    low, high = _interval((x, y), _improvement, paired=True)
    return _pack(float(_improvement(x, y)), low, high, x.size)


def _ratio(num, den, axis=-1):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.mean(num, axis=axis) / np.mean(den, axis=axis)


def ratio_summary(num, den) -> dict | None:
    """mean(num) / mean(den) over paired samples with its interval."""
    x, y = _finite(num), _finite(den)
    if x is None or y is None or x.size != y.size or not np.mean(y) > 0:
        return None
    low, high = _interval((x, y), _ratio, paired=True, methods=("percentile",))
    return _pack(float(_ratio(x, y)), low, high, x.size)


def _gap(prior, method, clair, axis=-1):
    p = np.mean(prior, axis=axis)
    gap = p - np.mean(clair, axis=axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(gap > 0, (p - np.mean(method, axis=axis)) / gap, np.nan)


def gap_closed_summary(prior, method, clairvoyant) -> dict | None:
    """The VB-RMSE gap between the prior and the clairvoyant that ``method`` closes, with a
    paired interval; ``None`` when the clairvoyant is no better than the prior."""
    p, m, c = _finite(prior), _finite(method), _finite(clairvoyant)
    if p is None or m is None or c is None or not p.size == m.size == c.size or not np.mean(p) > np.mean(c):
        return None
    low, high = _interval((p, m, c), _gap, paired=True)
    return _pack(float(_gap(p, m, c)), low, high, p.size)


def separated(a: dict | None, b: dict | None) -> bool:
    """Whether two summaries' intervals do not overlap (a ranking may be claimed)."""
    if not a or not b or None in (a["low"], a["high"], b["low"], b["high"]):
        return False
    return a["high"] < b["low"] or b["high"] < a["low"]


def fmt(cell: dict | None, digits: int = 2) -> str:
    """``mean [low, high]`` (``–`` for no number; the mean alone without an interval)."""
    if not cell:
        return "–"
    if cell.get("low") is None or cell.get("high") is None:
        return f"{cell['mean']:.{digits}f}"
    return f"{cell['mean']:.{digits}f} [{cell['low']:.{digits}f}, {cell['high']:.{digits}f}]"
