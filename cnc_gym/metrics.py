"""Metrics of tool state-of-health estimation and prognostics (issue: baseline estimators).

* estimation: VB error in micrometres (RMSE, MAE), SOH error, interval coverage;
* prognostics, on the remaining useful life (RUL), never on absolute event time:
  RUL RMSE, the PHM08 score (Saxena, Goebel, Simon, Eklund, "Damage propagation modeling for
  aircraft engine run-to-failure simulation", PHM 2008: d = RUL_est - RUL_true,
  s = exp(-d/13) - 1 for early (d < 0), exp(d/10) - 1 for late predictions), Saxena's
  alpha-lambda accuracy, prognostic horizon and relative accuracy (Saxena, Celaya, Saha, Saha,
  Goebel, "Metrics for offline evaluation of prognostic performance", IJPHM 1 (2010) 001);
* maintenance: cost, breaks, scrap passes, unused tool life relative to an oracle.

All functions take array-likes and validate them: mismatched shapes, NaN or empty input
raise ``ValueError`` naming the argument.
"""

from __future__ import annotations

import numpy as np

from cnc_gym._util.validation import finite_scalar, real_array

#: PHM08 asymmetry: early predictions are penalised with a1 = 13, late ones with a2 = 10.
PHM08_EARLY = 13.0
PHM08_LATE = 10.0


def _arrays(**named) -> list[np.ndarray]:
    out, shape = [], None
    for name, value in named.items():
        arr = real_array(name, value)
        if arr.size == 0:
            raise ValueError(f"{name} must not be empty")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got NaN or inf")
        if shape is not None and arr.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
        shape = arr.shape
        out.append(arr)
    return out


def vb_rmse_um(vb_est, vb_true) -> float:
    """Root-mean-square VB error [um] from VB in metres."""
    est, true = _arrays(vb_est=vb_est, vb_true=vb_true)
    return float(np.sqrt(np.mean((est - true) ** 2)) * 1e6)


def vb_mae_um(vb_est, vb_true) -> float:
    """Mean absolute VB error [um] from VB in metres."""
    est, true = _arrays(vb_est=vb_est, vb_true=vb_true)
    return float(np.mean(np.abs(est - true)) * 1e6)


def soh_mae(soh_est, soh_true) -> float:
    """Mean absolute SOH error."""
    est, true = _arrays(soh_est=soh_est, soh_true=soh_true)
    return float(np.mean(np.abs(est - true)))


def coverage(lower, upper, truth) -> float:
    """Share of ``truth`` inside [lower, upper] (e.g. a 90 % interval should give ~0.9)."""
    lo, hi, true = _arrays(lower=lower, upper=upper, truth=truth)
    if np.any(lo > hi):
        raise ValueError("lower must not exceed upper")
    return float(np.mean((true >= lo) & (true <= hi)))


def rul_rmse(rul_est, rul_true) -> float:
    """Root-mean-square RUL error (in the unit of the RULs)."""
    est, true = _arrays(rul_est=rul_est, rul_true=rul_true)
    return float(np.sqrt(np.mean((est - true) ** 2)))


def phm08_score(rul_est, rul_true) -> float:
    """PHM08 score: sum of exp(-d/13) - 1 (d < 0, early) and exp(d/10) - 1 (d >= 0, late),
    d = RUL_est - RUL_true. Lower is better; 0 is perfect."""
    est, true = _arrays(rul_est=rul_est, rul_true=rul_true)
    d = est - true
    return float(np.sum(np.where(d < 0, np.exp(-d / PHM08_EARLY) - 1.0, np.exp(d / PHM08_LATE) - 1.0)))


def _rul_series(time, rul_est, eol):
    t, est = _arrays(time=time, rul_est=rul_est)
    eol = finite_scalar("eol", eol)
    if t.ndim != 1 or np.any(np.diff(t) <= 0):
        raise ValueError("time must be 1-D and strictly increasing")
    if np.any(t > eol):
        raise ValueError(f"time must not pass the end of life eol={eol}")
    return t, est, eol - t, eol


def alpha_lambda_accuracy(time, rul_est, eol, alpha: float = 0.2, lambda_start: float = 0.5,
                          t_start: float | None = None) -> float:
    """Share of predictions within +-alpha of the true RUL for lambda in [lambda_start, 1).

    lambda = (t - t_start) / (eol - t_start) (t_start: the first time, by default); a
    prediction at t is alpha-accurate when |RUL_est - RUL_true| <= alpha RUL_true (Saxena et
    al. 2010, the alpha-lambda metric on RUL).
    """
    t, est, true, eol = _rul_series(time, rul_est, eol)
    alpha = finite_scalar("alpha", alpha, positive=True)
    lambda_start = finite_scalar("lambda_start", lambda_start)
    start = t[0] if t_start is None else finite_scalar("t_start", t_start)
    if not start < eol:
        raise ValueError(f"t_start={start} must come before the end of life eol={eol}")
    lam = (t - start) / (eol - start)
    window = (lam >= lambda_start) & (true > 0)
    if not window.any():
        raise ValueError(f"no prediction with lambda in [{lambda_start}, 1)")
    return float(np.mean(np.abs(est[window] - true[window]) <= alpha * true[window]))


def prognostic_horizon(time, rul_est, eol, alpha: float = 0.2) -> float:
    """Prognostic horizon: EOL - t_first, t_first the first time from which every prediction
    stays within RUL_true +- alpha EOL (Saxena et al. 2010, on RUL). 0 if never."""
    t, est, true, eol = _rul_series(time, rul_est, eol)
    alpha = finite_scalar("alpha", alpha, positive=True)
    inside = np.abs(est - true) <= alpha * eol
    if not inside[-1]:
        return 0.0
    outside = np.flatnonzero(~inside)
    first = 0 if outside.size == 0 else outside[-1] + 1
    return float(eol - t[first])


def relative_accuracy(time, rul_est, eol, lam: float = 0.5) -> float:
    """RA at lambda: 1 - |RUL_true - RUL_est| / RUL_true at the first prediction with
    (t - t_0) / (eol - t_0) >= lambda (Saxena et al. 2010)."""
    t, est, true, eol = _rul_series(time, rul_est, eol)
    lam = finite_scalar("lam", lam)
    k = int(np.searchsorted((t - t[0]) / (eol - t[0]), lam))
    if k >= t.size or true[k] <= 0:
        raise ValueError(f"no prediction at lambda={lam} before the end of life")
    return float(1.0 - abs(true[k] - est[k]) / true[k])


def unused_life(soh_at_replacement, oracle_soh_at_replacement) -> float:
    """Mean tool life left unused at replacement, beyond the oracle's (SOH units)."""
    own = np.atleast_1d(real_array("soh_at_replacement", soh_at_replacement))
    oracle = np.atleast_1d(real_array("oracle_soh_at_replacement", oracle_soh_at_replacement))
    for name, arr in (("soh_at_replacement", own), ("oracle_soh_at_replacement", oracle)):
        if arr.size == 0 or not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be a non-empty finite array")
    return float(np.mean(own) - np.mean(oracle))
