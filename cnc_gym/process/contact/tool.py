"""The tool: a flat end mill (``EndMill``) as a cloud of edge points on its periphery
(``edge_cloud``), rotating with the spindle angle, with an optional helix lag (thesis sec. 2.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import finite_scalar, positive_int

TWO_PI = 2.0 * np.pi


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
