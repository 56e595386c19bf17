"""Cutting forces: Merchant against a textbook example, Kienzle/Kronenberg, mechanistic milling
forces against the closed-form mean torque, magnitudes, beta (issue: cutting forces)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cnc_gym.process.contact import (
    EndMill,
    ZMap,
    edge_cloud,
    engage_points,
    engagement_moments,
    engagement_profile,
    runout_chip_load,
)
from cnc_gym.process.cutting import (
    EdgeCoefficients,
    friction_angle_from_shear_angle,
    kienzle_specific_force,
    kronenberg_specific_force,
    mean_slot_torque,
    mechanistic_forces,
    merchant_orthogonal,
    normal_force,
    physical_beta,
    resistive_torque,
    thesis_beta,
)
from cnc_gym.process.materials import MATERIALS, Material, get_material, get_tool, linearise_kienzle, steel

MM = 1e-3
MPA = 1e6


def test_merchant_groover_example_21_1_21_2():
    """M. P. Groover, *Fundamentals of Modern Manufacturing*, 4th ed. (Wiley, 2010), Examples
    21.1-21.2: orthogonal cut, t0 = 0.50 mm, w = 3.0 mm, rake 10 deg, measured F_c = 1559 N,
    F_t = 1271 N; the book derives shear angle 25.4 deg, shear strength S = 247 MPa, and
    (from the forces) friction coefficient mu = 1.16 (friction angle 49.2 deg). Merchant's
    equation with those S and mu must give back the measured forces and shear angle."""
    res = merchant_orthogonal(247 * MPA, np.deg2rad(10.0), 1.158, 0.50 * MM, 3.0 * MM)
    assert np.rad2deg(res.shear_angle) == pytest.approx(25.4, abs=0.1)
    assert np.rad2deg(res.friction_angle) == pytest.approx(49.2, abs=0.1)
    assert res.cutting_force == pytest.approx(1559.0, rel=0.01)
    assert res.thrust_force == pytest.approx(1271.0, rel=0.01)
    assert res.shear_force == pytest.approx(863.0, rel=0.01)  # F_s = S A_s, A_s = 3.497 mm^2
    # chip ratio r = t0/tc = 0.5/1.125 = 0.444 in the example
    assert res.chip_ratio == pytest.approx(0.444, abs=0.005)


@settings(max_examples=50, deadline=None)
@given(
    tau=st.floats(50 * MPA, 1500 * MPA),
    rake=st.floats(-0.3, 0.4),
    mu=st.floats(0.05, 1.5),
    t0=st.floats(0.01 * MM, 1 * MM),
    b=st.floats(0.1 * MM, 10 * MM),
)
def test_property_merchant_circle_identities(tau, rake, mu, t0, b):
    r = merchant_orthogonal(tau, rake, mu, t0, b)
    assert np.hypot(r.cutting_force, r.thrust_force) == pytest.approx(r.resultant, rel=1e-9)
    assert np.hypot(r.shear_force, r.shear_normal_force) == pytest.approx(r.resultant, rel=1e-9)
    assert r.friction_force / r.rake_normal_force == pytest.approx(mu, rel=1e-9)
    assert 2 * r.shear_angle + r.friction_angle - rake == pytest.approx(np.pi / 2)  # eq. 5.23
    assert r.cutting_force > 0 and r.shear_force > 0
    # the force scales with the chip section
    assert merchant_orthogonal(tau, rake, mu, 2 * t0, b).cutting_force == pytest.approx(2 * r.cutting_force)


def test_merchant_rejects_bad_input():
    with pytest.raises(ValueError, match="shear_strength"):
        merchant_orthogonal(-1.0, 0.1, 0.5, 1e-4, 1e-3)
    with pytest.raises(ValueError, match="uncut_chip_thickness"):
        merchant_orthogonal(1e8, 0.1, 0.5, np.nan, 1e-3)


def test_kienzle_definition_and_linearisation():
    c45 = get_material("C45")  # ISCAR group 2: 1500 N/mm^2, m_c 0.22
    assert kienzle_specific_force(1 * MM, c45) == pytest.approx(1500 * MPA)
    assert kienzle_specific_force(0.1 * MM, c45) == pytest.approx(1500 * MPA * 10**0.22)
    k_tc, k_te = linearise_kienzle(c45.kc11, c45.mc)
    h = np.linspace(0.02 * MM, 0.2 * MM, 10)
    kienzle = c45.kc11 * (h / MM) ** (-c45.mc) * h
    np.testing.assert_allclose(k_tc * h + k_te, kienzle, rtol=0.11)  # relative fit: <= 10.6 % off
    assert 1500 * MPA < k_tc < 2500 * MPA and 20e3 < k_te < 80e3  # N/m


def test_kronenberg_exponent_is_the_chip_size_exponent():
    c45 = get_material("C45")
    ks1 = kronenberg_specific_force(1.0, c45, 30.0)
    ks4 = kronenberg_specific_force(4.0, c45, 30.0)
    assert ks4 / ks1 == pytest.approx(4.0 ** (-c45.mc))  # not 4^(-1/0.18)
    # eq. 5.27 at R_m = 650 N/mm^2, beta = 30 deg
    assert ks1 == pytest.approx(2.4 * 650**0.454 * 30**0.666)


# --------------------------------------------------------------------------- milling forces

def _revolution_mean(tool, coeffs, depth, f_z, stock_y=None, vb=0.0, samples=2880, slices=40):
    zmap = ZMap.block(0.1, 0.06, 0.02, 0.05 * MM)
    if stock_y is not None:  # partial immersion: keep material only at y >= stock_y
        y = zmap.cell_centers()[1]
        zmap.heights[:, :, y < stock_y] = 0.0
    prof = engagement_profile(zmap, tool, [(0.05, 0.03)], [0.02 - depth], [(1.0, 0.0)], n_angles=4001)
    cloud = edge_cloud(tool, depth * 1.0, slices=slices)
    theta = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    eng = engage_points(prof, cloud, np.full(samples, f_z), theta, position=np.zeros(samples, int))
    forces = mechanistic_forces(eng, coeffs, vb, tool.radius)
    return forces, prof


@pytest.mark.parametrize("helix_deg", [0.0, 30.0])
@pytest.mark.parametrize("a_e", [None, 5 * MM])
def test_mean_torque_equals_closed_form(helix_deg, a_e):
    tool = EndMill(20 * MM, 4, 38 * MM, np.deg2rad(helix_deg))
    coeffs = EdgeCoefficients.for_material(get_material("C45"))
    stock_y = None if a_e is None else 0.03 + tool.radius - a_e
    forces, prof = _revolution_mean(tool, coeffs, 4 * MM, 0.08 * MM, stock_y)
    exit_angle = np.pi if a_e is None else np.arccos(1 - 2 * a_e / tool.diameter)
    expected = mean_slot_torque(coeffs, 4, 4 * MM, 0.08 * MM, tool.radius, entry=0.0, exit=exit_angle)
    assert forces.torque.mean() == pytest.approx(expected, rel=0.01)
    # full slot, straight or helical: mean F_y (normal to feed) = N a (K_tc c / 4 + K_te / pi)
    if a_e is None:
        n, a, c = 4, 4 * MM, 0.08 * MM
        assert forces.fy.mean() == pytest.approx(n * a * (coeffs.K_tc * c / 4 + coeffs.K_te / np.pi), rel=0.01)
        assert forces.fx.mean() == pytest.approx(-n * a * (coeffs.K_rc * c / 4 + coeffs.K_re / np.pi), rel=0.01)


def test_torque_magnitude_of_a_20mm_carbide_slot_in_steel():
    """Slotting C45 (R_m 650 MPa) with the Ø20 mm carbide 4-flute end mill at ordinary
    conditions: a_p = 5 mm (D/4), f_z = 0.08 mm, v_c = 120 m/min (n = 1910 rpm).

    Mean torque, full immersion (Altintas 2012, sec. 2.3):
        T = R N a_p / (2 pi) (2 K_tc f_z + pi K_te)
    with K_tc = 2053 N/mm^2, K_te = 37.4 N/mm from the Kienzle data (k_c1.1 = 1500 N/mm^2,
    m_c = 0.22) linearised over h = 0.02-0.2 mm:
        T = 10 mm * 4 * 5 mm / (2 pi) * (2 * 2053 * 0.08 + pi * 37.4) N/mm = 14.2 N m,
    i.e. 2.8 kW at 200 rad/s -- within the 5-20 N m expected for this cut."""
    tool = get_tool("carbide-4f-d20")
    coeffs = EdgeCoefficients.for_material(get_material("C45"))
    assert coeffs.K_tc / MPA == pytest.approx(2053, rel=0.01)
    assert coeffs.K_te / 1e3 == pytest.approx(37.4, rel=0.01)
    forces, _ = _revolution_mean(tool.geometry, coeffs, 5 * MM, 0.08 * MM, slices=20)
    torque = forces.torque.mean()
    assert torque == pytest.approx(14.2, rel=0.02)
    assert 5.0 <= torque <= 20.0
    # a worn tool (VB = 0.3 mm) rubs: the torque rises
    worn, _ = _revolution_mean(tool.geometry, coeffs, 5 * MM, 0.08 * MM, slices=20, vb=0.3 * MM)
    assert 1.2 * torque < worn.torque.mean() < 2.0 * torque


def test_air_cut_gives_zero_force():
    tool = get_tool("carbide-4f-d20").geometry
    coeffs = EdgeCoefficients.for_material(get_material("C45"))
    zmap = ZMap.block(0.1, 0.06, 0.02, 0.1 * MM)
    prof = engagement_profile(zmap, tool, [(0.05, 0.03)], [0.021], [(1.0, 0.0)])
    eng = engage_points(prof, edge_cloud(tool, 5 * MM), np.full(50, 0.1 * MM), np.linspace(0, 7, 50), np.zeros(50, int))
    forces = mechanistic_forces(eng, coeffs, 0.3 * MM, tool.radius)
    for arr in (forces.fx, forces.fy, forces.fz, forces.torque):
        np.testing.assert_array_equal(arr, 0.0)
    assert not eng.contact.any()


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(
    material=st.sampled_from(sorted(MATERIALS)),
    depth=st.floats(0.2 * MM, 6 * MM),
    f_z=st.floats(0.01 * MM, 0.3 * MM),
    vb=st.floats(0.0, 0.6 * MM),
    theta=st.floats(0.0, 50.0),
    y=st.floats(0.01, 0.05),
)
def test_property_forces_nonnegative_monotone(material, depth, f_z, vb, theta, y):
    tool = get_tool("carbide-4f-d20").geometry
    coeffs = EdgeCoefficients.for_material(get_material(material))
    zmap = ZMap.block(0.1, 0.06, 0.02, 0.1 * MM)
    prof = engagement_profile(zmap, tool, [(0.05, y)], [0.02 - depth], [(1.0, 0.0)])
    cloud = edge_cloud(tool, 6 * MM)

    def evaluate(fz, wear):
        eng = engage_points(prof, cloud, [fz], [theta])
        return mechanistic_forces(eng, coeffs, wear, tool.radius), eng

    base, eng = evaluate(f_z, vb)
    for arr in (base.fx, base.fy, base.fz, base.torque):
        assert np.all(np.isfinite(arr))
    assert base.tangential[0, 0] >= 0 and base.radial[0, 0] >= 0 and base.torque[0, 0] >= 0
    thicker, _ = evaluate(1.5 * f_z, vb)
    worn, _ = evaluate(f_z, vb + 0.1 * MM)
    assert thicker.torque[0, 0] >= base.torque[0, 0]
    assert worn.torque[0, 0] >= base.torque[0, 0]
    if eng.contact[0, 0]:
        assert thicker.torque[0, 0] > base.torque[0, 0] and worn.torque[0, 0] > base.torque[0, 0]
    else:
        assert base.torque[0, 0] == 0.0


# --------------------------------------------------------------------------- normal force and beta

def test_normal_force_and_resistive_torque_eq_5_36_5_38():
    assert normal_force(100.0, np.deg2rad(40.0), np.deg2rad(10.0)) == pytest.approx(100 * np.tan(np.deg2rad(30.0)))
    assert resistive_torque(0.57, 0.01, 50.0) == pytest.approx(0.57 * 0.01 * 50.0)
    # eq. 5.37 inverts Merchant's eq. 5.23
    res = merchant_orthogonal(300 * MPA, 0.1, 0.6, 0.1 * MM, 1 * MM)
    assert friction_angle_from_shear_angle(res.shear_angle, 0.1) == pytest.approx(res.friction_angle)


def _thesis_test(dh_cm, t):
    """Thesis Tests 1-5: omega = 200 rad/s, a = 20 mm, r = 10 mm, dh = 1..5 cm; tool and work
    steel (sec. 5.2), f = 0.57; shear angle from Merchant with mu = f and rake 6 deg."""
    c45 = get_material("C45")
    rake = np.deg2rad(6.0)
    phi = np.pi / 4 - 0.5 * (np.arctan(c45.sliding_friction) - rake)
    return thesis_beta(c45, chip_area_mm2=20.0 * dh_cm * 10.0, spindle_speed=200.0, radius_mm=10.0,
                       shear_angle=phi, rake_angle=rake, time=t, cutting_speed=200.0 * 0.01)


def test_thesis_beta_trends_of_tests_1_to_5():
    t = np.linspace(0.0, 10.0, 101)
    runs = [_thesis_test(dh, t) for dh in (1, 2, 3, 4, 5)]
    spans = [r.beta.max() - r.beta.min() for r in runs]
    wear_terms = [r.wear_force[-1] for r in runs]
    assert np.all(np.diff(spans) > 0)  # larger dh -> larger beta span
    assert np.all(np.diff(wear_terms) > 0)  # larger dh -> faster wear (force added by wear)
    for r in runs:
        assert r.beta[0] > 0.30 and np.all(np.diff(r.beta) >= 0)  # beta_0 + ..., growing in time
        assert np.all(np.diff(r.tool_wear) >= 0)


def test_physical_beta_is_bearing_friction_plus_load_over_speed():
    assert physical_beta(14.7, 200.0, 1e-3) == pytest.approx(1e-3 + 14.7 / 200.0)
    with pytest.raises(ValueError, match="spindle_speed"):
        physical_beta(1.0, 0.0, 1e-3)


# --------------------------------------------------------------------------- materials

def test_catalogue_lookups_and_validation():
    with pytest.raises(KeyError, match="known:.*C45"):
        get_material("unobtainium")
    with pytest.raises(KeyError, match="carbide-4f-d20"):
        get_tool("spoon")
    with pytest.raises(ValueError, match="tensile_strength"):
        steel(-500 * MPA)
    with pytest.raises(ValueError, match="flutes"):
        EndMill(0.01, 0, 0.02)
    with pytest.raises(ValueError, match="mc"):
        Material("x", "steel", 1.5e9, 1.2, 4e8, 6e8, 0.5, 0.5, tensile_strength=7e8)
    with pytest.raises(ValueError, match="family"):
        Material("x", "wood", 1.5e9, 0.2, 4e8, 6e8, 0.5, 0.5, brinell_hardness=50)
    # steel by R_m, cast iron by HB interpolate the VDI 3323 groups
    assert steel(650 * MPA).kc11 == pytest.approx(1500 * MPA)
    assert steel(750 * MPA).kc11 == pytest.approx(1587.5 * MPA)
    assert get_material("GG25").kc11 == pytest.approx(1200 * MPA)
    assert {"AlMg", "Al6061", "brass", "bronze", "C45", "GG25", "42CrMo4"} <= set(MATERIALS)
    assert get_tool("thesis-d20").geometry.diameter == pytest.approx(20 * MM)
    assert get_tool("face-mill-70-6").geometry.flutes == 6


def test_physical_beta_model_magnitudes_and_trends():
    """Realistic counterpart of Tests 1-5: Ø20 mm carbide slotting C45, 200 rad/s, f_z 0.08 mm,
    a_p = 1..5 mm, VB from the NASA-calibrated steel wear law."""
    from cnc_gym.viz.figures import BEARING_FRICTION, physical_tests

    t = np.linspace(0.0, 3600.0, 13)
    omega, runs = physical_tests(t, revolution_samples=180)
    fresh = np.array([r["torque"][0] for r in runs])
    # fresh-tool torque of a slot grows ~linearly with a_p: 2.8 N m per mm (14.2 N m at 5 mm)
    np.testing.assert_allclose(fresh, 2.84 * np.arange(1, 6), rtol=0.03)
    spans = [r["beta"].max() - r["beta"].min() for r in runs]
    assert np.all(np.diff(spans) > 0)  # larger depth -> larger beta span
    lives = [r["tool_life"] for r in runs]
    assert np.all(np.diff(lives) < 0) and 15 * 60 < lives[-1] < lives[0] < 90 * 60  # tens of minutes
    for r in runs:
        np.testing.assert_allclose(r["beta"], BEARING_FRICTION + r["torque"] / omega)
        assert 0.0 < r["beta"].min() and r["beta"].max() < 0.3  # N m s/rad
        assert np.all(np.diff(r["torque"]) > 0) and np.all(np.diff(r["vb"]) > 0)  # wear shows in the torque


def test_merchant_refuses_a_cut_without_a_positive_shear_angle():
    with pytest.raises(ValueError, match="friction_coefficient"):
        merchant_orthogonal(300 * MPA, np.deg2rad(-20.0), 10.0, 0.1 * MM, 1 * MM)
    with pytest.raises(ValueError, match="chip_area_mm2"):
        thesis_beta(get_material("C45"), -1.0, 200.0, 10.0, 0.5, 0.1, 1.0, 2.0)


# --------------------------------------------------------------------------- flutes that differ

C45 = EdgeCoefficients.for_material(get_material("C45"))
SLOT_DEPTH, FEED = 4 * MM, 0.08 * MM
PER_REV, REVS = 512, 8  # samples per revolution on the 4096-count table grid, revolutions


def _slot_revolutions(flute_chip=None, flute_wear=None, helix_deg=0.0, vb=0.0, coeffs=C45):
    """A full slot at constant engagement, REVS revolutions through the table path."""
    tool = EndMill(20 * MM, 4, 38 * MM, np.deg2rad(helix_deg))
    zmap = ZMap.block(0.1, 0.06, 0.02, 0.1 * MM)
    prof = engagement_profile(zmap, tool, [(0.05, 0.03)], [0.02 - SLOT_DEPTH], [(1.0, 0.0)])
    cloud = edge_cloud(tool, SLOT_DEPTH, slices=10)  # all 10 slices engaged on the leading half
    s = PER_REV * REVS
    theta = np.arange(s) * (2 * np.pi / PER_REV)
    eng = engagement_moments(prof, cloud, np.full(s, FEED), theta, np.zeros(s, int), flute_chip=flute_chip,
                             flute_wear=flute_wear)
    return mechanistic_forces(eng, coeffs, vb, tool.radius), eng, tool, cloud


@pytest.mark.slow
def test_zero_flute_terms_give_todays_forces_bit_for_bit():
    plain, _, _, _ = _slot_revolutions(vb=0.1 * MM)
    zero, eng, _, _ = _slot_revolutions(np.zeros(4), np.zeros(4), vb=0.1 * MM)
    assert eng.flute_terms is None
    for name in ("fx", "fy", "fz", "tangential", "radial", "axial", "torque"):
        np.testing.assert_array_equal(getattr(zero, name), getattr(plain, name))


def test_flute_forces_equal_a_per_point_sum():
    """Runout + a chipped flute: the moment form equals dF = (K_c h_j + K_e(VB + delta_j)) dz
    summed point by point, projected with dF_f = -dF_t cos - dF_r sin, dF_n = dF_t sin - dF_r cos."""
    chip = runout_chip_load(12e-6, 0.7, 4)
    wear = np.array([[60e-6, 0.0, 10e-6, 0.0]])
    vb = 0.15 * MM
    forces, eng, tool, cloud = _slot_revolutions(chip, wear, helix_deg=30.0, vb=vb)
    zmap = ZMap.block(0.1, 0.06, 0.02, 0.1 * MM)
    prof = engagement_profile(zmap, tool, [(0.05, 0.03)], [0.02 - SLOT_DEPTH], [(1.0, 0.0)])
    s = PER_REV * REVS
    pts = engage_points(prof, cloud, np.full(s, FEED), np.arange(s) * (2 * np.pi / PER_REV), np.zeros(s, int))
    phi = pts.phi[0].astype(float).reshape(s, 4, 10)
    on = pts.engaged[0].reshape(s, 4, 10)
    h = (FEED + chip[0][None, :, None]) * np.sin(phi)
    land = vb + wear[0][None, :, None]
    k = C45
    d_t = np.where(on, k.K_tc * h + k.K_te + k.flank_friction * k.flank_stress * land, 0.0) * cloud.dz
    d_r = np.where(on, k.K_rc * h + k.K_re + k.flank_stress * land, 0.0) * cloud.dz
    d_a = np.where(on, k.K_ac * h + k.K_ae, 0.0) * cloud.dz
    f_feed = (-d_t * np.cos(phi) - d_r * np.sin(phi)).sum((1, 2))
    f_norm = (d_t * np.sin(phi) - d_r * np.cos(phi)).sum((1, 2))
    scale = np.abs(forces.fy).max()
    np.testing.assert_allclose(forces.fx[0], f_feed, rtol=0, atol=1e-5 * scale)  # e_f = +x
    np.testing.assert_allclose(forces.fy[0], f_norm, rtol=0, atol=1e-5 * scale)  # e_n = +y
    np.testing.assert_allclose(forces.fz[0], d_a.sum((1, 2)), rtol=0, atol=1e-5 * scale)
    np.testing.assert_allclose(forces.torque[0], tool.radius * d_t.sum((1, 2)), rtol=0, atol=1e-5 * scale * tool.radius)
    np.testing.assert_allclose(eng.chip_area[0], (np.where(on, h, 0.0) * cloud.dz).sum((1, 2)), rtol=1e-5)


def _line(torque, harmonic):
    """Amplitude of the ``harmonic``-per-revolution line of a REVS-revolution record."""
    spectrum = np.fft.rfft(torque) / torque.size
    return 2 * np.abs(spectrum[harmonic * REVS])


def test_runout_gives_the_kline_devor_once_per_revolution_line():
    """Kline & DeVor (1983): runout e puts a once-per-revolution line into the force. Straight
    flutes in a slot: flute j's chip-load term R K_tc dc_j a sin+(phi_j) has the fundamental
    (1/2) sin(phi_j), and |sum_j dc_j exp(2 pi i j / N)| = e N sin(pi / N), so the line is
    T_1 = R K_tc a e N sin(pi / N) / 2 = 1.161 N m for e = 10 um (R = 10 mm, a = 4 mm,
    K_tc = 2053 MPa), linear in e; sum_j dc_j = 0 leaves the mean torque unchanged."""
    plain, _, tool, _ = _slot_revolutions()
    lines, means = [], []
    for e in (5e-6, 10e-6, 20e-6):
        forces, _, _, _ = _slot_revolutions(runout_chip_load(e, 0.3, 4))
        lines.append(_line(forces.torque[0], 1))
        means.append(forces.torque[0].mean())
    expected = tool.radius * C45.K_tc * SLOT_DEPTH * 10e-6 * 4 * np.sin(np.pi / 4) / 2
    assert expected == pytest.approx(1.161, abs=0.002)
    assert lines[1] == pytest.approx(expected, rel=0.01)
    assert lines[0] == pytest.approx(lines[1] / 2, rel=1e-9) and lines[2] == pytest.approx(2 * lines[1], rel=1e-9)
    assert _line(plain.torque[0], 1) < 1e-9 * lines[1]  # no runout: no once-per-revolution line
    assert _line(plain.torque[0], 4) > 0.1  # the tooth-passing line is there either way
    for mean in means:
        assert mean == pytest.approx(plain.torque[0].mean(), rel=1e-9)
    # a helix spreads each flute over the slices: the line is attenuated, not removed
    helical, _, _, _ = _slot_revolutions(runout_chip_load(10e-6, 0.3, 4), helix_deg=30.0)
    plain_helical, _, _, _ = _slot_revolutions(helix_deg=30.0)
    assert 0.5 * expected < _line(helical.torque[0], 1) < expected
    assert _line(plain_helical.torque[0], 1) < 1e-9 * expected


@pytest.mark.slow
def test_chipped_flute_raises_its_torque_peaks_by_the_wear_land_rubbing():
    """Flute 0 with delta = 50 um more flank wear: while it is engaged (phi_0 = theta in
    [0, pi): the first two tooth periods of each revolution) each of its 10 points rubs with
    mu_VB sigma_VB delta dz more, so those periods' torque peaks exceed the others by
    R mu_VB sigma_VB delta dz 10; the mean rises by half that, a quarter of what VB + delta
    on every flute would add (closed form)."""
    delta = 50e-6
    plain, _, tool, cloud = _slot_revolutions()
    chipped, _, _, _ = _slot_revolutions(flute_wear=np.array([delta, 0.0, 0.0, 0.0]))
    rub = tool.radius * C45.flank_friction * C45.flank_stress * delta * cloud.dz * 10
    assert rub == pytest.approx(tool.radius * C45.flank_friction * C45.flank_stress * delta * SLOT_DEPTH)
    peaks = chipped.torque[0].reshape(REVS, 4, PER_REV // 4).max(-1)  # (revolution, tooth period)
    plain_peak = plain.torque[0].max()
    np.testing.assert_allclose(peaks[:, :2], plain_peak + rub, rtol=1e-12)
    np.testing.assert_allclose(peaks[:, 2:], plain_peak, rtol=1e-12)
    worn_all = mean_slot_torque(C45, 4, SLOT_DEPTH, FEED, tool.radius, vb=delta)
    sharp = mean_slot_torque(C45, 4, SLOT_DEPTH, FEED, tool.radius)
    assert chipped.torque.mean() - plain.torque.mean() == pytest.approx(rub / 2, rel=1e-9)
    assert chipped.torque.mean() - plain.torque.mean() == pytest.approx((worn_all - sharp) / 4, rel=1e-9)
    assert _line(chipped.torque[0], 1) > 0.5 * rub  # the imbalance is a once-per-revolution line


def test_scaled_coefficients():
    """K_tc x 1.1 raises the sharp-tool mean slot torque by 0.1 R N a K_tc c / pi (closed
    form, Altintas 2012 sec. 2.3); strength scales every coefficient and sigma_VB."""
    plain, _, tool, _ = _slot_revolutions()
    harder_cut = C45.scaled(K_tc=1.1)
    scaled, _, _, _ = _slot_revolutions(coeffs=harder_cut)
    rise = mean_slot_torque(harder_cut, 4, SLOT_DEPTH, FEED, tool.radius) - mean_slot_torque(C45, 4, SLOT_DEPTH, FEED,
                                                                                              tool.radius)
    assert rise == pytest.approx(0.1 * tool.radius * 4 * SLOT_DEPTH * C45.K_tc * FEED / np.pi, rel=1e-12)
    assert scaled.torque.mean() - plain.torque.mean() == pytest.approx(rise, rel=0.01)
    assert harder_cut.K_tc == pytest.approx(1.1 * C45.K_tc) and harder_cut.K_rc == C45.K_rc
    strong = C45.scaled(strength=1.2, K_te=0.5)
    for name in ("K_tc", "K_rc", "K_ac", "K_re", "K_ae", "flank_stress"):
        assert getattr(strong, name) == pytest.approx(1.2 * getattr(C45, name))
    assert strong.K_te == pytest.approx(0.6 * C45.K_te) and strong.flank_friction == C45.flank_friction
    # a harder material: the whole sharp-tool torque and the rubbing scale together
    worn = _slot_revolutions(vb=0.2 * MM)[0].torque.mean()
    assert _slot_revolutions(vb=0.2 * MM, coeffs=C45.scaled(strength=1.2))[0].torque.mean() == pytest.approx(1.2 * worn)
    stacked = EdgeCoefficients.per_machine([C45.scaled(K_tc=1.1), strong])
    assert stacked.K_tc.shape == (2, 1) and stacked.K_tc[0, 0] == harder_cut.K_tc
    twice = stacked.scaled(strength=2.0)
    np.testing.assert_allclose(twice.flank_stress, 2 * stacked.flank_stress)
    with pytest.raises(ValueError, match="K_rc"):
        C45.scaled(K_rc=-1.0)
    with pytest.raises(ValueError, match="strength"):
        C45.scaled(strength=np.nan)
