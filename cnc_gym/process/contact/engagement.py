"""Engagement of the tool's edge points with the Z-map, batched over N machines and M positions:
the engaged points, their uncut chip thickness h = f_z sin(phi), the axial depth of cut, entry and
exit angles (Altintas 2012, ch. 2; the package docstring states the conventions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym.process.contact.tool import TWO_PI, EdgeCloud, EndMill
from cnc_gym.process.contact.zmap import ZMap, _batched, _frame

#: Inset of the periphery scan, in grid cells: half a cell diagonal (see engagement_profile).
SCAN_INSET = 0.5 * np.sqrt(2.0)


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
