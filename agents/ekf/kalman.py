"""The textbook extended Kalman filter steps on filterpy's ``ExtendedKalmanFilter`` (symbols as
filterpy's ``kalman_filter.py``: x, P, F, Q, H, R, K) and the central finite-difference Jacobian.
"""

from __future__ import annotations

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter


def predict(kf: ExtendedKalmanFilter, fx, f_jacobian) -> None:
    """The EKF's time update on ``kf``: x = f(x), P = F P F^T + Q, F = f_jacobian(x)."""
    F = f_jacobian(kf.x)
    kf.x = fx(kf.x)
    kf.P = F @ kf.P @ F.T + kf.Q


def correct(kf: ExtendedKalmanFilter, z, hx, h_jacobian) -> None:
    """The measurement update with filterpy's ``update`` (z, H(x), h(x)); P symmetrised."""
    kf.update(np.atleast_1d(z), h_jacobian, hx)
    kf.P = 0.5 * (kf.P + kf.P.T)


def predict_update(kf: ExtendedKalmanFilter, fx, f_jacobian, z, hx, h_jacobian) -> None:
    """One EKF cycle on ``kf``: ``predict``, then ``correct``."""
    predict(kf, fx, f_jacobian)
    correct(kf, z, hx, h_jacobian)


def finite_difference_jacobian(func, x: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """d func / dx by central differences with per-component ``steps``."""
    x = np.asarray(x, dtype=float).ravel()
    cols = []
    for j, h in enumerate(steps[: x.size]):
        dx = np.zeros_like(x)
        dx[j] = h
        cols.append((np.asarray(func(x + dx)).ravel() - np.asarray(func(x - dx)).ravel()) / (2 * h))
    return np.column_stack(cols)
