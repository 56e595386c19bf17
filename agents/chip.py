"""Chip detection from the torque's once-per-revolution energy (issue 27).

A chip adds U(``jump_range``) of flank wear to one flute (``cnc_gym.effects.chipping``): the
tool's VB (the largest flute's) jumps by 20-60 µm while the mean torque, which sums the flutes,
sees a share of it. What a chip changes is the *balance* of the flutes: the flutes cut unequal
forces, and the torque gains energy at the spindle frequency (1 x rev) against the tooth-
passing line. The monitor watches the log amplitude ratio

    l = 1/2 ln(E_rev / E_tooth)

(``torque.rev_energy``, ``torque.tooth_energy``: squared DFT amplitudes of the in-cut torque,
``cnc_gym.machine.features``; the ratio is free of the cut's scale -- depth, material). Runout puts
energy at 1 x rev too, so l has a level of its own per tool and per job: the monitor learns
it over the last ``window`` passes of the job, standardises each new pass against it and runs
a two-sided CUSUM (Page 1954, *Continuous inspection schemes*, Biometrika 41; Montgomery,
*Introduction to Statistical Quality Control*, 7th ed., sec. 9.1) on the score: two-sided
because a chip on the flute that runout already loads raises the imbalance, and on the other
flute it can lower it. A chip is declared when S+ or S- passes ``h``; the passes since the
CUSUM last stood at 0 (the change-point estimate of the CUSUM, Page 1954) leave the level,
and every job's level then restarts from the passes after it (the tool is another tool now),
keeping the spread of the passes before the change.

While a job's window is short the score is the Student-t normal score
z = Phi^-1(T_{n-1}((l - mean) / (s sqrt(1 + 1/n)))) (the prediction interval of one new value
of a normal sample of n, mean and s unknown), so a few passes of level do not read as
certainty; after a restart s is pooled with the spread before it. s is floored at
``SPREAD_FLOOR``: without runout l sits 5-10x steadier from pass to pass (0.02-0.04 against
0.2-0.3 on shop tools) and climbs ~0.15 per 100 passes as the tool wears, so the window's mean,
15 passes behind, reads the climb as a shift of one spread and more (8 false chips in a
steel-slot life with the spindle's warm-up as its only nuisance, sec. 9.4 of docs/model.md);
a chip moves l by far more than the floor.

Nominal knowledge only: the features of the observation, the job (programmed conditions: what
the controller knows of the program it runs) and the published chip sizes (``jump_prior``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from cnc_gym._util.validation import finite_scalar, positive_int
from cnc_gym.effects.chipping import Chipping

#: The features the monitor reads (by name; a layout without them is refused).
REQUIRED = ("torque.rev_energy", "torque.tooth_energy")
#: The programmed conditions that name a job (those the layout has).
JOB_FEATURES = ("path_id", "spindle_speed", "feed", "depth", "radial_depth", "material_id")
#: |z| is clipped here (a pass far outside the level adds at most this to the CUSUM).
Z_CLIP = 8.0
#: Least spread of l the score is taken against (an amplitude ratio's 5 %; module docstring).
SPREAD_FLOOR = 0.05


@dataclass(frozen=True)
class ChipMonitorParams:
    """CUSUM reference ``k`` and decision interval ``h`` (in standard scores), the job level's
    ``window`` (passes) and the passes of a (re)started level before it scores (``warmup``);
    ``jump_range`` [m]: the published chip sizes (the prior of a declared chip's VB jump).
    k = 1 targets shifts of ~2 standard deviations; h = 6 then gives an in-control average
    run length far beyond a tool life (tested on Gaussian levels in ``tests/test_chip.py``)."""

    k: float = 1.0
    h: float = 6.0
    window: int = 30
    warmup: int = 6
    jump_range: tuple = Chipping().jump_range

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", finite_scalar("k", self.k, nonnegative=True))
        object.__setattr__(self, "h", finite_scalar("h", self.h, positive=True))
        object.__setattr__(self, "window", positive_int("window", self.window))
        object.__setattr__(self, "warmup", positive_int("warmup", self.warmup))
        if self.warmup < 3 or self.warmup > self.window:
            raise ValueError(f"warmup must be in [3, window={self.window}], got {self.warmup}")
        lo, hi = (float(v) for v in self.jump_range)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo <= hi):
            raise ValueError(f"jump_range must be 0 <= low <= high [m], got {self.jump_range!r}")


@dataclass(frozen=True)
class ChipAlarm:
    """A declared chip: the tool's pass (1 = its first), the CUSUM side (+1 the imbalance rose,
    -1 it fell) and the job's level before it."""

    pass_index: int
    side: int
    level: float


class _Level:
    """One job's level of l: the last ``window`` values and the spread kept from before a restart."""

    def __init__(self, window: int) -> None:
        self.window = window
        self.values: list[float] = []
        self.kept: tuple[float, int] | None = None  # (variance, degrees of freedom) before a restart

    def restart(self) -> None:
        if len(self.values) >= 3:
            self.kept = self._spread()
        self.values = []

    def _spread(self) -> tuple[float, int]:
        x = np.asarray(self.values)
        var, dof = float(x.var(ddof=1)), x.size - 1
        if self.kept is not None and x.size < self.window:  # pool with the spread before the restart
            kv, kd = self.kept
            var, dof = (var * dof + kv * kd) / (dof + kd), dof + kd
        return var, dof

    def score(self, value: float) -> float:
        """The Student-t normal score of ``value`` against the level (module docstring)."""
        x = np.asarray(self.values)
        var, dof = self._spread()
        scale = math.sqrt(max(var, SPREAD_FLOOR**2) * (1.0 + 1.0 / x.size))
        t = (value - float(x.mean())) / scale
        z = float(stats.norm.ppf(stats.t.cdf(t, dof))) if abs(t) < 1e6 else math.copysign(Z_CLIP, t)
        return float(np.clip(z if np.isfinite(z) else math.copysign(Z_CLIP, t), -Z_CLIP, Z_CLIP))

    def add(self, value: float) -> None:
        self.values.append(value)
        if len(self.values) > self.window:
            self.values.pop(0)

    def drop_last(self) -> None:
        if self.values:
            self.values.pop()


class ChipMonitor:
    """The two-sided CUSUM chip detector of the module docstring, one tool at a time.

    ``reset(layout)`` for a new tool (``ValueError`` naming the missing features if the layout
    lacks ``REQUIRED``), then ``update(observation)`` after every pass: the ``ChipAlarm`` of a
    chip declared on that pass, else None. ``alarms`` lists the tool's; ``z`` and ``cusum``
    (S+, S-) are the last pass's."""

    def __init__(self, params: ChipMonitorParams | None = None) -> None:
        self.params = params if params is not None else ChipMonitorParams()
        if not isinstance(self.params, ChipMonitorParams):
            raise ValueError(f"params must be a ChipMonitorParams, got {self.params!r}")
        self._layout = None

    def reset(self, layout) -> None:
        missing = [n for n in REQUIRED if n not in layout.names]
        if missing:
            raise ValueError(f"ChipMonitor needs the features {missing}, which this observation's layout (channels "
                             f"{list(layout.channels)}) does not have")
        self._layout = layout
        self._energy = [layout.index(n) for n in REQUIRED]
        self._job = [layout.index(n) for n in JOB_FEATURES if n in layout.names]
        self._levels: dict[tuple, _Level] = {}
        self.cusum = (0.0, 0.0)
        self.z = 0.0
        self.passes = 0
        self.alarms: list[ChipAlarm] = []
        self._run: list[_Level] = []  # the levels that got a value since the CUSUM was last 0

    @staticmethod
    def statistic(rev_energy: float, tooth_energy: float) -> float | None:
        """l = 1/2 ln(E_rev / E_tooth); None where either energy is not positive (no cut)."""
        if not (rev_energy > 0.0 and tooth_energy > 0.0 and np.isfinite(rev_energy) and np.isfinite(tooth_energy)):
            return None
        return 0.5 * math.log(rev_energy / tooth_energy)

    def update(self, observation) -> ChipAlarm | None:
        if self._layout is None:
            raise RuntimeError("call reset(layout) before update()")
        obs = np.asarray(observation, dtype=float).reshape(-1)
        if obs.size != self._layout.size:
            raise ValueError(f"observation must have the layout's {self._layout.size} features, got {obs.size}")
        self.passes += 1
        value = self.statistic(obs[self._energy[0]], obs[self._energy[1]])
        self.z = 0.0
        if value is None:
            return None
        level = self._levels.setdefault(tuple(obs[self._job]), _Level(self.params.window))
        if len(level.values) < self.params.warmup:
            level.add(value)
            return None
        self.z = level.score(value)
        k, h = self.params.k, self.params.h
        up, down = self.cusum
        up, down = max(0.0, up + self.z - k), max(0.0, down - self.z - k)
        self.cusum = (up, down)
        if up > h or down > h:
            earlier = float(np.mean(level.values))
            for changed in reversed(self._run):  # the passes since the change leave the level
                changed.drop_last()
            before = float(np.mean(level.values)) if level.values else earlier  # the level before the run
            self._run = []
            alarm = ChipAlarm(self.passes, 1 if up > h else -1, before)
            self.alarms.append(alarm)
            self.cusum = (0.0, 0.0)
            for other in self._levels.values():  # the tool changed: every job's level restarts
                other.restart()
            level.add(value)
            return alarm
        level.add(value)
        self._run = self._run + [level] if up > 0.0 or down > 0.0 else []
        return None

    def jump_prior(self) -> tuple[float, float]:
        """(mean, variance) [m, m^2] of a declared chip's VB jump: the published U(jump_range)."""
        lo, hi = (float(v) for v in self.params.jump_range)
        return 0.5 * (lo + hi), (hi - lo) ** 2 / 12.0


def jump_moments(excess: float, flutes: int, jump_range: tuple) -> tuple[float, float]:
    """(mean, variance) [m, m^2] of the rise of the tool's VB (its largest flute's) at a
    declared chip, given the largest flute's present chip ``excess`` [m] over the others: the
    chip, j ~ U(jump_range), lands on a random one of ``flutes`` flutes -- on the chipped one
    (probability 1 / flutes) VB rises by j, on another by max(0, j - excess). A first chip
    (excess 0) rises by j. Midpoint quadrature over 200 sizes."""
    lo, hi = (float(v) for v in jump_range)
    n = positive_int("flutes", flutes)
    j = lo + (hi - lo) * (np.arange(200) + 0.5) / 200
    other = np.maximum(j - max(float(excess), 0.0), 0.0)
    share = 1.0 / n
    mean = share * j.mean() + (1.0 - share) * other.mean()
    second = share * (j**2).mean() + (1.0 - share) * (other**2).mean()
    return float(mean), float(max(second - mean * mean, 0.0))
