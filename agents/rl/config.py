"""The RL baselines' declared choices: tasks and their algorithms, policies, defaults, the
hyper-parameters a run may not override, the saved files, and the argument checks.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from gymnasium import spaces
from sb3_contrib import RecurrentPPO
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm

from cnc_gym.machine.features import DEFAULT_LAYOUT, PROGRAMMED

TASKS = ("estimation", "maintenance")


ALGOS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "dqn": DQN, "recurrent_ppo": RecurrentPPO}


#: Algorithms each task accepts (estimation has a continuous action: no DQN).
TASK_ALGOS = {"estimation": ("ppo", "recurrent_ppo"), "maintenance": ("ppo", "dqn", "recurrent_ppo")}


#: SB3 policy of each algorithm: an MLP on the flat stacked observation; sb3-contrib's
#: RecurrentPPO an LSTM (one layer, then the MLP heads) on it.
POLICIES = {"ppo": "MlpPolicy", "dqn": "MlpPolicy", "recurrent_ppo": "MlpLstmPolicy"}


#: Algorithms whose policy carries a hidden state (no frame stack needed: ``n_stack`` 1).
RECURRENT = ("recurrent_ppo",)


#: Algorithms whose training resumes exactly from a checkpoint (``cnc_gym.agents.rl_checkpoint``): the
#: on-policy ones (DQN's replay buffer is not checkpointed: ``ValueError``).
RESUMABLE = ("ppo", "recurrent_ppo")


#: Models are trained and loaded on the CPU (reproducible parameters).
DEVICE = "cpu"


#: torch intra-op threads while training / predicting (restored afterwards): the parameters
#: then do not depend on the machine's core count (reductions split over threads round
#: differently), and the small MLPs run fastest on one thread (several threads slow down badly
#: on a busy machine).
TORCH_THREADS = 1


#: Defaults of ``train``.
DEFAULT_N_STACK = 4


DEFAULT_N_ENVS = 4


DEFAULT_TIMESTEPS = 100_000


DEFAULT_CHECKPOINT_EVERY = 10


#: ``VecNormalize``: standardised observations are clipped to +-CLIP_OBS; epsilon under the root.
CLIP_OBS = 10.0


NORM_EPSILON = 1e-8


#: Discount: estimation is a contextual bandit (the action changes nothing); maintenance is not.
ESTIMATION_GAMMA = 0.0


MAINTENANCE_GAMMA = 0.99


#: Default hyperparameters (``algo_kwargs`` overrides any of them). PPO: a rollout is
#: ``n_steps`` steps per sub-env; DQN: a replay buffer far below SB3's 1e6 default.
PPO_DEFAULTS: dict[str, Any] = {"learning_rate": 3e-4, "n_steps": 128, "batch_size": 64, "n_epochs": 10,
                                "gae_lambda": 0.95, "clip_range": 0.2, "ent_coef": 0.0}


DQN_DEFAULTS: dict[str, Any] = {"learning_rate": 1e-4, "buffer_size": 50_000, "learning_starts": 1_000,
                                "batch_size": 64, "train_freq": 4, "gradient_steps": 1,
                                "target_update_interval": 1_000, "exploration_fraction": 0.2,
                                "exploration_final_eps": 0.05}


#: Constructor arguments ``train`` sets itself: not accepted in ``algo_kwargs``.
RESERVED_ALGO_KWARGS = ("policy", "env", "seed", "device", "verbose", "policy_kwargs")


#: Hyperparameters SB3 turns into schedules (cloudpickled in ``model.zip``); ``load`` passes
#: their plain values back and SB3's ``_setup_model`` rebuilds the schedules.
SCHEDULED_HYPERPARAMETERS = ("clip_range", "clip_range_vf", "train_freq")


#: ``model.zip`` entries SB3 rebuilds itself at load (``_setup_model``) when given ``None``.
REBUILT_AT_LOAD = ("lr_schedule", "exploration_schedule", "rollout_buffer_class", "replay_buffer_class")


#: Training-loop state SB3 would cloudpickle (last observations, episode-info buffers): not
#: saved -- a later ``learn`` on a loaded model starts from an env reset with fresh buffers.
UNSAVED_TRAINING_STATE = ("_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer",
                          "ep_success_buffer")


#: Features of the env's reset observation: the programmed conditions (``cnc_gym.machine.features``:
#: what the controller knows before the first pass). The others are zero before the first pass.
RESET_FEATURES = np.array([DEFAULT_LAYOUT.index(name) for name in PROGRAMMED])


#: RUL of the estimator: SOH trend over the last RUL_WINDOW estimates, at least RUL_MIN_POINTS.
RUL_WINDOW = 5


RUL_MIN_POINTS = 2


#: Default number of episodes of ``evaluate``; its ToolSet / callable envs run one sub-env.
DEFAULT_EVAL_EPISODES = 10


EVAL_N_ENVS = 1


#: Saved files and their identification.
MODEL_FILE = "model.zip"


NORMALIZATION_FILE = "normalization.npz"


META_FILE = "agent.json"


SAVE_FORMAT = "cnc-gym-rl-agent"


SAVE_VERSION = 1


NAN = float("nan")


def _check_choice(field: str, value, choices) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{field} must be one of {list(choices)}, got {value!r}")
    return value


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _check_json(field: str, value: dict | None) -> dict:
    """A JSON-serialisable dict (``None`` -> {}): saved as plain JSON, loaded without pickle."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ValueError(f"{field} must be a dict or None, got {type(value).__name__}")
    try:
        json.dumps(value)
    except (TypeError, ValueError):
        raise ValueError(f"{field} must be JSON-serialisable (saved agents load without pickle), "
                         f"got {value!r}") from None
    return dict(value)


def _check_spaces(task: str, observation_space: spaces.Space, action_space: spaces.Space) -> None:
    if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 1:
        raise ValueError(f"env must have a 1-D Box observation space, got {observation_space}")
    wanted = spaces.Box if task == "estimation" else spaces.Discrete
    if not isinstance(action_space, wanted):
        raise ValueError(f"task {task!r} needs a {wanted.__name__} action space, the env has {action_space}")
