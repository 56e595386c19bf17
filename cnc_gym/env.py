"""Gymnasium environments of cnc-gym: tool state-of-health estimation and tool maintenance.

``CNCMillingEnv`` (``gym.make("CNCMill-v0")``)
    An episode is one tool's life: a new tool (small random initial wear) cuts one part per
    step, pass after pass, at full physics resolution (every sample at the scenario's rate,
    5 kHz by default). The tool wear is hidden; the agent sees what a machine's controller
    sees.

    **Observation** (``obs_mode="features"``, float32 Box of shape (20,), finite bounds):

    | index | feature | unit |
    |---|---|---|
    | 0-4 | spindle torque while the tool is engaged: mean, std, RMS, peak abs, energy at the tooth-passing frequency | N m, N m, N m, N m, (N m)^2 |
    | 5-9 | spindle speed, the same five | rad/s, ..., (rad/s)^2 |
    | 10-14 | motor current, the same five | A, ..., A^2 |
    | 15 | commanded spindle speed | rad/s |
    | 16 | commanded feed of the cutting moves | m/s |
    | 17 | programmed depth of cut | m |
    | 18 | material id (``scenarios.MATERIAL_IDS``) | - |
    | 19 | cumulative engaged cutting time of this tool | s |

    "Engaged" is the tool-workpiece engagement of the program on the part -- geometry a CAM
    system knows from the program and the stock, independent of the wear. The energy at the
    tooth-passing frequency f_tp = N omega / (2 pi) is the squared amplitude of that DFT
    component. ``obs_mode="signals"``: a (3, window) float32 array -- torque, speed, current
    while engaged, resampled to ``window`` points.

    **Action** Box(-1, 1, (1,)): the agent's SOH estimate, SOH_est = (a + 1) / 2.

    **Reward** -|SOH_est - SOH_true|, SOH_true = clip(1 - VB / VB_limit, 0, 1): in [-1, 0].

    **Termination** when VB reaches the tool's VB_limit (end of life); **truncation** at the
    scenario's pass budget (the registered ``max_episode_steps`` is a safety cap above it). The
    observation bounds cover every scenario's machine, so switching scenarios with
    ``reset(options={"scenario": ...})`` keeps the space.

    **info** (ground truth the agent must not see): ``vb`` [m], ``soh``, ``beta`` (mean in-cut
    equivalent spindle friction, N m s/rad), ``tool_life_used`` [%], ``pass_index``,
    ``cutting_time`` [s of real contact], ``scenario`` (its parameters and the episode's draws),
    and with ``record_signals=True`` the pass's per-sample ``signals``.

``CNCMillMaintenanceEnv`` (``gym.make("CNCMillMaintenance-v0")``)
    The same machine; Discrete(2): 0 = continue, 1 = replace the tool before the next pass.
    A shift of ``shift_passes`` passes across as many tools as needed; see the class.

``CNCMillingVectorEnv``: the native vector env -- all sub-envs through one batched simulator.
"""

from __future__ import annotations

from dataclasses import replace

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from cnc_gym._validation import finite_scalar, positive_int
from cnc_gym.materials import MATERIALS, get_tool
from cnc_gym.scenarios import DEFAULT_SCENARIO, MATERIAL_IDS, SCENARIOS, EpisodeParams, Scenario, draw_episode, get_scenario
from cnc_gym.simulator import MachinePool, MachiningSimulator, PassResult, get_machine

OBS_MODES = ("features", "signals")
N_FEATURES = 20
DEFAULT_WINDOW = 1024
#: Headroom of the observation bounds over the machine's physical limits (noise, transients).
BOUND_MARGIN = 4.0


def _check_choice(field: str, value, choices) -> None:
    if value not in choices:
        raise ValueError(f"{field} must be one of {list(choices)}, got {value!r}")


def observation_bounds(obs_mode: str, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Finite float32 bounds from the machines' limits (torque k_t I_max, current I_max,
    speed V_max / k_e) over every scenario, with ``BOUND_MARGIN`` headroom: one observation
    space whatever scenario an episode runs."""
    motors = [get_machine(s.machine).motor for s in SCENARIOS.values()]
    limits = np.array([max(m.max_torque for m in motors), max(m.no_load_speed for m in motors),
                       max(m.max_current for m in motors)]) * BOUND_MARGIN
    if obs_mode == "signals":
        hi = np.repeat(limits[:, None], window, axis=1)
        return (-hi).astype(np.float32), hi.astype(np.float32)
    lo, hi = np.zeros(N_FEATURES), np.zeros(N_FEATURES)
    for c, lim in enumerate(limits):
        lo[5 * c : 5 * c + 5] = (-lim, 0.0, 0.0, 0.0, 0.0)
        hi[5 * c : 5 * c + 5] = (lim, lim, lim, lim, lim**2)
    hi[15] = limits[1]
    hi[16] = 1.0  # m/s: faster than any cutting feed
    hi[17] = max(get_tool(s.tool).geometry.flute_length for s in SCENARIOS.values())
    hi[18] = len(MATERIALS)
    hi[19] = 1e7  # s of programmed cutting
    return lo.astype(np.float32), hi.astype(np.float32)


def pass_features(res: PassResult, rows, scenario: Scenario, engaged_time) -> np.ndarray:
    """The 20 features (see CNCMillingEnv) of machines ``rows`` of a pass, (len(rows), 20).

    Machines with the same engagement pattern are computed together; each row's numbers
    depend on that machine's signals only.
    """
    rows = np.atleast_1d(np.asarray(rows, dtype=int))
    fs = scenario.sample_rate
    flutes = get_tool(scenario.tool).geometry.flutes
    f_tp = flutes * scenario.spindle_speed / (2 * np.pi)
    out = np.empty((rows.size, N_FEATURES))
    masks: dict[bytes, list[int]] = {}
    for j, r in enumerate(rows):
        cut = res.contact[r] if res.contact[r].any() else res.programmed_cut
        masks.setdefault(np.packbits(cut).tobytes() + bytes([cut.size % 8]), []).append(j)
    for members in masks.values():
        sel = rows[members]
        cut = res.contact[sel[0]] if res.contact[sel[0]].any() else res.programmed_cut
        phase = 2 * np.pi * f_tp / fs * np.arange(int(cut.sum()))
        cos_p, sin_p = np.cos(phase), np.sin(phase)
        for c, signal in enumerate((res.torque, res.speed, res.current)):
            sig = signal[sel][:, cut]
            mean = sig.mean(axis=1)
            centred = sig - mean[:, None]
            # row-wise reductions (not BLAS): a row's sum does not depend on the other rows
            amp = 2.0 / max(sig.shape[1], 1) * np.hypot((centred * cos_p).sum(axis=1), (centred * sin_p).sum(axis=1))
            out[members, 5 * c : 5 * c + 5] = np.column_stack(
                [mean, sig.std(axis=1), np.sqrt(np.mean(sig**2, axis=1)), np.abs(sig).max(axis=1), amp**2])
    out[:, 15] = scenario.spindle_speed
    out[:, 16] = float(res.feed[res.programmed_cut].max())
    out[:, 17] = scenario.depth
    out[:, 18] = MATERIAL_IDS[scenario.material]
    out[:, 19] = engaged_time
    return out


def pass_signals(res: PassResult, row: int, window: int) -> np.ndarray:
    """(3, window): torque, speed, current while engaged, linearly resampled."""
    cut = res.contact[row] if res.contact[row].any() else res.programmed_cut
    grid = np.linspace(0.0, cut.sum() - 1.0, window)
    idx = np.arange(int(cut.sum()))
    return np.stack([np.interp(grid, idx, sig[row, cut]) for sig in (res.torque, res.speed, res.current)])


class _Episodes:
    """Scenario, simulator and episode bookkeeping for N sub-environments (N = 1 for the
    single env): the one core both env classes use."""

    def __init__(self, n: int, scenario: str, noise: float, randomize: bool, obs_mode: str, window: int,
                 pass_budget: int | None = None, wear_scale: float = 1.0, workers: int = 1,
                 sample_rate: float | None = None) -> None:
        _check_choice("obs_mode", obs_mode, OBS_MODES)
        try:
            noise = float(noise)
        except (TypeError, ValueError):
            noise = float("nan")
        if not np.isfinite(noise) or noise < 0:
            raise ValueError(f"noise must be a non-negative scale of the default sensor noise, got {noise!r}")
        window = positive_int("window", window)
        if window < 8:
            raise ValueError(f"window must be an integer >= 8, got {window!r}")
        self.n, self.noise, self.randomize, self.obs_mode, self.window = n, noise, bool(randomize), obs_mode, int(window)
        self.scenario = get_scenario(scenario)
        if pass_budget is not None:
            self.scenario = replace(self.scenario, pass_budget=positive_int("pass_budget", pass_budget))
        if sample_rate is not None:
            self.scenario = replace(self.scenario, sample_rate=finite_scalar("sample_rate", sample_rate, positive=True))
        try:
            wear_scale = float(wear_scale)
        except (TypeError, ValueError):
            wear_scale = float("nan")
        if not np.isfinite(wear_scale) or wear_scale <= 0:
            raise ValueError(f"wear_scale must be a positive number, got {wear_scale!r}")
        self.wear_scale = wear_scale
        self.workers = min(positive_int("workers", workers), n)
        self.sim: MachinePool | None = None
        self.params: list[EpisodeParams | None] = [None] * n
        self.programmed_feed = max(seg.feed for tp in self.scenario.program().passes for seg in tp.segments
                                   if seg.kind == "cut")
        self.steps = np.zeros(n, dtype=int)

    def build(self, rows_params: dict[int, EpisodeParams]) -> None:
        sc = self.scenario
        tool = get_tool(sc.tool)
        params = [rows_params[k] for k in range(self.n)]
        bounds = np.linspace(0, self.n, self.workers + 1).round().astype(int)
        sims = []
        for lo, hi in zip(bounds[:-1], bounds[1:]):
            block = params[lo:hi]
            sims.append(MachiningSimulator(
                sc.program(), sc.stock(), tool, [p.material for p in block], sc.wear_law(), get_machine(sc.machine),
                n_machines=hi - lo, config=sc.config(), sensors=[p.sensors for p in block],
                rate_multiplier=[p.rate_multiplier * self.wear_scale for p in block],
                initial_vb=[p.initial_vb for p in block],
            ))
        self.sim = MachinePool(sims)
        self.params = params

    def reset_rows(self, rows, rngs) -> None:
        drawn = {k: draw_episode(self.scenario, rngs[k], self.randomize, self.noise) for k in rows}
        if self.sim is None:
            self.build(drawn)
        else:
            self.sim.reset_machines(list(rows), initial_vb=[drawn[k].initial_vb for k in rows],
                                    rate_multiplier=[drawn[k].rate_multiplier * self.wear_scale for k in rows],
                                    materials=[drawn[k].material for k in rows], sensors=[drawn[k].sensors for k in rows])
            for k in rows:
                self.params[k] = drawn[k]
        for k in rows:
            self.steps[k] = 0

    def observation(self, res: PassResult | None, row: int, r: int | None = None) -> np.ndarray:
        """Observation of machine ``row`` after ``res`` (its row ``r`` there, default ``row``);
        ``res`` None: the reset observation (the tool has not cut yet)."""
        r = row if r is None else r
        if self.obs_mode == "signals":
            if res is None:
                return np.zeros((3, self.window), dtype=np.float32)
            return pass_signals(res, r, self.window).astype(np.float32)
        if res is None:  # what the controller knows before the first pass
            obs = np.zeros(N_FEATURES)
            obs[15], obs[17], obs[18] = self.scenario.spindle_speed, self.scenario.depth, self.scenario.material_id
            obs[16] = self.programmed_feed
            return obs.astype(np.float32)
        return pass_features(res, [r], self.scenario, self.sim.cut_time[row])[0].astype(np.float32)

    def info(self, res: PassResult | None, row: int, record_signals: bool, r: int | None = None) -> dict:
        sim = self.sim
        r = row if r is None else r
        vb = float(sim.vb[row])
        limit = float(sim.vb_limit[row])
        cut = res.contact[r] if res is not None else None
        info = {
            "vb": vb,
            "soh": float(1.0 - vb / limit),
            "beta": float(res.beta[r, cut].mean()) if res is not None and cut.any() else 0.0,
            "tool_life_used": float(res.tool_life_used[r, -1]) if res is not None else 0.0,
            "pass_index": int(self.steps[row]),
            "cutting_time": float(sim.cut_time[row]),
            "scenario": {**self.scenario.parameters(), **self.params[row].as_info()},
        }
        if record_signals and res is not None:
            info["signals"] = {name: getattr(res, name)[r].copy() for name in
                               ("torque", "speed", "current", "true_torque", "true_speed", "true_current",
                                "contact", "depth", "vb", "beta", "tangential", "normal")}
            info["signals"]["t"] = res.t.copy()
        return info

    def advance(self, rngs, rows=None) -> PassResult:
        """One pass for all machines, or for ``rows`` (``rngs`` indexed by machine)."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=int)
        run_rows = None if rows.size == self.n else rows
        res = self.sim.run_pass([rngs[k] for k in rows], rows=run_rows)
        self.steps[rows] += 1
        return res


def estimation_reward(soh_estimate: float, soh_true: float) -> float:
    """CNCMill-v0's reward: -|SOH_est - clip(SOH_true, 0, 1)|, in [-1, 0]."""
    return -abs(float(soh_estimate) - float(np.clip(soh_true, 0.0, 1.0)))


def soh_from_action(action) -> float:
    a = np.asarray(action, dtype=float).reshape(-1)
    if a.size != 1 or not np.isfinite(a[0]):
        raise ValueError(f"action must be one finite number in [-1, 1], got {action!r}")
    return float((np.clip(a[0], -1.0, 1.0) + 1.0) / 2.0)


class CNCMillingEnv(gym.Env):
    """Tool state-of-health estimation on a CNC milling machine (see the module docstring).

    Parameters
    ----------
    scenario : name in ``cnc_gym.scenarios.SCENARIOS`` (default ``"steel-slot"``)
    obs_mode : "features" (default) or "signals"
    noise : scale of the default sensor noise (1 = nominal)
    randomize : draw the episode's tool, material and sensor spread from ``np_random``
    record_signals : put the pass's per-sample signals in ``info["signals"]``
    window : length of the ``obs_mode="signals"`` observation
    pass_budget : passes before truncation (default: the scenario's)
    wear_scale : factor on every tool's wear rate (1 = the calibrated law; larger for short
        episodes, e.g. tests or curricula)
    sample_rate : physics sample rate [Hz] instead of the scenario's (5 kHz): every sample at
        that rate is still computed; below 5 kHz the drive's loops are slower (docs/model.md §6)
    render_mode : None, "rgb_array" or "human"
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 2}

    def __init__(self, scenario: str = DEFAULT_SCENARIO, obs_mode: str = "features", noise: float = 1.0,
                 randomize: bool = True, record_signals: bool = False, window: int = DEFAULT_WINDOW,
                 pass_budget: int | None = None, wear_scale: float = 1.0, sample_rate: float | None = None,
                 render_mode: str | None = None) -> None:
        super().__init__()
        if render_mode is not None:
            _check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.record_signals = bool(record_signals)
        self._kwargs = dict(noise=noise, randomize=randomize, obs_mode=obs_mode, window=window, pass_budget=pass_budget,
                            wear_scale=wear_scale, sample_rate=sample_rate)
        self._core = _Episodes(1, scenario, **self._kwargs)
        self._default_scenario = scenario
        self._set_spaces()
        self._last: PassResult | None = None

    def _set_spaces(self) -> None:
        lo, hi = observation_bounds(self._core.obs_mode, self._core.window)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"scenario"}
        if unknown:
            raise ValueError(f"options may only contain 'scenario', got {sorted(unknown)}")
        name = options.get("scenario", self._default_scenario)
        if name != self._core.scenario.name:
            get_scenario(name)  # KeyError listing the valid names
            self._core = _Episodes(1, name, **self._kwargs)
            self._set_spaces()
        self._core.reset_rows([0], [self.np_random])
        self._last = None
        return self._core.observation(None, 0), self._core.info(None, 0, self.record_signals)

    def step(self, action):
        if self._core.sim is None:
            raise RuntimeError("call reset() before step()")
        estimate = soh_from_action(action)
        res = self._core.advance([self.np_random])
        self._last = res
        info = self._core.info(res, 0, self.record_signals)
        reward = estimation_reward(estimate, info["soh"])
        terminated = bool(self._core.sim.vb[0] >= self._core.sim.vb_limit[0])
        truncated = bool(not terminated and self._core.steps[0] >= self._core.scenario.pass_budget)
        if self.render_mode == "human":
            self.render()
        return self._core.observation(res, 0), float(reward), terminated, truncated, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        from cnc_gym.figures import render_machine

        image = render_machine(self._core.sim.sims[0], self._last)
        if self.render_mode == "human":
            import matplotlib.pyplot as plt

            plt.figure("cnc-gym")
            plt.clf()
            plt.imshow(image)
            plt.axis("off")
            plt.pause(0.001)
            return None
        return image


class CNCMillMaintenanceEnv(CNCMillingEnv):
    """When to replace the tool: Discrete(2), 0 = continue, 1 = replace before the next pass.

    A shift is ``shift_passes`` passes; each new tool draws its own wear rate. Reward per step:
    ``part_value`` (+1) for a good pass (VB below the limit at its end), ``-tool_cost`` (10)
    when the tool is replaced, ``-scrap_penalty`` (50) for a pass finished beyond the VB limit,
    ``-breakage_penalty`` (200) when the tool breaks -- a random failure with per-pass hazard
    ``hazard_base * exp(hazard_growth * (VB / VB_limit - 1))`` (0.2 % at the limit, x e every
    10 % of the limit past it), after which the tool is replaced and the part scrapped. The
    episode ends (truncated) at the end of the shift; it never terminates. An oracle that
    replaces the tool when the next pass would end beyond the limit loses one tool per tool
    life and never scraps: 590 per default shift, against 580 for a fixed interval of 250
    passes and -3538 for never replacing (benchmarks/results/maintenance.json).
    """

    part_value = 1.0
    tool_cost = 10.0
    scrap_penalty = 50.0
    breakage_penalty = 200.0
    hazard_base = 0.002
    hazard_growth = 10.0

    def __init__(self, scenario: str = DEFAULT_SCENARIO, shift_passes: int = 600, **kwargs) -> None:
        super().__init__(scenario, **kwargs)
        self.shift_passes = positive_int("shift_passes", shift_passes)
        self.action_space = spaces.Discrete(2)
        self._shift_step = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        self._shift_step = 0
        info["tools_used"] = 1
        self._tools = 1
        return obs, info

    def step(self, action):
        flat = np.asarray(action).reshape(-1)
        if flat.size != 1 or flat[0] not in (0, 1):
            raise ValueError(f"action must be 0 (continue) or 1 (replace), got {action!r}")
        action = int(flat[0])
        reward = 0.0
        if int(action) == 1:
            reward -= self.tool_cost
            self._new_tool()
        res = self._core.advance([self.np_random])
        self._last = res
        core = self._core
        ratio = float(core.sim.vb[0] / core.sim.vb_limit[0])
        pass_reward, broke = self.pass_outcome(ratio, self.np_random)
        reward += pass_reward
        info = core.info(res, 0, self.record_signals)
        info.update(broke=broke, scrap=bool(ratio >= 1.0 or broke), tools_used=self._tools)
        obs = core.observation(res, 0)  # the pass that was cut, before a broken tool is replaced
        if broke:
            self._new_tool()
            info["tools_used"] = self._tools
        self._shift_step += 1
        truncated = self._shift_step >= self.shift_passes
        return obs, float(reward), False, bool(truncated), info

    @classmethod
    def pass_outcome(cls, wear_ratio: float, rng: np.random.Generator) -> tuple[float, bool]:
        """Reward of a finished pass (without the replacement cost of the action) and whether
        the tool broke, for wear ``VB / VB_limit`` at the pass's end; one uniform draw."""
        hazard = min(cls.hazard_base * np.exp(cls.hazard_growth * (wear_ratio - 1.0)), 1.0)
        broke = bool(rng.uniform() < hazard)
        if broke:
            return -(cls.breakage_penalty + cls.tool_cost), True
        if wear_ratio >= 1.0:
            return -cls.scrap_penalty, False
        return cls.part_value, False

    def _new_tool(self) -> None:
        self._core.reset_rows([0], [self.np_random])
        self._tools += 1


class CNCMillingVectorEnv(VectorEnv):
    """``num_envs`` CNCMillingEnv's through one batched simulator.

    Sub-env i seeded ``seed + i`` behaves exactly like ``CNCMillingEnv`` seeded ``seed + i``:
    each sub-env has its own ``np_random``, draws its episodes and its sensor noise from it,
    and the batched physics gives a machine the same numbers as a single run. Autoreset:
    next-step (an episode's last step is followed by a step that resets that sub-env and
    returns its reset observation with reward 0). Truncation at the scenario's pass budget
    is handled here. ``workers`` blocks of machines run their passes in parallel threads.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8, scenario: str = DEFAULT_SCENARIO, obs_mode: str = "features",
                 noise: float = 1.0, randomize: bool = True, record_signals: bool = False,
                 window: int = DEFAULT_WINDOW, pass_budget: int | None = None, wear_scale: float = 1.0,
                 workers: int = 2, sample_rate: float | None = None, max_episode_steps: int | None = None,
                 **kwargs) -> None:
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.num_envs = int(num_envs)
        if kwargs:
            raise ValueError(f"unknown arguments {sorted(kwargs)}")
        self._core = _Episodes(self.num_envs, scenario, noise, randomize, obs_mode, window, pass_budget, wear_scale,
                               workers, sample_rate)
        if max_episode_steps is not None:  # the registry's limit, as TimeLimit applies it to the single env
            budget = min(self._core.scenario.pass_budget, int(max_episode_steps))
            self._core.scenario = replace(self._core.scenario, pass_budget=budget)
        self.record_signals = bool(record_signals)
        lo, hi = observation_bounds(obs_mode, window)
        self.single_observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] | None = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        from gymnasium.utils import seeding

        options = dict(options or {})
        mask = np.asarray(options.pop("reset_mask", np.ones(self.num_envs, bool)), dtype=bool)
        if options:
            raise ValueError(f"options may only contain 'reset_mask', got {sorted(options)}")
        if mask.shape != (self.num_envs,):
            raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
        if seed is not None or self._rngs is None:
            seeds = [None] * self.num_envs if seed is None else (
                [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed))
            rngs = [seeding.np_random(s)[0] for s in seeds]
            self._rngs = rngs if self._rngs is None else [rngs[i] if mask[i] else self._rngs[i] for i in range(self.num_envs)]
        rows = np.flatnonzero(mask).tolist()
        self._core.reset_rows(rows, self._rngs)
        self._autoreset[mask] = False
        obs = np.stack([self._core.observation(None, k) for k in range(self.num_envs)])
        per_env = [self._core.info(None, k, False) for k in range(self.num_envs)]
        self.last_infos = per_env
        return obs, self._infos(per_env)

    def step(self, actions):
        actions = np.asarray(actions, dtype=float).reshape(self.num_envs, -1)
        estimates = [soh_from_action(a) for a in actions]
        resetting = np.flatnonzero(self._autoreset).tolist()
        if resetting:
            self._core.reset_rows(resetting, self._rngs)
        stepping = [k for k in range(self.num_envs) if k not in resetting]
        res = self._core.advance(self._rngs, stepping) if stepping else None  # one batched pass
        row_of = {k: r for r, k in enumerate(stepping)}
        obs = np.empty((self.num_envs,) + self.single_observation_space.shape, dtype=np.float32)
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        infos = []
        sim = self._core.sim
        if stepping and self._core.obs_mode == "features":
            batch = pass_features(res, np.arange(len(stepping)), self._core.scenario, sim.cut_time[stepping]).astype(np.float32)
        for k in range(self.num_envs):
            if k in row_of:
                r = row_of[k]
                obs[k] = batch[r] if self._core.obs_mode == "features" else self._core.observation(res, k, r)
                info = self._core.info(res, k, self.record_signals, r)
                rewards[k] = estimation_reward(estimates[k], info["soh"])
                terminated[k] = sim.vb[k] >= sim.vb_limit[k]
                truncated[k] = not terminated[k] and self._core.steps[k] >= self._core.scenario.pass_budget
            else:
                obs[k] = self._core.observation(None, k)
                info = self._core.info(None, k, False)
            infos.append(info)
        self._autoreset = terminated | truncated
        self.last_infos = infos  # per-env dicts (for adapters that want them unbatched)
        return obs, rewards, terminated, truncated, self._infos(infos)

    def _infos(self, per_env: list[dict]) -> dict:
        """Gymnasium's batched info dict from per-env dicts."""
        out: dict = {}
        for k, info in enumerate(per_env):
            out = self._add_info(out, info, k)
        return out
