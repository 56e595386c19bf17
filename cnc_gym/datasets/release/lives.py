"""One tool life: ``simulate_tool`` runs ``CNCMill-v0`` until the pass that reaches VB_lim and
returns its rows (and block-averaged signals), with the columns' units.
"""

from __future__ import annotations

import numpy as np

from cnc_gym.datasets.release.schema import (
    CONDITION_COLUMNS,
    KEY_COLUMNS,
    MAX_LIFE_PASSES,
    SIGNAL_COLUMNS,
    TRUTH_COLUMNS,
)
from cnc_gym.datasets.release.spec import DatasetSpec


def simulate_tool(spec: DatasetSpec, scenario: str, k: int) -> dict:
    """Tool ``k`` of ``scenario``'s whole life: {"columns": {name: array}, "signals": {name:
    array} or None, "last_pass": T}. Runs ``CNCMill-v0``'s env (one machine), seeded
    ``spec.tool_seed(scenario, k)``, until the pass whose wear reaches VB_lim."""
    from cnc_gym.envs import CNCMillingEnv

    env = CNCMillingEnv(scenario=scenario, realism=spec.track, pass_budget=MAX_LIFE_PASSES, wear_scale=spec.wear_scale,
                        sample_rate=spec.sample_rate, record_signals=spec.signals)
    env.reset(seed=spec.tool_seed(scenario, k))
    layout = env.feature_layout
    action = np.zeros(1, np.float32)
    obs, infos = [], []
    while True:
        o, _, terminated, truncated, info = env.step(action)
        obs.append(o)
        infos.append(info)
        if terminated:
            break
        if truncated:
            raise RuntimeError(f"tool {k} of {scenario!r} did not reach VB_lim within {MAX_LIFE_PASSES} passes")
    T = len(obs)
    features = np.stack(obs).astype(np.float32)
    cut_time = np.array([i["cutting_time"] for i in infos])
    parts = [i["scenario"] for i in infos]
    columns = {
        "tool_id": np.full(T, spec.tool_id(scenario, k), np.int32),
        "scenario": [scenario] * T,
        "pass": np.arange(1, T + 1, dtype=np.int32),
        "job": [p["name"] for p in parts],
        "tool": [p["tool"] for p in parts],
        "material": [p["material"] for p in parts],
        "feed_per_tooth": np.array([p["feed_per_tooth"] for p in parts]),
    }
    columns.update({name: features[:, j] for j, name in enumerate(layout.names)})
    columns["vb"] = np.array([i["vb"] for i in infos])
    columns["soh"] = np.array([i["soh"] for i in infos])
    columns["rul_passes"] = (T - columns["pass"]).astype(np.int32)
    columns["rul_seconds"] = cut_time[-1] - cut_time
    signals = None
    if spec.signals:
        signals = _signal_columns(infos, env._core.channels, spec.decimation(scenario),
                                  spec.simulation_rate(scenario))
    return {"columns": columns, "signals": signals, "last_pass": T}


def _signal_columns(infos: list[dict], channels: tuple, m: int, rate: float) -> dict:
    """The sensed samples of every pass, block means of ``m`` samples (a partial last block
    dropped), with the pass number and the block's mid time since the pass began."""
    out = {"pass": [], "t": [], **{c: [] for c in channels}}
    for p, info in enumerate(infos, start=1):
        sig = info["signals"]
        n = sig[channels[0]].size // m
        out["pass"].append(np.full(n, p, np.int32))
        out["t"].append((np.arange(n) * m + (m - 1) / 2.0) / rate)
        for c in channels:
            out[c].append(sig[c][:n * m].reshape(n, m).mean(axis=1).astype(np.float32))
    return {name: np.concatenate(v) for name, v in out.items()}


def _units(layout) -> dict:
    units = dict(KEY_COLUMNS)
    units.update(CONDITION_COLUMNS)
    units.update(dict(zip(layout.names, layout.units)))
    units.update(TRUTH_COLUMNS)
    return units


def _signal_units(channels: tuple) -> dict:
    from cnc_gym.machine.sensors import CHANNELS

    return {**SIGNAL_COLUMNS, **{c: CHANNELS[c].unit for c in channels}}
