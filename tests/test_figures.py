"""The ch. 3-5 figures: what each ``*_figure`` function draws (its axes, lines and the data on
them, against the numbers the thesis and the models give), and that the PNGs written are
real, non-blank images (the demo's figure: tests/test_demo.py)."""

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from _png import assert_png_drawn  # noqa: E402

from cnc_gym.viz import figures  # noqa: E402

CM = figures.CM
K, DT, OFFSET = 50.0, 1e-3, (2e-3, -1e-3)  # the kinematics figures' gain, step and initial offset [m]


def y(line) -> np.ndarray:
    return np.asarray(line.get_ydata(), dtype=float)


def x(line) -> np.ndarray:
    return np.asarray(line.get_xdata(), dtype=float)


@pytest.fixture(scope="module")
def line_run():
    """CLIK along Table 4.1's line from a tool 2 mm / -1 mm off the path start."""
    return figures.track_in_xz(figures.thesis_line(), dt=DT, gain=K, offset=OFFSET)


@pytest.fixture
def close_figures():
    plt = figures.pyplot()
    yield
    plt.close("all")


def test_clik_offset_converges(line_run):
    t, pos, vel, res = line_run
    assert np.linalg.norm(res.error[0]) == pytest.approx(np.hypot(2e-3, 1e-3))
    cruise = (t > 0.9) & (t < 1.5)  # past the transient, before the deceleration
    assert np.abs(res.error[cruise]).max() < 1e-9


def test_clik_figure_draws_the_path_the_correction_and_the_error_decay(line_run, close_figures):
    t, pos, vel, res = line_run
    fig = figures.clik_figure(t, pos, vel, res, "CLIK along Table 4.1's line")
    (ax_x, ax_z), (ax_vx, ax_vz), (ax_speed, ax_err) = np.reshape(fig.axes, (3, 2))
    assert len(fig.axes) == 6 and all(len(ax.lines) == 2 and ax.get_legend() is not None for ax in fig.axes)
    assert all(np.array_equal(x(line), t) for ax in fig.axes for line in ax.lines)
    # Table 4.1: x from 6 to 10 cm, z from 8 to 13 cm; the tool starts 2 mm / -1 mm off and lands on the path end
    desired_x, actual_x = ax_x.lines
    desired_z, actual_z = ax_z.lines
    assert (y(desired_x)[0], y(desired_x)[-1], y(desired_z)[0], y(desired_z)[-1]) == pytest.approx((6, 10, 8, 13))
    assert (y(actual_x)[0], y(actual_z)[0]) == pytest.approx((5.8, 8.1))
    assert (y(actual_x)[-1], y(actual_z)[-1]) == pytest.approx((10, 13), abs=1e-3)
    # eq. 3.43 at t = 0 (the path at rest): v_e = v_d + K e(0) = 50/s x (2, -1) mm = (10, -5) cm/s
    assert (y(ax_vx.lines[1])[0], y(ax_vz.lines[1])[0]) == pytest.approx((10.0, -5.0))
    assert (y(ax_vx.lines[0])[0], y(ax_vz.lines[0])[0]) == pytest.approx((0.0, 0.0))
    assert y(ax_speed.lines[0]).max() == pytest.approx(4.0)  # Table 4.1's cruise speed, 4 cm/s
    # eq. 3.44: |e| = |e(0)| (1 - K dt)^n, from hypot(0.2, 0.1) cm, on a log axis
    error = ax_err.lines[0]
    assert ax_err.get_yscale() == "log" and y(error)[0] == pytest.approx(np.hypot(0.2, 0.1))
    i, j = np.searchsorted(t, [0.02, 0.08])
    rate = np.log(y(error)[j] / y(error)[i]) / (t[j] - t[i])
    assert rate == pytest.approx(np.log(1 - K * DT) / DT, rel=0.01)


def test_workpiece_poses_figure_moves_the_surface_rigidly(tmp_path, close_figures):
    from matplotlib.colors import to_rgb

    from cnc_gym.machine.kinematics import workpiece_points_in_base

    chain = figures.thesis_workpiece_chain()
    fig = figures.workpiece_poses_figure(chain)
    assert len(fig.axes) == len(figures.POSE_CASES) == 4
    home = workpiece_points_in_base(chain, np.zeros(3)) / CM
    spans = []
    for ax, (title, q) in zip(fig.axes, figures.POSE_CASES):
        assert ax.get_title() == title and ax.name == "3d"
        kinds = [type(c).__name__ for c in ax.collections]
        assert kinds == ["Poly3DCollection", "Path3DCollection"] * 2  # each pose: its surface, its corners
        (home_dots, home_color), (moved_dots, moved_color) = (
            (np.column_stack(c._offsets3d), c.get_facecolor()[0][:3]) for c in ax.collections[1::2])
        np.testing.assert_allclose(home_dots, home, atol=1e-12)
        np.testing.assert_allclose(moved_dots, workpiece_points_in_base(chain, np.asarray(q)) / CM, atol=1e-12)
        assert np.allclose(home_color, to_rgb("tab:red")) and np.allclose(moved_color, to_rgb("tab:blue"))
        # a rigid motion: the corners keep their distances (the 10 cm x 10 cm surface of Table 3.3)
        dist = lambda p: np.linalg.norm(p[:, None] - p[None], axis=-1)  # noqa: E731
        np.testing.assert_allclose(dist(moved_dots), dist(home), atol=1e-9)
        assert dist(home).max() == pytest.approx(np.hypot(10, 10))
        spans.append([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
    np.testing.assert_allclose(spans, spans[0][0])  # one equal-aspect cube for every panel
    # Fig. 3.9: the prismatic joint alone translates every corner by d1 = 5 cm
    shift = np.column_stack(fig.axes[1].collections[3]._offsets3d) - home
    np.testing.assert_allclose(np.linalg.norm(shift, axis=1), 5.0, rtol=1e-9)
    np.testing.assert_allclose(shift, np.broadcast_to(shift[0], shift.shape), atol=1e-9)
    path = figures.plot_workpiece_poses(chain, tmp_path / "poses.png")
    assert_png_drawn(path, min_size=(800, 800))
    assert [p.name for p in tmp_path.iterdir()] == ["poses.png"]  # atomic write: no temporary left


def test_gcode_parts_figure_draws_the_toolpath_and_the_machined_stock(close_figures):
    fig = figures.gcode_parts_figure(["pocket"])
    path_ax, stock_ax, colorbar = fig.axes
    assert path_ax.get_title() == "pocket: toolpath" and colorbar.get_label() == "<colorbar>"
    cuts = [line for line in path_ax.lines if line.get_color() == "tab:red" and len(x(line))]
    assert cuts and len(path_ax.patches) == 1  # feed moves over the stock outline
    stock = path_ax.patches[0]
    for line in cuts:  # the pocket is cut inside the stock
        assert stock.get_x() <= x(line).min() and x(line).max() <= stock.get_x() + stock.get_width()
        assert stock.get_y() <= y(line).min() and y(line).max() <= stock.get_y() + stock.get_height()
    depth = np.asarray(stock_ax.images[0].get_array(), dtype=float)
    removed = float(stock_ax.get_title().split()[1])  # "machined: N mm³ removed"
    assert depth.min() == 0.0 and depth.max() > 0 and removed > 0
    # the height map's removed volume (depth x cell area) is the title's, from the simulator
    left, right, bottom, top = stock_ax.images[0].get_extent()
    cell = (right - left) / depth.shape[1] * (top - bottom) / depth.shape[0]
    assert depth.sum() * cell == pytest.approx(removed, rel=0.02)


def test_thesis_tests_figure_plots_beta_and_its_torque(close_figures):
    t = np.linspace(0.0, 10.0, 501)
    omega, runs = figures.thesis_tests(t)
    fig = figures.thesis_tests_figure()
    rows = np.reshape(fig.axes, (len(runs), 4))
    assert [len(ax.lines) for ax in fig.axes] == [1, 1, 1, 2] * 5
    for row, (dh, res) in zip(rows, runs):
        torque, beta, wear = (y(row[k].lines[0]) for k in range(3))
        np.testing.assert_array_equal(x(row[0].lines[0]), t)
        np.testing.assert_allclose(beta, res.beta)
        np.testing.assert_allclose(torque, omega * beta)  # C_m = beta omega
        assert np.all(np.diff(beta) >= 0) and beta[-1] > beta[0] and wear[-1] > wear[0]  # beta grows with the wear
        np.testing.assert_allclose(y(row[3].lines[0]), res.tangential_force)
        np.testing.assert_allclose(y(row[3].lines[1]), res.normal_force)
    start = [y(row[0].lines[0])[0] for row in rows]
    assert np.all(np.diff(start) > 0)  # a deeper cut (dh = 1..5 cm) needs more torque


def test_physical_tests_figure_torque_is_the_tangential_force_at_the_radius(close_figures):
    from cnc_gym.process.materials import get_tool

    radius = get_tool("carbide-4f-d20").geometry.radius
    fig = figures.physical_tests_figure()
    grid, twins = fig.axes[:20], fig.axes[20:]
    assert len(twins) == 5 and [len(ax.lines) for ax in grid] == [1, 1, 2, 2] * 5
    for k, row in enumerate(np.reshape(grid, (5, 4))):
        torque, beta = y(row[0].lines[0]), y(row[1].lines[0])
        tangential, radial = (y(line) for line in row[3].lines)
        vb, limit = row[2].lines
        np.testing.assert_allclose(torque, tangential * radius, rtol=1e-9)  # T = sum R dF_t
        np.testing.assert_allclose(beta, figures.BEARING_FRICTION + torque / 200.0, rtol=1e-9)  # eq. 5.40-5.41
        assert y(vb)[0] == 0.0 and np.all(np.diff(y(vb)) > 0) and np.all(y(limit) == 0.3)  # VB [mm], VB_lim
        assert np.all(np.diff(torque) > 0) and np.all(np.diff(y(twins[k].lines[0])) > 0)  # the wear land rubs
        assert y(twins[k].lines[0])[0] == pytest.approx(0.0, abs=1e-12)  # no wear torque on a sharp tool
        assert row[0].get_ylabel().startswith(f"a_p = {k + 1} mm")


def test_thesis_machine_run_figure_follows_the_spindle_and_the_wear(close_figures):
    fig = figures.thesis_machine_run_figure(300.0)
    assert len(fig.axes) == 8 and [len(ax.lines) for ax in fig.axes] == [1, 1, 2, 1, 1, 1, 1, 1]
    torque, beta = y(fig.axes[0].lines[0]), y(fig.axes[1].lines[0])
    vb, contact, used, depth, speed = (y(fig.axes[k].lines[0]) for k in (3, 4, 5, 6, 7))
    assert set(np.unique(contact)) <= {0.0, 1.0} and contact.mean() > 0.5
    steady = slice(len(speed) // 4, None)
    np.testing.assert_allclose(speed[steady], 300.0, rtol=0.05)  # the spindle drive holds the command
    np.testing.assert_allclose(torque[steady], beta[steady] * speed[steady], rtol=0.05)  # the thesis's C_m = beta omega
    assert np.all(np.diff(vb) >= 0) and vb[-1] > 0 and np.all(np.diff(used) >= 0) and used[-1] > 0
    assert 1.0 <= depth.min() and depth.max() <= 2.0  # dh into the inclined stock [cm]


def test_shop_pass_figure_overlays_clean_and_shop(close_figures):
    clean, shop = figures.shop_and_clean_pass()
    fig = figures.shop_pass_figure()
    (torque, current), (torque_zoom, current_zoom) = np.reshape(fig.axes, (2, 2))
    assert all(len(ax.lines) == 2 for ax in fig.axes) and len(torque.patches) == len(current.patches) == 1
    np.testing.assert_array_equal(y(torque.lines[0]), clean.signal("torque")[0])
    np.testing.assert_array_equal(y(torque.lines[1]), shop.signal("torque")[0])
    np.testing.assert_array_equal(y(current.lines[1]), shop.signal("current")[0])
    assert not np.array_equal(y(torque.lines[0]), y(torque.lines[1]))
    # the zoom spans three spindle revolutions of the cut [ms]
    cut = np.flatnonzero(clean.contact[0])
    omega = float(clean.true_speed[0, cut[cut.size // 2]])
    dt_ms = (clean.t[1] - clean.t[0]) * 1e3
    assert np.ptp(x(torque_zoom.lines[0])) == pytest.approx(3 * 2 * np.pi / omega * 1e3, abs=1.5 * dt_ms)
    assert np.all(clean.contact[0, np.searchsorted(clean.t, x(torque_zoom.lines[0]) / 1e3)])


@pytest.mark.slow
def test_kinematics_figures_are_png(tmp_path):
    paths = figures.kinematics_figures(tmp_path)
    assert sorted(p.name for p in paths) == ["clik_circle.png", "clik_line.png", "workpiece_poses.png"]
    for path in paths:
        assert_png_drawn(path, min_size=(800, 900))
    assert not list(tmp_path.glob("*.png.*")) and not list(tmp_path.glob("tmp*"))  # atomic writes leave nothing


@pytest.mark.slow
def test_cutting_figures_are_png(tmp_path):
    paths = figures.cutting_figures(tmp_path)
    assert sorted(p.name for p in paths) == ["physical_tests.png", "thesis_tests.png"]
    for path in paths:
        assert_png_drawn(path, min_size=(1000, 1500))


@pytest.mark.slow
def test_simulation_figures_are_png(tmp_path, close_figures):
    result = figures.physical_machine_run()
    paths = figures.simulation_figures(tmp_path, result)
    assert sorted(p.name for p in paths) == ["physical_run.png", "thesis_run_200.png", "thesis_run_300.png",
                                             "thesis_run_400.png"]
    for path in paths:
        assert_png_drawn(path, min_size=(800, 1000))
    fig = figures.physical_machine_run_figure(result)
    torque_ax, current_ax, new_ax, worn_ax, vb_ax = fig.axes
    vb = y(vb_ax.lines[0])
    assert np.all(np.diff(vb) >= 0) and vb[-1] >= 0.3 > vb[-2]  # run to failure: VB_lim = 0.3 mm on the last pass
    minutes = x(torque_ax.lines[0])
    assert np.all(np.diff(minutes) > 0) and minutes[0] > 0
    torque = y(torque_ax.lines[0])
    assert torque[-5:].mean() > torque[:5].mean()  # the worn tool needs more torque
    assert y(worn_ax.lines[0]).mean() > y(new_ax.lines[0]).mean()
