"""Wall time of ``cnc-gym dataset`` on the local backend (one process) and on Ray (a local
cluster of ``--workers`` CPUs, started here): the same release, 32 tool lives by default.

    python -m cnc_gym.benchmarks.dataset_backends [--tools 16] [--scenarios steel-slot,job-shop] [--workers 2]

Writes ``benchmarks/results/dataset_backends.json``: the wall time of each backend (Ray's
with and without starting the cluster), tool lives per second, the speed-up, and whether the
two releases are byte-identical. Run it alone: the machine's cores are what it measures.
"""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import require
from cnc_gym.benchmarks._io import machine_info, write_json


def _files(root: Path) -> dict:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--tools", type=int, default=16, help="lives per scenario")
    parser.add_argument("--scenarios", default="steel-slot,job-shop")
    parser.add_argument("--track", default="shop")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    ray = require("ray", "ray")

    from cnc_gym import datasets
    from cnc_gym.envs import CNCMillingEnv
    from cnc_gym._util.backends import get_backend

    spec = dict(track=args.track, scenarios=args.scenarios, tools=args.tools, seed=args.seed)
    CNCMillingEnv(scenario=args.scenarios.split(",")[0]).reset(seed=0)  # kernels from the disk cache, as a worker
    root = Path(tempfile.mkdtemp(prefix="cnc-gym-dataset-bench-"))
    try:
        start = time.perf_counter()
        manifest = datasets.generate(root / "local", backend="local", **spec)
        local_s = time.perf_counter() - start
        start = time.perf_counter()
        with get_backend("ray", workers=args.workers):
            up_s = time.perf_counter() - start
            datasets.generate(root / "ray", backend="ray", **spec)
        ray_s = time.perf_counter() - start
        identical = _files(root / "local") == _files(root / "ray")
    finally:
        shutil.rmtree(root, ignore_errors=True)
    lives = args.tools * len(args.scenarios.split(","))
    passes = manifest["rows"]["train/passes.parquet"]
    result = {
        "machine": machine_info(), "ray_version": ray.__version__, "spec": spec, "tool_lives": lives,
        "train_rows": passes, "workers": args.workers,
        "local": {"wall_s": local_s, "lives_per_s": lives / local_s},
        "ray": {"wall_s": ray_s, "cluster_start_s": up_s, "lives_per_s": lives / ray_s},
        "speedup": local_s / ray_s, "speedup_without_start": local_s / (ray_s - up_s),
        "identical_files": identical,
    }
    write_json("dataset_backends.json", result)
    print(f"{lives} lives: local {local_s:.1f} s, ray ({args.workers} workers) {ray_s:.1f} s "
          f"(cluster start {up_s:.1f} s): {result['speedup']:.2f}x; identical files: {identical}")
    return result


if __name__ == "__main__":
    main()
