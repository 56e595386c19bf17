"""Recorded tool lives and replay environments for training and benchmarking estimators.

In ``CNCMill-v0`` the action (the SOH estimate) does not change the machine: a tool's life is
the same whatever an agent says. So a tool life simulated once -- observations after every
pass and the hidden truth -- can be replayed to any number of estimators, and to RL training,
exactly as the live env would have produced it. ``record_tools`` simulates whole tool lives
with the native vector env; ``ToolSet`` keeps them (atomic ``.npz`` files, loaded without
pickle); ``ReplayEstimationEnv`` and ``ReplayMaintenanceEnv`` are Gymnasium envs over a set,
with the live envs' spaces and reward functions (``env.estimation_reward``,
``cnc_gym.envs.MaintenanceCosts.settle``).

A replayed maintenance shift differs from the live one for a tool kept beyond its recorded end
(the live env terminates a life at VB_limit): its wear ratio goes on growing linearly by the
last recorded pass's growth, and its observation stays the last recorded one (the cumulative
cut time included).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cnc_gym._util.atomic import atomic_write
from cnc_gym._util.validation import positive_int
from cnc_gym.envs import DEFAULT_COSTS, CNCMillingVectorEnv, MaintenanceCosts, estimation_reward
from cnc_gym.process.materials import get_tool
from cnc_gym.effects.realism import none_draw_names, pass_draw_names, tool_draw_names
from cnc_gym.shop.scenarios import get_scenario


#: The tool-level draws of ``info["scenario"]`` a ToolLife keeps, and the per-pass ones (the
#: built-in effects'; a life records every registered effect's: ``realism.tool_draw_names``,
#: ``realism.pass_draw_names``).
TOOL_DRAWS = tool_draw_names()
PASS_DRAWS = pass_draw_names()
#: Headroom of a replay env's bounds over its recorded observations (share of their magnitude).
REPLAY_BOUND_MARGIN = 0.1


@dataclass(frozen=True)
class ToolLife:
    """One tool's life: ``observations[0]`` is the reset observation, ``observations[t]``
    (t >= 1) the one after pass t; ``vb[t]`` [m] and ``soh[t]`` the hidden truth then."""

    scenario: str
    observations: np.ndarray  # (T + 1, features) float32
    vb: np.ndarray  # (T + 1,)
    soh: np.ndarray  # (T + 1,)
    vb_limit: float
    rate_multiplier: float
    #: Every draw of the life, for the clairvoyant reference only (never an estimator's input):
    #: the tool's (``TOOL_DRAWS``) as recorded at reset, and per pass t = 1..T (``PASS_DRAWS``).
    draws: dict | None = None

    def __post_init__(self) -> None:
        obs = np.asarray(self.observations)
        if obs.ndim != 2 or obs.shape[0] < 2:
            raise ValueError(f"observations must be (T + 1, features) with T >= 1 passes, got shape {obs.shape}")
        for name in ("vb", "soh"):
            if np.shape(getattr(self, name)) != (obs.shape[0],):
                raise ValueError(f"{name} must have one value per observation ({obs.shape[0]}), "
                                 f"got shape {np.shape(getattr(self, name))}")

    @property
    def passes(self) -> int:
        return self.observations.shape[0] - 1


class ToolSet:
    """Recorded tool lives (a list of ``ToolLife``), saved as one ``.npz`` without pickle."""

    def __init__(self, tools: list[ToolLife]) -> None:
        if not tools:
            raise ValueError("a ToolSet needs at least one tool life, got none")
        self.tools = list(tools)

    def __len__(self) -> int:
        return len(self.tools)

    def __getitem__(self, k: int) -> ToolLife:
        return self.tools[k]

    def __iter__(self):
        return iter(self.tools)

    def __add__(self, other: "ToolSet") -> "ToolSet":
        return ToolSet(self.tools + other.tools)

    def observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """float32 bounds that hold every recorded observation (a replay emits only those):
        their per-feature range, widened by ``REPLAY_BOUND_MARGIN`` of its magnitude."""
        every = np.concatenate([t.observations for t in self.tools]).astype(float)
        lo, hi = every.min(axis=0), every.max(axis=0)
        pad = REPLAY_BOUND_MARGIN * np.maximum(np.maximum(np.abs(lo), np.abs(hi)), 1.0)
        return (lo - pad).astype(np.float32), (hi + pad).astype(np.float32)

    def save(self, path: str | Path) -> Path:
        """Write atomically (temporary file in the same folder, then rename)."""
        path = Path(path)
        arrays = {"scenarios": np.array([t.scenario for t in self.tools]),
                  "vb_limit": np.array([t.vb_limit for t in self.tools]),
                  "rate_multiplier": np.array([t.rate_multiplier for t in self.tools])}
        for k, t in enumerate(self.tools):
            arrays[f"obs_{k}"], arrays[f"vb_{k}"], arrays[f"soh_{k}"] = t.observations, t.vb, t.soh
            for name, value in (t.draws or {}).items():
                arrays[f"draw_{k}_{name}"] = np.asarray([] if value is None else value, dtype=float)
        atomic_write(path, lambda handle: np.savez_compressed(handle, **arrays))
        return path

    @classmethod
    def load(cls, path: str | Path) -> "ToolSet":
        with np.load(Path(path), allow_pickle=False) as data:
            n = data["scenarios"].size
            tools = []
            for k in range(n):
                prefix = f"draw_{k}_"
                draws = {key[len(prefix):]: data[key] for key in data.files if key.startswith(prefix)} or None
                if draws is not None:
                    empty_is_none = none_draw_names()
                    draws = {name: (None if v.size == 0 and name in empty_is_none
                                    else (v.item() if v.ndim == 0 else v)) for name, v in draws.items()}
                tools.append(ToolLife(str(data["scenarios"][k]), data[f"obs_{k}"], data[f"vb_{k}"], data[f"soh_{k}"],
                                      float(data["vb_limit"][k]), float(data["rate_multiplier"][k]), draws))
            return cls(tools)


def record_tools(scenario: str, n_tools: int, seed: int, num_envs: int = 8, workers: int = 2,
                 progress: bool = False, **env_kwargs) -> ToolSet:
    """Simulate ``n_tools`` whole tool lives of ``scenario`` (randomized tools, seeded).

    ``num_envs`` machines run side by side in the native vector env (sub-env i seeded
    ``seed + i``); tool lives are collected in the order they end (ties by sub-env), so the
    set is a function of the arguments only.
    """
    n_tools = positive_int("n_tools", n_tools)
    num_envs = min(positive_int("num_envs", num_envs), n_tools)
    get_scenario(scenario)
    env = CNCMillingVectorEnv(num_envs, scenario=scenario, workers=workers, **env_kwargs)
    obs, _ = env.reset(seed=seed)
    zero = np.zeros((num_envs, 1), np.float32)
    current = [[(obs[k], env.last_infos[k])] for k in range(num_envs)]
    tools: list[ToolLife] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_tools, desc=f"record {scenario}", unit="tool")
    starting = np.zeros(num_envs, dtype=bool)
    while len(tools) < n_tools:
        obs, _, terminated, truncated, _ = env.step(zero)
        for k in range(num_envs):
            info = env.last_infos[k]
            if starting[k]:  # this step was the autoreset: a new tool's reset observation
                current[k] = [(obs[k], info)]
                continue
            current[k].append((obs[k], info))
            if (terminated[k] or truncated[k]) and len(tools) < n_tools:
                tools.append(_tool_life(scenario, current[k]))
                if bar is not None:
                    bar.update(1)
        starting = terminated | truncated
    if bar is not None:
        bar.close()
    return ToolSet(tools)


def _tool_life(scenario: str, steps: list) -> ToolLife:
    obs = np.stack([o for o, _ in steps]).astype(np.float32)
    vb = np.array([i["vb"] for _, i in steps])
    soh = np.array([i["soh"] for _, i in steps])
    limit = get_tool(get_scenario(scenario).tool).vb_limit
    first = steps[0][1]["scenario"]
    draws = {name: first[name] for name in tool_draw_names() if name in first}
    draws.update({name: np.array([i["scenario"][name] for _, i in steps[1:]], dtype=float) for name in pass_draw_names()
                  if name in first})
    return ToolLife(scenario, obs, vb, soh, float(limit), float(first["rate_multiplier"]), draws)


def _check_tools(tools) -> ToolSet:
    if not isinstance(tools, ToolSet):
        raise TypeError(f"tools must be a ToolSet, got {type(tools).__name__}")
    return tools


#: What a replayed estimation step scores the action against: the SOH after the pass the step
#: cuts (``"next"``, the live env's reward) or after the last pass the agent has seen
#: (``"current"``: the filtering problem the SOH benchmark scores, no one-pass lag).
TARGETS = ("next", "current")


def _rng_state(env: gym.Env) -> dict:
    return env.np_random.bit_generator.state


def _set_rng_state(env: gym.Env, state: dict) -> None:
    env.np_random.bit_generator.state = state


class ReplayEstimationEnv(gym.Env):
    """``CNCMill-v0`` replayed from recorded tool lives: each episode is one recorded tool,
    drawn uniformly with ``np_random``; spaces and reward as the live env's (``target="next"``;
    ``"current"`` scores the action against the SOH of the observation it was taken on,
    ``TARGETS``); terminated when the recorded life ends (it ended at VB_limit or at the pass
    budget: ``truncated`` then). ``get_state`` / ``set_state``: the whole state as plain data
    (the tool, the pass, the generator), for exact training checkpoints."""

    metadata = {"render_modes": []}

    def __init__(self, tools: ToolSet, target: str = "next") -> None:
        super().__init__()
        if target not in TARGETS:
            raise ValueError(f"target must be one of {list(TARGETS)}, got {target!r}")
        self.target = target
        self.tools = _check_tools(tools)
        lo, hi = self.tools.observation_bounds()
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._tool: ToolLife | None = None
        self._t = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.tool_index = int(self.np_random.integers(len(self.tools)))
        self._tool = self.tools[self.tool_index]
        self._t = 0
        return self._tool.observations[0].copy(), self._info()

    def get_state(self) -> dict:
        return {"tool_index": self.tool_index, "t": self._t, "rng": _rng_state(self)}

    def set_state(self, state: dict) -> None:
        self.tool_index, self._t = int(state["tool_index"]), int(state["t"])
        self._tool = self.tools[self.tool_index]
        _set_rng_state(self, state["rng"])

    def _info(self) -> dict:
        t = self._tool
        return {"vb": float(t.vb[self._t]), "soh": float(t.soh[self._t]), "pass_index": self._t}

    def step(self, action):
        from cnc_gym.envs import soh_from_action

        if self._tool is None:
            raise RuntimeError("call reset() before step()")
        estimate = soh_from_action(action)
        scored = self._t if self.target == "current" else self._t + 1
        self._t += 1
        t = self._tool
        reward = estimation_reward(estimate, t.soh[scored])
        end = self._t >= t.passes
        terminated = bool(end and t.vb[self._t] >= t.vb_limit)
        return t.observations[self._t].copy(), reward, terminated, bool(end and not terminated), self._info()


class ReplayMaintenanceEnv(gym.Env):
    """``CNCMillMaintenance-v0`` over recorded tool lives: Discrete(2), a shift of
    ``shift_passes`` passes, each new tool drawn with ``np_random``; rewards and breakage from
    ``cnc_gym.envs.MaintenanceCosts.settle``, the live env's rule (see the module docstring for tools kept beyond
    their recorded end).

    **Common random numbers.** The breakage draws come from a stream of their own, seeded at
    reset from ``np_random`` and drawn once per step whatever the action: step s of a shift
    compares the same uniform with the hazard under every policy, so two policies replayed on
    one seed differ by their decisions, not by their luck (the variance reduction of paired
    comparisons; Law, *Simulation Modeling and Analysis*, 5th ed., 2015, sec. 11.2)."""

    metadata = {"render_modes": []}

    def __init__(self, tools: ToolSet, shift_passes: int = 600, costs: MaintenanceCosts = DEFAULT_COSTS) -> None:
        super().__init__()
        self.tools = _check_tools(tools)
        self.shift_passes = positive_int("shift_passes", shift_passes)
        self.costs = costs
        lo, hi = self.tools.observation_bounds()
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self._breakage_rng = np.random.default_rng(0)  # reseeded at every reset

    def _new_tool(self) -> None:
        self.tool_index = int(self.np_random.integers(len(self.tools)))
        self._tool = self.tools[self.tool_index]
        self._t = 0
        self._tools_used += 1

    @property
    def pass_index(self) -> int:
        """Passes the current tool has cut (its row in the recorded life, 0 = new)."""
        return self._t

    @property
    def shift_step(self) -> int:
        """Steps (passes) of the shift done so far (0 after reset, ``shift_passes`` at its end)."""
        return self._step

    def wear_ratio(self) -> float:
        """VB / VB_limit of the current tool now (extrapolated past its recorded end)."""
        t, k = self._tool, self._t
        if k <= t.passes:
            return float(t.vb[k] / t.vb_limit)
        growth = max(float(t.vb[-1] - t.vb[-2]), 0.0) if t.passes >= 1 else 0.0
        return float((t.vb[-1] + growth * (k - t.passes)) / t.vb_limit)

    def observation(self) -> np.ndarray:
        t = self._tool
        return t.observations[min(self._t, t.passes)].copy()

    def get_state(self) -> dict:
        return {"tool_index": self.tool_index, "t": self._t, "tools_used": self._tools_used, "step": self._step,
                "rng": _rng_state(self), "breakage_rng": self._breakage_rng.bit_generator.state}

    def set_state(self, state: dict) -> None:
        self.tool_index, self._t = int(state["tool_index"]), int(state["t"])
        self._tool = self.tools[self.tool_index]
        self._tools_used, self._step = int(state["tools_used"]), int(state["step"])
        _set_rng_state(self, state["rng"])
        self._breakage_rng.bit_generator.state = state["breakage_rng"]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._breakage_rng = np.random.default_rng(int(self.np_random.integers(2**63)))
        self._tools_used = 0
        self._new_tool()
        self._step = 0
        return self.observation(), {"tools_used": 1, "vb": float(self._tool.vb[0])}

    def step(self, action):
        flat = np.asarray(action).reshape(-1)
        if flat.size != 1 or flat[0] not in (0, 1):
            raise ValueError(f"action must be 0 (continue) or 1 (replace), got {action!r}")
        replaced = int(flat[0]) == 1
        if replaced:
            self._new_tool()
        self._t += 1
        ratio = self.wear_ratio()
        reward, broke, scrap = self.costs.settle(replaced, ratio, self._breakage_rng)  # the live env's rule
        obs = self.observation()
        info = {"vb": ratio * self._tool.vb_limit, "broke": broke, "scrap": scrap,
                "tools_used": self._tools_used, "new_tool": False}
        if broke:
            self._new_tool()
            info["tools_used"] = self._tools_used
            info["new_tool"] = True
        self._step += 1
        return obs, float(reward), False, bool(self._step >= self.shift_passes), info
