"""Figures of the kinematics and trajectory chapters (thesis Figs. 3.8-3.11, 4.19-4.24).

matplotlib is imported lazily (the ``plot`` extra); every ``plot_*`` function writes a PNG
atomically (temporary file, then rename) and returns its path. Each draws with its
``*_figure`` twin, which returns the matplotlib Figure unsaved (what tests/test_figures.py
inspects: the axes, their lines and the data drawn).

Modules: ``base`` (matplotlib, the PNG writer), ``kinematics`` (ch. 3-4), ``cutting`` and
``simulation`` (ch. 5, a shop-floor pass, the envs' render frame), ``gcode`` (G-code parts,
``cnc-gym plot``). This module gathers their names (cnc-gym 0.3's ``cnc_gym.figures``).
"""

from cnc_gym.machine.kinematics import thesis_workpiece_chain  # noqa: F401 (its figures use it)
from cnc_gym.viz.base import CM, pyplot, save_figure
from cnc_gym.viz.kinematics import (
    POSE_CASES,
    clik_figure,
    kinematics_figures,
    plot_clik,
    plot_workpiece_poses,
    surface_grid,
    thesis_circle,
    thesis_line,
    track_in_xz,
    workpiece_poses_figure,
)
from cnc_gym.viz.cutting import (
    BEARING_FRICTION,
    cutting_figures,
    physical_tests,
    physical_tests_figure,
    plot_physical_tests,
    plot_thesis_tests,
    thesis_tests,
    thesis_tests_figure,
)
from cnc_gym.viz.simulation import (
    physical_machine_run,
    physical_machine_run_figure,
    plot_physical_machine_run,
    plot_shop_pass,
    plot_thesis_machine_run,
    render_machine,
    shop_and_clean_pass,
    shop_pass_figure,
    simulation_figures,
    thesis_machine_run,
    thesis_machine_run_figure,
)
from cnc_gym.viz.gcode import gcode_parts_figure, machine_gcode_part, plot_gcode_parts, plot_main

__all__ = [
    "CM",
    "pyplot",
    "save_figure",
    "POSE_CASES",
    "clik_figure",
    "kinematics_figures",
    "plot_clik",
    "plot_workpiece_poses",
    "surface_grid",
    "thesis_circle",
    "thesis_line",
    "track_in_xz",
    "workpiece_poses_figure",
    "BEARING_FRICTION",
    "cutting_figures",
    "physical_tests",
    "physical_tests_figure",
    "plot_physical_tests",
    "plot_thesis_tests",
    "thesis_tests",
    "thesis_tests_figure",
    "physical_machine_run",
    "physical_machine_run_figure",
    "plot_physical_machine_run",
    "plot_shop_pass",
    "plot_thesis_machine_run",
    "render_machine",
    "shop_and_clean_pass",
    "shop_pass_figure",
    "simulation_figures",
    "thesis_machine_run",
    "thesis_machine_run_figure",
    "gcode_parts_figure",
    "machine_gcode_part",
    "plot_gcode_parts",
    "plot_main",
]
