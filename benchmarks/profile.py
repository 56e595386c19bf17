"""Where a ``CNCMill-v0`` step spends its time, stage by stage: compiled core and numpy oracle.

    python -m cnc_gym.benchmarks.profile [--steps 20] [--no-oracle]

One single env (features mode) per scenario and realism, ``--steps`` steps after a warm-up;
the step's wall time (best of the per-step times and their median), then the share of each
physics stage from a cProfile of the same steps (cumulative time of the function that owns the
stage, so nested calls are counted once, in their own stage):

| stage | owner (compiled; the oracle's in tests/oracle/) |
|---|---|
| engagement | ``contact.engagement_lookup`` (profiles, moment tables, usage, combined tables) |
| lookup_forces | ``cutting.lookup_forces``: the moments and edge forces of every sample in one pass (oracle: 0.1's moments then forces) |
| spindle | ``spindle.SpindleDrive.respond`` (the closed loop, limits, stall) |
| sensors | ``simulator.MachiningSimulator._sense`` (every machine's sensor chain and its noise) |
| features | ``features.pass_features`` |
| other | the step less the stages: segment bookkeeping, wear integration, env, info |

Each case runs twice in the same process: on the compiled core (``compiled``) and on the
numpy oracle of every stage (``numpy_oracle``, cnc-gym 0.1's code from tests/oracle/), so the
before/after of the compiled core is one run on one machine.

cProfile's own overhead inflates the many-small-call stages; the shares are for ranking the
stages, the step time is measured without the profiler. Results ->
``benchmarks/results/profile.json``.
"""

from __future__ import annotations

import cProfile
import pstats
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import cnc_gym  # noqa: F401  (registers the envs)
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import machine_info, write_json
from cnc_gym.benchmarks._oracle import wanted

#: (stage, ((module file suffix, function name), ...)) whose cumulative time is the stage's.
#: Each stage's functions: the compiled owner (its module, function name: the file is found from the
#: module, so a moved module keeps its stage) and the numpy oracle's (a file under tests/oracle/).
STAGES = (
    ("engagement", (("cnc_gym.process.contact.lookup", "engagement_lookup"),)),
    ("lookup_forces", (("cnc_gym.process.cutting.forces", "lookup_forces"), ("oracle/pipeline.py", "lookup_forces"))),
    ("spindle", (("cnc_gym.machine.spindle.drive", "respond"),)),
    ("sensors", (("cnc_gym.sim.segment", "_sense"), ("oracle/pipeline.py", "sense"))),
    ("features", (("cnc_gym.machine.features", "pass_features"), ("oracle/features.py", "pass_features"))),
)


def _owner_file(owner: str) -> str:
    """The file of a stage owner: a module's (dotted name) or a path under tests/ as given."""
    if owner.endswith(".py"):
        return owner
    import importlib

    return Path(importlib.import_module(owner).__file__).resolve().as_posix()


CASES = (("steel-slot", "clean"), ("steel-slot", "shop"), ("nasa-cast-iron", "shop"), ("job-shop", "shop"))


def profile_case(scenario: str, realism: str, steps: int) -> dict:
    """Step time and per-stage shares of ``steps`` steps of one env."""
    env = gym.make("CNCMill-v0", scenario=scenario, realism=realism)
    env.reset(seed=0)
    action = np.zeros(1, np.float32)
    for _ in range(30):  # warm-up: kernels, the recurring profiles' tables, sampled paths, allocations
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    times = []
    for _ in range(steps):
        start = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        times.append(time.perf_counter() - start)
        if terminated or truncated:
            env.reset()
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    profiler.disable()
    stats = pstats.Stats(profiler).stats
    total = sum(tt for (_, _, _), (_, _, tt, _, _) in stats.items())
    shares = {}
    for stage, owners in STAGES:
        files = [(_owner_file(owner), name) for owner, name in owners]
        shares[stage] = sum(ct for (file, _, func), (_, _, _, ct, _) in stats.items()
                            if any(Path(file).resolve().as_posix().endswith(path) and func == name
                                   for path, name in files)) / total
    shares["other"] = max(1.0 - sum(shares.values()), 0.0)
    env.close()
    return {"step_ms_best": 1e3 * min(times), "step_ms_median": 1e3 * float(np.median(times)),
            "stage_share": shares, "steps": steps}


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--no-oracle", action="store_true", help="skip the numpy oracle's runs")
    args = parser.parse_args(argv)
    run_oracle = wanted(args.no_oracle)
    if args.steps < 1:
        parser.error(f"--steps must be a positive integer, got {args.steps}")
    results = {"machine": machine_info(), "cases": {}}
    for scenario, realism in CASES:
        runs = {"compiled": profile_case(scenario, realism, args.steps)}
        if run_oracle:
            from cnc_gym.benchmarks._oracle import numpy_oracle

            with numpy_oracle():
                runs["numpy_oracle"] = profile_case(scenario, realism, args.steps)
        results["cases"][f"{scenario}/{realism}"] = runs
        for name, case in runs.items():
            shares = ", ".join(f"{k} {100 * v:.0f} %" for k, v in case["stage_share"].items())
            print(f"{scenario} ({realism}, {name}): step {case['step_ms_best']:.1f} ms best, "
                  f"{case['step_ms_median']:.1f} median; {shares}")
    write_json("profile.json", results)
    return results


if __name__ == "__main__":
    main()
