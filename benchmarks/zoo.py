"""rl-zoo3 on the shipped hyper-parameter files (cnc_gym/hyperparams, issue 13 s3).

    python -m cnc_gym.benchmarks.zoo [--timesteps 8192] [--baseline-timesteps 2048] [--logs DIR]

For every (algo, env id) of the shipped files, one ``python -m rl_zoo3.train --algo ALGO --env
ENV --gym-packages cnc_gym --conf-file FILE -n TIMESTEPS --eval-freq -1 --seed 0 --num-threads
1`` in a subprocess, with the file's tuned settings (env_kwargs, n_envs, VecNormalize). Records
in benchmarks/results/zoo.json per run: ``fps`` (env steps / s of ``model.learn``: rollouts and
updates; the child process times rl-zoo3's ``ExperimentManager.learn``), ``sb3_logged_fps``
(the last fps stable-baselines3 printed, logged after a rollout, before its update; DQN's
every 4 episodes), ``steps_per_wall_s`` (timesteps / the
whole process's wall time: imports, env construction, numba cache load, saving), the episodes
rl-zoo3's Monitor logged (``monitor.csv``: the training episodes, exploration included), their
mean reward and length over the first and the last ``window`` episodes, and ``monitor_fps``
(the finished episodes' steps / the last one's Monitor time). With
``--baseline-timesteps`` > 0 also the command of the issue, rl-zoo3's defaults (``--algo ppo
--env CNCMill-v0`` without a conf file: 1 env, 5 kHz, full tool lives), with torch's default
threads and with ``--num-threads 1``, for that many steps.

No evaluation env: rl-zoo3 2.9 builds it without the conf file's env_kwargs (the defaults:
5 kHz, ~330-pass lives) unless ``--eval-env-kwargs`` repeats them.
"""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cnc_gym.hyperparams as hp
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import CHECKOUT, machine_info, write_json
from cnc_gym.benchmarks._io import require
from cnc_gym.benchmarks._io import shown as shown_path

yaml = require("yaml", "zoo")

FPS = re.compile(r"^\|\s+fps\s+\|\s+([0-9.eE+-]+)\s+\|", re.M)
LEARN = re.compile(r"^ZOO_LEARN ([0-9.eE+-]+) ([0-9]+)$", re.M)
#: ``python -m rl_zoo3.train ARGS`` with ``ExperimentManager.learn`` timed: the same run, one
#: line more (the wall time of ``model.learn`` and the steps it took).
CHILD = """
import sys, time
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.train import train
learn = ExperimentManager.learn
def timed(self, model):
    start = time.perf_counter()
    learn(self, model)
    print(f"ZOO_LEARN {time.perf_counter() - start} {model.num_timesteps}", flush=True)
ExperimentManager.learn = timed
sys.argv = ["rl_zoo3.train", *sys.argv[1:]]
train()
"""


def _runs() -> list[tuple[str, str, dict]]:
    """(algo, env id, its hyper-parameters) of every shipped file's every entry."""
    return [(algo, env_id, params) for algo in hp.ALGOS
            for env_id, params in yaml.safe_load(hp.path(algo).read_text()).items()]


def _episodes(run_dir: Path) -> list[tuple[float, float, int]]:
    """(t [s], reward, length) of every episode of the run's Monitor files, in time order."""
    rows = []
    for path in sorted(run_dir.glob("*.monitor.csv")):
        with open(path) as handle:
            next(handle)  # the '#{"t_start": ...}' line
            rows += [(float(r["t"]), float(r["r"]), int(r["l"])) for r in csv.DictReader(handle)]
    return sorted(rows)


def _summary(episodes, window: int) -> dict:
    def mean(rows, k):
        return sum(r[k] for r in rows) / len(rows) if rows else None

    window = max(1, min(window, len(episodes) // 2))  # the first and the last episodes do not overlap
    first, last = episodes[:window], episodes[-window:]
    # every sub-env's Monitor clock starts at its construction; they step together (DummyVecEnv)
    steps = sum(r[2] for r in episodes)
    return {"episodes": len(episodes), "window": min(window, len(episodes)),
            "monitor_fps": steps / episodes[-1][0] if episodes else None,
            "first_mean_reward": mean(first, 1), "final_mean_reward": mean(last, 1),
            "first_mean_length": mean(first, 2), "final_mean_length": mean(last, 2)}


def _fmt(value, width: int = 9, digits: int = 1) -> str:
    return f"{value:{width}.{digits}f}" if value is not None else "-".rjust(width)


def train(algo: str, env_id: str, timesteps: int, logs: Path, conf_file: Path | None, window: int,
          threads: bool = True) -> dict:
    """One ``rl_zoo3.train`` run in a subprocess; its numbers."""
    folder = Path(tempfile.mkdtemp(prefix=f"{algo}-{env_id}-", dir=logs))
    command = ["--algo", algo, "--env", env_id, "--gym-packages", "cnc_gym",
               "-n", str(timesteps), "--log-folder", str(folder), "--eval-freq", "-1", "--seed", "0"]
    if conf_file is not None:
        command += ["--conf-file", str(conf_file)]
    if threads:
        command += ["--num-threads", "1"]
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", CHILD, *command], cwd=CHECKOUT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({out.returncode}):\n{out.stdout[-2000:]}\n{out.stderr[-2000:]}")
    run_dir = folder / algo / f"{env_id}_1"
    fps = [float(v) for v in FPS.findall(out.stdout)]
    learn_s, steps = LEARN.findall(out.stdout)[-1]
    learn_s, steps = float(learn_s), int(steps)
    assert (run_dir / f"{env_id}.zip").is_file(), f"no model saved in {run_dir}"
    shown = " ".join(["python -m rl_zoo3.train"] + command).replace(str(folder), "LOGS")
    if conf_file is not None:
        shown = shown.replace(str(conf_file), shown_path(conf_file))
    return {"algo": algo, "env": env_id, "command": shown,
            "timesteps": steps, "fps": steps / learn_s, "learn_s": learn_s, "sb3_logged_fps": fps[-1] if fps else None,
            "wall_s": wall, "steps_per_wall_s": steps / wall, **_summary(_episodes(run_dir), window)}


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--timesteps", type=int, default=8192, help="env steps of each shipped file's run")
    parser.add_argument("--baseline-timesteps", type=int, default=2048,
                        help="env steps of rl-zoo3's defaults (0: skip); its PPO collects 2048 per rollout")
    parser.add_argument("--window", type=int, default=10,
                        help="episodes of the first and final mean reward (at most half of those run)")
    parser.add_argument("--logs", default=None, help="keep the rl-zoo3 log folders there (default: a temporary one)")
    args = parser.parse_args(argv)
    out: dict = {"machine": machine_info(), "timesteps": args.timesteps, "runs": {},
                 "load_average_1min_before": os.getloadavg()[0]}  # the machine is shared: a busy one runs slower
    with tempfile.TemporaryDirectory() as tmp:
        logs = Path(args.logs) if args.logs else Path(tmp)
        logs.mkdir(parents=True, exist_ok=True)
        for algo, env_id, params in _runs():
            row = train(algo, env_id, args.timesteps, logs, hp.path(algo), args.window)
            row.update(env_kwargs=params.get("env_kwargs", {}), n_envs=params.get("n_envs", 1),
                       normalize=params.get("normalize", False))
            out["runs"][f"{algo}/{env_id}"] = row
            print(f"{algo:9s} {env_id:22s} fps {_fmt(row['fps'], 6, 0)}  reward {_fmt(row['first_mean_reward'])} -> "
                  f"{_fmt(row['final_mean_reward'])} ({row['episodes']} episodes, {row['wall_s']:.0f} s)", flush=True)
        if args.baseline_timesteps > 0:
            out["baseline_rl_zoo3_defaults"] = {}
            for name, threads in (("torch_default_threads", False), ("num_threads_1", True)):
                row = train("ppo", "CNCMill-v0", args.baseline_timesteps, logs, None, args.window, threads=threads)
                out["baseline_rl_zoo3_defaults"][name] = row
                print(f"baseline: rl-zoo3 defaults, ppo CNCMill-v0, {name}: fps {_fmt(row['fps'], 0, 0)} "
                      f"({row['wall_s']:.0f} s)", flush=True)
    try:
        import rl_zoo3
        import sb3_contrib
        import stable_baselines3
        import torch

        out["versions"] = {"rl_zoo3": rl_zoo3.__version__, "sb3_contrib": sb3_contrib.__version__,
                           "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__}
    except ImportError:
        pass
    out["load_average_1min_after"] = os.getloadavg()[0]
    write_json("zoo.json", out)
    return out


if __name__ == "__main__":
    main()
