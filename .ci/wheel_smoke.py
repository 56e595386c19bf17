"""The installed-wheel smoke test of ``.ci/run`` (issue 22): run from a folder outside the
checkout, in a fresh venv that holds the wheel and no source tree.

    python wheel_smoke.py VERSION

1. ``cnc_gym`` (and ``cnc_gym.agents``, ``cnc_gym.benchmarks``) import from site-packages;
   ``agents`` and ``benchmarks`` are not import names of the wheel.
2. Every registered scenario of both envs is made, reset and stepped, single and native vector
   env, every observation inside its space.
3. ``cnc-gym demo``, a tiny ``cnc-gym dataset`` and a quick ``cnc-gym benchmark`` (the trained
   RL models loaded from the wheel) run as console scripts and write what they say.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import sysconfig
import time
from pathlib import Path


def check(condition: bool, message: str) -> None:
    if not condition:
        raise SystemExit(f"wheel smoke: {message}")


def imports(version: str) -> None:
    import cnc_gym
    import cnc_gym.agents
    import cnc_gym.benchmarks

    site = Path(sysconfig.get_paths()["purelib"]).resolve()
    for module in (cnc_gym, cnc_gym.agents, cnc_gym.benchmarks):
        where = Path(module.__file__).resolve()
        check(where.is_relative_to(site), f"{module.__name__} imported from {where}, not from {site}")
    check(cnc_gym.__version__ == version, f"cnc_gym.__version__ {cnc_gym.__version__} != {version}")
    for name in ("agents", "benchmarks"):
        check(importlib.util.find_spec(name) is None, f"the wheel installs a top-level {name!r}")
    print(f"imports: cnc_gym {cnc_gym.__version__} from {site}")


def envs() -> None:
    import gymnasium as gym
    import numpy as np

    import cnc_gym  # noqa: F401  (registers the envs)
    from cnc_gym.shop.scenarios import SCENARIOS

    for env_id in ("CNCMill-v0", "CNCMillMaintenance-v0"):
        for scenario in sorted(SCENARIOS):
            start = time.perf_counter()
            env = gym.make(env_id, scenario=scenario)
            obs, info = env.reset(seed=0)
            check(env.observation_space.contains(obs), f"{env_id} {scenario}: reset observation outside its space")
            for _ in range(2):
                obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
                check(env.observation_space.contains(obs), f"{env_id} {scenario}: observation outside its space")
                check(np.isfinite(reward), f"{env_id} {scenario}: reward {reward}")
            env.close()
            vec = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", scenario=scenario)
            obs, _ = vec.reset(seed=0)
            obs, reward, *_ = vec.step(vec.action_space.sample())
            check(vec.observation_space.contains(obs) and np.all(np.isfinite(reward)),
                  f"{env_id} {scenario}: vector env step")
            vec.close()
            print(f"envs: {env_id} {scenario} ok ({time.perf_counter() - start:.1f} s)")


def command(*args: str) -> None:
    exe = Path(sys.executable).parent / "cnc-gym"  # the console script the wheel installed
    check(exe.is_file(), f"no cnc-gym console script beside {sys.executable}")
    start = time.perf_counter()
    done = subprocess.run([exe, *args], capture_output=True, text=True)
    check(done.returncode == 0, f"cnc-gym {' '.join(args)} exited {done.returncode}:\n{done.stdout[-3000:]}\n"
                                f"{done.stderr[-3000:]}")
    print(f"cnc-gym {' '.join(args)}: ok ({time.perf_counter() - start:.0f} s)")


def main(version: str) -> int:
    check(not any(Path(p or ".").resolve().joinpath("pyproject.toml").is_file() for p in sys.path),
          f"a source checkout is on sys.path: {sys.path}")
    imports(version)
    envs()
    command("demo", "--out", "demo")
    check(any(Path("demo").glob("*.png")), "cnc-gym demo wrote no figure")
    command("dataset", "--out", "dataset", "--scenarios", "steel-slot", "--tools", "2", "--wear-scale", "20",
            "--no-progress")
    check((Path("dataset") / "manifest.json").is_file(), "cnc-gym dataset wrote no manifest.json")
    command("benchmark", "--quick", "--seeds", "1", "--tracks", "shop", "--out", "benchmark", "--no-progress",
            "--methods", "taylor_prior,ekf,rl_belief")
    results = json.loads((Path("benchmark") / "soh.json").read_text())
    check("rl_belief" in json.dumps(results["tracks"]), "the benchmark scored no RL model")
    print(f"wheel smoke: all ok in {os.getcwd()}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
