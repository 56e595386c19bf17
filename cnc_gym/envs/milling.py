"""The single environments ``CNCMillingEnv`` (``CNCMill-v0``) and ``CNCMillMaintenanceEnv``
(``CNCMillMaintenance-v0``); the package docstring (``cnc_gym.envs``) documents both.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cnc_gym._util.validation import flag, positive_int
from cnc_gym.effects.realism import DEFAULT_REALISM, EdgeHazard
from cnc_gym.envs.bounds import DEFAULT_WINDOW, _check_choice, union_bounds
from cnc_gym.envs.core import _Episodes, observation_bounds
from cnc_gym.envs.rules import (
    DEFAULT_COSTS,
    MaintenanceCosts,
    _EstimationRule,
    _ShiftRule,
)
from cnc_gym.machine.features import FeatureLayout
from cnc_gym.machine.sensors import DEFAULT_CHANNELS
from cnc_gym.shop.scenarios import DEFAULT_SCENARIO, get_scenario


class CNCMillingEnv(gym.Env):
    """Tool state-of-health estimation on a CNC milling machine (see the module docstring).

    Parameters
    ----------
    scenario : name in ``cnc_gym.shop.scenarios.SCENARIOS`` (default ``"steel-slot"``)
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
    realism : "shop" (default: every built-in shop-floor effect of ``cnc_gym.effects`` at its
        default spread), "clean" (none: cnc-gym 0.1's physics) or a ``realism.Realism``
    channels : the sensed channels (``cnc_gym.machine.sensors.CHANNELS``), default torque, speed,
        current; e.g. ``("torque", "speed", "current", "power", "feed_current_x",
        "feed_current_y")``
    scenarios : further scenarios ``reset(options={"scenario": ...})`` may switch to (the
        observation space covers them all)
    render_mode : None, "rgb_array" or "human"
    program : a G-code part (a file, or a name of the part library ``cnc_gym/shop/parts``), or a
        list of them (a job mix of equal weights): the scenario's machine, tool and material
        cut it instead of the scenario's program (``cnc_gym.shop.gcode``, ``scenarios.gcode_scenario``)
    stock : (length, width, height) [m] of the block the program cuts (its corner at the
        program's origin, its top at z = height); default the scenario's block
    acquisition : None (default), a name in ``cnc_gym.machine.acquisition.ACQUISITIONS`` (``"nasa"``:
        the NASA milling data set's 250 Hz, its low-pass and mains line) or an ``Acquisition``:
        every pass's sensed channels as that chain records them in ``info["acquired"]``
        (channel -> samples, and ``"t"`` [s]), to set beside a measured signal

    Version History
    ---------------
    The id stays ``CNCMill-v0``; the history is by package version (CHANGELOG.md).

    * cnc-gym 0.4.0 (unreleased, CNCMill-v0): the sensor noise is drawn by ``cnc_gym.machine.noise``
      (same distribution, another stream): a seed gives other episodes than under 0.3.0.
      The nasa-cast-iron and nasa-steel blanks are 178 mm long (0.3.0: 60 mm; NASA's
      workpiece side), so their passes hold a steady full engagement, last 34 s (0.3.0:
      19 s) and their tools live fewer passes. New argument ``acquisition`` (``info["acquired"]``).
      Spaces, observations' layout, rewards and the other ``info`` keys are unchanged.
    * cnc-gym 0.3.0 (CNCMill-v0): the features observation has 28 entries with the default
      channels (0.1.0: 20). Entries 0-19 are unchanged; appended are ``torque.air_mean``,
      ``torque.rev_energy``, ``speed.air_mean``, ``speed.rev_energy``, ``current.air_mean``,
      ``current.rev_energy`` (20-25), ``radial_depth`` (26) and ``path_id`` (27). Read them
      by name, ``env.unwrapped.feature_layout.index("torque.air_mean")``: positions depend
      on ``channels``. Default ``realism="shop"`` (0.1.0 had no such option and ran what is
      now ``"clean"``). The wear presets are recalibrated (a break-in amplitude in the
      three-stage law), so tool lives and wear curves differ from 0.1.0 under either
      realism. VB (``info["vb"]`` and the termination test) is the most worn flute's. The
      observation bounds are the scenario's own (0.1.0: one bound for every scenario), and
      ``reset(options={"scenario": ...})`` switches only to scenarios named in
      ``scenarios=(...)``. New arguments ``realism``, ``channels``, ``scenarios``,
      ``program``, ``stock``; new scenario ``job-shop``. Action, reward, termination at
      VB_limit and truncation at the pass budget are unchanged.
    * cnc-gym 0.1.0 (CNCMill-v0): initial release. 20 features (per torque, speed and
      current: mean, std, rms, peak, tooth_energy; then spindle_speed, feed, depth,
      material_id, cutting_time) or (3, window) signals; action Box(-1, 1, (1,)), the SOH
      estimate; reward -|SOH_est - SOH_true|; terminated at VB_limit, truncated at the
      scenario's pass budget; scenarios steel-slot, aluminium-side, nasa-cast-iron,
      nasa-steel, thesis.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 2}

    def __init__(self, scenario: str = DEFAULT_SCENARIO, obs_mode: str = "features", noise: float = 1.0,
                 randomize: bool = True, record_signals: bool = False, window: int = DEFAULT_WINDOW,
                 pass_budget: int | None = None, wear_scale: float = 1.0, sample_rate: float | None = None,
                 realism=DEFAULT_REALISM, channels=DEFAULT_CHANNELS, scenarios=(),
                 render_mode: str | None = None, program=None, stock=None, acquisition=None) -> None:
        super().__init__()
        if render_mode is not None:
            _check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.record_signals = flag("record_signals", record_signals)
        self._kwargs = dict(noise=noise, randomize=randomize, obs_mode=obs_mode, window=window, pass_budget=pass_budget,
                            wear_scale=wear_scale, sample_rate=sample_rate, realism=realism, channels=channels,
                            program=program, stock=stock, acquisition=acquisition)
        self._core = _Episodes(1, scenario, **self._kwargs)
        self._default_scenario = scenario
        if isinstance(scenarios, str) or not isinstance(scenarios, (tuple, list)):
            raise ValueError(f"scenarios must be a tuple of scenario names, got {scenarios!r}")
        self._scenarios = tuple(dict.fromkeys((scenario, *scenarios)))
        for name in self._scenarios:
            get_scenario(name)  # KeyError listing the valid names
        self._set_spaces()
        self._set_rule(_EstimationRule())
        self._last = None  # the last cut (PassResult, its row, job); None since a reset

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

    def _set_spaces(self) -> None:
        """One space for every scenario the env may run: the union of their bounds."""
        cores = [self._core] + [_Episodes(1, name, **self._kwargs) for name in self._scenarios[1:]]
        lo, hi = union_bounds([observation_bounds(core) for core in cores])
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)

    def _set_rule(self, rule) -> None:
        """The task's rule (actions, rewards, episode ends), the same object the vector env uses."""
        self._rule = rule
        self.action_space = rule.action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"scenario"}
        if unknown:
            raise ValueError(f"options may only contain 'scenario', got {sorted(unknown)}")
        name = options.get("scenario", self._default_scenario)
        if name != self._core.scenario.name:
            get_scenario(name)  # KeyError listing the valid names
            if name not in self._scenarios:
                raise ValueError(f"options['scenario']={name!r} is not one of this env's scenarios {self._scenarios}; "
                                 f"make the env with scenarios=({name!r}, ...) so that its observation space covers it")
            self._core = _Episodes(1, name, **self._kwargs)
        self._rule.start(self._core, [0], [self.np_random])
        self._last = None
        return self._core.observation(None, 0), self._rule.reset_info(self._core, 0)

    def step(self, action):
        if self._core.sim is None:
            raise RuntimeError("call reset() before step()")
        action = self._rule.action(action)
        out = self._rule.step(self._core, [0], [action], [self.np_random], self.record_signals)
        self._last = out.cuts[0]
        if self.render_mode == "human":
            self.render()
        return out.obs[0], float(out.rewards[0]), bool(out.terminated[0]), bool(out.truncated[0]), out.infos[0]

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        if self._core.sim is None:
            raise RuntimeError("call reset() before render()")
        image = self._core.frame(0, self._last)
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

    A shift is ``shift_passes`` passes; each new tool draws its own wear rate. Reward per step
    (:class:`MaintenanceCosts`, each weight a constructor argument): ``part_value`` (+1) for a
    good pass (VB below the limit at its end), ``-tool_cost`` (10) when the tool is replaced,
    ``-scrap_penalty`` (50) for a pass finished beyond the VB limit, ``-breakage_penalty``
    (200) when the tool breaks -- a random failure with per-pass hazard
    ``hazard_base * exp(hazard_growth * (VB / VB_limit - 1))`` (0.2 % at the limit, x e every
    10 % of the limit past it), after which the tool is replaced and the part scrapped. The
    episode ends (truncated) at the end of the shift; it never terminates. Scores of an oracle,
    a fixed interval and never replacing (replayed): benchmarks/results/maintenance.json.

    The observation is the estimation env's, of the pass just cut (before a broken tool is
    replaced); ``info`` adds ``broke``, ``scrap`` and ``tools_used`` (tools of the shift so
    far, the new one included; 1 after ``reset``). ``CNCMillMaintenanceVectorEnv`` runs the
    same rule for N sub-envs.

    Version History
    ---------------
    The id stays ``CNCMillMaintenance-v0``; the history is by package version (CHANGELOG.md).

    * cnc-gym 0.4.0 (unreleased, CNCMillMaintenance-v0): CNCMill-v0's noise stream of 0.4.0
      (a seed gives other episodes than under 0.3.0); everything else unchanged.
    * cnc-gym 0.3.0 (CNCMillMaintenance-v0): the observation is CNCMill-v0's of 0.3.0 (28
      features with the default channels, ``realism="shop"`` by default, the recalibrated
      wear law; see :class:`CNCMillingEnv`), so scores differ from 0.1.0's. The reward
      weights and the breakage hazard are constructor arguments with 0.1.0's values as
      defaults (``env.costs``, a :class:`MaintenanceCosts`); ``pass_outcome`` and the class
      attributes ``hazard_base`` / ``hazard_growth`` moved there. A tool's wear ratio is its
      most worn flute's VB over VB_limit. New native vector env
      ``CNCMillMaintenanceVectorEnv``.
    * cnc-gym 0.1.0 (CNCMillMaintenance-v0): initial release. Discrete(2), 0 = continue,
      1 = replace; a shift of 600 passes, truncated at its end, never terminated; reward +1
      per good pass, -10 per tool, -50 per pass past VB_limit, -200 - 10 on breakage
      (per-pass hazard 0.002 exp(10 (VB / VB_limit - 1))).
    """

    def __init__(self, scenario: str = DEFAULT_SCENARIO, shift_passes: int = 600, *,
                 part_value: float = DEFAULT_COSTS.part_value, tool_cost: float = DEFAULT_COSTS.tool_cost,
                 scrap_penalty: float = DEFAULT_COSTS.scrap_penalty,
                 breakage_penalty: float = DEFAULT_COSTS.breakage_penalty,
                 hazard_base: float = DEFAULT_COSTS.breakage.base, hazard_growth: float = DEFAULT_COSTS.breakage.growth,
                 **kwargs) -> None:
        super().__init__(scenario, **kwargs)
        self.shift_passes = positive_int("shift_passes", shift_passes)
        self.costs = MaintenanceCosts(part_value, tool_cost, scrap_penalty, breakage_penalty,
                                      EdgeHazard(hazard_base, hazard_growth))
        self._set_rule(_ShiftRule(1, self.costs, self.shift_passes))

    part_value = property(lambda self: self.costs.part_value)
    tool_cost = property(lambda self: self.costs.tool_cost)
    scrap_penalty = property(lambda self: self.costs.scrap_penalty)
    breakage_penalty = property(lambda self: self.costs.breakage_penalty)
