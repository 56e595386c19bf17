"""Scores of simple policies on CNCMillMaintenance-v0's rules (issue: the Gymnasium
environments; the oracle of issue 26).

    python -m cnc_gym.benchmarks.maintenance [--tools 8] [--shifts 4]

Default settings (steel-slot, ``shop`` realism, a shift of 600 passes), replayed on ``--tools``
recorded tool lives (``cnc_gym.agents.episodes.ReplayMaintenanceEnv``: the env's rules; the
oracle needs each tool's whole trajectory, which a live shift does not show in advance).
Policies: the shift ``oracle`` (``cnc_gym.agents.oracle.ShiftOracle``: the least expected cost
per good part over the shift, knowing every tool's trajectory and the breakage hazard), ``never`` replacing
and ``fixed_interval`` (replace after 250 passes, about 80 % of the nominal tool life). Each
number is the mean over ``--shifts`` shifts (``return``, ``cost`` per good part, ``breaks``,
``scrap_passes``, ``tools``) with its 95 % bootstrap interval in ``intervals``. Results ->
benchmarks/results/maintenance.json.
"""

from __future__ import annotations

from cnc_gym.agents.baselines import FixedIntervalPolicy
from cnc_gym.agents.episodes import record_tools
from cnc_gym.agents.oracle import ShiftOracle
from cnc_gym.benchmarks import soh_stats
from cnc_gym.benchmarks._io import machine_info, write_json
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks.soh_shifts import run_shift

FIXED_INTERVAL = 250
SCENARIO, SHIFT_PASSES, SEED = "steel-slot", 600, 50_000
NEVER = 10**9


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--tools", type=int, default=8, help="recorded tool lives the shifts draw from")
    parser.add_argument("--shifts", type=int, default=4)
    args = parser.parse_args(argv)
    if args.tools < 1 or args.shifts < 1:
        parser.error(f"--tools and --shifts must be positive, got {args.tools} and {args.shifts}")
    tools = record_tools(SCENARIO, args.tools, SEED, num_envs=min(args.tools, 8), progress=False, realism="shop")
    actors = {"oracle": lambda: ShiftOracle(list(tools), SHIFT_PASSES), "fixed_interval": lambda: FixedIntervalPolicy(FIXED_INTERVAL),
              "never": lambda: FixedIntervalPolicy(NEVER)}
    payload = {"scenario": SCENARIO, "shift_passes": SHIFT_PASSES, "tools": args.tools, "shifts": args.shifts,
               "policies": {}, "intervals": {}, "machine": machine_info()}
    for name, make in actors.items():
        runs = [run_shift(tools, make(), None, SEED + j, SHIFT_PASSES) for j in range(args.shifts)]
        rows = {"return": [r["return"] for r in runs], "cost": [r["cost"] for r in runs],
                "breaks": [float(r["breaks"]) for r in runs], "scrap_passes": [float(r["scrap"]) for r in runs],
                "tools": [float(r["tools"]) for r in runs]}
        cells = {key: soh_stats.summary(values) for key, values in rows.items()}
        payload["policies"][name] = {key: cell["mean"] for key, cell in cells.items()}
        payload["intervals"][name] = cells
        print(f"{name:<15} return {soh_stats.fmt(cells['return'], 1)}  cost/good part {soh_stats.fmt(cells['cost'], 3)}  "
              f"breaks {cells['breaks']['mean']:.2f}  scrap {cells['scrap_passes']['mean']:.1f}  "
              f"tools {cells['tools']['mean']:.1f}")
    write_json("maintenance.json", payload)
    return payload


if __name__ == "__main__":
    main()
