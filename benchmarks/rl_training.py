"""Long training runs of the RL baselines: the models the SOH benchmark uses.

    python -m cnc_gym.benchmarks.rl_training --task estimation|maintenance --algo ppo|recurrent_ppo|dqn
        [--obs features|belief|belief_only] [--belief chip|clock] [--n-stack 4] [--timesteps 2000000] [--seed 0]
        [--checkpoint-every 10] [--checkpoint-dir DIR] [--cache DIR] [--no-progress]
    python -m cnc_gym.benchmarks.rl_training --figure     (redraw the learning-curve figure only)

**Training data** (``shop`` track, ``cnc_gym.effects.realism``'s every nuisance): a pool of fresh,
randomized tool lives of the track's three training scenarios -- ``POOL`` lives each
(seeds ``soh.tool_seed(POOL_SEED, scenario)``: none is a benchmark training, test or
robustness tool), simulated once by the native vector env (``cnc_gym.agents.episodes.record_tools``)
and replayed. Replay, not the live env, because a live step machines a whole part: the
native vector env runs ~100 parts/s on this 2-core machine (``benchmarks/results/
throughput.json``), so 2 M live steps would take ~5.5 h per run against the 45 min target.
Each sub-env replays one scenario's lives (``N_ENVS_PER_SCENARIO`` per scenario, so every
scenario gets the same share of the steps), a life drawn uniformly at each episode start.

**Tasks.** ``estimation``: ``ReplayEstimationEnv(target="current")`` -- the action after the
observation of pass t is scored -|SOH_est - SOH_t|, the filtering problem the benchmark
scores (the live env scores against the SOH after the next pass; trained on that, an agent
lags one pass, ~10 µm on the short nasa-steel lives). ``maintenance``: ``ReplayMaintenanceEnv``
(a ``SHIFT_PASSES`` shift, ``CNCMillMaintenance-v0``'s costs).

**Observations** (normalised by ``VecNormalize``): ``features`` -- the env's 28 pass features;
``belief`` -- the features and the shipped EKF's SOH, its standard deviation and RUL
(``cnc_gym.agents.belief``: the filter runs beside the policy, nominal knowledge only);
``belief_only`` -- the EKF's three entries alone (nothing in them scales with the material:
what a policy needs to carry over to a material it never saw). ``--belief`` names the belief's
filter (``cnc_gym.agents.belief.FILTER_KINDS``): ``chip`` (default) -- ``WearEKF()``, with its chip
state and predictive RUL; ``clock`` -- the chip-blind, clock-RUL filter of the agents trained
before issue 27. The run's entry records it, and ``rl_models.RunSpec.belief`` must name it.
**Algorithms**: ``ppo`` (an MLP on the last ``--n-stack`` observations), ``recurrent_ppo``
(sb3-contrib's LSTM policy; ``--n-stack`` 1), ``dqn`` (maintenance; no checkpoints).

**Outputs** (run name ``<task>-<algo>-<obs>``): the model in ``benchmarks/models/<name>/``
(``RLAgent.save``, no pickle; ``cnc_gym.agents.rl.load`` reads it; the SOH benchmark evaluates it),
the learning curve ``benchmarks/results/rl_curves/<name>.csv`` (timesteps, mean episode
reward, mean episode length, and for estimation the mean |SOH error| per pass), the run's
entry in ``benchmarks/results/rl_training.json`` (wall time, steps/s, the configuration, the
references) and the figure ``docs/figures/rl_learning_curves.png`` (every run's curve; the
Taylor prior and the EKF on the same pool as horizontal references).

**Checkpoints** every ``--checkpoint-every`` rollouts in ``--checkpoint-dir`` (default
``.rl_checkpoints/<name>``): run the same command again after an interruption and it goes on
from the last one, with the same final model as an uninterrupted run (``cnc_gym.agents.rl_checkpoint``).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from cnc_gym.benchmarks._io import parser as benchmark_parser
from cnc_gym.benchmarks._io import CHECKOUT, FIGURES_DIR, RESULTS_DIR, machine_info, shown, write_json
from cnc_gym.benchmarks.rl_models import MODELS as SHIPPED_MODELS
from cnc_gym.benchmarks.rl_models import RunSpec
from cnc_gym._util.atomic import atomic_write

CURVES = RESULTS_DIR / "rl_curves"
RESULTS = "rl_training.json"
FIGURE = FIGURES_DIR / "rl_learning_curves.png"
CHECKPOINTS = (CHECKOUT or Path(".")) / ".rl_checkpoints"
#: Where the trained models go: in a checkout the shipped folder the benchmark loads
#: (benchmarks/models/); installed, the results folder (the wheel's models stay as shipped).
MODELS = SHIPPED_MODELS if CHECKOUT else RESULTS_DIR / "models"

REALISM = "shop"
#: Fresh training lives per scenario (the shop track's training scenarios).
POOL = {"steel-slot": 100, "nasa-cast-iron": 100, "job-shop": 200}
POOL_SEED = 40_000
N_ENVS_PER_SCENARIO = 4
SHIFT_PASSES = 600
DEFAULT_TIMESTEPS = 2_000_000
#: Longer defaults where a run is cheap and still learning at 2 M steps: PPO estimation runs
#: ~7000 steps/s here, and its |SOH error| still falls at 2 M (``rl_curves``), so 10 M steps
#: (~25 min) fit the 45-min budget.
TIMESTEPS = {("estimation", "ppo"): 10_000_000}
#: The issue's target: each training run within 45 min on this 2-core machine.
TARGET_WALL_S = 45 * 60
OBS_KINDS = ("features", "belief", "belief_only")

#: Hyperparameters of the published runs (``cnc_gym.agents.rl`` defaults otherwise). Estimation is a
#: contextual bandit (gamma 0): long rollouts, big batches. Maintenance: a 600-pass shift.
ALGO_KWARGS = {
    ("estimation", "ppo"): {"n_steps": 256, "batch_size": 512, "n_epochs": 5, "learning_rate": 3e-4},
    # RecurrentPPO: 3 epochs of 1024-step batches (~1000 steps/s here; 5 epochs of 512: ~650,
    # 2 M steps in 51 min, over the 45 min target)
    ("estimation", "recurrent_ppo"): {"n_steps": 256, "batch_size": 1024, "n_epochs": 3, "learning_rate": 3e-4},
    ("maintenance", "ppo"): {"n_steps": 512, "batch_size": 512, "n_epochs": 5, "learning_rate": 3e-4,
                             "ent_coef": 0.01},
    ("maintenance", "recurrent_ppo"): {"n_steps": 512, "batch_size": 1024, "n_epochs": 3, "learning_rate": 3e-4,
                                       "ent_coef": 0.01},
    ("maintenance", "dqn"): {"buffer_size": 200_000, "learning_starts": 10_000, "exploration_fraction": 0.1},
}
POLICY_KWARGS = {"ppo": {"net_arch": [128, 128]}, "recurrent_ppo": {"net_arch": [64], "lstm_hidden_size": 64},
                 "dqn": {"net_arch": [128, 128]}}


# --------------------------------------------------------------------------- data

def pool(cache: str | None = None, belief: bool = False, progress: bool = True, kind: str = "chip") -> dict:
    """{scenario: ToolSet}: the training pool (with the belief of filter ``kind`` appended if
    ``belief``: ``cnc_gym.agents.belief.FILTER_KINDS``), from ``cache`` when it is there."""
    from functools import partial

    from cnc_gym.agents.belief import belief_filter, with_belief
    from cnc_gym.agents.episodes import ToolSet
    from cnc_gym.benchmarks import soh

    out = {}
    for sc, n in POOL.items():
        seed = soh.tool_seed(POOL_SEED, sc)
        tools = soh._tools(sc, n, seed, cache, progress, REALISM)
        if belief:
            name = f"belief-{kind}_{REALISM}_{sc}_{n}_{seed}_v{soh.CACHE_VERSION}.npz"
            path = None if cache is None else Path(cache) / name
            if path is not None and path.exists():
                tools = ToolSet.load(path)
            else:
                tools = with_belief(tools, REALISM, partial(belief_filter, kind))
                if path is not None:
                    tools.save(path)
        out[sc] = tools
    return out


def make_env(task: str, pools: dict):
    """A DummyVecEnv: ``N_ENVS_PER_SCENARIO`` replay envs per scenario (scenario order of POOL)."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from cnc_gym.agents.episodes import ReplayEstimationEnv, ReplayMaintenanceEnv

    def factory(tools):
        if task == "estimation":
            return lambda: ReplayEstimationEnv(tools, target="current")
        return lambda: ReplayMaintenanceEnv(tools, SHIFT_PASSES)
    return DummyVecEnv([factory(pools[sc]) for sc in POOL for _ in range(N_ENVS_PER_SCENARIO)])


def references(task: str, pools: dict) -> dict:
    """The horizontal references of the learning curves on the training pool: estimation --
    the Taylor prior's and the EKF's mean |SOH error| per pass (the EKF's from the belief
    columns); maintenance -- the mean shift return of the oracle, of the fixed interval and
    of the threshold policy on the prior and on the EKF (thresholds ``soh_shifts.THRESHOLDS`` tuned
    on these shifts: the references' best)."""
    from cnc_gym.agents.baselines import TaylorPrior
    from cnc_gym.agents.belief import context_for
    from cnc_gym.benchmarks import soh

    if task == "estimation":
        errors: dict[str, list] = {"taylor_prior": [], "ekf": []}
        for sc, tools in pools.items():
            ctx = context_for(sc, REALISM)
            for life in tools:
                truth = np.clip(life.soh[1:], 0.0, 1.0)
                errors["taylor_prior"].append(np.abs(soh.track(TaylorPrior(), ctx, _features_only(life)).soh - truth))
                errors["ekf"].append(np.abs(_belief_track(life).soh - truth))
        return {k: float(np.mean(np.concatenate(v))) for k, v in errors.items()}
    from cnc_gym.agents.episodes import ToolSet
    from cnc_gym.agents.oracle import ShiftOracle
    from cnc_gym.benchmarks.soh_shifts import INTERVAL_SHARES, THRESHOLDS, TrackThreshold, fixed_interval

    shifts = 2
    out: dict[str, list] = {"oracle": [], "fixed_interval": [], "threshold_taylor_prior": [], "threshold_ekf": []}
    for sc, tools in pools.items():
        ctx = context_for(sc, REALISM)
        seeds = [POOL_SEED + j for j in range(shifts)]
        out["oracle"] += [soh.run_shift(tools, ShiftOracle(list(tools), SHIFT_PASSES), ctx, s, SHIFT_PASSES)["return"] for s in seeds]
        raw = ToolSet([_features_only(t) for t in tools])  # the nominal life from the env's features
        out["fixed_interval"].append(max(np.mean([soh.run_shift(tools, fixed_interval(share, ctx, raw), ctx, s,
                                                                SHIFT_PASSES)["return"] for s in seeds])
                                         for share in INTERVAL_SHARES))
        for name in ("taylor_prior", "ekf"):
            tracks = {k: (soh.track(TaylorPrior(), ctx, _features_only(life)) if name == "taylor_prior"
                          else _belief_track(life))
                      for k, life in enumerate(tools)}
            out[f"threshold_{name}"].append(max(np.mean([soh.run_shift(tools, TrackThreshold(tracks, th), ctx, s,
                                                                       SHIFT_PASSES)["return"] for s in seeds])
                                                for th in THRESHOLDS))
    return {k: float(np.mean(v)) for k, v in out.items()}


def _features_only(life):
    """``life`` with the env's default-layout features alone (a belief pool appends the EKF's
    belief after them: ``cnc_gym.agents.belief``)."""
    from dataclasses import replace

    from cnc_gym.machine.features import DEFAULT_LAYOUT

    return replace(life, observations=life.observations[:, :DEFAULT_LAYOUT.size])


def _belief_track(life):
    """The EKF's track of a belief-augmented life, read from its belief columns."""
    from cnc_gym.agents.belief import N_BELIEF
    from cnc_gym.benchmarks.soh import Track

    soh_, std, rul = (life.observations[1:, -N_BELIEF + k].astype(float) for k in range(N_BELIEF))
    return Track((1.0 - soh_) * life.vb_limit, soh_, std, rul)


# --------------------------------------------------------------------------- outputs

def curve_csv(task: str, curve) -> bytes:
    """The learning curve as CSV text (module docstring)."""
    handle = io.StringIO()
    writer = csv.writer(handle, lineterminator="\n")
    header = ["timesteps", "mean_episode_reward", "mean_episode_length"]
    writer.writerow(header + (["mean_abs_soh_error"] if task == "estimation" else []))
    for t, r, length in curve:
        row = [int(t), f"{r:.6g}", f"{length:.6g}"]
        writer.writerow(row + ([f"{-r / length:.6g}"] if task == "estimation" else []))
    return handle.getvalue().encode()


def read_curve(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    return {k: np.array([float(r[k]) for r in rows]) for k in (rows[0] if rows else {})}


def _load_results() -> dict:
    path = RESULTS_DIR / RESULTS
    if path.exists():
        data = json.loads(path.read_text())
        if "runs" in data:
            return data
    return {"runs": {}}


def figure(results: dict | None = None, path: Path | None = None) -> Path:
    """Every run's learning curve, the pool references as horizontal lines (``FIGURE``)."""
    path = FIGURE if path is None else path
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = _load_results() if results is None else results
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    # references in black / gray, the runs in colour
    styles = {"taylor_prior": ("k", "--"), "ekf": ("k", ":"), "oracle": ("tab:gray", ":"),
              "fixed_interval": ("tab:gray", "-."), "threshold_taylor_prior": ("k", "--"),
              "threshold_ekf": ("k", ":")}
    for ax, task in zip(axes, ("estimation", "maintenance")):
        refs = {}
        for name, run in sorted(results["runs"].items()):
            if run["task"] != task:
                continue
            csv_path = CURVES / f"{name}.csv"
            curve = read_curve(csv_path) if csv_path.exists() else {}
            if curve:
                y = curve["mean_abs_soh_error"] if task == "estimation" else curve["mean_episode_reward"]
                ax.plot(curve["timesteps"], y, lw=1, label=f"{run['algo']}, {run['obs']}"
                        + (f", {run['n_stack']} stacked" if run["n_stack"] > 1 else ""))
            refs = run.get("references", refs)
        for ref, value in refs.items():
            color, ls = styles.get(ref, ("tab:blue", ":"))
            ax.axhline(value, color=color, ls=ls, lw=1.4, label=f"{ref} (same pool)")
        if task == "estimation":
            ax.set(yscale="log", ylabel="mean |SOH error| per pass")
        else:
            ax.set(ylabel=f"mean shift return ({SHIFT_PASSES} passes, part values)")
            if refs:  # the first rollouts' returns (thousands of parts' penalties) would hide the references
                top = max(refs.values())
                ax.set_ylim(min(refs.values()) - 0.5 * top, top + 0.1 * top)
                ax.set_xlabel("environment steps (y axis cut: the first returns reach far below)")
        ax.set_title(f"{task}: training pool ({REALISM} track)")
        if not ax.get_xlabel():
            ax.set_xlabel("environment steps")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # a task with no run yet has an empty panel
            ax.legend(fontsize=7, loc="upper right" if task == "estimation" else "lower right", framealpha=0.9)
    fig.tight_layout()
    atomic_write(path, lambda handle: fig.savefig(handle, format="png", dpi=110))
    plt.close(fig)
    return path


# --------------------------------------------------------------------------- the command

def parse(argv=None) -> argparse.Namespace:
    from cnc_gym.agents.belief import FILTER_KINDS
    from cnc_gym.agents.rl import ALGOS, TASK_ALGOS, TASKS

    parser = benchmark_parser(__spec__, __doc__)
    parser.add_argument("--task", choices=TASKS)
    parser.add_argument("--algo", choices=tuple(ALGOS))
    parser.add_argument("--obs", choices=OBS_KINDS, default="features")
    parser.add_argument("--belief", choices=FILTER_KINDS, default="chip",
                        help="the belief's filter (cnc_gym.agents.belief.FILTER_KINDS; default chip)")
    parser.add_argument("--n-stack", type=int, default=None, help="frame stack (default 4; recurrent_ppo 1)")
    parser.add_argument("--timesteps", type=int, default=None,
                        help=f"environment steps (default {DEFAULT_TIMESTEPS}; PPO estimation 10 M: TIMESTEPS)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--checkpoint-every", type=int, default=10, help="rollouts between checkpoints")
    parser.add_argument("--checkpoint-dir", default=None)
    parser.add_argument("--cache", default=None, help="folder for the recorded pool (reused when present)")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--figure", action="store_true", help="only redraw the figure from the results")
    args = parser.parse_args(argv)
    if not args.figure:
        if args.task is None or args.algo is None:
            parser.error("--task and --algo are required (or --figure)")
        if args.algo not in TASK_ALGOS[args.task]:
            parser.error(f"--algo {args.algo} cannot train --task {args.task}; use one of {TASK_ALGOS[args.task]}")
        if args.timesteps is None:
            args.timesteps = TIMESTEPS.get((args.task, args.algo), DEFAULT_TIMESTEPS)
        if args.timesteps < 1:
            parser.error(f"--timesteps must be a positive integer, got {args.timesteps}")
        if args.n_stack is None:
            args.n_stack = 1 if args.algo == "recurrent_ppo" else 4
        if args.n_stack < 1:
            parser.error(f"--n-stack must be a positive integer, got {args.n_stack}")
    return args


def main(argv=None) -> dict:
    from cnc_gym.agents import rl

    args = parse(argv)
    if args.figure:
        figure()
        return _load_results()
    spec = RunSpec(args.task, args.algo, args.obs, args.n_stack, belief=args.belief)
    t0 = time.perf_counter()
    pools = pool(args.cache, belief=True, progress=not args.no_progress, kind=args.belief)
    refs = references(args.task, pools)
    if args.obs != "belief":
        from cnc_gym.agents.belief import N_BELIEF
        from cnc_gym.agents.episodes import ToolSet

        n = next(iter(pools.values()))[0].observations.shape[1] - N_BELIEF
        columns = slice(0, n) if args.obs == "features" else slice(n, None)
        pools = {sc: ToolSet([_columns(life, columns) for life in tools]) for sc, tools in pools.items()}
    data_s = time.perf_counter() - t0
    env = make_env(args.task, pools)
    checkpoint = Path(args.checkpoint_dir) if args.checkpoint_dir else CHECKPOINTS / spec.name
    pool_id = f"{REALISM}-pool-{POOL_SEED}-" + "-".join(f"{sc}:{n}" for sc, n in POOL.items()) + f"-{args.obs}"
    if args.obs != "features":  # a checkpoint of one belief is refused by a run on another
        pool_id += f"-{args.belief}"
    resumed_from = _checkpoint_steps(checkpoint)
    agent = rl.train(env, task=args.task, algo=args.algo, total_timesteps=args.timesteps, seed=args.seed,
                     n_stack=args.n_stack, algo_kwargs=ALGO_KWARGS[(args.task, args.algo)],
                     policy_kwargs=POLICY_KWARGS[args.algo], progress=not args.no_progress,
                     checkpoint_dir=None if args.algo not in rl.RESUMABLE else checkpoint,
                     checkpoint_every=args.checkpoint_every, env_id=pool_id)
    train_s = agent.train_wall_s
    agent.save(MODELS / spec.name)
    CURVES.mkdir(parents=True, exist_ok=True)
    text = curve_csv(args.task, agent.learning_curve)
    atomic_write(CURVES / f"{spec.name}.csv", lambda handle: handle.write(text))
    entry = {
        "task": args.task, "algo": args.algo, "obs": args.obs, "belief": args.belief, "n_stack": args.n_stack,
        "seed": args.seed,
        "timesteps": args.timesteps, "resumed_from_timesteps": resumed_from, "train_wall_s": train_s,
        "steps_per_s": args.timesteps / train_s if train_s > 0 else None, "data_wall_s": data_s,
        "hyperparameters": agent.hyperparameters, "policy_kwargs": agent.policy_kwargs,
        "pool": {"realism": REALISM, "seed": POOL_SEED, "tools": POOL,
                 "passes": {sc: int(sum(t.passes for t in tools)) for sc, tools in pools.items()}},
        "n_envs": env.num_envs, "references": refs, "model": shown(MODELS / spec.name),
        "target_wall_s": TARGET_WALL_S, "machine": machine_info()}
    with _locked():  # runs in parallel processes update the same file
        results = _load_results()
        results["runs"][spec.name] = entry
        write_json(RESULTS, results, RESULTS_DIR)
    figure(results)
    print(json.dumps({k: results["runs"][spec.name][k] for k in ("train_wall_s", "steps_per_s", "references")}))
    return results


@contextmanager
def _locked():
    """An exclusive lock on the results file's lock file (read-modify-write across processes)."""
    import fcntl

    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    with open(RESULTS_DIR / f".{RESULTS}.lock", "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _columns(life, columns: slice):
    from dataclasses import replace

    return replace(life, observations=np.ascontiguousarray(life.observations[:, columns]))


def _checkpoint_steps(folder: Path) -> int:
    """Timesteps of the checkpoint a run resumes from (0: none)."""
    from cnc_gym.agents import rl_checkpoint

    return rl_checkpoint.timesteps(folder)


if __name__ == "__main__":
    main()
