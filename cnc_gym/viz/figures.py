"""Figures of the kinematics and trajectory chapters (thesis Figs. 3.8-3.11, 4.19-4.24).

matplotlib is imported lazily (the ``plot`` extra); every ``plot_*`` function writes a PNG
atomically (temporary file, then rename) and returns its path. Each draws with its
``*_figure`` twin, which returns the matplotlib Figure unsaved (what tests/test_figures.py
inspects: the axes, their lines and the data drawn).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cnc_gym._util.atomic import atomic_write
from cnc_gym.machine.kinematics import (
    TABLE_3_3_VERTICES,
    CLIKResult,
    DHChain,
    clik,
    thesis_workpiece_chain,
    tool_chain,
    workpiece_chain,
    workpiece_points_in_base,
)
from cnc_gym.process.trajectory import CircularPath, LinearPath, Trajectory

CM = 0.01


def pyplot():
    """matplotlib.pyplot on the non-interactive Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path) -> Path:
    """Save ``fig`` as PNG to ``path`` atomically and close it."""
    try:
        return atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=110, bbox_inches="tight"))
    finally:
        pyplot().close(fig)


# --------------------------------------------------------------------------- CLIK

def thesis_line() -> Trajectory:
    """Table 4.1: 2-D line (6, 8) -> (10, 13) cm in the base x-z plane, t_f = 2 s, 4 cm/s."""
    return Trajectory.plan(LinearPath(np.array([6.0, 8.0]) * CM, np.array([10.0, 13.0]) * CM), 2.0, 4.0 * CM)


def thesis_circle() -> Trajectory:
    """Table 4.3: circle about the y axis through (6, -6, 4) cm, t_f = 2 s, 7 cm/s."""
    path = CircularPath([0.0, 1.0, 0.0], np.array([4.0, -5.0, 4.0]) * CM, np.array([6.0, -6.0, 4.0]) * CM)
    return Trajectory.plan(path, 2.0, 7.0 * CM)


def track_in_xz(traj: Trajectory, dt: float, gain: float, offset=(0.0, 0.0), d_bar: float = 0.1):
    """Run CLIK (eq. 3.43) of the tool chain along ``traj``'s x-z projection.

    ``offset`` [m] displaces the initial tool position from the path start, so the
    convergence of the error (eq. 3.44) is visible.
    """
    t = np.arange(0.0, traj.duration + dt / 2, dt)
    pos, vel = traj.position(t), traj.velocity(t)
    if pos.shape[-1] == 3:
        pos, vel = pos[:, [0, 2]], vel[:, [0, 2]]
    x0 = pos[0] - np.asarray(offset)
    q0 = np.array([x0[1], x0[0]])  # eq. 3.6: x = d2, z = d1
    return t, pos, vel, clik(tool_chain(d_bar), pos, vel, q0, dt, gain)


def clik_figure(t, pos, vel, result: CLIKResult, title: str):
    """Desired vs actual x/z, velocities, speed along the path and errors (Figs. 4.19-4.24)."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    qdot = result.qdot
    vel_e = np.column_stack([qdot[:, 1], qdot[:, 0]])  # J q_dot, eq. 3.34
    labels = ("x", "z")
    for j in range(2):
        ax = axes[0, j]
        ax.plot(t, pos[:, j] / CM, label=f"{labels[j]}_d (desired)")
        ax.plot(t, result.x[:, j] / CM, "--", label=f"{labels[j]}_e (actual)")
        ax.set_ylabel(f"{labels[j]} [cm]")
        ax.legend(loc="best")
        ax = axes[1, j]
        ax.plot(t, vel[:, j] / CM, label=f"v{labels[j]}_d")
        ax.plot(t, vel_e[:, j] / CM, "--", label=f"v{labels[j]}_e")
        ax.set_ylabel(f"v{labels[j]} [cm/s]")
        ax.legend(loc="best")
    ax = axes[2, 0]
    ax.plot(t, np.linalg.norm(vel, axis=1) / CM, label="desired")
    ax.plot(t, np.linalg.norm(vel_e, axis=1) / CM, "--", label="actual")
    ax.set_ylabel("speed along path [cm/s]")
    ax.set_xlabel("t [s]")
    ax.legend(loc="best")
    ax = axes[2, 1]
    ax.semilogy(t, np.linalg.norm(result.error, axis=1) / CM + 1e-16, label="|e| position [cm]")
    ax.semilogy(t, np.linalg.norm(vel - vel_e, axis=1) / CM + 1e-16, label="|v_d - v_e| [cm/s]")
    ax.set_ylabel("error")
    ax.set_xlabel("t [s]")
    ax.legend(loc="best")
    fig.suptitle(title)
    return fig


def plot_clik(t, pos, vel, result: CLIKResult, title: str, path) -> Path:
    """``clik_figure`` as a PNG at ``path``."""
    return save_figure(clik_figure(t, pos, vel, result, title), path)


# --------------------------------------------------------------------------- workpiece poses

def surface_grid(n: int = 11) -> np.ndarray:
    """Points of the Table 3.3 work surface (plane x3 = 5 cm) in the joint-3 frame [m], (n*n, 3)."""
    y = np.linspace(TABLE_3_3_VERTICES[:, 1].min(), TABLE_3_3_VERTICES[:, 1].max(), n)
    z = np.linspace(TABLE_3_3_VERTICES[:, 2].min(), TABLE_3_3_VERTICES[:, 2].max(), n)
    yy, zz = np.meshgrid(y, z)
    return np.column_stack([np.full(yy.size, TABLE_3_3_VERTICES[0, 0]), yy.ravel(), zz.ravel()])


#: The four cases of Figs. 3.8-3.11 as (title, joint values [d1 m, theta2 rad, theta3 rad]).
POSE_CASES = (
    ("Fig. 3.8: rotation of joint 2 (theta2 = 30 deg)", (0.0, np.deg2rad(30.0), 0.0)),
    ("Fig. 3.9: translation of joint 1 (d1 = 5 cm)", (0.05, 0.0, 0.0)),
    ("Fig. 3.10: rotation of joint 3 about z3 (theta3 = 45 deg)", (0.0, 0.0, np.deg2rad(45.0))),
    ("Fig. 3.11: translation and rotation (d1 = 5 cm, theta3 = 45 deg)", (0.05, 0.0, np.deg2rad(45.0))),
)


def workpiece_poses_figure(chain: DHChain, home=(0.0, 0.0, 0.0)):
    """Work surface in the home pose (red) and moved (blue), in the base frame."""
    plt = pyplot()
    n = 11
    local = surface_grid(n)
    fig = plt.figure(figsize=(12, 10))
    home_pts = workpiece_points_in_base(chain, np.asarray(home, float), local) / CM
    every = np.concatenate(
        [home_pts] + [workpiece_points_in_base(chain, np.asarray(q, float), local) / CM for _, q in POSE_CASES]
    )
    mid = 0.5 * (every.min(axis=0) + every.max(axis=0))
    half = 0.5 * (every.max(axis=0) - every.min(axis=0)).max()
    for k, (title, q) in enumerate(POSE_CASES):
        ax = fig.add_subplot(2, 2, k + 1, projection="3d")
        moved = workpiece_points_in_base(chain, np.asarray(q, float), local) / CM
        for pts, color, label in ((home_pts, "tab:red", "original pose"), (moved, "tab:blue", "moved")):
            grid = pts.reshape(n, n, 3)
            ax.plot_surface(grid[..., 0], grid[..., 1], grid[..., 2], color=color, alpha=0.45)
            corners = workpiece_points_in_base(chain, np.asarray(q if color == "tab:blue" else home, float)) / CM
            ax.scatter(*corners.T, color=color, s=18, label=label)
        ax.set_xlim(mid[0] - half, mid[0] + half)  # one equal-aspect cube for all panels
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_zlim(mid[2] - half, mid[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("x_b [cm]")
        ax.set_ylabel("y_b [cm]")
        ax.set_zlabel("z_b [cm]")
        ax.legend(loc="upper left", fontsize=8)
    fig.suptitle("Work surface of Table 3.3 posed by the workpiece chain (eq. 3.12)")
    return fig


def plot_workpiece_poses(chain: DHChain, path, home=(0.0, 0.0, 0.0)) -> Path:
    """``workpiece_poses_figure`` as a PNG at ``path``."""
    return save_figure(workpiece_poses_figure(chain, home), path)


def kinematics_figures(out_dir) -> list[Path]:
    """All figures of ch. 3-4 into ``out_dir``."""
    out_dir = Path(out_dir)
    paths = [plot_workpiece_poses(thesis_workpiece_chain(), out_dir / "workpiece_poses.png")]
    dt, gain = 1e-3, 50.0
    for name, traj, title in (
        ("clik_line.png", thesis_line(), "CLIK along the 2-D line of Table 4.1 (K = 50 1/s, dt = 1 ms, 2 mm initial offset)"),
        ("clik_circle.png", thesis_circle(), "CLIK along the 2-D circle of Table 4.3 (K = 50 1/s, dt = 1 ms, 2 mm initial offset)"),
    ):
        t, pos, vel, res = track_in_xz(traj, dt, gain, offset=(2e-3, -1e-3))
        paths.append(plot_clik(t, pos, vel, res, title, out_dir / name))
    return paths


# --------------------------------------------------------------------------- ch. 5: beta

def _test_grid(plt, rows: int):
    """One row per test, four columns (torque, beta, wear, forces) sharing their y-axes."""
    return plt.subplots(rows, 4, figsize=(15, 2.6 * rows), sharex=True, sharey="col")


def thesis_tests(times, dh_cm=(1, 2, 3, 4, 5)):
    """The thesis's Tests 1-5 (sec. 5.5) under the ``thesis`` beta model.

    omega = 200 rad/s, feed a = 20 mm, r = 10 mm, dh = 1..5 cm; tool and workpiece steel
    (sec. 5.2, f = 0.57); the shear angle from Merchant with mu = f and a 6 deg rake; the
    cutting speed of eq. 5.44 is omega r = 2 m/s.
    """
    from cnc_gym.process.cutting import thesis_beta
    from cnc_gym.process.materials import get_material, get_tool

    c45 = get_material("C45")
    tool = get_tool("thesis-d20")
    rake = tool.rake_angle
    omega, feed_mm, radius_mm = 200.0, 20.0, tool.geometry.radius / 1e-3
    shear_angle = np.pi / 4 - 0.5 * (np.arctan(c45.sliding_friction) - rake)  # eq. 5.24
    runs = []
    for dh in dh_cm:
        res = thesis_beta(c45, chip_area_mm2=feed_mm * dh * 10.0, spindle_speed=omega, radius_mm=radius_mm,
                          shear_angle=shear_angle, rake_angle=rake, time=times,
                          cutting_speed=omega * tool.geometry.radius)
        runs.append((dh, res))
    return omega, runs


def thesis_tests_figure(duration: float = 10.0):
    """Figs. 5.10-5.14: motor torque, beta, wear term, F_t and F_n over time for Tests 1-5."""
    plt = pyplot()
    t = np.linspace(0.0, duration, 501)
    omega, runs = thesis_tests(t)
    fig, axes = _test_grid(plt, len(runs))
    for row, (dh, res) in zip(axes, runs):
        row[0].plot(t, res.beta * omega)
        row[0].set_ylabel(f"Test {dh}: dh = {dh} cm\nC_m = beta*omega")
        row[1].plot(t, res.beta, color="tab:red")
        row[1].set_ylabel("beta (thesis units)")
        row[2].plot(t, res.wear_force, color="tab:green")
        row[2].set_ylabel("wear term 1.1 tool_wear F_t [N]")
        row[3].plot(t, res.tangential_force, label="F_t,wear")
        row[3].plot(t, res.normal_force, label="F_n,wear")
        row[3].set_ylabel("force [N]")
        row[3].legend(loc="upper left", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle("Thesis Tests 1-5 (omega = 200 rad/s, a = 20 mm, r = 10 mm) under the 'thesis' beta model "
                 "(eq. 5.42-5.46, Kronenberg exponent fixed)")
    fig.tight_layout()
    return fig


def plot_thesis_tests(path, duration: float = 10.0) -> Path:
    """``thesis_tests_figure`` as a PNG at ``path``."""
    return save_figure(thesis_tests_figure(duration), path)


#: Viscous friction of the spindle bearings [N m s/rad] for the physical beta figure: a drag
#: of 0.2 N m at 200 rad/s, the order of a machining-centre spindle's no-load loss (the
#: spindle preset of cnc_gym.machine.spindle will own this number).
BEARING_FRICTION = 1e-3


def physical_tests(times, depths_mm=(1, 2, 3, 4, 5), revolution_samples: int = 360):
    """The thesis's comparison at realistic conditions under the ``physical`` beta model.

    Ø20 mm carbide 4-flute end mill slotting C45 at omega = 200 rad/s (v_c = 120 m/min),
    f_z = 0.08 mm, a_p = 1..5 mm (the thesis's dh, in mm instead of cm); flank wear VB(t)
    from the steel wear law calibrated on the NASA data; torque and forces averaged over a
    revolution with the edge-point model at each time.
    """
    from cnc_gym.process.contact import ZMap, edge_cloud, engage_points, engagement_profile
    from cnc_gym.process.cutting import EdgeCoefficients, mechanistic_forces, physical_beta
    from cnc_gym.process.materials import get_material, get_tool
    from cnc_gym.process.wear import nasa_steel_wear

    tool = get_tool("carbide-4f-d20").geometry
    coeffs = EdgeCoefficients.for_material(get_material("C45"))
    law = nasa_steel_wear()
    omega, f_z = 200.0, 0.08e-3
    v_c = omega * tool.radius
    theta = np.linspace(0.0, 2 * np.pi / tool.flutes, revolution_samples, endpoint=False)
    zmap = ZMap.block(0.1, 0.06, 0.02, 0.1e-3)
    runs = []
    for a_p_mm in depths_mm:
        a_p = a_p_mm * 1e-3
        prof = engagement_profile(zmap, tool, [(0.05, 0.03)], [0.02 - a_p], [(1.0, 0.0)])
        eng = engage_points(prof, edge_cloud(tool, a_p, slices=20), np.full(theta.size, f_z), theta,
                            np.zeros(theta.size, int))
        vb = law.vb(times, v_c, f_z, a_p)
        torque, tangential, radial = (np.empty(len(times)) for _ in range(3))
        for k, wear in enumerate(vb):
            forces = mechanistic_forces(eng, coeffs, wear, tool.radius)
            torque[k], tangential[k], radial[k] = forces.torque.mean(), forces.tangential.mean(), forces.radial.mean()
        sharp = mechanistic_forces(eng, coeffs, 0.0, tool.radius).torque.mean()
        runs.append({
            "a_p_mm": a_p_mm, "vb": vb, "torque": torque, "tangential": tangential, "radial": radial,
            "beta": physical_beta(torque, omega, BEARING_FRICTION), "wear_torque": torque - sharp,
            "tool_life": float(law.tool_life(v_c, f_z, a_p)),
        })
    return omega, runs


def physical_tests_figure(duration: float = 3600.0):
    """Physical-model counterpart of Figs. 5.10-5.14 over an hour of cutting."""
    plt = pyplot()
    t = np.linspace(0.0, duration, 121)
    omega, runs = physical_tests(t)
    minutes = t / 60.0
    fig, axes = _test_grid(plt, len(runs))
    for row, run in zip(axes, runs):
        row[0].plot(minutes, run["torque"])
        row[0].set_ylabel(f"a_p = {run['a_p_mm']} mm\ntorque [N m]")
        row[1].plot(minutes, run["beta"], color="tab:red")
        row[1].set_ylabel("beta [N m s/rad]")
        ax = row[2]
        ax.plot(minutes, run["vb"] * 1e3, color="tab:green", label="VB [mm]")
        ax.axhline(0.3, color="k", lw=0.6, ls=":")
        ax.set_ylabel("VB [mm]")
        ax.set_ylim(0, 0.6)
        twin = ax.twinx()
        twin.plot(minutes, run["wear_torque"], color="tab:olive", ls="--")
        twin.set_ylabel("wear torque [N m]", color="tab:olive")
        row[3].plot(minutes, run["tangential"], label="F_t (sum dF_t)")
        row[3].plot(minutes, run["radial"], label="F_n (sum dF_r)")
        row[3].set_ylabel("force [N]")
        row[3].legend(loc="upper left", fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("cutting time [min]")
    fig.suptitle("Physical model: Ø20 mm carbide 4-flute slotting C45, 200 rad/s (120 m/min), f_z = 0.08 mm; "
                 "VB from the NASA-calibrated steel wear law")
    fig.tight_layout()
    return fig


def plot_physical_tests(path, duration: float = 3600.0) -> Path:
    """``physical_tests_figure`` as a PNG at ``path``."""
    return save_figure(physical_tests_figure(duration), path)


def cutting_figures(out_dir) -> list[Path]:
    """The ch. 5 figures (beta models) into ``out_dir``."""
    out_dir = Path(out_dir)
    return [plot_thesis_tests(out_dir / "thesis_tests.png"), plot_physical_tests(out_dir / "physical_tests.png")]


# --------------------------------------------------------------------------- ch. 5.5: the machine

def thesis_machine_run(spindle_speed: float):
    """Figs. 5.15-5.17: the Ø20 mm tool along the Table 4.1 trajectory into an inclined steel
    stock at ``spindle_speed``, with the thesis's beta model, through the spindle drive."""
    from cnc_gym.process.materials import get_material, get_tool
    from cnc_gym.shop.programs import thesis_program, thesis_stock
    from cnc_gym.sim.simulator import NOISELESS, MachiningSimulator, SimulationConfig
    from cnc_gym.machine.spindle import get_motor
    from cnc_gym.process.wear import nasa_steel_wear

    sim = MachiningSimulator(thesis_program(spindle_speed), thesis_stock(), get_tool("thesis-d20"), get_material("C45"),
                             nasa_steel_wear(), get_motor("thesis"), config=SimulationConfig(load_model="thesis"),
                             sensors=NOISELESS)
    return sim.run_pass(np.random.default_rng(0))


def thesis_machine_run_figure(spindle_speed: float):
    """Layout of Figs. 5.15-5.17: torque, beta, F_t and F_n, wear, contact, % tool used, dh."""
    plt = pyplot()
    res = thesis_machine_run(spindle_speed)
    t = res.t
    fig, axes = plt.subplots(4, 2, figsize=(12, 11), sharex=True)
    ax = axes.ravel()
    ax[0].plot(t, res.true_torque[0])
    ax[0].set_ylabel("motor torque [N m]")
    ax[1].plot(t, res.beta[0], color="tab:red")
    ax[1].set_ylabel("beta [N m s/rad]")
    ax[2].plot(t, res.tangential[0], label="F_t")
    ax[2].plot(t, res.normal[0], label="F_n")
    ax[2].set_ylabel("force [N]")
    ax[2].legend(loc="upper left", fontsize=8)
    ax[3].plot(t, res.vb[0] * 1e6, color="tab:green")
    ax[3].set_ylabel("VB [um]")
    ax[4].step(t, res.contact[0].astype(int), where="post", color="k")
    ax[4].set_ylabel("contact flag")
    ax[4].set_ylim(-0.1, 1.1)
    ax[5].plot(t, res.tool_life_used[0], color="tab:purple")
    ax[5].set_ylabel("tool life used [%]")
    ax[6].plot(t, res.depth[0] / CM, color="tab:brown")
    ax[6].set_ylabel("penetration dh [cm]")
    ax[7].plot(t, res.true_speed[0], color="tab:gray")
    ax[7].set_ylabel("spindle speed [rad/s]")
    for a in axes[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle(f"Thesis run, omega = {spindle_speed:.0f} rad/s: Ø20 mm tool along Table 4.1's line into an inclined "
                 "C45 stock, 'thesis' beta model (toy magnitudes)")
    fig.tight_layout()
    return fig


def plot_thesis_machine_run(path, spindle_speed: float) -> Path:
    """``thesis_machine_run_figure`` as a PNG at ``path``."""
    return save_figure(thesis_machine_run_figure(spindle_speed), path)


def physical_machine_run(max_passes: int = 2000, n_machines: int = 1):
    """The same 2-D program under the physical model at realistic conditions, run to failure:
    Ø20 mm carbide 4-flute, C45, a_p = 3 mm, f_z = 0.08 mm, 200 rad/s, a new part each pass."""
    from cnc_gym.process.contact import ZMap
    from cnc_gym.process.materials import get_material, get_tool
    from cnc_gym.shop.programs import THESIS_P_END, THESIS_P_START, feed_rate
    from cnc_gym.sim.simulator import MachiningProgram, MachiningSimulator, SensorModel
    from cnc_gym.machine.spindle import get_motor
    from cnc_gym.process.trajectory import Toolpath
    from cnc_gym.process.wear import nasa_steel_wear

    tool = get_tool("carbide-4f-d20")
    omega, depth, top = 200.0, 3e-3, 20e-3
    feed = feed_rate(0.08e-3, tool.geometry.flutes, omega)
    tp = Toolpath(start=(*THESIS_P_START, top - depth)).line_to((*THESIS_P_END, top - depth), feed=feed)
    program = MachiningProgram((tp,), omega, name="Table 4.1 line, realistic")
    stock = ZMap.block(6 * CM, 9 * CM, top, 0.2e-3, x0=7 * CM, y0=6 * CM)
    sim = MachiningSimulator(program, stock, tool, get_material("C45"), nasa_steel_wear(), get_motor("machining-centre"),
                             n_machines=n_machines, sensors=SensorModel())
    first = sim.run_pass(np.random.default_rng(7))
    run = sim.run_to_failure(np.random.default_rng(8), max_passes=max_passes, record_signals=False)
    last = sim.run_pass(np.random.default_rng(9))
    return first, run, last


def physical_machine_run_figure(result=None):
    """Torque and current over the tool's life; ``result`` = a physical_machine_run() output."""
    plt = pyplot()
    first, run, last = physical_machine_run() if result is None else result
    s = run.summaries
    cut_minutes = np.cumsum(s["cutting_time"][:, 0]) / 60.0
    fig, axes = plt.subplots(2, 2, figsize=(13, 8))
    ax = axes[0, 0]
    ax.plot(cut_minutes, s["mean_torque_in_cut"][:, 0], label="torque (sensed)")
    ax.set_xlabel("cutting time [min]")
    ax.set_ylabel("mean in-cut torque [N m]")
    twin = ax.twinx()
    twin.plot(cut_minutes, s["vb_end"][:, 0] * 1e3, color="tab:green")
    twin.set_ylabel("VB [mm]", color="tab:green")
    ax = axes[0, 1]
    ax.plot(cut_minutes, s["mean_current_in_cut"][:, 0], color="tab:orange")
    ax.set_xlabel("cutting time [min]")
    ax.set_ylabel("mean in-cut current [A]")
    for ax, res, label in ((axes[1, 0], first, "new tool"), (axes[1, 1], last, "worn tool (VB >= 0.3 mm)")):
        window = (res.t > 2.0) & (res.t < 2.1)
        ax.plot(res.t[window], res.torque[0, window], lw=0.8, label="torque [N m]")
        ax.plot(res.t[window], res.current[0, window], lw=0.8, label="current [A]")
        ax.set_title(f"{label}: 0.1 s of the pass at 5 kHz (VB {res.vb[0, -1] * 1e3:.2f} mm)")
        ax.set_xlabel("t [s]")
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle("Physical model: Table 4.1's line in C45, Ø20 mm carbide 4-flute, a_p 3 mm, f_z 0.08 mm, "
                 "200 rad/s, run to failure (one new part per pass)")
    fig.tight_layout()
    return fig


def plot_physical_machine_run(path, result=None) -> Path:
    """``physical_machine_run_figure`` as a PNG at ``path``."""
    return save_figure(physical_machine_run_figure(result), path)


def simulation_figures(out_dir, physical_result=None) -> list[Path]:
    """Figs. 5.15-5.17 and the physical run to failure into ``out_dir``."""
    out_dir = Path(out_dir)
    paths = [plot_thesis_machine_run(out_dir / f"thesis_run_{w}.png", float(w)) for w in (200, 300, 400)]
    paths.append(plot_physical_machine_run(out_dir / "physical_run.png", physical_result))
    return paths


def render_machine(sim, last=None, width_px: int = 640, height_px: int = 320) -> np.ndarray:
    """RGB image (H, W, 3) uint8 of machine 0: the stock's height map with the pass's tool
    path, and the last pass's torque trace (for ``render_mode="rgb_array"``)."""
    plt = pyplot()
    fig, (ax_map, ax_sig) = plt.subplots(1, 2, figsize=(width_px / 80, height_px / 80), dpi=80)
    z = sim.zmap
    extent = (z.x0 * 1e3, (z.x0 + z.shape[0] * z.resolution) * 1e3, z.y0 * 1e3, (z.y0 + z.shape[1] * z.resolution) * 1e3)
    ax_map.imshow(z.heights[0].T * 1e3, origin="lower", extent=extent, cmap="viridis", aspect="auto")
    path = sim.program.passes[0].position(np.linspace(0.0, sim.program.passes[0].duration, 200))
    ax_map.plot(path[:, 0] * 1e3, path[:, 1] * 1e3, "w-", lw=1)
    ax_map.set_title("stock height [mm] and tool path", fontsize=8)
    ax_map.set_xlabel("x [mm]", fontsize=7)
    ax_map.set_ylabel("y [mm]", fontsize=7)
    if last is not None:
        ax_sig.plot(last.t, last.torque[0], lw=0.5)
    ax_sig.set_title("spindle torque of the last pass [N m]", fontsize=8)
    ax_sig.set_xlabel("t [s]", fontsize=7)
    for ax in (ax_map, ax_sig):
        ax.tick_params(labelsize=6)
    fig.tight_layout()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image


def shop_and_clean_pass(scenario: str = "steel-slot", vb: float = 0.1e-3, seed: int = 3):
    """One pass of the same tool (VB ``vb``) under ``realism="clean"`` and ``"shop"``: the
    shop tool draws its nuisances from ``seed`` (runout, edge coefficients, sensor chain), its
    spindle is an hour warm and one flute is chipped. Returns (clean, shop) PassResults."""
    from cnc_gym.effects.realism import REALISMS, draw_tool
    from cnc_gym.shop.scenarios import build_simulator, episode, get_scenario

    sc = get_scenario(scenario)
    shop = REALISMS["shop"]
    rng = np.random.default_rng(seed)
    draws = draw_tool(shop, rng, ("torque", "speed", "current"))
    results = []
    for realism, tool in (("clean", None), ("shop", draws)):
        ep = episode(sc, initial_vb=vb, tool=tool or episode(sc).tool, realism=realism)
        sim = build_simulator(sc, [ep], realism=realism)
        if realism == "shop":
            sim.state.thermal[0, 2] = 0.9 * draws.thermal_rise  # about an hour warm
            sim.state.flute_wear[0, 1] = 40e-6  # one chipped flute
        results.append(sim.run_pass([np.random.default_rng(seed)]))
    return results[0], results[1]


def shop_pass_figure(scenario: str = "steel-slot"):
    """A ``shop`` pass next to a ``clean`` one: torque and current over the pass (idle,
    entry, cut, exit) and a zoom on three revolutions of the cut (runout and a chipped flute:
    the once-per-revolution pattern; clean: four equal teeth)."""
    clean, shop = shop_and_clean_pass(scenario)
    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(13, 6.5))
    cut = np.flatnonzero(clean.contact[0])
    mid = cut[cut.size // 2]
    omega = float(clean.true_speed[0, mid])
    rev = int(round(2 * np.pi / omega / (clean.t[1] - clean.t[0])))
    zoom = slice(mid, mid + 3 * rev)
    for col, (name, unit) in enumerate((("torque", "N m"), ("current", "A"))):
        ax, az = axes[0, col], axes[1, col]
        for res, label, color in ((clean, "clean", "C0"), (shop, "shop", "C3")):
            ax.plot(res.t, res.signal(name)[0], color=color, lw=0.4, label=label, alpha=0.8)
            az.plot(res.t[zoom] * 1e3, res.signal(name)[0, zoom], color=color, lw=1.0, label=label)
        ax.axvspan(clean.t[cut[0]], clean.t[cut[-1]], color="0.9", zorder=0, label="tool engaged")
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"sensed {name} [{unit}]")
        ax.set_title(f"{name} over one pass: idle / entry / cut / exit")
        az.set_xlabel("t [ms]")
        az.set_ylabel(f"sensed {name} [{unit}]")
        az.set_title(f"three spindle revolutions in the cut ({name})")
        ax.legend(fontsize=8, loc="upper right")
        az.legend(fontsize=8, loc="upper right")
    fig.suptitle(f"{scenario}, VB 0.1 mm: realism='clean' vs 'shop' (runout, edge spread, warm spindle, "
                 f"a chipped flute, sensor gain/offset)")
    fig.tight_layout()
    return fig


def plot_shop_pass(path, scenario: str = "steel-slot") -> Path:
    """``shop_pass_figure`` as a PNG at ``path``."""
    return save_figure(shop_pass_figure(scenario), path)


# --------------------------------------------------------------------------- G-code parts

def machine_gcode_part(program, stock=None, base: str = "job-shop", seed: int = 0):
    """One part of G-code ``program`` (a file or a part-library name) cut on ``base``'s
    machine and tool (``scenarios.gcode_scenario``, realism "clean"): (scenario, toolpath,
    the machined height map (nx, ny) [m], the PassResult)."""
    from cnc_gym.shop.scenarios import build_simulator, episode, gcode_scenario, get_scenario

    sc = gcode_scenario(get_scenario(base), program, stock)
    sim = build_simulator(sc, [episode(sc)])
    result = sim.run_pass([np.random.default_rng(seed)])
    return sc, sc.program().passes[0], sim.zmap.heights[0].copy(), result


def _draw_toolpath(ax, toolpath, label: bool = True) -> None:
    """Rapids dashed, feed moves solid (the tool centre, mm)."""
    for seg in toolpath.segments:
        path = seg.trajectory.path
        s = np.linspace(0.0, path.length, max(2, int(path.length / 2e-4)))
        xy = path.point(s)[:, :2] * 1e3
        if seg.kind == "cut":
            ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:red", lw=1.4)
        else:
            ax.plot(xy[:, 0], xy[:, 1], "--", color="0.45", lw=0.9)
    if label:
        ax.plot([], [], "-", color="tab:red", label="feed (G1/G2/G3)")
        ax.plot([], [], "--", color="0.45", label="rapid (G0)")


def gcode_parts_figure(programs=None, stock=None, base: str = "job-shop"):
    """Each G-code program (default: the part library) in two panels: its toolpath over
    the stock outline (rapids dashed, feed moves solid) and the stock's height map after one
    part (depth below the stock top)."""
    from cnc_gym.shop.programs import parts

    plt = pyplot()
    programs = list(parts()) if programs is None else list(programs)
    fig, axes = plt.subplots(2, len(programs), figsize=(3.6 * len(programs), 7.0), squeeze=False)
    for k, program in enumerate(programs):
        sc, toolpath, heights, result = machine_gcode_part(program, stock, base)
        length, width, top = sc.length * 1e3, sc.width * 1e3, sc.top * 1e3
        ax = axes[0, k]
        ax.add_patch(plt.Rectangle((0, 0), length, width, fill=True, color="0.9", ec="0.3"))
        _draw_toolpath(ax, toolpath, label=k == 0)
        ax.set(title=f"{Path(str(program)).stem}: toolpath", xlabel="x [mm]", ylabel="y [mm]", aspect="equal")
        if k == 0:
            ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
        ax = axes[1, k]
        depth = (top - heights * 1e3).T  # (ny, nx), mm below the top
        im = ax.imshow(depth, origin="lower", extent=(0, length, 0, width), cmap="viridis", vmin=0.0)
        removed = float(result.removed_volume[0]) * 1e9
        ax.set(title=f"machined: {removed:.0f} mm³ removed", xlabel="x [mm]", ylabel="y [mm]")
        fig.colorbar(im, ax=ax, shrink=0.8, label="depth below the top [mm]")
    fig.suptitle(f"G-code parts on {base}'s machine and tool (one part each)")
    fig.tight_layout()
    return fig


def plot_gcode_parts(path, programs=None, stock=None, base: str = "job-shop") -> Path:
    """``gcode_parts_figure`` as a PNG at ``path``."""
    return save_figure(gcode_parts_figure(programs, stock, base), path)


def plot_main(argv=None) -> Path:
    """``cnc-gym plot PART.nc [...]``: the toolpath over the stock and the machined height map."""
    import argparse

    parser = argparse.ArgumentParser(prog="cnc-gym plot", description=plot_main.__doc__.split(":")[1].strip())
    parser.add_argument("programs", nargs="+", help="G-code files or part-library names (cnc_gym/shop/parts)")
    parser.add_argument("--stock", default=None, help="length,width,height of the block in mm (default: the base's)")
    parser.add_argument("--base", default="job-shop", help="scenario whose machine, tool and material cut it")
    parser.add_argument("--out", default="gcode_part.png", help="PNG to write")
    args = parser.parse_args(argv)
    stock = None
    if args.stock:
        try:
            stock = tuple(float(v) * 1e-3 for v in args.stock.split(","))
        except ValueError:
            parser.error(f"--stock must be length,width,height in mm, got {args.stock!r}")
    out = plot_gcode_parts(args.out, args.programs, stock, args.base)
    print(f"wrote {out}")
    return out
