"""G-code as controllers and CAM posts write it (issue 28): a Fanuc/Haas-style post with an O
number, tape marks, a drilling cycle and G28; a LinuxCNC-style program with G64 P, bare G43
and I/J-only full circles; G28/G30/G53 through the machine zero; the spindle off read by the
reader and refused by the simulator, naming the line; rapid-only programs; user M-codes
M100-M199; the coordinate systems (G92.x, G10 L2/L20, G54-G59.3); polar @ ^; expressions and
parameters refused, naming the line and the word; M70/M72; mutated programs parse or raise
ValueError, nothing else."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cnc_gym.shop.gcode import MACHINE_ZERO, PECK_CLEARANCE, parse
from cnc_gym.process.trajectory import CUT, RAPID, CircularPath, HelicalPath

MM = 1e-3
TOOLS = {1: "carbide-4f-d10", 2: "carbide-4f-d20"}

FANUC = """%
O1001 (PLATE DRILL)
(T1 D10 - POSTED FOR A HAAS VF-2)
N10 G17 G21 G40 G49 G80 G90
N20 T1 M06
N30 G00 G54 X10. Y10.
N40 S2000 M03
N50 G43 H01 Z25. M08
N60 G99 G81 X10. Y10. Z-5. R2. F200.
N70 X30.
N80 Y30.
N90 G80
N100 G00 Z25.
N110 G98 G83 X10. Y30. Z-12. R2. Q4. F150.
N120 G80
N130 M09
N140 G28 G91 Z0.
N150 G90
N160 M05
N170 M30
%
G1 X999 (after the closing tape mark: not read)
"""


def _segments(program, block=0):
    return program.blocks[block].toolpath.segments


def test_a_fanuc_haas_post_drills_its_holes():
    p = parse(FANUC, tools=TOOLS)
    assert (p.number, p.title, p.name) == (1001, "PLATE DRILL", "PLATE DRILL")
    assert len(p.blocks) == 1 and p.blocks[0].tool == "carbide-4f-d10" and p.blocks[0].t_number == 1
    segs = _segments(p)
    feeds = [s for s in segs if s.kind == CUT]
    # G81 at three holes (one plunge each), G83 with Q4 from R2 to Z-12: four pecks
    assert len(feeds) == 3 + 4
    assert [s.line for s in feeds] == [9, 10, 11] + [14] * 4
    holes = [tuple(np.round(s.trajectory.path.p_start[:2] / MM, 9)) for s in feeds]
    assert holes == [(10, 10), (30, 10), (30, 30)] + [(10, 30)] * 4
    for s in feeds:  # every feed is a plunge along -Z
        np.testing.assert_allclose(s.trajectory.path.direction, [0, 0, -1], atol=1e-12)
    bottoms = [s.trajectory.path.p_end[2] / MM for s in feeds]
    np.testing.assert_allclose(bottoms, [-5, -5, -5, -2, -6, -10, -12], atol=1e-9)
    peck_starts = [s.trajectory.path.p_start[2] for s in feeds[3:]]
    np.testing.assert_allclose(peck_starts, [2 * MM, -2 * MM + PECK_CLEARANCE, -6 * MM + PECK_CLEARANCE,
                                             -10 * MM + PECK_CLEARANCE], atol=1e-12)
    assert p.cut_length == pytest.approx((3 * 7 + 14) * MM + 3 * PECK_CLEARANCE, rel=1e-12)
    assert feeds[0].feed == pytest.approx(200 * MM / 60) and feeds[-1].feed == pytest.approx(150 * MM / 60)
    # G99 retracts to R between the G81 holes; G98 back to the initial Z25 after the G83 hole
    after_first = segs[segs.index(feeds[0]) + 1]
    assert after_first.kind == RAPID and after_first.trajectory.path.p_end[2] == pytest.approx(2 * MM)
    # G28 G91 Z0.: Z alone to the machine zero, X Y stay
    last = segs[-1]
    np.testing.assert_allclose(last.trajectory.path.p_start, [10 * MM, 30 * MM, 25 * MM], atol=1e-12)
    np.testing.assert_allclose(last.trajectory.path.p_end, [10 * MM, 30 * MM, MACHINE_ZERO[2]], atol=1e-12)
    assert last.line == 17
    # the machine starts homed: the first move's unnamed Z is the machine zero's
    assert p.blocks[0].toolpath.start.tolist() == pytest.approx([10 * MM, 10 * MM, MACHINE_ZERO[2]])
    # rapids: 75 down to Z25, 23 to R, the G81's retracts (7) and moves (20), 23 up to Z25; the
    # G83's 20 across, 23 to R, out to R from -2, -6, -10 and back down to PECK_CLEARANCE above,
    # 37 out to Z25; the G28's 75
    g81 = 75 + 23 + 3 * 7 + 2 * 20 + 23
    g83 = 20 + 23 + 2 * (4 + 8 + 12) - 3 * PECK_CLEARANCE / MM + 37
    expected = g81 + g83 + 75
    assert p.rapid_length == pytest.approx(expected * MM, rel=1e-12)


@pytest.mark.parametrize("unit,scale", [("G21", 1.0), ("G20", 1 / 25.4)])
def test_a_linuxcnc_style_program_with_bare_g43_and_ij_full_circles(unit, scale):
    def n(v):
        return f"{v * scale:.8f}"

    text = (f"( LinuxCNC sample style )\n{unit} G17 G90 G64 P{n(0.001)}\nG54\nT2 M6\nG43\nS6000 M3\n"
            f"G0 X0 Y0 Z{n(5)}\nG0 X{n(20)}\nG1 Z{n(-1)} F{n(200)}\nG2 I{n(-20)} F{n(600)}\n"
            f"G3 J{n(-20)}\nG61.1\nG1 X{n(25)}\nG2 I{n(-25)} Z{n(-3)} P2\nG61\nG0 Z{n(5)}\nM5\nM2\n")
    p = parse(text, tools=TOOLS)
    segs = [s for s in _segments(p) if s.kind == CUT]
    first, second, line, helix = (s.trajectory.path for s in segs[1:5])
    assert isinstance(first, CircularPath) and first.sweep == pytest.approx(2 * np.pi)
    np.testing.assert_allclose(first.center, [0, 0, -MM], atol=1e-9)
    assert first.length == pytest.approx(2 * np.pi * 20 * MM, rel=1e-7)
    np.testing.assert_allclose(first.end, first.start, atol=1e-9)  # a full circle ends where it began
    # G3 J-20 from (20, 0): the centre at (20, -20), counter-clockwise, once round
    np.testing.assert_allclose(second.center, [20 * MM, -20 * MM, -MM], atol=1e-9)
    assert second.length == pytest.approx(2 * np.pi * 20 * MM, rel=1e-7) and second.axis[2] == 1.0
    assert line.length == pytest.approx(5 * MM)
    # G2 I-25 Z-3 P2: two turns of radius 25 down 2 mm
    assert isinstance(helix, HelicalPath) and helix.sweep == pytest.approx(4 * np.pi)
    assert helix.length == pytest.approx(np.hypot(4 * np.pi * 25, 2) * MM, rel=1e-7)
    np.testing.assert_allclose(helix.end, [25 * MM, 0, -3 * MM], atol=1e-9)
    assert p.cut_length == pytest.approx((6 + 80 * np.pi + 5 + np.hypot(100 * np.pi, 2)) * MM, rel=1e-7)
    assert p.blocks[0].tool == "carbide-4f-d20" and p.blocks[0].spindle_speed == pytest.approx(6000 * np.pi / 30)


def test_g28_g30_and_g53_go_through_the_machine_zero():
    head = "G21 G90 S3000 M3\nG0 X10 Y20 Z30\nG1 Z5 F100\n"

    def ends(text, **kw):
        return [s.trajectory.path.p_end / MM for s in _segments(parse(head + text, **kw)) if s.kind == RAPID]

    home = np.array(MACHINE_ZERO) / MM
    np.testing.assert_allclose(ends("G28\n")[-1], home, atol=1e-9)  # no axes: every axis home
    via, end = ends("G28 X5 Y6\n")[-2:]  # through (5, 6) at Z5, then X and Y alone home
    np.testing.assert_allclose(via, [5, 6, 5], atol=1e-9)
    np.testing.assert_allclose(end, [home[0], home[1], 5], atol=1e-9)
    np.testing.assert_allclose(ends("G91 G28 Z2\n")[-2:], [[10, 20, 7], [10, 20, home[2]]], atol=1e-9)
    np.testing.assert_allclose(ends("G30\n")[-1], home, atol=1e-9)  # G30's position defaults to it too
    # G28.1 stores the position; G28 comes back to it
    np.testing.assert_allclose(ends("G28.1\nG0 X0 Y0 Z50\nG28\n")[-1], [10, 20, 5], atol=1e-9)
    np.testing.assert_allclose(ends("G53 G0 Z-20\nG53 X-100\n")[-2:],
                               [[10, 20, home[2] - 20], [home[0] - 100, 20, home[2] - 20]], atol=1e-9)
    other = ends("G28 Z0\n", machine_zero=(0.5, 0.0, 0.2))[-1]
    np.testing.assert_allclose(other, [10, 20, 200], atol=1e-9)
    with pytest.raises(ValueError, match="machine_zero must be a point"):
        parse(head, machine_zero=(0.0, 0.0))


def test_the_spindle_off_parses_and_the_simulator_names_the_line():
    from cnc_gym.process.materials import get_material, get_tool
    from cnc_gym.shop.programs import block
    from cnc_gym.sim.simulator import NOISELESS, MachiningSimulator
    from cnc_gym.machine.spindle import get_motor
    from cnc_gym.process.wear import nasa_steel_wear

    text = "G21 G90\nT1 M6\nS3820 M3\nG0 X-8 Y10 Z22\nG1 Z18 F764\nX10\nM5\nX48\nG0 Z22\nM30\n"
    p = parse(text, tools=TOOLS)
    segs = _segments(p)
    assert [(s.line, s.spindle) for s in segs if s.kind == CUT] == [(5, True), (6, True), (8, False)]
    sim = MachiningSimulator(p.program(0), block(40 * MM, 20 * MM, 20 * MM, 0.5 * MM), get_tool("carbide-4f-d10"),
                             get_material("C45"), nasa_steel_wear(), get_motor("machining-centre"), sensors=NOISELESS,
                             config=__import__("cnc_gym.sim.simulator", fromlist=["SimulationConfig"]).SimulationConfig(
                                 sample_rate=2000.0))
    with pytest.raises(ValueError, match=r"^line 8: a feed move with the spindle off .* reaches the stock"):
        sim.run_pass(np.random.default_rng(0))


def test_no_op_modes_and_stops_change_nothing():
    plain = parse("G21 G90 S3000 M3\nG0 X0 Y0 Z2\nG1 Z-1 F300\nX10\nG2 X20 I5\n")
    noisy = parse("G21 G90 G64 S3000 M3\nG0 X0 Y0 Z2\nG61 M0\nG1 Z-1 F300\nG64 P0.01 Q0.01 M1\nX10 M60\n"
                  "G61.1\nG4 P0.5\nG2 X20 I5\n")
    t = np.linspace(0, plain.blocks[0].toolpath.duration, 300)
    np.testing.assert_array_equal(noisy.blocks[0].toolpath.position(t), plain.blocks[0].toolpath.position(t))
    assert noisy.blocks[0].dwell == pytest.approx(0.5) and plain.blocks[0].dwell == 0.0


def test_incremental_drilling_repeats_and_sticky_words():
    # G91: R from the initial Z, Z from R, X Y per repeat (L3): three holes 10 mm apart
    p = parse("G21 G90 S3000 M3 F100\nG0 X0 Y0 Z10\nG91 G98 G81 X10 R-8 Z-5 L3\nG90 G80\n")
    feeds = [s.trajectory.path for s in _segments(p) if s.kind == CUT]
    assert [round(f.p_start[0] / MM, 9) for f in feeds] == [10, 20, 30]
    assert {round(f.p_start[2] / MM, 9) for f in feeds} == {2} and {round(f.p_end[2] / MM, 9) for f in feeds} == {-3}
    assert _segments(p)[-1].trajectory.path.p_end[2] == pytest.approx(10 * MM)  # G98: back to Z10
    # sticky Z and R: the second line drills as deep as the first (G82's P: a dwell, no move)
    q = parse("G21 G90 S3000 M3 F100\nG0 X0 Y0 Z10\nG82 X5 Y5 Z-4 R1 P0.25\nX15\nG80\n")
    feeds = [s.trajectory.path for s in _segments(q) if s.kind == CUT]
    assert [round(f.p_end[2] / MM, 9) for f in feeds] == [-4, -4] and q.blocks[0].dwell == pytest.approx(0.5)
    # G85 feeds back out to R
    r = parse("G21 G90 S3000 M3 F100\nG0 X0 Y0 Z10\nG85 X5 Y5 Z-4 R1\n")
    assert [round(s.trajectory.path.p_end[2] / MM, 9) for s in _segments(r) if s.kind == CUT] == [-4, 1]
    with pytest.raises(ValueError, match=r"line 5: G80: axis words after G80 with no motion code"):
        parse("G21 G90 S3000 M3 F100\nG0 X0 Y0 Z10\nG85 X5 Y5 Z-4 R1\nG80\nX20\n")


VALID = [
    FANUC,
    "G21 G90 G17\nS3000 M3\nG0 X0 Y0 Z5\nG1 Z-1 F300\nX20 Y5\nG2 X30 Y5 I5 J0\nG3 I-5\nG0 Z5\nM30\n",
    "G20 G90\nT2 M6 G43\nS5000 M4\nG0 X0 Y0 Z.2\nG1 Z-.05 F20\nG2 X1 Y0 R.5\nG91 G1 X-.5\nG90 G28 G91 Z0\n",
]
_TOKENS = ["G0", "G1", "G2", "G3", "G4", "G17", "G18", "G20", "G21", "G28", "G30", "G43", "G53", "G80", "G81", "G83",
           "G90", "G91", "G98", "G99", "M3", "M5", "M6", "M30", "X", "Y", "Z", "I", "J", "R", "Q", "P", "L", "F",
           "S", "T", "H", "A", "O12", "%", "(", ")", ";", "#1", "[", "o100 sub", "G92", "G92.1", "G92.2", "G92.3",
           "G10", "G55", "G59.3", "M70", "M71", "M72", "M101", "@", "^", "X[1+2]", "Y[SIN[30]*4]", "Z[1/0]", "]"]


@st.composite
def _mutated(draw):
    lines = [line.split(" ") for line in draw(st.sampled_from(VALID)).splitlines()]
    for _ in range(draw(st.integers(1, 6))):
        row = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["delete", "insert", "number"]))
        words = lines[row]
        pos = draw(st.integers(0, len(words)))
        if kind == "delete" and words and pos < len(words):
            del words[pos]
        elif kind == "insert":
            token = draw(st.sampled_from(_TOKENS))
            if token in "XYZIJRQPLFSTHA@^":
                token += draw(st.sampled_from(["0", "-1", "2.5", ".001", "-40", "1e3", "99999999", "7"]))
            words.insert(pos, token)
        elif words and pos < len(words) and len(words[pos]) > 1 and words[pos][0].isalpha():
            number = draw(st.floats(-1e4, 1e4, allow_nan=False).map(lambda v: f"{v:.4g}") | st.sampled_from(["0", "-0"]))
            words[pos] = words[pos][0] + number
    return "\n".join(" ".join(w) for w in lines)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_mutated())
def test_mutated_programs_parse_or_raise_value_error(text):
    try:
        p = parse(text, tools=TOOLS)
    except ValueError as err:
        assert str(err)  # a reason, never an empty message
        return
    n_lines = len(text.splitlines())
    for b in p.blocks:
        assert np.isfinite(b.cut_length) and b.cut_length > 0 and np.isfinite(b.rapid_length)
        assert all(1 <= s.line <= n_lines for s in b.toolpath.segments)


def test_the_closing_tape_mark_ends_the_program():
    p = parse("%\nO0042\nG21 S3000 M3\nG0 X0 Y0 Z1\nG1 Z-1 F100\n%\nG1 X50\n")
    assert p.cut_length == pytest.approx(2 * MM) and (p.number, p.title, p.name) == (42, None, "O42")
    with pytest.raises(ValueError, match=r"line 1: '%abc': text after a '%' tape mark"):
        parse("%abc\nG0 X0\n")
    with pytest.raises(ValueError, match=r"line 3: O7: program numbers after the first"):
        parse("O1\nG21\nO7\n")


def _feeds(p, block=0):
    return [s.trajectory.path for s in _segments(p, block) if s.kind == CUT]


def test_a_program_that_only_rapids_parses_and_has_nothing_to_cut():
    p = parse("%\nG21 G90 G54\nT1 M6\nG0 X0 Y0 Z10\nX20 Y5\nG53 G0 Z0\nM30\n%\n", tools=TOOLS)
    assert p.blocks == () and p.cut_length == 0.0 and p.rapid_length == 0.0
    with pytest.raises(ValueError, match=r"program 'gcode' has no feed moves \(G1/G2/G3 or a drilling cycle\)"):
        p.program(0)
    with pytest.raises(ValueError, match="has no feed moves"):
        p.stock(0, 0.04, 0.02, 0.02, 1e-3)
    assert parse("(only a comment)\n").blocks == () and parse("").blocks == ()


def test_user_m_codes_run_nothing_and_are_recorded():
    plain = parse("G21 S3000 M3\nG0 X0 Y0 Z1\nG1 Z-1 F100\nX10\n")
    user = parse("G21 S3000 M3\nM101\nG0 X0 Y0 Z1\nG1 Z-1 F100 M100 P1.5 Q-2\nX10 M199\n")
    t = np.linspace(0, plain.blocks[0].toolpath.duration, 200)
    np.testing.assert_array_equal(user.blocks[0].toolpath.position(t), plain.blocks[0].toolpath.position(t))
    assert user.user_commands == ((2, "M101", None, None), (4, "M100", 1.5, -2.0), (5, "M199", None, None))
    with pytest.raises(ValueError, match=r"line 2: M200: not supported"):
        parse("G0 X0 Y0 Z0\nM200\n")
    with pytest.raises(ValueError, match=r"line 2: R1: the word R is not supported on this line"):
        parse("G0 X0 Y0 Z0\nM100 R1\n")


HEAD2 = "G21 G90 S3000 M3 F100\nG0 X10 Y10 Z5\n"


def test_g92_offsets_shift_the_program_coordinates():
    # G92 X0 Y0 at (10, 10): program (5, 0) is the frame's (15, 10); Z keeps its (zero) offset
    p = parse(HEAD2 + "G92 X0 Y0\nG1 X5\nY3 Z2\nG92.2\nG1 X5\nG92.3\nG1 X0 Y0\nG92.1\nG92.3\nG1 X1 Y1\n")
    ends = [np.round(f.p_end / MM, 9).tolist() for f in _feeds(p)]
    assert ends == [[15, 10, 5], [15, 13, 2], [5, 13, 2], [10, 10, 2], [1, 1, 2]]
    # a second G92 replaces the first, measured from the active system's origin
    q = parse(HEAD2 + "G92 X0\nG1 X2\nG92 X10\nG1 X0\n")
    assert [round(f.p_end[0] / MM, 9) for f in _feeds(q)] == [12, 2]
    # in inches, and with an arc whose absolute centre (G90.1) is a program coordinate
    r = parse("G20 G90 S3000 M3 F4\nG0 X1 Y0 Z0\nG92 X0\nG90.1 G3 X2 Y0 I1 J0\n")
    arc = _feeds(r)[0]
    np.testing.assert_allclose(arc.center, [2 * 25.4 * MM, 0, 0], atol=1e-12)
    np.testing.assert_allclose(arc.end, [3 * 25.4 * MM, 0, 0], atol=1e-12)
    for line, match in [("G92", r"line 3: G92: give the current position's new coordinates"),
                        ("G92 A0", r"line 3: G92: offsets of the rotary axes"),
                        ("G92.1 X0", r"line 3: G92.1: takes no axis words"),
                        ("G1 G92 X0", r"line 3: G92: a motion code on its line"),
                        ("G92 G28 X0", r"line 3: G28: two of G10 / G28 / G30 / G53 / G92 on one line")]:
        with pytest.raises(ValueError, match=match):
            parse(HEAD2 + line + "\n")


def test_g10_sets_work_offsets_and_g54_g59_select_them():
    # G10 L2 P2: G55's origin at machine coordinates (20, 0, -100) mm, i.e. 20 mm along X from the
    # program origin with machine zero at (0, 0, 100) mm; G54 keeps the program origin
    p = parse(HEAD2 + "G10 L2 P2 X20 Y0 Z-100\nG1 X5\nG55 G1 X5 Y0\nZ1\nG54 G1 X5 Y0\nG59.3 G1 X7\n")
    ends = [np.round(f.p_end / MM, 9).tolist() for f in _feeds(p)]
    assert ends == [[5, 10, 5], [25, 0, 5], [25, 0, 1], [5, 0, 1], [7, 0, 1]]
    # L20: the current position reads (0, 0) in the named system; P0 is the active one
    q = parse(HEAD2 + "G56\nG10 L20 P0 X0 Y0\nG1 X1 Y1\nG10 L20 P3 Z0\nG1 Z-2\n")
    ends = [np.round(f.p_end / MM, 9).tolist() for f in _feeds(q)]
    assert ends == [[11, 11, 5], [11, 11, 3]]
    # an absolute drilling cycle drills at program coordinates: X, Y, R and Z all shift
    r = parse(HEAD2 + "G10 L2 P1 X30 Y0 Z-90\nG81 X1 Y2 R2 Z-3\n")
    hole = _feeds(r)[0]
    np.testing.assert_allclose(np.array([hole.p_start, hole.p_end]) / MM, [[31, 2, 12], [31, 2, 7]], atol=1e-9)
    # machine coordinates (G53) ignore the offsets
    s = parse(HEAD2 + "G10 L2 P1 X30\nG53 G1 X0\n")
    np.testing.assert_allclose(_feeds(s)[0].p_end / MM, [0, 10, 5], atol=1e-9)
    for line, match in [("G10 L1 P1 Z5", r"line 3: G10 L1: setting the tool table is not supported"),
                        ("G10 P1 X0", r"line 3: G10: give L2 or L20"),
                        ("G10 L2 P10 X0", r"line 3: G10 L2: P is the coordinate system, an integer 0..9"),
                        ("G10 L2 P1 R45 X0", r"line 3: G10 L2 R: coordinate system rotation is not supported"),
                        ("G52 X1", r"line 3: G52: local coordinate offsets \(G52\) are not supported")]:
        with pytest.raises(ValueError, match=match):
            parse(HEAD2 + line + "\n")


def test_polar_coordinates_turn_about_the_program_origin():
    # @ the radius, ^ the angle [deg]; G91 adds to the current radius and angle (LinuxCNC)
    p = parse("G21 G90 S3000 M3 F100\nG0 X0 Y0 Z5\nG1 @10 ^90\nG91 ^90\n@5\nG90 ^0\n@2\nG92 X0 Y0\nG1 @3 ^90\n")
    ends = [np.round(f.p_end[:2] / MM, 9).tolist() for f in _feeds(p)]
    assert ends == [[0, 10], [-10, 0], [-15, 0], [15, 0], [2, 0], [2, 3]]
    # a bolt circle: G91 G81 ^60 L6 drills six holes 60 degrees apart (LinuxCNC's hole-circle.ngc)
    q = parse("G20 G17 G90 F10\nG0 X1.5 Y0 Z0\nG91 G81 R.1 Z-.5 ^60 L6\n")
    holes = [f.p_start[:2] / (25.4 * MM) for f in _feeds(q)]
    angles = [round(float(np.degrees(np.arctan2(y, x))), 9) % 360 for x, y in holes]
    assert angles == [60, 120, 180, 240, 300, 0]
    np.testing.assert_allclose(np.hypot(*np.array(holes).T), 1.5, atol=1e-12)
    # G91 @ in a cycle steps the radius per repeat; G90 @ ^ drills one hole there
    r = parse("G21 G90 F100\nG0 X10 Y0 Z5\nG91 G81 @10 R-3 Z-2 L2\nG90 G81 @5 ^180 R2 Z-1\n")
    assert [np.round(f.p_start[:2] / MM, 9).tolist() for f in _feeds(r)] == [[20, 0], [30, 0], [-5, 0]]
    for text, match in [("G0 X1 Y0 Z0\nG1 @1 X1 F9", r"line 2: @/\^: polar coordinates give X and Y"),
                        ("G0 X0 Y0 Z0\nG91 G1 ^30 F9", r"line 2: @/\^: incremental polar motion is indeterminate"),
                        ("G0 X0 Y0 Z0\nG1 @5 F9", r"line 2: @: polar coordinates at the origin need the angle"),
                        ("G0 X1 Y0 Z0\nG28 @1", r"line 2: G28: polar coordinates"),
                        ("G0 X1 Y0 Z0\nG92 ^30", r"line 2: G92: offsets of the rotary axes \(A/B\) and polar")]:
        with pytest.raises(ValueError, match=match):
            parse(text + "\n")


@pytest.mark.parametrize("line,word", [("G1 X[1+2] F9", "X[1+2]"), ("G1 Y SIN[30] F9", "Y SIN[30]"),
                                       ("G1 Z[1/0] F9", "Z[1/0]"), ("G1 X1 Y1 ^[360/17] F9", "^[360/17]"),
                                       ("G1 X-[1] F9", "X-[1]"), ("G1 X[1+2 F9", "X[1+2 F9")])
def test_expressions_and_unary_operations_are_refused_naming_the_line_and_the_word(line, word):
    # issue 28: no hand-written interpreter, and no RS274NGC interpreter library fits
    with pytest.raises(ValueError) as err:
        parse("G21 G0 X0 Y0 Z0\n" + line + "\n")
    assert str(err.value) == (f"line 2: {word!r}: expressions ([...], SIN[...]) are not supported: cnc-gym reads "
                              f"numbers only -- RS274NGC expressions need an interpreter, and no interpreter library "
                              f"fits (docs/gcode.md)")
    for text, match in [("G1 X[#1 + 2] F9", r"line 2: 'X\[#1 \+ 2\]': parameters \(#1, #<name>\) are not supported"),
                        ("G1 X-#1 F9", r"line 2: 'X-#1 F9': parameters"),
                        ("#<depth> = 2", r"line 2: '#<depth> = 2': parameters")]:
        with pytest.raises(ValueError, match=match):
            parse("G21 G0 X0 Y0 Z0\n" + text + "\n")


@settings(max_examples=200, deadline=None)
@given(st.text(alphabet="0123456789.+-*/[] MODSQRTANEXPLGFIXUB#", max_size=40))
def test_any_expression_text_is_refused_naming_the_line_and_the_word(expr):
    with pytest.raises(ValueError, match=r"^line 2: 'X\["):
        parse(f"G21 G0 X0 Y0 Z0\nG1 X[{expr}] F100\n")


def test_m70_saves_and_m72_restores_the_modal_state():
    # M72 brings back G90, mm and F200 (not the motion mode); M71 invalidates the saved state
    text = ("G21 G90 F200 S1200\nG0 X0 Y0 Z0\nM70\nG91 G20 F10\nG1 X1\nM72\nX5\nG55 G0 X0\nM72\nM71\n")
    p = parse(text)
    segs = _segments(p)
    feeds = [s for s in segs if s.kind == CUT]
    assert [round(f.trajectory.path.p_end[0] / MM, 9) for f in feeds] == [25.4, 5]
    assert feeds[0].feed == pytest.approx(10 * 25.4 * MM / 60) and feeds[1].feed == pytest.approx(200 * MM / 60)
    for tail, match in [("M72\n", r"line 3: M72: no modal state saved \(M70\) to restore"),
                        ("M70\nM71\nM72\n", r"line 5: M72: no modal state saved"),
                        ("M73\n", r"line 3: M73: not supported")]:
        with pytest.raises(ValueError, match=match):
            parse("G21 G90 F200\nG0 X0 Y0 Z0\n" + tail)


# ---------------------------------------------------------------------------------- review fixes
_HEAD = "G21 G90 G17\nT1 M6\nS3000 M3\n"


def test_homing_a_rotary_axis_starts_a_new_setup_as_a_words_do():
    """G28 A0 re-poses the stock like G0 A0: the cut after it is another block, at A = 0."""
    p = parse(_HEAD + "G0 A30\nG0 X0 Y0 Z5\nG1 Z-1 F100\nG1 X10\nG0 Z5\nG28 A0\nG0 X0 Y0\nG1 Z-1\nG1 X20\nM30\n",
              tools=TOOLS)
    assert len(p.blocks) == 2
    np.testing.assert_allclose(np.rad2deg(p.blocks[0].rotary), (30.0, 0.0), atol=1e-12)
    np.testing.assert_allclose(np.rad2deg(p.blocks[1].rotary), (0.0, 0.0), atol=1e-12)
    ends = [s.trajectory.path.p_end[0] for s in p.blocks[1].toolpath.segments if s.kind == CUT]
    assert ends[-1] == pytest.approx(20 * MM)  # the X20 cut is the second setup's


def test_rotary_words_are_incremental_under_g91():
    p = parse(_HEAD + "G91 G0 A10\nG0 A10 B-5\nG90\nG0 X0 Y0 Z5\nG1 Z-1 F100\nG1 X10\nM30\n", tools=TOOLS)
    np.testing.assert_allclose(np.rad2deg(p.blocks[0].rotary), (20.0, -5.0), atol=1e-12)


def test_a_cycle_lines_whole_expansion_is_bounded_before_expanding():
    """3 repeats x 9900 pecks of 0.01 mm: 29 700 pecks, over MAX_PECKS, refused naming the line."""
    with pytest.raises(ValueError, match=r"pecks=30000 exceeds the maximum of 10000 \(line 5: G83 L3"):
        parse(_HEAD + "G0 X0 Y0 Z5\nG91 G83 X1 Z-100 R-1 Q0.01 L3 F100\nM30\n", tools=TOOLS)


def test_nothing_after_m30_is_read():
    p = parse(_HEAD + "G0 X0 Y0 Z5\nG1 Z-1 F100\nM30\nX#1\no100 sub\n/G1 X5\n", tools=TOOLS)
    assert len(p.blocks) == 1 and [(s.kind, s.line) for s in p.blocks[0].toolpath.segments] == [(CUT, 5)]


def test_a_pecking_cycle_at_its_r_plane_drills_nothing_and_is_read():
    p = parse(_HEAD + "G0 X0 Y0 Z5\nG83 X0 Y0 Z1 R1 Q0.5 F100\nG80\nG1 Z-1\nM30\n", tools=TOOLS)
    cuts = [s for s in p.blocks[0].toolpath.segments if s.kind == CUT]
    assert len(cuts) == 1 and cuts[0].trajectory.path.p_end[2] == pytest.approx(-1 * MM)
