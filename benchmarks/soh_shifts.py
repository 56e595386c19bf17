"""The SOH benchmark's maintenance track: replayed shifts of ``CNCMillMaintenance-v0``.

``run_shift(tools, actor, context, seed, shift_passes)`` replays one shift
(``cnc_gym.agents.episodes.ReplayMaintenanceEnv``: the env's rules on recorded lives) to a
``MaintenancePolicy`` (``reset(context)``, then ``act(observation, broke)`` after every
observation) or to a reference that reads the replay (``decide(env)``: the oracle, which is
told the tools; an estimator's threshold policy on its precomputed tracks of the same lives,
``TrackThreshold``). The ledger is ``MaintenanceCosts.shift_cost``, the env's own rule.

The references: ``cnc_gym.agents.oracle.ShiftOracle`` (the least expected cost per good part
over the shift, knowing each tool's wear trajectory and the breakage hazard) and the fixed
interval (``FixedIntervalPolicy``, a share of the nominal life tuned on the training tools).
"""

from __future__ import annotations

import math

import numpy as np

from cnc_gym import metrics
from cnc_gym.agents.baselines import EstimatorContext, FixedIntervalPolicy, TaylorPrior, threshold_rule
from cnc_gym.agents.episodes import ReplayMaintenanceEnv, ToolSet

#: Candidate thresholds on SOH and fixed-interval shares of the nominal life, tuned on the
#: training tools.
THRESHOLDS = (0.0, 0.01, 0.02, 0.03, 0.05, 0.08, 0.12, 0.2)
INTERVAL_SHARES = (0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


class TrackThreshold:
    """An estimator's threshold policy (``threshold_rule``) on its tracks of the shift's tools
    (``tracks``: tool index -> ``Track``), precomputed: the estimator's estimates after each pass
    of each recorded life are what it would say live, so they are computed once per life and
    read here at the replay's tool and pass (an estimate is held past the record's end)."""

    def __init__(self, tracks: dict, threshold: float) -> None:
        self.tracks, self.threshold = tracks, float(threshold)

    def decide(self, env) -> int:
        tr = self.tracks[env.tool_index]
        t = env.pass_index
        if t < 1:
            return 0
        k = min(t, tr.soh.size) - 1
        previous = float(tr.soh[k - 1]) if k >= 1 else None
        return threshold_rule(float(tr.soh[k]), previous, float(tr.soh_std[k]), self.threshold)


def run_shift(tools: ToolSet, actor, context: EstimatorContext | None, seed: int, shift_passes: int) -> dict:
    """One replayed shift (module docstring): its return, cost per good part, breakages,
    scrapped passes, good parts, tools and the SOH left at each planned replacement."""
    env = ReplayMaintenanceEnv(tools, shift_passes)
    obs, info = env.reset(seed=seed)
    reference = hasattr(actor, "decide")
    if not reference:
        actor.reset(context)
    total, breaks, scrap, good, worn = 0.0, 0, 0, 0, 0
    planned_soh = []
    broke = False
    while True:
        action = int(actor.decide(env) if reference else actor.act(obs, broke))
        if action not in (0, 1):
            raise ValueError(f"a maintenance policy's action must be 0 or 1, got {action!r}")
        if action == 1:  # SOH left at a planned replacement (0 for a tool already past VB_lim)
            planned_soh.append(max(1.0 - env.wear_ratio(), 0.0))
        obs, reward, _, truncated, info = env.step(action)
        total += reward
        breaks += int(info["broke"])
        scrap += int(info["scrap"])
        worn += int(info["scrap"] and not info["broke"])
        good += int(not info["scrap"])
        broke = bool(info["broke"])  # reported with this observation (the broken tool's pass)
        if truncated:
            break
    cost = env.costs.shift_cost(info["tools_used"], worn, breaks)
    return {"return": total, "cost": cost / max(good, 1), "breaks": breaks, "scrap": scrap, "good": good,
            "tools": info["tools_used"], "planned_soh": planned_soh}


def nominal_life_passes(context: EstimatorContext, tool) -> float:
    """Nominal life in passes: the wear clock to VB_lim over the nominal clock advance per
    pass of this tool's recorded parts (the nominal law at each part's programmed
    conditions, ``TaylorPrior``; what the controller knows of the programs it ran)."""
    prior = TaylorPrior()
    prior.reset(context)
    for obs in tool.observations[1:]:
        prior.update(obs)
    per_pass = prior.clock / tool.passes
    return float(context.wear_law.clock_to_limit / per_pass)


def fixed_interval(share: float, context: EstimatorContext, tools: ToolSet) -> FixedIntervalPolicy:
    """Replace after ``share`` of the nominal life (in passes, of the set's first tool's parts)."""
    return FixedIntervalPolicy(max(1, math.ceil(share * nominal_life_passes(context, tools[0]) - 1e-9)))


def _shift_seed(base: int, seed: int, j: int) -> int:
    return base + 100 * seed + j


def tune_threshold(tracks_by_scenario: dict, train_by_scenario: dict, shifts: int, shift_passes: int, base: int,
                   seed: int) -> float:
    """The SOH threshold of least mean cost per good part on ``shifts`` replayed shifts of
    each training scenario's tools."""
    best, best_cost = THRESHOLDS[0], np.inf
    for threshold in THRESHOLDS:
        cost = np.mean([run_shift(train_by_scenario[sc], TrackThreshold(tracks_by_scenario[sc], threshold), None,
                                  _shift_seed(base, seed, j), shift_passes)["cost"]
                        for sc in train_by_scenario for j in range(shifts)])
        if cost < best_cost:
            best, best_cost = threshold, cost
    return best


def tune_interval(train_by_scenario: dict, contexts: dict, shifts: int, shift_passes: int, base: int,
                  seed: int) -> float:
    """The share of the nominal life of least mean cost per good part on ``shifts`` replayed
    shifts of each training scenario's tools."""
    best, best_cost = INTERVAL_SHARES[0], np.inf
    for share in INTERVAL_SHARES:
        cost = np.mean([run_shift(tools, fixed_interval(share, contexts[sc], tools), contexts[sc],
                                  _shift_seed(base, seed, j), shift_passes)["cost"]
                        for sc, tools in train_by_scenario.items() for j in range(shifts)])
        if cost < best_cost:
            best, best_cost = share, cost
    return best


def shift_rows(shifts: list[dict], oracle_shifts: list[dict]) -> list[dict]:
    """Per shift: cost, breaks, scrap, return and the unused life (mean SOH left at its planned
    replacements less the oracle's on the same shift seed; None without planned ones)."""
    rows = []
    for sh, ref in zip(shifts, oracle_shifts):
        unused = (metrics.unused_life(sh["planned_soh"], ref["planned_soh"])
                  if sh["planned_soh"] and ref["planned_soh"] else None)
        rows.append({"cost": sh["cost"], "breaks": float(sh["breaks"]), "scrap": float(sh["scrap"]),
                     "return": sh["return"], "unused_life": unused})
    return rows
