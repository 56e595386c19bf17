"""Soak test: random actions on every scenario under ``realism="shop"`` (issue 12).

    python -m cnc_gym.benchmarks.soak [--steps 1000000] [--envs 8] [--max-wall-s 3600]

The native vector env (``--envs`` sub-envs, 2 worker threads) of ``CNCMill-v0`` with
``realism="shop"`` and randomized episodes runs each scenario in turn, ``--block`` steps at a
time, until ``--steps`` env-steps are done or ``--max-wall-s`` has passed (then the steps
done are recorded, with the target). Every observation is checked for NaN/inf and against the
observation space, every reward for finiteness; the traced Python memory (numpy's buffers
included) and the process's peak RSS are recorded ten times along the run. Results ->
benchmarks/results/soak.json (written after every block, atomically, so an interrupted soak
keeps what it did).
"""

from __future__ import annotations

import resource
import time
import tracemalloc

import gymnasium as gym
import numpy as np

import cnc_gym  # noqa: F401
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import machine_info, write_json
from cnc_gym.shop.scenarios import SCENARIOS


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--steps", type=int, default=1_000_000)
    parser.add_argument("--envs", type=int, default=8)
    parser.add_argument("--block", type=int, default=50, help="vector steps per scenario visit")
    parser.add_argument("--max-wall-s", type=float, default=float("inf"))
    parser.add_argument("--out", default="soak.json")
    args = parser.parse_args(argv)
    for name in ("steps", "envs", "block"):
        if getattr(args, name) < 1:
            parser.error(f"--{name} must be a positive integer, got {getattr(args, name)}")
    names = list(SCENARIOS)
    envs = {name: gym.make_vec("CNCMill-v0", num_envs=args.envs, vectorization_mode="vector_entry_point",
                               scenario=name, realism="shop", randomize=True) for name in names}
    rng = np.random.default_rng(0)
    for k, (name, venv) in enumerate(envs.items()):
        venv.reset(seed=1000 * k)
    tracemalloc.start()
    per = {name: {"steps": 0, "episodes": 0, "bad_steps": 0, "wall_s": 0.0} for name in names}
    memory, rss, done, bad = [], [], 0, 0
    start = time.perf_counter()
    next_mark = sorted(set(np.linspace(0, args.steps, 11).astype(int)[1:]))  # memory every 10 % of the steps

    def record(final: bool) -> dict:
        payload = {"steps": done, "target_steps": args.steps, "realism": "shop", "num_envs": args.envs,
                   "scenarios": per, "episodes": sum(p["episodes"] for p in per.values()), "bad_steps": bad,
                   "wall_s": time.perf_counter() - start, "complete": bool(done >= args.steps), "final": final,
                   "traced_memory_bytes": memory, "peak_rss_mb": rss,
                   "memory_growth_bytes": memory[-1] - memory[1] if len(memory) > 2 else 0, "machine": machine_info()}
        write_json(args.out, payload)
        return payload

    memory.append(tracemalloc.get_traced_memory()[0])
    rss.append(_rss_mb())
    while done < args.steps and time.perf_counter() - start < args.max_wall_s:
        for name, venv in envs.items():
            t0 = time.perf_counter()
            for _ in range(args.block):
                if done >= args.steps:
                    break
                obs, reward, term, trunc, _ = venv.step(rng.uniform(-1, 1, (args.envs, 1)).astype(np.float32))
                ok = np.isfinite(obs).all(axis=1) & np.isfinite(reward)
                ok &= np.array([venv.single_observation_space.contains(o) for o in obs])
                bad += int((~ok).sum())
                per[name]["bad_steps"] += int((~ok).sum())
                per[name]["episodes"] += int((term | trunc).sum())
                per[name]["steps"] += args.envs
                done += args.envs
                while next_mark and done >= next_mark[0]:
                    next_mark.pop(0)
                    memory.append(tracemalloc.get_traced_memory()[0])
                    rss.append(_rss_mb())
            per[name]["wall_s"] += time.perf_counter() - t0
            if done >= args.steps or time.perf_counter() - start >= args.max_wall_s:
                break
        record(final=False)
    memory.append(tracemalloc.get_traced_memory()[0])
    rss.append(_rss_mb())
    tracemalloc.stop()
    payload = record(final=True)
    print(f"{done} steps ({'complete' if payload['complete'] else f'of {args.steps}: wall limit'}), "
          f"{payload['episodes']} episodes, {bad} bad, {payload['wall_s']:.0f} s, traced memory "
          f"{memory[1] / 1e6:.1f} -> {memory[-1] / 1e6:.1f} MB, peak RSS {rss[-1]:.0f} MB")
    for venv in envs.values():
        venv.close()
    return payload


if __name__ == "__main__":
    main()
