"""Trajectory planning against Tables 4.1-4.4 and eq. 4.18, 4.21, 4.28, 4.29, finite
differences and property tests."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc_gym.process.trajectory import CircularPath, LinearPath, Toolpath, Trajectory, TrapezoidalProfile

CM = 0.01  # the thesis's tables are in cm and cm/s


def sig4(value, expected):
    """Equal to 4 significant digits, the precision the thesis prints."""
    assert float(f"{value:.4g}") == pytest.approx(float(f"{expected:.4g}"), rel=1e-12), (value, expected)


def thesis_polynomial(t, half_accel, cruise, offset, s_f, t_f):
    """The thesis's printed form of eq. 4.6: c t^2 | v (t - t0) | s_f - c (t_f - t)^2."""
    t_c = cruise / (2 * half_accel)
    return np.where(
        t <= t_c, half_accel * t**2, np.where(t <= t_f - t_c, cruise * (t - offset), s_f - half_accel * (t_f - t) ** 2)
    )


def line(p_i, p_f, v, t_f=2.0):
    path = LinearPath(np.array(p_i) * CM, np.array(p_f) * CM)
    return Trajectory.plan(path, duration=t_f, cruise_speed=v * CM)


def circle(r, d, p_i, v, t_f=2.0):
    path = CircularPath(np.array(r, float), np.array(d) * CM, np.array(p_i) * CM)
    return Trajectory.plan(path, duration=t_f, cruise_speed=v * CM)


T = np.linspace(0.0, 2.0, 2001)

# (trajectory, t_c [s], accel [cm/s^2], eq. polynomial (c, v, t0, s_f))
CASES = {
    "table_4_1_line_2d": (lambda: line((6, 8), (10, 13), 4), 0.3992, 10.0196, (5.0098, 4, 0.1996, 6.4031)),
    "table_4_2_line_3d": (lambda: line((5, 8, 5), (10, 14, 8), 5), 0.3267, 15.3055, (7.6528, 5, 0.1633, 8.3666)),
    # eq. 4.28 prints the middle phase as 7(t - 0.2048); continuity at t_c requires t0 = t_c/2 = 0.1024
    "table_4_3_circle_2d": (lambda: circle((0, 1, 0), (4, -5, 4), (6, -6, 4), 7), 0.2048, 34.1790, (17.0895, 7, 0.1024, 12.5664)),
    "table_4_4_circle_3d": (
        lambda: circle((0.5774, 0.5774, 0.5774), (3, 3, 2), (3, 5, 6), 10), 0.2228, 44.8739, (22.4369, 10, 0.1114, 17.7715)
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_thesis_tables_to_4_significant_digits(name):
    make, t_c, accel_cm, (c, v, t0, s_f) = CASES[name]
    traj = make()
    sig4(traj.profile.t_c, t_c)
    sig4(traj.profile.accel / CM, accel_cm)
    sig4(traj.profile.accel / 2 / CM, c)
    sig4(traj.profile.t_c / 2, t0)
    sig4(traj.path.length / CM, s_f)
    s_cm = traj.profile.s(T) / CM
    np.testing.assert_allclose(s_cm, thesis_polynomial(T, c, v, t0, s_f, 2.0), atol=2e-3)


def test_circle_centres_and_radii_tables_4_3_4_4():
    c2 = CircularPath([0, 1, 0], [4, -5, 4], [6, -6, 4])
    np.testing.assert_allclose(c2.center, [4, -6, 4], atol=1e-12)
    assert c2.radius == pytest.approx(2.0, rel=1e-12)
    c3 = CircularPath([0.5774] * 3, [3, 3, 2], [3, 5, 6])
    np.testing.assert_allclose(c3.center, [5, 5, 4], atol=1e-12)
    sig4(c3.radius, 2.8284)


@pytest.mark.parametrize("name", list(CASES))
def test_end_point_speed_bound_and_finite_differences(name):
    traj = CASES[name][0]()
    np.testing.assert_allclose(traj.position(traj.duration), traj.path.end, atol=1e-12)
    np.testing.assert_allclose(traj.position(0.0), traj.path.start, atol=1e-15)
    speed = np.linalg.norm(traj.velocity(T), axis=-1)
    assert speed.max() <= traj.profile.cruise_speed * (1 + 1e-12)
    h = 1e-6
    t = np.linspace(0.01, 1.99, 397)
    fd_vel = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
    np.testing.assert_allclose(traj.velocity(t), fd_vel, atol=1e-8)
    t_c, t_f = traj.profile.t_c, traj.duration
    smooth = (np.abs(t - t_c) > 1e-3) & (np.abs(t - (t_f - t_c)) > 1e-3)
    fd_acc = (traj.velocity(t + h) - traj.velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(traj.acceleration(t[smooth]), fd_acc[smooth], atol=1e-6)


def test_circle_tangent_and_curvature_are_consistent():
    path = CircularPath([0.5774] * 3, [3, 3, 2], [3, 5, 6], sweep=4.0)
    s = np.linspace(0, path.length, 50)
    np.testing.assert_allclose(np.linalg.norm(path.tangent(s), axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(path.point(s) - path.center, axis=-1), path.radius, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(path.curvature_vector(s), axis=-1), 1 / path.radius, atol=1e-12)
    assert np.abs(np.einsum("ij,j->i", path.point(s) - path.center, path.axis)).max() < 1e-12


def test_2d_circle_direction_and_center():
    ccw = CircularPath(+1, [0.0, 0.0], [0.02, 0.0], sweep=np.pi / 2)
    np.testing.assert_allclose(ccw.end, [0.0, 0.02], atol=1e-15)
    cw = CircularPath(-1, [0.0, 0.0], [0.02, 0.0], sweep=np.pi / 2)
    np.testing.assert_allclose(cw.end, [0.0, -0.02], atol=1e-15)
    assert ccw.center.shape == (2,) and ccw.length == pytest.approx(0.01 * np.pi)


def test_eq_4_7_bounds_name_the_violation():
    with pytest.raises(ValueError, match="lower bound"):
        TrapezoidalProfile(length=1.0, duration=2.0, cruise_speed=0.5)
    with pytest.raises(ValueError, match="upper bound"):
        TrapezoidalProfile(length=1.0, duration=2.0, cruise_speed=1.01)
    tri = TrapezoidalProfile(length=1.0, duration=2.0, cruise_speed=1.0)  # triangular limit
    assert tri.t_c == pytest.approx(1.0)
    assert tri.s(2.0) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "build, field",
    [
        (lambda: LinearPath([1, 2, 3], [1, 2, 3]), "p_end"),
        (lambda: LinearPath([0, 0], [np.nan, 1]), "p_end"),
        (lambda: LinearPath([0, 0], [1, 1, 1]), "p_end"),
        (lambda: CircularPath([0, 0, 1], [0, 0, 0], [0, 0, 5]), "p_start"),
        (lambda: CircularPath([0, 0, 2], [0, 0, 0], [1, 0, 0]), "axis"),
        (lambda: CircularPath([0, 0, 0], [0, 0, 0], [1, 0, 0]), "axis"),
        (lambda: CircularPath(0.5, [0, 0], [1, 0]), "axis"),
        (lambda: CircularPath([0, 0, 1], [0, 0, 0], [1, 0, 0], sweep=0.0), "sweep"),
        (lambda: TrapezoidalProfile(1.0, -2.0, 1.0), "duration"),
        (lambda: TrapezoidalProfile(0.0, 2.0, 1.0), "length"),
        (lambda: TrapezoidalProfile(np.nan, 2.0, 1.0), "length"),
        (lambda: TrapezoidalProfile(1.0, 2.0, np.inf), "cruise_speed"),
        (lambda: Toolpath([0, 0]).line_to([0.1, 0], feed=-1.0), "feed"),
        (lambda: Toolpath([0, 0], accel=0.0), "accel"),
    ],
)
def test_degenerate_input_names_the_field(build, field):
    with pytest.raises(ValueError, match=field):
        build()


def test_nan_time_and_out_of_range_arc_length_raise():
    traj = CASES["table_4_1_line_2d"][0]()
    with pytest.raises(ValueError, match="t must not contain NaN"):
        traj.position([0.1, np.nan])
    with pytest.raises(ValueError, match="s must lie in"):
        traj.path.point(1.0)


def test_toolpath_chains_segments_end_to_end():
    tp = (
        Toolpath(start=(0.0, 0.0), accel=2.0)
        .line_to((0.05, 0.0), feed=0.01)
        .arc(center=(0.05, 0.01), sweep=np.pi, feed=0.005, axis=+1)
        .rapid_to((0.0, 0.02))
        .line_to((0.0, 0.0), feed=0.02)
    )
    assert len(tp.segments) == 4 and [s.kind for s in tp.segments] == ["cut", "cut", "rapid", "cut"]
    np.testing.assert_allclose(tp.segments[1].trajectory.path.end, [0.05, 0.02], atol=1e-15)
    np.testing.assert_allclose(tp.position(tp.duration), [0.0, 0.0], atol=1e-15)
    bounds = np.array([s.t_end for s in tp.segments[:-1]])
    for eps in (1e-9, -1e-9):  # continuous across joins
        np.testing.assert_allclose(tp.position(bounds + eps), tp.position(bounds), atol=1e-10)
    samples = tp.sample(rate=1000.0)
    speed = np.linalg.norm(samples.velocity, axis=-1)
    assert np.all(speed <= samples.feed * (1 + 1e-12))
    assert samples.cutting.sum() < samples.t.size and samples.cutting.any()
    h = 1e-7
    t = samples.t[1:-1:37]
    fd = (tp.position(t + h) - tp.position(t - h)) / (2 * h)
    np.testing.assert_allclose(tp.velocity(t), fd, atol=1e-6)
    # time of a segment: L/v + v/a (from_accel)
    first = tp.segments[0]
    assert first.trajectory.duration == pytest.approx(0.05 / 0.01 + 0.01 / 2.0)


def test_short_move_becomes_triangular():
    prof = TrapezoidalProfile.from_accel(length=1e-4, cruise_speed=0.5, accel=2.0)
    assert prof.cruise_speed == pytest.approx(np.sqrt(1e-4 * 2.0))
    assert prof.t_c == pytest.approx(prof.duration / 2)


@settings(max_examples=60, deadline=None)
@given(
    length=st.floats(1e-4, 10.0),
    duration=st.floats(1e-2, 100.0),
    factor=st.floats(1.0 + 1e-6, 2.0),
)
def test_property_profile(length, duration, factor):
    prof = TrapezoidalProfile(length, duration, factor * length / duration)
    t = np.linspace(0.0, duration, 257)
    s, sdot = prof.s(t), prof.sdot(t)
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(sdot))
    assert s[0] == 0.0 and s[-1] == pytest.approx(length, rel=1e-9)
    assert np.all(np.diff(s) >= -1e-12 * length)
    assert sdot.max() <= prof.cruise_speed * (1 + 1e-12)
    assert 0 < prof.t_c <= duration / 2 * (1 + 1e-12)


vec3 = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).map(np.array)


@settings(max_examples=60, deadline=None)
@given(axis=vec3, d=vec3, p=vec3, sweep=st.floats(0.1, 2 * np.pi), factor=st.floats(1.01, 2.0))
def test_property_circle(axis, d, p, sweep, factor):
    norm = np.linalg.norm(axis)
    delta = p - d
    if norm < 1e-3:
        return
    axis = axis / norm
    radial = np.linalg.norm(delta - (delta @ axis) * axis)
    if radial < 1e-10:
        with pytest.raises(ValueError, match="p_start"):
            CircularPath(axis, d, p, sweep)
        return
    if radial < 1e-4:  # valid but ill-conditioned for the absolute tolerances below
        return
    path = CircularPath(axis, d, p, sweep)
    traj = Trajectory.plan(path, duration=1.0, cruise_speed=factor * path.length)
    t = np.linspace(0, 1.0, 101)
    pos = traj.position(t)
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(traj.acceleration(t)))
    np.testing.assert_allclose(pos[0], p, atol=1e-12)
    np.testing.assert_allclose(pos[-1], path.end, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(pos - path.center, axis=-1), path.radius, rtol=1e-9)
    assert np.linalg.norm(traj.velocity(t), axis=-1).max() <= traj.profile.cruise_speed * (1 + 1e-9)


@settings(max_examples=60, deadline=None)
@given(a=vec3, b=vec3, factor=st.floats(1.01, 2.0))
def test_property_line(a, b, factor):
    if np.linalg.norm(a - b) < 1e-6:
        return
    traj = Trajectory.plan(LinearPath(a, b), duration=1.0, cruise_speed=factor * np.linalg.norm(b - a))
    t = np.linspace(0, 1.0, 101)
    pos = traj.position(t)
    assert np.all(np.isfinite(pos))
    np.testing.assert_allclose(pos[-1], b, atol=1e-12)
    # every point lies on the segment
    u = (pos - a) @ (b - a) / np.dot(b - a, b - a)
    np.testing.assert_allclose(a + u[:, None] * (b - a), pos, atol=1e-12)
    assert u.min() >= -1e-12 and u.max() <= 1 + 1e-12
