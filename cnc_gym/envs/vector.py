"""The native vector envs ``CNCMillingVectorEnv`` and ``CNCMillMaintenanceVectorEnv``
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``): every sub-env through one
batched simulator, sub-env i seeded ``seed + i`` exactly the single env seeded ``seed + i``.
"""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from cnc_gym._util.validation import flag, positive_int
from cnc_gym.effects.realism import DEFAULT_REALISM, EdgeHazard
from cnc_gym.envs.bounds import DEFAULT_WINDOW, _check_choice
from cnc_gym.envs.core import _Episodes, observation_bounds
from cnc_gym.envs.rules import (
    DEFAULT_COSTS,
    MaintenanceCosts,
    _EstimationRule,
    _ShiftRule,
)
from cnc_gym.machine.features import FeatureLayout
from cnc_gym.machine.sensors import DEFAULT_CHANNELS
from cnc_gym.shop.scenarios import DEFAULT_SCENARIO

#: ``info`` entries that hold a pass's per-sample arrays (their length is the pass's).
PER_SAMPLE_INFO = ("signals", "acquired")


#: The autoreset modes of the native vector envs (gymnasium's ``AutoresetMode``).
AUTORESET_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)


def _autoreset_mode(value) -> AutoresetMode:
    """``value`` (an ``AutoresetMode`` or its string value) as one of :data:`AUTORESET_MODES`."""
    try:
        mode = AutoresetMode(value)
    except (ValueError, TypeError):
        mode = None
    if mode not in AUTORESET_MODES:
        raise ValueError(f"autoreset_mode must be one of {[m.value for m in AUTORESET_MODES]} "
                         f"(or the AutoresetMode members), got {value!r}")
    return mode


class _NativeVectorEnv(VectorEnv):
    """The machinery of both native vector envs: ``num_envs`` machines in one batched
    simulator (:class:`_Episodes`), each sub-env with its own ``np_random``; seeding,
    ``reset_mask``, the autoreset modes, rendering and gymnasium's batched infos. A subclass
    gives the task's rule (the object its single env uses: actions, rewards, episode ends)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, num_envs: int = 8, scenario: str = DEFAULT_SCENARIO, obs_mode: str = "features",
                 noise: float = 1.0, randomize: bool = True, record_signals: bool = False,
                 window: int = DEFAULT_WINDOW, pass_budget: int | None = None, wear_scale: float = 1.0,
                 workers: int | None = None, sample_rate: float | None = None, max_episode_steps: int | None = None,
                 realism=DEFAULT_REALISM, channels=DEFAULT_CHANNELS,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, render_mode: str | None = None,
                 program=None, stock=None, acquisition=None, **kwargs) -> None:
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.num_envs = int(num_envs)
        if kwargs:
            raise ValueError(f"unknown arguments {sorted(kwargs)}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        if render_mode is not None:
            _check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.record_signals = flag("record_signals", record_signals)
        self._core = _Episodes(self.num_envs, scenario, noise, randomize, obs_mode, window, pass_budget, wear_scale,
                               workers, sample_rate, realism, channels, program=program, stock=stock,
                               acquisition=acquisition)
        limit = None if max_episode_steps is None else positive_int("max_episode_steps", max_episode_steps)
        self._rule = self._make_rule(limit)
        lo, hi = observation_bounds(self._core)
        self.single_observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.single_action_space = self._rule.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] | None = None
        self._obs = np.zeros((self.num_envs,) + self._core.obs_shape, dtype=np.float32)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._last: list = [None] * self.num_envs  # each sub-env's last cut, None since its reset
        self.last_infos: list[dict] = [{} for _ in range(self.num_envs)]

    def _make_rule(self, max_episode_steps: int | None):
        """The task's rule; ``max_episode_steps``: the registry's limit, as ``TimeLimit``
        applies it to the single env."""
        raise NotImplementedError

    @property
    def feature_layout(self) -> FeatureLayout:
        """Names, units and slices of the features observation (``cnc_gym.machine.features``)."""
        return self._core.layout

    @property
    def nominal(self) -> tuple:
        """(scenario, realism) of the episode's nominal knowledge: the scenario's parameters
        (its program, tool, material, machine) and the realism whose published spreads the
        nuisances are drawn from -- what ``EstimatorContext.from_env`` gives a method."""
        return self._core.scenario, self._core.realism

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Reset every sub-env, or those of ``options["reset_mask"]`` (a bool array of shape
        (num_envs,)): sub-env i gets seed ``seed + i`` (or ``seed[i]``); ``seed=None`` goes on
        with each sub-env's generator. The observations of the others are their last ones;
        the infos are those of the sub-envs reset."""
        from gymnasium.utils import seeding

        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(f"options may only contain 'reset_mask', got {sorted(options)}")
        mask = np.ones(self.num_envs, dtype=bool) if mask is None else np.asarray(mask)
        if mask.shape != (self.num_envs,) or mask.dtype != bool or not mask.any():
            raise ValueError(f"reset_mask must be a bool array of shape ({self.num_envs},) with at least one True, "
                             f"got {mask!r}")
        if self._rngs is None and not mask.all():
            raise ValueError(f"the first reset() resets every sub-env, got reset_mask={mask!r}")
        if seed is None or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        elif isinstance(seed, (list, tuple)) and len(seed) == self.num_envs:
            seeds = list(seed)
        else:
            raise ValueError(f"seed must be None, an int or a list of num_envs={self.num_envs} seeds, got {seed!r}")
        if seed is not None or self._rngs is None:
            rngs = [seeding.np_random(s)[0] for s in seeds]
            self._rngs = rngs if self._rngs is None else [rngs[i] if mask[i] else self._rngs[i]
                                                          for i in range(self.num_envs)]
        rows = np.flatnonzero(mask).tolist()
        self._start(rows)
        return self._obs.copy(), self._infos([self.last_infos[k] if mask[k] else None for k in range(self.num_envs)])

    def _start(self, rows: list[int]) -> None:
        """New episodes on sub-envs ``rows``: their reset observations and infos."""
        self._rule.start(self._core, rows, self._rngs)
        for k in rows:
            self._obs[k] = self._core.observation(None, k)
            self.last_infos[k] = self._rule.reset_info(self._core, k)
            self._last[k] = None
        self._autoreset[rows] = False

    def step(self, actions):
        """One step of every sub-env (see the autoreset mode in the class docstring)."""
        if self._rngs is None:
            raise RuntimeError("call reset() before step()")
        per_env = np.asarray(actions)
        if per_env.ndim == 0 or per_env.shape[0] != self.num_envs:
            raise ValueError(f"actions must hold one action per sub-env (num_envs={self.num_envs}), "
                             f"got shape {per_env.shape}")
        resetting = np.flatnonzero(self._autoreset).tolist()
        stepping = np.flatnonzero(~self._autoreset).tolist()
        checked = []
        for k in stepping:  # every action checked before any sub-env moves
            try:
                checked.append(self._rule.action(per_env[k]))
            except ValueError as error:
                raise ValueError(f"actions[{k}]: {error}") from None
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        if resetting:  # next-step autoreset: the reset observation, reward 0
            self._start(resetting)
        if stepping:
            out = self._rule.step(self._core, stepping, checked, self._rngs, self.record_signals)
            self._obs[stepping] = out.obs
            rewards[stepping], terminated[stepping], truncated[stepping] = out.rewards, out.terminated, out.truncated
            for i, k in enumerate(stepping):
                self.last_infos[k] = out.infos[i]
                self._last[k] = out.cuts[k]
        ended = np.flatnonzero(terminated | truncated).tolist()
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if ended:  # same-step autoreset: the final step in infos["final_obs"] / ["final_info"]
                final = {k: {"final_obs": self._obs[k].copy(), "final_info": self.last_infos[k]} for k in ended}
                self._start(ended)
                for k in ended:
                    self.last_infos[k] = {**final[k], **self.last_infos[k]}
        else:
            self._autoreset[ended] = True
        return self._obs.copy(), rewards, terminated, truncated, self._infos(self.last_infos)

    def _infos(self, per_env: list[dict | None]) -> dict:
        """Gymnasium's batched info dict from per-env dicts (None: no info from that sub-env)."""
        out: dict = {}
        for k, info in enumerate(per_env):
            if info is not None:
                out = self._add_info(out, info, k)
        return out

    def _add_info(self, vector_infos: dict, env_info: dict, env_num: int) -> dict:
        """Gymnasium's ``_add_info``, except for the per-sample records (``signals``,
        ``acquired``): (num_envs, S) arrays while every sub-env's pass has S samples, else an
        object array of each sub-env's own (S_k,) array (job mixes, parts of other lengths)."""
        records = {key: value for key, value in env_info.items() if key in PER_SAMPLE_INFO and isinstance(value, dict)}
        vector_infos = super()._add_info(vector_infos, {k: v for k, v in env_info.items() if k not in records}, env_num)
        for key, record in records.items():
            batched = vector_infos.get(key, {})
            for name, row in record.items():
                array, mask = batched.get(name), batched.get(f"_{name}", np.zeros(self.num_envs, dtype=bool))
                if array is None:
                    array = np.zeros((self.num_envs, *row.shape), dtype=row.dtype)
                elif array.dtype != object and array.shape[1:] != row.shape:
                    ragged = np.full(self.num_envs, None, dtype=object)
                    for j in np.flatnonzero(mask):
                        ragged[j] = array[j]
                    array = ragged
                array[env_num] = row
                mask[env_num] = True
                batched[name], batched[f"_{name}"] = array, mask
            vector_infos[key] = batched
            outer = vector_infos.get(f"_{key}", np.zeros(self.num_envs, dtype=bool))
            outer[env_num] = True
            vector_infos[f"_{key}"] = outer
        return vector_infos

    def render(self):
        """The sub-envs' frames: a tuple of (H, W, 3) uint8 arrays (``render_mode="rgb_array"``),
        each the single env's frame of that sub-env."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        if self._rngs is None:
            raise RuntimeError("call reset() before render()")
        return tuple(self._core.frame(k, self._last[k]) for k in range(self.num_envs))


class CNCMillingVectorEnv(_NativeVectorEnv):
    """``num_envs`` CNCMillingEnv's (``CNCMill-v0``) through one batched simulator.

    Sub-env i seeded ``seed + i`` behaves exactly like ``CNCMillingEnv`` seeded ``seed + i``
    (as ``gymnasium.vector.SyncVectorEnv`` would run it): each sub-env has its own
    ``np_random``, draws its episodes and its sensor noise from it, and the batched physics
    gives a machine the same numbers as a single run. ``workers`` blocks of machines run
    their passes in parallel threads.

    ## Arguments

    Those of :class:`CNCMillingEnv` (but ``scenarios``), and

    - ``num_envs``: the number of sub-envs.
    - ``workers``: blocks of machines run in parallel threads (default ``default_workers()``:
      the cores this process may use, at most ``num_envs``).
    - ``max_episode_steps``: the registry's episode limit (``gym.make_vec`` passes it): a cap
      on the pass budget.
    - ``autoreset_mode``: gymnasium's ``AutoresetMode`` (or its string value).
      ``NEXT_STEP`` (default): an episode's last step is followed by a step that resets that
      sub-env and returns its reset observation and info, reward 0, not terminated or
      truncated. ``SAME_STEP``: the step that ends an episode resets the sub-env at once
      and returns its reset observation and info, the final observation in
      ``infos["final_obs"]`` (an object array, None for the other sub-envs) and the final
      info in ``infos["final_info"]`` (batched, with its ``_`` masks). ``metadata
      ["autoreset_mode"]`` is the mode chosen.
    - ``render_mode``: None or ``"rgb_array"``: ``render()`` returns a tuple of the
      sub-envs' frames, (H, W, 3) uint8 each (``cnc_gym.viz.figures.render_machine``).

    ``last_infos``: the per-env info dicts of the last ``reset`` or ``step`` (unbatched).

    ## Version History

    That of :class:`CNCMillingEnv` (native since cnc-gym 0.1.0; ``autoreset_mode`` and
    ``render_mode="rgb_array"`` since 0.3.0).
    """

    def _make_rule(self, max_episode_steps: int | None) -> _EstimationRule:
        if max_episode_steps is not None:
            budget = min(self._core.scenario.pass_budget, max_episode_steps)
            self._core.scenario = replace(self._core.scenario, pass_budget=budget)
        return _EstimationRule()


class CNCMillMaintenanceVectorEnv(_NativeVectorEnv):
    """``num_envs`` CNCMillMaintenanceEnv's (``CNCMillMaintenance-v0``) through one batched
    simulator: the rule of the single env (the same :class:`_ShiftRule` and
    :class:`MaintenanceCosts`), sub-env i seeded ``seed + i`` exactly the single env seeded
    ``seed + i`` (its replacements, breakages and new tools drawn from its ``np_random``).

    ## Action Space

    ``MultiDiscrete([2] * num_envs)``: per sub-env 0 = continue, 1 = replace the tool before
    the next pass.

    ## Arguments

    Those of :class:`CNCMillMaintenanceEnv` (``shift_passes`` and the cost weights) and of
    :class:`CNCMillingVectorEnv` (``num_envs``, ``workers``, ``autoreset_mode``,
    ``render_mode``); ``max_episode_steps`` caps the shift.

    ## Version History

    That of :class:`CNCMillMaintenanceEnv`; this native vector env is new in cnc-gym 0.3.0.
    """

    def __init__(self, num_envs: int = 8, scenario: str = DEFAULT_SCENARIO, shift_passes: int = 600, *,
                 part_value: float = DEFAULT_COSTS.part_value, tool_cost: float = DEFAULT_COSTS.tool_cost,
                 scrap_penalty: float = DEFAULT_COSTS.scrap_penalty,
                 breakage_penalty: float = DEFAULT_COSTS.breakage_penalty,
                 hazard_base: float = DEFAULT_COSTS.breakage.base, hazard_growth: float = DEFAULT_COSTS.breakage.growth,
                 **kwargs) -> None:
        self.shift_passes = positive_int("shift_passes", shift_passes)
        self.costs = MaintenanceCosts(part_value, tool_cost, scrap_penalty, breakage_penalty,
                                      EdgeHazard(hazard_base, hazard_growth))
        super().__init__(num_envs, scenario, **kwargs)

    def _make_rule(self, max_episode_steps: int | None) -> _ShiftRule:
        passes = self.shift_passes if max_episode_steps is None else min(self.shift_passes, max_episode_steps)
        return _ShiftRule(self.num_envs, self.costs, passes)
