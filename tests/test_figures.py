"""The ch. 3-4 figures are produced as real PNG files (the demo: tests/test_demo.py)."""

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from cnc_gym import figures  # noqa: E402


def test_kinematics_figures_are_png(tmp_path):
    paths = figures.kinematics_figures(tmp_path)
    assert sorted(p.name for p in paths) == ["clik_circle.png", "clik_line.png", "workpiece_poses.png"]
    for path in paths:
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    assert not list(tmp_path.glob("*.png.*")) and not list(tmp_path.glob("tmp*"))  # atomic writes leave nothing


def test_cutting_figures_are_png(tmp_path):
    paths = figures.cutting_figures(tmp_path)
    assert sorted(p.name for p in paths) == ["physical_tests.png", "thesis_tests.png"]
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 50_000


@pytest.mark.slow
def test_simulation_figures_are_png(tmp_path):
    paths = figures.simulation_figures(tmp_path)
    assert sorted(p.name for p in paths) == ["physical_run.png", "thesis_run_200.png", "thesis_run_300.png",
                                             "thesis_run_400.png"]
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 50_000


def test_clik_offset_converges():
    t, pos, vel, res = figures.track_in_xz(figures.thesis_line(), dt=1e-3, gain=50.0, offset=(2e-3, -1e-3))
    assert np.linalg.norm(res.error[0]) == pytest.approx(np.hypot(2e-3, 1e-3))
    cruise = (t > 0.9) & (t < 1.5)  # past the transient, before the deceleration
    assert np.abs(res.error[cruise]).max() < 1e-9
