"""Environment throughput, compiled core and numpy oracle side by side (issue 12).

    python -m cnc_gym.benchmarks.throughput [--envs 8,64] [--steps 6] [--ppo-steps 2048] [--no-oracle]

Records in benchmarks/results/throughput.json:
* ``single_env``: CNCMill-v0 (default scenario and realism, features, 5 kHz) step time (best
  and median, target <= 1.5 ms), steps/s and real-time factor, on the compiled core and on
  the numpy oracle (tests/oracle/);
* ``vector``: at each ``--envs`` count, env-steps/s of the native vector env (2 worker
  threads), gymnasium's SyncVectorEnv and AsyncVectorEnv (one process per sub-env, as
  ``make_vec(vectorization_mode="async")`` builds it, on this machine's cores); targets:
  native >= 2x sync at 64 envs, >= 1000 env-steps/s, >= 1.5x async at 8 and 64; and that
  native and sync give identical observations and rewards -- the default scenario and
  ``job-shop`` (sub-envs on different parts);
* ``ppo``: the share of stable-baselines3 PPO training wall time spent inside ``env.step`` at
  default PPO settings, compiled and oracle, with CartPole-v1 in the same run; ``ppo_zoo_kwargs``
  the same with the env kwargs of the shipped ``cnc_gym/hyperparams/ppo.yml`` (1 kHz, wear x4).

Targets (issue 23): a default step <= 2.0 ms; native >= 2x sync at 64 envs, >= 1000
env-steps/s, >= 1.5x async at 8 and 64; PPO's share in ``env.step`` <= 70 % at default
settings and <= 50 % with ppo.yml's env kwargs.
"""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np

import cnc_gym  # noqa: F401
from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import machine_info, write_json
from cnc_gym.benchmarks._oracle import wanted


class StepTimer(gym.Wrapper):
    """Accumulates the wall time spent inside ``env.step``."""

    def __init__(self, env):
        super().__init__(env)
        self.seconds = 0.0

    def step(self, action):
        start = time.perf_counter()
        out = self.env.step(action)
        self.seconds += time.perf_counter() - start
        return out


def single_env(steps: int) -> dict:
    env = gym.make("CNCMill-v0")
    env.reset(seed=0)
    for _ in range(30):  # warm-up: kernels, the moment tables of the recurring profiles
        env.step(env.action_space.sample())
    simulated, times = 0.0, []
    for _ in range(steps):
        start = time.perf_counter()
        _, _, term, trunc, info = env.step(env.action_space.sample())
        times.append(time.perf_counter() - start)
        simulated += env.unwrapped._core.sim.program.passes[0].duration
        if term or trunc:
            env.reset()
    wall = float(np.sum(times))
    return {"step_ms_best": 1e3 * min(times), "step_ms_median": 1e3 * float(np.median(times)),
            "steps_per_s": steps / wall, "real_time_factor": simulated / wall}


def vector_envs(n: int, steps: int, modes=("sync", "vector_entry_point", "async"), **env_kwargs) -> dict:
    out = {}
    results = {}
    for mode in modes:
        venv = gym.make_vec("CNCMill-v0", num_envs=n, vectorization_mode=mode, **env_kwargs)
        venv.reset(seed=100)
        rng = np.random.default_rng(0)
        for _ in range(2):  # warm-up (kernels, tables, allocations)
            venv.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
        obs_log, rew_log = [], []
        start = time.perf_counter()
        for _ in range(steps):
            obs, rew, *_ = venv.step(rng.uniform(-1, 1, (n, 1)).astype(np.float32))
            obs_log.append(obs)
            rew_log.append(rew)
        wall = time.perf_counter() - start
        out[mode] = n * steps / wall
        results[mode] = (np.stack(obs_log), np.stack(rew_log))
        venv.close()
    identical = all(np.array_equal(a, b) for a, b in zip(results["sync"], results["vector_entry_point"]))
    row = {"num_envs": n, "steps": steps, **env_kwargs, "sync_env_steps_per_s": out["sync"],
           "native_env_steps_per_s": out["vector_entry_point"],
           "speedup": out["vector_entry_point"] / out["sync"], "identical_results": bool(identical)}
    if "async" in out:
        row["async_env_steps_per_s"] = out["async"]
        row["speedup_vs_async"] = out["vector_entry_point"] / out["async"]
    return row


#: Issue 23's targets (2 cores).
TARGETS = {"single_step_ms_max": 2.0, "vector_speedup_vs_sync_at_64": 2.0, "vector_env_steps_per_s_min": 1000.0,
           "vector_speedup_vs_async": 1.5, "ppo_env_step_share_max": 0.7, "ppo_zoo_env_step_share_max": 0.5}


def zoo_env_kwargs(env_id: str = "CNCMill-v0") -> dict:
    """The env kwargs of the shipped rl-zoo3 PPO file (``cnc_gym.hyperparams.path("ppo")``)."""
    import yaml

    import cnc_gym.hyperparams as hp

    return dict(yaml.safe_load(hp.path("ppo").read_text())[env_id].get("env_kwargs", {}))


def ppo_share(env_id: str, total_steps: int, **kwargs) -> dict:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv

    timer = StepTimer(gym.make(env_id, **kwargs))
    vec = DummyVecEnv([lambda: timer])
    model = PPO("MlpPolicy", vec, seed=0, verbose=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=total_steps)
    wall = time.perf_counter() - start
    return {"env": env_id, "env_kwargs": kwargs, "timesteps": total_steps, "wall_s": wall, "env_step_s": timer.seconds,
            "env_step_share": timer.seconds / wall}


def main(argv=None) -> dict:
    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--envs", default="8,64", help="comma-separated vector sizes")
    parser.add_argument("--steps", type=int, default=6)
    parser.add_argument("--single-steps", type=int, default=100)
    parser.add_argument("--ppo-steps", type=int, default=2048)
    parser.add_argument("--no-oracle", action="store_true", help="skip the numpy oracle's runs")
    args = parser.parse_args(argv)
    run_oracle = wanted(args.no_oracle)
    sizes = [int(v) for v in args.envs.split(",")]
    if not sizes or min(sizes) < 1:
        parser.error(f"--envs must be positive integers, got {args.envs!r}")
    oracle = None
    if run_oracle:
        from cnc_gym.benchmarks._oracle import numpy_oracle

        oracle = numpy_oracle
    single = {"compiled": single_env(args.single_steps)}
    if oracle:
        with oracle():
            single["numpy_oracle"] = single_env(max(args.single_steps // 5, 10))
    for name, row in single.items():
        print(f"single env ({name}): step {row['step_ms_best']:.2f} ms best, {row['step_ms_median']:.2f} median, "
              f"real-time factor {row['real_time_factor']:.0f}")
    vec = {}
    for n in sizes:
        vec[str(n)] = row = vector_envs(n, args.steps)
        print(f"{n} envs: sync {row['sync_env_steps_per_s']:.1f}, async {row['async_env_steps_per_s']:.1f}, "
              f"native {row['native_env_steps_per_s']:.1f} env-steps/s: x{row['speedup']:.2f} sync, "
              f"x{row['speedup_vs_async']:.2f} async, identical {row['identical_results']}")
    big = str(max(sizes))
    job_shop = vector_envs(max(sizes), args.steps, modes=("sync", "vector_entry_point"), scenario="job-shop")
    print(f"{big} envs, job-shop (sub-envs on different parts): sync {job_shop['sync_env_steps_per_s']:.1f}, "
          f"native {job_shop['native_env_steps_per_s']:.1f} env-steps/s: x{job_shop['speedup']:.2f}, "
          f"identical {job_shop['identical_results']}")
    ppo = ppo_share("CNCMill-v0", args.ppo_steps)
    ppo_oracle = None
    if oracle:
        with oracle():
            ppo_oracle = ppo_share("CNCMill-v0", args.ppo_steps)
    zoo = ppo_share("CNCMill-v0", args.ppo_steps, **zoo_env_kwargs())
    cartpole = ppo_share("CartPole-v1", args.ppo_steps)
    print(f"PPO ({args.ppo_steps} steps): env.step share {100 * ppo['env_step_share']:.1f} % "
          + (f"(numpy oracle {100 * ppo_oracle['env_step_share']:.1f} %), " if ppo_oracle else ", ")
          + f"with ppo.yml's env kwargs {100 * zoo['env_step_share']:.1f} %, "
          + f"CartPole-v1: {100 * cartpole['env_step_share']:.1f} %")
    payload = {
        "single_env": single, "vector": vec, "vector_job_shop": job_shop, "ppo": ppo, "ppo_numpy_oracle": ppo_oracle,
        "ppo_zoo_kwargs": zoo, "ppo_cartpole": cartpole,
        "targets": TARGETS,
        "targets_met": {
            "single_step_ms": bool(single["compiled"]["step_ms_best"] <= TARGETS["single_step_ms_max"]),
            "vector_speedup_vs_sync": bool(vec[big]["speedup"] >= TARGETS["vector_speedup_vs_sync_at_64"]),
            "vector_env_steps_per_s": bool(vec[big]["native_env_steps_per_s"] >= TARGETS["vector_env_steps_per_s_min"]),
            "vector_speedup_vs_async": bool(all(r["speedup_vs_async"] >= TARGETS["vector_speedup_vs_async"]
                                                for r in vec.values())),
            "ppo_env_step_share": bool(ppo["env_step_share"] <= TARGETS["ppo_env_step_share_max"]),
            "ppo_zoo_env_step_share": bool(zoo["env_step_share"] <= TARGETS["ppo_zoo_env_step_share_max"])},
        "machine": machine_info(),
    }
    write_json("throughput.json", payload)
    return payload


if __name__ == "__main__":
    main()
