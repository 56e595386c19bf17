"""The main demo (cnc_gym/demo.py): the shipped EKF beats the open-loop prior on the demo's
tool life, its 90 % band covers the truth, and the figure is a real, non-blank PNG."""

import contextlib
import io
import re
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("filterpy")

from cnc_gym import demo  # noqa: E402


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    """``python -m cnc_gym.demo --out FOLDER``: the README's demo, the default life (~35 s)."""
    out = tmp_path_factory.mktemp("demo")
    buffer = io.StringIO()  # capsys is function-scoped: capture by hand
    with contextlib.redirect_stdout(buffer):
        assert demo.main(["--out", str(out)]) == 0
    return out, buffer.getvalue()


def scores(text: str) -> dict:
    rmse = re.search(r"VB RMSE: EKF ([\d.]+) µm, prior ([\d.]+) µm", text)
    cover = re.search(r"90 % coverage: EKF (\d+)%, prior (\d+)%", text)
    assert rmse and cover, text
    return {"ekf_rmse": float(rmse[1]), "prior_rmse": float(rmse[2]),
            "ekf_coverage": int(cover[1]) / 100, "prior_coverage": int(cover[2]) / 100}


@pytest.mark.slow
def test_demo_ekf_beats_the_prior_on_the_demo_life(default_run):
    _, text = default_run
    assert "steel-slot, realism shop, seed 0: one tool" in text
    s = scores(text)
    assert s["ekf_rmse"] < 0.5 * s["prior_rmse"]  # 3.2 vs 16.8 µm when written
    assert s["ekf_rmse"] < 10.0
    assert s["ekf_coverage"] >= 0.9  # the 90 % band covers most of the truth (100 % when written)
    # the table: a row every ~10 % of the life, the truth rising to VB_lim (300 µm)
    rows = [line.split() for line in text.splitlines() if re.match(r"\s+\d+\s+\d+%", line)]
    assert len(rows) == 11
    passes = [int(r[0]) for r in rows]
    true_vb = np.array([float(r[2]) for r in rows])
    ekf_vb, ekf_half = np.array([float(r[3]) for r in rows]), np.array([float(r[5]) for r in rows])
    assert passes[0] == 1 and passes == sorted(passes) and passes[-1] > 100
    assert np.all(np.diff(true_vb) > 0) and 290 < true_vb[-1] < 330
    assert np.all(np.abs(ekf_vb - true_vb) <= ekf_half)  # every printed row inside the EKF's band
    assert np.all(ekf_half > 0)


@pytest.mark.slow
def test_demo_writes_a_readable_png(default_run):
    out, text = default_run
    path = out / demo.FIGURE_NAME
    assert f"wrote {path}" in text
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000
    assert not [p for p in out.iterdir() if p.name != demo.FIGURE_NAME]  # atomic write: no temporary left

    from matplotlib.image import imread

    rgb = imread(path)[..., :3]
    assert rgb.shape[0] > 600 and rgb.shape[1] > 900
    assert (rgb.min(axis=-1) < 0.9).mean() > 0.1  # not blank: lines, bands, text
    colors = (rgb * 255).round().astype(int)
    for r, g, b in ((31, 119, 180), (255, 127, 14)):  # the EKF's (C0) and the prior's (C1) lines
        assert np.any((np.abs(colors - (r, g, b)) <= 4).all(axis=-1))


def test_figure_path():
    assert demo.figure_path(None) == demo.Path(demo.FIGURE_NAME)
    assert demo.figure_path("figures") == demo.Path("figures") / demo.FIGURE_NAME
    assert demo.figure_path("x/life.png") == demo.Path("x/life.png")


def test_table_and_plot_of_a_small_life(tmp_path, monkeypatch):
    """Shape of the outputs on a hand-made life (fast): scores from the arrays; the figure
    draws the life's numbers (caught on its way to ``figures.save_figure``), a non-blank PNG."""
    n = 40
    truth = np.linspace(1e-6, 300e-6, n)
    life = demo.DemoLife("steel-slot", "shop", 7, 300e-6, np.arange(1, n + 1) * 5.0, truth,
                         truth + 2e-6, np.full(n, 5e-6), truth * 0.9, np.full(n, 1e-6), 10)
    s = life.summary()
    assert s["ekf_rmse_um"] == pytest.approx(2.0) and s["ekf_coverage_90"] == 1.0
    assert s["prior_rmse_um"] == pytest.approx(np.sqrt(np.mean((0.1 * truth) ** 2)) * 1e6)
    assert s["prior_coverage_90"] == pytest.approx(np.mean(0.1 * truth <= 1e-6))
    text = demo.table(life)
    assert len(text.splitlines()) == 1 + 11 + 1 and "EKF 2.0 µm" in text
    from _png import assert_png_drawn
    from cnc_gym.viz import figures

    drawn, save = [], figures.save_figure
    monkeypatch.setattr(figures, "save_figure", lambda fig, path: drawn.append(fig) or save(fig, path))
    path = demo.plot(life, tmp_path / "small.png")
    assert_png_drawn(path, min_size=(600, 900))
    (fig,) = drawn
    top, bottom = fig.axes
    lines = {line.get_label(): np.asarray(line.get_ydata(), float) for line in top.lines}
    np.testing.assert_allclose(lines["truth (hidden from both)"], 1 - truth / 300e-6)
    ekf = next(v for k, v in lines.items() if k.startswith("EKF (torque features): SOH, VB RMSE 2.0 µm"))
    prior = next(v for k, v in lines.items() if k.startswith("Taylor prior (no sensor): SOH"))
    np.testing.assert_allclose(ekf, 1 - (truth + 2e-6) / 300e-6)
    np.testing.assert_allclose(prior, 1 - 0.9 * truth / 300e-6)
    errors = {line.get_label(): np.asarray(line.get_ydata(), float) for line in bottom.lines}
    np.testing.assert_allclose(errors["EKF (torque features)"], 2.0)  # VB error [µm]
    np.testing.assert_allclose(errors["Taylor prior (no sensor)"], -0.1 * truth * 1e6)
    assert len(top.collections) == len(bottom.collections) == 2  # the two 90 % bands, on both panels
    batches = [line for line in bottom.lines if line.get_linestyle() == ":"]
    assert [float(line.get_xdata()[0]) for line in batches] == [11.0, 21.0, 31.0]  # a new batch every 10 passes


@pytest.mark.slow
def test_demo_imports_no_torch_and_nothing_imports_the_demo():
    code = ("import sys, cnc_gym, cnc_gym.agents.baselines, cnc_gym.agents.ekf, cnc_gym.agents.belief\n"
            "assert 'cnc_gym.demo' not in sys.modules, 'the package or the agents import the demo'\n"
            "import cnc_gym.demo\n"
            "heavy = [m for m in ('torch', 'stable_baselines3', 'matplotlib') if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
