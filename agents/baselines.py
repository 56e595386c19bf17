"""Baselines of the SOH benchmark: the open-loop Taylor prior and maintenance policies.

Every estimator has one interface, so a benchmark treats them alike:

* ``reset(context)`` -- a new tool; ``context`` is what the machine's controller knows
  (``EstimatorContext``: the scenario's nominal conditions and wear law -- never the
  episode's randomized truth);
* ``update(observation)`` -- after each pass, with the env's observation only;
* ``estimate()`` -> ``Estimate(soh, soh_std, vb, rul_passes, rul_seconds)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cnc_gym.features import DEFAULT_LAYOUT, conditions_vector
from cnc_gym.realism import Realism, get_realism
from cnc_gym.scenarios import Scenario
from cnc_gym.wear import WearLaw

#: Index of the cumulative engaged cutting time in CNCMill-v0's feature observation.
CUT_TIME_FEATURE = DEFAULT_LAYOUT.index("cutting_time")
#: The features that name a part's program (what the CNC runs): a job is recognised by them.
PROGRAM_FEATURES = tuple(DEFAULT_LAYOUT.index(n) for n in ("spindle_speed", "feed", "depth", "radial_depth", "path_id"))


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

    def __post_init__(self) -> None:
        if not isinstance(self.realism, Realism):
            raise ValueError(f"realism must be a cnc_gym.realism.Realism, got {type(self.realism).__name__}")

    @classmethod
    def from_scenario(cls, scenario: Scenario, realism: Realism | str = "clean") -> "EstimatorContext":
        from cnc_gym.materials import get_tool

        tool = get_tool(scenario.tool)
        return cls(scenario.wear_law(), scenario.spindle_speed * tool.geometry.radius, scenario.feed_per_tooth,
                   scenario.depth, tool.vb_limit, scenario, get_realism(realism))

    @property
    def jobs(self) -> tuple[Scenario, ...]:
        """The scenario's jobs as one-part scenarios (the scenario itself without a job mix)."""
        if self.scenario is None:
            return ()
        return self.scenario.job_scenarios()

    def job_of(self, observation) -> int:
        """The job of the part an observation comes from, recognised by its programmed
        conditions (``PROGRAM_FEATURES``: the program is the controller's own knowledge); 0
        without a job mix. ``ValueError`` when no job of the mix has those conditions."""
        jobs = self.jobs
        if len(jobs) <= 1:
            return 0
        seen = np.asarray(observation, dtype=float)[list(PROGRAM_FEATURES)]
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
        from cnc_gym.materials import get_tool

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

    def reset(self, context: EstimatorContext) -> None:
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
        cut_time = float(obs[CUT_TIME_FEATURE])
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

class FixedIntervalPolicy:
    """Replace the tool every ``interval`` passes (Discrete action 1), else continue (0)."""

    def __init__(self, interval: int) -> None:
        if int(interval) != interval or interval < 1:
            raise ValueError(f"interval must be a positive integer, got {interval!r}")
        self.interval = int(interval)
        self._since = 0

    def reset(self) -> None:
        self._since = 0

    def act(self, estimate: Estimate | None = None) -> int:
        if self._since >= self.interval:
            self._since = 0
            return 1
        self._since += 1
        return 0


class ThresholdPolicy:
    """Replace when an estimator's SOH falls to ``threshold`` (e.g. a margin above 0)."""

    def __init__(self, threshold: float) -> None:
        if not np.isfinite(threshold) or not 0 <= threshold < 1:
            raise ValueError(f"threshold must lie in [0, 1), got {threshold!r}")
        self.threshold = float(threshold)

    def act(self, estimate: Estimate) -> int:
        return int(estimate.soh <= self.threshold)


class OraclePolicy:
    """Perfect knowledge of VB: replace when the next pass would end beyond the VB limit,
    predicting the next pass's wear by the last one's (the maintenance oracle)."""

    def __init__(self, vb_limit: float) -> None:
        self.vb_limit = float(vb_limit)
        self._last = None
        self._growth = 0.0

    def reset(self) -> None:
        self._last, self._growth = None, 0.0

    def act(self, true_vb: float) -> int:
        if self._last is not None:
            self._growth = max(true_vb - self._last, 0.0)
        self._last = true_vb
        if true_vb + self._growth >= self.vb_limit:
            self._last = None
            return 1
        return 0
