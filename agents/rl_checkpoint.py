"""Training checkpoints of ``cnc_gym.agents.rl.train``: everything an on-policy run needs to go on
exactly as if it had not stopped.

A checkpoint is taken at the start of a rollout (after the previous rollout's update, before
any random number of the next one is drawn) every ``every`` rollouts, and when training
reaches its total (not when a callback stops it), into one folder:

* ``model.zip`` -- the SB3 model (``cnc_gym.agents.rl``'s no-pickle save: parameters, the Adam state,
  ``num_timesteps`` and the update count);
* ``training.npz`` -- numeric arrays only (read with ``allow_pickle=False``): the last
  observation and episode starts, ``VecNormalize``'s observation and return statistics and
  running returns, ``VecFrameStack``'s stack, ``VecMonitor``'s running episode sums, the
  recurrent policy's LSTM states, the torch and numpy global RNG states;
* ``training.json`` -- the run's identity (``fingerprint``: task, algo, seed, total timesteps,
  frame stack, hyperparameters, policy, env), the python RNG state, each replay env's state
  (tool, pass, its generator's state: ``get_state``), the learning curve so far, and the
  training seconds up to the checkpoint (``wall_s``: a resumed run's steps/s counts them). Written last:
  a checkpoint without it is incomplete and is ignored.

Each file is written atomically (``cnc_gym._util.atomic``); the previous checkpoint is replaced only
by a complete new one (the new one goes to ``<folder>.new`` and is renamed over it).

**Exactness.** A run resumed from a checkpoint -- after the process was killed, an exception
or a callback's stop -- draws the same random numbers, sees the same
observations and makes the same updates as the uninterrupted run with the same arguments:
its final parameters are bit-identical on the same machine and torch build
(``tests/test_rl_training.py``). That needs base envs whose whole state can be read back
(``get_state`` / ``set_state``: the replay envs of ``cnc_gym.agents.episodes``). Any other base env
(the native vector env: a simulator's state is not saved) resumes from a fresh reset,
seeded ``seed + num_timesteps``: the parameters and statistics are restored, the episodes in
flight are lost, so the result differs from an uninterrupted run from there on.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import time
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from cnc_gym._util.atomic import atomic_write

STATE_FILE = "training.json"
ARRAYS_FILE = "training.npz"
MODEL_FILE = "model.zip"
FORMAT = "cnc-gym-rl-checkpoint"
VERSION = 1


def _layers(venv):
    """(VecNormalize, VecFrameStack, VecMonitor, base) of ``cnc_gym.agents.rl._wrap``'s stack."""
    normalize = venv
    stack = normalize.venv
    monitor = stack.venv
    return normalize, stack, monitor, monitor.venv


def exact(base: VecEnv) -> bool:
    """Whether a run on ``base`` resumes exactly (module docstring): a DummyVecEnv of envs
    that have ``get_state`` / ``set_state`` themselves (a wrapper's own state -- a time limit's
    step count, a monitor's sums -- would not be saved)."""
    return isinstance(base, DummyVecEnv) and all(hasattr(type(env), "get_state") and
                                                 hasattr(type(env), "set_state") for env in base.envs)


def base_states(base: VecEnv) -> list | None:
    """Each sub-env's ``get_state()`` where the run resumes exactly, else None."""
    return [env.get_state() for env in base.envs] if exact(base) else None


def complete(folder: Path) -> bool:
    return (folder / STATE_FILE).exists() and (folder / MODEL_FILE).exists() and (folder / ARRAYS_FILE).exists()


def save(folder: Path, model, venv, curve, fingerprint: dict, save_model, wall_s: float = 0.0) -> None:
    """Write a checkpoint of ``model`` training on ``venv`` (``_wrap``'s stack) to ``folder``."""
    folder = Path(folder)
    new = folder.with_name(folder.name + ".new")
    if new.exists():
        shutil.rmtree(new)
    new.mkdir(parents=True)
    normalize, stack, monitor, base = _layers(venv)
    arrays = {"last_obs": np.asarray(model._last_obs), "last_episode_starts": np.asarray(model._last_episode_starts),
              "obs_mean": normalize.obs_rms.mean, "obs_var": normalize.obs_rms.var,
              "obs_count": np.float64(normalize.obs_rms.count), "ret_mean": np.asarray(normalize.ret_rms.mean),
              "ret_var": np.asarray(normalize.ret_rms.var), "ret_count": np.float64(normalize.ret_rms.count),
              "returns": normalize.returns, "stacked_obs": stack.stacked_obs.stacked_obs,
              "monitor_returns": monitor.episode_returns, "monitor_lengths": monitor.episode_lengths,
              "torch_rng": torch.get_rng_state().numpy()}
    np_state = np.random.get_state()
    arrays["numpy_keys"] = np_state[1]
    lstm = getattr(model, "_last_lstm_states", None)
    if lstm is not None:
        for part, pair in (("pi", lstm.pi), ("vf", lstm.vf)):
            for k, tensor in enumerate(pair):
                arrays[f"lstm_{part}_{k}"] = tensor.detach().cpu().numpy()
    version, internal, gauss = random.getstate()
    state = {"format": FORMAT, "version": VERSION, "fingerprint": fingerprint,
             "num_timesteps": int(model.num_timesteps), "wall_s": float(wall_s),
             "numpy_rng": [np_state[0], int(np_state[2]), int(np_state[3]), float(np_state[4])],
             "python_rng": [version, list(internal), gauss], "monitor_episode_count": int(monitor.episode_count),
             "base_states": base_states(base), "curve": [list(p) for p in curve.curve],
             "curve_pending": list(curve._rewards)}
    save_model(model, new / MODEL_FILE)
    atomic_write(new / ARRAYS_FILE, lambda handle: np.savez(handle, **arrays))
    text = json.dumps(state).encode()
    atomic_write(new / STATE_FILE, lambda handle: handle.write(text))
    if folder.exists():
        old = folder.with_name(folder.name + ".old")
        if old.exists():
            shutil.rmtree(old)
        os.replace(folder, old)
        os.replace(new, folder)
        shutil.rmtree(old)
    else:
        os.replace(new, folder)


def _recover(folder: Path) -> bool:
    """Whether ``folder`` holds a complete checkpoint, after finishing a replacement that was
    interrupted between its two renames (``save``)."""
    if complete(folder):
        return True
    old = folder.with_name(folder.name + ".old")
    new = folder.with_name(folder.name + ".new")
    for candidate in (new, old):
        if not folder.exists() and complete(candidate):
            os.replace(candidate, folder)
            return True
    return False


def timesteps(folder: Path) -> int:
    """Timesteps of the checkpoint in ``folder`` (0: none)."""
    folder = Path(folder)
    return int(json.loads((folder / STATE_FILE).read_text())["num_timesteps"]) if _recover(folder) else 0


def read_state(folder: Path, fingerprint: dict) -> dict | None:
    """The checkpoint's JSON state, or None if ``folder`` holds no complete checkpoint;
    ``ValueError`` when it is of another run (its fingerprint differs)."""
    folder = Path(folder)
    if not _recover(folder):
        return None
    state = json.loads((folder / STATE_FILE).read_text())
    if state.get("format") != FORMAT or state.get("version") != VERSION:
        raise ValueError(f"{folder}: not a {FORMAT} version {VERSION} checkpoint")
    if state["fingerprint"] != json.loads(json.dumps(fingerprint)):
        diff = sorted(k for k in set(fingerprint) | set(state["fingerprint"])
                      if json.loads(json.dumps(fingerprint.get(k))) != state["fingerprint"].get(k))
        raise ValueError(f"checkpoint {folder} is of another run (differs in {diff}); "
                         f"use another checkpoint folder or remove it")
    return state


def restore(folder: Path, state: dict, model, venv, curve, seed: int) -> None:
    """Put the checkpoint's training state into a freshly loaded ``model`` on ``venv``."""
    with np.load(Path(folder) / ARRAYS_FILE, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    normalize, stack, monitor, base = _layers(venv)
    normalize.obs_rms.mean, normalize.obs_rms.var = arrays["obs_mean"], arrays["obs_var"]
    normalize.obs_rms.count = float(arrays["obs_count"])
    normalize.ret_rms.mean, normalize.ret_rms.var = arrays["ret_mean"], arrays["ret_var"]
    normalize.ret_rms.count = float(arrays["ret_count"])
    normalize.returns = arrays["returns"]
    monitor.episode_returns, monitor.episode_lengths = arrays["monitor_returns"], arrays["monitor_lengths"]
    monitor.episode_count = state["monitor_episode_count"]
    curve.curve = [(int(t), *map(float, rest)) for t, *rest in state["curve"]]
    curve._rewards = list(state["curve_pending"])
    if state["base_states"] is not None and exact(base):
        for env, env_state in zip(base.envs, state["base_states"]):
            env.set_state(env_state)
        stack.stacked_obs.stacked_obs = arrays["stacked_obs"]
        model._last_obs = arrays["last_obs"]
        model._last_episode_starts = arrays["last_episode_starts"]
        if "lstm_pi_0" in arrays:
            from sb3_contrib.common.recurrent.type_aliases import RNNStates

            def pair(part):
                return tuple(torch.as_tensor(arrays[f"lstm_{part}_{k}"]) for k in range(2))
            model._last_lstm_states = RNNStates(pair("pi"), pair("vf"))
    else:  # not exactly resumable: a fresh reset (module docstring)
        base.seed(seed + int(state["num_timesteps"]))
        model._last_obs = None
    name, pos, has_gauss, cached = state["numpy_rng"]
    np.random.set_state((name, arrays["numpy_keys"], pos, has_gauss, cached))
    version, internal, gauss = state["python_rng"]
    random.setstate((version, tuple(internal), gauss))
    torch.set_rng_state(torch.as_tensor(arrays["torch_rng"]))


class Checkpoint(BaseCallback):
    """Saves a checkpoint at the start of every ``every``-th rollout (module docstring)."""

    def __init__(self, folder: Path, every: int, curve, fingerprint: dict, save_model, wall_s: float = 0.0) -> None:
        super().__init__()
        self.folder, self.every, self.curve = Path(folder), int(every), curve
        self.fingerprint, self.save_model = fingerprint, save_model
        self.wall_before = float(wall_s)  # training seconds of the runs before this one (resumed)
        self.saved_wall_s: float | None = None  # what the last checkpoint written recorded
        self._rollouts = 0
        self._start = None
        self._clock = time.perf_counter()

    @property
    def wall_s(self) -> float:
        """Training seconds so far, the interrupted runs' included (to their last checkpoint)."""
        return self.wall_before + time.perf_counter() - self._clock

    def _save(self) -> None:
        self.saved_wall_s = self.wall_s  # what the checkpoint records (the end's: the run's training time)
        save(self.folder, self.model, self.training_env, self.curve, self.fingerprint, self.save_model,
             self.saved_wall_s)

    def _on_training_start(self) -> None:
        self._start = self.model.num_timesteps
        self._clock = time.perf_counter()

    def _on_rollout_start(self) -> None:
        if self.model.num_timesteps > self._start:
            self._rollouts += 1
            if self._rollouts % self.every == 0:
                self._save()

    def _on_training_end(self) -> None:
        """The finished run's state too: running the command again returns its model at once.
        Not when a callback stopped the run: SB3 stops mid-step (the env stepped, the last
        observation not yet stored), so the last rollout-start checkpoint is kept."""
        if self.model.num_timesteps >= self.model._total_timesteps:
            self._save()

    def _on_step(self) -> bool:
        return True
