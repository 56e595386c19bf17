"""Main demo: the shipped wear EKF estimates one tool's state of health on ``CNCMill-v0``.

    python -m cnc_gym.demo [--scenario steel-slot] [--realism shop] [--seed 0] [--out PATH]
                           [--all-figures]
    cnc-gym demo ...        (the same)

One tool life (by default steel-slot under ``realism="shop"``: a Ø20 mm carbide end mill
slotting C45, every sample at 5 kHz, randomized tool, material and sensor chain, and the
shop-floor nuisances of ``cnc_gym.effects.realism``) is run to its wear limit. After every pass the
observation -- the 28 pass features of spindle torque, speed and current, the programmed
conditions and the engaged cutting time -- is fed to two estimators that know only the nominal
machine and the published spreads (``EstimatorContext.from_env``, an
``EstimatorContext``):

* **EKF** -- ``cnc_gym.agents.ekf.WearEKF``, the shipped honest filter (the nominal wear law
  and the simulator's own pass physics, every published shop spread covered), with its SOH
  standard deviation: a 90 % band of +-1.645 soh_std;
* **prior** -- ``cnc_gym.agents.baselines.TaylorPrior``, the open-loop nominal wear law over the
  observed cutting time (no sensor), with its band from the tool-to-tool wear-rate spread.

The env's ``info`` (the hidden true VB) is read only to draw and score the truth; neither
estimator sees it. Prints a table every ~10 % of the life (pass, true VB, EKF VB +- its 90 %
half-width, prior VB +- its half-width, in µm), then each estimator's VB RMSE [µm] and 90 %
coverage, and writes a PNG (``cnc_gym_demo.png`` in the current folder; ``--out`` names a
.png file or a folder to write it in): SOH over the life with both bands and the truth, and
the VB error [µm] of each estimate.

The default life (steel-slot, shop, seed 0: 326 passes) takes about 30 s here (2 cores; ~8 s
more on a fresh install while numba compiles its kernels). It is one tool: averaged over the
benchmark's shop lives the EKF's VB RMSE is 11 µm and the prior's 27 µm
(``benchmarks/results/soh.md``), and on a tool that happens to wear at the nominal rate the
prior can win (seed 1). ``--all-figures`` also writes the thesis chapters' figures (kinematics,
beta models, machine runs) beside the PNG.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

import cnc_gym  # noqa: F401  (registers the envs)

Z_90 = 1.6449  # a two-sided 90 % interval is +-Z_90 sigma
from cnc_gym.shop.scenarios import SCENARIOS

#: The PNG's name when ``--out`` is a folder or not given.
FIGURE_NAME = "cnc_gym_demo.png"
#: Table rows: every this share of the life.
TABLE_STEP = 0.1
UM = 1e6


@dataclass(frozen=True)
class DemoLife:
    """One tool life and both estimators' tracks, per pass t = 1..T (VB and half-widths [m])."""

    scenario: str
    realism: str
    seed: int
    vb_limit: float
    cut_time: np.ndarray  # engaged cutting time at the pass's end [s] (observed)
    true_vb: np.ndarray  # from info: the truth line and the scores only
    ekf_vb: np.ndarray
    ekf_half: np.ndarray  # 90 % half-width: Z_90 soh_std vb_limit
    prior_vb: np.ndarray
    prior_half: np.ndarray
    batch_passes: int | None = None  # published material-batch size (shop), for the figure's marks

    @property
    def passes(self) -> int:
        return int(self.true_vb.size)

    def rmse_um(self, estimate: np.ndarray) -> float:
        return float(np.sqrt(np.mean((estimate - self.true_vb) ** 2)) * UM)

    def coverage(self, estimate: np.ndarray, half: np.ndarray) -> float:
        """Share of passes whose true VB lies in estimate +- half."""
        return float(np.mean(np.abs(self.true_vb - estimate) <= half))

    def summary(self) -> dict:
        return {"passes": self.passes,
                "ekf_rmse_um": self.rmse_um(self.ekf_vb), "prior_rmse_um": self.rmse_um(self.prior_vb),
                "ekf_coverage_90": self.coverage(self.ekf_vb, self.ekf_half),
                "prior_coverage_90": self.coverage(self.prior_vb, self.prior_half)}


def run_life(scenario: str = "steel-slot", realism: str = "shop", seed: int = 0) -> DemoLife:
    """One tool life of ``CNCMill-v0``: every pass's observation to a ``WearEKF`` and a
    ``TaylorPrior`` (the estimator context only); the EKF's SOH is the env's action."""
    # the agents sit above the envs: imported where they are used (cnc_gym does not import them)
    from cnc_gym.agents.baselines import EstimatorContext, TaylorPrior
    from cnc_gym.agents.ekf import WearEKF

    env = gym.make("CNCMill-v0", scenario=scenario, realism=realism)
    context = EstimatorContext.from_env(env)  # the nominal knowledge and the observation's layout
    cut_time = context.layout.index("cutting_time")
    ekf, prior = WearEKF(), TaylorPrior()
    try:
        obs, _ = env.reset(seed=seed)
        ekf.reset(context, first_observation=obs)
        prior.reset(context, first_observation=obs)
        action = np.ones(1, np.float32)
        rows, truth = [], []
        while True:
            obs, _, terminated, truncated, info = env.step(action)
            truth.append(float(info["vb"]))  # the truth line; no estimator is given info
            ekf.update(obs)
            prior.update(obs)
            e, p = ekf.estimate(), prior.estimate()
            rows.append((float(obs[cut_time]), e.vb, e.soh_std, p.vb, p.soh_std))
            action = np.array([2.0 * np.clip(e.soh, 0.0, 1.0) - 1.0], np.float32)  # the next pass's estimate
            if terminated or truncated:
                break
    finally:
        env.close()
    cut, ekf_vb, ekf_std, prior_vb, prior_std = (np.array(c, dtype=float) for c in zip(*rows))
    limit = context.vb_limit
    material = context.realism.material
    return DemoLife(scenario, str(realism), int(seed), float(limit), cut, np.array(truth), ekf_vb,
                    Z_90 * ekf_std * limit, prior_vb, Z_90 * prior_std * limit,
                    material.batch_parts if material.enabled else None)


def table(life: DemoLife) -> str:
    """The printed table: a row every ~``TABLE_STEP`` of the life, then the scores."""
    rows = np.unique(np.round(np.linspace(0, life.passes - 1, int(round(1 / TABLE_STEP)) + 1)).astype(int))
    lines = [f"{'pass':>6}{'life':>6}{'true VB':>10}{'EKF VB (90 %)':>19}{'prior VB (90 %)':>19}   [µm]"]
    for i in rows:
        lines.append(f"{i + 1:>6}{(i + 1) / life.passes:>6.0%}{life.true_vb[i] * UM:>10.1f}"
                     f"{life.ekf_vb[i] * UM:>11.1f} ± {life.ekf_half[i] * UM:>5.1f}"
                     f"{life.prior_vb[i] * UM:>11.1f} ± {life.prior_half[i] * UM:>5.1f}")
    s = life.summary()
    lines.append(f"VB RMSE: EKF {s['ekf_rmse_um']:.1f} µm, prior {s['prior_rmse_um']:.1f} µm;  "
                 f"90 % coverage: EKF {s['ekf_coverage_90']:.0%}, prior {s['prior_coverage_90']:.0%}")
    return "\n".join(lines)


def plot(life: DemoLife, path) -> Path:
    """SOH over the life (truth, EKF and prior with their 90 % bands) and each estimate's VB
    error [µm] with its band, as a PNG written atomically (``figures.save_figure``)."""
    from cnc_gym.viz.figures import pyplot, save_figure

    plt = pyplot()
    s = life.summary()
    t = np.arange(1, life.passes + 1)
    lim = life.vb_limit
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True, height_ratios=(3, 2))
    ekf_c, prior_c = "C0", "C1"
    for vb, half, color, label, alpha in ((life.prior_vb, life.prior_half, prior_c, "Taylor prior (no sensor)", 0.18),
                                          (life.ekf_vb, life.ekf_half, ekf_c, "EKF (torque features)", 0.3)):
        rmse = life.rmse_um(vb)
        top.fill_between(t, 1 - (vb + half) / lim, 1 - (vb - half) / lim, color=color, alpha=alpha, lw=0,
                         label=f"{label}: 90 % band")
        top.plot(t, 1 - vb / lim, color=color, lw=1.8, label=f"{label}: SOH, VB RMSE {rmse:.1f} µm")
        bottom.fill_between(t, -half * UM, half * UM, color=color, alpha=alpha, lw=0)
        bottom.plot(t, (vb - life.true_vb) * UM, color=color, lw=1.5, label=f"{label}")
    top.plot(t, 1 - life.true_vb / lim, color="k", lw=1.2, ls="--", label="truth (hidden from both)")
    top.axhline(0.0, color="0.5", lw=0.8)
    top.set_ylabel("SOH = 1 - VB / VB$_{lim}$")
    top.set_ylim(-0.05, 1.05)
    top.legend(loc="upper right", fontsize=9, framealpha=0.9)
    top.set_title(f"CNCMill-v0: {life.scenario}, realism {life.realism}, seed {life.seed}: one tool, "
                  f"{life.passes} passes to VB$_{{lim}}$ = {lim * UM:.0f} µm\n"
                  f"EKF 90 % band covers the truth on {s['ekf_coverage_90']:.0%} of passes "
                  f"(prior's: {s['prior_coverage_90']:.0%})", fontsize=11)
    bottom.axhline(0.0, color="k", lw=1.0, ls="--")
    bottom.set_ylabel("VB estimate - true VB [µm]\n(shaded: 90 % band)")
    bottom.set_xlabel("pass")
    bottom.set_xlim(1, life.passes)
    if life.batch_passes:  # a new batch of blanks (one blank per pass): the cutting level steps
        for k, x in enumerate(range(life.batch_passes + 1, life.passes + 1, life.batch_passes)):
            bottom.axvline(x, color="0.45", lw=0.8, ls=":",
                           label=f"new material batch (every {life.batch_passes} passes)" if k == 0 else None)
    bottom.legend(loc="upper left", fontsize=9, framealpha=0.9)
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def figure_path(out: str | None) -> Path:
    """``--out``: a .png file, or a folder for ``FIGURE_NAME``; the current folder if None."""
    if out is None:
        return Path(FIGURE_NAME)
    path = Path(out)
    return path if path.suffix.lower() == ".png" else path / FIGURE_NAME


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0].replace("``", ""))
    parser.add_argument("--scenario", default="steel-slot", choices=sorted(SCENARIOS),
                        help="CNCMill-v0 scenario (default steel-slot)")
    parser.add_argument("--realism", default="shop", choices=("shop", "clean"),
                        help="shop-floor nuisances (default shop) or none (clean)")
    parser.add_argument("--seed", type=int, default=0, help="env reset seed: which tool (default 0)")
    parser.add_argument("--out", default=None,
                        help=f"PNG file, or folder for {FIGURE_NAME} (default: {FIGURE_NAME} in the current folder)")
    parser.add_argument("--all-figures", action="store_true",
                        help="also write the thesis chapters' figures beside the PNG")
    args = parser.parse_args(argv)

    start = time.perf_counter()
    life = run_life(args.scenario, args.realism, args.seed)
    print(f"CNCMill-v0 {args.scenario}, realism {args.realism}, seed {args.seed}: one tool, {life.passes} passes, "
          f"{life.cut_time[-1] / 60:.1f} min of cutting to VB_lim = {life.vb_limit * UM:.0f} µm "
          f"({time.perf_counter() - start:.0f} s)")
    print(table(life))
    path = figure_path(args.out)
    print(f"wrote {plot(life, path)}")
    if args.all_figures:
        from cnc_gym.viz import figures

        out = path.parent
        for p in figures.kinematics_figures(out) + figures.cutting_figures(out) + figures.simulation_figures(out):
            print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
