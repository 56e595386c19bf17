"""A path travelled with a timing law (``Trajectory``) and the chain of moves a machining program
becomes (``Toolpath``): cutting and rapid ``Segment``s end to end, sampled on a uniform clock
(``ToolpathSamples``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import MAX_SIZE, bounded_size
from cnc_gym._util.validation import finite_scalar as _scalar
from cnc_gym.process.trajectory.paths import CircularPath, LinearPath, Path, _point
from cnc_gym.process.trajectory.timing import TrapezoidalProfile, _times

#: Relative tolerance for "this path's length equals that profile's length" (the unit-norm
#: test of a circle's axis has its own, ``paths.AXIS_UNIT_TOL``).
LENGTH_RTOL = 1e-9
#: Most samples :meth:`Toolpath.sample` allocates (per array), refused before allocating.
MAX_SAMPLES = MAX_SIZE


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
