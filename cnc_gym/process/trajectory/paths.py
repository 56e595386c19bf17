"""Geometric paths p(s) parametrised by arc length (``Path``; eq. 4.2): straight lines
(``LinearPath``; eq. 4.10-4.11), circles and arcs (``CircularPath``; eq. 4.22-4.27) and helices
(``HelicalPath``), in 2-D or 3-D.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cnc_gym._util.validation import finite_scalar as _scalar
from cnc_gym._util.validation import real_array

#: Tolerance of the unit-norm test of a circle's axis (the thesis prints axes to 4 digits).
AXIS_UNIT_TOL = 1e-3
#: Smallest circle radius accepted [m]: below a nanometre a circle is a point for any machine.
MIN_RADIUS = 1e-9


def _point(name: str, value, dims=(2, 3)) -> np.ndarray:
    arr = real_array(name, value)
    if arr.ndim != 1 or arr.shape[0] not in dims:
        raise ValueError(f"{name} must be a point with {' or '.join(map(str, dims))} coordinates, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr.copy()


class Path(Protocol):
    """A path p(s) parametrised by arc length s in [0, length] (eq. 4.2)."""

    length: float
    dim: int

    def point(self, s) -> np.ndarray: ...

    def tangent(self, s) -> np.ndarray: ...

    def curvature_vector(self, s) -> np.ndarray: ...

    @property
    def start(self) -> np.ndarray: ...

    @property
    def end(self) -> np.ndarray: ...


def _arc_lengths(path_length: float, s) -> np.ndarray:
    s = real_array("s", s, allow_nan=False)
    tol = 1e-9 * max(path_length, 1.0)
    if np.any(s < -tol) or np.any(s > path_length + tol):
        raise ValueError(f"s must lie in [0, length={path_length}], got values in [{s.min()}, {s.max()}]")
    return s


@dataclass(frozen=True, eq=False)
class LinearPath:
    """Straight segment from ``p_start`` to ``p_end`` (eq. 4.10), 2-D or 3-D [m]."""

    p_start: np.ndarray
    p_end: np.ndarray

    def __post_init__(self) -> None:
        p_start = _point("p_start", self.p_start)
        p_end = _point("p_end", self.p_end, dims=(p_start.shape[0],))
        length = float(np.linalg.norm(p_end - p_start))
        if length <= 0.0:
            raise ValueError(f"p_end must differ from p_start (zero-length line at {p_start.tolist()})")
        object.__setattr__(self, "p_start", p_start)
        object.__setattr__(self, "p_end", p_end)

    @property
    def dim(self) -> int:
        return self.p_start.shape[0]

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p_end - self.p_start))

    @property
    def start(self) -> np.ndarray:
        return self.p_start.copy()

    @property
    def end(self) -> np.ndarray:
        return self.p_end.copy()

    @property
    def direction(self) -> np.ndarray:
        """Unit tangent t = (p_f - p_i)/||p_f - p_i|| (eq. 4.11)."""
        return (self.p_end - self.p_start) / self.length

    def point(self, s) -> np.ndarray:
        """p(s) = p_i + s (p_f - p_i)/||p_f - p_i|| (eq. 4.10); shape s.shape + (dim,)."""
        s = _arc_lengths(self.length, s)
        return self.p_start + s[..., None] * self.direction

    def tangent(self, s) -> np.ndarray:
        """dp/ds (eq. 4.3, 4.11)."""
        s = _arc_lengths(self.length, s)
        return np.broadcast_to(self.direction, s.shape + (self.dim,)).copy()

    def curvature_vector(self, s) -> np.ndarray:
        """d^2p/ds^2 = 0 on a line."""
        s = _arc_lengths(self.length, s)
        return np.zeros(s.shape + (self.dim,))


class _CurveEnds:
    """``start`` and ``end`` of a curve that starts at ``p_start`` and is ``length`` long."""

    @property
    def start(self) -> np.ndarray:
        return self.p_start.copy()

    @property
    def end(self) -> np.ndarray:
        return self.point(self.length)


@dataclass(frozen=True, eq=False)
class CircularPath(_CurveEnds):
    """Circle (or arc) through ``p_start`` about an axis (eq. 4.22-4.27).

    Parameters
    ----------
    axis : unit 3-vector r [-]; in 2-D, +1 (counter-clockwise) or -1 (clockwise),
        or the 3-vector (0, 0, +-1).
    axis_point : a point d on the axis [m] (3-D), or the centre (2-D).
    p_start : first point p_i of the circle [m]; must not lie on the axis (eq. 4.22).
    sweep : swept angle [rad], > 0; default a full turn (the thesis's s_f = 2 pi rho).
        The direction of travel is right-handed about ``axis``.
    """

    axis: np.ndarray
    axis_point: np.ndarray
    p_start: np.ndarray
    sweep: float = 2.0 * np.pi
    center: np.ndarray = field(init=False)
    radius: float = field(init=False)
    rotation: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p_start = _point("p_start", self.p_start)
        dim = p_start.shape[0]
        axis_point = _point("axis_point", self.axis_point, dims=(dim,))
        axis = self._axis_vector(self.axis, dim)
        sweep = _scalar("sweep", self.sweep, positive=True)
        p3 = np.append(p_start, 0.0) if dim == 2 else p_start
        d3 = np.append(axis_point, 0.0) if dim == 2 else axis_point
        delta = p3 - d3  # eq. 4.22
        if not abs(delta @ axis) < np.linalg.norm(delta) * (1.0 - 1e-12):
            raise ValueError(
                f"p_start={p_start.tolist()} lies on the axis through {axis_point.tolist()} "
                f"along {axis.tolist()} (eq. 4.22): the circle degenerates to a point"
            )
        center = d3 + (delta @ axis) * axis  # eq. 4.23
        radius = float(np.linalg.norm(p3 - center))  # eq. 4.24
        if radius < MIN_RADIUS:
            raise ValueError(f"p_start={p_start.tolist()} gives radius {radius} m < {MIN_RADIUS} m: zero-radius circle")
        x_axis = (p3 - center) / radius
        rotation = np.column_stack([x_axis, np.cross(axis, x_axis), axis])  # eq. 4.25
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "axis_point", axis_point)
        object.__setattr__(self, "p_start", p_start)
        object.__setattr__(self, "sweep", sweep)
        object.__setattr__(self, "center", center[:dim])
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "rotation", rotation)

    @staticmethod
    def _axis_vector(axis, dim: int) -> np.ndarray:
        arr = real_array("axis", axis)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"axis must be finite, got {arr.tolist()}")
        if dim == 2:
            if arr.ndim == 0 and float(arr) in (1.0, -1.0):
                return np.array([0.0, 0.0, float(arr)])
            if arr.shape == (3,) and np.allclose(np.abs(arr), [0.0, 0.0, 1.0], atol=AXIS_UNIT_TOL):
                return np.array([0.0, 0.0, np.sign(arr[2])])
            raise ValueError(f"axis of a 2-D circle must be +1, -1 or (0, 0, +-1), got {arr.tolist()}")
        if arr.shape != (3,):
            raise ValueError(f"axis must be a 3-vector, got shape {arr.shape}")
        norm = float(np.linalg.norm(arr))
        if norm == 0.0:
            raise ValueError("axis must be a unit vector, got the zero vector")
        if abs(norm - 1.0) > AXIS_UNIT_TOL:
            raise ValueError(f"axis must be a unit vector, got {arr.tolist()} with norm {norm}")
        return arr / norm

    @property
    def dim(self) -> int:
        return self.p_start.shape[0]

    @property
    def length(self) -> float:
        return self.radius * self.sweep

    def _local(self, s, order: int) -> np.ndarray:
        s = _arc_lengths(self.length, s)
        ang = s / self.radius
        c, sn = np.cos(ang), np.sin(ang)
        zero = np.zeros_like(ang)
        if order == 0:  # p'(s) of eq. 4.26
            local = np.stack([self.radius * c, self.radius * sn, zero], axis=-1)
        elif order == 1:  # d/ds, eq. 4.27
            local = np.stack([-sn, c, zero], axis=-1)
        else:  # d^2/ds^2
            local = np.stack([-c, -sn, zero], axis=-1) / self.radius
        return local @ self.rotation.T

    def point(self, s) -> np.ndarray:
        """p(s) = c + R [rho cos(s/rho), rho sin(s/rho), 0]^T (eq. 4.26)."""
        center3 = np.append(self.center, 0.0) if self.dim == 2 else self.center
        return (center3 + self._local(s, 0))[..., : self.dim]

    def tangent(self, s) -> np.ndarray:
        """dp/ds = R [-sin(s/rho), cos(s/rho), 0]^T (eq. 4.27)."""
        return self._local(s, 1)[..., : self.dim]

    def curvature_vector(self, s) -> np.ndarray:
        """d^2p/ds^2 = -R [cos(s/rho), sin(s/rho), 0]^T / rho (eq. 4.4: n / rho)."""
        return self._local(s, 2)[..., : self.dim]


@dataclass(frozen=True)
class HelicalPath(_CurveEnds):
    """A helix: the circle of ``CircularPath(axis, axis_point, p_start, sweep)`` while the
    point rises ``rise`` [m] along ``axis``, uniformly in the angle (3-D; a G-code G2/G3 with
    a move along the axis normal to its plane). p(s) = c + R [rho cos a, rho sin a, h a /
    phi]^T with a = phi s / L, L = sqrt((rho phi)^2 + h^2) (eq. 4.26 with a linear axial
    term, the helix of Siciliano et al. 2009, sec. 4.3.1)."""

    axis: np.ndarray
    axis_point: np.ndarray
    p_start: np.ndarray
    sweep: float
    rise: float
    circle: CircularPath = field(init=False, repr=False)

    def __post_init__(self) -> None:
        p_start = _point("p_start", self.p_start, dims=(3,))
        circle = CircularPath(self.axis, self.axis_point, p_start, self.sweep)
        object.__setattr__(self, "circle", circle)
        object.__setattr__(self, "axis", circle.axis)
        object.__setattr__(self, "p_start", p_start)
        object.__setattr__(self, "sweep", circle.sweep)
        object.__setattr__(self, "rise", _scalar("rise", self.rise))

    @property
    def dim(self) -> int:
        return 3

    @property
    def center(self) -> np.ndarray:
        return self.circle.center

    @property
    def radius(self) -> float:
        return self.circle.radius

    @property
    def length(self) -> float:
        return float(np.hypot(self.radius * self.sweep, self.rise))

    def _arc(self, s) -> np.ndarray:
        """The circle's arc length at helix arc length s (both uniform in the angle)."""
        return _arc_lengths(self.length, s) * (self.circle.length / self.length)

    def point(self, s) -> np.ndarray:
        u = _arc_lengths(self.length, s) / self.length
        return self.circle.point(self._arc(s)) + (self.rise * u)[..., None] * self.axis

    def tangent(self, s) -> np.ndarray:
        k = self.circle.length / self.length
        return self.circle.tangent(self._arc(s)) * k + np.broadcast_to(self.axis * self.rise / self.length,
                                                                      np.shape(self._arc(s)) + (3,))

    def curvature_vector(self, s) -> np.ndarray:
        k = self.circle.length / self.length
        return self.circle.curvature_vector(self._arc(s)) * k * k
