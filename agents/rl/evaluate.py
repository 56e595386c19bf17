"""Evaluating a trained agent on fresh episodes (``evaluate``).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

from cnc_gym._util.validation import positive_int
from cnc_gym.agents.rl.agent import RLAgent
from cnc_gym.agents.rl.config import DEFAULT_EVAL_EPISODES, EVAL_N_ENVS, _check_seed
from cnc_gym.agents.rl.vec import _vec_env
from cnc_gym.envs import soh_from_action


def evaluate(agent: RLAgent, env, n_episodes: int = DEFAULT_EVAL_EPISODES, seed: int = 0,
             env_kwargs: dict | None = None) -> dict:
    """Deterministic episodes of ``agent`` on ``env`` (a VecEnv, ToolSet, callable or env id,
    as in ``train``; ToolSet / callable / id: one sub-env seeded ``seed``; a VecEnv is
    re-seeded ``seed``). Sub-env i of a VecEnv runs (n_episodes + i) // num_envs episodes, so
    short episodes are not favoured. Returns ``n_episodes``, ``episode_rewards`` (raw),
    ``mean_reward``, ``std_reward``, ``mean_length`` and for estimation ``soh_mae``."""
    n_episodes = positive_int("n_episodes", n_episodes)
    seed = _check_seed(seed)
    venv, owned = _vec_env(env, agent.task, None, seed, dict(env_kwargs or {}), EVAL_N_ENVS)
    if venv.observation_space.shape[0] * agent.n_stack != agent.stacked_size:
        raise ValueError(f"env observations have {venv.observation_space.shape[0]} features, the agent expects "
                         f"{agent.n_features}")
    try:
        rewards, lengths, errors = _run_episodes(agent, venv, n_episodes)
    finally:
        if owned:
            venv.close()
    result = {"n_episodes": n_episodes, "episode_rewards": rewards, "mean_reward": float(np.mean(rewards)),
              "std_reward": float(np.std(rewards)), "mean_length": float(np.mean(lengths))}
    if agent.task == "estimation":
        result["soh_mae"] = float(np.mean(errors))
    return result


def _run_episodes(agent: RLAgent, venv: VecEnv, n_episodes: int) -> tuple[list[float], list[int], list[float]]:
    n = venv.num_envs
    targets = np.array([(n_episodes + i) // n for i in range(n)])
    counts, returns, lengths = np.zeros(n, dtype=int), np.zeros(n), np.zeros(n, dtype=int)
    episode_rewards: list[float] = []
    episode_lengths: list[int] = []
    errors: list[float] = []
    stack = StackedObservations(n, agent.n_stack, venv.observation_space)
    stacked = stack.reset(venv.reset())
    hidden, starts = None, np.ones(n, dtype=bool)
    while (counts < targets).any():
        if agent.recurrent:
            actions, hidden = agent.predict(stacked, hidden, starts)
        else:
            actions = agent.predict(stacked)
        obs, rewards, dones, infos = venv.step(actions)
        starts = np.asarray(dones, dtype=bool)
        stacked, infos = stack.update(obs, dones, infos)
        for i in np.flatnonzero(counts < targets):
            returns[i] += rewards[i]
            lengths[i] += 1
            if agent.task == "estimation":
                errors.append(abs(soh_from_action(actions[i]) - float(np.clip(infos[i]["soh"], 0.0, 1.0))))
            if dones[i]:
                episode_rewards.append(float(returns[i]))
                episode_lengths.append(int(lengths[i]))
                counts[i] += 1
                returns[i], lengths[i] = 0.0, 0
    return episode_rewards, episode_lengths, errors
