"""The moves a G-code line commands, for the reader ``cnc_gym.shop.gcode``: arcs (G2/G3), the
drilling cycles (G73, G81-G83, G85, G89) expanded into rapids and feeds, and the
return-to-home moves (G28/G30). Plain geometry on program-frame points [m]: this module
reads no text and imports neither ``gcode`` nor ``programs``.

Sources: NIST RS274NGC Interpreter - Version 3 (T. Kramer, F. Proctor, E. Messina, NISTIR
6556, 2000): sec. 3.5.3 (arcs), 3.5.16 and 3.5.20 (canned cycles), 3.6.3 (G28/G30); the
LinuxCNC G-code reference (linuxcnc.org/docs/html/gcode/g-code.html: "G2, G3 Arc", "G28,
G28.1", "G30, G30.1", "G53", "G73", "G80-G89 Canned Cycles", "G81", "G82", "G83", "G98,
G99"); the Fanuc Series 0i-MD operator's manual (B-64304EN), "Canned cycle for drilling" and
"Reference position return". The ``*_line`` functions take the reader's modal state ``st``
(``ReaderState``: position, unit, absolute, plane, retract, cycle, homes, zero, dwell, and
the coordinate systems ``origins``, ``system``, ``g92`` of ``gcode_offsets``) and its
``emit(kind, point)``; absolute words are program coordinates (``ReaderState.origin()``).
"""

from __future__ import annotations

import math

import numpy as np

from cnc_gym._util.validation import bounded_size
from cnc_gym.process.trajectory import CUT, RAPID, CircularPath, HelicalPath
from cnc_gym.shop.gcode_offsets import polar as polar_xy

#: An arc's end may miss its circle by this much [m] (or 1e-4 of the radius, the larger) --
#: the rounding of a CAM post-processor's 3-4 decimals (LinuxCNC allows 0.002 mm / 0.1 %).
ARC_TOLERANCE = 2e-6
ARC_RELATIVE_TOLERANCE = 1e-4
#: Moves shorter than this [m] are dropped (a repeated position).
MIN_MOVE = 1e-9
#: G83's rapid back down stops this far above the hole's last depth, G73 backs off this far
#: after each peck [m]: LinuxCNC's G83_RAPID_DELTA and G73_RETRACT, 0.010 inch
#: (src/emc/rs274ngc/interp_cycles.cc; the LinuxCNC reference's "G73" and "G83").
PECK_CLEARANCE = 0.010 * 25.4e-3
#: Most pecks (every hole's, the L repeats included) and most L repeats one cycle line may expand
#: into, refused before expanding.
MAX_PECKS = 10_000
_SUB = "subroutines are not supported"
#: The codes the reader refuses, each with its reason (docs/gcode.md).
REFUSED = {
    "G74": "tapping cycles are not supported (the spindle reverses at the bottom)",
    "G84": "tapping cycles are not supported (the spindle reverses at the bottom)",
    **{f"G{n}": "boring cycles that stop or orient the spindle are not supported" for n in (76, 86, 87, 88)},
    **{f"G{n}": "lathe cycles are not supported (a mill's twin)" for n in (70, 71, 72, 7, 8)},
    "G5.2": "NURBS interpolation is not supported", "G5": "spline interpolation is not supported",
    "G5.1": "spline interpolation is not supported",
    "G41": "cutter radius compensation is not supported: give the tool-centre path (G40)",
    "G42": "cutter radius compensation is not supported: give the tool-centre path (G40)",
    "G41.1": "cutter radius compensation is not supported: give the tool-centre path (G40)",
    "G42.1": "cutter radius compensation is not supported: give the tool-centre path (G40)",
    "G43.1": "dynamic tool length offsets are not supported (the toolpath is the catalogue tool's tip)",
    "G43.2": "added tool length offsets are not supported (the toolpath is the catalogue tool's tip)",
    "G95": "feed per revolution is not supported: use G94 (feed per minute)",
    "G93": "inverse-time feed is not supported: use G94 (feed per minute)",
    "G96": "constant surface speed is not supported: use G97 (rpm)",
    "G52": "local coordinate offsets (G52) are not supported: use G92 or G10 L2 (gcode_offsets)",
    "G33": "spindle-synchronised motion is not supported", "G33.1": "rigid tapping is not supported",
    **{f"G38.{n}": "probing is not supported (a probe move ends where the probe trips)" for n in (2, 3, 4, 5)},
    "M98": _SUB, "M99": _SUB, "M97": _SUB, "G65": "macro calls are not supported",
    "G68": "coordinate rotation is not supported", "G68.2": "tilted work planes are not supported: use A/B positioning",
    "G15": "polar coordinates are not supported", "G16": "polar coordinates are not supported",
    "G51": "scaling is not supported",
}
_PLANES = {17: (0, 1, 2), 18: (2, 0, 1), 19: (1, 2, 0)}  # (u, v, normal) axes: right-handed about the normal
OFFSETS = {17: ("I", "J"), 18: ("K", "I"), 19: ("J", "K")}
_AXIS_OFFSET = {0: "I", 1: "J", 2: "K"}
#: The drilling cycles expanded here (canned cycles are group-1 motion codes).
CYCLES = ("G73", "G81", "G82", "G83", "G85", "G89")


class ReaderState:
    """The controller's modal state while ``gcode.parse`` reads (SI inside); the ``*_line``
    functions below read and update it."""

    def __init__(self, machine_zero) -> None:
        self.motion = None
        self.plane = 17
        self.unit = 1e-3  # G21
        self.absolute = True
        self.arc_absolute = False
        self.retract = 98  # G98: back to the initial Z (LinuxCNC's and Fanuc's default)
        self.cycle: dict = {}  # the sticky words of the modal drilling cycle (RS274NGC sec. 3.5.16)
        self.feed = None  # m/s
        self.rpm = None
        self.spindle = 0  # +1 M3, -1 M4, 0 off
        self.position = None  # (3,) m, None until the first X Y Z
        self.rotary = (0.0, 0.0)  # A, B [rad]
        self.t_selected = None
        self.t_active = None
        self.zero = np.array(machine_zero, dtype=float)
        self.homes = [np.zeros(3), np.zeros(3)]  # G28, G30 in machine coordinates (LinuxCNC: 0 until G28.1 / G30.1)
        self.dwell = 0.0
        self.origins = np.zeros((9, 3))  # G54..G59.3 origins in the program frame (gcode_offsets)
        self.system = 1  # G54
        self.g92 = np.zeros(3)  # the G92 offset [m] and its stored copy (LinuxCNC's 5211-5213)
        self.g92_saved = np.zeros(3)
        self.saved_modes: dict | None = None  # M70's saved modal state

    def origin(self) -> np.ndarray:
        """The program frame point of program coordinate 0: the active work coordinate system's
        origin plus the G92 offset (``gcode_offsets``)."""
        return self.origins[self.system - 1] + self.g92


def arc(start, target, *, clockwise: bool, plane: int, unit: float, values: dict, arc_absolute: bool,
        where: str, code: str, origin=(0.0, 0.0, 0.0)):
    """The G2/G3 move from ``start`` to ``target`` [m] in ``plane`` (17, 18, 19): I J K the
    centre (incremental from the start unless ``arc_absolute``, G90.1) or R the radius (R < 0:
    the arc over 180 deg), P the number of turns (LinuxCNC's "G2, G3 Arc"); an end = start
    with the centre form is a full circle (RS274NGC sec. 3.5.3: omitted axis words keep the
    current position, so ``G2 I-5`` turns once round); a move along the plane's normal: a
    helix. ``values``: the line's words, in program units; ``origin``: the program frame point
    of program coordinate 0 (where G90.1's absolute centres are measured from)."""
    u, v, w = _PLANES[plane]
    normal = np.zeros(3)
    normal[w] = -1.0 if clockwise else 1.0  # the direction of travel is right-handed about the axis
    a, b = start[[u, v]], target[[u, v]]
    chord = b - a
    d = float(np.hypot(*chord))
    turns = values.get("P", 1.0)
    if turns != int(turns) or turns < 1:
        raise ValueError(f"{where}: {code} P{turns:g}: the number of turns is a positive integer")
    turns = bounded_size("turns", int(turns), MAX_PECKS)
    if "R" in values:
        if any(k in values for k in "IJK"):
            raise ValueError(f"{where}: {code}: give the centre (I J K) or the radius (R), not both")
        r = values["R"] * unit
        if d < MIN_MOVE:
            raise ValueError(f"{where}: {code} R: a full circle needs the centre form (I J K)")
        if abs(r) < d / 2 - ARC_TOLERANCE:
            raise ValueError(f"{where}: {code} R{values['R']:g}: the end point is {d / unit:g} from the start, "
                             f"more than the diameter")
        h = np.sqrt(max(r * r - d * d / 4, 0.0))
        left = np.array([-chord[1], chord[0]]) / d  # left of the chord, in the plane (u, v)
        side = -1.0 if clockwise else 1.0  # a short arc's centre: right of the chord for G2, left for G3
        if r < 0:
            side = -side  # R < 0: the arc over 180 degrees
        center_uv = a + chord / 2 + side * h * left
    else:
        names = OFFSETS[plane]
        for axis_index, letter in _AXIS_OFFSET.items():
            if axis_index == w and letter in values:
                raise ValueError(f"{where}: {letter}: not an offset of the G{plane} plane (use {'/'.join(names)})")
        if not any(k in values for k in names):
            raise ValueError(f"{where}: {code}: an arc needs its centre (I J K) or its radius (R)")
        offsets = np.array([values.get(names[0], 0.0), values.get(names[1], 0.0)]) * unit
        center_uv = np.asarray(origin, dtype=float)[[u, v]] + offsets if arc_absolute else a + offsets
    r_start, r_end = float(np.hypot(*(a - center_uv))), float(np.hypot(*(b - center_uv)))
    tol = max(ARC_TOLERANCE, ARC_RELATIVE_TOLERANCE * r_start)
    if r_start < MIN_MOVE:
        raise ValueError(f"{where}: {code}: the centre is the start point (a zero radius)")
    if abs(r_end - r_start) > tol:
        raise ValueError(f"{where}: {code}: the end point is {abs(r_end - r_start) / unit:.6g} off the circle "
                         f"(radius {r_start / unit:g} at the start, {r_end / unit:g} at the end; tolerance "
                         f"{tol / unit:.3g})")
    ang_a = np.arctan2(*(a - center_uv)[::-1])
    ang_b = np.arctan2(*(b - center_uv)[::-1])
    sweep = float(np.mod((ang_a - ang_b) if clockwise else (ang_b - ang_a), 2 * np.pi))
    if sweep < 1e-12 or d < MIN_MOVE:
        sweep = 2 * np.pi  # end = start: a full circle
    sweep += 2 * np.pi * (turns - 1)
    center = np.array(start, dtype=float)
    center[[u, v]] = center_uv
    rise = float(target[w] - start[w])
    if abs(rise) > MIN_MOVE:
        return HelicalPath(normal, center, start, sweep, rise * normal[w])
    return CircularPath(normal, center, start, sweep)


def drill(code: str, position, holes, r_plane: float, bottom: float, clear: float, peck: float | None,
          where: str) -> list[tuple[str, np.ndarray]]:
    """[("rapid" | "feed", point)] of drilling cycle ``code`` from ``position`` [m] at each
    (x, y) of ``holes`` (the L repeats), in the XY plane (RS274NGC sec. 3.5.16, LinuxCNC
    "Canned Cycles"): if the tool is below the R plane it first rises to it (once); then, per
    hole, a rapid in XY, a rapid down to R, the cycle's moves (G81/G82: feed to the bottom;
    G83: pecks of ``peck``, each followed by a rapid out to R and a rapid back down to
    ``PECK_CLEARANCE`` above the depth reached; G73: pecks backing off ``PECK_CLEARANCE``;
    G85/G89: feed to the bottom and feed back out to R) and a rapid out to ``clear`` (R under
    G99, the higher of R and the initial Z under G98). A dwell (G82, G89 P) adds no move."""
    if bottom > r_plane:
        raise ValueError(f"{where}: {code}: the hole's bottom Z is above the R plane (RS274NGC sec. 3.5.16: an error)")
    if code in ("G73", "G83"):
        if peck is None or peck <= 0:
            raise ValueError(f"{where}: {code}: the peck depth Q must be positive")
        bounded_size("pecks", max(math.ceil((r_plane - bottom) / peck), 1), MAX_PECKS,
                     detail=f"{where}: {code} with Q = {peck * 1e3:g} mm over {(r_plane - bottom) * 1e3:g} mm")
    moves: list[tuple[str, np.ndarray]] = []
    p = np.array(position, dtype=float)

    def go(kind: str, x=None, y=None, z=None):
        nonlocal p
        q = p.copy()
        for i, value in enumerate((x, y, z)):
            if value is not None:
                q[i] = value
        if np.linalg.norm(q - p) > MIN_MOVE:
            moves.append((kind, q))
        p = q

    if p[2] < r_plane:
        go("rapid", z=r_plane)
    for x, y in holes:
        go("rapid", x=x, y=y)
        go("rapid", z=r_plane)
        if code in ("G81", "G82"):
            go("feed", z=bottom)
        elif code in ("G85", "G89"):
            go("feed", z=bottom)
            go("feed", z=r_plane)
        else:
            depth = r_plane
            while depth > bottom + MIN_MOVE:
                depth = max(depth - peck, bottom)
                go("feed", z=depth)
                if depth <= bottom + MIN_MOVE:
                    break
                if code == "G83":
                    go("rapid", z=r_plane)
                    go("rapid", z=min(depth + PECK_CLEARANCE, r_plane))
                else:
                    go("rapid", z=min(depth + PECK_CLEARANCE, r_plane))
        go("rapid", z=clear)
    return moves


def home(intermediate, home_point, axes) -> list[np.ndarray]:
    """The two rapids' ends of G28/G30 (RS274NGC sec. 3.6.3, LinuxCNC "G28, G28.1"): the
    ``intermediate`` point (the programmed axes; the others where they are), then the named
    ``axes`` (indices 0-2) at ``home_point`` -- every axis when none is named."""
    via = np.array(intermediate, dtype=float)
    end = via.copy()
    for i in (axes or (0, 1, 2)):
        end[i] = home_point[i]
    return [via, end]


def target_of(st, axes, polar=None, where: str = "") -> np.ndarray:
    """The programmed point of axis words ``axes`` (X Y Z or None), absolute (program
    coordinates from ``st.origin()``) or incremental; ``polar``: (radius, angle) words (either
    None) giving X and Y (``gcode_offsets.polar``)."""
    base = st.position if st.position is not None else st.zero  # the machine starts homed, at machine zero
    shift = st.origin()
    if st.absolute:
        point = np.array([base[i] if v is None else shift[i] + v * st.unit for i, v in enumerate(axes)])
    else:
        point = base + np.array([0.0 if v is None else v * st.unit for v in axes])
    if polar is not None and any(v is not None for v in polar):
        radius, theta = polar
        xy = polar_xy(base[:2] - shift[:2], None if radius is None else radius * st.unit, theta, st.absolute, where)
        point[:2] = shift[:2] + np.array(xy)
    return point


def home_line(st, code: str, axes, values: dict, emit, where: str):
    """G28 / G30 (rapids through the programmed point to the stored position, machine
    coordinates from ``st.zero``) and G28.1 / G30.1 (store the current position). Returns the
    rotary position (A, B) a rotary homing line asks for, which the reader applies as it does
    A/B words (a new setup); None otherwise."""
    if code in ("G28.1", "G30.1"):
        if any(v is not None for v in axes) or st.position is None:
            raise ValueError(f"{where}: {code}: stores the current position: no axis words, after a first move")
        st.homes[0 if code == "G28.1" else 1] = st.position - st.zero
        return
    named = tuple(i for i, v in enumerate(axes) if v is not None)
    rotary = [k for k in "AB" if k in values]
    if rotary and not named:
        return tuple(0.0 if k in rotary else old for k, old in zip("AB", st.rotary))  # A, B home at 0
    if rotary:
        raise ValueError(f"{where}: {code}: home the rotary axes (A/B) on a line of their own")
    for point in home(target_of(st, axes), st.zero + st.homes[0 if code == "G28" else 1], named):
        emit(RAPID, point)


def cycle_line(st, values: dict, axes, emit, where: str) -> None:
    """A drilling-cycle line: its words (sticky Z, R, P, Q while the cycle is modal), the L
    repeats, absolute (program coordinates) or incremental (G91: R from the initial Z, Z from
    R, X Y and the polar @ ^ per repeat), expanded by ``gcode_moves.drill``."""
    code = st.motion
    if st.plane != 17:
        raise ValueError(f"{where}: {code}: drilling outside the XY plane (G18/G19) is not supported: the twin "
                         f"drills along Z")
    if st.position is None:
        st.position = st.zero.copy()  # the machine starts homed, at machine zero
    words = {}
    for letter in "ZRPQ":
        value = values.get(letter, st.cycle.get(letter))
        if value is None and (letter in "ZR" or (letter == "Q" and code in ("G73", "G83"))):
            raise ValueError(f"{where}: {code}: no {letter} given for the cycle (RS274NGC sec. 3.5.16)")
        words[letter] = value
        st.cycle[letter] = value
    repeats = values.get("L", 1)
    if repeats != int(repeats) or not 1 <= repeats <= MAX_PECKS:
        raise ValueError(f"{where}: {code} L{repeats:g}: the repeats L are an integer in 1..{MAX_PECKS}")
    old = st.position.copy()
    u, shift = st.unit, st.origin()
    radius, theta = values.get("@"), values.get("^")
    if st.absolute:
        r_plane, bottom = shift[2] + words["R"] * u, shift[2] + words["Z"] * u
        x, y = target_of(st, axes, (radius, theta), where)[:2]
        holes = [(x, y)] * int(repeats)
    else:
        r_plane = old[2] + words["R"] * u
        bottom = r_plane + words["Z"] * u
        dx, dy = ((axes[i] or 0.0) * u for i in (0, 1))
        holes, xy = [], old[:2] - shift[:2]  # program XY: polar steps turn about the program origin
        for _ in range(int(repeats)):  # per repeat: the X Y step, then the polar step (LinuxCNC's CYCLE_MACRO)
            xy = xy + (dx, dy)
            if radius is not None or theta is not None:
                xy = np.array(polar_xy(xy, None if radius is None else radius * u, theta, False, where))
            holes.append(tuple(shift[:2] + xy))
    clear = r_plane if st.retract == 99 else max(old[2], r_plane)
    peck = None if words["Q"] is None else abs(words["Q"]) * u
    if words["P"] is not None and code in ("G82", "G89"):
        if words["P"] < 0:
            raise ValueError(f"{where}: {code} P{words['P']:g}: the dwell must be non-negative")
        st.dwell += words["P"] * len(holes)
    if code in ("G73", "G83") and peck is not None and peck > 0 and bottom < r_plane:
        # the line's whole expansion, every hole's pecks, refused before expanding (MAX_PECKS)
        bounded_size("pecks", len(holes) * math.ceil((r_plane - bottom) / peck), MAX_PECKS,
                     detail=f"{where}: {code} L{len(holes)} with Q = {peck * 1e3:g} mm over "
                            f"{(r_plane - bottom) * 1e3:g} mm")
    for kind, point in drill(code, old, holes, r_plane, bottom, clear, peck, where):
        emit(CUT if kind == "feed" else RAPID, point)
