"""The maintenance oracle: the replacement plan of least expected long-run cost per good part.

It knows each tool's true wear trajectory (its wear ratio r_t = VB / VB_lim after every
pass t) and the rules of ``CNCMillMaintenance-v0`` (``cnc_gym.envs.MaintenanceCosts``): a pass
finishing at r_t breaks the tool with probability p_t = hazard(r_t) (breakage penalty B plus a
new tool); else it is a good part if r_t < 1 and a worn (scrapped) part -- penalty W -- if
not; a replacement costs the tool C. It does not know the breakage draws.

**One tool's cycle.** Planning to replace tool i after n passes (unless it breaks first),
with survival S_0 = 1, S_t = S_{t-1} (1 - p_t)::

    E[good_i](n) = sum_{t<=n} S_t [r_t < 1]
    E[cost_i](n) = C + B (1 - S_n) + W sum_{t<=n} S_t [r_t >= 1]

(every cycle uses one tool: it ends in a replacement or a breakage, and a breakage's new
tool is the next cycle's).

**The long run.** A shift draws its tools uniformly from the set, independently, so by the
renewal-reward theorem the long-run cost per good part of plans (n_i) is
``rho = sum_i E[cost_i](n_i) / sum_i E[good_i](n_i)``. Its minimum over all plans is found by
Dinkelbach's method (Dinkelbach 1967, *On nonlinear fractional programming*, Management
Science 13(7)): for a lambda, each tool's n_i minimises E[cost_i] - lambda E[good_i] on its
own; lambda <- rho(n); repeated to the fixed point, where no plan has a lower ratio (the
iteration decreases lambda strictly until then, over finitely many plans).

Knowing the trajectory, a fixed replacement pass per tool is optimal among all policies that
cannot foresee the breakage draws: the only randomness is the breakage, which ends the cycle,
so the decision at pass t given survival is the plan's.

**The shift.** The benchmark's ledger is a shift of H passes, not the long run: near its end a
renewal plan still buys a tool for the last few parts. ``shift_plan`` solves the shift itself,
a finite-horizon Markov decision process over (step s, tool i, its passes a) by backward
induction (Puterman 1994, *Markov Decision Processes*, sec. 4.5), with value
V_s(i, a) = min(K_s(i, a), C + mean_j K_s(j, 0)), V_H = 0, where continuing costs

    K_s(i, a) = p (B + C + mean_j V_{s+1}(j, 0)) + (1 - p) (w - lambda g + V_{s+1}(i, a + 1))

(p = hazard(r_i(a + 1)); g = [r < 1] a good part, w = W [r >= 1] a worn one). It minimises
E[cost] - lambda E[good] over the shift -- the first tool's C is the same for every policy --
and lambda is iterated to E[cost] / E[good] of the policy found (Dinkelbach's method again:
the least ratio of expectations over the shift, the cost per good part of a long sequence of
shifts; the benchmark reports the mean of the per-shift ratios, which differs from it by the
shifts' spread in good parts -- a few in 600). ``ShiftOracle`` replaces where the plan says; ``shift_expectations`` evaluates any
replacement table exactly, the same recursion without the minimum.

Past a recorded life's end (the live env ends a life at VB_lim; a replayed tool kept longer)
the wear ratio grows linearly by the last recorded pass's growth, as
``cnc_gym.agents.episodes.ReplayMaintenanceEnv`` extrapolates it.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import positive_int
from cnc_gym.envs import DEFAULT_COSTS, MaintenanceCosts

#: Dinkelbach stops when lambda changes by less than this share (or after MAX_ITERATIONS).
TOLERANCE, MAX_ITERATIONS = 1e-12, 100


def wear_ratios(vb: np.ndarray, vb_limit: float, horizon: int) -> np.ndarray:
    """r_t = VB / VB_lim after passes t = 1..``horizon`` of a recorded life ``vb`` (vb[0]:
    new), extrapolated linearly past its end by its last pass's growth."""
    vb = np.asarray(vb, dtype=float)
    passes = vb.size - 1
    r = vb[1:horizon + 1] / vb_limit
    if horizon > passes:
        growth = max(float(vb[-1] - vb[-2]), 0.0) if passes >= 1 else 0.0
        extra = vb[-1] + growth * np.arange(1, horizon - passes + 1)
        r = np.concatenate([r, extra / vb_limit])
    return r


def cycle_expectations(ratios: np.ndarray, costs: MaintenanceCosts = DEFAULT_COSTS) -> tuple[np.ndarray, np.ndarray]:
    """``(E[cost](n), E[good](n))`` for n = 1..len(ratios) passes planned (module docstring)."""
    r = np.asarray(ratios, dtype=float)
    p = np.asarray(costs.breakage.probability(r), dtype=float)
    survival = np.cumprod(1.0 - p)
    good = np.cumsum(survival * (r < 1.0))
    worn = np.cumsum(survival * (r >= 1.0))
    cost = costs.tool_cost + costs.breakage_penalty * (1.0 - survival) + costs.scrap_penalty * worn
    return cost, good


@dataclass(frozen=True)
class RenewalPlan:
    """The oracle's plan: per tool the passes to cut before replacing (``passes``), the long-
    run cost per good part it achieves in expectation (``cost_per_good_part``, lambda at the
    fixed point) and the Dinkelbach iterations it took."""

    passes: np.ndarray
    cost_per_good_part: float
    iterations: int


def renewal_plan(lives, costs: MaintenanceCosts = DEFAULT_COSTS, horizon: int | None = None) -> RenewalPlan:
    """The plan of least expected long-run cost per good part for tools drawn uniformly from
    ``lives`` (each with ``vb`` and ``vb_limit``: ``ToolLife``); ``horizon``: the most passes
    a plan may keep a tool (default: twice its recorded life, at least 10)."""
    tables = []
    for life in lives:
        h = int(horizon) if horizon is not None else max(2 * (np.asarray(life.vb).size - 1), 10)
        tables.append(cycle_expectations(wear_ratios(life.vb, float(life.vb_limit), h), costs))
    if not tables:
        raise ValueError("renewal_plan needs at least one tool life, got none")
    plan = np.array([int(np.argmax(g > 0)) if np.any(g > 0) else 0 for _, g in tables])  # start: keep to a first good part
    lam = _ratio(tables, plan)
    for iteration in range(1, MAX_ITERATIONS + 1):
        plan = np.array([int(np.argmin(c - lam * g)) for c, g in tables])
        new = _ratio(tables, plan)  # <= lam: the last plan has sum(c - lam g) = 0, this one no more
        done = not new < lam * (1.0 - TOLERANCE)
        lam = new
        if done:
            break
    return RenewalPlan(plan + 1, float(lam), iteration)


def _ratio(tables, plan) -> float:
    cost = sum(float(c[n]) for (c, _), n in zip(tables, plan))
    good = sum(float(g[n]) for (_, g), n in zip(tables, plan))
    return cost / good if good > 0 else float("inf")


class RenewalOracle:
    """The maintenance reference on a replayed shift (``ReplayMaintenanceEnv``): it is told the
    tools (``lives``: the set the shift draws from) and replaces tool ``env.tool_index`` once
    it has cut its planned passes (``renewal_plan``). A reference, not a policy: it reads the
    env's tool identity, which no observation shows."""

    def __init__(self, lives, costs: MaintenanceCosts = DEFAULT_COSTS) -> None:
        self.plan = renewal_plan(lives, costs)

    def decide(self, env) -> int:
        return int(env.pass_index >= self.plan.passes[env.tool_index])


@dataclass(frozen=True)
class ShiftPlan:
    """The shift oracle's plan (module docstring): ``replace[s, i, a]`` whether to replace tool
    i after a passes at step s of the shift; ``cost_per_good_part`` = E[cost] / E[good] over a
    shift (``expected_cost`` includes the first tool; lambda at the fixed point)."""

    replace: np.ndarray
    expected_cost: float
    expected_good: float
    iterations: int

    @property
    def cost_per_good_part(self) -> float:
        return self.expected_cost / self.expected_good if self.expected_good > 0 else float("inf")


def _shift_tables(lives, shift_passes: int, costs: MaintenanceCosts) -> tuple[np.ndarray, ...]:
    """(p, good, worn) of every tool's pass that ends at age a + 1, a = 0..H-1: (N, H) each."""
    if not lives:
        raise ValueError("shift_plan needs at least one tool life, got none")
    r = np.stack([wear_ratios(life.vb, float(life.vb_limit), shift_passes) for life in lives])
    p = np.asarray(costs.breakage.probability(r), dtype=float)
    return p, (r < 1.0).astype(float), (r >= 1.0).astype(float)


def _backward(tables, shift_passes: int, costs: MaintenanceCosts, lam: float, replace: np.ndarray | None = None):
    """Backward induction over the shift (module docstring): (replace table, E[cost], E[good])
    of the policy that minimises E[cost] - lam E[good] -- or of the given ``replace`` table."""
    p, good, worn = tables
    n, h = p.shape
    C, B, W = costs.tool_cost, costs.breakage_penalty, costs.scrap_penalty
    vc, vg = np.zeros((n, h + 1)), np.zeros((n, h + 1))  # V_{s+1} of cost and good, ages 0..H
    out = np.zeros((h, n, h + 1), dtype=bool) if replace is None else replace
    for s in range(h - 1, -1, -1):
        new_c, new_g = vc[:, 0].mean(), vg[:, 0].mean()  # a new tool at step s + 1
        kc = p * (B + C + new_c) + (1.0 - p) * (W * worn + vc[:, 1:])  # continue from age a = 0..H-1
        kg = p * new_g + (1.0 - p) * (good + vg[:, 1:])
        rc, rg = C + kc[:, 0].mean(), kg[:, 0].mean()  # replace: a new tool cuts the pass
        if replace is None:
            out[s, :, :h] = (rc - lam * rg) < (kc - lam * kg)
        swap = out[s, :, :h]
        vc, vg = np.zeros((n, h + 1)), np.zeros((n, h + 1))
        vc[:, :h], vg[:, :h] = np.where(swap, rc, kc), np.where(swap, rg, kg)
    return out, C + vc[:, 0].mean(), vg[:, 0].mean()  # the shift starts with a new tool (C)


def shift_expectations(lives, shift_passes: int, replace: np.ndarray,
                       costs: MaintenanceCosts = DEFAULT_COSTS) -> tuple[float, float]:
    """(E[cost], E[good]) over a shift of ``shift_passes`` passes on tools drawn uniformly from
    ``lives`` under the replacement table ``replace`` ((H, N, H + 1) bools, ``ShiftPlan``):
    exact, the oracle's recursion without the minimum."""
    h, n = positive_int("shift_passes", shift_passes), len(lives)
    replace = np.asarray(replace, dtype=bool)
    if replace.shape != (h, n, h + 1):
        raise ValueError(f"replace must have shape {(h, n, h + 1)} (steps, tools, ages), got {replace.shape}")
    _, cost, good = _backward(_shift_tables(lives, h, costs), h, costs, 0.0, replace)
    return cost, good


def shift_plan(lives, shift_passes: int, costs: MaintenanceCosts = DEFAULT_COSTS) -> ShiftPlan:
    """The replacement policy of least E[cost] / E[good] over one shift of ``shift_passes``
    passes on tools drawn uniformly from ``lives`` (each with ``vb`` and ``vb_limit``)."""
    h = positive_int("shift_passes", shift_passes)
    tables = _shift_tables(lives, h, costs)
    with np.errstate(invalid="ignore"):  # inf where no plan makes a good part (refused below)
        lam = renewal_plan(lives, costs).cost_per_good_part  # a good start; Dinkelbach needs none
    if not np.isfinite(lam):
        raise ValueError("shift_plan: no replacement plan makes a good part on these tools (every pass worn or broken)")
    for iteration in range(1, MAX_ITERATIONS + 1):
        table, cost, good = _backward(tables, h, costs, lam)
        if not good > 0:
            raise ValueError(f"shift_plan: the plan at lambda = {lam!r} makes no good part in {h} passes")
        new = cost / good
        done = abs(new - lam) <= TOLERANCE * abs(lam)
        lam = new
        if done:
            break
    else:
        warnings.warn(f"shift_plan: Dinkelbach's lambda did not settle in {MAX_ITERATIONS} iterations", stacklevel=2)
    return ShiftPlan(table, cost, good, iteration)


class ShiftOracle:
    """The benchmark's maintenance reference on a replayed shift (``ReplayMaintenanceEnv``):
    told the tools (``lives``: the set the shift draws from) and the shift's length, it
    replaces where ``shift_plan`` says, reading the replay's step, tool and pass -- which no
    observation shows: a reference, not a policy."""

    def __init__(self, lives, shift_passes: int, costs: MaintenanceCosts = DEFAULT_COSTS) -> None:
        self.plan = shift_plan(lives, shift_passes, costs)

    def decide(self, env) -> int:
        """Replace (1) or not (0) at the replay's step, tool and pass; ``ValueError`` for a replay
        of another shift length or tool set than the plan's."""
        h, n = self.plan.replace.shape[:2]
        if env.shift_passes != h or len(env.tools) != n:
            raise ValueError(f"the shift oracle was planned for {h}-pass shifts of {n} tools; the replay has "
                             f"shift_passes={env.shift_passes} and {len(env.tools)} tools")
        return int(self.plan.replace[env.shift_step, env.tool_index, env.pass_index])
