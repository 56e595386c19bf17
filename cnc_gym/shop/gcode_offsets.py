"""Coordinate systems and polar coordinates, for the reader ``cnc_gym.shop.gcode``: the work
offsets G54-G59.3 and G10 L2 / L20 that set them, the axis offsets G92, G92.1, G92.2,
G92.3, and LinuxCNC's polar words ``@`` (radius) and ``^`` (angle, degrees). Plain geometry
on the reader's state ``st`` (``gcode_moves.ReaderState``: ``origins``, ``system``, ``g92``,
``g92_saved``, ``position``, ``zero``, ``unit``); reads no text, imports neither ``gcode`` nor
``programs``.

The twin's convention (docs/gcode.md): the toolpath is in the program frame; machine zero
is ``st.zero`` in it; the nine work coordinate systems start with their origins at the
program frame's origin (so G54-G59.3 alone change nothing) and no G92 offset. A program
coordinate p is the toolpath point ``origins[system] + g92 + p`` (the G92 offset adds to the
active system's). Sources: NIST RS274NGC v3 (NISTIR 6556) sec. 3.5.18 (G92, G92.1, G92.2,
G92.3) and its G10 L2 and G54-G59.3 sections; the LinuxCNC reference "G10 L2", "G10 L20",
"G54-G59.3", "G92", "G92.1, G92.2", "G92.3" and "Polar Coordinates"
(src/emc/rs274ngc/interp_find.cc ``find_ends``, interp_cycles.cc for cycles).
"""

from __future__ import annotations

import math

import numpy as np

#: G54..G59.3: coordinate systems 1..9.
SYSTEMS = {"G54": 1, "G55": 2, "G56": 3, "G57": 4, "G58": 5, "G59": 6, "G59.1": 7, "G59.2": 8, "G59.3": 9}
OFFSET_CODES = ("G10", "G92", "G92.1", "G92.2", "G92.3")


def _here(st) -> np.ndarray:
    """The current position: before the first move, machine zero (the machine starts homed)."""
    return st.position if st.position is not None else st.zero


def offset_line(st, code: str, values: dict, where: str) -> None:
    """A G10 / G92.x line: set the coordinate-system data from its words (no motion).

    G10 L2 P n: system n's origin at machine coordinates X Y Z (P0: the active system);
    G10 L20 P n: system n's origin such that the current position reads X Y Z in it (with the
    G92 offset in effect). G92: the offset that makes the current position read X Y Z (the
    axes not named keep theirs); G92.1 clears the offset and its stored copy (LinuxCNC's
    parameters 5211-5213), G92.2 clears the offset and keeps the copy, G92.3 restores it.
    Values are in the line's units; G91 does not change them."""
    named = {i: values[k] * st.unit for i, k in enumerate("XYZ") if k in values}
    if any(k in values for k in "AB@^"):
        raise ValueError(f"{where}: {code}: offsets of the rotary axes (A/B) and polar words are not supported: "
                         f"give X, Y, Z")
    if code == "G10":
        level, p = values.get("L"), values.get("P")
        if level in (1, 10, 11):
            raise ValueError(f"{where}: G10 L{level:g}: setting the tool table is not supported (the toolpath is the "
                             f"catalogue tool's tip)")
        if level not in (2, 20):
            raise ValueError(f"{where}: G10: give L2 or L20 (coordinate systems; LinuxCNC)")
        if p is None or p != int(p) or not 0 <= p <= 9:
            raise ValueError(f"{where}: G10 L{level:g}: P is the coordinate system, an integer 0..9 (0: the active one)")
        if values.get("R", 0.0) != 0.0:
            raise ValueError(f"{where}: G10 L{level:g} R: coordinate system rotation is not supported")
        n = int(p) or st.system
        row, here = st.origins[n - 1], _here(st)
        for i, v in named.items():
            row[i] = st.zero[i] + v if level == 2 else here[i] - st.g92[i] - v
        return
    if code == "G92":
        if not named:
            raise ValueError(f"{where}: G92: give the current position's new coordinates (X, Y, Z; RS274NGC: an error "
                             f"without axis words)")
        here = _here(st)
        for i, v in named.items():
            st.g92[i] = here[i] - st.origins[st.system - 1][i] - v
        st.g92_saved = st.g92.copy()
        return
    if named:
        raise ValueError(f"{where}: {code}: takes no axis words")
    if code == "G92.1":
        st.g92, st.g92_saved = np.zeros(3), np.zeros(3)
    elif code == "G92.2":
        st.g92 = np.zeros(3)
    else:
        st.g92 = st.g92_saved.copy()


def polar(current, radius, theta, absolute: bool, where: str) -> tuple[float, float]:
    """The program XY [m] of polar words ``radius`` [m] and ``theta`` [deg] (either may be
    None) from the current program XY ``current``, about the program origin (LinuxCNC
    "Polar Coordinates"): absolute, a missing word keeps the current radius or angle; G91
    adds them to the current radius and angle. Indeterminate at the origin: refused."""
    x, y = float(current[0]), float(current[1])
    at_origin = math.hypot(x, y) < 1e-12
    if absolute:
        if theta is None and at_origin:
            raise ValueError(f"{where}: @: polar coordinates at the origin need the angle ^ (LinuxCNC)")
        r = math.hypot(x, y) if radius is None else radius
        a = math.atan2(y, x) if theta is None else math.radians(theta)
    else:
        if at_origin:
            raise ValueError(f"{where}: @/^: incremental polar motion is indeterminate at the origin (LinuxCNC)")
        r = math.hypot(x, y) + (radius or 0.0)
        a = math.atan2(y, x) + math.radians(theta or 0.0)
    return r * math.cos(a), r * math.sin(a)
