"""``RLAgent``: a trained SB3 model with its normalisation and metadata, saved and loaded as one
folder; the baselines' estimator and policy interface.
"""

from __future__ import annotations

import json
import zipfile
from collections import deque
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.stacked_observations import StackedObservations

from cnc_gym._util.atomic import atomic_write
from cnc_gym._util.validation import positive_int
from cnc_gym.agents._torch import torch_threads
from cnc_gym.agents.baselines import CUT_TIME_FEATURE, Estimate, EstimatorContext
from cnc_gym.agents.rl.config import (
    ALGOS,
    DEVICE,
    META_FILE,
    MODEL_FILE,
    NAN,
    NORMALIZATION_FILE,
    POLICIES,
    REBUILT_AT_LOAD,
    RECURRENT,
    RESET_FEATURES,
    RUL_MIN_POINTS,
    RUL_WINDOW,
    SAVE_FORMAT,
    SAVE_VERSION,
    SCHEDULED_HYPERPARAMETERS,
    TASKS,
    TORCH_THREADS,
    UNSAVED_TRAINING_STATE,
    _check_choice,
)
from cnc_gym.agents.rl.vec import ObsNormalization
from cnc_gym.envs import soh_from_action
from cnc_gym.machine.features import DEFAULT_LAYOUT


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


def _agent_from_files(files: dict[str, bytes]) -> RLAgent:
    """The agent of ``RLAgent.save``'s files (``RLAgent.__reduce__``'s unpickler)."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        for name, data in files.items():
            (Path(folder) / name).write_bytes(data)
        return RLAgent.load(folder)
