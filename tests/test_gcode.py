"""G-code programs (cnc_gym.shop.gcode): words, modal state, arcs (R = IJK, full circles, helices,
planes), units, incremental = absolute, tool changes, refusals naming the line, and a program
that removes the expected volume on the simulator."""

import numpy as np
import pytest

from cnc_gym.shop.gcode import ARC_TOLERANCE, MACHINE_ZERO, NO_OP_CODES, RPM, parse
from cnc_gym.process.materials import get_material, get_tool
from cnc_gym.shop.programs import block
from cnc_gym.sim.simulator import NOISELESS, MachiningSimulator
from cnc_gym.machine.spindle import get_motor
from cnc_gym.process.trajectory import CircularPath, HelicalPath, LinearPath
from cnc_gym.process.wear import nasa_steel_wear

MM = 1e-3
HEAD = "G21 G90 G17\nS3000 M3\n"


def _points(program, block=0, n=400):
    tp = program.blocks[block].toolpath
    return tp.position(np.linspace(0.0, tp.duration, n))


def test_words_with_and_without_spaces_comments_and_line_numbers():
    a = parse(HEAD + "N10 G0X0Y0Z5 (to the start)\nN20 G1Z-1F300 ; plunge\nN30 G1X20.5Y-3.25\n")
    b = parse(HEAD + "N10 G0 X 0 Y 0 Z 5\nN20 G1 Z -1 F 300\nN30 G1 X 20.5 Y -3.25\n")
    np.testing.assert_array_equal(_points(a), _points(b))
    end = a.blocks[0].toolpath.end
    np.testing.assert_allclose(end, [20.5 * MM, -3.25 * MM, -1 * MM], atol=1e-15)
    assert a.cut_length == pytest.approx(6 * MM + np.hypot(20.5, 3.25) * MM, rel=1e-12)
    assert a.rapid_length == 0.0  # the first G0 only sets the position
    seg = a.blocks[0].toolpath.segments
    assert [s.kind for s in seg] == ["cut", "cut"] and seg[0].feed == pytest.approx(300 * MM / 60)
    assert a.blocks[0].spindle_speed == pytest.approx(3000 * RPM) and a.blocks[0].direction == 1


def test_modal_state_carries_motion_feed_and_coordinates():
    p = parse(HEAD + "G0 X0 Y0 Z2\nG1 Z-1 F120\nX10\nY10\nG0 Z2\nX0\n")
    segs = p.blocks[0].toolpath.segments
    kinds = [(s.kind, s.trajectory.path.end.round(6).tolist()) for s in segs]
    assert kinds == [("cut", [0.0, 0.0, -0.001]), ("cut", [0.01, 0.0, -0.001]), ("cut", [0.01, 0.01, -0.001]),
                     ("rapid", [0.01, 0.01, 0.002]), ("rapid", [0.0, 0.01, 0.002])]
    assert all(s.feed == pytest.approx(2 * MM) for s in segs if s.kind == "cut")  # F120 mm/min, carried
    assert segs[-1].feed == p.blocks[0].toolpath.rapid_speed
    assert p.cut_length == pytest.approx(23 * MM) and p.rapid_length == pytest.approx(13 * MM)


def test_incremental_equals_absolute_and_inches_equal_millimetres():
    absolute = parse(HEAD + "G0 X1 Y1 Z2\nG1 Z-1 F200\nX11 Y6\nG2 X21 Y6 I5 J0\nG0 Z2\n")
    incremental = parse(HEAD + "G0 X1 Y1 Z2\nG91\nG1 Z-3 F200\nX10 Y5\nG2 X10 Y0 I5 J0\nG0 Z3\n")
    np.testing.assert_allclose(_points(incremental), _points(absolute), atol=1e-12)
    inches = parse("G20 G90 G17\nS3000 M3\nG0 X0 Y0 Z0.1\nG1 Z-0.05 F10\nX2\n")
    mm = parse(HEAD + "G0 X0 Y0 Z2.54\nG1 Z-1.27 F254\nX50.8\n")
    np.testing.assert_allclose(_points(inches), _points(mm), atol=1e-12)
    assert inches.cut_length == pytest.approx((0.15 + 2) * 25.4 * MM)
    # G90.1: absolute arc centres give the same arc as the default incremental I J
    absolute_centre = parse(HEAD + "G90.1\nG0 X1 Y1 Z2\nG1 Z-1 F200\nX11 Y6\nG2 X21 Y6 I16 J6\nG0 Z2\n")
    np.testing.assert_allclose(_points(absolute_centre), _points(absolute), atol=1e-12)


@pytest.mark.parametrize("motion,sweep,r", [("G3", np.pi / 2, 10), ("G2", 3 * np.pi / 2, -10)])
def test_the_r_form_and_the_ijk_form_give_the_same_arc(motion, sweep, r):
    """(10, 0) to (0, 10) about the origin: counter-clockwise the quarter (R > 0), clockwise
    the three quarters (R < 0: the arc over 180 degrees)."""
    ijk = parse(HEAD + f"G0 X10 Y0 Z-1\n{motion} X0 Y10 I-10 J0 F300\n")
    by_r = parse(HEAD + f"G0 X10 Y0 Z-1\n{motion} X0 Y10 R{r} F300\n")
    np.testing.assert_allclose(_points(by_r), _points(ijk), atol=1e-12)
    path = ijk.blocks[0].toolpath.segments[0].trajectory.path
    assert isinstance(path, CircularPath) and path.sweep == pytest.approx(sweep)
    np.testing.assert_allclose(path.center, [0, 0, -MM], atol=1e-15)
    assert ijk.cut_length == pytest.approx(10 * MM * sweep)
    pts = _points(by_r)
    if motion == "G3":
        assert pts[:, 0].min() > -1e-9 and pts[:, 1].min() > -1e-9  # the quarter in the first quadrant
    else:
        assert pts[:, 0].min() == pytest.approx(-10 * MM, abs=1e-6) and pts[:, 1].min() == pytest.approx(-10 * MM, abs=1e-6)
    # the short arc with the other sign of R is the other arc
    other = parse(HEAD + f"G0 X10 Y0 Z-1\n{motion} X0 Y10 R{-r} F300\n")
    assert other.cut_length == pytest.approx(10 * MM * (2 * np.pi - sweep))


def test_clockwise_and_counter_clockwise_arcs_turn_the_right_way():
    cw = parse(HEAD + "G0 X10 Y0 Z-1\nG2 X-10 Y0 I-10 J0 F300\n")
    ccw = parse(HEAD + "G0 X10 Y0 Z-1\nG3 X-10 Y0 I-10 J0 F300\n")
    assert _points(cw)[200, 1] < 0 < _points(ccw)[200, 1]  # G2 passes y < 0 (clockwise seen from +Z)


def test_full_circles_and_helices():
    full = parse(HEAD + "G0 X10 Y0 Z-1\nG3 X10 Y0 I-10 J0 F300\n")
    path = full.blocks[0].toolpath.segments[0].trajectory.path
    assert path.sweep == pytest.approx(2 * np.pi) and full.cut_length == pytest.approx(2 * np.pi * 10 * MM)
    helix = parse(HEAD + "G0 X10 Y0 Z0\nG2 X10 Y0 Z-2 I-10 J0 F300\nG2 X0 Y-10 Z-2.5 I-10 J0\n")
    first, second = (s.trajectory.path for s in helix.blocks[0].toolpath.segments)
    assert isinstance(first, HelicalPath) and first.sweep == pytest.approx(2 * np.pi)
    np.testing.assert_allclose(first.end, [10 * MM, 0, -2 * MM], atol=1e-12)
    assert first.length == pytest.approx(np.hypot(2 * np.pi * 10, 2) * MM)
    np.testing.assert_allclose(second.end, [0, -10 * MM, -2.5 * MM], atol=1e-12)
    s = np.linspace(0, first.length, 4001)  # the tangent is the derivative of the position (interior)
    fd = np.gradient(first.point(s), s, axis=0)[5:-5]
    np.testing.assert_allclose(fd, first.tangent(s)[5:-5], atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(first.tangent(s), axis=1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("plane,code,end,center", [
    (18, "G18", "X10 Z0", "I0 K-10"),  # ZX plane: the circle about Y, Z -> X counter-clockwise
    (19, "G19", "Y0 Z10", "J-10 K0"),  # YZ plane: the circle about X, Y -> Z counter-clockwise
])
def test_arc_planes(plane, code, end, center):
    start = {18: "X0 Y0 Z10", 19: "X0 Y10 Z0"}[plane]
    p = parse(HEAD + f"{code}\nG0 {start}\nG3 {end} {center} F300\n")
    path = p.blocks[0].toolpath.segments[0].trajectory.path
    normal = {18: [0, 1, 0], 19: [1, 0, 0]}[plane]
    np.testing.assert_allclose(path.axis, normal, atol=1e-15)
    assert path.sweep == pytest.approx(np.pi / 2)
    pts = _points(p)
    np.testing.assert_allclose(np.linalg.norm(pts, axis=1), 10 * MM, rtol=1e-9)  # on the circle about the origin


def test_tool_changes_give_one_block_per_tool_with_its_spindle_speed():
    p = parse("G21 G90\nT1 M6\nS3000 M3\nG0 X0 Y0 Z2\nG1 Z-1 F300\nX10\nG0 Z5\nT2 M6\nS6000 M4\nG0 X0 Y5\nG1 Z-0.5\nX10\nM5\nM30\nG1 X99\n",
              tools={1: "carbide-4f-d20", 2: "carbide-4f-d10"})
    assert [b.tool for b in p.blocks] == ["carbide-4f-d20", "carbide-4f-d10"] and [b.t_number for b in p.blocks] == [1, 2]
    assert p.blocks[0].spindle_speed == pytest.approx(3000 * RPM) and p.blocks[1].spindle_speed == pytest.approx(6000 * RPM)
    assert p.blocks[1].direction == -1
    assert p.blocks[1].toolpath.start.tolist() == pytest.approx([0.01, 0.0, 0.005])  # where the first tool left
    assert p.cut_length == pytest.approx((3 + 10 + 5.5 + 10) * MM)  # the line after M30 is ignored
    program = p.program(1)
    assert program.spindle_speed == pytest.approx(6000 * RPM) and program.passes == (p.blocks[1].toolpath,)
    with pytest.raises(ValueError, match="block must be an index in 0..1"):
        p.program(2)


def test_no_op_codes_change_nothing():
    plain = parse(HEAD + "G0 X0 Y0 Z2\nG1 Z-1 F300\nX10\n")
    noisy = parse("G21 G90 G17 G54 G40 G49 G80 G94\nS3000 M3 M8\nG43 H1 G0 X0 Y0 Z2\nG17 G1 Z-1 F300\nG55 X10 M9\n")
    np.testing.assert_array_equal(_points(noisy), _points(plain))
    assert {"G40", "G43", "G49", "G80", "G94", "M8"} <= set(NO_OP_CODES)  # G54/G55: coordinate systems, at one origin until G10 sets them


def test_rotary_positioning_records_the_pose_and_starts_a_new_setup():
    p = parse(HEAD + "G0 A0 B0\nG0 X0 Y0 Z2\nG1 Z-1 F300\nX10\nG0 Z20\nG0 A90\nG0 X0 Y0 Z2\nG1 Z-1\nX10\n")
    assert len(p.blocks) == 2 and p.blocks[0].rotary == (0.0, 0.0)
    assert p.blocks[1].rotary == pytest.approx((np.pi / 2, 0.0))
    with pytest.raises(ValueError, match=r"line 5: A/B: a feed move that turns a rotary axis"):
        parse(HEAD + "G0 X0 Y0 Z2\nG1 Z-1 F300\nX10 A15\n")


@pytest.mark.parametrize("line,match", [
    ("G84 X0 Y0 Z-3 R1", r"line 4: G84: tapping cycles are not supported"),
    ("G83 X0 Y0 Z-3 R1", r"line 4: G83: no Q given for the cycle"),
    ("G81 X0 Y0 Z-3", r"line 4: G81: no R given for the cycle"),
    ("G81 X0 Y0 Z3 R1", r"line 4: G81: the hole's bottom Z is above the R plane"),
    ("G18 G81 X0 Y0 Z-3 R1", r"line 4: G81: drilling outside the XY plane"),
    ("G81 X0 Y0 Z-3 R1 A5", r"line 4: A/B: rotary axis words in a canned cycle"),
    ("G81 R1", r"line 4: G81: X, Y and Z all missing in a canned cycle"),
    ("G80 X5", r"line 4: G80: axis words with G80"),
    ("o100 sub", r"line 4: 'o100 sub': O-word control flow"),
    ("o<probe> call [1]", r"line 4: 'o<probe> call \[1\]': O-word control flow"),
    ("O200 G0 X1", r"line 4: O200: a program number stands on its own line"),
    ("G53 G2 X1 Y1 I1", r"line 4: G53: a move in machine coordinates needs G0 or G1"),
    ("G91 G53 G0 Z0", r"line 4: G53: machine coordinates are absolute"),
    ("G43 H7", r"line 4: G43 H7: another tool's length \(T1 is in the spindle\)"),
    ("G2 I5 P0 F300", r"line 4: G2 P0: the number of turns is a positive integer"),
    ("G1 X1e5", r"line 4: E5: the word E is not supported"),
    ("G1 X123456789 F300", r"line 4: X123456789: out of range"),
    ("G1 X5 C3 F300", r"line 4: C3: the axis C is not one of the twin's"),
    ("G5.2 X1 Y1", r"line 4: G5.2: NURBS"),
    ("G41 D1 G1 X5", r"line 4: G41: cutter radius compensation"),
    ("M98 P100", r"line 4: M98: subroutines"),
    ("O100", r"line 4: O100: program numbers after the first"),
    ("#1=5", r"line 4: '#1=5': parameters \(#1, #<name>\) are not supported"),
    ("G1 X[#1+2]", r"line 4: 'X\[#1\+2\]': parameters \(#1, #<name>\) are not supported"),
    ("G95 F0.1", r"line 4: G95: feed per revolution"),
    ("G28.2 X0", r"line 4: G28.2: not supported"),
    ("G1 X5 X6", r"line 4: X6: X given twice"),
    ("N40 G4", r"line 4 \(N40\): G4: a dwell takes P >= 0"),
    ("N40 G7", r"line 4 \(N40\): G7: lathe cycles"),
    ("G2 X5 Y10 I5 J0 F300", r"line 4: G2: the end point is 5 off the circle"),
    ("G2 X50 Y0 R10 F300", r"line 4: G2 R10: the end point is 50 from the start, more than the diameter"),
    ("G2 X0 Y0 R10 F300", r"line 4: G2 R: a full circle needs the centre form"),
    ("G2 X10 Y0 F300", r"line 4: G2: an arc needs its centre"),
    ("G2 X10 Y0 I5 R5 F300", r"line 4: G2: give the centre \(I J K\) or the radius \(R\), not both"),
    ("G2 X10 Y0 I5 K1 F300", r"line 4: K: not an offset of the G17 plane"),
    ("/G1 X5", r"line 4: '/': block delete"),
    ("G1 X5 (open", r"line 4: comment '\(' not closed"),
    ("T7 M6", r"line 4: T7: no catalogue tool for T7"),
    ("G1 X5 Q3", r"line 4: Q3: the word Q is not supported"),
])
def test_refusals_name_the_line_the_word_and_why(line, match):
    with pytest.raises(ValueError, match=match):
        parse("T1 M6 G43 H1 " + HEAD + "G0 X0 Y0 Z-1\n" + line + "\n", tools={1: "carbide-4f-d20"})


def test_other_refusals():
    with pytest.raises(ValueError, match=r"line 3: G1: a feed move with no feed \(F\)"):
        parse("S3000 M3\nG0 X0 Y0 Z0\nG1 X5\n")
    # the spindle off: the reader reads the moves; the simulator's program names the line
    off = parse("G21\nG0 X0 Y0 Z0\nG1 X5 F100\n")
    assert off.blocks[0].spindle_speed == 0.0 and off.blocks[0].toolpath.segments[0].spindle is False
    with pytest.raises(ValueError, match=r"line 3: block 0 feeds with the spindle off throughout"):
        off.program(0)
    # a first move that feeds starts where the machine starts: homed, at machine zero
    first = parse("S3000 M3\nG1 X5 F100\n").blocks[0].toolpath.segments[0].trajectory.path
    np.testing.assert_allclose(first.p_start, MACHINE_ZERO)
    np.testing.assert_allclose(first.p_end, [5e-3, 0.0, MACHINE_ZERO[2]])
    with pytest.raises(ValueError, match=r"line 5: S4000: the spindle speed changes between feed moves"):
        parse(HEAD + "G0 X0 Y0 Z0\nG1 X5 F100\nS4000 G1 X6\n")
    assert parse("G21 G90\nM30\n").blocks == ()  # no moves: a program, with nothing to cut
    with pytest.raises(ValueError, match="has no feed moves"):
        parse("G21 G90\nM30\n").program(0)
    with pytest.raises(ValueError, match="no G-code file"):
        parse("missing_part.nc")
    with pytest.raises(ValueError, match="source must be a path"):
        parse(42)
    with pytest.raises(ValueError, match="tools: keys must be T numbers"):
        parse(HEAD + "G0 X0 Y0 Z0\n", tools={"T1": "carbide-4f-d20"})
    with pytest.raises(KeyError):
        parse(HEAD + "G0 X0 Y0 Z0\n", tools={1: "no-such-tool"})


def test_arc_end_within_the_tolerance_is_accepted_and_snapped_onto_the_circle():
    off = 0.5 * ARC_TOLERANCE / MM  # mm, well inside the tolerance
    p = parse(HEAD + f"G0 X10 Y0 Z-1\nG3 X0 Y{10 + off:.6f} I-10 J0 F300\nG1 X-5\n")
    first, second = p.blocks[0].toolpath.segments
    assert second.trajectory.path.p_start.tolist() == pytest.approx(first.trajectory.path.end.tolist(), abs=1e-15)
    assert np.linalg.norm(first.trajectory.path.end[:2]) == pytest.approx(10 * MM, rel=1e-12)


def test_a_file_path_and_lines(tmp_path):
    text = HEAD + "G0 X0 Y0 Z2\nG1 Z-1 F300\nX10\n"
    f = tmp_path / "part.nc"
    f.write_text(text)
    for source in (f, str(f), text.splitlines()):
        np.testing.assert_array_equal(_points(parse(source)), _points(parse(text)))
    assert parse(f).name == "part"
    other = tmp_path / "program_without_suffix"  # an existing file is read whatever its name
    other.write_text(text)
    np.testing.assert_array_equal(_points(parse(str(other))), _points(parse(text)))


def test_a_gcode_slot_removes_its_volume_on_the_simulator():
    """A 40 mm slot 2 mm deep with the Ø10 mm end mill, plunged outside the block: the Z-map
    loses 40 x 10 x 2 mm^3 (within its resolution), as the Python slot program does."""
    tool = get_tool("carbide-4f-d10")
    top = 20.0
    gcode = (f"G21 G90 G17\nT1 M6\nS3820 M3\nG0 X-8 Y10 Z{top + 2}\nG1 Z{top - 2} F764\nX48\nG0 Z{top + 2}\nM30\n")
    program = parse(gcode, tools={1: "carbide-4f-d10"})
    stock = block(40 * MM, 20 * MM, top * MM, 0.25 * MM)
    sim = MachiningSimulator(program.program(0), stock, tool, get_material("C45"), nasa_steel_wear(),
                             get_motor("machining-centre"), sensors=NOISELESS)
    res = sim.run_pass(np.random.default_rng(0))
    assert res.removed_volume[0] == pytest.approx(40 * MM * tool.geometry.diameter * 2 * MM, rel=0.03)
    assert res.contact[0].any() and sim.program.spindle_speed == pytest.approx(3820 * RPM)
    assert isinstance(program.blocks[0].toolpath.segments[1].trajectory.path, LinearPath)


LIBRARY_VOLUMES = {  # mm^3 each library part removes from the 50 x 50 mm block (exact geometry)
    "slot": 50 * 20 * 3,  # a full-width Ø20 slot, 3 mm deep, straight through
    "face": 50 * 50 * 1,  # the whole top, 1 mm
    "contour": 8 * (50 * 50 - (46 * 46 - (4 - np.pi) * 8 ** 2)),  # round a 46 x 46 boss with R8 corners, 8 mm deep
    "pocket": 2.5 * (30 * 30 - (4 - np.pi) * 10 ** 2),  # 30 x 30 with the Ø20 tool's R10 corners, 2.5 mm deep
}


@pytest.mark.parametrize("name", sorted(LIBRARY_VOLUMES))
def test_the_part_library_machines_its_geometry(name):
    from cnc_gym.viz.figures import machine_gcode_part

    sc, toolpath, heights, result = machine_gcode_part(name)
    assert result.removed_volume[0] * 1e9 == pytest.approx(LIBRARY_VOLUMES[name], rel=0.01)  # 0.25 mm Z-map cells
    assert heights.min() == pytest.approx(sc.top - sc.depth, abs=1e-12) and result.contact[0].any()


def test_job_shop_cuts_the_library_parts():
    from cnc_gym.shop.programs import parts
    from cnc_gym.shop.scenarios import get_scenario

    jobs = {j.name: j.gcode for j in get_scenario("job-shop").jobs}
    assert set(parts()) == {"slot", "contour", "pocket", "face"} == {g for g in jobs.values() if g}
    for job in get_scenario("job-shop").job_scenarios():
        program = job.program()
        assert program.spindle_speed == pytest.approx(job.spindle_speed, abs=0.06)
        if job.gcode:
            assert program.name == job.gcode


def test_the_env_runs_a_gcode_program_and_a_mix_of_them(tmp_path):
    import gymnasium as gym

    import cnc_gym  # noqa: F401

    f = tmp_path / "part.nc"
    f.write_text("G21 G90\nT1 M6\nS2387 M3\nG0 X-15 Y10 Z22\nG1 Z18 F500\nX55\nG0 Z22\nM30\n")
    env = gym.make("CNCMill-v0", program=str(f), stock=(0.04, 0.02, 0.02), sample_rate=2000.0)
    obs, _ = env.reset(seed=0)
    obs, _, _, _, info = env.step(np.zeros(1, np.float32))
    layout = env.unwrapped.feature_layout
    assert obs[layout.index("spindle_speed")] == pytest.approx(2387 * RPM, rel=1e-6)
    assert obs[layout.index("depth")] == pytest.approx(2e-3, rel=1e-6) and info["vb"] > 0
    assert info["scenario"]["gcode"] == str(f)
    mix = gym.make("CNCMill-v0", scenario="job-shop", program=["slot", "pocket"], sample_rate=2000.0)
    mix.reset(seed=1)
    names = set()
    for _ in range(30):  # jobs are drawn by weight after each part: both within 30 parts (P(miss) ~ 1e-9)
        names.add(mix.step(np.zeros(1, np.float32))[4]["scenario"]["name"])
        if len(names) == 2:
            break
    assert names == {"job-shop:gcode:slot", "job-shop:gcode:pocket"}
    with pytest.raises(ValueError, match="stock is for a G-code program"):
        gym.make("CNCMill-v0", stock=(0.04, 0.02, 0.02))
    with pytest.raises(ValueError, match="program must be a G-code file or one of the part library"):
        gym.make("CNCMill-v0", program="no-such-part")
    with pytest.raises(ValueError, match="not below the stock top"):
        gym.make("CNCMill-v0", program=str(f), stock=(0.04, 0.02, 0.015))
    with pytest.raises(ValueError, match=r"stock\[1\] must be"):
        gym.make("CNCMill-v0", program=str(f), stock=(0.04, -0.02, 0.02))


def test_cnc_gym_plot_draws_the_part(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    from cnc_gym.cli import main

    from _png import assert_png_drawn

    out = tmp_path / "part.png"
    assert main(["plot", "pocket", "--out", str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert_png_drawn(out)  # what it draws: tests/test_figures.py (gcode_parts_figure)


def test_a_and_b_pose_the_stock_through_the_workpiece_chain():
    from cnc_gym.shop.gcode import posed_stock, rotary_chain, stock_pose

    np.testing.assert_allclose(stock_pose((0.0, 0.0)), np.eye(4), atol=1e-15)
    # A turns about X (the chain's theta2), B about the tool axis at A = 0 (theta3): eq. 3.12's rotations
    a90 = stock_pose((np.pi / 2, 0.0))
    np.testing.assert_allclose(a90[:3, :3] @ [1, 0, 0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(a90[:3, :3] @ [0, 1, 0], [0, 0, 1], atol=1e-12)  # +90 deg about X: the stock's +Y goes up
    b90 = stock_pose((0.0, np.pi / 2))
    np.testing.assert_allclose(b90[:3, :3] @ [0, 0, 1], [0, 0, 1], atol=1e-12)
    chain = rotary_chain()  # the same motion as the chain's own fkine, seen in the program frame
    q = np.array([0.0, 0.3, -0.7])
    rel = chain.fkine(q) @ np.linalg.inv(chain.fkine(np.zeros(3)))
    np.testing.assert_allclose(np.linalg.det(stock_pose((0.3, -0.7))[:3, :3]), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.trace(stock_pose((0.3, -0.7))[:3, :3]), np.trace(rel[:3, :3]), rtol=1e-12)
    r = 0.5 * MM
    home = posed_stock(0.05, 0.03, 0.02, (0.0, 0.0), r)
    tilted = posed_stock(0.05, 0.03, 0.02, (np.pi / 2, 0.0), r)  # the 50 x 20 side face looks up, 30 mm tall
    turned = posed_stock(0.05, 0.03, 0.02, (0.0, np.pi / 2), r)  # the footprint turns: 30 x 50
    assert home.heights.shape == (1, 100, 60) and home.heights.max() == pytest.approx(0.02)
    assert tilted.heights.shape == (1, 100, 40) and tilted.heights.max() - tilted.floor == pytest.approx(0.03)
    assert turned.heights.shape == (1, 60, 100)
    for z in (home, tilted, turned):  # a quarter turn keeps the volume
        assert ((z.heights - z.floor).sum() * r * r) == pytest.approx(0.05 * 0.03 * 0.02, rel=1e-9)
    # the part's motion is its setup; pose (the program frame in the base frame) is not touched
    np.testing.assert_allclose(tilted.setup, stock_pose((np.pi / 2, 0.0)))
    np.testing.assert_array_equal(tilted.pose, np.eye(4))


def test_a_posed_setup_is_cut_on_its_posed_stock():
    """3+2: A90 puts the block's 50 x 20 mm side face up (30 mm tall); facing it 1 mm removes
    50 x 20 x 1 mm^3 on the simulator."""
    gcode = ("G21 G90\nT1 M6\nG0 A90 B0\nS1910 M3\nG0 X-15 Y-60 Z-18\nG1 Z-21 F611\nX65\nG0 Z-18\nM30\n")
    program = parse(gcode, tools={1: "carbide-4f-d20"})
    assert program.blocks[0].rotary == pytest.approx((np.pi / 2, 0.0))
    stock = program.stock(0, 0.05, 0.03, 0.02, 0.25 * MM)
    assert stock.y0 == pytest.approx(-0.07) and stock.heights.max() == pytest.approx(-0.02)
    tool = get_tool("carbide-4f-d20")
    sim = MachiningSimulator(program.program(0), stock, tool, get_material("C45"), nasa_steel_wear(),
                             get_motor("machining-centre"), sensors=NOISELESS)
    res = sim.run_pass(np.random.default_rng(0))
    assert res.removed_volume[0] == pytest.approx(50 * 20 * 1 * MM ** 3, rel=0.01)
    # the base frame: the machine poses the program frame (ZMap.pose), the part keeps its A/B setup
    from cnc_gym.machine.presets import get_machine
    from cnc_gym.shop.gcode import stock_pose

    base = get_machine("machining-centre").workpiece_pose
    np.testing.assert_array_equal(sim.stock.pose, base)
    np.testing.assert_allclose(sim.stock.setup, stock_pose((np.pi / 2, 0.0)), atol=1e-15)
    np.testing.assert_allclose(sim.stock.part_pose, base @ stock_pose((np.pi / 2, 0.0)), atol=1e-15)
    np.testing.assert_allclose(res.position_base, res.position @ base[:3, :3].T + base[:3, 3], atol=1e-15)
    # the facing move X-15 -> X65 at Z-21 mm, its end in the base frame: Table 3.2 at q = 0
    # (a_bar 10 cm, a1_bar = a2_bar = 5 cm) maps the program's (x, y, z) to (y + 0.05, -z - 0.05, -x)
    at_depth = np.isclose(res.position[:, 2], -0.021, atol=1e-9)
    i = int(np.argmax(np.where(at_depth, res.position[:, 0], -np.inf)))
    x, y, z = res.position[i]
    np.testing.assert_allclose((x, y, z), (0.065, -0.060, -0.021), atol=1e-5)
    np.testing.assert_allclose(res.position_base[i], (y + 0.05, -z - 0.05, -x), atol=1e-12)
    np.testing.assert_allclose(res.position_base[i], (-0.010, -0.029, -0.065), atol=1e-5)


def test_the_simulator_refuses_what_its_z_map_cannot_cut():
    helix = parse(HEAD + "G0 X10 Y0 Z0\nG2 X10 Y0 Z-2 I-10 J0 F300\n")
    with pytest.raises(ValueError, match="helical cutting moves are not simulated"):
        helix.program(0)
    side_arc = parse(HEAD + "G18\nG0 X0 Y0 Z10\nG3 X10 Z0 I0 K-10 F300\n")
    with pytest.raises(ValueError, match="cutting arcs must lie in a plane normal to the tool axis"):
        side_arc.program(0)


def test_the_env_cuts_a_posed_part_on_its_posed_blank(tmp_path):
    """gym.make(program=...) of a 3+2 part: the scenario's blank is posed at its A/B."""
    import gymnasium as gym

    import cnc_gym  # noqa: F401

    f = tmp_path / "side_face.nc"
    f.write_text("G21 G90\nT1 M6\nG0 A90 B0\nS1910 M3\nG0 X-15 Y-60 Z-18\nG1 Z-21 F611\nX65\nG0 Z-18\nM30\n")
    env = gym.make("CNCMill-v0", program=str(f), stock=(0.05, 0.03, 0.02), realism="clean", sample_rate=2000.0)
    env.reset(seed=0)
    sc = env.unwrapped._core.scenario
    assert sc.rotary() == pytest.approx((np.pi / 2, 0.0)) and sc.stock().y0 == pytest.approx(-0.07)
    obs, _, _, _, info = env.step(np.zeros(1, np.float32))
    layout = env.unwrapped.feature_layout
    assert info["vb"] > 0 and obs[layout.index("torque.mean")] > 0
    assert obs[layout.index("depth")] == pytest.approx(1e-3, rel=1e-5)  # 1 mm below the posed blank's top


def test_readme_gcode_example_prints_what_its_comment_says():
    """README's G-code example: the program in it parses to the spindle speed and cut length
    its comment gives."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "README.md").read_text().split("## G-code", 1)[1]
    part = text.split('part = """', 1)[1].split('"""', 1)[0]
    comment = text.split("program.cut_length", 1)[1].split("\n", 1)[0]
    program = parse(part, tools={1: "carbide-4f-d20"})
    assert f"{program.blocks[0].spindle_speed:.2f} rad/s" in comment
    assert f"{program.cut_length:.4f} m" in comment


def test_a_part_without_feed_moves_is_refused_by_the_programs(tmp_path):
    from cnc_gym.shop.programs import gcode_program, gcode_rotary

    path = tmp_path / "rapids.nc"
    path.write_text("G21 G90\nG0 X0 Y0 Z10\nG0 X20\nM30\n")
    with pytest.raises(ValueError, match="program rapids: no feed moves"):
        gcode_rotary(path, "carbide-4f-d10")
    with pytest.raises(ValueError, match="the file has 0 blocks"):
        gcode_program(path, "carbide-4f-d10")
