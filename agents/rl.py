"""Reinforcement-learning baselines with stable-baselines3 and sb3-contrib: PPO or RecurrentPPO
for SOH estimation, PPO, RecurrentPPO or DQN for tool maintenance.

**What is trained.** ``train(env, task, algo)`` fits an SB3 ``MlpPolicy`` (``algo="ppo"`` /
``"dqn"``) or sb3-contrib's ``MlpLstmPolicy`` (``"recurrent_ppo"``: an LSTM carries the
history, so ``n_stack`` 1 is the usual choice) on

* ``task="estimation"`` -- ``CNCMill-v0``'s problem: observation the pass features (28 by default, see
  ``cnc_gym.envs``), action Box(-1, 1, (1,)) read as SOH = (a + 1) / 2, reward -|SOH_est -
  SOH_true|. PPO only (DQN needs a discrete action: ``ValueError``). The action does not change
  the machine, so future rewards do not depend on it: the problem is a contextual bandit and
  PPO runs with ``ESTIMATION_GAMMA`` = 0 (the advantage is the immediate reward minus the
  value, the lowest-variance choice); the reward is not normalised (it already lies in
  [-1, 0]).
* ``task="maintenance"`` -- ``CNCMillMaintenance-v0``'s: Discrete(2), 0 = continue, 1 = replace
  the tool; PPO or DQN, ``MAINTENANCE_GAMMA``, reward normalised by ``VecNormalize``.

``env`` is an SB3 ``VecEnv`` (e.g. ``cnc_gym.agents.sb3_vec.SB3VecEnv``, the native batched simulator),
a ``ToolSet`` of recorded tool lives (``n_envs`` replay envs -- ``ReplayEstimationEnv`` or
``ReplayMaintenanceEnv`` with ``env_kwargs`` -- in a ``DummyVecEnv``, sub-env i seeded
``seed + i``), a callable returning a ``gym.Env`` (``n_envs`` copies), or a registered env id.
Whatever it is, it is wrapped ``VecMonitor`` (raw episode rewards for the learning curve) ->
``VecFrameStack(n_stack)`` (the observation history: the last ``n_stack`` observations side by
side, oldest first; after a reset zeros with the reset observation in the last slot) ->
``VecNormalize`` (running mean / variance of the stacked observation; clip ``CLIP_OBS``,
epsilon ``NORM_EPSILON``; its reward discount is the algorithm's gamma).

**Checkpoints** (``checkpoint_dir``, on-policy algos): ``cnc_gym.agents.rl_checkpoint`` saves the whole
training state every ``checkpoint_every`` rollouts and at the end; calling ``train`` again
with the same arguments resumes from it, bit-identically on replay envs (module docstring
there). ``cnc_gym.benchmarks.rl_training`` is the command that uses it.

**Seeds.** ``seed`` seeds the model (python, numpy, torch, the action space) and the env (SB3
passes ``seed + i`` to sub-env i at its first reset; a VecEnv that was given its own seed is
re-seeded with this one): the same arguments give the same parameters (torch on the CPU with
``TORCH_THREADS`` intra-op threads, set for the training and restored afterwards).

**Learning curve.** ``RLAgent.learning_curve``: (timesteps, mean raw reward of the episodes
that ended during the rollout) after every rollout in which an episode ended, timesteps
strictly increasing.

**The agent** (``RLAgent``) holds the SB3 model, the task, ``n_stack`` and a snapshot of the
``VecNormalize`` observation statistics as plain numpy arrays (``ObsNormalization``).
``predict(stacked_observations)`` normalises exactly as ``VecNormalize.normalize_obs`` does --
``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)`` in float64, then float32 --
and returns the deterministic action. For the estimation task it is also an SOH estimator with
the baselines' interface (``cnc_gym.agents.baselines``):

* ``reset(context, first_observation=None)`` -- the frame stack as ``VecFrameStack`` builds it
  at a reset: zeros with the env's reset observation (``ToolLife.observations[0]``) in the last
  slot. Without ``first_observation`` it is built at the first ``update`` from that pass's
  observation: the env's reset observation holds only what the controller knows before the
  first pass -- the commanded spindle speed, feed, depth and the material id
  (``RESET_FEATURES``), the same in every pass -- and zeros elsewhere.
* ``update(observation)`` -- a post-pass observation enters the stack (the oldest leaves).
* ``estimate()`` -- SOH = (a + 1) / 2 of the policy's action, in [0, 1]; VB = (1 - SOH)
  VB_limit. **Lag:** the env scores the action taken on the observations up to pass t against
  the SOH *after pass t + 1* (the reward of the step that cuts it), so the estimate after
  ``update(obs_t)`` is the policy's SOH for the end of the next pass -- lower than SOH_t by about
  one pass's wear. An agent trained on ``ReplayEstimationEnv(target="current")`` (as
  ``cnc_gym.benchmarks.rl_training`` trains) has no lag: its action is scored against SOH_t.
  A recurrent agent first runs its LSTM on the reset observation, then on each update, as
  in training; its hidden state restarts at ``reset``. ``soh_std`` is ``nan``: a deterministic PPO policy gives no uncertainty. The
  RUL comes from the trend of the last ``RUL_WINDOW`` SOH estimates against the cumulative cut
  time (feature ``CUT_TIME_FEATURE``): least-squares slope s < 0, ``rul_seconds = SOH / -s``,
  ``rul_passes = rul_seconds`` / the mean cut time per pass over the window; ``nan`` with fewer
  than ``RUL_MIN_POINTS`` estimates or no cut-time spread, 0 at SOH 0, ``inf`` when the SOH is
  not falling.
  Before any observation every field is ``nan``.

**Saved** (``RLAgent.save(directory)``) as three files, each written atomically (temporary file
in the folder, then ``os.replace``; ``agent.json`` last): ``model.zip`` (SB3's ``model.save``),
``normalization.npz`` (the statistics and the spaces' bounds, numeric arrays only) and
``agent.json`` (format, version, task, algo, n_stack, the hyperparameters, the policy kwargs,
the learning curve). ``RLAgent.load(directory)`` reads them **without unpickling anything**: the
statistics with ``np.load(allow_pickle=False)`` (never ``VecNormalize.load``, which unpickles),
the model with SB3's ``PPO.load`` / ``DQN.load`` given ``custom_objects`` for every entry SB3
had cloudpickled in ``model.zip`` (the spaces rebuilt from ``normalization.npz``, the policy
class, the schedules and buffer classes, which SB3 rebuilds from plain hyperparameters), and
the weights through ``torch.load(weights_only=True)``. That is why ``policy_kwargs`` and
``algo_kwargs`` must be JSON-serialisable (e.g. ``net_arch``; not an activation class). A loaded
agent predicts exactly what the saved one did. ``load`` seeds the global RNGs with the training
seed (SB3's ``_setup_model`` does).

``evaluate(agent, env, n_episodes, seed)`` runs deterministic episodes (the agent's own
normalisation and a frame stack like ``VecFrameStack``'s) and reports the mean and std of the
raw episode rewards, the mean length and, for estimation, the SOH mean absolute error
|SOH_est - clip(info["soh"], 0, 1)| over every step.
"""

from __future__ import annotations

import json
import time
import zipfile
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from sb3_contrib import RecurrentPPO
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecFrameStack, VecMonitor, VecNormalize
from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

from cnc_gym.agents._torch import torch_threads
from cnc_gym.agents.baselines import CUT_TIME_FEATURE, Estimate, EstimatorContext
from cnc_gym.machine.features import DEFAULT_LAYOUT, PROGRAMMED
from cnc_gym.agents.episodes import ReplayEstimationEnv, ReplayMaintenanceEnv, ToolSet
from cnc_gym._util.atomic import atomic_write
from cnc_gym._util.validation import positive_int
from cnc_gym.envs import soh_from_action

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


# --------------------------------------------------------------------------- checks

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


# --------------------------------------------------------------------------- envs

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


# --------------------------------------------------------------------------- callbacks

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


# --------------------------------------------------------------------------- normalisation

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


# --------------------------------------------------------------------------- training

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


def _space_arrays(venv: VecEnv) -> dict[str, np.ndarray]:
    """The spaces' bounds as ``normalization.npz`` keeps them (``_custom_objects``)."""
    arrays = {"observation_low": venv.observation_space.low, "observation_high": venv.observation_space.high}
    if isinstance(venv.action_space, spaces.Box):
        arrays["action_low"], arrays["action_high"] = venv.action_space.low, venv.action_space.high
    else:
        arrays["action_n"] = np.int64(venv.action_space.n)
    return arrays


def _save_model(model: BaseAlgorithm, hyper: dict, path: Path) -> None:
    """``model.zip`` without any entry ``_load_model`` would have to unpickle (atomic)."""
    def check(written: Path) -> None:
        pickled = _pickled_entries(written) - set(_custom_objects(type(model), hyper, _space_arrays(model.env or model)))
        if pickled:
            raise ValueError(f"the model has entries SB3 pickles, which RLAgent.load would not read: {sorted(pickled)}")
    atomic_write(path, lambda handle: model.save(handle, exclude=list(UNSAVED_TRAINING_STATE)), check=check)


def _load_model(algo: str, hyper: dict, model_path: Path, arrays: dict, env=None) -> BaseAlgorithm:
    """SB3's ``load`` of a ``_save_model`` file, reading no pickle."""
    objects = _custom_objects(ALGOS[algo], hyper, arrays)
    pickled = _pickled_entries(model_path) - set(objects)
    if pickled:
        raise ValueError(f"{model_path} holds pickled entries {sorted(pickled)}; RLAgent.load reads no pickle")
    return ALGOS[algo].load(model_path, env=env, device=DEVICE, custom_objects=objects)


def load(directory: str | Path) -> "RLAgent":
    """A saved agent (``RLAgent.save``), read without unpickling anything (``RLAgent.load``)."""
    return RLAgent.load(directory)


def _algo_name(algo_cls: type[BaseAlgorithm]) -> str:
    return next(name for name, cls in ALGOS.items() if cls is algo_cls)


# --------------------------------------------------------------------------- the agent

class RLAgent:
    """A trained SB3 model with its frame-stack length, task and observation statistics; for the
    estimation task also an SOH estimator (reset / update / estimate, module docstring)."""

    #: ``reset`` takes the reset observation (``first_observation=``) to build its history.
    wants_first_observation = True

    def __init__(self, model: BaseAlgorithm, task: str, algo: str, n_stack: int, normalization: ObsNormalization,
                 learning_curve: Sequence[tuple[int, float]] = (), hyperparameters: dict | None = None,
                 policy_kwargs: dict | None = None, seed: int = 0) -> None:
        self.model = model
        self.task = _check_choice("task", task, TASKS)
        self.algo = _check_choice("algo", algo, tuple(ALGOS))
        self.n_stack = positive_int("n_stack", n_stack)
        self.normalization = normalization
        self.learning_curve = [(int(t), *map(float, rest)) for t, *rest in learning_curve]
        self.hyperparameters = dict(hyperparameters or {})
        self.policy_kwargs = dict(policy_kwargs or {})
        self.seed = int(seed)
        self.stacked_size = int(normalization.mean.size)
        self.n_features = self.stacked_size // self.n_stack
        self.context: EstimatorContext | None = None
        self._stack: StackedObservations | None = None
        self._stacked: np.ndarray | None = None
        self._hidden = None
        self._soh: deque[float] = deque(maxlen=RUL_WINDOW)
        self._time: deque[float] = deque(maxlen=RUL_WINDOW)

    @property
    def benchmark_kind(self) -> str:
        """The protocol the agent serves (``cnc_gym.agents.protocols``): an estimation agent
        is an ``Estimator``, a maintenance agent a ``MaintenancePolicy``."""
        return "estimator" if self.task == "estimation" else "policy"

    # ------------------------------------------------------------------ batched prediction
    @property
    def recurrent(self) -> bool:
        """Whether the policy carries a hidden state (``RECURRENT``)."""
        return self.algo in RECURRENT

    def predict(self, stacked_observations, state=None, episode_start=None):
        """Deterministic actions of raw stacked observations, (n, n_stack * n_features) or one
        row: the model's actions ((n, 1) floats in [-1, 1] / (n,) ints; one row: unbatched).

        A recurrent agent also takes and returns its hidden state: ``predict(obs, state,
        episode_start)`` -> (actions, state), ``state`` None and ``episode_start`` True at an
        episode's first observation (sb3-contrib's convention); without a state it predicts
        each row as an episode's first step."""
        obs = np.asarray(stacked_observations, dtype=np.float32)
        if obs.shape[-1:] != (self.stacked_size,) or obs.ndim > 2:
            raise ValueError(f"stacked_observations must have shape (n, {self.stacked_size}) or "
                             f"({self.stacked_size},), got {obs.shape}")
        with torch_threads(TORCH_THREADS):
            if not self.recurrent:
                actions, _ = self.model.predict(self.normalization(obs), deterministic=True)
                return actions
            n = obs.shape[0] if obs.ndim == 2 else 1
            starts = np.ones(n, dtype=bool) if episode_start is None else np.asarray(episode_start, dtype=bool)
            actions, new_state = self.model.predict(self.normalization(obs), state=state, episode_start=starts,
                                                    deterministic=True)
        return (actions, new_state) if state is not None or episode_start is not None else actions

    def _history_step(self):
        """The action on the current history; a recurrent policy's state advances by it."""
        if not self.recurrent:
            return self.predict(self._stacked)[0]
        start = self._hidden is None
        actions, self._hidden = self.predict(self._stacked, self._hidden, np.array([start]))
        return actions[0]

    def soh(self, stacked_observations) -> np.ndarray:
        """SOH estimates (n,) in [0, 1] of raw stacked observations (estimation task)."""
        self._require_estimation()
        actions = np.atleast_2d(self.predict(np.atleast_2d(stacked_observations)))
        return np.array([soh_from_action(a) for a in actions])

    # ------------------------------------------------------------------ estimator interface
    def _require_estimation(self) -> None:
        if self.task != "estimation":
            raise ValueError(f"the SOH estimator needs task 'estimation', this agent's task is {self.task!r}")

    def _check_observation(self, name: str, observation) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float32)
        columns = self._columns()
        if columns is not None and obs.shape == (self.context.layout.size,):
            obs = obs[columns]  # the default layout's features, read by name
        if obs.shape != (self.n_features,) or not np.all(np.isfinite(obs)):
            raise ValueError(f"{name} must be {self.n_features} finite numbers, got shape {obs.shape}")
        return obs

    def _columns(self) -> np.ndarray | None:
        """Positions of the default layout's features (the agent's inputs, when it was trained
        on them) in the context's layout; None when they are the same layout."""
        c = getattr(self, "context", None)
        if c is None or c.layout == DEFAULT_LAYOUT or self.n_features != DEFAULT_LAYOUT.size:
            return None
        return c.require(DEFAULT_LAYOUT.names, "RLAgent")

    def _new_stack(self, first_observation: np.ndarray) -> None:
        low = np.full(self.n_features, -np.inf, dtype=np.float32)
        self._stack = StackedObservations(1, self.n_stack, spaces.Box(low, -low, dtype=np.float32))
        self._stacked = self._stack.reset(first_observation[None])
        self._hidden = None  # a recurrent policy's state: None until it has seen the reset observation

    # ------------------------------------------------------------------ acting with a history
    def start_history(self, first_observation) -> None:
        """A new episode of the agent's task: the history as VecFrameStack builds it at a reset."""
        self._new_stack(self._check_observation("first_observation", first_observation))

    def act(self, observation, broke: bool = False):
        """Push ``observation`` (the one the last step returned) into the history and return
        the deterministic action (maintenance: 0 / 1; estimation: the (1,) action). After
        ``reset(context)`` (a maintenance shift: ``cnc_gym.agents.protocols.MaintenancePolicy``)
        the first observation starts the history and gets ``act_first``'s action. ``broke``
        is ignored: the agent's history spans the shift, as in training."""
        if getattr(self, "_stack", None) is None:
            if self.context is None or self.task != "maintenance":
                raise RuntimeError("call start_history(first_observation) before act()")
            self.start_history(observation)
            return int(self.act_first())
        obs = self._check_observation("observation", observation)
        self._consume_reset()
        self._stacked, _ = self._stack.update(obs[None], np.zeros(1, dtype=bool), [{}])
        return self._history_step()

    def _consume_reset(self) -> None:
        """A recurrent policy sees the reset observation first (as in training) if it has not."""
        if self.recurrent and self._hidden is None:
            self._history_step()

    def act_first(self):
        """The action at the episode's reset observation (nothing pushed)."""
        if getattr(self, "_stack", None) is None:
            raise RuntimeError("call start_history(first_observation) before act_first()")
        return self._history_step()

    def reset(self, context: EstimatorContext, first_observation=None) -> None:
        """Estimation: a new tool; ``first_observation``: the env's reset observation (module
        docstring). Maintenance: a new shift (the next ``act`` starts the history)."""
        if self.task == "maintenance":
            self.context = context
            self._stack, self._stacked, self._hidden = None, None, None
            return
        self._require_estimation()
        self.context = context
        self._stack, self._stacked = None, None
        self._soh.clear()
        self._time.clear()
        if first_observation is not None:
            self._new_stack(self._check_observation("first_observation", first_observation))

    def update(self, observation) -> None:
        self._require_estimation()
        if self.context is None:
            raise RuntimeError("call reset(context) before update()")
        obs = self._check_observation("observation", observation)
        if self._stack is None:
            reset_obs = np.zeros_like(obs)
            reset_obs[RESET_FEATURES] = obs[RESET_FEATURES]
            self._new_stack(reset_obs)
        self._consume_reset()
        self._stacked, _ = self._stack.update(obs[None], np.zeros(1, dtype=bool), [{}])
        self._soh.append(soh_from_action(self._history_step()))
        # an agent on other observations than the env's features (cnc_gym.agents.belief's belief alone)
        # has no cut time: its RUL is nan
        self._time.append(float(obs[CUT_TIME_FEATURE]) if obs.size > CUT_TIME_FEATURE else NAN)

    def estimate(self) -> Estimate:
        self._require_estimation()
        c = self.context
        if c is None:
            raise RuntimeError("call reset(context) before estimate()")
        if self._stacked is None:
            return Estimate(NAN, NAN, NAN, NAN, NAN)
        soh = self._soh[-1] if self._soh else float(self.soh(self._stacked)[0])
        rul_seconds, rul_passes = self._rul(soh)
        return Estimate(soh, NAN, (1.0 - soh) * c.vb_limit, rul_passes, rul_seconds)

    def _rul(self, soh: float) -> tuple[float, float]:
        """(seconds, passes) to SOH 0 by the least-squares SOH trend against cut time."""
        sohs, times = np.array(self._soh), np.array(self._time)
        if sohs.size < RUL_MIN_POINTS or not np.all(np.isfinite(times)) or np.ptp(times) <= 0:
            return NAN, NAN
        if soh <= 0:
            return 0.0, 0.0
        dt = times - times.mean()
        slope = float(dt @ (sohs - sohs.mean()) / (dt @ dt))
        if slope >= 0:
            return float("inf"), float("inf")
        seconds = soh / -slope
        pass_time = float(np.mean(np.diff(times)))
        return seconds, (seconds / pass_time if pass_time > 0 else NAN)

    # ------------------------------------------------------------------ persistence
    def _metadata(self) -> dict:
        return {"format": SAVE_FORMAT, "version": SAVE_VERSION, "task": self.task, "algo": self.algo,
                "n_stack": self.n_stack, "seed": self.seed, "hyperparameters": self.hyperparameters,
                "policy_kwargs": self.policy_kwargs, "learning_curve": self.learning_curve}

    def _arrays(self) -> dict[str, np.ndarray]:
        n = self.normalization
        return {"obs_mean": n.mean, "obs_var": n.var, "obs_count": np.float64(n.count),
                "clip_obs": np.float64(n.clip_obs), "epsilon": np.float64(n.epsilon), **_space_arrays(self.model)}

    def save(self, directory: str | Path) -> Path:
        """Write model.zip, normalization.npz and agent.json into ``directory`` (each atomically)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        _save_model(self.model, self.hyperparameters, directory / MODEL_FILE)
        atomic_write(directory / NORMALIZATION_FILE, lambda handle: np.savez(handle, **self._arrays()))
        text = json.dumps(self._metadata(), indent=1).encode()
        atomic_write(directory / META_FILE, lambda handle: handle.write(text))
        return directory

    def __reduce__(self):
        """Pickled in the ``save`` format (the model without its training env and buffers), so
        an agent can go to and from worker processes (Ray tasks) any number of times; pickled
        as it is, an SB3 model drags its training env along, whose ``VecNormalize`` cannot be
        pickled a second time. A copy predicts exactly what the agent does."""
        import tempfile

        with tempfile.TemporaryDirectory() as folder:
            self.save(folder)
            files = {path.name: path.read_bytes() for path in Path(folder).iterdir()}
        return _agent_from_files, (files,)

    @classmethod
    def load(cls, directory: str | Path) -> "RLAgent":
        """Read a directory written by ``save`` -- no pickle anywhere (module docstring)."""
        directory = Path(directory)
        meta = json.loads((directory / META_FILE).read_text())
        if not isinstance(meta, dict) or meta.get("format") != SAVE_FORMAT:
            raise ValueError(f"{directory} does not hold a saved RLAgent (format {SAVE_FORMAT!r})")
        if meta.get("version") != SAVE_VERSION:
            raise ValueError(f"{directory}: version must be {SAVE_VERSION}, got {meta.get('version')!r}")
        algo = _check_choice("algo", meta.get("algo"), tuple(ALGOS))
        with np.load(directory / NORMALIZATION_FILE, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        normalization = ObsNormalization(arrays["obs_mean"], arrays["obs_var"], float(arrays["obs_count"]),
                                         float(arrays["clip_obs"]), float(arrays["epsilon"]))
        model = _load_model(algo, meta["hyperparameters"], directory / MODEL_FILE, arrays)
        return cls(model, meta["task"], algo, meta["n_stack"], normalization, meta["learning_curve"],
                   meta["hyperparameters"], meta["policy_kwargs"], meta["seed"])


def _pickled_entries(model_path: Path) -> set[str]:
    """Names of the entries SB3 cloudpickled into ``model.zip``'s JSON ``data``."""
    with zipfile.ZipFile(model_path) as archive:
        data = json.loads(archive.read("data"))
    return {k for k, v in data.items() if isinstance(v, dict) and ":serialized:" in v}


def _custom_objects(algo_cls: type[BaseAlgorithm], hyper: dict, arrays: dict[str, np.ndarray]) -> dict:
    """Replacements of ``model.zip``'s pickled entries, from plain saved data."""
    observation_space = spaces.Box(arrays["observation_low"], arrays["observation_high"], dtype=np.float32)
    if "action_n" in arrays:
        action_space: spaces.Space = spaces.Discrete(int(arrays["action_n"]))
    else:
        action_space = spaces.Box(arrays["action_low"], arrays["action_high"], dtype=np.float32)
    objects: dict[str, Any] = {"policy_class": algo_cls.policy_aliases[POLICIES[_algo_name(algo_cls)]], "observation_space": observation_space,
                               "action_space": action_space, **{k: None for k in REBUILT_AT_LOAD}}
    for key in SCHEDULED_HYPERPARAMETERS:
        if key in hyper:
            value = hyper[key]
            objects[key] = tuple(value) if isinstance(value, list) else value  # JSON turned tuples into lists
    return objects


# --------------------------------------------------------------------------- evaluation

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


def _agent_from_files(files: dict[str, bytes]) -> RLAgent:
    """The agent of ``RLAgent.save``'s files (``RLAgent.__reduce__``'s unpickler)."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        for name, data in files.items():
            (Path(folder) / name).write_bytes(data)
        return RLAgent.load(folder)
