"""Operational-space trajectory planning (thesis ch. 4, eq. 4.1-4.29).

A *trajectory* is a geometric path p(s) parametrised by arc length s (eq. 4.2) together
with a timing law s(t) (eq. 4.6). Paths here are straight lines (eq. 4.10-4.11) and
circles/arcs (eq. 4.22-4.27), in 2-D or 3-D; the timing law is the trapezoidal velocity
profile (eq. 4.6-4.9). A :class:`Toolpath` chains segments end to end -- cutting moves
at their own feed and rapid moves -- and is what a machining program becomes.

Units: metres, seconds (the thesis's cm examples are converted in the tests).
All evaluation methods are vectorised over ``t`` (or ``s``).
Reference: Siciliano et al., *Robotics*, 2009, sec. 4.3 (the thesis's [17]).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from cnc_gym._validation import MAX_SIZE, bounded_size, real_array
from cnc_gym._validation import finite_scalar as _scalar

#: Relative tolerance for "this path's length equals that profile's length" and
#: for the unit-norm test of a circle's axis (the thesis prints axes to 4 digits).
LENGTH_RTOL = 1e-9
AXIS_UNIT_TOL = 1e-3
#: Smallest circle radius accepted [m]: below a nanometre a circle is a point for any machine.
MIN_RADIUS = 1e-9
#: Most samples :meth:`Toolpath.sample` allocates (per array), refused before allocating.
MAX_SAMPLES = MAX_SIZE


def _point(name: str, value, dims=(2, 3)) -> np.ndarray:
    arr = real_array(name, value)
    if arr.ndim != 1 or arr.shape[0] not in dims:
        raise ValueError(f"{name} must be a point with {' or '.join(map(str, dims))} coordinates, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    return arr.copy()


def _times(t) -> np.ndarray:
    return real_array("t", t, allow_nan=False)


# --------------------------------------------------------------------------- timing law

@dataclass(frozen=True)
class TrapezoidalProfile:
    """Trapezoidal velocity timing law s(t) on [0, duration] (eq. 4.6-4.9).

    Parameters
    ----------
    length : float
        Arc length s_f to travel [m], > 0.
    duration : float
        Time t_f of the move [s], > 0.
    cruise_speed : float
        Cruise speed |pdot_c| [m/s]; must satisfy eq. 4.7:
        length/duration < cruise_speed <= 2*length/duration.

    Attributes
    ----------
    t_c : float
        Acceleration time [s], (pdot_c t_f - s_f) / pdot_c (eq. 4.13; eq. 4.8 has a typo).
    accel : float
        Acceleration magnitude pddot_c [m/s^2], pdot_c^2 / (pdot_c t_f - s_f) (eq. 4.9).

    Outside [0, duration] the point is at rest: s = 0 before, s = length after.
    """

    length: float
    duration: float
    cruise_speed: float
    t_c: float = field(init=False)
    accel: float = field(init=False)

    def __post_init__(self) -> None:
        length = _scalar("length", self.length, positive=True)
        duration = _scalar("duration", self.duration, positive=True)
        speed = _scalar("cruise_speed", self.cruise_speed, positive=True)
        lower, upper = length / duration, 2.0 * length / duration
        # eq. 4.7 (upper bound inclusive: triangular profile, t_c = t_f/2)
        if speed <= lower:
            raise ValueError(
                f"cruise_speed={speed} must exceed length/duration={lower} (eq. 4.7 lower bound): "
                "the move cannot be completed in time"
            )
        if speed > upper * (1.0 + 1e-12):
            raise ValueError(
                f"cruise_speed={speed} must not exceed 2*length/duration={upper} (eq. 4.7 upper bound): "
                "the profile would have no cruise phase"
            )
        speed = min(speed, upper)
        object.__setattr__(self, "length", length)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "cruise_speed", speed)
        object.__setattr__(self, "t_c", (speed * duration - length) / speed)  # eq. 4.13
        object.__setattr__(self, "accel", speed**2 / (speed * duration - length))  # eq. 4.9

    @classmethod
    def from_accel(cls, length: float, cruise_speed: float, accel: float) -> "TrapezoidalProfile":
        """Fastest profile for a feed ``cruise_speed`` [m/s] and axis acceleration ``accel`` [m/s^2].

        duration = length/v + v/a; if the move is too short to reach v (length < v^2/a) the
        profile is triangular with peak speed sqrt(length*a).
        """
        length = _scalar("length", length, positive=True)
        speed = _scalar("cruise_speed", cruise_speed, positive=True)
        accel = _scalar("accel", accel, positive=True)
        speed = min(speed, np.sqrt(length * accel))
        return cls(length=length, duration=length / speed + speed / accel, cruise_speed=speed)

    def s(self, t) -> np.ndarray:
        """Arc length s(t) [m] (eq. 4.6)."""
        t = np.clip(_times(t), 0.0, self.duration)
        t_c, t_f, a = self.t_c, self.duration, self.accel
        return np.where(
            t <= t_c,
            0.5 * a * t**2,
            np.where(t <= t_f - t_c, a * t_c * (t - 0.5 * t_c), self.length - 0.5 * a * (t_f - t) ** 2),
        )

    def sdot(self, t) -> np.ndarray:
        """Speed along the path ds/dt [m/s]."""
        t = _times(t)
        t_c, t_f, a = self.t_c, self.duration, self.accel
        inside = (t >= 0.0) & (t <= t_f)
        ramp = np.minimum(np.minimum(t, t_f - t), t_c)
        return np.where(inside, a * ramp, 0.0)

    def sddot(self, t) -> np.ndarray:
        """Tangential acceleration d^2s/dt^2 [m/s^2]: +a, 0, -a on the three phases."""
        t = _times(t)
        t_c, t_f, a = self.t_c, self.duration, self.accel
        return np.where(
            (t >= 0.0) & (t < t_c), a, np.where((t > t_f - t_c) & (t <= t_f), -a, 0.0)
        )


# --------------------------------------------------------------------------- paths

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


# --------------------------------------------------------------------------- trajectory

def _check_path(name: str, path) -> None:
    """``ValueError`` unless ``path`` looks like a :class:`Path` (point/tangent/curvature, a length, a dim)."""
    missing = [attr for attr in ("point", "tangent", "curvature_vector", "length", "dim", "start", "end")
               if not hasattr(path, attr)]
    if missing:
        raise ValueError(f"{name} must be a path (LinearPath, CircularPath, ...), got {type(path).__name__} "
                         f"without {', '.join(missing)}")

@dataclass(frozen=True, eq=False)
class Trajectory:
    """A path travelled with a timing law: p(t) = path.point(profile.s(t))."""

    path: Path
    profile: TrapezoidalProfile

    def __post_init__(self) -> None:
        _check_path("path", self.path)
        if not isinstance(self.profile, TrapezoidalProfile):
            raise ValueError(f"profile must be a TrapezoidalProfile, got {type(self.profile).__name__}")
        if not np.isclose(self.path.length, self.profile.length, rtol=LENGTH_RTOL, atol=0.0):
            raise ValueError(
                f"profile.length={self.profile.length} must equal path.length={self.path.length}"
            )

    @classmethod
    def plan(cls, path: Path, duration: float, cruise_speed: float) -> "Trajectory":
        _check_path("path", path)
        return cls(path, TrapezoidalProfile(path.length, duration, cruise_speed))

    @property
    def duration(self) -> float:
        return self.profile.duration

    def _s(self, t) -> np.ndarray:
        return np.minimum(self.profile.s(t), self.path.length)

    def position(self, t) -> np.ndarray:
        """p(t) [m]; shape t.shape + (dim,)."""
        return self.path.point(self._s(t))

    def velocity(self, t) -> np.ndarray:
        """pdot = sdot t (eq. 4.11, 4.27) [m/s]."""
        return self.path.tangent(self._s(t)) * self.profile.sdot(t)[..., None]

    def acceleration(self, t) -> np.ndarray:
        """pddot = sddot t + sdot^2 d^2p/ds^2 [m/s^2]."""
        s = self._s(t)
        sdot = self.profile.sdot(t)[..., None]
        return self.path.tangent(s) * self.profile.sddot(t)[..., None] + self.path.curvature_vector(s) * sdot**2


# --------------------------------------------------------------------------- toolpath

CUT = "cut"
RAPID = "rapid"


def _kind(name: str, kind) -> str:
    if not isinstance(kind, str) or kind not in (CUT, RAPID):
        raise ValueError(f"{name} must be 'cut' or 'rapid', got {kind!r}")
    return kind


@dataclass(frozen=True, eq=False)
class Segment:
    """One move of a toolpath: a trajectory, its commanded feed [m/s] and kind (cut/rapid);
    ``line``: the number of the program line it was read from (a G-code program's; None
    for a toolpath built in Python), ``spindle``: False for a feed move programmed with the
    spindle off (M5), which the simulator refuses to cut material with."""

    trajectory: Trajectory
    feed: float
    kind: str
    t_start: float
    line: int | None = None
    spindle: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.trajectory, Trajectory):
            raise ValueError(f"trajectory must be a Trajectory, got {type(self.trajectory).__name__}")
        if self.line is not None and (isinstance(self.line, bool) or not isinstance(self.line, int) or self.line < 0):
            raise ValueError(f"line must be None or a non-negative integer, got {self.line!r}")
        if not isinstance(self.spindle, bool):
            raise ValueError(f"spindle must be True or False, got {self.spindle!r}")
        object.__setattr__(self, "feed", _scalar("feed", self.feed, positive=True))
        _kind("kind", self.kind)
        object.__setattr__(self, "t_start", _scalar("t_start", self.t_start, nonnegative=True))

    @property
    def t_end(self) -> float:
        return self.t_start + self.trajectory.duration


@dataclass(frozen=True, eq=False)
class ToolpathSamples:
    """A toolpath sampled on a uniform clock (see :meth:`Toolpath.sample`)."""

    t: np.ndarray  # (k,) [s]
    position: np.ndarray  # (k, dim) [m]
    velocity: np.ndarray  # (k, dim) [m/s]
    acceleration: np.ndarray  # (k, dim) [m/s^2]
    feed: np.ndarray  # (k,) commanded feed of the active segment [m/s]
    segment: np.ndarray  # (k,) index of the active segment
    cutting: np.ndarray  # (k,) bool, True on cutting moves


@dataclass(frozen=True, eq=False)
class Toolpath:
    """A chain of moves end to end -- lines, arcs and rapid moves, each at its own feed.

    Immutable; each builder method returns a new toolpath::

        tp = (Toolpath(start=(0, 0), accel=2.0)
              .line_to((0.1, 0.0), feed=0.01)
              .arc(center=(0.1, 0.02), sweep=np.pi, feed=0.01, axis=+1)
              .rapid_to((0.0, 0.04)))

    Parameters
    ----------
    start : start point [m], 2-D or 3-D.
    accel : axis acceleration of every move [m/s^2] (trapezoidal timing, eq. 4.6).
    rapid_speed : traverse speed of rapid moves [m/s]; 0.5 m/s = 30 m/min, a common
        machining-centre rapid rate.
    """

    start: np.ndarray
    accel: float = 2.0
    rapid_speed: float = 0.5
    segments: tuple[Segment, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _point("start", self.start))
        object.__setattr__(self, "accel", _scalar("accel", self.accel, positive=True))
        object.__setattr__(self, "rapid_speed", _scalar("rapid_speed", self.rapid_speed, positive=True))
        if not isinstance(self.segments, (tuple, list)):
            raise ValueError(f"segments must be a tuple of Segment, got {type(self.segments).__name__}")
        object.__setattr__(self, "segments", tuple(self.segments))
        point = self.start
        for idx, seg in enumerate(self.segments):
            if not isinstance(seg, Segment):
                raise ValueError(f"segments[{idx}] must be a Segment, got {type(seg).__name__}")
            _kind(f"segments[{idx}].kind", seg.kind)
            if seg.trajectory.path.dim != self.dim:
                raise ValueError(f"segments[{idx}] has {seg.trajectory.path.dim} coordinates, toolpath has {self.dim}")
            if not np.allclose(seg.trajectory.path.start, point, atol=1e-12):
                raise ValueError(f"segments[{idx}] starts at {seg.trajectory.path.start.tolist()}, not at the previous end {point.tolist()}")
            point = seg.trajectory.path.end

    @property
    def dim(self) -> int:
        return self.start.shape[0]

    @property
    def end(self) -> np.ndarray:
        return self.segments[-1].trajectory.path.end if self.segments else self.start.copy()

    @property
    def duration(self) -> float:
        return self.segments[-1].t_end if self.segments else 0.0

    def append(self, path: Path, feed: float, kind: str = CUT) -> "Toolpath":
        """Add any path starting at the current end, travelled at ``feed`` [m/s]."""
        feed = _scalar("feed", feed, positive=True)
        _kind("kind", kind)
        _check_path("path", path)
        if path.dim != self.dim:
            raise ValueError(f"path has {path.dim} coordinates, toolpath has {self.dim}")
        profile = TrapezoidalProfile.from_accel(path.length, feed, self.accel)
        seg = Segment(Trajectory(path, profile), feed, kind, self.duration)
        return Toolpath(self.start, self.accel, self.rapid_speed, self.segments + (seg,))

    def line_to(self, point, feed: float) -> "Toolpath":
        """Straight cutting move to ``point`` at ``feed`` [m/s] (eq. 4.10)."""
        return self.append(LinearPath(self.end, point), feed, CUT)

    def rapid_to(self, point) -> "Toolpath":
        """Straight non-cutting traverse at ``rapid_speed``."""
        return self.append(LinearPath(self.end, point), self.rapid_speed, RAPID)

    def arc(self, center, sweep: float, feed: float, axis=1.0) -> "Toolpath":
        """Circular cutting move about ``center`` through ``sweep`` rad (eq. 4.26).

        In 2-D ``axis`` is +1 (counter-clockwise) or -1; in 3-D a unit vector and
        ``center`` any point on the axis.
        """
        return self.append(CircularPath(axis, center, self.end, sweep), feed, CUT)

    def _segment_index(self, t: np.ndarray) -> np.ndarray:
        if not self.segments:
            raise ValueError("toolpath has no segments")
        starts = np.array([seg.t_start for seg in self.segments])
        return np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(self.segments) - 1)

    def _evaluate(self, t, method: str) -> np.ndarray:
        t = _times(t)
        idx = self._segment_index(t)
        out = np.empty(t.shape + (self.dim,))
        for k in np.unique(idx):  # loop over segments, vectorised over samples
            mask = idx == k
            seg = self.segments[k]
            out[mask] = getattr(seg.trajectory, method)(t[mask] - seg.t_start)
        return out

    def position(self, t) -> np.ndarray:
        """Tool position [m] at times ``t`` (held at the ends outside [0, duration])."""
        return self._evaluate(t, "position")

    def velocity(self, t) -> np.ndarray:
        return self._evaluate(t, "velocity")

    def acceleration(self, t) -> np.ndarray:
        return self._evaluate(t, "acceleration")

    def sample(self, rate: float) -> ToolpathSamples:
        """Sample the whole toolpath at ``rate`` [Hz] from t = 0 to its duration."""
        rate = _scalar("rate", rate, positive=True)
        if not self.segments:
            raise ValueError("toolpath has no segments")
        count = np.floor(self.duration * rate) + 1.0  # may be inf for an absurd rate
        n = bounded_size("samples", count, MAX_SAMPLES,
                         detail=f"rate={rate} Hz over duration={self.duration} s; lower the rate")
        t = np.arange(n) / rate
        idx = self._segment_index(t)
        feeds = np.array([seg.feed for seg in self.segments])
        cutting = np.array([seg.kind == CUT for seg in self.segments])
        return ToolpathSamples(
            t=t,
            position=self.position(t),
            velocity=self.velocity(t),
            acceleration=self.acceleration(t),
            feed=feeds[idx],
            segment=idx,
            cutting=cutting[idx],
        )
