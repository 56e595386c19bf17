"""The workpiece as a Z-map (height field on a regular grid in the workpiece frame) and its
material removal: a move removes the swept area of the cutter once (``cut_line``, ``cut_arc``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cnc_gym._util.validation import finite_scalar, positive_int
from cnc_gym.process.contact.tool import TWO_PI, EndMill


@dataclass
class ZMap:
    """Height field of the stock for N machines on one grid (mutable: it is cut).

    ``heights[n, i, j]`` is the top of the material [m] over cell (i, j) of machine n, in
    the workpiece frame; cell (i, j) covers x in [x0 + i r, x0 + (i+1) r), y likewise. Where
    nothing is left the height equals ``floor``. ``pose`` is the workpiece frame in the
    machine base frame (e.g. ``workpiece_chain(...).fkine(q)``; the simulator sets it to its
    machine's ``workpiece_pose``): the frame the program's tool positions are given in.
    ``setup`` is the part's own rigid motion within that frame -- a 3+2 part turned by the
    rotary axes A, B (``cnc_gym.sim.stock.stock_pose``), identity for a 3-axis part: the
    heights are those of the moved part, and ``part_pose`` = pose @ setup is the part's frame
    in the base frame.
    """

    heights: np.ndarray
    x0: float
    y0: float
    resolution: float
    floor: float = 0.0
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    setup: np.ndarray = field(default_factory=lambda: np.eye(4))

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
        for name in ("pose", "setup"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (4, 4) or not np.all(np.isfinite(value)):
                raise ValueError(f"{name} must be a finite (4, 4) transform, got shape {value.shape}")
            setattr(self, name, value)

    @property
    def part_pose(self) -> np.ndarray:
        """(4, 4) the part's frame in the machine base frame: ``pose @ setup``."""
        return self.pose @ self.setup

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
        return ZMap(self.heights.copy(), self.x0, self.y0, self.resolution, self.floor, self.pose.copy(),
                    self.setup.copy())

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
