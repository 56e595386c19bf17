"""Scores of simple policies on CNCMillMaintenance-v0 (issue: the Gymnasium environments).

    python -m cnc_gym.benchmarks.maintenance [--seeds 2]

Default settings (steel-slot, a shift of 600 passes). Policies: the oracle (perfect knowledge
of VB: replace when the next pass would end past the limit, from the last pass's wear
growth), never replacing, and replacing at a fixed interval of 250 passes (about 80 % of the
nominal tool life). Results -> benchmarks/results/maintenance.json.
"""

from __future__ import annotations


import gymnasium as gym
import numpy as np

import cnc_gym  # noqa: F401
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import machine_info, write_json

FIXED_INTERVAL = 250


def run(policy, seed: int) -> dict:
    env = gym.make("CNCMillMaintenance-v0")
    _, info = env.reset(seed=seed)
    total, growth, since, breaks, scrap, tools = 0.0, 0.0, 0, 0, 0, 1
    while True:
        action = policy(info, growth, since)
        before = info["vb"]
        _, reward, _, truncated, info = env.step(action)
        growth = info["vb"] - (before if action == 0 else 0.0)
        since = 0 if action == 1 or info["broke"] else since + 1
        total += reward
        breaks += int(info["broke"])
        scrap += int(info["scrap"])
        tools = info["tools_used"]
        if truncated:
            return {"return": total, "breaks": breaks, "scrap_passes": scrap, "tools": tools}


POLICIES = {
    "oracle": lambda info, growth, since: int(info["vb"] + max(growth, 0.0) >= 0.3e-3),
    "never": lambda info, growth, since: 0,
    "fixed_interval": lambda info, growth, since: int(since >= FIXED_INTERVAL),
}


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--seeds", type=int, default=2)
    args = parser.parse_args(argv)
    payload = {"policies": {}, "machine": machine_info()}
    for name, policy in POLICIES.items():
        runs = [run(policy, seed) for seed in range(args.seeds)]
        summary = {key: float(np.mean([r[key] for r in runs])) for key in runs[0]}
        payload["policies"][name] = summary
        print(f"{name:<15} return {summary['return']:8.1f}  breaks {summary['breaks']:.1f}  "
              f"scrap {summary['scrap_passes']:.1f}  tools {summary['tools']:.1f}")
    write_json("maintenance.json", payload)
    return payload


if __name__ == "__main__":
    main()
