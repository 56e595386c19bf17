"""Tool-workpiece contact: the tool as a cloud of edge points, the workpiece as a surface.

The thesis (sec. 2.3, ch. 3) models "the cutting tool ... as a cloud of points to identify the
elements that interact with the workpiece moment by moment" and the workpiece as a surface
posed by the workpiece chain. Here:

* the workpiece is a **Z-map** (height field) on a regular grid in the workpiece frame
  (x, y in the table plane, z along the tool axis, pointing from the table to the spindle);
  it changes as it is cut, so a second pass over the same place cuts air;
* the tool is a **flat end mill** whose cutting edges are ``flutes x slices`` points on its
  periphery, rotating with the spindle angle (with an optional helix lag);
* for each tool position -- batched over N machines and M positions -- the module gives the
  engaged points, their uncut chip thickness h = f_z sin(phi), the chip cross-section, the
  axial depth of cut (the thesis's dh), the entry/exit angles and a contact flag.

Angles follow Altintas (*Manufacturing Automation*, 2nd ed., 2012, ch. 2): the immersion angle
phi of an edge point is measured clockwise (seen from the spindle) from the feed-normal axis
e_n, the point sits at centre + R (sin(phi) e_f + cos(phi) e_n), e_f being the feed direction
and e_n = e_z x e_f its left normal, and the spindle turns clockwise (M03) so phi grows with
time. The leading half phi in (0, pi) is where the edges meet uncut material; the Z-map is
evaluated as it was before the move (the design notes' "engagement from the height map as it
was before the pass"), and material is removed once per move, as the swept area of the cutter.

Units: metres and radians.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np

from cnc_gym._jit import inner, kernel
from cnc_gym._validation import finite_scalar, positive_int

TWO_PI = 2.0 * np.pi
#: Inset of the periphery scan, in grid cells: half a cell diagonal (see engagement_profile).
SCAN_INSET = 0.5 * np.sqrt(2.0)


# --------------------------------------------------------------------------- tool

@dataclass(frozen=True)
class EndMill:
    """Flat end mill geometry.

    Parameters
    ----------
    diameter : cutter diameter D [m], > 0.
    flutes : number of flutes (teeth) N, >= 1.
    flute_length : length of the cutting edges along the axis [m], > 0.
    helix_angle : helix angle [rad], in [0, pi/2); 0 = straight flutes.
    """

    diameter: float
    flutes: int
    flute_length: float
    helix_angle: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "diameter", finite_scalar("diameter", self.diameter, positive=True))
        object.__setattr__(self, "flutes", positive_int("flutes", self.flutes))
        object.__setattr__(self, "flute_length", finite_scalar("flute_length", self.flute_length, positive=True))
        helix = finite_scalar("helix_angle", self.helix_angle, nonnegative=True)
        if helix >= np.pi / 2:
            raise ValueError(f"helix_angle must be below pi/2 rad, got {helix}")
        object.__setattr__(self, "helix_angle", helix)

    @property
    def radius(self) -> float:
        return 0.5 * self.diameter


@dataclass(frozen=True, eq=False)
class EdgeCloud:
    """The cutting-edge points of an end mill: ``flutes * slices`` points.

    Point p = (flute k, slice j) sits at height ``z[p]`` above the tool tip (slice centre),
    represents an edge length ``dz`` along the axis, and has the angular offset
    ``angle_offset[p] = 2 pi k / N - z[p] tan(helix) / R`` from the spindle angle: its
    immersion is phi = spindle_angle + angle_offset (Altintas 2012, eq. 2.59, helix lag).
    """

    radius: float
    angle_offset: np.ndarray  # (P,)
    z: np.ndarray  # (P,)
    dz: float
    flutes: int
    slices: int


def edge_cloud(tool: EndMill, axial_extent: float | None = None, slices: int = 10) -> EdgeCloud:
    """Discretise the edges into ``slices`` axial slices over ``axial_extent`` [m].

    ``axial_extent`` defaults to the flute length; a simulator passes the pass's largest
    depth of cut so that the slices resolve the engaged length.
    """
    extent = tool.flute_length if axial_extent is None else finite_scalar("axial_extent", axial_extent, positive=True)
    if extent > tool.flute_length * (1 + 1e-12):
        raise ValueError(f"axial_extent={extent} exceeds the flute_length={tool.flute_length}")
    slices = positive_int("slices", slices)
    dz = extent / slices
    z_slice = (np.arange(slices) + 0.5) * dz
    flute_offset = TWO_PI * np.arange(tool.flutes) / tool.flutes
    lag = z_slice * np.tan(tool.helix_angle) / tool.radius
    offset = (flute_offset[:, None] - lag[None, :]).ravel()
    return EdgeCloud(
        radius=tool.radius,
        angle_offset=offset,
        z=np.tile(z_slice, tool.flutes),
        dz=dz,
        flutes=tool.flutes,
        slices=int(slices),
    )


# --------------------------------------------------------------------------- workpiece

@dataclass
class ZMap:
    """Height field of the stock for N machines on one grid (mutable: it is cut).

    ``heights[n, i, j]`` is the top of the material [m] over cell (i, j) of machine n, in
    the workpiece frame; cell (i, j) covers x in [x0 + i r, x0 + (i+1) r), y likewise. Where
    nothing is left the height equals ``floor``. ``pose`` is the workpiece frame in the
    machine base frame (e.g. ``workpiece_chain(...).fkine(q)``).
    """

    heights: np.ndarray
    x0: float
    y0: float
    resolution: float
    floor: float = 0.0
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        self.heights = np.asarray(self.heights, dtype=float)
        if self.heights.ndim == 2:
            self.heights = self.heights[None]
        if self.heights.ndim != 3 or min(self.heights.shape) < 1:
            raise ValueError(f"heights must have shape (nx, ny) or (N, nx, ny), got {self.heights.shape}")
        if not np.all(np.isfinite(self.heights)):
            raise ValueError("heights must be finite")
        self.x0 = finite_scalar("x0", self.x0)
        self.y0 = finite_scalar("y0", self.y0)
        self.resolution = finite_scalar("resolution", self.resolution, positive=True)
        self.floor = finite_scalar("floor", self.floor)
        if np.any(self.heights < self.floor):
            raise ValueError(f"heights must not lie below floor={self.floor}")
        self.pose = np.asarray(self.pose, dtype=float)
        if self.pose.shape != (4, 4) or not np.all(np.isfinite(self.pose)):
            raise ValueError(f"pose must be a finite (4, 4) transform, got shape {self.pose.shape}")

    @classmethod
    def block(
        cls,
        length: float,
        width: float,
        height: float,
        resolution: float,
        n_machines: int = 1,
        x0: float = 0.0,
        y0: float = 0.0,
        pose=None,
    ) -> "ZMap":
        """A rectangular block of stock ``length x width x height`` [m] with its top at ``height``."""
        length = finite_scalar("length", length, positive=True)
        width = finite_scalar("width", width, positive=True)
        height = finite_scalar("height", height, positive=True)
        resolution = finite_scalar("resolution", resolution, positive=True)
        n_machines = positive_int("n_machines", n_machines)
        nx, ny = int(round(length / resolution)), int(round(width / resolution))
        if nx < 1 or ny < 1:
            raise ValueError(f"resolution={resolution} is coarser than the stock ({length} x {width})")
        heights = np.full((int(n_machines), nx, ny), height)
        return cls(heights, x0, y0, resolution, 0.0, np.eye(4) if pose is None else pose)

    @property
    def n_machines(self) -> int:
        return self.heights.shape[0]

    @property
    def shape(self) -> tuple[int, int]:
        return self.heights.shape[1], self.heights.shape[2]

    @property
    def cell_area(self) -> float:
        return self.resolution**2

    def copy(self) -> "ZMap":
        return ZMap(self.heights.copy(), self.x0, self.y0, self.resolution, self.floor, self.pose.copy())

    def cell_centers(self) -> tuple[np.ndarray, np.ndarray]:
        nx, ny = self.shape
        return (
            self.x0 + (np.arange(nx) + 0.5) * self.resolution,
            self.y0 + (np.arange(ny) + 0.5) * self.resolution,
        )

    def volume(self) -> np.ndarray:
        """Material volume above the floor per machine [m^3], (N,)."""
        return (self.heights - self.floor).sum(axis=(1, 2)) * self.cell_area

    def to_local(self, points_base) -> np.ndarray:
        """Base-frame points (..., 3) in the workpiece frame (inverse of ``pose``)."""
        pts = np.asarray(points_base, dtype=float)
        rot, trans = self.pose[:3, :3], self.pose[:3, 3]
        return (pts - trans) @ rot

    def height_at(self, x, y, machine=None) -> np.ndarray:
        """Material top at points (x, y) (nearest cell); -inf outside the stock.

        ``x``, ``y`` broadcast to (N, ...) with N = n_machines, or pass ``machine`` indices.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        nx, ny = self.shape
        ix = np.floor((x - self.x0) / self.resolution).astype(np.int64)
        iy = np.floor((y - self.y0) / self.resolution).astype(np.int64)
        inside = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        flat = np.clip(ix, 0, nx - 1) * ny + np.clip(iy, 0, ny - 1)
        if machine is None:
            machine = np.arange(self.n_machines).reshape((-1,) + (1,) * (flat.ndim - 1))
        flat = flat + np.asarray(machine) * (nx * ny)
        return np.where(inside, np.take(self.heights, flat), -np.inf)


# --------------------------------------------------------------------------- engagement

def _frame(feed_dir: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit feed direction e_f and its left normal e_n = e_z x e_f, from (..., 2) vectors."""
    norm = np.linalg.norm(feed_dir, axis=-1, keepdims=True)
    safe = np.where(norm > 0.0, norm, 1.0)
    e_f = np.where(norm > 0.0, feed_dir / safe, np.array([1.0, 0.0]))
    e_n = np.stack([-e_f[..., 1], e_f[..., 0]], axis=-1)
    return e_f, e_n


def _batched(n_machines: int, name: str, value, trailing: tuple[int, ...], dtype=float) -> np.ndarray:
    arr = np.asarray(value, dtype=dtype)
    if arr.ndim == len(trailing) + 1:  # (M, ...) for a single machine
        arr = arr[None]
    if arr.ndim != len(trailing) + 2 or arr.shape[2:] != trailing or arr.shape[0] not in (1, n_machines):
        tail = "".join(f", {t}" for t in trailing)
        raise ValueError(f"{name} must have shape (M{tail}) or (N={n_machines}, M{tail}), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return np.broadcast_to(arr, (n_machines,) + arr.shape[1:])


@dataclass(frozen=True, eq=False)
class EngagementProfile:
    """Material over the leading periphery of the cutter at M positions of N machines.

    Attributes
    ----------
    angles : (B,) immersion angles phi in [0, pi] of the scan [rad]
    depth : (N, M, B) height of uncut material above the tool tip at the periphery point of
        each angle, clipped to ``[0, flute_length]`` [m]
    feed_frame : (e_f, e_n), each (N, M, 2)
    entry, exit : (N, M) first and last engaged immersion angle [rad] (0 without contact)
    axial_depth : (N, M) largest depth on the leading periphery -- the thesis's dh [m]
    contact : (N, M) bool
    """

    angles: np.ndarray
    depth: np.ndarray
    feed_frame: tuple[np.ndarray, np.ndarray]
    entry: np.ndarray
    exit: np.ndarray
    axial_depth: np.ndarray
    contact: np.ndarray


def engagement_profile(zmap: ZMap, tool: EndMill, center, tip_z, feed_dir, n_angles: int | None = None) -> EngagementProfile:
    """Scan the leading periphery phi in [0, pi] of the cutter for material above its tip.

    Parameters (each (M, ...) for one machine or (N, M, ...))
    ----------
    center : (.., 2) tool axis in the workpiece frame [m]
    tip_z : (..,) tool tip height [m]
    feed_dir : (.., 2) feed direction (any length; zero = no feed, no contact)
    n_angles : angles of the scan; default: an arc spacing no larger than the grid
        resolution, so the entry/exit angles are exact to the grid.

    Engagement changes with the tool's position, slowly, not with the spindle angle: the
    profile is computed per position (at a spatial step near the grid resolution), and the
    rotating edge points are evaluated against it by :func:`engage_points`.
    """
    n = zmap.n_machines
    center = _batched(n, "center", center, (2,))
    tip_z = _batched(n, "tip_z", tip_z, ())
    feed_dir = _batched(n, "feed_dir", feed_dir, (2,))
    if n_angles is None:
        n_angles = int(np.ceil(np.pi * tool.radius / zmap.resolution)) + 1
    if int(n_angles) != n_angles or n_angles < 2:
        raise ValueError(f"n_angles must be an integer >= 2, got {n_angles!r}")
    angles = np.linspace(0.0, np.pi, int(n_angles))
    e_f, e_n = _frame(feed_dir)
    sin_phi, cos_phi = np.sin(angles), np.cos(angles)
    # periphery point at immersion phi: centre + r_scan (sin(phi) e_f + cos(phi) e_n), with
    # r_scan half a cell diagonal inside R: the cell it falls in then has its centre within
    # R, so a cell this cutter has removed (centre within R) is never seen as material again.
    r_scan = max(tool.radius - SCAN_INSET * zmap.resolution, 0.5 * tool.radius)
    px = center[..., 0:1] + r_scan * (sin_phi * e_f[..., 0:1] + cos_phi * e_n[..., 0:1])
    py = center[..., 1:2] + r_scan * (sin_phi * e_f[..., 1:2] + cos_phi * e_n[..., 1:2])
    depth = np.clip(zmap.height_at(px, py) - tip_z[..., None], 0.0, tool.flute_length)
    moving = np.linalg.norm(feed_dir, axis=-1) > 0.0
    depth = np.where(moving[..., None], depth, 0.0)
    cut = depth > 0.0
    contact = cut.any(axis=-1)
    first = np.argmax(cut, axis=-1)
    last = angles.size - 1 - np.argmax(cut[..., ::-1], axis=-1)
    return EngagementProfile(
        angles=angles,
        depth=depth,
        feed_frame=(e_f, e_n),
        entry=np.where(contact, angles[first], 0.0),
        exit=np.where(contact, angles[last], 0.0),
        axial_depth=depth.max(axis=-1),
        contact=contact,
    )


#: Floating-point type of the per-point arrays (N x S x P): float32 halves the memory
#: traffic of the hot loop; angles are reduced modulo 2 pi in float64 first.
POINT_DTYPE = np.float32


@dataclass(frozen=True, eq=False)
class EngagementMoments:
    """Engagement moments at S samples of N machines -- what the force sums need.

    Attributes
    ----------
    feed_per_tooth : (N, S) f_z [m]
    dz : axial length of edge each point represents [m]
    moments : (5, N, S) sums over the engaged points of 1, sin(phi), cos(phi), sin^2(phi),
        sin(phi) cos(phi) -- with h = f_z sin(phi) every linear-edge force sum is a
        combination of these (see cutting.mechanistic_forces)
    feed_frame : (e_f, e_n), each (N, S, 2); or, with ``frame_index``, each (N, M, 2) per
        profile position, sample s of machine k at position frame_index[k, s]
    flute_terms : (6, N, S) per-flute corrections, or None (flutes alike, the default):
        rows 0-2 = sum_j dc_j (S_s,j, S_sc,j, S_ss,j) [m] -- the chip-load change dc_j of
        flute j (radial runout, Kline & DeVor 1983), with S_.,j the moments of flute j's
        points only and dc_j already clipped so that f_z + dc_j >= 0;
        rows 3-5 = sum_j delta_j (S0_j, S_s,j, S_c,j) [m] -- the extra flank wear delta_j of
        flute j (a chipped flute). See :func:`engagement_moments`, cutting.mechanistic_forces.
    """

    feed_per_tooth: np.ndarray
    dz: float
    moments: np.ndarray
    feed_frame: tuple[np.ndarray, np.ndarray]
    flute_terms: np.ndarray | None = None
    frame_index: np.ndarray | None = None  # (N, S) position of each sample in feed_frame, or None

    def sample_frames(self) -> tuple[np.ndarray, np.ndarray]:
        """(e_f, e_n) of every sample, each (N, S, 2)."""
        if self.frame_index is None:
            return self.feed_frame
        gather = (np.arange(self.frame_index.shape[0])[:, None], self.frame_index)
        return self.feed_frame[0][gather], self.feed_frame[1][gather]

    @property
    def chip_area(self) -> np.ndarray:
        """(N, S) uncut chip cross-section A = sum h dz [m^2] (with the runout chip loads)."""
        area = self.feed_per_tooth * self.moments[1] * self.dz
        if self.flute_terms is not None:
            area = area + self.flute_terms[0] * self.dz  # sum_j dc_j S_s,j dz
        return area

    @property
    def contact(self) -> np.ndarray:
        """(N, S) bool, any point engaged."""
        return self.moments[0] > 0


@dataclass(frozen=True, eq=False)
class PointEngagement(EngagementMoments):
    """Per-edge-point engagement: the moments plus every point's state.

    phi : (N, S, P) immersion angle of each point, in [0, 2 pi) [rad]
    engaged : (N, S, P) bool: on the leading half, below the material top, forming a chip
    """

    phi: np.ndarray = None
    engaged: np.ndarray = None

    @property
    def h(self) -> np.ndarray:
        """(N, S, P) uncut chip thickness f_z sin(phi) where engaged, else 0 [m]."""
        return np.where(self.engaged, self.feed_per_tooth[..., None] * np.sin(self.phi), 0.0)


def engage_points(profile: EngagementProfile, cloud: EdgeCloud, feed_per_tooth, spindle_angle, position=None) -> PointEngagement:
    """Evaluate the rotating edge points against an engagement profile.

    Parameters (each (S,) for one machine or (N, S))
    ----------
    profile : from :func:`engagement_profile` at M positions
    cloud : the tool's edge points (:func:`edge_cloud`)
    feed_per_tooth : f_z [m], >= 0
    spindle_angle : theta [rad]
    position : int index into the profile's M positions for each sample; default: sample s
        uses position s (S = M)

    A point cuts when its immersion phi = theta + angle_offset lies in (0, pi) (chip
    thickness h = f_z sin(phi) > 0, Altintas 2012 eq. 2.11), its height above the tip is
    below the profile's depth at phi, and f_z > 0.
    """
    return _engage(profile, cloud, feed_per_tooth, spindle_angle, position)


def _engage(profile, cloud, feed_per_tooth, spindle_angle, position=None, dtype=POINT_DTYPE):
    """:func:`engage_points` with the per-point arrays in ``dtype``."""
    n, m, bins = profile.depth.shape
    f_z = _batched(n, "feed_per_tooth", feed_per_tooth, ())
    theta = _batched(n, "spindle_angle", spindle_angle, ())
    if np.any(f_z < 0):
        raise ValueError(f"feed_per_tooth must be non-negative, got min {f_z.min()}")
    if position is None:
        if theta.shape[1] != m:
            raise ValueError(f"spindle_angle has {theta.shape[1]} samples but the profile {m} positions; pass position")
        position = np.broadcast_to(np.arange(m), theta.shape)
    position = _batched(n, "position", position, (), dtype=np.int64)
    if np.any(position < 0) or np.any(position >= m):
        raise ValueError(f"position indices must lie in [0, {m}), got [{position.min()}, {position.max()}]")
    theta_red = np.mod(theta, TWO_PI).astype(dtype)
    phi = theta_red[..., None] + np.mod(cloud.angle_offset, TWO_PI).astype(dtype)
    phi = np.where(phi >= dtype(TWO_PI), phi - dtype(TWO_PI), phi)
    # nearest scan angle of each point (the trailing half phi >= pi never cuts)
    step = profile.angles[1] - profile.angles[0]
    bin_index = np.minimum((phi * dtype(1.0 / step) + dtype(0.5)).astype(np.int32), bins - 1)
    row = ((np.arange(n)[:, None] * m + position) * bins).astype(np.int64)
    depth = np.take(profile.depth.astype(dtype, copy=False), row[..., None] + bin_index)
    engaged = (phi < dtype(np.pi)) & (cloud.z.astype(dtype) < depth) & (f_z[..., None] > 0.0)
    sin_phi, cos_phi = np.sin(phi), np.cos(phi)
    weight = engaged.astype(dtype)
    w_sin = weight * sin_phi
    products = (weight, w_sin, weight * cos_phi, w_sin * sin_phi, w_sin * cos_phi)
    moments = np.stack([p.sum(-1) for p in products]).astype(float)
    e_f, e_n = profile.feed_frame
    gather = (np.arange(n)[:, None], position)
    return PointEngagement(
        feed_per_tooth=np.array(f_z, dtype=float),
        dz=cloud.dz,
        moments=moments,
        feed_frame=(e_f[gather], e_n[gather]),
        phi=phi,
        engaged=engaged,
    )


#: Spindle-angle resolution of the tabulated moments: 2^12 counts per revolution (0.088 deg),
#: that of a 1024-line spindle encoder read in quadrature.
TABLE_COUNTS_PER_REV = 2**12


class MomentTables:
    """Moment tables kept between calls (e.g. the passes of a simulation).

    Every profile seen gets an id (``ids``: its key -- the edge cloud's slicing, the counts
    per tooth period T and the depth row, bytes -- to a number); a recurring profile's
    table holds, for each of the T counts of a tooth period, each flute's five moments:
    ``table_store[slot]`` is (T, F, 5), ``tables`` maps the key to the slot. Ids and tables
    may be shared by machines (``shared``: the MomentTables whose store to use);
    ``usage[k]`` (an int array over the ids) counts, per machine k, the samples each
    profile has served, so that whether machine k reads a table depends on machine k's
    history only.
    """

    def __init__(self, n_machines: int, shared: "MomentTables | None" = None, usage=None) -> None:
        self.n_machines = positive_int("n_machines", n_machines)
        self._shared = self if shared is None else shared._shared
        self.usage = [np.zeros(0, np.int64) for _ in range(self.n_machines)] if usage is None else list(usage)
        if len(self.usage) != self.n_machines:
            raise ValueError(f"usage must hold one counter array per machine ({self.n_machines}), got {len(self.usage)}")
        if shared is None:
            self.ids: dict = {}
            self.tables: dict = {}
            self.slot_of = np.zeros(0, np.int64)  # id -> slot of its table, -1 if none yet
            self.store = np.zeros((0, 1, 1, 5))
            self.plain = np.zeros((0, 1, 5))  # the flutes' sums of each table (what flutes alike read)

    def profile_ids(self, keys) -> np.ndarray:
        """The ids of the profiles ``keys`` (new ones numbered on)."""
        ids = self._shared.ids
        out = np.array([ids.setdefault(key, len(ids)) for key in keys], dtype=np.int64)
        owner = self._shared
        if owner.slot_of.size < len(ids):
            owner.slot_of = np.concatenate([owner.slot_of, np.full(len(ids) - owner.slot_of.size, -1, np.int64)])
        return out

    def add_usage(self, machine: int, ids: np.ndarray, samples: np.ndarray) -> np.ndarray:
        """Add ``samples`` to machine ``machine``'s counts of profiles ``ids``; their totals."""
        counts = self.usage[machine]
        if counts.size < len(self._shared.ids):
            counts = np.concatenate([counts, np.zeros(len(self._shared.ids) - counts.size, np.int64)])
            self.usage[machine] = counts
        counts[ids] += samples  # ids are distinct
        return counts[ids]

    def slots(self, ids, keys, depth_rows, cloud: EdgeCloud, per_tooth: int, step: float) -> np.ndarray:
        """Slots of the tables of profiles ``ids`` (keys ``keys``, depth rows ``depth_rows``),
        building the tables not built before (compiled :func:`_build_tables`)."""
        owner = self._shared
        slots = owner.slot_of[ids]
        missing = np.flatnonzero(slots < 0)
        if missing.size:
            shape = (per_tooth, cloud.flutes, 5)
            if owner.store.shape[1:] != shape:
                if owner.tables:
                    raise ValueError(f"a moment-table store holds {owner.store.shape[1:]} tables, this call needs {shape}")
                owner.store = np.zeros((0,) + shape)
                owner.plain = np.zeros((0, per_tooth, 5))
            used = len(owner.tables)
            if used + missing.size > owner.store.shape[0]:  # grow by doubling
                size = max(2 * owner.store.shape[0], used + missing.size, 8)
                grown, grown_plain = np.zeros((size,) + shape), np.zeros((size, per_tooth, 5))
                grown[:used], grown_plain[:used] = owner.store[:used], owner.plain[:used]
                owner.store, owner.plain = grown, grown_plain
            new = np.arange(used, used + missing.size)
            grid = np.arange(per_tooth) * (2 * np.pi / cloud.flutes / per_tooth)
            _build_tables(np.ascontiguousarray(depth_rows[missing]), 1.0 / step, *_cloud_arrays(cloud), grid,
                          new, owner.store)
            block = owner.store[new]
            plain = block[:, :, 0].copy()
            for f in range(1, cloud.flutes):  # flute 0 + flute 1 + ..., the kernel's order
                plain += block[:, :, f]
            owner.plain[new] = plain
            for i, slot in zip(missing, new):
                owner.tables[keys[i]] = int(slot)
            owner.slot_of[ids[missing]] = new
            slots = owner.slot_of[ids]
        return slots

    @property
    def table_store(self) -> np.ndarray:
        """(profiles, T, F, 5) the tables built so far (shared)."""
        return self._shared.store[: len(self._shared.tables)]


#: Profile indices (distinct depth rows, their keys) kept per profile object: a simulator
#: hands the same profile objects to every pass of a program.
_INDICES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _profile_index(profile: EngagementProfile, cloud: EdgeCloud, per_tooth: int):
    """(rows (N M, bins), first row of each distinct profile (U,), profile of each row
    (N M,), keys (U,)) of ``profile`` -- cached per profile object. Identical depth rows are
    identical profiles, compared byte for byte (exact, batch-independent); a profile
    broadcast over machines (stride 0) is indexed once."""
    key = (cloud.dz, cloud.slices, cloud.flutes, per_tooth)
    cached = _INDICES.get(profile)
    if cached is not None and cached[0] == key:
        return cached[1]
    n, m, bins = profile.depth.shape
    shared = n > 1 and profile.depth.strides[0] == 0
    one = np.ascontiguousarray(profile.depth[0] if shared else profile.depth.reshape(n * m, bins), dtype=float)
    as_bytes = one.view(np.dtype((np.void, one.dtype.itemsize * bins))).ravel()
    _, first_row, profile_id = np.unique(as_bytes, return_index=True, return_inverse=True)
    profile_id = profile_id.ravel()
    keys = [key + (one[r].tobytes(),) for r in first_row]
    if shared:
        rows = np.ascontiguousarray(np.broadcast_to(one, (n, m, bins)).reshape(n * m, bins))
        profile_id = np.tile(profile_id, n)
    else:
        rows = one
    index = (rows, first_row, profile_id, keys)
    try:
        _INDICES[profile] = (key, index)
    except TypeError:  # not weak-referenceable: no cache
        pass
    return index


def _cloud_arrays(cloud: EdgeCloud):
    """The edge points as the kernels read them: offsets mod 2 pi, their sin and cos, the
    heights, each point's flute (points are flute-major)."""
    offset = np.mod(cloud.angle_offset, TWO_PI)
    flute = np.repeat(np.arange(cloud.flutes), cloud.slices).astype(np.int64)
    return offset, np.sin(offset), np.cos(offset), np.ascontiguousarray(cloud.z, dtype=float), flute, cloud.flutes


@inner
def _point_sums(depth, inv_step, offset, sin_o, cos_o, z, flute, f_z, theta, acc):  # pragma: no cover - compiled
    """Each flute's five moments (acc (F, 5): sum 1, sin, cos, sin^2, sin cos of phi) over
    its engaged edge points at spindle angle theta (``engage_points``'s rule, in float64):
    phi = (theta mod 2 pi) + offset (mod 2 pi), engaged when phi < pi, the point's height is
    below the profile's depth at the nearest scan angle, and f_z > 0. sin/cos of phi by the
    angle sum of theta's and the offset's."""
    for f in range(acc.shape[0]):
        for j in range(5):
            acc[f, j] = 0.0
    if not f_z > 0.0:
        return
    bins = depth.size
    two_pi = 2 * np.pi
    reduced = np.mod(theta, two_pi)
    s_t = np.sin(reduced)
    c_t = np.cos(reduced)
    for p in range(offset.size):
        phi = reduced + offset[p]
        if phi >= two_pi:
            phi -= two_pi
        if not phi < np.pi:
            continue
        b = min(np.int64(phi * inv_step + 0.5), bins - 1)
        if not z[p] < depth[b]:
            continue
        s = s_t * cos_o[p] + c_t * sin_o[p]  # sin(theta + offset)
        c = c_t * cos_o[p] - s_t * sin_o[p]  # cos(theta + offset)
        f = flute[p]
        acc[f, 0] += 1.0
        acc[f, 1] += s
        acc[f, 2] += c
        acc[f, 3] += s * s
        acc[f, 4] += s * c


@kernel
def _build_tables(depth_rows, inv_step, offset, sin_o, cos_o, z, flute, n_flutes, grid, slots,
                  store):  # pragma: no cover - compiled
    """store[slots[u], c] = each flute's moments of profile u at spindle angle grid[c]
    (f_z = 1: the moments do not depend on the feed)."""
    acc = np.empty((n_flutes, 5))
    for u in range(depth_rows.shape[0]):
        for c in range(grid.size):
            _point_sums(depth_rows[u], inv_step, offset, sin_o, cos_o, z, flute, 1.0, grid[c], acc)
            store[slots[u], c] = acc


def runout_chip_load(offset, phase, flutes: int) -> np.ndarray:
    """Chip-load change of each flute from radial runout (Kline & DeVor 1983), (N, F) [m].

    The tool axis is offset by ``offset`` e [m] (>= 0) from the spindle axis, towards the
    angle ``phase`` lambda [rad] counted from flute 0 in the direction of rotation, so flute j
    (at 2 pi j / F from flute 0, see :func:`edge_cloud`) cuts at the radius
    r_j = R + e cos(lambda - 2 pi j / F) (Altintas 2012, sec. 2.4). Flute j removes what the
    flute before it left, and with immersion phi = theta + 2 pi j / F the flute that passed
    flute j's angle one tooth period earlier is flute j + 1: in Kline and DeVor's
    h_j = (f_z + r_j - r_(j-1)) sin(phi), with flutes numbered in the order in which they pass
    a point, "j - 1" is here j + 1 (mod F), and dc_j = r_j - r_(j+1). ``offset`` and
    ``phase`` broadcast to (N,); sum_j dc_j = 0 (the mean chip load is unchanged).
    """
    flutes = positive_int("flutes", flutes)
    e = np.atleast_1d(np.asarray(offset, dtype=float))
    lam = np.atleast_1d(np.asarray(phase, dtype=float))
    if e.ndim != 1 or not np.all(np.isfinite(e)) or np.any(e < 0):
        raise ValueError(f"offset must be finite and non-negative (N,) [m], got {offset!r}")
    if lam.ndim != 1 or not np.all(np.isfinite(lam)):
        raise ValueError(f"phase must be finite (N,) [rad], got {phase!r}")
    e, lam = np.broadcast_arrays(e, lam)
    angle = TWO_PI * np.arange(flutes) / flutes
    r = e[:, None] * np.cos(lam[:, None] - angle)
    return r - np.roll(r, -1, axis=1)  # r_j - r_(j+1), flute F = flute 0


def _flute_weights(name: str, value, n: int, flutes: int, nonnegative: bool):
    """(N, F) float weights, or None when absent; ValueError naming ``name`` otherwise."""
    if value is None:
        return None
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an (N, F) array of real numbers [m], got {value!r}") from None
    if arr.ndim == 1:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != flutes or arr.shape[0] not in (1, n):
        raise ValueError(f"{name} must have shape (N={n}, F={flutes}) or (F={flutes},), got {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if nonnegative and np.any(arr < 0):
        raise ValueError(f"{name} must be non-negative (extra flank wear per flute [m]), got {arr.tolist()}")
    return np.broadcast_to(arr, (n, flutes))




@dataclass(frozen=True, eq=False)
class EngagementLookup:
    """What the compiled lookup of every sample's moments needs (:func:`engagement_lookup`):
    ``args``, the arrays of ``_sample_moments``'s signature up to its outputs; the samples'
    feed per tooth (N, S), profile positions (N, S), the points' dz, the profiles' feed
    frames and whether the flutes differ. :func:`engagement_moments` evaluates it into an
    :class:`EngagementMoments`; ``cutting.lookup_forces`` goes on to the forces in the same
    compiled pass."""

    args: tuple
    feed_per_tooth: np.ndarray
    position: np.ndarray
    dz: float
    feed_frame: tuple
    flutes_differ: bool

    @property
    def shape(self) -> tuple[int, int]:
        return self.feed_per_tooth.shape


def engagement_moments(profile: EngagementProfile, cloud: EdgeCloud, feed_per_tooth, spindle_angle, position,
                       counts_per_rev: int = TABLE_COUNTS_PER_REV, cache: MomentTables | None = None,
                       flute_chip=None, flute_wear=None) -> EngagementMoments:
    """The engagement moments of every sample (:func:`engagement_lookup`, then the compiled
    :func:`_sample_moments`)."""
    lookup = engagement_lookup(profile, cloud, feed_per_tooth, spindle_angle, position, counts_per_rev, cache,
                               flute_chip, flute_wear)
    n, n_samp = lookup.shape
    moments = np.empty((5, n, n_samp))
    terms = np.empty((6, n, n_samp)) if lookup.flutes_differ else np.zeros((6, 0, 0))
    _sample_moments(*lookup.args, moments, terms)
    return EngagementMoments(np.array(lookup.feed_per_tooth, dtype=float), lookup.dz, moments, lookup.feed_frame,
                             terms if lookup.flutes_differ else None, frame_index=lookup.position)


def engagement_lookup(profile: EngagementProfile, cloud: EdgeCloud, feed_per_tooth, spindle_angle, position,
                      counts_per_rev: int = TABLE_COUNTS_PER_REV, cache: MomentTables | None = None,
                      flute_chip=None, flute_wear=None) -> EngagementLookup:
    """The lookup of the engagement moments of every sample, with tables for profiles that
    recur (evaluated by :func:`engagement_moments` or ``cutting.lookup_forces``).

    The moments depend only on the profile and the spindle angle, with period 2 pi / N (the
    flutes are alike). A profile that recurs over many samples -- steady cutting, where every
    grid cell of travel sees the same material -- is evaluated once (the edge points of
    :func:`engage_points`, in float64, by the compiled :func:`_build_tables`) on
    ``counts_per_rev / N`` spindle angles per tooth period; its samples read the moments at
    their angle quantised to ``counts_per_rev`` counts per revolution. Profiles used by fewer
    samples than a table has angles are evaluated point by point. Identical profiles are
    found across positions and machines by comparing their depth rows. With ``cache``, tables
    and per-machine usage carry over between calls. The per-sample work is the compiled
    :func:`_sample_moments`.

    Flutes that differ (optional, each (N, F) or (F,) for all machines, F = cloud.flutes):

    * ``flute_chip`` dc_j [m]: chip-load change of flute j, h_j = max(f_z + dc_j, 0) sin(phi)
      (radial runout, Kline & DeVor 1983; see :func:`runout_chip_load`);
    * ``flute_wear`` delta_j [m], >= 0: extra flank wear of flute j on top of the tool's VB
      (a chipped flute).

    With any of them non-zero the result carries ``flute_terms`` (6, N, S) =
    (sum_j dc'_j S_s,j, sum_j dc'_j S_sc,j, sum_j dc'_j S_ss,j, sum_j delta_j S0_j,
    sum_j delta_j S_s,j, sum_j delta_j S_c,j), S_.,j being the moments of flute j's points and
    dc'_j = max(dc_j, -f_z) (a flute never takes a negative chip); ``moments`` stay those of
    identical flutes. Flute j at spindle angle theta is flute 0 at theta + 2 pi j / F: a
    recurring profile's table holds each flute's moments over one tooth period, which covers
    a revolution: in the m-th tooth period flute j reads the table's flute (j + m) mod F, and
    the weighted sums are formed per sample.
    Without them (None or all zero) ``flute_terms`` is None and nothing else changes.
    """
    n, m, bins = profile.depth.shape
    f_z = _batched(n, "feed_per_tooth", feed_per_tooth, ())
    theta = _batched(n, "spindle_angle", spindle_angle, ())
    position = _batched(n, "position", position, (), dtype=np.int64)
    if np.any(f_z < 0):
        raise ValueError(f"feed_per_tooth must be non-negative, got min {f_z.min()}")
    if np.any(position < 0) or np.any(position >= m):
        raise ValueError(f"position indices must lie in [0, {m}), got [{position.min()}, {position.max()}]")
    n_flutes = cloud.flutes
    chip = _flute_weights("flute_chip", flute_chip, n, n_flutes, nonnegative=False)
    wear = _flute_weights("flute_wear", flute_wear, n, n_flutes, nonnegative=True)
    flutes_differ = bool((chip is not None and np.any(chip != 0)) or (wear is not None and np.any(wear != 0)))
    chip = np.zeros((n, n_flutes)) if chip is None else np.ascontiguousarray(chip, dtype=float)
    wear = np.zeros((n, n_flutes)) if wear is None else np.ascontiguousarray(wear, dtype=float)
    per_tooth = max(int(counts_per_rev) // n_flutes, 1)
    step = float(profile.angles[1] - profile.angles[0])
    rows, first_row, profile_id, keys = _profile_index(profile, cloud, per_tooth)
    tables = MomentTables(n) if cache is None else cache
    if tables.n_machines != n:
        raise ValueError(f"cache holds {tables.n_machines} machines, the profile {n}")
    ids = tables.profile_ids(keys)
    # table or not is decided per machine, from that machine's own samples (and history)
    n_unique = first_row.size
    shared = n > 1 and position.strides[0] == 0 and profile.depth.strides[0] == 0  # one part, broadcast
    if shared:
        usage = np.broadcast_to(np.bincount(profile_id[position[0]], minlength=n_unique), (n, n_unique)).copy()
    else:
        sample_profile = profile_id[np.arange(n)[:, None] * m + position]
        usage = np.bincount((np.arange(n)[:, None] * n_unique + sample_profile).ravel(),
                            minlength=n * n_unique).reshape(n, n_unique)
    this_call = usage.copy()
    for k in range(n):
        usage[k] = tables.add_usage(k, ids, usage[k])
    tabled_for = usage >= per_tooth  # (N, U)
    slot_of = np.full(n_unique, -1, dtype=np.int64)
    chosen = np.flatnonzero(tabled_for.any(axis=0))
    if chosen.size:
        slot_of[chosen] = tables.slots(ids[chosen], [keys[u] for u in chosen], rows[first_row[chosen]], cloud,
                                       per_tooth, step)
    machine_slot = np.where(tabled_for, slot_of[None, :], -1)  # (N, U): the slot machine k reads, -1: points
    owner = tables._shared
    if chosen.size:
        store, plain = owner.store, owner.plain
    else:
        store, plain = np.zeros((0, per_tooth, n_flutes, 5)), np.zeros((0, per_tooth, 5))
    f_z = np.ascontiguousarray(f_z, dtype=float)
    combo_of, combined = _combined_tables(store, machine_slot, this_call, f_z, chip, wear, flutes_differ)
    args = (store, plain, machine_slot, profile_id, np.ascontiguousarray(position), m, rows, 1.0 / step,
            *_cloud_arrays(cloud)[:5], f_z, np.ascontiguousarray(theta, dtype=float), chip, wear, flutes_differ,
            combo_of, combined)
    return EngagementLookup(args, f_z, np.ascontiguousarray(position), cloud.dz, profile.feed_frame, flutes_differ)


#: A machine's table is combined with its flutes' weights (``_combined_tables``) when it
#: serves at least this many of the call's samples per count of a revolution (F T counts).
COMBINE_SHARE = 0.5


def _combined_tables(store, machine_slot, this_call, f_z, chip, wear, flutes_differ):
    """(combo_of (N, U), combined (H, F T, 11)): for the tables a machine reads with many
    samples in this call, the moments and flute terms of every count of a revolution,
    weighted by that machine's flutes once instead of once per sample (``_combine``).

    Exact: the same sums in the same order as the per-sample path, read only at samples
    whose chips are not clipped (f_z >= max_j(-dc_j), so that max(dc_j, -f_z) = dc_j; the
    ends of a segment, where the feed ramps, read per sample), like the tables with fewer
    samples."""
    n, n_unique = machine_slot.shape
    combo_of = np.full((n, n_unique), -1, np.int64)
    if not flutes_differ or store.shape[0] == 0:
        return combo_of, np.zeros((0, 1, 11))
    per_tooth, n_flutes = store.shape[1], store.shape[2]
    hot = (machine_slot >= 0) & (this_call >= COMBINE_SHARE * per_tooth * n_flutes)
    rows_k, cols_u = np.nonzero(hot)
    combo_of[rows_k, cols_u] = np.arange(rows_k.size)
    combined = np.empty((rows_k.size, per_tooth * n_flutes, 11))
    if rows_k.size:
        _combine(store, machine_slot[rows_k, cols_u], rows_k, chip, wear, combined)
    return combo_of, combined


@kernel
def _combine(store, slots, machines, chip, wear, out):  # pragma: no cover - compiled
    """out[h, tooth T + c] = the 5 moments and 6 flute terms of table ``slots[h]`` read by
    machine ``machines[h]`` at count c of tooth period ``tooth`` (``_sample_moments``'s sums,
    unclipped chips)."""
    per_tooth, n_flutes = store.shape[1], store.shape[2]
    for h in range(slots.size):
        slot, k = slots[h], machines[h]
        for tooth in range(n_flutes):
            for within in range(per_tooth):
                row = out[h, tooth * per_tooth + within]
                for j in range(5):
                    total = 0.0
                    for f in range(n_flutes):
                        total += store[slot, within, f, j]
                    row[j] = total
                c_s = 0.0
                c_sc = 0.0
                c_ss = 0.0
                w_0 = 0.0
                w_s = 0.0
                w_c = 0.0
                for j in range(n_flutes):
                    f = j + tooth if j + tooth < n_flutes else j + tooth - n_flutes
                    dc = chip[k, j]
                    c_s += dc * store[slot, within, f, 1]
                    c_sc += dc * store[slot, within, f, 4]
                    c_ss += dc * store[slot, within, f, 3]
                    w = wear[k, j]
                    w_0 += w * store[slot, within, f, 0]
                    w_s += w * store[slot, within, f, 1]
                    w_c += w * store[slot, within, f, 2]
                row[5] = c_s
                row[6] = c_sc
                row[7] = c_ss
                row[8] = w_0
                row[9] = w_s
                row[10] = w_c


@kernel
def _sample_moments(store, plain, machine_slot, profile_id, position, m, rows, inv_step, offset, sin_o, cos_o, z,
                    flute, f_z, theta, chip, wear, flutes_differ, combo_of, combined, moments,
                    terms):  # pragma: no cover - compiled
    """The moments (5, N, S) and, with ``flutes_differ``, the flute terms (6, N, S) of every
    sample (``engagement_moments``).

    Sample (k, s) is at position p = position[k, s]; its profile u = profile_id[k m + p]
    (the distinct depth rows ``rows``). With a table (``machine_slot[k, u]`` >= 0) it reads,
    at spindle angle theta the revolution's count c = rint(theta / (2 pi / (F T))) mod F T,
    i.e. count c mod T of the tooth-period table in tooth period m = c // T: the flutes' sums
    ``plain`` when the flutes are alike, else each flute's moments ``store`` -- in tooth
    period m, flute j's points are the table's flute (j + m) mod F. Without a table it
    evaluates the edge points of its profile at theta (:func:`_point_sums`). Moments = the
    sums over the flutes; flute terms: rows 0-2 = sum_j max(dc_j, -f_z) (S_s, S_sc, S_ss)_j
    (a flute never takes a negative chip), rows 3-5 = sum_j delta_j (S0, S_s, S_c)_j.
    f_z <= 0: all zero. A table combined with machine k's flute weights
    (``combo_of[k, u]`` >= 0, :func:`_combined_tables`) gives all eleven at once."""
    n, n_samp = theta.shape
    acc = np.empty((chip.shape[1], 5))
    buf = np.empty((11, LOOKUP_BLOCK))
    unclipped = _unclipped(chip)
    for k in range(n):
        for s0 in range(0, n_samp, LOOKUP_BLOCK):
            count = min(LOOKUP_BLOCK, n_samp - s0)
            _moments_block(k, s0, count, store, plain, machine_slot, profile_id, position, m, rows, inv_step, offset,
                           sin_o, cos_o, z, flute, f_z, theta, chip, wear, flutes_differ, combo_of, combined, unclipped,
                           acc, buf)
            for j in range(5):
                for b in range(count):
                    moments[j, k, s0 + b] = buf[j, b]
            if flutes_differ:
                for j in range(6):
                    for b in range(count):
                        terms[j, k, s0 + b] = buf[5 + j, b]


#: Samples a shared per-sample body handles per call (a call passes ~25 arrays: per sample,
#: their reference counting would cost more than the lookup).
LOOKUP_BLOCK = 64


@inner
def _unclipped(chip):  # pragma: no cover - compiled
    """(N,) the feed above which no chip of machine k is clipped: max_j(-dc_j, 0)."""
    out = np.zeros(chip.shape[0])
    for k in range(chip.shape[0]):
        for j in range(chip.shape[1]):
            out[k] = max(out[k], -chip[k, j])
    return out


@inner
def _moments_block(k, s0, count, store, plain, machine_slot, profile_id, position, m, rows, inv_step, offset, sin_o,
                   cos_o, z, flute, f_z, theta, chip, wear, flutes_differ, combo_of, combined, unclipped, acc,
                   buf):  # pragma: no cover - compiled
    """Samples s0 .. s0 + count - 1 of machine k (:func:`_sample_moments`): buf[0:5, b] =
    the moments of sample s0 + b, buf[5:11, b] its flute terms (written only when
    ``flutes_differ``); ``acc`` (F, 5) scratch. (Rows by quantity: the force loop that
    reads them vectorises.)"""
    n_flutes = chip.shape[1]
    per_tooth = plain.shape[1]
    rev = per_tooth * n_flutes
    to_count = rev / (2 * np.pi)
    inv_rev = 1.0 / rev
    inv_per_tooth = 1.0 / per_tooth
    for b in range(count):
        s = s0 + b
        fz = f_z[k, s]
        row = k * m + position[k, s]
        slot = machine_slot[k, profile_id[row]]
        if not fz > 0.0:  # no feed, no chip
            for j in range(11):
                buf[j, b] = 0.0
            continue
        if slot >= 0:
            # the count of the revolution nearest to theta: rint(theta F T / 2 pi) mod F T, then
            # its tooth period and count within, exactly, by float products and one correction
            # each (an fmod of a large angle, or an integer division, costs ~15-20 ns here,
            # as much as the rest of a sample's lookup)
            whole = np.rint(theta[k, s] * to_count)
            count_rev = np.int64(whole - np.floor(whole * inv_rev) * rev)  # exact integers < 2^53
            if count_rev >= rev:
                count_rev -= rev
            elif count_rev < 0:
                count_rev += rev
            tooth = np.int64(count_rev * inv_per_tooth)
            within = count_rev - tooth * per_tooth
            if within >= per_tooth:
                tooth += 1
                within -= per_tooth
            elif within < 0:
                tooth -= 1
                within += per_tooth
            if not flutes_differ:  # one cache line: the flutes' sums
                for j in range(5):
                    buf[j, b] = plain[slot, within, j]
                continue
            h = combo_of[k, profile_id[row]]
            if h >= 0 and fz >= unclipped[k]:
                at = tooth * per_tooth + within
                for j in range(11):
                    buf[j, b] = combined[h, at, j]
                continue
            for f in range(n_flutes):  # (copied, not a view: no reference counting per sample)
                for j in range(5):
                    acc[f, j] = store[slot, within, f, j]
        else:  # every flute's own points: no table rotation
            tooth = 0
            _point_sums(rows[row], inv_step, offset, sin_o, cos_o, z, flute, fz, theta[k, s], acc)
        for j in range(5):
            total = 0.0
            for f in range(n_flutes):
                total += acc[f, j]
            buf[j, b] = total
        if flutes_differ:
            c_s = 0.0
            c_sc = 0.0
            c_ss = 0.0
            w_0 = 0.0
            w_s = 0.0
            w_c = 0.0
            for j in range(n_flutes):
                f = j + tooth if j + tooth < n_flutes else j + tooth - n_flutes
                dc = max(chip[k, j], -fz)
                c_s += dc * acc[f, 1]
                c_sc += dc * acc[f, 4]
                c_ss += dc * acc[f, 3]
                w = wear[k, j]
                w_0 += w * acc[f, 0]
                w_s += w * acc[f, 1]
                w_c += w * acc[f, 2]
            buf[5, b] = c_s
            buf[6, b] = c_sc
            buf[7, b] = c_ss
            buf[8, b] = w_0
            buf[9, b] = w_s
            buf[10, b] = w_c


# --------------------------------------------------------------------------- material removal

def _window(zmap: ZMap, lo, hi):
    """Index slices of the cells whose centres may lie in the box [lo, hi]."""
    nx, ny = zmap.shape
    i0 = max(int(np.floor((lo[0] - zmap.x0) / zmap.resolution)), 0)
    i1 = min(int(np.ceil((hi[0] - zmap.x0) / zmap.resolution)) + 1, nx)
    j0 = max(int(np.floor((lo[1] - zmap.y0) / zmap.resolution)), 0)
    j1 = min(int(np.ceil((hi[1] - zmap.y0) / zmap.resolution)) + 1, ny)
    return slice(i0, max(i0, i1)), slice(j0, max(j0, j1))


def _lower(zmap: ZMap, machine: int, rows: slice, cols: slice, new_top: np.ndarray) -> float:
    """Lower the material to ``new_top`` where it is higher; return the removed volume."""
    block = zmap.heights[machine, rows, cols]
    target = np.maximum(np.minimum(block, new_top), zmap.floor)
    removed = float((block - target).sum()) * zmap.cell_area
    zmap.heights[machine, rows, cols] = target
    return removed


def cut_line(zmap: ZMap, tool: EndMill, p_start, p_end, tip_z_start, tip_z_end=None) -> np.ndarray:
    """Remove the material swept by the cutter moving straight from ``p_start`` to ``p_end``.

    The tip height varies linearly from ``tip_z_start`` to ``tip_z_end``; a cell is cut to
    the lowest tip height of the positions whose disk covers its centre (exact for a flat
    end mill on a straight move). Per-machine arguments broadcast over N.
    Returns the removed volume per machine [m^3], (N,).
    """
    n = zmap.n_machines
    p0 = np.broadcast_to(np.asarray(p_start, dtype=float), (n, 2))
    p1 = np.broadcast_to(np.asarray(p_end, dtype=float), (n, 2))
    z0 = np.broadcast_to(np.asarray(tip_z_start, dtype=float), (n,))
    z1 = z0 if tip_z_end is None else np.broadcast_to(np.asarray(tip_z_end, dtype=float), (n,))
    for name, arr in (("p_start", p0), ("p_end", p1), ("tip_z_start", z0), ("tip_z_end", z1)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
    radius = tool.radius
    xc, yc = zmap.cell_centers()
    removed = np.zeros(n)
    for m in range(n):  # one window per machine and move, vectorised over cells
        lo = np.minimum(p0[m], p1[m]) - radius
        hi = np.maximum(p0[m], p1[m]) + radius
        rows, cols = _window(zmap, lo, hi)
        gx, gy = np.meshgrid(xc[rows], yc[cols], indexing="ij")
        dvec = p1[m] - p0[m]
        length2 = float(dvec @ dvec)
        rel_x, rel_y = gx - p0[m, 0], gy - p0[m, 1]
        if length2 == 0.0:
            covered = rel_x**2 + rel_y**2 <= radius**2
            z_min = np.full(gx.shape, min(z0[m], z1[m]))
        else:
            # |c - p0 - u d| <= R  <=>  u in [u_c - w, u_c + w]   (quadratic in u)
            u_c = (rel_x * dvec[0] + rel_y * dvec[1]) / length2
            perp2 = rel_x**2 + rel_y**2 - u_c**2 * length2
            half = np.sqrt(np.maximum(radius**2 - perp2, 0.0) / length2)
            u_lo, u_hi = np.maximum(u_c - half, 0.0), np.minimum(u_c + half, 1.0)
            covered = (perp2 <= radius**2) & (u_lo <= u_hi)
            z_at = lambda u: z0[m] + (z1[m] - z0[m]) * u  # noqa: E731
            z_min = np.minimum(z_at(u_lo), z_at(u_hi))
        new_top = np.where(covered, z_min, np.inf)
        removed[m] = _lower(zmap, m, rows, cols, new_top)
    return removed


def cut_arc(zmap: ZMap, tool: EndMill, center, radius, start_angle, sweep, tip_z) -> np.ndarray:
    """Remove the material swept by the cutter along a circular arc at constant tip height.

    The tool axis moves on the circle of ``radius`` about ``center`` from ``start_angle``
    through ``sweep`` (counter-clockwise if > 0). Swept area = the annular sector of width D
    plus the two end disks. Returns the removed volume per machine [m^3], (N,).
    """
    n = zmap.n_machines
    c = np.broadcast_to(np.asarray(center, dtype=float), (n, 2))
    rho = finite_scalar("radius", radius, positive=True)
    start = finite_scalar("start_angle", start_angle)
    sweep = finite_scalar("sweep", sweep)
    z = np.broadcast_to(np.asarray(tip_z, dtype=float), (n,))
    if sweep == 0.0:
        raise ValueError("sweep must be non-zero")
    lo_angle = start if sweep > 0 else start + sweep
    r_tool = tool.radius
    xc, yc = zmap.cell_centers()
    removed = np.zeros(n)
    for m in range(n):
        rows, cols = _window(zmap, c[m] - rho - r_tool, c[m] + rho + r_tool)
        gx, gy = np.meshgrid(xc[rows], yc[cols], indexing="ij")
        dx, dy = gx - c[m, 0], gy - c[m, 1]
        r_cell = np.hypot(dx, dy)
        in_sector = np.mod(np.arctan2(dy, dx) - lo_angle, TWO_PI) <= abs(sweep)
        covered = in_sector & (np.abs(r_cell - rho) <= r_tool)
        for ang in (start, start + sweep):  # end disks
            ex, ey = c[m, 0] + rho * np.cos(ang), c[m, 1] + rho * np.sin(ang)
            covered |= (gx - ex) ** 2 + (gy - ey) ** 2 <= r_tool**2
        removed[m] = _lower(zmap, m, rows, cols, np.where(covered, z[m], np.inf))
    return removed
