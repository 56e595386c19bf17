"""Figures of the kinematics and trajectory chapters (thesis Figs. 3.8-3.11, 4.19-4.24): CLIK
along Table 4.1's paths and the workpiece chain's poses.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cnc_gym.machine.kinematics import (
    TABLE_3_3_VERTICES,
    CLIKResult,
    DHChain,
    clik,
    thesis_workpiece_chain,
    tool_chain,
    workpiece_points_in_base,
)
from cnc_gym.process.trajectory import CircularPath, LinearPath, Trajectory
from cnc_gym.viz.base import CM, pyplot, save_figure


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
