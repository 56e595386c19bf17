"""The SOH benchmark's tool lives and tracks: the seed layout of the recordings (``tool_seed``),
the recorded lives (``_tools``, from a ``--cache`` folder when there), an estimator replayed
over a life (``track``) and its per-tool metrics (``tool_metrics``: ``TOOL_METRICS``)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cnc_gym import metrics
from cnc_gym.agents.baselines import EstimatorContext
from cnc_gym.agents.ekf import ClairvoyantEKF, ToolTruth
from cnc_gym.agents.episodes import ToolLife, ToolSet, record_tools
from cnc_gym.effects.realism import Realism, get_realism

TRAIN_SEED, TEST_SEED, ROBUST_SEED = 10_000, 20_000, 30_000
#: Seeds of one recording are s .. s + 7 (one per sub-env): SEED_STRIDE between benchmark seeds,
#: SCENARIO_STRIDE between scenarios, so no two tools of the benchmark share a seed.
SEED_STRIDE, SCENARIO_STRIDE = 10, 1000
MAX_SEEDS = SCENARIO_STRIDE // SEED_STRIDE
#: Version of the recorded lives in a ``--cache`` folder (part of the file name): bump it when
#: the simulator or the recording changes, so that stale lives are not reused.
CACHE_VERSION = 6  # 4: float64 edge points (issue 12), G-code job-shop (issue 14); 5: cnc_gym.machine.noise (issue 23); 6: the nasa scenarios' 178 mm blank (issue 25)
Z_90 = 1.6449
ALPHA = 0.2  # alpha of the alpha-lambda accuracy and the prognostic horizon
LAMBDA_START = 0.5  # the last half of life
#: The metrics of a tool's track (``tool_metrics``), in the tables' order.
TOOL_METRICS = ("vb_rmse_um", "vb_mae_um", "soh_mae", "coverage_90", "rul_rmse", "phm08", "alpha_lambda",
                "prognostic_horizon")


# --------------------------------------------------------------------------- data

def tool_seed(base: int, scenario: str, seed: int = 0) -> int:
    """First sub-env seed of a recording: ``base`` (train or test) + the scenario's offset +
    the benchmark seed's offset."""
    from cnc_gym.shop.scenarios import SCENARIOS

    return base + SCENARIO_STRIDE * sorted(SCENARIOS).index(scenario) + SEED_STRIDE * seed


def cache_path(cache: str | None, realism: Realism | str, scenario: str, n: int, seed: int) -> Path | None:
    """Where ``_tools`` keeps ``n`` lives of ``scenario`` (None without a cache folder)."""
    return None if cache is None else Path(cache) / f"{get_realism(realism).name}_{scenario}_{n}_{seed}_v{CACHE_VERSION}.npz"


def _tools(scenario: str, n: int, seed: int, cache: str | None, progress: bool, realism: Realism | str) -> ToolSet:
    """``n`` recorded lives of ``scenario`` under ``realism`` (from ``cache`` when there)."""
    realism = get_realism(realism)
    path = cache_path(cache, realism, scenario, n, seed)
    if path is not None and path.exists():
        return ToolSet.load(path)
    tools = record_tools(scenario, n, seed, num_envs=min(n, 8), progress=progress, realism=realism)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tools.save(path)
    return tools


# --------------------------------------------------------------------------- tracks

@dataclass
class Track:
    """One estimator over one tool life: per pass t = 1..T."""

    vb: np.ndarray
    soh: np.ndarray
    soh_std: np.ndarray
    rul_passes: np.ndarray


def track(estimator, context: EstimatorContext, tool: ToolLife) -> Track:
    """Replay ``tool`` to ``estimator``: ``reset(context, first_observation)``, then ``update``
    / ``estimate`` after every pass.

    The estimator is given ``context`` and the observations only -- except the
    ``ClairvoyantEKF`` reference, which is also told the life's recorded draws (``tell``)."""
    if isinstance(estimator, ClairvoyantEKF):
        if tool.draws is None:
            raise ValueError("the clairvoyant needs recorded draws (ToolLife.draws); this life has none")
        estimator.tell(ToolTruth.from_draws(tool.draws, context))
    estimator.reset(context, first_observation=tool.observations[0])
    rows = []
    for obs in tool.observations[1:]:
        estimator.update(obs)
        e = estimator.estimate()
        rows.append((e.vb, e.soh, e.soh_std, e.rul_passes))
    vb, soh, std, rul = (np.array(c, dtype=float) for c in zip(*rows))
    return Track(vb, soh, std, rul)


def end_of_life(tool: ToolLife) -> float:
    """Fractional pass index where VB reaches VB_lim (linear between passes); the last pass
    if the recorded life ended before (truncated)."""
    above = np.flatnonzero(tool.vb >= tool.vb_limit)
    if above.size == 0:
        return float(tool.passes)
    k = int(above[0])
    if k == 0:
        return 0.0
    v0, v1 = tool.vb[k - 1], tool.vb[k]
    return float(k - 1 + (tool.vb_limit - v0) / (v1 - v0))


def tool_metrics(tr: Track, tool: ToolLife) -> dict:
    """The estimation and RUL metrics of one track (module docstring)."""
    truth = tool.vb[1:]
    out = {"vb_rmse_um": metrics.vb_rmse_um(tr.vb, truth), "vb_mae_um": metrics.vb_mae_um(tr.vb, truth),
           "soh_mae": metrics.soh_mae(np.clip(tr.soh, 0.0, 1.0), np.clip(tool.soh[1:], 0.0, 1.0))}
    if np.all(np.isfinite(tr.soh_std)):
        half = Z_90 * tr.soh_std * tool.vb_limit
        out["coverage_90"] = metrics.coverage(tr.vb - half, tr.vb + half, truth)
    else:
        out["coverage_90"] = None
    eol = end_of_life(tool)
    t = np.arange(1, tool.passes + 1, dtype=float)
    before = t < eol
    reached = bool(tool.vb[-1] >= tool.vb_limit)  # a truncated life has no end of life to score
    if reached and np.all(np.isfinite(tr.rul_passes[before])) and before.sum() >= 2:
        rul_est, rul_true = tr.rul_passes[before], eol - t[before]
        out["rul_rmse"] = metrics.rul_rmse(rul_est, rul_true)
        out["phm08"] = metrics.phm08_score(rul_est, rul_true) / rul_true.size
        out["alpha_lambda"] = metrics.alpha_lambda_accuracy(t[before], rul_est, eol, ALPHA, LAMBDA_START, t_start=0.0)
        out["prognostic_horizon"] = metrics.prognostic_horizon(t[before], rul_est, eol, ALPHA) / eol
    else:
        out.update(rul_rmse=None, phm08=None, alpha_lambda=None, prognostic_horizon=None)
    return out
