"""Real-time factor of a full tool life, compiled core and numpy oracle side by side.

    python -m cnc_gym.benchmarks.simulator [--machines 8] [--no-oracle]

Run to failure (VB = 0.3 mm) of the realistic preset: Ø20 mm carbide 4-flute end mill cutting
Table 4.1's line in C45 at a_p = 3 mm, f_z = 0.08 mm, 200 rad/s, every physics sample at
5 kHz, one new part per pass, sensor noise on. real_time_factor = simulated machine seconds /
wall seconds (the best of 3 lives after a warm-up one), single-threaded, one machine; the batch figure counts machine-seconds of all N
machines. The same life on the numpy oracle of every compiled stage (tests/oracle/, cnc-gym
0.1's code) is timed in the same run; the kernels' first-call time in this process (a disk
cache load, normally), and a fresh process's import + first CNCMill-v0 step with an empty
kernel cache (cold: every kernel compiles) and with the cache that run left (warm). The top of a cProfile of the single-machine run is stored too.
Target (issue 12): real_time_factor >= 5000. Results -> benchmarks/results/simulator.json.
"""

from __future__ import annotations

import cProfile
import io
import pstats
import time

from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import machine_info, write_json
from cnc_gym.benchmarks._oracle import wanted
from cnc_gym.viz.figures import physical_machine_run

TARGET = 5000.0


def _timed(n_machines: int):
    start = time.perf_counter()
    first, run, last = physical_machine_run(n_machines=n_machines)
    wall = time.perf_counter() - start
    simulated = run.simulated_time + first.t.size / 5000.0 + last.t.size / 5000.0
    return wall, simulated, run


_FIRST_STEP = """
import time
start = time.perf_counter()
import numpy as np, gymnasium as gym, cnc_gym
from cnc_gym._util.jit import compile_times
imported = time.perf_counter()
env = gym.make("CNCMill-v0")
env.reset(seed=0)
env.step(np.zeros(1, np.float32))
print(imported - start, time.perf_counter() - imported, sum(compile_times().values()))
"""


def compile_cost() -> dict:
    """A fresh process's import + first CNCMill-v0 step with an empty kernel cache (cold: every
    kernel compiles) and again on the cache it left (warm: what every later process pays)."""
    import os
    import subprocess
    import sys
    import tempfile

    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold", "warm"):
            line = subprocess.run([sys.executable, "-c", _FIRST_STEP], env=env, capture_output=True, text=True,
                                  check=True).stdout.split()
            imported, first, kernels = (float(v) for v in line[-3:])
            out[label] = {"import_s": imported, "first_step_s": first, "kernels_s": kernels}
    return out


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--machines", type=int, default=8, help="batch size of the batched run")
    parser.add_argument("--no-oracle", action="store_true", help="skip the numpy oracle's run")
    args = parser.parse_args(argv)
    run_oracle = wanted(args.no_oracle)
    from cnc_gym._util.jit import compile_times

    start = time.perf_counter()
    _timed(1)  # warm-up: imports, kernel compile (or cache load), first-touch allocations
    first_run = time.perf_counter() - start
    kernels = compile_times()
    wall, simulated, run = min((_timed(1) for _ in range(3)), key=lambda r: r[0])  # best of 3
    rtf = simulated / wall
    wall_n, simulated_n, _ = _timed(args.machines)
    rtf_batch = args.machines * simulated_n / wall_n
    oracle = None
    if run_oracle:
        from cnc_gym.benchmarks._oracle import numpy_oracle

        with numpy_oracle():
            _timed(1)  # the oracle's own warm-up (its tables)
            wall_o, simulated_o, run_o = _timed(1)
        same = bool(run_o.failed_at_pass[0] == run.failed_at_pass[0])
        oracle = {"wall_s": wall_o, "real_time_factor": simulated_o / wall_o, "passes": int(run_o.summaries["vb_end"].shape[0]),
                  "same_life": same, "speedup": (simulated / wall) / (simulated_o / wall_o)}
    compile_s = compile_cost()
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
        "first_step_fresh_process": compile_s,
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
    print("fresh process, first CNCMill-v0 step: " + "; ".join(
        f"{k} cache {v['first_step_s']:.1f} s (kernels {v['kernels_s']:.1f} s, import {v['import_s']:.1f} s)"
        for k, v in compile_s.items()))
    write_json("simulator.json", payload)
    return payload


if __name__ == "__main__":
    main()
