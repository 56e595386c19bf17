"""Training an RL baseline: ``train`` (hyper-parameters, vector env, checkpoints, the learning
curve) and its callbacks.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import Logger

from cnc_gym._util.validation import positive_int
from cnc_gym.agents._torch import torch_threads
from cnc_gym.agents.rl.agent import RLAgent, _load_model, _save_model, _space_arrays
from cnc_gym.agents.rl.config import (
    ALGOS,
    DEFAULT_CHECKPOINT_EVERY,
    DEFAULT_N_ENVS,
    DEFAULT_N_STACK,
    DEFAULT_TIMESTEPS,
    DEVICE,
    DQN_DEFAULTS,
    ESTIMATION_GAMMA,
    MAINTENANCE_GAMMA,
    POLICIES,
    PPO_DEFAULTS,
    RESERVED_ALGO_KWARGS,
    RESUMABLE,
    TASK_ALGOS,
    TASKS,
    TORCH_THREADS,
    _check_choice,
    _check_json,
    _check_seed,
)
from cnc_gym.agents.rl.vec import ObsNormalization, _vec_env, _wrap


class LearningCurve(BaseCallback):
    """(timesteps, mean raw episode reward, mean episode length) of the episodes ended in each
    rollout (``VecMonitor`` puts ``info["episode"]`` on an episode's last step)."""

    def __init__(self) -> None:
        super().__init__()
        self.curve: list[tuple[int, float, float]] = []
        self._rewards: list[tuple[float, float]] = []

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", ()):
            episode = info.get("episode")
            if episode is not None:
                self._rewards.append((float(episode["r"]), float(episode["l"])))
        return True

    def _on_rollout_end(self) -> None:
        if self._rewards:
            r, length = np.mean(np.array(self._rewards), axis=0)
            self.curve.append((int(self.num_timesteps), float(r), float(length)))
            self._rewards = []


class TqdmProgress(BaseCallback):
    """A tqdm progress bar of the timesteps (SB3's own bar needs ``rich``)."""

    def _on_training_start(self) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=int(self.locals["total_timesteps"]) - self.model.num_timesteps, unit="step")

    def _on_step(self) -> bool:
        self._bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        self._bar.close()


def _hyperparameters(task: str, algo: str, algo_kwargs: dict) -> dict:
    reserved = sorted(set(algo_kwargs) & set(RESERVED_ALGO_KWARGS))
    if reserved:
        raise ValueError(f"algo_kwargs must not set {reserved}: train sets them (see its arguments)")
    defaults = DQN_DEFAULTS if algo == "dqn" else PPO_DEFAULTS
    gamma = ESTIMATION_GAMMA if task == "estimation" else MAINTENANCE_GAMMA
    return {**defaults, "gamma": gamma, **algo_kwargs}


def train(env, task: str = "estimation", algo: str = "ppo", total_timesteps: int = DEFAULT_TIMESTEPS,
          seed: int = 0, n_stack: int = DEFAULT_N_STACK, n_envs: int | None = None,
          policy_kwargs: dict | None = None, algo_kwargs: dict | None = None, env_kwargs: dict | None = None,
          progress: bool = False, callback: BaseCallback | None = None, checkpoint_dir: str | Path | None = None,
          checkpoint_every: int = DEFAULT_CHECKPOINT_EVERY, env_id: str | None = None) -> "RLAgent":
    """Train an SB3 agent on ``env`` (see the module docstring) and return it.

    ``n_envs``: sub-envs built from a ToolSet / callable / id (default ``DEFAULT_N_ENVS``); for a
    VecEnv None or its ``num_envs``. ``algo_kwargs`` override the algorithm's defaults
    (``PPO_DEFAULTS`` / ``DQN_DEFAULTS``, gamma by task); ``env_kwargs`` go to the replay env,
    the callable or ``gym.make``; ``callback`` runs besides the learning-curve recorder.

    ``checkpoint_dir``: a folder for training checkpoints (``cnc_gym.agents.rl_checkpoint``), one every
    ``checkpoint_every`` rollouts. If it holds a checkpoint of the same run (the same task,
    algo, seed, timesteps, stack, hyperparameters, policy and ``env_id`` -- a name the caller
    gives the training data; a checkpoint of another run is a ``ValueError``), training goes on
    from there: on replay envs the result is bit-identical to an uninterrupted run.
    """
    from cnc_gym.agents import rl_checkpoint

    task = _check_choice("task", task, TASKS)
    algo = _check_choice("algo", algo, tuple(ALGOS))
    if algo not in TASK_ALGOS[task]:
        raise ValueError(f"algo {algo!r} cannot train task {task!r} (a continuous action); "
                         f"use one of {list(TASK_ALGOS[task])}")
    total_timesteps = positive_int("total_timesteps", total_timesteps)
    seed = _check_seed(seed)
    n_stack = positive_int("n_stack", n_stack)
    checkpoint_every = positive_int("checkpoint_every", checkpoint_every)
    if checkpoint_dir is not None and algo not in RESUMABLE:
        raise ValueError(f"checkpoint_dir needs an on-policy algo {list(RESUMABLE)} (a {algo!r} replay buffer is "
                         f"not checkpointed), got algo={algo!r}")
    policy_kwargs = _check_json("policy_kwargs", policy_kwargs)
    hyper = _hyperparameters(task, algo, _check_json("algo_kwargs", algo_kwargs))
    env_kwargs = dict(env_kwargs or {})
    base, owned = _vec_env(env, task, n_envs, seed, env_kwargs, DEFAULT_N_ENVS)
    venv = _wrap(base, task, n_stack, float(hyper["gamma"]))
    curve = LearningCurve()
    callbacks: list[BaseCallback] = [curve] + ([TqdmProgress()] if progress else []) + ([callback] if callback else [])
    fingerprint = {"task": task, "algo": algo, "seed": seed, "total_timesteps": total_timesteps, "n_stack": n_stack,
                   "hyperparameters": hyper, "policy_kwargs": policy_kwargs, "env_id": env_id,
                   "num_envs": base.num_envs}
    state, saver = None, None
    if checkpoint_dir is not None:
        checkpoint_dir = Path(checkpoint_dir)
        state = rl_checkpoint.read_state(checkpoint_dir, fingerprint)
        saver = rl_checkpoint.Checkpoint(checkpoint_dir, checkpoint_every, curve, fingerprint,
                                         lambda model, path: _save_model(model, hyper, path),
                                         0.0 if state is None else state.get("wall_s", 0.0))
        callbacks.append(saver)
    clock = time.perf_counter()
    try:
        with torch_threads(TORCH_THREADS):
            if state is None:
                model = ALGOS[algo](POLICIES[algo], venv, seed=seed, device=DEVICE, verbose=0,
                                    policy_kwargs=policy_kwargs, **hyper)
            else:
                model = _load_model(algo, hyper, checkpoint_dir / rl_checkpoint.MODEL_FILE, _space_arrays(venv),
                                    env=venv)
                rl_checkpoint.restore(checkpoint_dir, state, model, venv, curve, seed)
            # a logger with no outputs: SB3's default (verbose=0) creates a folder in the temp dir per run
            model.set_logger(Logger(folder=None, output_formats=[]))
            remaining = total_timesteps - model.num_timesteps
            if remaining > 0:
                model.learn(remaining, callback=CallbackList(callbacks), reset_num_timesteps=state is None)
    finally:
        if owned:
            venv.close()
    agent = RLAgent(model, task, algo, n_stack, ObsNormalization.from_vec_normalize(venv), curve.curve, hyper,
                    policy_kwargs, seed)
    #: training seconds of this model, a resumed run's earlier ones included (to its checkpoint)
    if saver is None:
        agent.train_wall_s = time.perf_counter() - clock
    elif remaining <= 0:  # nothing left to train: the finished run's own time
        agent.train_wall_s = state["wall_s"]
    elif model.num_timesteps >= total_timesteps:  # finished: what its end checkpoint records
        agent.train_wall_s = saver.saved_wall_s
    else:  # a callback stopped it
        agent.train_wall_s = saver.wall_s
    return agent
