"""Machining programs and stock for the simulator: the thesis's runs and realistic cuts.

Programs are toolpaths of the tool tip in the workpiece frame (x, y in the table plane, z up
along the tool axis), metres and m/s. Feeds are derived from the feed per tooth f_z:
v_f = f_z N omega / (2 pi).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cnc_gym._util.validation import bounded_size, finite_scalar, positive_int
from cnc_gym.process.contact import ZMap
from cnc_gym.shop.gcode import parse
from cnc_gym.sim.program import MachiningProgram
from cnc_gym.sim.stock import MAX_GRID_CELLS, _grid_cells  # noqa: F401 (MAX_GRID_CELLS: this module's name for it before)
from cnc_gym.process.trajectory import Toolpath, TrapezoidalProfile

CM = 0.01
#: The part library: G-code programs shipped with the package (``part_path("pocket")``).
PARTS_DIR = Path(__file__).resolve().parent / "parts"
#: A G-code file's S may differ from the job's spindle speed by this much [rad/s] (the
#: rounding of S to whole rpm: 0.5 rpm).
SPINDLE_MATCH = 0.5 * 2 * np.pi / 60
#: Clearance of rapid moves above the stock [m].
CLEARANCE = 2e-3
#: Axis acceleration of cutting moves [m/s^2] (trajectory.Toolpath default).
ACCEL = 2.0
#: Most passes (toolpaths) one generated program may have.
MAX_PASSES = 10_000


def feed_rate(feed_per_tooth: float, flutes: int, spindle_speed: float) -> float:
    """Table feed v_f = f_z N omega / (2 pi) [m/s]."""
    f_z = finite_scalar("feed_per_tooth", feed_per_tooth, positive=True)
    n_flutes = positive_int("flutes", flutes)
    omega = finite_scalar("spindle_speed", spindle_speed, positive=True)
    return f_z * n_flutes * omega / (2 * np.pi)


def _straight_pass(x_from: float, x_to: float, y: float, top: float, depth: float, feed: float) -> Toolpath:
    """Rapid above the stock, plunge outside it, cut along x at ``feed``, retract."""
    return (
        Toolpath(start=(x_from, y, top + CLEARANCE), accel=ACCEL)
        .rapid_to((x_from, y, top - depth))
        .line_to((x_to, y, top - depth), feed=feed)
        .rapid_to((x_to, y, top + CLEARANCE))
    )


def _block_cut(length, width, top, depth, tool_diameter, feed, spindle_speed, margin):
    """The validated numbers every program of a block shares: (length, width, top, depth,
    tool radius, feed, spindle speed, margin), ``ValueError`` naming a bad one."""
    return (finite_scalar("length", length, positive=True), finite_scalar("width", width, positive=True),
            finite_scalar("top", top), finite_scalar("depth", depth, positive=True),
            0.5 * finite_scalar("tool_diameter", tool_diameter, positive=True), finite_scalar("feed", feed, positive=True),
            finite_scalar("spindle_speed", spindle_speed, positive=True), finite_scalar("margin", margin, nonnegative=True))


def slot_program(length: float, width: float, top: float, depth: float, tool_diameter: float, feed: float,
                 spindle_speed: float, slots: int | None = None, margin: float = 5e-3) -> MachiningProgram:
    """Parallel full-width slots across a ``length x width`` block, one per pass.

    Each pass: rapid to the entry side above the block, plunge outside it to the depth,
    slot straight through along x at ``feed``, retract. ``slots`` defaults to as many as fit.
    """
    length, width, top, depth, radius, feed, spindle_speed, margin = _block_cut(
        length, width, top, depth, tool_diameter, feed, spindle_speed, margin)
    diameter = 2 * radius
    n_fit = int(np.floor(width / diameter))
    if n_fit < 1:
        raise ValueError(f"tool_diameter={diameter} m is wider than the block ({width} m): no slot fits")
    slots = n_fit if slots is None else positive_int("slots", slots)
    bounded_size("slots", slots, MAX_PASSES, detail=f"a {width} m wide block and a {diameter} m tool")
    if slots > n_fit:
        raise ValueError(f"slots must lie in [1, {n_fit}] for a {width} m wide block and a {diameter} m tool, got {slots}")
    x_in, x_out = -diameter / 2 - margin, length + diameter / 2 + margin
    passes = [_straight_pass(x_in, x_out, diameter * (k + 0.5), top, depth, feed) for k in range(slots)]
    return MachiningProgram(tuple(passes), spindle_speed, name=f"slots {slots}x{length * 1e3:.0f} mm, a_p {depth * 1e3:.1f} mm")


def side_program(length: float, width: float, top: float, depth: float, radial_depth: float, tool_diameter: float,
                 feed: float, spindle_speed: float, passes: int = 4, margin: float = 5e-3) -> MachiningProgram:
    """Side milling (up-milling) of the block's y = 0 edge: each pass takes ``radial_depth`` off."""
    length, width, top, depth, radius, feed, spindle_speed, margin = _block_cut(
        length, width, top, depth, tool_diameter, feed, spindle_speed, margin)
    a_e = finite_scalar("radial_depth", radial_depth, positive=True)
    passes = bounded_size("passes", positive_int("passes", passes), MAX_PASSES)
    if a_e * passes >= width:
        raise ValueError(f"passes x radial_depth = {a_e * passes} must be below the width {width}")
    x_in, x_out = -radius - margin, length + radius + margin
    # the cutter reaches a_e past the current edge; feeding +x puts the material on the e_n
    # side (+y): up-milling, phi from 0 to arccos(1 - 2 a_e / D)
    paths = [_straight_pass(x_in, x_out, -radius + a_e * (k + 1), top, depth, feed) for k in range(passes)]
    return MachiningProgram(tuple(paths), spindle_speed, name=f"side milling a_e {a_e * 1e3:.1f} mm")


def pocket_program(length: float, width: float, top: float, depth: float, tool_diameter: float, feed: float,
                   spindle_speed: float, corner_radius: float | None = None, margin: float = 5e-3) -> MachiningProgram:
    """A U-shaped pocket groove in one pass, with arcs at its corners.

    Rapid above the block's left side, plunge outside it at y = R + margin, slot along +x,
    a 90 deg arc about the corner centre, slot along +y, a second 90 deg arc, slot back
    along -x out of the block, retract -- full-immersion slotting on lines and arcs (the
    arcs at constant height, as ``MachiningProgram`` requires). ``corner_radius`` of the tool
    centre's path defaults to the tool radius.
    """
    length, width, top, depth, radius, feed, spindle_speed, margin = _block_cut(
        length, width, top, depth, tool_diameter, feed, spindle_speed, margin)
    rc = radius if corner_radius is None else finite_scalar("corner_radius", corner_radius, positive=True)
    y0, y1 = radius + margin, width - radius - margin
    x_turn = length - radius - margin - rc  # where the first arc starts
    if y1 - y0 < 2 * rc or x_turn <= 0:
        raise ValueError(f"a pocket with corner_radius={rc} m and a {tool_diameter} m tool does not fit a "
                         f"{length} x {width} m block")
    x_in, z = -radius - margin, top - depth
    tp = (
        Toolpath(start=(x_in, y0, top + CLEARANCE), accel=ACCEL)
        .rapid_to((x_in, y0, z))
        .line_to((x_turn, y0, z), feed=feed)
        .arc((x_turn, y0 + rc, z), np.pi / 2, feed=feed, axis=(0.0, 0.0, 1.0))
        .line_to((x_turn + rc, y1 - rc, z), feed=feed)
        .arc((x_turn, y1 - rc, z), np.pi / 2, feed=feed, axis=(0.0, 0.0, 1.0))
        .line_to((x_in, y1, z), feed=feed)
        .rapid_to((x_in, y1, top + CLEARANCE))
    )
    return MachiningProgram((tp,), spindle_speed, name=f"pocket {length * 1e3:.0f}x{width * 1e3:.0f} mm, a_p {depth * 1e3:.1f} mm")


def block(length: float, width: float, height: float, resolution: float) -> ZMap:
    """A rectangular stock block with its corner at the workpiece origin."""
    length = finite_scalar("length", length, positive=True)
    width = finite_scalar("width", width, positive=True)
    height = finite_scalar("height", height, positive=True)
    resolution = finite_scalar("resolution", resolution, positive=True)
    _grid_cells(length, width, resolution)
    return ZMap.block(length, width, height, resolution)


# --------------------------------------------------------------------------- the thesis's run

#: Table 4.1 line in the x-y plane of the table [m], 4 cm/s over 2 s (sec. 4.2.1, 5.5).
THESIS_P_START = np.array([6.0, 8.0]) * CM
THESIS_P_END = np.array([10.0, 13.0]) * CM


def thesis_stock(resolution: float = 0.5e-3) -> ZMap:
    """Stock for the thesis's Figs. 5.15-5.17: a block under the Table 4.1 line whose top
    falls along the path (2 cm above the tool tip at x = 5.4 cm, 1 cm at x = 9.4 cm): the
    cutter is in contact from the start and the penetration -- the highest material on the
    leading half, which reaches 0.78 R behind the centre in x -- decreases from t = 0.25 s, as
    in the thesis's runs ("between 0.2 and 0.4 s beta increases despite the penetration
    decreasing")."""
    resolution = finite_scalar("resolution", resolution, positive=True)
    x0, y0 = 5.4 * CM, 6.0 * CM
    length, width = 7.0 * CM, 9.0 * CM
    nx, ny = _grid_cells(length, width, resolution)
    x = x0 + (np.arange(nx) + 0.5) * resolution
    top = 2.0 * CM - 0.25 * (x - x0)
    heights = np.repeat(top[:, None], ny, axis=1)
    return ZMap(heights, x0, y0, resolution)


def thesis_program(spindle_speed: float) -> MachiningProgram:
    """The thesis's 2-D planned trajectory (Table 4.1, t_f = 2 s, 4 cm/s) as a cutting move
    with the tool tip at z = 0, at ``spindle_speed`` (200, 300, 400 rad/s in Figs. 5.15-5.17)."""
    spindle_speed = finite_scalar("spindle_speed", spindle_speed, positive=True)
    length = float(np.linalg.norm(THESIS_P_END - THESIS_P_START))
    accel = TrapezoidalProfile(length, 2.0, 4.0 * CM).accel  # the same timing law as Table 4.1
    tp = Toolpath(start=(*THESIS_P_START, 0.0), accel=accel).line_to((*THESIS_P_END, 0.0), feed=4.0 * CM)
    return MachiningProgram((tp,), spindle_speed, name=f"thesis Table 4.1 line at {spindle_speed:.0f} rad/s")


# --------------------------------------------------------------------------- G-code parts

def parts() -> tuple[str, ...]:
    """Names of the part library's programs (``cnc_gym/shop/parts/*.nc``)."""
    return tuple(sorted(p.stem for p in PARTS_DIR.glob("*.nc")))


def part_path(name) -> Path:
    """A part library name ("pocket") or a path to a G-code file, as a path; ``ValueError``
    naming the library's parts for neither."""
    if isinstance(name, str) and name in parts():
        return PARTS_DIR / f"{name}.nc"
    if not isinstance(name, (str, Path)) or not Path(name).is_file():
        raise ValueError(f"program must be a G-code file or one of the part library's {list(parts())}, got {name!r}")
    return Path(name)


def gcode_rotary(source, tool: str) -> tuple:
    """(A, B) [rad] of a one-setup G-code part cut with catalogue ``tool`` (``gcode_program``'s file)."""
    program = parse(part_path(source), tools={0: tool, 1: tool})
    if not program.blocks:
        raise ValueError(f"program {program.name}: no feed moves (G1/G2/G3 or a cycle): a part needs a setup that cuts")
    return tuple(float(v) for v in program.blocks[0].rotary)


def gcode_program(source, tool: str, spindle_speed: float | None = None) -> MachiningProgram:
    """The part program of G-code ``source`` (a library name, a path) cut with catalogue
    ``tool`` as T1 (or T0): its single tool's moves (``cnc_gym.shop.gcode``). With
    ``spindle_speed`` [rad/s], the file's S must match it (``SPINDLE_MATCH``)."""
    path = part_path(source)
    program = parse(path, tools={0: tool, 1: tool})
    if len(program.blocks) != 1:
        raise ValueError(f"program {path.name}: a part of a scenario cuts with one tool in one setup, the file has "
                         f"{len(program.blocks)} blocks (tool changes or A/B setups)")
    machining = program.program(0)
    if spindle_speed is not None and abs(machining.spindle_speed - spindle_speed) > SPINDLE_MATCH:
        raise ValueError(f"program {path.name}: its S gives {machining.spindle_speed:.2f} rad/s, the job's spindle_speed "
                         f"is {spindle_speed:.2f} rad/s")
    return MachiningProgram(machining.passes, machining.spindle_speed, name=path.stem)
