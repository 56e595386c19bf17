"""Stock height maps below both ``programs`` and ``gcode``: the grid bound of a Z-map, and a
block posed by the rotary axes A, B through the workpiece chain (3+2 setups).

A and B pose the workpiece through the workpiece chain (thesis ch. 3, Table 3.2, eq. 3.12):
A is its joint theta2 (the tilt about X), B its joint theta3 (the table's turn, about the tool
axis when A = 0: a C-type axis in ISO 841's names, called B here as the issue's machine
does). The program frame is the machine's G-code frame: Z along the tool axis away from the
table (the chain's base +y, since the tool axis z_e of eq. 3.6 points along -y), X the base
x, Y = Z x X.
"""

from __future__ import annotations

import numpy as np

from cnc_gym._util.validation import MAX_SIZE, bounded_size, finite_scalar
from cnc_gym.machine.kinematics import thesis_workpiece_chain
from cnc_gym.process.contact import ZMap

#: Most cells (per machine) a stock height map may have, refused before allocating.
MAX_GRID_CELLS = MAX_SIZE
#: The program frame in the chain's base frame: rows X_g = x_b, Y_g = -z_b, Z_g = y_b.
PROGRAM_FROM_BASE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _grid_cells(length: float, width: float, resolution: float) -> tuple[int, int]:
    """(nx, ny) cells of a ``length x width`` map at ``resolution``, bounded before allocating."""
    nx, ny = round(length / resolution), round(width / resolution)
    bounded_size("grid cells", float(nx) * float(ny), MAX_GRID_CELLS,
                 detail=f"{length} m x {width} m at resolution={resolution} m; coarsen the resolution")
    if nx < 1 or ny < 1:
        raise ValueError(f"resolution={resolution} is coarser than the stock ({length} x {width})")
    return int(nx), int(ny)


def rotary_chain():
    """The workpiece chain whose joints theta2, theta3 are A, B: the thesis's Table 3.2 with
    its illustrative offsets (``kinematics.THESIS_WORKPIECE_OFFSETS``: a_bar 10 cm,
    a1_bar = a2_bar = 5 cm), the machine presets' chain."""
    return thesis_workpiece_chain()


def stock_pose(rotary, chain=None) -> np.ndarray:
    """(4, 4): the rigid motion that takes the stock from A = B = 0 to ``rotary`` = (A, B)
    [rad], in the program frame: M T(q) T(q_0)^-1 M^T with T the chain's fkine (eq. 3.12),
    q = (0, A, B) and M = ``PROGRAM_FROM_BASE``."""
    a, b = (float(v) for v in rotary)
    chain = rotary_chain() if chain is None else chain
    relative = chain.fkine(np.array([0.0, a, b])) @ np.linalg.inv(chain.fkine(np.zeros(3)))
    m = np.eye(4)
    m[:3, :3] = PROGRAM_FROM_BASE
    return m @ relative @ m.T


def posed_stock(length: float, width: float, height: float, rotary, resolution: float, chain=None) -> ZMap:
    """The Z-map of the block [0, length] x [0, width] x [0, height] (program frame at A = B
    = 0) posed by ``stock_pose(rotary)``: over the posed block's footprint, each cell's top is
    where a vertical line through its centre leaves the block (the slab method); cells it
    misses, and the floor, are at the posed block's lowest point. ``ZMap.setup`` holds the motion
    (``ZMap.pose``, the program frame in the machine base frame, stays the identity until a
    simulator sets its machine's)."""
    size = np.array([finite_scalar(n, v, positive=True) for n, v in
                     (("length", length), ("width", width), ("height", height))])
    resolution = finite_scalar("resolution", resolution, positive=True)
    pose = stock_pose(rotary, chain)
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)]) * size
    posed = corners @ pose[:3, :3].T + pose[:3, 3]
    lo, hi = posed.min(axis=0), posed.max(axis=0)
    nx, ny = _grid_cells(hi[0] - lo[0], hi[1] - lo[1], resolution)
    x = lo[0] + (np.arange(nx) + 0.5) * resolution
    y = lo[1] + (np.arange(ny) + 0.5) * resolution
    gx, gy = np.meshgrid(x, y, indexing="ij")
    # the line (x, y, z) in the block's frame: a + z d, with d = R^T e_z
    rot, t = pose[:3, :3], pose[:3, 3]
    origin = np.stack([gx - t[0], gy - t[1], np.full_like(gx, -t[2])], axis=-1) @ rot  # R^T (p - t)
    d = rot[2]  # R^T e_z
    z_in, z_out = np.full(gx.shape, -np.inf), np.full(gx.shape, np.inf)
    for i in range(3):
        if abs(d[i]) < 1e-12:
            inside = (origin[..., i] >= 0.0) & (origin[..., i] <= size[i])
            z_out = np.where(inside, z_out, -np.inf)
            continue
        z1, z2 = (0.0 - origin[..., i]) / d[i], (size[i] - origin[..., i]) / d[i]
        z_in, z_out = np.maximum(z_in, np.minimum(z1, z2)), np.minimum(z_out, np.maximum(z1, z2))
    floor = float(lo[2])
    heights = np.where(z_out >= z_in, np.clip(z_out, floor, None), floor)
    return ZMap(heights, float(lo[0]), float(lo[1]), resolution, floor=floor, setup=pose)
