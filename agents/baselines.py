"""Baselines of the SOH benchmark: the open-loop Taylor prior and the simple maintenance
policies, and what every method is given (``EstimatorContext``).

Every estimator implements ``cnc_gym.agents.protocols.Estimator``, every maintenance policy
``cnc_gym.agents.protocols.MaintenancePolicy`` (one signature each):

* ``reset(context, first_observation=None)`` -- a new tool; ``context`` is what the machine's
  controller knows (``EstimatorContext``: the scenario's nominal conditions and wear law and
  the observation's ``FeatureLayout`` -- never the episode's randomized truth);
* ``update(observation)`` -- after each pass, with the env's observation only;
* ``estimate()`` -> ``Estimate(soh, soh_std, vb, rul_passes, rul_seconds)``.

Features are read by name from ``context.layout`` (``EstimatorContext.require`` refuses a
layout that lacks one a method needs, naming it), so a method works with every channel set
the env offers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cnc_gym.machine.features import DEFAULT_LAYOUT, FeatureLayout, conditions_vector
from cnc_gym.effects.realism import Realism, get_realism
from cnc_gym.shop.scenarios import Scenario
from cnc_gym.process.wear import WearLaw

Z_90 = 1.6449  # the standard normal's 95 % quantile: a two-sided 90 % interval is +-Z_90 sigma

#: The cumulative engaged cutting time [s] (a feature of every layout).
CUT_TIME = "cutting_time"
#: The features that name a part's program (what the CNC runs): a job is recognised by them.
PROGRAM = ("spindle_speed", "feed", "depth", "radial_depth", "path_id")
#: Their positions in the *default* layout (kept for code that builds default observations;
#: methods read ``context.layout`` by name).
CUT_TIME_FEATURE = DEFAULT_LAYOUT.index(CUT_TIME)
PROGRAM_FEATURES = tuple(DEFAULT_LAYOUT.index(n) for n in PROGRAM)


@dataclass(frozen=True)
class EstimatorContext:
    """Nominal knowledge of the controller, and nothing else.

    The catalogue and the plan: the nominal wear law, the scenario's conditions, the VB limit,
    the nominal scenario (tool, material grade, machine, the job mix and each job's program)
    and the *published spreads* of the shop floor (``realism``: the distributions the
    nuisances are drawn from -- never a tool's, a part's or a sensor chain's draws). An
    estimator is given this and the observations; nothing of ``info`` or of an episode's
    parameters reaches it (``tests/test_soh_benchmark.py`` proves it).
    """

    wear_law: WearLaw
    cutting_speed: float  # m/s
    feed_per_tooth: float  # m
    depth_of_cut: float  # m
    vb_limit: float  # m
    scenario: Scenario | None = None  # the nominal scenario (program, tool, material, machine)
    realism: Realism = Realism.off()  # the published spreads of the nuisances
    layout: FeatureLayout = DEFAULT_LAYOUT  # the observation's features, by name

    def __post_init__(self) -> None:
        if not isinstance(self.realism, Realism):
            raise ValueError(f"realism must be a cnc_gym.effects.realism.Realism, got {type(self.realism).__name__}")
        if not isinstance(self.layout, FeatureLayout):
            raise ValueError(f"layout must be a cnc_gym.machine.features.FeatureLayout, got {type(self.layout).__name__}")

    @classmethod
    def from_scenario(cls, scenario: Scenario, realism: Realism | str = "clean",
                      layout: FeatureLayout = DEFAULT_LAYOUT) -> "EstimatorContext":
        from cnc_gym.process.materials import get_tool

        tool = get_tool(scenario.tool)
        return cls(scenario.wear_law(), scenario.spindle_speed * tool.geometry.radius, scenario.feed_per_tooth,
                   scenario.depth, tool.vb_limit, scenario, get_realism(realism), layout)

    @classmethod
    def from_env(cls, env) -> "EstimatorContext":
        """The nominal knowledge of a ``CNCMill-v0`` / ``CNCMillMaintenance-v0`` (or its vector
        env): its scenario, its realism's published spreads and its observation's layout."""
        core = env.unwrapped
        scenario, realism = core.nominal
        return cls.from_scenario(scenario, realism, core.feature_layout)

    def require(self, names, who: str) -> np.ndarray:
        """Positions of features ``names`` in ``layout``; a ``ValueError`` naming every
        missing one (and ``who`` needs them) when the layout lacks any."""
        missing = [n for n in names if n not in self.layout.names]
        if missing:
            raise ValueError(f"{who} needs the features {missing}, which this observation's layout (channels "
                             f"{list(self.layout.channels)}) does not have")
        return np.array([self.layout.index(n) for n in names], dtype=int)

    @property
    def jobs(self) -> tuple[Scenario, ...]:
        """The scenario's jobs as one-part scenarios (the scenario itself without a job mix)."""
        if self.scenario is None:
            return ()
        return self.scenario.job_scenarios()

    def job_of(self, observation) -> int:
        """The job of the part an observation comes from, recognised by its programmed
        conditions (``PROGRAM``, read by name: the program is the controller's own
        knowledge); 0 without a job mix. ``ValueError`` when no job of the mix has those
        conditions."""
        jobs = self.jobs
        if len(jobs) <= 1:
            return 0
        seen = np.asarray(observation, dtype=float)[self.require(PROGRAM, "EstimatorContext.job_of")]
        known = _program_table(self.scenario)
        scale = np.maximum(np.abs(known).max(axis=0), 1e-12)
        distance = np.abs((known - seen) / scale).max(axis=1)
        k = int(np.argmin(distance))
        if distance[k] > 1e-3:
            raise ValueError(f"observation's programmed conditions {seen.tolist()} match no job of "
                             f"scenario {self.scenario.name!r}")
        return k

    def clock_rates(self) -> np.ndarray:
        """Nominal wear-clock rate R_j [m/s] of each job at its programmed conditions (eq. 3)."""
        from cnc_gym.process.materials import get_tool

        if self.scenario is None:
            return np.array([float(self.wear_law.clock_rate(self.cutting_speed, self.feed_per_tooth, self.depth_of_cut))])
        radius = get_tool(self.scenario.tool).geometry.radius
        return np.array([float(self.wear_law.clock_rate(j.spindle_speed * radius, j.feed_per_tooth, j.depth))
                         for j in self.jobs])


@lru_cache(maxsize=32)
def _program_table(scenario: Scenario) -> np.ndarray:
    """(jobs, PROGRAM_FEATURES) programmed conditions of a scenario's jobs (cached, read-only)."""
    table = np.array([conditions_vector(j.part(), 0.0)[0, list(PROGRAM_FEATURES)] for j in scenario.job_scenarios()])
    table.setflags(write=False)
    return table


@dataclass(frozen=True)
class Estimate:
    """SOH estimate with its standard deviation, VB [m] and RUL in passes and seconds."""

    soh: float
    soh_std: float
    vb: float
    rul_passes: float
    rul_seconds: float


class TaylorPrior:
    """Open-loop prior: the nominal wear law integrated over the observed engaged cutting time.

    No sensor is used. Each pass advances the wear clock by R_j dt (eq. 3), R_j the nominal
    law's clock rate at the conditions of the part's job (``EstimatorContext.job_of``: a job
    mix changes them part to part), dt the pass's engaged time; VB = Phi(clock). At one
    job's constant conditions this is law.vb(t). Its spread comes from the tool-to-tool
    wear-rate spread (``rate_spread``, +-30 % uniform by default -> std 0.3/sqrt(3) of the
    rate): the SOH standard deviation is propagated by evaluating the law at the rate
    quantiles (1 +- std). RUL: the clock left to VB_lim at the last part's rate.
    """

    def __init__(self, rate_spread: float = 0.3) -> None:
        if not np.isfinite(rate_spread) or not 0 <= rate_spread < 1:
            raise ValueError(f"rate_spread must lie in [0, 1), got {rate_spread!r}")
        self.rate_std = rate_spread / np.sqrt(3.0)
        self.context: EstimatorContext | None = None

    def reset(self, context: EstimatorContext, first_observation=None) -> None:
        self._cut = int(context.require((CUT_TIME,) + (PROGRAM if len(context.jobs) > 1 else ()), "TaylorPrior")[0])
        self.context = context
        self._rates = context.clock_rates()
        self._rate = float(self._rates[0])
        self._clock = 0.0
        self._time = 0.0
        self._pass_time = 0.0

    def update(self, observation) -> None:
        if self.context is None:
            raise RuntimeError("call reset(context) before update()")
        obs = np.asarray(observation)
        if obs.shape != (self.context.layout.size,):
            raise ValueError(f"observation must have the context layout's {self.context.layout.size} features, "
                             f"got shape {obs.shape}")
        cut_time = float(obs[self._cut])
        dt = max(cut_time - self._time, 0.0)
        self._pass_time = max(dt, self._pass_time)
        self._time = cut_time
        self._rate = float(self._rates[self.context.job_of(obs)])
        self._clock += self._rate * dt  # eq. 3

    @property
    def clock(self) -> float:
        """The nominal wear clock [m] the observed parts have advanced (eq. 3)."""
        return self._clock

    def estimate(self) -> Estimate:
        c = self.context
        if c is None:
            raise RuntimeError("call reset(context) before estimate()")
        law = c.wear_law
        vb = float(law.vb_at_clock(self._clock))
        soh = 1.0 - vb / c.vb_limit
        spread = [1.0 - float(law.vb_at_clock(self._clock * (1.0 + s * self.rate_std))) / c.vb_limit for s in (-1.0, 1.0)]
        rul_seconds = max((law.clock_to_limit - self._clock) / self._rate, 0.0)
        rul_passes = rul_seconds / self._pass_time if self._pass_time > 0 else float("inf")
        return Estimate(soh, abs(spread[0] - spread[1]) / 2.0, vb, rul_passes, rul_seconds)


# --------------------------------------------------------------------------- maintenance policies
# cnc_gym.agents.protocols.MaintenancePolicy: reset(context) at a shift's start; act(observation,
# broke) -> 0 (continue) / 1 (replace) after every observation, the shift's first (the first
# tool's reset observation) included; broke: the tool broke on the pass the observation shows
# (the spindle already holds a fresh tool, whose first pass is the next observation).

def threshold_rule(soh: float, previous_soh: float | None, soh_std: float, threshold: float) -> int:
    """Replace when the lower end of the 90 % interval of the SOH after the next pass -- the
    SOH less the last pass's drop (the next pass wears like the last), less 1.645 SOH std
    where there is one -- is at or below ``threshold``."""
    drop = max(previous_soh - soh, 0.0) if previous_soh is not None else 0.0
    spread = Z_90 * soh_std if np.isfinite(soh_std) else 0.0
    return int(soh - drop - spread <= threshold)


class FixedIntervalPolicy:
    """Replace the tool once it has cut ``interval`` passes."""

    def __init__(self, interval: int) -> None:
        if isinstance(interval, bool) or int(interval) != interval or interval < 1:
            raise ValueError(f"interval must be a positive integer, got {interval!r}")
        self.interval = int(interval)
        self._passes: int | None = None

    def reset(self, context: EstimatorContext | None = None) -> None:
        self._passes, self._last = None, 0

    def act(self, observation, broke: bool) -> int:
        if self._passes is None:
            self._passes = 0  # the shift's first observation: a new tool's reset observation
        elif broke:
            self._passes = 0  # the broken tool's pass: a fresh tool waits in the spindle
        else:
            self._passes = 1 if self._last == 1 else self._passes + 1
        self._last = int(self._passes >= self.interval)
        return self._last


class ThresholdPolicy:
    """An estimator (``Estimator``) with a replacement threshold on its SOH (``threshold_rule``):
    a fresh estimator state for every tool, updated with every pass's observation (a repeated
    observation -- a replayed tool kept past its recorded end -- is not taken twice)."""

    def __init__(self, estimator, threshold: float) -> None:
        if not np.isfinite(threshold) or not 0 <= threshold < 1:
            raise ValueError(f"threshold must lie in [0, 1), got {threshold!r}")
        self.estimator = estimator
        self.threshold = float(threshold)
        self.context: EstimatorContext | None = None

    def reset(self, context: EstimatorContext) -> None:
        self.context = context
        self._last = None
        self._fresh = False  # a new tool is in the spindle and has not been observed yet
        self._state = None  # (SOH, the SOH before it, SOH std) of the current tool's last update

    def act(self, observation, broke: bool) -> int:
        if self.context is None:
            raise RuntimeError("call reset(context) before act()")
        obs = np.asarray(observation)
        if self._last is None:  # the shift's first tool, its reset observation
            self.estimator.reset(self.context, first_observation=obs)
            self._last = obs.copy()
            return 0
        if broke:  # the broken tool's last pass; the next observation is a fresh tool's first
            self._fresh, self._last = True, obs.copy()
            return 0
        if self._fresh:
            self.estimator.reset(self.context)
            self._state, self._fresh = None, False
        elif self._state is not None and np.array_equal(obs, self._last):
            return self._decide(*self._state)
        self._last = obs.copy()
        self.estimator.update(obs)
        e = self.estimator.estimate()
        self._state = (e.soh, None if self._state is None else self._state[0], e.soh_std)
        return self._decide(*self._state)

    def _decide(self, soh, previous, std) -> int:
        action = threshold_rule(soh, previous, std, self.threshold)
        self._fresh = self._fresh or action == 1
        return action
