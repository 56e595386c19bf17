"""Figures of the machine runs (thesis Figs. 5.14-5.17) and of a shop-floor pass, and the
environments' ``render`` frame (``render_machine``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cnc_gym.viz.base import CM, pyplot, save_figure


def thesis_machine_run(spindle_speed: float):
    """Figs. 5.15-5.17: the Ø20 mm tool along the Table 4.1 trajectory into an inclined steel
    stock at ``spindle_speed``, with the thesis's beta model, through the spindle drive."""
    from cnc_gym.machine.spindle import get_motor
    from cnc_gym.process.materials import get_material, get_tool
    from cnc_gym.process.wear import nasa_steel_wear
    from cnc_gym.shop.programs import thesis_program, thesis_stock
    from cnc_gym.sim.simulator import NOISELESS, MachiningSimulator, SimulationConfig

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
    from cnc_gym.machine.spindle import get_motor
    from cnc_gym.process.contact import ZMap
    from cnc_gym.process.materials import get_material, get_tool
    from cnc_gym.process.trajectory import Toolpath
    from cnc_gym.process.wear import nasa_steel_wear
    from cnc_gym.shop.programs import THESIS_P_END, THESIS_P_START, feed_rate
    from cnc_gym.sim.simulator import MachiningProgram, MachiningSimulator, SensorModel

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
