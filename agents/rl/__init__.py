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

Modules: ``config`` (the declared choices and checks), ``vec`` (the environments and the
observation normalisation), ``agent`` (``RLAgent``, saving and loading), ``train`` and
``evaluate``. Before cnc-gym 0.4 this package was one module.
"""

from cnc_gym.agents.rl.config import (
    ALGOS,
    CLIP_OBS,
    DEFAULT_CHECKPOINT_EVERY,
    DEFAULT_EVAL_EPISODES,
    DEFAULT_N_ENVS,
    DEFAULT_N_STACK,
    DEFAULT_TIMESTEPS,
    DEVICE,
    DQN_DEFAULTS,
    ESTIMATION_GAMMA,
    EVAL_N_ENVS,
    MAINTENANCE_GAMMA,
    META_FILE,
    MODEL_FILE,
    NAN,
    NORMALIZATION_FILE,
    NORM_EPSILON,
    POLICIES,
    PPO_DEFAULTS,
    REBUILT_AT_LOAD,
    RECURRENT,
    RESERVED_ALGO_KWARGS,
    RESET_FEATURES,
    RESUMABLE,
    RUL_MIN_POINTS,
    RUL_WINDOW,
    SAVE_FORMAT,
    SAVE_VERSION,
    SCHEDULED_HYPERPARAMETERS,
    TASKS,
    TASK_ALGOS,
    TORCH_THREADS,
    UNSAVED_TRAINING_STATE,
)
from cnc_gym.agents.rl.config import _check_choice  # noqa: F401 (used by the tests and sibling packages)
from cnc_gym.agents.rl.vec import ObsNormalization
from cnc_gym.agents.rl.vec import _env_factory, _vec_env, _wrap  # noqa: F401 (used by the tests and sibling packages)
from cnc_gym.agents.rl.agent import RLAgent, load
from cnc_gym.agents.rl.agent import (  # noqa: F401 (used by the tests and sibling packages)
    _custom_objects,
    _pickled_entries,
)
from cnc_gym.agents.rl.train import LearningCurve, TqdmProgress, train
from cnc_gym.agents.rl.evaluate import evaluate

__all__ = [
    "ALGOS",
    "CLIP_OBS",
    "DEFAULT_CHECKPOINT_EVERY",
    "DEFAULT_EVAL_EPISODES",
    "DEFAULT_N_ENVS",
    "DEFAULT_N_STACK",
    "DEFAULT_TIMESTEPS",
    "DEVICE",
    "DQN_DEFAULTS",
    "ESTIMATION_GAMMA",
    "EVAL_N_ENVS",
    "MAINTENANCE_GAMMA",
    "META_FILE",
    "MODEL_FILE",
    "NAN",
    "NORMALIZATION_FILE",
    "NORM_EPSILON",
    "POLICIES",
    "PPO_DEFAULTS",
    "REBUILT_AT_LOAD",
    "RECURRENT",
    "RESERVED_ALGO_KWARGS",
    "RESET_FEATURES",
    "RESUMABLE",
    "RUL_MIN_POINTS",
    "RUL_WINDOW",
    "SAVE_FORMAT",
    "SAVE_VERSION",
    "SCHEDULED_HYPERPARAMETERS",
    "TASKS",
    "TASK_ALGOS",
    "TORCH_THREADS",
    "UNSAVED_TRAINING_STATE",
    "ObsNormalization",
    "RLAgent",
    "load",
    "LearningCurve",
    "TqdmProgress",
    "train",
    "evaluate",
]
