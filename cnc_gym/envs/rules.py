"""The two tasks' rules, each one object that the single and the vector env run: the estimation
reward (``_EstimationRule``) and the maintenance shift with its costs (``_ShiftRule``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from cnc_gym._util.validation import finite_scalar
from cnc_gym.effects.realism import EdgeHazard
from cnc_gym.envs.core import _Episodes


def estimation_reward(soh_estimate: float, soh_true: float) -> float:
    """CNCMill-v0's reward: -|SOH_est - clip(SOH_true, 0, 1)|, in [-1, 0]."""
    return -abs(float(soh_estimate) - float(np.clip(soh_true, 0.0, 1.0)))


def soh_from_action(action) -> float:
    """CNCMill-v0's action as an SOH estimate, (clip(a, -1, 1) + 1) / 2; ``ValueError`` unless
    ``action`` is one finite number."""
    a = np.asarray(action, dtype=float).reshape(-1)
    if a.size != 1 or not np.isfinite(a[0]):
        raise ValueError(f"action must be one finite number in [-1, 1], got {action!r}")
    return float((np.clip(a[0], -1.0, 1.0) + 1.0) / 2.0)


@dataclass(frozen=True, eq=False)
class _Outcome:
    """One step of machines ``rows`` of a core, in the order of ``rows``: observations,
    rewards, ends and infos, and the cuts ({machine: (PassResult, its row there, job)})."""

    obs: np.ndarray
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    infos: list
    cuts: dict


class _EstimationRule:
    """CNCMill-v0's rule on any machines of a core (the single env: machine 0; the vector
    env: its sub-envs): the action is an SOH estimate (:func:`soh_from_action`), the reward
    :func:`estimation_reward`; an episode terminates when the tool reaches its VB limit and
    is truncated at the scenario's pass budget. The single and the vector env call the same
    methods."""

    action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    action = staticmethod(soh_from_action)  # the checked action of one machine

    def start(self, core: _Episodes, rows, rngs) -> None:
        """A new episode (a new tool) on machines ``rows``."""
        core.reset_rows(rows, rngs)

    def reset_info(self, core: _Episodes, row: int) -> dict:
        """The reset info of machine ``row``."""
        return core.info(None, row, False)

    def step(self, core: _Episodes, rows, actions, rngs, record_signals: bool) -> _Outcome:
        """One pass of machines ``rows`` under checked ``actions`` (one per row)."""
        cuts = core.advance(rngs, rows)
        obs = core.observations(cuts, rows)
        rewards, terminated, truncated = np.zeros(len(rows)), np.zeros(len(rows), bool), np.zeros(len(rows), bool)
        infos = []
        for i, k in enumerate(rows):
            info = core.info(cuts[k], k, record_signals)
            rewards[i] = estimation_reward(actions[i], info["soh"])
            terminated[i] = core.ended(k)
            truncated[i] = not terminated[i] and core.steps[k] >= core.scenario.pass_budget
            infos.append(info)
        return _Outcome(obs, rewards, terminated, truncated, infos, cuts)


@dataclass(frozen=True)
class MaintenanceCosts:
    """The maintenance env's reward rule: ``part_value`` for a good pass (VB below the limit
    at its end), ``-tool_cost`` per replacement, ``-scrap_penalty`` for a pass finished
    beyond the VB limit, ``-breakage_penalty`` (plus a new tool's cost) when the tool breaks
    -- a random failure with the per-pass ``breakage`` hazard (``effects.EdgeHazard``, the
    model of the simulator's chipping: 0.2 % at the limit, x e every 10 % of it past it)."""

    part_value: float = 1.0
    tool_cost: float = 10.0
    scrap_penalty: float = 50.0
    breakage_penalty: float = 200.0
    breakage: EdgeHazard = EdgeHazard(0.002, 10.0)

    def __post_init__(self) -> None:
        for name in ("part_value", "tool_cost", "scrap_penalty", "breakage_penalty"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))
        if not isinstance(self.breakage, EdgeHazard):
            raise ValueError(f"breakage must be an EdgeHazard, got {self.breakage!r}")

    def pass_outcome(self, wear_ratio: float, rng: np.random.Generator) -> tuple[float, bool]:
        """Reward of a finished pass (without the replacement cost of the action) and whether
        the tool broke, for wear ``VB / VB_limit`` at the pass's end; one uniform draw."""
        broke = bool(rng.uniform() < float(self.breakage.probability(wear_ratio)))
        if broke:
            return -(self.breakage_penalty + self.tool_cost), True
        if wear_ratio >= 1.0:
            return -self.scrap_penalty, False
        return self.part_value, False

    def settle(self, replaced: bool, wear_ratio: float, rng: np.random.Generator) -> tuple[float, bool, bool]:
        """One step of the shift rule, the same for the live and the replayed env: (reward,
        broke, scrap) of a pass finished at ``wear_ratio``, less the tool's cost if the step
        began with a replacement (``pass_outcome``: one uniform draw)."""
        pass_reward, broke = self.pass_outcome(wear_ratio, rng)
        reward = pass_reward - (self.tool_cost if replaced else 0.0)
        return reward, broke, bool(wear_ratio >= 1.0 or broke)

    def shift_cost(self, tools_used: int, worn: int, breaks: int) -> float:
        """What a shift spent (part values): every tool it used, each pass finished beyond
        the VB limit (``worn``, not broken) and each breakage -- the numerator of the cost
        per good part."""
        return tools_used * self.tool_cost + worn * self.scrap_penalty + breaks * self.breakage_penalty


DEFAULT_COSTS = MaintenanceCosts()


class _ShiftRule:
    """CNCMillMaintenance-v0's rule (see :class:`CNCMillMaintenanceEnv`) on any machines of a
    core: per machine the tools used in the shift (``tools``) and the shift's passes so far
    (``passes``); rewards from :meth:`MaintenanceCosts.settle`. The single and the
    vector env call the same methods."""

    action_space = spaces.Discrete(2)

    def __init__(self, n: int, costs: MaintenanceCosts, shift_passes: int) -> None:
        self.costs, self.shift_passes = costs, shift_passes
        self.tools = np.zeros(n, dtype=int)
        self.passes = np.zeros(n, dtype=int)

    @staticmethod
    def action(action) -> int:
        """The checked action of one machine: 0 (continue) or 1 (replace)."""
        flat = np.asarray(action).reshape(-1)
        if flat.size != 1 or flat[0] not in (0, 1):
            raise ValueError(f"action must be 0 (continue) or 1 (replace), got {action!r}")
        return int(flat[0])

    def start(self, core: _Episodes, rows, rngs) -> None:
        """A new shift (and a new tool) on machines ``rows``."""
        core.reset_rows(rows, rngs)
        self.tools[rows] = 1
        self.passes[rows] = 0

    def reset_info(self, core: _Episodes, row: int) -> dict:
        """The reset info of machine ``row``: the estimation env's, and ``tools_used``."""
        return {**core.info(None, row, False), "tools_used": int(self.tools[row])}

    def _new_tools(self, core: _Episodes, rows, rngs) -> None:
        core.reset_rows(rows, rngs)
        self.tools[rows] += 1

    def step(self, core: _Episodes, rows, actions, rngs, record_signals: bool) -> _Outcome:
        """Replacements, one pass of machines ``rows`` under checked ``actions`` (one per row),
        each pass's outcome and the replacement of the tools that broke."""
        rows = list(rows)
        replaced = [k for k, a in zip(rows, actions) if a == 1]
        if replaced:
            self._new_tools(core, replaced, rngs)
        cuts = core.advance(rngs, rows)
        obs = core.observations(cuts, rows)  # the passes that were cut, before a broken tool is replaced
        vb, limit = core.sim.vb_max, core.sim.vb_limit
        rewards, infos, broken = np.zeros(len(rows)), [], []
        for i, k in enumerate(rows):
            ratio = float(vb[k]) / float(limit[k])
            rewards[i], broke, scrap = self.costs.settle(actions[i] == 1, ratio, rngs[k])
            info = core.info(cuts[k], k, record_signals)
            info.update(broke=broke, scrap=scrap, tools_used=int(self.tools[k]))
            infos.append(info)
            if broke:
                broken.append(i)
        if broken:
            self._new_tools(core, [rows[i] for i in broken], rngs)
            for i in broken:
                infos[i]["tools_used"] = int(self.tools[rows[i]])
        self.passes[rows] += 1
        truncated = self.passes[rows] >= self.shift_passes
        return _Outcome(obs, rewards, np.zeros(len(rows), bool), truncated, infos, cuts)
