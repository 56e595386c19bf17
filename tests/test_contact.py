"""Contact geometry: engagement arcs, axial depth, removed volume, air cuts (issue: contact)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc_gym.process.contact import (
    EndMill,
    MomentTables,
    ZMap,
    cut_arc,
    cut_line,
    edge_cloud,
    engage_points,
    engagement_moments,
    engagement_profile,
    runout_chip_load,
)

MM = 1e-3
RES = 0.1 * MM
TOOL = EndMill(20 * MM, 4, 38 * MM, np.deg2rad(30.0))
TOP = 20 * MM


def stock(n=1):
    return ZMap.block(100 * MM, 60 * MM, TOP, RES, n_machines=n)


def profile_at(zmap, center, tip_z, feed=(1.0, 0.0)):
    return engagement_profile(zmap, TOOL, np.atleast_2d(center), [tip_z], [feed])


def test_slot_gives_full_immersion_and_depth():
    prof = profile_at(stock(), (50 * MM, 30 * MM), TOP - 3 * MM)
    assert prof.contact[0, 0]
    assert prof.entry[0, 0] == 0.0 and prof.exit[0, 0] == pytest.approx(np.pi)
    assert prof.axial_depth[0, 0] == pytest.approx(3 * MM, abs=1e-12)


@pytest.mark.parametrize("a_e", [1 * MM, 2.5 * MM, 5 * MM, 10 * MM, 15 * MM])
def test_side_cut_exit_angle_up_milling(a_e):
    """Material on the e_n side (+y for feed +x) reaching a_e into the cutter: up-milling,
    phi_st = 0, phi_ex = arccos(1 - 2 a_e / D) (Altintas 2012, sec. 2.3)."""
    R = TOOL.radius
    center = (50 * MM, -R + a_e)  # stock occupies y >= 0
    prof = profile_at(stock(), center, TOP - 2 * MM)
    expected = np.arccos(1 - 2 * a_e / TOOL.diameter)
    tol = RES / (R * max(np.sin(expected), 0.05)) + np.pi / (prof.angles.size - 1)
    assert prof.entry[0, 0] == 0.0
    assert prof.exit[0, 0] == pytest.approx(expected, abs=tol)


def test_side_cut_down_milling_enters_late():
    R, a_e = TOOL.radius, 4 * MM
    center = (50 * MM, 60 * MM + R - a_e)  # stock y <= 60 mm lies on the -e_n side
    prof = profile_at(stock(), center, TOP - 2 * MM)
    expected = np.pi - np.arccos(1 - 2 * a_e / TOOL.diameter)
    assert prof.entry[0, 0] == pytest.approx(expected, abs=RES / (R * np.sin(expected)) + 0.01)
    assert prof.exit[0, 0] == pytest.approx(np.pi)


def test_removed_volume_equals_swept_volume_line_and_arc():
    zmap = stock()
    a_p, R = 3 * MM, TOOL.radius
    before = zmap.volume()[0]
    removed = cut_line(zmap, TOOL, (20 * MM, 30 * MM), (80 * MM, 30 * MM), TOP - a_p)[0]
    swept = (60 * MM * TOOL.diameter + np.pi * R**2) * a_p  # stadium x depth
    assert removed == pytest.approx(swept, rel=0.02)
    assert before - zmap.volume()[0] == pytest.approx(removed, rel=1e-12)
    # an arc of radius 25 mm, quarter turn, in fresh stock
    zmap = ZMap.block(120 * MM, 120 * MM, TOP, RES)
    rho, sweep = 25 * MM, np.pi / 2
    removed = cut_arc(zmap, TOOL, (60 * MM, 60 * MM), rho, 0.0, sweep, TOP - a_p)[0]
    swept = (sweep * rho * TOOL.diameter + np.pi * R**2) * a_p  # annular sector + two half disks
    assert removed == pytest.approx(swept, rel=0.02)


def test_ramp_cut_leaves_the_lowest_tip_height():
    zmap = stock()
    cut_line(zmap, TOOL, (20 * MM, 30 * MM), (80 * MM, 30 * MM), TOP, TOP - 6 * MM)
    x, _ = zmap.cell_centers()
    i_mid = np.searchsorted(x, 50 * MM)
    j = zmap.shape[1] // 2
    # at x = 50 mm the tip passes at TOP - 3 mm, and the cutter's leading disk reaches it
    # later at lower heights: the cell is cut to the lowest tip height whose disk covers it
    expected = TOP - 6 * MM * (x[i_mid] + TOOL.radius - 20 * MM) / (60 * MM)
    assert zmap.heights[0, i_mid, j] == pytest.approx(expected, abs=6 * MM * RES / (60 * MM) + 1e-12)


def test_second_pass_cuts_air_and_air_gives_no_contact():
    zmap = stock()
    cut_line(zmap, TOOL, (20 * MM, 30 * MM), (80 * MM, 30 * MM), TOP - 3 * MM)
    prof = profile_at(zmap, (50 * MM, 30 * MM), TOP - 3 * MM)
    assert not prof.contact.any() and prof.axial_depth[0, 0] == 0.0
    above = profile_at(stock(), (50 * MM, 30 * MM), TOP + 1 * MM)
    assert not above.contact.any()
    outside = profile_at(stock(), (300 * MM, 300 * MM), 0.0)
    assert not outside.contact.any()
    cloud = edge_cloud(TOOL, 5 * MM)
    eng = engage_points(prof, cloud, [0.1 * MM], [0.3])
    assert not eng.contact.any() and eng.chip_area[0, 0] == 0.0


def test_no_feed_means_no_chip():
    prof = profile_at(stock(), (50 * MM, 30 * MM), TOP - 3 * MM, feed=(0.0, 0.0))
    assert not prof.contact.any()
    prof = profile_at(stock(), (50 * MM, 30 * MM), TOP - 3 * MM)
    eng = engage_points(prof, edge_cloud(TOOL, 5 * MM), [0.0], [0.3])
    assert not eng.engaged.any()


def test_point_engagement_in_a_slot():
    """Straight 4-flute cutter, slot 3 mm deep, 10 slices over 5 mm: at theta = pi/4 the
    flutes sit at 45, 135, 225, 315 deg: two on the leading half, 6 slices of each below 3 mm."""
    tool = EndMill(20 * MM, 4, 38 * MM)
    prof = engagement_profile(stock(), tool, [(50 * MM, 30 * MM)], [TOP - 3 * MM], [(1.0, 0.0)])
    cloud = edge_cloud(tool, 5 * MM, slices=10)
    f_z = 0.1 * MM
    eng = engage_points(prof, cloud, [f_z], [np.pi / 4])
    assert eng.engaged.sum() == 2 * 6
    np.testing.assert_allclose(eng.chip_area[0, 0], 2 * 6 * 0.5 * MM * f_z * np.sin(np.pi / 4), rtol=1e-6)
    assert eng.h.max() == pytest.approx(f_z * np.sin(np.pi / 4), rel=1e-6)


def test_helix_lag_offsets_the_slices():
    cloud = edge_cloud(TOOL, 5 * MM, slices=5)
    z = cloud.z[:5]
    lag = z * np.tan(TOOL.helix_angle) / TOOL.radius
    np.testing.assert_allclose(cloud.angle_offset[:5], -lag)
    np.testing.assert_allclose(cloud.angle_offset[5:10], np.pi / 2 - lag)
    assert cloud.dz == pytest.approx(1 * MM)


def test_batch_of_machines_equals_separate_machines():
    zmaps = stock(3)
    for n, depth in enumerate((1 * MM, 2 * MM, 3 * MM)):
        zmaps.heights[n, :, : zmaps.shape[1] // 2] -= depth  # different stock per machine
    centers = np.tile([50 * MM, 30 * MM], (3, 4, 1)) + np.linspace(0, 3 * MM, 4)[None, :, None] * [1, 0]
    tips = np.full((3, 4), TOP - 4 * MM)
    feeds = np.tile([1.0, 0.0], (3, 4, 1))
    batch = engagement_profile(zmaps, TOOL, centers, tips, feeds)
    cloud = edge_cloud(TOOL, 5 * MM)
    angles = np.linspace(0, 2, 4)
    eng = engage_points(batch, cloud, np.full((3, 4), 0.1 * MM), np.tile(angles, (3, 1)))
    for n in range(3):
        single = ZMap(zmaps.heights[n].copy(), zmaps.x0, zmaps.y0, zmaps.resolution)
        prof = engagement_profile(single, TOOL, centers[n], tips[n], feeds[n])
        np.testing.assert_array_equal(prof.depth[0], batch.depth[n])
        one = engage_points(prof, cloud, np.full(4, 0.1 * MM), angles)
        np.testing.assert_array_equal(one.moments[:, 0], eng.moments[:, n])


@pytest.mark.parametrize(
    "build, field",
    [
        (lambda: EndMill(20 * MM, 0, 30 * MM), "flutes"),
        (lambda: EndMill(-1.0, 4, 30 * MM), "diameter"),
        (lambda: EndMill(20 * MM, 4, 30 * MM, helix_angle=2.0), "helix_angle"),
        (lambda: edge_cloud(TOOL, 50 * MM), "axial_extent"),
        (lambda: ZMap.block(0.1, 0.1, 0.02, resolution=0.0), "resolution"),
        (lambda: ZMap(np.full((4, 4), np.nan), 0, 0, 1e-3), "heights"),
        (lambda: engagement_profile(stock(), TOOL, [(np.nan, 0.0)], [0.0], [(1.0, 0.0)]), "center"),
        (lambda: engagement_profile(stock(), TOOL, [(0.0, 0.0, 0.0)], [0.0], [(1.0, 0.0)]), "center"),
    ],
)
def test_bad_input_names_the_field(build, field):
    with pytest.raises(ValueError, match=field):
        build()


@settings(max_examples=40, deadline=None)
@given(
    y=st.floats(-15 * MM, 75 * MM),
    depth=st.floats(0.1 * MM, 8 * MM),
    theta=st.floats(0, 100),
    f_z=st.floats(0.0, 0.3 * MM),
    angle=st.floats(0, 2 * np.pi),
)
def test_property_engagement_is_bounded(y, depth, theta, f_z, angle):
    prof = engagement_profile(stock(), TOOL, [(50 * MM, y)], [TOP - depth], [(np.cos(angle), np.sin(angle))])
    assert 0.0 <= prof.entry[0, 0] <= prof.exit[0, 0] <= np.pi
    assert 0.0 <= prof.axial_depth[0, 0] <= depth + 1e-12
    eng = engage_points(prof, edge_cloud(TOOL, 8 * MM), [f_z], [theta])
    assert np.all(np.isfinite(eng.moments))
    assert 0.0 <= eng.chip_area[0, 0] <= TOOL.flutes * f_z * 8 * MM * (1 + 1e-6)
    if not prof.contact[0, 0]:
        assert not eng.contact[0, 0]


def test_zmap_posed_by_the_workpiece_chain():
    """The stock's frame is the workpiece chain's end frame (eq. 3.12): base-frame points map
    back into it, and a tool centre expressed in the base frame lands on the right cell."""
    from cnc_gym.machine.kinematics import workpiece_chain

    chain = workpiece_chain(0.10, 0.05, 0.05)
    pose = chain.fkine([0.02, 0.3, -0.4])
    zmap = ZMap.block(100 * MM, 60 * MM, TOP, RES, pose=pose)
    local = np.array([[50 * MM, 30 * MM, TOP - 3 * MM], [10 * MM, 5 * MM, 0.0]])
    base = local @ pose[:3, :3].T + pose[:3, 3]
    np.testing.assert_allclose(zmap.to_local(base), local, atol=1e-15)
    xy = zmap.to_local(base)[:, :2]
    assert zmap.height_at(xy[:, 0][None], xy[:, 1][None])[0, 0] == TOP


# --------------------------------------------------------------------------- flutes that differ

COUNTS = 4096  # contact.TABLE_COUNTS_PER_REV


def _flute_case(n=2, samples=6000, seed=1):
    """Two machines, a slot and a side cut (a_e = 6 mm), helical tool, angles on the table
    grid; position 2 recurs too rarely for a table (point by point), the others recur."""
    zmap = stock(n)
    zmap.heights[1, :, : zmap.shape[1] // 2 + 10] = 0.0  # machine 1: material only on one side
    centers = np.array([[50 * MM, 30 * MM], [50.05 * MM, 30 * MM], [50.1 * MM, 30.2 * MM]])
    prof = engagement_profile(zmap, TOOL, np.broadcast_to(centers, (n, 3, 2)), np.full((n, 3), TOP - 4 * MM),
                              np.tile([1.0, 0.0], (n, 3, 1)))
    cloud = edge_cloud(TOOL, 5 * MM, slices=10)
    rng = np.random.default_rng(seed)
    theta = rng.integers(0, 20 * COUNTS, (n, samples)) * (2 * np.pi / COUNTS)
    position = np.where(np.arange(samples) % 2 == 0, 0, 1)[None].repeat(n, 0)
    position[:, :300] = 2
    f_z = np.full((n, samples), 0.08 * MM)
    f_z[:, 100:400] = 0.01 * MM  # below the runout's largest negative chip load: clipped
    f_z[:, :20] = 0.0
    chip = runout_chip_load([15e-6, 40e-6], [0.4, 2.0], 4)
    wear = np.array([[50e-6, 0, 0, 0], [0, 20e-6, 0, 80e-6]])
    return prof, cloud, f_z, theta, position, chip, wear


def _hand_flute_terms(prof, cloud, f_z, theta, position, chip, wear):
    """Reference: every edge point by engage_points, grouped by flute, h_j clipped by hand."""
    eng = engage_points(prof, cloud, f_z, theta, position)
    n, s = f_z.shape
    phi = eng.phi.reshape(n, s, cloud.flutes, cloud.slices).astype(float)
    on = eng.engaged.reshape(phi.shape)
    sin, cos = np.where(on, np.sin(phi), 0.0), np.where(on, np.cos(phi), 0.0)
    load = np.maximum(chip[:, None, :], -f_z[..., None])  # h_j = max(f_z + dc_j, 0) sin(phi)
    per = lambda q, w: (q.sum(-1) * w).sum(-1)  # noqa: E731
    return np.stack([per(sin, load), per(sin * cos, load), per(sin * sin, load),
                     per(on.astype(float), wear[:, None]), per(sin, wear[:, None]), per(cos, wear[:, None])])


@pytest.mark.slow
def test_zero_flute_terms_change_nothing():
    """flute_chip = flute_wear = 0 (or None) gives today's moments bit for bit and no terms."""
    prof, cloud, f_z, theta, position, chip, wear = _flute_case()
    plain = engagement_moments(prof, cloud, f_z, theta, position)
    zero = engagement_moments(prof, cloud, f_z, theta, position, flute_chip=np.zeros((2, 4)), flute_wear=np.zeros(4))
    assert plain.flute_terms is None and zero.flute_terms is None
    np.testing.assert_array_equal(zero.moments, plain.moments)
    # with flute terms the moments of identical flutes stay the same numbers too
    both = engagement_moments(prof, cloud, f_z, theta, position, flute_chip=chip, flute_wear=wear)
    np.testing.assert_array_equal(both.moments, plain.moments)
    assert both.flute_terms.shape == (6, 2, theta.shape[1])


def test_flute_terms_table_and_points_agree_with_a_hand_sum():
    """The tabulated flute terms (flute j read from the per-flute table one tooth period on,
    per-machine weighted tables, clipped chip loads) equal the point-by-point ones and a sum
    over engage_points' points grouped by flute, on the same (table-grid) spindle angles."""
    prof, cloud, f_z, theta, position, chip, wear = _flute_case()
    table = engagement_moments(prof, cloud, f_z, theta, position, flute_chip=chip, flute_wear=wear)
    points = engagement_moments(prof, cloud, f_z, theta, position, counts_per_rev=2**40, flute_chip=chip,
                                flute_wear=wear)  # tables never pay off: every sample point by point
    hand = _hand_flute_terms(prof, cloud, f_z, theta, position, chip, wear)
    scale = np.abs(hand).max(axis=(1, 2))[:, None, None]
    assert np.all(scale > 0)
    # float32 edge points: the two paths round phi differently (~1e-7 rad)
    np.testing.assert_allclose(points.flute_terms, hand, rtol=0, atol=1e-6 * scale.max())
    np.testing.assert_allclose(table.flute_terms / scale, hand / scale, rtol=0, atol=2e-6)
    np.testing.assert_allclose(table.flute_terms[3], hand[3], rtol=1e-12, atol=0)  # engaged-point counts: exact
    clipped = slice(100, 400)  # f_z = 10 um < 40 um * sqrt(2): some flutes of machine 1 take no chip
    assert np.any(np.abs(np.maximum(chip[1], -0.01 * MM) - chip[1]) > 0)
    np.testing.assert_allclose(table.flute_terms[:, :, clipped], hand[:, :, clipped], rtol=0, atol=2e-6 * scale.max())
    np.testing.assert_array_equal(table.flute_terms[:, :, :20], 0.0)  # no feed, no chip


def test_flute_tables_are_cached_per_profile_and_batch_independent():
    prof, cloud, f_z, theta, position, chip, wear = _flute_case()
    cache = MomentTables(2)
    batch = engagement_moments(prof, cloud, f_z, theta, position, cache=cache, flute_chip=chip, flute_wear=wear)
    assert len(cache.tables) >= 2  # one table per recurring profile (slot, side cut)
    assert sorted(cache.tables.values()) == list(range(len(cache.tables)))
    assert cache.table_store.shape == (len(cache.tables), COUNTS // 4, 4, 5)  # counts x flutes x moments
    # each flute's table: engaged points (count 0) lie between 0 and the flute's slices
    assert np.all(cache.table_store[..., 0] >= 0) and np.all(cache.table_store[..., 0] <= cloud.slices)
    assert cache.table_store[..., 0].max() > 0
    again = engagement_moments(prof, cloud, f_z, theta, position, cache=cache, flute_chip=chip, flute_wear=wear)
    np.testing.assert_array_equal(again.flute_terms, batch.flute_terms)
    from cnc_gym.process.contact import EngagementProfile

    for k in range(2):  # a machine alone gives what it gives in the batch
        one = EngagementProfile(prof.angles, prof.depth[k : k + 1], tuple(f[k : k + 1] for f in prof.feed_frame),
                                prof.entry[k : k + 1], prof.exit[k : k + 1], prof.axial_depth[k : k + 1],
                                prof.contact[k : k + 1])
        alone = engagement_moments(one, cloud, f_z[k : k + 1], theta[k : k + 1], position[k : k + 1],
                                   flute_chip=chip[k], flute_wear=wear[k])
        np.testing.assert_array_equal(alone.flute_terms[:, 0], batch.flute_terms[:, k])


def test_runout_chip_load_follows_the_flute_order():
    """e = 10 um towards flute 0 (lambda = 0), 4 flutes: r_j - R = e (1, 0, -1, 0). Flute
    j + 1 leads flute j by a tooth period (edge_cloud's offsets), so dc_j = r_j - r_(j+1)."""
    e = 10e-6
    np.testing.assert_allclose(runout_chip_load(e, 0.0, 4)[0], e * np.array([1.0, 1.0, -1.0, -1.0]), atol=1e-21)
    cloud = edge_cloud(EndMill(20 * MM, 4, 38 * MM), 5 * MM, slices=1)
    theta = 0.3  # flute j at theta sits where flute j + 1 sat a tooth period earlier
    np.testing.assert_allclose(theta + cloud.angle_offset[:3], theta - np.pi / 2 + cloud.angle_offset[1:])
    loads = runout_chip_load([5e-6, 20e-6], [0.0, 1.3], 3)
    assert loads.shape == (2, 3)
    np.testing.assert_allclose(loads.sum(axis=1), 0.0, atol=1e-20)
    assert np.abs(loads[1]).max() <= 2 * 20e-6 * np.sin(np.pi / 3) + 1e-18


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"flute_chip": np.zeros((2, 3))}, "flute_chip"),
        ({"flute_chip": np.full((2, 4), np.nan)}, "flute_chip"),
        ({"flute_wear": -np.ones(4) * 1e-6}, "flute_wear"),
        ({"flute_wear": np.zeros((3, 4))}, "flute_wear"),
        ({"flute_wear": "chipped"}, "flute_wear"),
    ],
)
def test_bad_flute_arguments_name_the_field(kwargs, field):
    prof, cloud, f_z, theta, position, _, _ = _flute_case(samples=400)
    with pytest.raises(ValueError, match=field):
        engagement_moments(prof, cloud, f_z, theta, position, **kwargs)
    with pytest.raises(ValueError, match="offset"):
        runout_chip_load(-1e-6, 0.0, 4)


@pytest.mark.slow
def test_flute_terms_with_a_cached_profile_this_call_does_not_sample():
    """A profile tabled from an earlier call, present among the positions but not sampled now."""
    prof, cloud, f_z, theta, position, chip, wear = _flute_case()
    cache = MomentTables(2)
    engagement_moments(prof, cloud, f_z, theta, position, cache=cache, flute_chip=chip, flute_wear=wear)
    rare = np.full((2, 50), 2)  # only the rare position: no table read at all
    got = engagement_moments(prof, cloud, f_z[:, :50], theta[:, :50], rare, cache=cache, flute_chip=chip,
                             flute_wear=wear)
    hand = _hand_flute_terms(prof, cloud, f_z[:, :50], theta[:, :50], rare, chip, wear)
    np.testing.assert_allclose(got.flute_terms, hand, rtol=0, atol=1e-6 * np.abs(hand).max())


def test_combined_flute_tables_are_the_per_sample_sums_bit_for_bit(monkeypatch):
    """A table combined once with a machine's flute weights (contact.lookup._combined_tables, for
    profiles that serve many samples) gives the per-sample sums exactly, clipped samples
    (f_z below a flute's negative chip load) included: they still read per sample."""
    import cnc_gym.process.contact.lookup as contact

    prof, cloud, f_z, theta, position, chip, wear = _flute_case()
    built = []
    combine = contact._combine
    monkeypatch.setattr(contact, "_combine", lambda *a: (built.append(a[0].shape), combine(*a))[1])
    combined = engagement_moments(prof, cloud, f_z, theta, position, flute_chip=chip, flute_wear=wear)
    assert built, "no table was combined: the test would compare the per-sample path with itself"
    monkeypatch.setattr(contact, "COMBINE_SHARE", np.inf)  # never combine
    built.clear()
    per_sample = engagement_moments(prof, cloud, f_z, theta, position, flute_chip=chip, flute_wear=wear)
    assert not built
    np.testing.assert_array_equal(combined.moments, per_sample.moments)
    np.testing.assert_array_equal(combined.flute_terms, per_sample.flute_terms)
