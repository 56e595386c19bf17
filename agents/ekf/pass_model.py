"""The filter's states and its pass model: the nominal physics of one pass of a job tabulated on
the simulator (``PassModel``, ``calibrate_pass_model``) and the measurement taken from an
observation (``measured``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from cnc_gym.agents.measurements import Family, columns, measure
from cnc_gym.effects.realism import ToolDraws
from cnc_gym.machine.features import DEFAULT_LAYOUT, layout, pass_features
from cnc_gym.process.materials import get_tool
from cnc_gym.shop.scenarios import Scenario, build_simulator, episode

#: The filter's states (``WearEKF``) and the central finite-difference steps of its Jacobians;
#: with the chip monitor (``FilterSettings.chip_monitor``) an eighth, ``CHIP_STATE``.
STATES = ("vb_n", "k", "s", "e_c", "e_e", "g_b", "g_a")


CHIP_STATE = "c"


CHIP = len(STATES)


FD_STEP = np.array([1e-8, 1e-5, 1e-5, 1e-5, 1e-5, 1e-4, 1e-4, 1e-8])


#: Measured features, read by name: mean in-cut torque, the tooth-passing energy and the
#: torque's air-cut level; and their positions in the default layout.
MEASURED = ("torque.mean", "torque.tooth_energy", "torque.air_mean")


DEFAULT_COLUMNS = np.array([DEFAULT_LAYOUT.index(n) for n in MEASURED])


#: Central finite-difference step of the feed families' states (the radial edge factors, the
#: feed channels' gains; ``cnc_gym.agents.measurements``).
FEED_FD_STEP = 1e-5


#: Calibration grid of the pass model: VB / VB_lim from 0 to this, and this many points.
CALIBRATION_VB_MAX, CALIBRATION_VB_POINTS, CALIBRATION_S_POINTS = 1.3, 5, 3


#: Passes per calibration machine (each starts at another spindle angle).
CALIBRATION_PASSES = 4


#: Polynomial degree in VB / VB_lim of the pass model.
MODEL_DEGREE = 3


K_FLOOR = 1e-3  # smallest wear-rate multiplier the filter evaluates


@dataclass(frozen=True)
class PassModel:
    """Nominal physics of one pass of a job, tabulated on the simulator.

    clock_rate : wear-clock advance per second of engaged cutting at rate multiplier 1 and s = 1
    clock_slope : d ln(clock rate) / d s (the wear-land stress scales with the strength)
    coefficients : (2F, (MODEL_DEGREE + 1) * 2) fit of z = [mean torque, tooth amplitude]
        (then the same pair of each feed family, ``calibrate_pass_model(feed=...)``) on the
        basis (u^i, s u^i), u = VB / vb_limit, with VB the wear at the pass's end
    vb_limit : [m]
    residual_std : spread of the simulated passes about the fit, per feature [N m; A]
    referenced : z[0] is the in-cut mean less the air-cut mean of the pass
    """

    clock_rate: float
    coefficients: np.ndarray
    vb_limit: float
    residual_std: tuple[float, ...]
    clock_slope: float = 0.0
    referenced: bool = False

    @staticmethod
    def basis(vb: float, strength: float) -> np.ndarray:
        powers = np.asarray(vb, dtype=float)[..., None] ** np.arange(MODEL_DEGREE + 1)
        return np.concatenate([powers, np.asarray(strength, dtype=float)[..., None] * powers], axis=-1)

    def features(self, vb, strength) -> np.ndarray:
        """Predicted z (``[mean torque, tooth amplitude]`` [N m], then each feed family's pair [A])
        at VB [m] and strength factor s: (2F,) for scalars, (2F, n) for (n,) arrays."""
        basis = self.basis(vb / self.vb_limit, strength)
        if basis.ndim == 1:
            return self.coefficients @ basis
        return (basis @ self.coefficients.T).T

    def rate(self, strength):
        """Clock rate [m/s] per engaged second at strength s (k = 1); s may be an array."""
        return self.clock_rate * np.maximum(1.0 + self.clock_slope * (np.asarray(strength, dtype=float) - 1.0), K_FLOOR)


def measured(observation: np.ndarray, referenced: bool = False, columns: np.ndarray = DEFAULT_COLUMNS) -> np.ndarray:
    """The filter's measurement from a CNCMill-v0 feature observation: [mean in-cut torque
    (less the part's air-cut mean when ``referenced``), sqrt(tooth-passing energy)], then the
    same pair of each further family (``cnc_gym.agents.measurements``); ``columns``: the
    positions of ``MEASURED`` in the observation's layout, (3,) or per family (F, 3)."""
    return measure(observation, columns, referenced)


@lru_cache(maxsize=256)
def calibrate_pass_model(scenario: Scenario, referenced: bool = False, tool: ToolDraws = ToolDraws(),
                         strength_range: tuple[float, float] | None = None, job: int = 0,
                         grid: tuple[int, int, int] = (CALIBRATION_VB_POINTS, CALIBRATION_S_POINTS,
                                                       CALIBRATION_PASSES), feed: tuple[str, ...] = ()) -> PassModel:
    """Simulate ``passes`` noise-free passes of job ``job`` of ``scenario`` for a grid of
    ``vb_points`` initial wears and ``s_points`` strengths (``grid``; one batched simulator,
    the env's own recipe ``scenarios.build_simulator``, every machine kept on the job) and
    fit the ``PassModel``.

    Without ``tool`` or ``strength_range``: the nominal tool, strengths over the scenario's
    published strength spread, applied to the material (cnc-gym 0.1's filter). With them
    (the honest and the clairvoyant filters): the strength is the blank's
    (``MachineState.effects['strength']``: every cutting and edge coefficient and the wear-land stress,
    as ``realism.MaterialBatches`` does) over ``strength_range``, on a tool with the draws
    ``tool`` (runout, edge factors, wear shape; nominal ones for the honest filter).
    Successive passes start at other spindle angles (as in an episode), so the fit averages
    the entry/exit phase and its residual spread is the pass-to-pass model error.
    ``feed``: feed-drive channels measured besides the torque (their pairs follow the
    torque's in z, ``cnc_gym.agents.measurements``).
    """

    vb_points, s_points, passes = grid
    jobs = scenario.job_scenarios()
    if not 0 <= job < len(jobs):
        raise ValueError(f"job must index one of scenario {scenario.name!r}'s {len(jobs)} jobs, got {job!r}")
    limit = get_tool(scenario.tool).vb_limit
    blank = strength_range is not None
    if blank:
        lo, hi = strength_range
    else:
        spread = scenario.randomization.strength_spread
        lo, hi = 1 - spread, 1 + spread
    s_grid = np.linspace(lo, hi, s_points) if hi > lo else np.array([lo])
    vb_grid = np.linspace(0.0, CALIBRATION_VB_MAX, vb_points) * limit
    cases = [(vb, s) for s in s_grid for vb in vb_grid]
    strength = np.array([s for _, s in cases])
    n = len(cases)
    channels = DEFAULT_LAYOUT.channels + tuple(c for c in feed if c not in DEFAULT_LAYOUT.channels)
    lay = layout(channels)
    cols = columns(lay, (Family("torque"),) + tuple(Family(c) for c in feed))
    if blank:
        episodes = [episode(scenario, initial_vb=vb, noise=0.0, tool=tool, channels=channels) for vb, _ in cases]
    else:
        episodes = [episode(scenario, strength=s, initial_vb=vb, noise=0.0, tool=tool, channels=channels)
                    for vb, s in cases]
    sim = build_simulator(scenario, [replace(p, job=job) for p in episodes], channels=channels)
    if blank:
        sim.state.strength[:] = strength
    law = episodes[0].wear_law
    part = jobs[job].part()
    rngs = [np.random.default_rng(0) for _ in range(n)]
    rates, rows, design = [], [], []
    for _ in range(passes):
        sim.state.job[:] = job  # the mix would draw the next part's job
        clock_before, time_before = law.clock(sim.vb.copy()), sim.cut_time.copy()
        res = sim.run_pass(rngs)
        rates.append((law.clock(sim.vb) - clock_before) / (sim.cut_time - time_before))
        feats = pass_features(res, np.arange(n), part, sim.cut_time, scenario.sample_rate, lay)
        rows.append(measure(feats, cols, referenced))
        design.append(PassModel.basis(sim.vb / limit, strength))
    z, design = np.concatenate(rows), np.concatenate(design)
    coefficients, *_ = np.linalg.lstsq(design, z, rcond=None)
    residual = design @ coefficients - z
    coefficients = coefficients.T.copy()
    coefficients.setflags(write=False)  # shared by every filter of the job (lru_cache)
    rate = np.median(np.array(rates), axis=0)  # per machine, over the passes
    slope = 0.0
    if blank and s_grid.size > 1:  # ln rate linear in s, at the nominal strength
        fit = np.polyfit(strength, np.log(rate), 1)
        slope = float(fit[0])
        clock_rate = float(np.exp(np.polyval(fit, 1.0)))
    else:
        clock_rate = float(np.median(rate))
    return PassModel(clock_rate, coefficients, float(limit), tuple(float(v) for v in residual.std(axis=0)),
                     slope, referenced)


def _inside(x: np.ndarray) -> np.ndarray:
    """Where the models clamp (VB >= 0, k >= K_FLOOR), evaluate the central differences one
    step inside, so that x - h is not clamped (a half-size derivative otherwise)."""
    x = np.array(x, dtype=float)
    x[0] = max(x[0], FD_STEP[0])
    x[1] = max(x[1], K_FLOOR + FD_STEP[1])
    return x
