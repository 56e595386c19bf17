"""The training and evaluation environments of the RL baselines: the env factory, the vector env,
and the observation normalisation (``ObsNormalization``) every agent applies.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecFrameStack, VecMonitor, VecNormalize

from cnc_gym._util.validation import positive_int
from cnc_gym.agents.episodes import ReplayEstimationEnv, ReplayMaintenanceEnv, ToolSet
from cnc_gym.agents.rl.config import CLIP_OBS, NORM_EPSILON, _check_spaces


def _env_factory(env, task: str, env_kwargs: dict) -> Callable[[], gym.Env]:
    """A function building one gym.Env from a ToolSet, a callable or a registered id."""
    if isinstance(env, ToolSet):
        replay = ReplayEstimationEnv if task == "estimation" else ReplayMaintenanceEnv
        return lambda: replay(env, **env_kwargs)
    if isinstance(env, str):
        return lambda: gym.make(env, **env_kwargs)
    if callable(env) and not isinstance(env, gym.Env):
        def build() -> gym.Env:
            made = env(**env_kwargs)
            if not isinstance(made, gym.Env):
                raise ValueError(f"env must return a gymnasium.Env, got {type(made).__name__}")
            return made
        return build
    raise ValueError("env must be an SB3 VecEnv, a ToolSet, a callable returning a gymnasium.Env or an env id, "
                     f"got {env!r:.80} ({type(env).__name__})")


def _vec_env(env, task: str, n_envs: int | None, seed: int, env_kwargs: dict, default_n: int) -> tuple[VecEnv, bool]:
    """(the base VecEnv, whether it was built here) -- seeded ``seed`` (sub-env i: seed + i)."""
    if isinstance(env, VecEnv):
        if env_kwargs:
            raise ValueError(f"env_kwargs apply to a ToolSet, a callable or an env id, not to a VecEnv; "
                             f"got {env_kwargs!r}")
        if n_envs is not None and positive_int("n_envs", n_envs) != env.num_envs:
            raise ValueError(f"n_envs must be None or the VecEnv's num_envs ({env.num_envs}), got {n_envs!r}")
        venv, owned = env, False
    else:
        n = default_n if n_envs is None else positive_int("n_envs", n_envs)
        factory = _env_factory(env, task, env_kwargs)
        venv, owned = DummyVecEnv([factory] * n), True
    _check_spaces(task, venv.observation_space, venv.action_space)
    venv.seed(seed)
    return venv, owned


@dataclass(frozen=True)
class ObsNormalization:
    """``VecNormalize``'s observation statistics as plain arrays, and its normalisation."""

    mean: np.ndarray  # float64, the stacked observation's shape
    var: np.ndarray  # float64
    count: float
    clip_obs: float
    epsilon: float

    @classmethod
    def from_vec_normalize(cls, venv: VecNormalize) -> "ObsNormalization":
        rms = venv.obs_rms
        return cls(np.array(rms.mean, dtype=np.float64), np.array(rms.var, dtype=np.float64), float(rms.count),
                   float(venv.clip_obs), float(venv.epsilon))

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Exactly ``VecNormalize.normalize_obs`` (float64 arithmetic, float32 result)."""
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs, self.clip_obs
                       ).astype(np.float32)


def _wrap(venv: VecEnv, task: str, n_stack: int, gamma: float) -> VecNormalize:
    stacked = VecFrameStack(VecMonitor(venv), n_stack=n_stack)
    return VecNormalize(stacked, norm_obs=True, norm_reward=task == "maintenance", clip_obs=CLIP_OBS,
                        gamma=gamma, epsilon=NORM_EPSILON)
