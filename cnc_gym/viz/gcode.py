"""Figures of G-code parts (``cnc-gym plot``): each part's toolpath over its stock and the
height map the simulator leaves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cnc_gym.viz.base import pyplot, save_figure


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
