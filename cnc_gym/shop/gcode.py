"""G-code (ISO 6983 / RS-274) programs read into the project's toolpaths.

``parse(source, *, tools=None)`` reads a program -- a path, a string, or lines -- and
returns a :class:`GcodeProgram`: one :class:`GcodeBlock` per tool in use, each with its
catalogue ``tool``, its ``toolpath`` (a 3-D :class:`cnc_gym.process.trajectory.Toolpath` of the tool
tip, metres, m/s) and its ``spindle_speed`` [rad/s]; ``cut_length`` and ``rapid_length`` [m]
sum the feed moves (G1/G2/G3) and the rapid moves (G0). ``GcodeProgram.program(k)`` is block
k as the simulator's ``MachiningProgram``.

Words (letter + number, with or without spaces: ``G0Z10`` = ``G0 Z 10``), comments ``( )``
and ``;``, line numbers ``N``, ``%`` tape marks. Modal state carries across lines:

| code | meaning | modal group |
|---|---|---|
| G0, G1 | rapid, linear feed move | motion |
| G2, G3 | arc clockwise / counter-clockwise (I J K centre, or R: R < 0 the arc over 180 deg); end = start with I J K: a full circle; a move along the plane's normal axis: a helix | motion |
| G17, G18, G19 | arc plane XY, ZX, YZ | plane |
| G20, G21 | inches, millimetres | units |
| G90, G91 | absolute, incremental X Y Z | distance |
| G90.1, G91.1 | absolute, incremental (default) I J K | arc distance |
| F | feed per minute (mm/min or in/min) | |
| S, M3, M4, M5 | spindle speed [rpm], on clockwise / counter-clockwise, off | |
| T, M6 | select, change tool (``tools`` maps T numbers to catalogue tool names) | |
| A, B | rotary axes [deg]: positioning only (3+2), on a line with no feed move | |
| M2, M30 | end of program (later lines ignored) | |

Accepted and changing nothing the twin models (``NO_OP_CODES``): G54-G59 (work offsets, at
zero), G40 (cutter compensation off), G49 / G43 with H (tool length: the catalogue's), G80
(no canned cycle), G94 (feed per minute, the only feed mode), G17 repeated; M7, M8, M9
(coolant: not modelled). Every other code -- canned cycles G81-G89, NURBS G5.2, cutter
radius compensation G41/G42, subroutines M98/M99, O-words, parameters ``#`` and expressions
``[ ]``, feed per revolution G95, ... -- is refused with a ``ValueError`` naming the line,
the word and why; so is an arc whose end is not on its circle (``ARC_TOLERANCE``), a feed
move with the spindle off or without a feed, a feed move that changes A or B (simultaneous
5-axis), or a tool not in ``tools``.

A and B pose the workpiece through the workpiece chain (thesis ch. 3, Table 3.2, eq. 3.12):
A is its joint theta2 (the tilt about X), B its joint theta3 (the table's turn, about the tool
axis when A = 0: a C-type axis in ISO 841's names, called B here as the issue's machine
does). A change of A or B starts a new block (a new setup); ``GcodeBlock.rotary`` holds its
(A, B) [rad], ``stock_pose(rotary)`` the rigid motion of the stock in the program frame and
``posed_stock`` the height map of a block posed so -- the Z-map the block's moves cut. The
program frame is the machine's G-code frame: Z along the tool axis away from the table (the
chain's base +y, since the tool axis z_e of eq. 3.6 points along -y), X the base x, Y = Z x X.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cnc_gym.process.trajectory import CUT, CircularPath, HelicalPath, LinearPath, Toolpath

MM = 1e-3
INCH = 25.4e-3
MINUTE = 60.0
RPM = 2.0 * np.pi / 60.0
#: An arc's end may miss its circle by this much [m] (or 1e-4 of the radius, the larger) --
#: the rounding of a CAM post-processor's 3-4 decimals (LinuxCNC allows 0.002 mm / 0.1 %).
ARC_TOLERANCE = 2e-6
ARC_RELATIVE_TOLERANCE = 1e-4
#: Axis acceleration of every move [m/s^2] (the programs module's, a machining centre's).
ACCEL = 2.0
#: Rapid traverse [m/s] (30 m/min).
RAPID_SPEED = 0.5
#: Moves shorter than this [m] are dropped (a repeated position).
MIN_MOVE = 1e-9
NO_OP_CODES = ("G40", "G43", "G49", "G54", "G55", "G56", "G57", "G58", "G59", "G80", "G94", "M7", "M8", "M9")
_REFUSED = {
    **{f"G{n}": "canned cycles are not supported; post-process the program with the cycle expanded into G0/G1 moves"
       for n in range(81, 90)},
    "G5.2": "NURBS interpolation is not supported", "G5": "spline interpolation is not supported",
    "G41": "cutter radius compensation is not supported: give the tool-centre path (G40)",
    "G42": "cutter radius compensation is not supported: give the tool-centre path (G40)",
    "G95": "feed per revolution is not supported: use G94 (feed per minute)",
    "G93": "inverse-time feed is not supported: use G94 (feed per minute)",
    "M98": "subroutines are not supported", "M99": "subroutines are not supported",
    "G68": "coordinate rotation is not supported", "G68.2": "tilted work planes are not supported: use A/B positioning",
}
#: Codes that set one modal value of the controller: code -> (state field, value).
_MODAL = {"G17": ("plane", 17), "G18": ("plane", 18), "G19": ("plane", 19), "G20": ("unit", INCH), "G21": ("unit", MM),
          "G90": ("absolute", True), "G91": ("absolute", False), "G90.1": ("arc_absolute", True),
          "G91.1": ("arc_absolute", False), "M3": ("spindle", 1), "M4": ("spindle", -1), "M5": ("spindle", 0)}
_WORD = re.compile(r"([A-Za-z])\s*([+-]?(?:\d+\.?\d*|\.\d+))")
_PLANES = {17: (0, 1, 2), 18: (2, 0, 1), 19: (1, 2, 0)}  # (u, v, normal) axes: right-handed about the normal
_OFFSETS = {17: ("I", "J"), 18: ("K", "I"), 19: ("J", "K")}
_AXIS_OFFSET = {0: "I", 1: "J", 2: "K"}


#: The program frame in the chain's base frame: rows X_g = x_b, Y_g = -z_b, Z_g = y_b.
PROGRAM_FROM_BASE = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def rotary_chain():
    """The workpiece chain whose joints theta2, theta3 are A, B: the thesis's Table 3.2 with
    its illustrative offsets (a_bar 10 cm, a1_bar = a2_bar = 5 cm; ``figures.thesis_workpiece_chain``)."""
    from cnc_gym.machine.kinematics import workpiece_chain

    return workpiece_chain(a_bar=0.10, a1_bar=0.05, a2_bar=0.05)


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


def posed_stock(length: float, width: float, height: float, rotary, resolution: float, chain=None):
    """The Z-map of the block [0, length] x [0, width] x [0, height] (program frame at A = B
    = 0) posed by ``stock_pose(rotary)``: over the posed block's footprint, each cell's top is
    where a vertical line through its centre leaves the block (the slab method); cells it
    misses, and the floor, are at the posed block's lowest point. ``ZMap.pose`` holds the pose."""
    from cnc_gym._util.validation import finite_scalar
    from cnc_gym.process.contact import ZMap
    from cnc_gym.shop.programs import _grid_cells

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
    return ZMap(heights, float(lo[0]), float(lo[1]), resolution, floor=floor, pose=pose)


@dataclass(frozen=True)
class GcodeBlock:
    """The moves of one tool: ``tool`` (catalogue name), ``t_number``, ``toolpath`` (tip, m),
    ``spindle_speed`` [rad/s] (the S of its feed moves), ``direction`` (+1 M3, -1 M4) and
    ``rotary`` (A, B) [rad] of its feed moves; ``cut_length``, ``rapid_length`` [m]."""

    tool: str
    t_number: int
    toolpath: Toolpath
    spindle_speed: float
    direction: int
    rotary: tuple
    cut_length: float
    rapid_length: float


@dataclass(frozen=True)
class GcodeProgram:
    """A parsed program: ``blocks`` (one per tool change), ``cut_length``, ``rapid_length`` [m]."""

    blocks: tuple
    name: str = "gcode"

    @property
    def cut_length(self) -> float:
        return float(sum(b.cut_length for b in self.blocks))

    @property
    def rapid_length(self) -> float:
        return float(sum(b.rapid_length for b in self.blocks))

    def stock(self, block: int, length: float, width: float, height: float, resolution: float):
        """The Z-map block ``block`` cuts: the block [0, length] x [0, width] x [0, height]
        posed at its (A, B) (``posed_stock``)."""
        self.program(block)  # checks the index
        return posed_stock(length, width, height, self.blocks[block].rotary, resolution)

    def program(self, block: int = 0):
        """Block ``block`` as the simulator's ``MachiningProgram`` (one pass, its spindle speed)."""
        from cnc_gym.sim.program import MachiningProgram

        if not isinstance(block, (int, np.integer)) or not 0 <= block < len(self.blocks):
            raise ValueError(f"block must be an index in 0..{len(self.blocks) - 1}, got {block!r}")
        b = self.blocks[block]
        return MachiningProgram((b.toolpath,), b.spindle_speed, name=f"{self.name}[{block}]")


class _State:
    """The controller's modal state while reading (SI inside)."""

    def __init__(self) -> None:
        self.motion = None
        self.plane = 17
        self.unit = MM
        self.absolute = True
        self.arc_absolute = False
        self.feed = None  # m/s
        self.rpm = None
        self.spindle = 0  # +1 M3, -1 M4, 0 off
        self.position = None  # (3,) m, None until the first X Y Z
        self.rotary = (0.0, 0.0)  # A, B [rad]
        self.t_selected = None
        self.t_active = None


def _is_file(text: str) -> bool:
    try:
        return len(text) < 4096 and Path(text).is_file()
    except (OSError, ValueError):
        return False


def _lines(source) -> tuple[list[str], str]:
    if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source and (_is_file(source) or source.strip()
                                    .lower().endswith((".nc", ".gcode", ".ngc", ".tap", ".cnc", ".txt")))):
        path = Path(source)
        if not path.is_file():
            raise ValueError(f"source: no G-code file {str(path)!r}")
        return path.read_text().splitlines(), path.stem
    if isinstance(source, str):
        return source.splitlines(), "gcode"
    if isinstance(source, (list, tuple)) and all(isinstance(s, str) for s in source):
        return [s.rstrip("\n") for s in source], "gcode"
    raise ValueError(f"source must be a path, a G-code string or a list of lines, got {type(source).__name__}")


def _strip(text: str, where: str) -> str:
    """The line without its comments: ``( ... )`` and everything after ``;``."""
    out, depth = [], 0
    for ch in text:
        if ch == ";" and depth == 0:
            break
        if ch == "(":
            if depth:
                raise ValueError(f"{where}: nested comment '('")
            depth = 1
        elif ch == ")":
            if not depth:
                raise ValueError(f"{where}: ')' without '('")
            depth = 0
        elif not depth:
            out.append(ch)
    if depth:
        raise ValueError(f"{where}: comment '(' not closed")
    return "".join(out)


def _words(text: str, where: str) -> list[tuple[str, float, str]]:
    """[(LETTER, value, text)] of a comment-free line; anything else is refused."""
    words, pos = [], 0
    body = text.strip()
    while pos < len(body):
        if body[pos].isspace():
            pos += 1
            continue
        m = _WORD.match(body, pos)
        if m is None:
            rest = body[pos:pos + 12]
            why = ("parameters and expressions are not supported" if any(c in body[pos:] for c in "#[]=") else
                   "not a G-code word (a letter and a number)")
            raise ValueError(f"{where}: {rest!r}: {why}")
        letter, number = m.group(1).upper(), m.group(2)
        words.append((letter, float(number), f"{letter}{number}"))
        pos = m.end()
    return words


def _code(letter: str, value: float) -> str:
    return f"{letter}{value:g}" if value != int(value) else f"{letter}{int(value)}"


def parse(source, *, tools: dict | None = None) -> GcodeProgram:
    """Read ``source`` (a path, a string or lines) into a :class:`GcodeProgram` (module
    docstring). ``tools``: {T number: catalogue tool name}; needed as soon as a T word
    appears (a program without T cuts with tool ``tools.get(0)`` or, without ``tools``,
    the catalogue's ``carbide-4f-d20``)."""
    from cnc_gym.process.materials import get_tool

    tools = {} if tools is None else dict(tools)
    for t, name in tools.items():
        if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or t < 0:
            raise ValueError(f"tools: keys must be T numbers (non-negative integers), got {t!r}")
        get_tool(name)
    lines, name = _lines(source)
    st = _State()
    blocks: list[GcodeBlock] = []
    current: dict | None = None

    def tool_name(t):
        if t is None:
            return tools.get(0, "carbide-4f-d20")
        if t not in tools:
            raise ValueError(f"{where}: T{t}: no catalogue tool for T{t}; give tools={{{t}: 'catalogue-name'}}")
        return tools[t]

    def close():
        nonlocal current
        if current is not None and current["toolpath"].segments:
            if current["rpm"] is None:
                raise ValueError(f"{current['where']}: the tool cuts with no spindle speed (S)")
            blocks.append(GcodeBlock(current["tool"], -1 if current["t"] is None else current["t"], current["toolpath"],
                                     current["rpm"] * RPM, current["dir"], current["rotary"], current["cut"],
                                     current["rapid"]))
        current = None

    ended = False
    where = "line 0"
    for number, raw in enumerate(lines, start=1):
        where = f"line {number}"
        text = _strip(raw, where).strip()
        if not text or text == "%":
            continue
        if text.startswith("/"):
            raise ValueError(f"{where}: '/': block delete is not supported")
        words = _words(text, where)
        if words and words[0][0] == "N":
            where = f"line {number} ({words[0][2]})"
            words = words[1:]
        if ended:
            continue
        values: dict[str, float] = {}
        codes = [_code(letter, value) for letter, value, _ in words if letter in "GM"]
        for code in codes:  # a refused code is named before its words (G83's Q, M98's P)
            if code in _REFUSED:
                raise ValueError(f"{where}: {code}: {_REFUSED[code]}")
        for letter, value, word in words:
            if letter in "GM":
                continue
            elif letter == "O":
                raise ValueError(f"{where}: {word}: program numbers / subroutines (O-words) are not supported")
            elif letter == "N":
                raise ValueError(f"{where}: {word}: a line number must open the line")
            elif letter in "XYZIJKRFSTAB" or (letter == "H" and "G43" in codes):
                if letter in values:
                    raise ValueError(f"{where}: {word}: {letter} given twice on one line")
                values[letter] = value
            elif letter in "HD":
                raise ValueError(f"{where}: {word}: {letter} words (offset registers) are only accepted with G43")
            else:
                raise ValueError(f"{where}: {word}: the word {letter} is not supported")
        for code in codes:  # units first: F on a G20/G21 line is in the new unit
            if code in ("G20", "G21"):
                setattr(st, *_MODAL[code])
        if "F" in values:
            if values["F"] <= 0:
                raise ValueError(f"{where}: F{values['F']:g}: the feed must be positive")
            st.feed = values["F"] * st.unit / MINUTE
        if "S" in values:
            if values["S"] < 0:
                raise ValueError(f"{where}: S{values['S']:g}: the spindle speed must be non-negative")
            st.rpm = values["S"]
        if "T" in values:
            t = values["T"]
            if t != int(t) or t < 0:
                raise ValueError(f"{where}: T{t:g}: a tool number is a non-negative integer")
            st.t_selected = int(t)
            tool_name(st.t_selected)
        motion_on_line = None
        for code in codes:
            if code in ("G0", "G1", "G2", "G3"):
                if motion_on_line is not None:
                    raise ValueError(f"{where}: {code}: two motion codes on one line")
                motion_on_line = code
            elif code in _MODAL:
                setattr(st, *_MODAL[code])
            elif code == "M6":
                if st.t_selected is None:
                    raise ValueError(f"{where}: M6: tool change with no tool selected (T)")
                close()
                st.t_active = st.t_selected
            elif code in ("M2", "M30"):
                ended = True
            elif code in NO_OP_CODES:
                if code == "G43" and "H" not in values:
                    raise ValueError(f"{where}: G43: tool length compensation needs H (the tool's length register)")
            else:
                raise ValueError(f"{where}: {code}: not supported (supported: G0-G3, G17-G21, G90/G91, G90.1/G91.1, "
                                 f"M2-M6, M30 and the no-op codes {', '.join(NO_OP_CODES)})")
        if motion_on_line is not None:
            st.motion = motion_on_line
        axes = [values.get(k) for k in "XYZ"]
        rotary = [values.get(k) for k in "AB"]
        if any(v is not None for v in rotary):
            new = tuple(np.deg2rad(v) if v is not None else old for v, old in zip(rotary, st.rotary))
            if new != st.rotary and (st.motion in ("G1", "G2", "G3") and any(v is not None for v in axes)):
                raise ValueError(f"{where}: A/B: a feed move that turns a rotary axis (simultaneous 5-axis) is not "
                                 f"supported; position A and B on their own line or with G0 (3+2)")
            if new != st.rotary and current is not None and current["toolpath"].segments:
                close()  # the stock is re-posed: the moves after it are another setup
            st.rotary = new
        if not any(v is not None for v in axes):
            if any(k in values for k in "IJKR"):
                raise ValueError(f"{where}: an arc needs its end point (X Y Z)")
            continue
        if st.motion is None:
            raise ValueError(f"{where}: a move with no motion code (G0/G1/G2/G3) in effect")
        base = st.position if st.position is not None else np.zeros(3)
        if st.absolute:
            target = np.array([base[i] if v is None else v * st.unit for i, v in enumerate(axes)])
        else:
            target = base + np.array([0.0 if v is None else v * st.unit for v in axes])
        if st.position is None:
            if st.motion != "G0":
                raise ValueError(f"{where}: {st.motion}: the first move must be a rapid (G0) to a known position")
            st.position = target  # the first position: where the first block starts
            continue
        if current is None:
            current = _new_block(st, tool_name(st.t_active), where)
        tp = current["toolpath"]
        if st.motion == "G0":
            if np.linalg.norm(target - st.position) > MIN_MOVE:
                tp = tp.rapid_to(target)
                current["rapid"] += float(np.linalg.norm(target - st.position))
        else:
            if st.feed is None:
                raise ValueError(f"{where}: {st.motion}: a feed move with no feed (F) given")
            if st.spindle == 0 or not st.rpm:
                raise ValueError(f"{where}: {st.motion}: a feed move with the spindle off (M3/M4 and S > 0 first)")
            if current["rpm"] is None:
                current["rpm"], current["dir"], current["rotary"] = st.rpm, st.spindle, st.rotary
            elif current["rpm"] != st.rpm or current["dir"] != st.spindle:
                raise ValueError(f"{where}: S{st.rpm:g}: the spindle speed changes between feed moves of one tool "
                                 f"(the simulator cuts a block at one speed); change it with a tool change")
            if st.motion == "G1":
                length = float(np.linalg.norm(target - st.position))
                if length > MIN_MOVE:
                    tp = tp.append(LinearPath(st.position, target), st.feed, CUT)
                    current["cut"] += length
            else:
                path = _arc(st, values, target, where)
                tp = tp.append(path, st.feed, CUT)
                current["cut"] += float(path.length)
                target = path.end  # on the circle (the programmed end is within ARC_TOLERANCE of it)
        current["toolpath"] = tp
        st.position = target
    close()
    if not blocks:
        raise ValueError(f"source: the program {name!r} has no moves")
    return GcodeProgram(tuple(blocks), name)


def _new_block(st: _State, tool: str, where: str) -> dict:
    """A block being read: its moves start at the current position."""
    return {"tool": tool, "t": st.t_active, "toolpath": Toolpath(start=st.position, accel=ACCEL, rapid_speed=RAPID_SPEED),
            "rpm": None, "dir": st.spindle, "rotary": st.rotary, "cut": 0.0, "rapid": 0.0, "where": where}


def _arc(st: _State, values: dict, target: np.ndarray, where: str):
    """The G2/G3 move from ``st.position`` to ``target`` in the active plane."""
    u, v, w = _PLANES[st.plane]
    start = st.position
    clockwise = st.motion == "G2"
    normal = np.zeros(3)
    normal[w] = -1.0 if clockwise else 1.0  # the direction of travel is right-handed about the axis
    a, b = start[[u, v]], target[[u, v]]
    chord = b - a
    d = float(np.hypot(*chord))
    if "R" in values:
        if any(k in values for k in "IJK"):
            raise ValueError(f"{where}: {st.motion}: give the centre (I J K) or the radius (R), not both")
        r = values["R"] * st.unit
        if d < MIN_MOVE:
            raise ValueError(f"{where}: {st.motion} R: a full circle needs the centre form (I J K)")
        if abs(r) < d / 2 - ARC_TOLERANCE:
            raise ValueError(f"{where}: {st.motion} R{values['R']:g}: the end point is {d / st.unit:g} from the start, "
                             f"more than the diameter")
        h = np.sqrt(max(r * r - d * d / 4, 0.0))
        left = np.array([-chord[1], chord[0]]) / d  # left of the chord, in the plane (u, v)
        side = -1.0 if clockwise else 1.0  # a short arc's centre: right of the chord for G2, left for G3
        if r < 0:
            side = -side  # R < 0: the arc over 180 degrees
        center_uv = a + chord / 2 + side * h * left
    else:
        names = _OFFSETS[st.plane]
        offsets = np.array([values.get(names[0], 0.0), values.get(names[1], 0.0)]) * st.unit
        for axis_index, letter in _AXIS_OFFSET.items():
            if axis_index == w and letter in values:
                raise ValueError(f"{where}: {letter}: not an offset of the G{st.plane} plane (use {'/'.join(names)})")
        if not any(k in values for k in names):
            raise ValueError(f"{where}: {st.motion}: an arc needs its centre (I J K) or its radius (R)")
        center_uv = offsets if st.arc_absolute else a + offsets
    r_start, r_end = float(np.hypot(*(a - center_uv))), float(np.hypot(*(b - center_uv)))
    tol = max(ARC_TOLERANCE, ARC_RELATIVE_TOLERANCE * r_start)
    if r_start < MIN_MOVE:
        raise ValueError(f"{where}: {st.motion}: the centre is the start point (a zero radius)")
    if abs(r_end - r_start) > tol:
        raise ValueError(f"{where}: {st.motion}: the end point is {abs(r_end - r_start) / st.unit:.6g} off the circle "
                         f"(radius {r_start / st.unit:g} at the start, {r_end / st.unit:g} at the end; tolerance "
                         f"{tol / st.unit:.3g})")
    ang_a = np.arctan2(*(a - center_uv)[::-1])
    ang_b = np.arctan2(*(b - center_uv)[::-1])
    sweep = (ang_a - ang_b) if clockwise else (ang_b - ang_a)
    sweep = float(np.mod(sweep, 2 * np.pi))
    if sweep < 1e-12 or d < MIN_MOVE:
        sweep = 2 * np.pi  # end = start: a full circle
    center = np.array(start, dtype=float)
    center[[u, v]] = center_uv
    rise = float(target[w] - start[w])
    if abs(rise) > MIN_MOVE:
        return HelicalPath(normal, center, start, sweep, rise * normal[w])
    return CircularPath(normal, center, start, sweep)
