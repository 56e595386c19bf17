"""Real-time factor of a full tool life, compiled core and numpy oracle side by side.

    python -m benchmarks.simulator [--machines 8] [--no-oracle]

Run to failure (VB = 0.3 mm) of the realistic preset: Ø20 mm carbide 4-flute end mill cutting
Table 4.1's line in C45 at a_p = 3 mm, f_z = 0.08 mm, 200 rad/s, every physics sample at
5 kHz, one new part per pass, sensor noise on. real_time_factor = simulated machine seconds /
wall seconds, single-threaded, one machine; the batch figure counts machine-seconds of all N
machines. The same life on the numpy oracle of every compiled stage (tests/oracle/, cnc-gym
0.1's code) is timed in the same run, and the first-call compile (or disk-cache load) time of
the kernels is recorded. The top of a cProfile of the single-machine run is stored too.
Target (issue 12): real_time_factor >= 5000. Results -> benchmarks/results/simulator.json.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

from benchmarks._io import machine_info, write_json
from cnc_gym.figures import physical_machine_run

TARGET = 5000.0


def _timed(n_machines: int):
    start = time.perf_counter()
    first, run, last = physical_machine_run(n_machines=n_machines)
    wall = time.perf_counter() - start
    simulated = run.simulated_time + first.t.size / 5000.0 + last.t.size / 5000.0
    return wall, simulated, run


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--machines", type=int, default=8, help="batch size of the batched run")
    parser.add_argument("--no-oracle", action="store_true", help="skip the numpy oracle's run")
    args = parser.parse_args(argv)
    from cnc_gym._jit import compile_times

    start = time.perf_counter()
    _timed(1)  # warm-up: imports, kernel compile (or cache load), first-touch allocations
    first_run = time.perf_counter() - start
    kernels = compile_times()
    wall, simulated, run = _timed(1)
    rtf = simulated / wall
    wall_n, simulated_n, _ = _timed(args.machines)
    rtf_batch = args.machines * simulated_n / wall_n
    oracle = None
    if not args.no_oracle:
        from benchmarks._oracle import numpy_oracle

        with numpy_oracle():
            wall_o, simulated_o, run_o = _timed(1)
        same = bool(run_o.failed_at_pass[0] == run.failed_at_pass[0])
        oracle = {"wall_s": wall_o, "real_time_factor": simulated_o / wall_o, "passes": int(run_o.summaries["vb_end"].shape[0]),
                  "same_life": same, "speedup": (simulated / wall) / (simulated_o / wall_o)}
    profiler = cProfile.Profile()
    profiler.enable()
    physical_machine_run(n_machines=1)
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(12)
    payload = {
        "preset": "Table 4.1 line in C45, carbide-4f-d20, a_p 3 mm, f_z 0.08 mm, 200 rad/s, 5 kHz, run to failure",
        "sample_rate_hz": 5000.0,
        "passes": int(run.summaries["vb_end"].shape[0]),
        "tool_life_cutting_min": float(run.cutting_time_to_failure[0] / 60.0),
        "simulated_s": simulated,
        "wall_s": wall,
        "real_time_factor": rtf,
        "batch_machines": args.machines,
        "batch_real_time_factor": rtf_batch,
        "target": TARGET,
        "target_met": bool(rtf >= TARGET),
        "numpy_oracle": oracle,
        "first_run_s": first_run,
        "kernel_compile_s": {"total": sum(kernels.values()), **kernels},
        "profile_top": out.getvalue().splitlines()[:40],
        "machine": machine_info(),
    }
    print(f"tool life {payload['tool_life_cutting_min']:.1f} min of cutting in {payload['passes']} passes, "
          f"{simulated:.0f} s simulated in {wall:.1f} s: real_time_factor {rtf:.0f}")
    print(f"batch of {args.machines}: {rtf_batch:.0f} machine-seconds per second")
    if oracle:
        print(f"numpy oracle: real_time_factor {oracle['real_time_factor']:.0f} (compiled x{oracle['speedup']:.1f}), "
              f"same life: {oracle['same_life']}")
    print(f"first run {first_run:.1f} s, of which kernels compile/load {sum(kernels.values()):.1f} s")
    write_json("simulator.json", payload)
    return payload


if __name__ == "__main__":
    main()
