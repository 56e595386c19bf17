"""Belief-state observations: the pass features with a filter's belief about the tool next to them.

A real machine controller does not hand a policy raw sensor statistics alone: a state
estimator runs beside it and the policy reads the estimator's belief. ``BeliefFeatures``
is that combination for the RL baselines (``cnc_gym.agents.rl``): after every pass the shipped,
honest ``cnc_gym.agents.ekf.WearEKF`` (nominal knowledge only, ``EstimatorContext``) is updated
with the observation, and its belief is appended to the observation:

| index | entry | unit |
|---|---|---|
| n | the EKF's SOH, 1 - VB_hat / VB_lim | - |
| n + 1 | its standard deviation (the reported one: state and model error) | - |
| n + 2 | its RUL in passes, min(RUL, ``RUL_CAP``) (``RUL_CAP`` when it is infinite or undefined) | passes |

``n`` is the env's feature count (28 by default, ``cnc_gym.machine.features``). The reset observation
(before the first pass) carries the EKF's prior belief after ``reset`` (SOH of a new tool,
its prior spread, the nominal life). The cap keeps the RUL finite for ``VecNormalize``: a
policy only needs to tell "far" from "near", and the benchmark's longest nominal life is well
under it.

``with_belief(tools, realism)`` augments recorded lives (``cnc_gym.agents.episodes.ToolSet``) once, so
that training replays them at no filter cost; ``BeliefEstimator`` and ``BeliefPolicy`` wrap a
trained agent so that it can be run on raw observations (the benchmark's replay, a live env):
they run the filter themselves and feed the agent what it was trained on. The filter only
ever sees the observations: no ``info``, no draws (``tests/test_rl_training.py``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cnc_gym.agents.baselines import Estimate, EstimatorContext
from cnc_gym.agents.episodes import ToolLife, ToolSet
from cnc_gym.agents.ekf import WearEKF
from cnc_gym.machine.features import DEFAULT_LAYOUT, PROGRAMMED
from cnc_gym.effects.realism import get_realism
from cnc_gym.shop.scenarios import get_scenario

#: Names and units of the appended entries (``BELIEF_UNITS``), in order.
BELIEF_FEATURES = ("ekf_soh", "ekf_soh_std", "ekf_rul_passes")
BELIEF_UNITS = ("-", "-", "passes")
N_BELIEF = len(BELIEF_FEATURES)
#: RUL entry's cap [passes] (also its value where the EKF's RUL is infinite or undefined).
RUL_CAP = 1000.0


#: The filters a belief runs (``belief_filter``): ``"chip"`` -- ``WearEKF()``, which follows chips
#: and reports the predictive RUL; ``"clock"`` -- the chip-blind filter with the clock RUL, the
#: belief of the agents trained before issue 27. A trained agent names its own
#: (``cnc_gym.benchmarks.rl_models.RunSpec.belief``).
FILTER_KINDS = ("chip", "clock")


def belief_filter(kind: str = "chip") -> WearEKF:
    """A fresh filter of belief ``kind`` (``FILTER_KINDS``; torque only, nominal knowledge)."""
    if kind == "chip":
        return WearEKF()
    if kind == "clock":
        return WearEKF(chip_monitor=False, rul="clock", feed_currents=False)
    raise ValueError(f"belief filter kind must be one of {list(FILTER_KINDS)}, got {kind!r}")


def belief_vector(estimate: Estimate) -> np.ndarray:
    """The appended entries of one ``Estimate`` (module docstring), float32."""
    rul = float(estimate.rul_passes)
    rul = RUL_CAP if not np.isfinite(rul) else min(max(rul, 0.0), RUL_CAP)
    soh, std = float(estimate.soh), float(estimate.soh_std)
    if not (np.isfinite(soh) and np.isfinite(std)):
        raise ValueError(f"the filter's belief must be finite, got soh={soh!r}, soh_std={std!r}")
    return np.array([soh, std, rul], dtype=np.float32)


class BeliefFeatures:
    """The running filter of one tool: ``reset(context)`` -> the belief before the first pass;
    ``__call__(observation)`` updates the filter and returns the augmented observation (with
    ``keep_features=False`` the belief entries alone: an observation that does not depend on
    the material's magnitudes)."""

    def __init__(self, make_filter=belief_filter, keep_features: bool = True) -> None:
        self.make_filter = make_filter
        self.filter = make_filter()
        self.keep_features = bool(keep_features)
        self._last: np.ndarray | None = None

    def reset(self, context: EstimatorContext, first_observation=None) -> np.ndarray | None:
        """A new tool; the augmented ``first_observation`` (its reset observation), if given."""
        self.filter.reset(context)
        self._last = None
        # the agents were trained on the default layout's features: read them by name
        self._columns = (None if not self.keep_features or context.layout == DEFAULT_LAYOUT
                         else context.require(DEFAULT_LAYOUT.names, "BeliefFeatures"))
        return None if first_observation is None else self._augment(first_observation)

    def __call__(self, observation) -> np.ndarray:
        """Update with the observation after a pass. An observation identical to the last one
        (no pass was cut: a replayed tool kept past its recorded end repeats its last row) does
        not update the filter again, as the recorded lives' belief columns do not."""
        obs = np.asarray(observation, dtype=np.float32)
        if self._last is None or not np.array_equal(obs, self._last):
            self.filter.update(obs)
        self._last = obs.copy()
        return self._augment(obs)

    def _augment(self, observation) -> np.ndarray:
        belief = belief_vector(self.filter.estimate())
        if not self.keep_features:
            return belief
        obs = np.asarray(observation, dtype=np.float32)
        return np.concatenate([obs if self._columns is None else obs[self._columns], belief])


def reset_observation(first_pass, context: EstimatorContext) -> np.ndarray:
    """The env's reset observation of a tool, from its first pass's: the part's programmed
    conditions (``features.PROGRAMMED``, read by name) and zeros elsewhere -- what the
    recorded lives' row 0 holds."""
    obs = np.asarray(first_pass, dtype=np.float32)
    out = np.zeros_like(obs)
    k = context.require(PROGRAMMED, "reset_observation")
    out[k] = obs[k]
    return out


def context_for(scenario: str, realism) -> EstimatorContext:
    """The nominal knowledge of ``scenario`` under ``realism`` (its published spreads)."""
    return EstimatorContext.from_scenario(get_scenario(scenario), get_realism(realism))


def augment_life(life: ToolLife, context: EstimatorContext, make_filter=belief_filter) -> ToolLife:
    """``life`` with the filter's belief appended to every observation (row 0: the prior's)."""
    belief = BeliefFeatures(make_filter)
    rows = [belief.reset(context, life.observations[0])]
    rows += [belief(obs) for obs in life.observations[1:]]
    return replace(life, observations=np.stack(rows).astype(np.float32))


def with_belief(tools: ToolSet, realism="shop", make_filter=belief_filter) -> ToolSet:
    """Every life of ``tools`` augmented (``augment_life``), each with its scenario's context."""
    contexts: dict[str, EstimatorContext] = {}
    out = []
    for life in tools:
        if life.scenario not in contexts:
            contexts[life.scenario] = context_for(life.scenario, realism)
        out.append(augment_life(life, contexts[life.scenario], make_filter))
    return ToolSet(out)


def _keeps_features(agent) -> bool:
    """Whether ``agent`` was trained on features + belief (else on the belief alone)."""
    return agent.n_features != N_BELIEF


class BeliefEstimator:
    """A belief-trained estimation agent (``cnc_gym.agents.rl.RLAgent``) as an SOH estimator on raw
    observations: it runs the filter and passes the agent the augmented observation (or the
    belief alone, for an agent trained on it). Its ``estimate`` is the agent's (SOH, VB, RUL
    from its SOH trend against the cut time; ``soh_std`` nan); a belief-only agent, which does
    not see the cut time, reports the filter's RUL."""

    wants_first_observation = True

    def __init__(self, agent, make_filter=belief_filter) -> None:
        self.agent = agent
        self.belief = BeliefFeatures(make_filter, _keeps_features(agent))

    def reset(self, context: EstimatorContext, first_observation=None) -> None:
        self._context = context
        self._pending = first_observation is None  # started at the first pass (``reset_observation``)
        if not self._pending:
            self._start(context, first_observation)

    def _start(self, context: EstimatorContext, first_observation) -> None:
        first = self.belief.reset(context, first_observation)
        self.agent.reset(replace(context, layout=DEFAULT_LAYOUT), first_observation=first)  # the augmented layout

    def update(self, observation) -> None:
        if self._pending:
            self._start(self._context, reset_observation(observation, self._context))
            self._pending = False
        self.agent.update(self.belief(observation))

    def estimate(self) -> Estimate:
        if self._pending:  # no pass seen yet, nor the reset observation
            return Estimate(float("nan"), float("nan"), float("nan"), float("nan"), float("nan"))
        e = self.agent.estimate()
        if self.belief.keep_features:
            return e
        f = self.belief.filter.estimate()
        return Estimate(e.soh, e.soh_std, e.vb, f.rul_passes, f.rul_seconds)


class BeliefPolicy:
    """A belief-trained maintenance agent on raw observations (``start_history`` / ``act`` /
    ``act_first`` as ``RLAgent``'s), fed what the recorded lives' belief columns hold: the
    agent's history of augmented observations, a fresh filter for every tool. ``context`` is
    the nominal knowledge of the scenario it runs on.

    The maintenance envs never show a new tool's reset observation after the shift's first:
    after a replacement, or after a pass on which the tool broke (``act(observation,
    broke=True)``: that pass's observation is the broken tool's), the next observation is the
    new tool's first pass: the filter restarts, then takes it."""

    benchmark_kind = "policy"

    def __init__(self, agent, context: EstimatorContext | None = None, make_filter=belief_filter) -> None:
        self.agent = agent
        self.context = context
        self.belief = BeliefFeatures(make_filter, _keeps_features(agent))
        self._started = False

    def reset(self, context: EstimatorContext) -> None:
        """A new shift (``cnc_gym.agents.protocols.MaintenancePolicy``) on ``context``'s scenario."""
        self.context = context
        self._started = False
        self._fresh = False

    def start_history(self, first_observation) -> None:
        """The shift's first tool and its reset observation."""
        if self.context is None:
            raise RuntimeError("call reset(context) before the shift's first observation")
        self._started, self._fresh = True, False
        self.agent.start_history(self.belief.reset(self.context, first_observation))

    def act_first(self):
        return self.agent.act_first()

    def act(self, observation, broke: bool = False) -> int:
        """The action after ``observation`` (class docstring): the shift's first observation
        starts the history; a new tool's first pass -- after this policy's replacement or the
        pass after a breakage -- restarts the filter; the broken pass itself is the broken
        tool's (its filter takes it, as in the recorded lives)."""
        if not self._started:
            self.start_history(observation)
            return int(self.act_first())
        if self._fresh:
            self.belief.reset(self.context)
        action = int(self.agent.act(self.belief(observation)))
        self._fresh = bool(broke) or action == 1
        return action
