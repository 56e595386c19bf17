"""The SOH benchmark's results: summaries of the per-tool and per-shift values
(``aggregate_estimation``, ``aggregate_maintenance``: ``cnc_gym.benchmarks.soh_stats``), the
test lives' hash (``lives_hash``), ``compare`` (results of several runs on the same tracks and
lives, side by side) and the issues' targets, measured (``targets``)."""

from __future__ import annotations

import hashlib
import json

import numpy as np

from cnc_gym.benchmarks import rl_models, soh_stats
from cnc_gym.benchmarks.soh_methods import REFERENCES
from cnc_gym.benchmarks.soh_tracks import TOOL_METRICS

SHIFT_METRICS = ("cost", "breaks", "scrap", "unused_life", "return")


def gap_closed(prior: float, method: float, clairvoyant: float) -> float | None:
    """(prior - method) / (prior - clairvoyant) on VB RMSE; ``None`` when the clairvoyant
    is no better than the prior (no gap to close)."""
    gap = prior - clairvoyant
    return None if not gap > 0 else float((prior - method) / gap)


# --------------------------------------------------------------------------- aggregation

def aggregate_estimation(per_tool: dict) -> dict:
    """{method: {scenario: cell}} from ``per_tool`` ({method: {scenario: {metric: [per tool]}}},
    tools in the same order for every method): each metric's ``soh_stats.summary``,
    ``gap_closed`` (from the prior's and the clairvoyant's RMSE) and the paired comparisons
    ``vs_ekf`` / ``vs_taylor_prior`` ({"difference", "p_improvement"} on VB RMSE)."""
    out: dict = {}
    for method, per in per_tool.items():
        for sc, values in per.items():
            cell = {key: soh_stats.summary(values.get(key)) for key in TOOL_METRICS}
            rmse = values.get("vb_rmse_um")
            ref = {r: (per_tool.get(r) or {}).get(sc, {}).get("vb_rmse_um") for r in REFERENCES}
            cell["gap_closed"] = (soh_stats.gap_closed_summary(ref["taylor_prior"], rmse, ref["clairvoyant"])
                                  if ref["taylor_prior"] and ref["clairvoyant"] else None)
            for r in ("ekf", "taylor_prior"):
                cell[f"vs_{r}"] = ({"difference": soh_stats.paired(rmse, ref[r]),
                                    "p_improvement": soh_stats.probability_of_improvement(rmse, ref[r])}
                                   if ref[r] and r != method else None)
            out.setdefault(method, {})[sc] = cell
    return out


def aggregate_maintenance(per_shift: dict) -> dict:
    """{policy: {scenario: cell}} from ``per_shift`` ({policy: {scenario: {metric: [per
    shift]}}}, shifts paired by seed): each metric's summary and ``cost_over_oracle``."""
    out: dict = {}
    for policy, per in per_shift.items():
        for sc, values in per.items():
            cell = {key: soh_stats.summary(values.get(key)) for key in SHIFT_METRICS}
            oracle = (per_shift.get("oracle") or {}).get(sc, {}).get("cost")
            cell["cost_over_oracle"] = soh_stats.ratio_summary(values["cost"], oracle) if oracle else None
            out.setdefault(policy, {})[sc] = cell
    return out


def lives_hash(lives) -> str:
    """SHA-256 of recorded lives (their observations, VB and limits, in order)."""
    h = hashlib.sha256()
    for life in lives:
        for arr in (np.ascontiguousarray(life.observations, dtype=np.float32), np.asarray(life.vb, dtype=np.float64)):
            h.update(arr.tobytes())
        h.update(np.float64(life.vb_limit).tobytes())
    return h.hexdigest()


# --------------------------------------------------------------------------- compare

#: Provenance that must agree for the whole file, and per track (compared on the tracks both have).
PROVENANCE_FIELDS = ("cnc_gym_version", "code_hash")
TRACK_PROVENANCE = ("tracks_hash", "lives_hash")


def _provenance(result: dict, name: str) -> dict:
    prov = result.get("provenance")
    if prov is None:
        raise ValueError(f"{name} has no provenance (written before benchmark v3): rerun it")
    return prov


def compare(results: list[dict], names: list[str] | None = None) -> dict:
    """One results dict of several runs on the same tracks and test lives: their methods side
    by side on the tracks they share, summaries recomputed from the per-tool and per-shift
    values (so a method run alone is compared, paired, with the references of another run).
    ``ValueError`` naming the provenance field that differs (and the files), when the runs share
    no track, or when a method -- a reference included -- was scored differently in two runs
    (the same code on the same lives gives the same numbers)."""
    names = names or [f"results {i}" for i in range(len(results))]
    if len(results) < 2:
        raise ValueError(f"--compare needs at least two results files, got {len(results)}")
    first = _provenance(results[0], names[0])
    shared = set(results[0]["tracks"])
    for other, name in zip(results[1:], names[1:]):
        prov = _provenance(other, name)
        for key in PROVENANCE_FIELDS:
            if prov.get(key) != first.get(key):
                raise ValueError(f"cannot compare {names[0]} with {name}: their {key} differ "
                                 f"({first.get(key)!r} vs {prov.get(key)!r})")
        shared &= set(other["tracks"])
    if not shared:
        raise ValueError(f"cannot compare {', '.join(names)}: they share no track")
    for other, name in zip(results[1:], names[1:]):
        prov = _provenance(other, name)
        for key in TRACK_PROVENANCE:
            for track in sorted(shared):
                a, b = (first.get(key) or {}).get(track), (prov.get(key) or {}).get(track)
                if a is None or a != b:
                    raise ValueError(f"cannot compare {names[0]} with {name}: their {key} of track {track!r} "
                                     f"differ ({a!r} vs {b!r})")
    merged = json.loads(json.dumps(results[0]))
    merged["tracks"] = {t: T for t, T in merged["tracks"].items() if t in shared}
    for other, name in zip(results[1:], names[1:]):
        for tname in shared:
            T, M = other["tracks"][tname], merged["tracks"][tname]
            for table in ("per_tool", "per_shift"):
                for method, per in T[table].items():
                    if method in M[table] and M[table][method] != per:
                        raise ValueError(f"cannot compare: method {method!r} of track {tname!r} was scored "
                                         f"differently in {names[0]} and {name}")
                    M[table].setdefault(method, per)
            for effect, row in (T.get("robustness") or {}).items():
                for method, cell in row.items():
                    M.setdefault("robustness", {}).setdefault(effect, {}).setdefault(method, cell)
    for M in merged["tracks"].values():
        M["estimation"] = aggregate_estimation(M["per_tool"])
        M["maintenance"] = aggregate_maintenance(M["per_shift"])
    merged["compared"] = names
    merged["targets"] = targets(merged)
    return merged


def targets(results: dict) -> dict:
    """The issue's targets, measured (not asserted): per track and scenario."""
    out = {}
    for name, T in results["tracks"].items():
        est, splits = T["estimation"], T["splits"]
        for sc in splits["train_scenarios"] + splits["held_out_scenarios"]:
            cell = lambda m, k: ((est.get(m, {}).get(sc) or {}).get(k) or {}).get("mean")  # noqa: E731
            clair, v1 = cell("clairvoyant", "vb_rmse_um"), cell("ekf_v1", "vb_rmse_um")
            if clair and v1:
                out[f"{name}/ekf_v1_over_clairvoyant/{sc}"] = v1 / clair
            gaps = {m: cell(m, "gap_closed") for m in ("ekf", "pf", "supervised", *rl_models.ESTIMATORS)
                    if cell(m, "gap_closed") is not None}
            if gaps:
                best = max(gaps, key=gaps.get)
                out[f"{name}/best_gap_closed/{sc}"] = {"method": best, "gap_closed": gaps[best]}
            prior = cell("taylor_prior", "vb_rmse_um")
            if prior and clair and cell("ekf", "vb_rmse_um"):  # the gap of the seed-mean RMSEs (robust to one lucky prior)
                out[f"{name}/ekf_gap_closed_of_means/{sc}"] = gap_closed(prior, cell("ekf", "vb_rmse_um"), clair)
            for key in ("coverage_90", "alpha_lambda"):
                for m in ("ekf", "pf"):  # issue 27: the EKF's or the particle filter's
                    if cell(m, key) is not None:
                        out[f"{name}/{m}_{key}/{sc}"] = cell(m, key)
            maint = T["maintenance"]
            oracle = ((maint.get("oracle", {}).get(sc) or {}).get("cost") or {}).get("mean")
            for policy, per in maint.items():
                if policy != "oracle" and oracle and per.get(sc):
                    out[f"{name}/{policy}_cost_over_oracle/{sc}"] = per[sc]["cost"]["mean"] / oracle
        # issue 26: no policy beats the oracle beyond its interval (cost over the oracle's, paired by shift)
        beating = [f"{policy}/{sc}" for policy, per in T["maintenance"].items() for sc, cell in per.items()
                   if policy != "oracle" and (cell.get("cost_over_oracle") or {}).get("high") is not None
                   and cell["cost_over_oracle"]["high"] < 1.0]
        out[f"{name}/policies_beating_the_oracle"] = beating
        out.update(rl_targets(name, T))
        out[f"{name}/wall_time_s"] = T.get("wall_time_s")
    out["wall_time_s"] = results.get("wall_time_s")
    return out


#: Issue 15's targets: the best RL estimator's VB RMSE at most this share of the Taylor prior's,
#: a belief-state maintenance agent's cost per good part at most this many times the oracle's
#: (and below the fixed interval's), on every scenario of the track.
RL_ESTIMATOR_OVER_PRIOR_MAX = 0.5
RL_MAINTENANCE_OVER_ORACLE_MAX = 1.3


def rl_targets(name: str, T: dict) -> dict:
    """Issue 15's targets on track ``name``, measured: per scenario the best RL estimator
    (least VB RMSE) over the prior; per belief-state agent its cost over the fixed interval's
    (over the oracle's is in ``targets``) and whether it meets the maintenance target on every
    scenario; ``rl_maintenance_target_met`` if one of them does, ``rl_estimator_target_met``
    if the best RL estimator meets its target on every scenario."""
    est, maint, splits = T["estimation"], T["maintenance"], T["splits"]
    scs = splits["train_scenarios"] + splits["held_out_scenarios"]
    mean = lambda per, sc, k: (((per or {}).get(sc) or {}).get(k) or {}).get("mean")  # noqa: E731
    out: dict = {}
    est_ok = []
    for sc in scs:
        prior = mean(est.get("taylor_prior"), sc, "vb_rmse_um")
        rmse = {m: mean(est.get(m), sc, "vb_rmse_um") for m in rl_models.ESTIMATORS}
        rmse = {m: v for m, v in rmse.items() if v is not None}
        if prior and rmse:
            best = min(rmse, key=rmse.get)
            ratio = rmse[best] / prior
            out[f"{name}/rl_best_estimator_over_prior/{sc}"] = {"method": best, "ratio": ratio}
            est_ok.append(ratio <= RL_ESTIMATOR_OVER_PRIOR_MAX)
    met = {}
    for policy in rl_models.BELIEF_POLICIES:
        ok = []
        for sc in scs:
            cost = mean(maint.get(policy), sc, "cost")
            oracle, interval = mean(maint.get("oracle"), sc, "cost"), mean(maint.get("fixed_interval"), sc, "cost")
            if cost is not None and oracle and interval:
                out[f"{name}/{policy}_over_fixed_interval/{sc}"] = cost / interval
                ok.append(cost / oracle <= RL_MAINTENANCE_OVER_ORACLE_MAX and cost < interval)
        if ok:
            met[policy] = len(ok) == len(scs) and all(ok)  # a scenario without a result is not met
            out[f"{name}/{policy}_target_met"] = met[policy]
    if est_ok:
        out[f"{name}/rl_estimator_target_met"] = len(est_ok) == len(scs) and all(est_ok)
    if met:
        out[f"{name}/rl_maintenance_target_met"] = any(met.values())
    return out
