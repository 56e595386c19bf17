"""Figures of the cutting chapter (thesis Figs. 5.10-5.13): the thesis's and the physical
model's cutting tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cnc_gym.viz.base import pyplot, save_figure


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
