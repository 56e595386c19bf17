"""G-code (ISO 6983 / RS-274) programs read into the project's toolpaths: a pure reader.

``parse(source, *, tools=None, machine_zero=MACHINE_ZERO)`` reads a program -- a path, a
string, or lines -- and returns a :class:`GcodeProgram`: one :class:`GcodeBlock` per tool and
setup that feeds, each with its catalogue ``tool``, its ``toolpath`` (a 3-D
:class:`cnc_gym.process.trajectory.Toolpath` of the tool tip, metres, m/s, every segment carrying its
source ``line``), its ``spindle_speed`` [rad/s] and ``rotary`` (A, B) [rad]; ``cut_length``
and ``rapid_length`` [m] sum its feed and rapid moves. ``GcodeProgram.program(k)`` is block k
as the simulator's ``MachiningProgram``. docs/gcode.md lists what is read and refused, why,
and the sources: NIST RS274NGC v3 (NISTIR 6556), the LinuxCNC G-code reference, the Fanuc
0i-MD operator's manual (B-64304EN).

Words (letter + number, with or without spaces: ``G0Z10`` = ``G0 Z 10``; numbers only,
expressions ``X[360/17]`` are refused), comments ``( )`` and ``;``, line numbers ``N``: the
text is read by ``cnc_gym.shop.gcode_expr``. ``%`` tape marks (the second ends the program,
Fanuc/LinuxCNC) and a program number ``O1234`` or ``O1001 (NAME)`` on its own line
(Fanuc/Haas: ``GcodeProgram.number`` and ``.title``). Modal state carries across lines, in
RS274NGC's order of execution within a line (sec. 3.8: units, F S T, M6, spindle, M70-M72,
plane, modes, coordinate system, G10/G28/G30/G92, motion, stops). The coordinate systems
(G10 L2/L20, G54-G59.3, G92.x) and polar ``@`` ``^`` are ``cnc_gym.shop.gcode_offsets``; the
geometry of arcs, drilling cycles and home moves is ``cnc_gym.shop.gcode_moves``. A program
with no feed moves parses with no blocks. Refused, with a ``ValueError`` naming the line, the
word and why: everything not read -- LinuxCNC O-word control flow (``o100 sub``, ``o<name>
call``, if, while), parameters ``#`` and expressions ``[ ]`` (no maintained Python RS274NGC
interpreter exists to hand them to, docs/gcode.md), cutter compensation, tapping and boring
cycles, ...
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from cnc_gym.process.trajectory import (
    CUT,
    RAPID,
    LinearPath,
    Segment,
    Toolpath,
    Trajectory,
    TrapezoidalProfile,
)
from cnc_gym.shop.gcode_expr import MAX_WORD
from cnc_gym.shop.gcode_expr import lines as _lines
from cnc_gym.shop.gcode_expr import strip as _strip
from cnc_gym.shop.gcode_expr import words as _words
from cnc_gym.shop.gcode_moves import (
    ARC_RELATIVE_TOLERANCE,
    ARC_TOLERANCE,
    CYCLES,
    MIN_MOVE,
    PECK_CLEARANCE,
    REFUSED,
    ReaderState,
    arc,
    cycle_line,
    home_line,
    target_of,
)
from cnc_gym.shop.gcode_offsets import OFFSET_CODES, SYSTEMS, offset_line
from cnc_gym.sim.stock import PROGRAM_FROM_BASE, posed_stock, rotary_chain, stock_pose

__all__ = ["ACCEL", "ARC_RELATIVE_TOLERANCE", "ARC_TOLERANCE", "MACHINE_ZERO", "MAX_WORD", "MIN_MOVE", "NO_OP_CODES",
           "PECK_CLEARANCE", "PROGRAM_FROM_BASE", "RAPID_SPEED", "RPM", "GcodeBlock", "GcodeProgram", "parse",
           "posed_stock", "rotary_chain", "stock_pose"]

MM = 1e-3
INCH = 25.4e-3
MINUTE = 60.0
RPM = 2.0 * np.pi / 60.0
#: Axis acceleration of every move [m/s^2] (the programs module's, a machining centre's).
ACCEL = 2.0
#: Rapid traverse [m/s] (30 m/min).
RAPID_SPEED = 0.5
#: The machine's origin (machine zero, the reference point) in the program frame [m]: where
#: G53 X0 Y0 Z0 is and where G28 / G30 go by default (LinuxCNC's G28/G30 positions,
#: parameters 5161-5163 and 5181-5183, default to the machine origin; Fanuc's G28 returns to
#: the reference point). The twin's convention, not a measured machine: the work offsets
#: G54-G59 are at zero, and machine zero is 100 mm above the program origin along the tool
#: axis (the top of Z travel, as on Haas / Fanuc mills where machine zero ends every axis's
#: travel), X and Y over the program origin. ``parse(machine_zero=...)`` sets another.
MACHINE_ZERO = (0.0, 0.0, 0.1)
NO_OP_CODES = ("G40", "G43", "G49", "G61", "G61.1", "G64", "G80", "G94", "G97", "M0", "M1", "M7", "M8", "M9", "M48", "M49", "M50", "M51", "M52",
               "M53", "M60", "M62", "M63", "M64", "M65")
#: No-op codes that take a P word (LinuxCNC: the override switch or the output number).
_P_CODES = ("M50", "M51", "M52", "M53", "M62", "M63", "M64", "M65")
#: Codes that set one modal value of the controller: code -> (state field, value).
_MODAL = {"G17": ("plane", 17), "G18": ("plane", 18), "G19": ("plane", 19), "G20": ("unit", INCH), "G21": ("unit", MM),
          "G90": ("absolute", True), "G91": ("absolute", False), "G90.1": ("arc_absolute", True),
          "G91.1": ("arc_absolute", False), "M3": ("spindle", 1), "M4": ("spindle", -1), "M5": ("spindle", 0),
          "G98": ("retract", 98), "G99": ("retract", 99)}
_MOTION = ("G0", "G1", "G2", "G3", "G80", *CYCLES)
_HOME = {"G28": 0, "G30": 1}
#: The modal state M70 saves and M72 restores (LinuxCNC "M70": units, plane, distance modes,
#: retract mode, coordinate system, F, S, the spindle; not the motion mode).
_SAVED = ("unit", "plane", "absolute", "arc_absolute", "retract", "system", "feed", "rpm", "spindle")
_O_WORD = re.compile(r"[oO]\s*(<[^>]*>?|\d+)\s*(.*)$")
_FLOW = ("sub", "endsub", "call", "if", "elseif", "else", "endif", "while", "endwhile", "do", "repeat", "endrepeat",
         "break", "continue", "return")


@dataclass(frozen=True)
class GcodeBlock:
    """The moves of one tool in one setup: ``tool`` (catalogue name), ``t_number``,
    ``toolpath`` (tip, m; each segment's ``line`` and ``spindle``), ``spindle_speed`` [rad/s]
    (the S of its feed moves with the spindle on; 0 if none has it on), ``direction`` (+1 M3,
    -1 M4), ``rotary`` (A, B) [rad]; ``cut_length``, ``rapid_length`` [m]; ``dwell`` [s] the
    sum of its dwells (G4, G82/G89 P, in seconds as LinuxCNC reads P: not part of the path)."""

    tool: str
    t_number: int
    toolpath: Toolpath
    spindle_speed: float
    direction: int
    rotary: tuple
    cut_length: float
    rapid_length: float
    dwell: float = 0.0


@dataclass(frozen=True)
class GcodeProgram:
    """A parsed program: ``blocks`` (one per tool change or A/B setup with feed moves; none
    for a program that only rapids), ``name`` (the file's stem; for a text, its title or O
    number), ``number`` and ``title`` (the ``O1001 (NAME)`` line, or None);
    ``user_commands``: the LinuxCNC user M-codes M100-M199 it runs, (line, code, P, Q), which
    move nothing; ``cut_length``, ``rapid_length`` [m]."""

    blocks: tuple
    name: str = "gcode"
    number: int | None = None
    title: str | None = None
    user_commands: tuple = ()

    @property
    def cut_length(self) -> float:
        return float(sum(b.cut_length for b in self.blocks))

    @property
    def rapid_length(self) -> float:
        return float(sum(b.rapid_length for b in self.blocks))

    def stock(self, block: int, length: float, width: float, height: float, resolution: float):
        """The Z-map block ``block`` cuts: the block [0, length] x [0, width] x [0, height]
        posed at its (A, B) (``stock.posed_stock``)."""
        self._check(block)
        return posed_stock(length, width, height, self.blocks[block].rotary, resolution)

    def _check(self, block) -> None:
        if not self.blocks:
            raise ValueError(f"program {self.name!r} has no feed moves (G1/G2/G3 or a drilling cycle): no block to cut "
                             f"(it only rapids or does not move)")
        if not isinstance(block, (int, np.integer)) or not 0 <= block < len(self.blocks):
            raise ValueError(f"block must be an index in 0..{len(self.blocks) - 1}, got {block!r}")

    def program(self, block: int = 0):
        """Block ``block`` as the simulator's ``MachiningProgram`` (one pass, its spindle
        speed); ``ValueError`` naming the first feed line if no feed move of it has the
        spindle on (the simulator refuses, segment by segment, to cut with it off)."""
        from cnc_gym.sim.program import MachiningProgram

        self._check(block)
        b = self.blocks[block]
        if b.spindle_speed <= 0:
            line = next(s.line for s in b.toolpath.segments if s.kind == CUT)
            raise ValueError(f"line {line}: block {block} feeds with the spindle off throughout (no M3/M4 with S > 0): "
                             f"the simulator cuts with the spindle on only")
        return MachiningProgram((b.toolpath,), b.spindle_speed, name=f"{self.name}[{block}]")


def _code(letter: str, value: float) -> str:
    return f"{letter}{value:g}" if value != int(value) else f"{letter}{int(value)}"


def _user(code: str) -> bool:
    """LinuxCNC's user-defined M100-M199 (they run an external program: no motion)."""
    return code.startswith("M") and "." not in code and 100 <= int(code[1:]) <= 199


def _allowed(codes: list[str], motion) -> str:
    """The letters a line with ``codes`` and the motion mode ``motion`` in effect may carry."""
    allowed = "XYZABFSTN@^"
    if "G10" in codes:
        allowed += "LPR"
    if any(_user(c) for c in codes):
        allowed += "PQ"
    if motion in ("G2", "G3"):
        allowed += "IJKRP"
    if motion in CYCLES:
        allowed += "RLPQ"
    if "G64" in codes:
        allowed += "PQ"
    if "G4" in codes or any(c in _P_CODES for c in codes):
        allowed += "P"
    if "G43" in codes:
        allowed += "H"
    if "M61" in codes:
        allowed += "Q"
    return allowed


def parse(source, *, tools: dict | None = None, machine_zero=MACHINE_ZERO) -> GcodeProgram:
    """Read ``source`` (a path, a string or lines) into a :class:`GcodeProgram` (module
    docstring, docs/gcode.md). ``tools``: {T number: catalogue tool name}; needed as soon as a
    T word appears (a program without T cuts with tool ``tools.get(0)`` or, without ``tools``,
    the catalogue's ``carbide-4f-d20``). ``machine_zero``: the machine origin in the program
    frame [m] (``MACHINE_ZERO``), where G53 measures from and G28 / G30 go."""
    from cnc_gym._util.validation import real_array
    from cnc_gym.process.materials import get_tool

    tools = {} if tools is None else dict(tools)
    for t, tool in tools.items():
        if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or t < 0:
            raise ValueError(f"tools: keys must be T numbers (non-negative integers), got {t!r}")
        get_tool(tool)
    zero = real_array("machine_zero", machine_zero, finite=True)
    if zero.shape != (3,):
        raise ValueError(f"machine_zero must be a point (x, y, z) [m], got shape {zero.shape}")
    lines, stem = _lines(source)
    st = ReaderState(zero)
    blocks: list[GcodeBlock] = []
    current: dict | None = None
    number_word = title = None
    where, line_no, tape, started = "line 0", 0, False, False
    user: list[tuple] = []  # M100-M199: (line, code, P, Q)

    def tool_name(t):
        if t is None:
            return tools.get(0, "carbide-4f-d20")
        if t not in tools:
            raise ValueError(f"{where}: T{t}: no catalogue tool for T{t}; give tools={{{t}: 'catalogue-name'}}")
        return tools[t]

    def close():
        nonlocal current
        if current is not None and current["feeds"]:  # a block is a tool's (a setup's) feed moves
            rpm = current["rpm"] or 0.0
            blocks.append(GcodeBlock(current["tool"], -1 if current["t"] is None else current["t"],
                                     Toolpath(current["start"], ACCEL, RAPID_SPEED, tuple(current["segments"])),
                                     rpm * RPM, current["dir"], current["rotary"], current["cut"], current["rapid"],
                                     st.dwell))
        current, st.dwell = None, 0.0

    def emit(kind: str, target, path=None):
        """Append a rapid or feed move to ``target`` (or along ``path``) to the open block."""
        nonlocal current
        if st.position is None:
            if kind == RAPID:
                st.position = np.array(target, dtype=float)  # the first position: where the first block starts
                return
            st.position = st.zero.copy()  # a first feed starts where the machine starts: homed, at machine zero
        if path is None:
            if np.linalg.norm(target - st.position) <= MIN_MOVE:
                return
            path = LinearPath(st.position, target)
        if current is None:
            current = {"tool": tool_name(st.t_active), "t": st.t_active, "start": st.position, "segments": [],
                       "time": 0.0, "rpm": None, "dir": 0, "rotary": st.rotary, "cut": 0.0, "rapid": 0.0,
                       "feeds": 0}
        spindle = True
        if kind == CUT:
            if st.feed is None:
                raise ValueError(f"{where}: {st.motion}: a feed move with no feed (F) given")
            spindle = st.spindle != 0 and bool(st.rpm)
            if spindle and current["rpm"] is None:
                current["rpm"], current["dir"], current["rotary"] = st.rpm, st.spindle, st.rotary
            elif spindle and (current["rpm"] != st.rpm or current["dir"] != st.spindle):
                raise ValueError(f"{where}: S{st.rpm:g}: the spindle speed changes between feed moves of one tool "
                                 f"(the simulator cuts a block at one speed); change it with a tool change")
            current["feeds"] += 1
            current["cut"] += float(path.length)
        else:
            current["rapid"] += float(path.length)
        feed = st.feed if kind == CUT else RAPID_SPEED
        seg = Segment(Trajectory(path, TrapezoidalProfile.from_accel(path.length, feed, ACCEL)), feed, kind,
                      current["time"], line=line_no, spindle=spindle)
        current["segments"].append(seg)
        current["time"] = seg.t_end
        st.position = np.array(path.end, dtype=float)

    ended = False
    for line_no, raw in enumerate(lines, start=1):
        where = f"line {line_no}"
        text, comment = _strip(raw, where)
        text = text.strip()
        if text.startswith("%"):
            if text.strip("%").strip():
                raise ValueError(f"{where}: {text[:12]!r}: text after a '%' tape mark")
            if tape or started:
                break  # the closing tape mark: nothing after it is read
            tape = True
            continue
        if not text:
            continue
        if ended:  # after M2 / M30: not read (RS274NGC: the program has ended)
            continue
        if text.startswith("/"):
            raise ValueError(f"{where}: '/': block delete is not supported")
        o_word = _O_WORD.match(text)
        if o_word is not None:
            label, rest = o_word.groups()
            if label.startswith("<") or rest.split(" ")[0].lower() in _FLOW or re.match(r"[a-zA-Z]{2}", rest):
                raise ValueError(f"{where}: {text[:24]!r}: O-word control flow (LinuxCNC o-word subroutines, calls, "
                                 f"if / while / repeat) is not supported; give the program with its loops unrolled")
            if rest:
                raise ValueError(f"{where}: O{label}: a program number stands on its own line (Fanuc / Haas)")
            if number_word is not None or started:
                raise ValueError(f"{where}: O{label}: program numbers after the first (Fanuc subprograms, "
                                 f"M98 / M99) are not supported")
            number_word, title = int(label), comment or None
            continue
        started = True
        words = _words(text, where)
        if words and words[0][0] == "N":
            where = f"line {line_no} ({words[0][2]})"
            words = words[1:]
        codes = [_code(letter, value) for letter, value, _ in words if letter in "GM"]
        for code in codes:  # a refused code is named before its words (M98's P)
            if code in REFUSED:
                raise ValueError(f"{where}: {code}: {REFUSED[code]}")
        line_motion = [c for c in codes if c in _MOTION]
        if len(line_motion) > 1:
            raise ValueError(f"{where}: {line_motion[1]}: two motion codes on one line")
        motion = line_motion[0] if line_motion else st.motion
        allowed = _allowed(codes, motion)
        values: dict[str, float] = {}
        for letter, value, word in words:
            if letter in "GM":
                continue
            if letter not in allowed:
                if letter == "N":
                    raise ValueError(f"{where}: {word}: a line number must open the line")
                if letter in "HD":
                    raise ValueError(f"{where}: {word}: {letter} words (offset registers) are only accepted with G43")
                if letter in "CUVW":
                    raise ValueError(f"{where}: {word}: the axis {letter} is not one of the twin's (X Y Z A B)")
                raise ValueError(f"{where}: {word}: the word {letter} is not supported on this line "
                                 f"(motion {motion or 'none'}, codes {' '.join(codes) or 'none'})")
            if letter in values:
                raise ValueError(f"{where}: {word}: {letter} given twice on one line")
            values[letter] = value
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
        for code in codes:  # M70-M72 act before the modes of their line (LinuxCNC's order of execution)
            if code == "M70":
                st.saved_modes = {k: getattr(st, k) for k in _SAVED}
            elif code in ("M71", "M72"):
                if st.saved_modes is None:
                    raise ValueError(f"{where}: {code}: no modal state saved (M70) to {'restore' if code == 'M72' else 'invalidate'}")
                if code == "M72":
                    for k, v in st.saved_modes.items():
                        setattr(st, k, v)
                else:
                    st.saved_modes = None
        homing = None
        for code in codes:
            if code in _MOTION or code in ("M70", "M71", "M72"):
                continue
            if _user(code):
                user.append((line_no, code, values.get("P"), values.get("Q")))
            elif code in SYSTEMS:
                st.system = SYSTEMS[code]
            elif code in _MODAL:
                setattr(st, *_MODAL[code])
            elif code in ("M6", "M61"):
                if code == "M61":
                    q = values.get("Q")
                    if q is None or q != int(q) or q < 0:
                        raise ValueError(f"{where}: M61: give the tool in the spindle as Q (a tool number)")
                    st.t_selected = int(q)
                    tool_name(st.t_selected)
                if st.t_selected is None:
                    raise ValueError(f"{where}: M6: tool change with no tool selected (T)")
                close()
                st.t_active = st.t_selected
            elif code in ("M2", "M30"):
                ended = True
            elif code == "G4":
                p = values.get("P")
                if p is None or p < 0 or (not line_motion and any(k in values for k in "XYZAB")):
                    raise ValueError(f"{where}: G4: a dwell takes P >= 0 (seconds) and no axis words")
                st.dwell += p
            elif code == "G43":
                h = values.get("H")
                if h is not None and (h != int(h) or h < 0):
                    raise ValueError(f"{where}: G43 H{h:g}: a length register is a non-negative integer")
                if h is not None and h not in (0, st.t_active) and st.t_active is not None:
                    raise ValueError(f"{where}: G43 H{h:g}: another tool's length (T{st.t_active} is in the spindle) "
                                     f"is not modelled: the toolpath is the loaded tool's tip")
            elif code in _HOME or code in ("G28.1", "G30.1", "G53", *OFFSET_CODES):
                if homing is not None:
                    raise ValueError(f"{where}: {code}: two of G10 / G28 / G30 / G53 / G92 on one line (one modal "
                                     f"group)")
                homing = code
            elif code not in NO_OP_CODES:
                raise ValueError(f"{where}: {code}: not supported (docs/gcode.md lists what is read: G0-G4, "
                                 f"G10 L2/L20, G17-G21, G28/G30, G53, G54-G59.3, G73, G80-G83, G85, G89, G90/G91, "
                                 f"G92-G92.3, G98/G99, M0-M6, M30, M60, M61, M70-M72, M100-M199 and the no-op "
                                 f"codes {', '.join(NO_OP_CODES)})")
        if line_motion:
            st.motion = line_motion[0]
            if st.motion not in CYCLES or st.cycle.get("code") != st.motion:
                st.cycle = {"code": st.motion} if st.motion in CYCLES else {}
        axes = [values.get(k) for k in "XYZ"]
        polar = (values.get("@"), values.get("^"))
        if any(v is not None for v in polar):
            if values.get("X") is not None or values.get("Y") is not None:
                raise ValueError(f"{where}: @/^: polar coordinates give X and Y: not with X or Y words (LinuxCNC)")
            if homing in ("G28", "G30", "G53", "G28.1", "G30.1"):
                raise ValueError(f"{where}: {homing}: polar coordinates (@ ^) with {homing} are not read")
        has_axes = any(v is not None for v in (*axes, *polar))
        if homing in OFFSET_CODES:
            if line_motion:
                raise ValueError(f"{where}: {homing}: a motion code on its line (both use the axis words; "
                                 f"RS274NGC: an error)")
            offset_line(st, homing, values, where)
            continue
        if homing is not None and homing != "G53":
            homed = home_line(st, homing, axes, values, emit, where)
            if homed is not None and homed != st.rotary:
                close()  # the stock is re-posed, as by A/B words: the moves after it are another setup
                st.rotary = homed
            continue
        rotary = [values.get(k) for k in "AB"]
        if any(v is not None for v in rotary):
            if st.motion in CYCLES:
                raise ValueError(f"{where}: A/B: rotary axis words in a canned cycle (RS274NGC: an error)")
            # absolute, or incremental under G91 (RS274NGC: G91 covers the rotary axes too)
            new = tuple(old if v is None else (np.deg2rad(v) if st.absolute else old + np.deg2rad(v))
                        for v, old in zip(rotary, st.rotary))
            if new != st.rotary and (st.motion in ("G1", "G2", "G3") and has_axes):
                raise ValueError(f"{where}: A/B: a feed move that turns a rotary axis (simultaneous 5-axis) is not "
                                 f"supported; position A and B on their own line or with G0 (3+2)")
            if new != st.rotary:
                close()  # the stock is re-posed: the moves after it are another setup
            st.rotary = new
        arc_only = st.motion in ("G2", "G3") and any(k in values for k in "IJKR")
        if not has_axes and not arc_only:
            if line_motion and line_motion[0] in CYCLES:
                raise ValueError(f"{where}: {line_motion[0]}: X, Y and Z all missing in a canned cycle")
            if any(k in values for k in "RLQ") and st.motion in CYCLES:
                raise ValueError(f"{where}: {st.motion}: a canned-cycle line needs X, Y or Z (RS274NGC sec. 3.5.16)")
            continue
        if st.motion is None:
            raise ValueError(f"{where}: a move with no motion code (G0/G1/G2/G3/G81...) in effect")
        if st.motion == "G80":
            raise ValueError(f"{where}: G80: axis words " + ("with G80 (RS274NGC: an error)" if "G80" in codes else
                             "after G80 with no motion code (G80 cancelled the motion mode)"))
        if homing == "G53":
            if st.motion not in ("G0", "G1"):
                raise ValueError(f"{where}: G53: a move in machine coordinates needs G0 or G1 (LinuxCNC)")
            if not st.absolute:
                raise ValueError(f"{where}: G53: machine coordinates are absolute; G53 in G91 is not read")
            base = st.position if st.position is not None else st.zero  # the machine starts homed
            target = np.array([base[i] if v is None else st.zero[i] + v * st.unit for i, v in enumerate(axes)])
        else:
            target = target_of(st, axes, polar, where)
        if st.motion in CYCLES:
            cycle_line(st, values, axes, emit, where)
        elif st.motion == "G0":
            emit(RAPID, target)
        elif st.motion == "G1":
            emit(CUT, target)
        else:
            if st.position is None:
                st.position = st.zero.copy()  # as a first G1: from machine zero
            path = arc(st.position, target, clockwise=st.motion == "G2", plane=st.plane, unit=st.unit, values=values,
                       arc_absolute=st.arc_absolute, where=where, code=st.motion, origin=st.origin())
            emit(CUT, None, path)  # its end on the circle (the programmed end is within ARC_TOLERANCE of it)
    close()
    name = stem or title or (f"O{number_word}" if number_word is not None else "gcode")
    return GcodeProgram(tuple(blocks), name, number_word, title, tuple(user))

