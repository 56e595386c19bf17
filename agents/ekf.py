"""Extended Kalman filters of the tool wear (filterpy 2, ``ExtendedKalmanFilter``).

Three members of one filter family, one class (``WearEKF``) and the knowledge it is given:

* ``WearEKF(FilterSettings.v1())`` -- cnc-gym 0.1's filter (``ekf_v1`` in the benchmark): the
  nominal world of the ``clean`` track (one pass model, raw torque, no nuisance).
* ``WearEKF()`` -- the shipped, honest filter (``ekf``): the same states and laws, and for
  every published shop-floor spread (``EstimatorContext.realism``) a term that covers it
  (``FilterSettings.nominal``): the torque referenced to the air-cut level of the same part
  (spindle friction, its warm-up, a sensor offset and its drift cancel), one pass model per
  job of the mix (recognised from the programmed conditions), a random-walk strength for
  material batches, a per-tool torque offset for the edge-coefficient spread, the blank-to-
  blank spread and the wear-curve shape as noise, a chipping hazard in the VB process noise.
* ``ClairvoyantEKF`` -- the reference floor: the same filter told every draw of the tool,
  part and sensor chain (``ToolTruth``); what is left to estimate is what no draw tells:
  the sensor noise, the chips and the pass-to-pass phase.

State x = [VB (m), k (this tool's wear-rate multiplier), s (the cutting-strength factor),
b (torque offset, N m)], one step per pass:

* **process** (non-linear, the project's wear law): VB' = Phi(Phi^-1(VB) + k rho_j(s) dt), with
  Phi the nominal law's wear clock (``WearLaw.vb_at_clock``), dt the pass's engaged cutting
  time (observed) and rho_j the clock's advance per engaged second of a nominal pass of job j
  -- the simulator's own integral of R(v_c, f_z, a_p) over the pass (feed ramps and entry/exit
  engagement included); k' = k, s' = s (+ walk), b' = b. F = df/dx by central finite
  differences (``FD_STEP``, tested).
* **measurement**: z = [mean in-cut spindle torque (less the air-cut mean of the same part
  when ``referenced``), amplitude at the tooth-passing frequency] (``measured``). h(VB, s) + [b, 0]
  is the project's physics: nominal, noise-free passes of the job's program on the simulator
  over a grid of VB and strength, fitted by a polynomial in VB / VB_lim (cubic) times (1, s)
  (``PassModel``). The mean torque grows with VB (the flank-wear land rubs on every engaged
  edge) and with s; the tooth-passing amplitude scales with s but hardly with VB, so the two
  separate the wear from the strength. H = dh/dx by central differences.

Only ``EstimatorContext`` is used (the nominal scenario and the published spreads); nothing
is read from ``info``. Outputs the SOH and its standard deviation, and the RUL (seconds and
passes) as a mean with a 90 % interval from the multiplier's uncertainty.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2, norm

from cnc_gym.agents.baselines import CUT_TIME, Estimate, EstimatorContext
from cnc_gym.agents.chip import ChipMonitor, ChipMonitorParams, jump_moments
from cnc_gym.agents.measurements import Family, columns, feed_families, measure
from cnc_gym.machine.features import DEFAULT_LAYOUT, layout, pass_features
from cnc_gym.process.materials import get_tool
from cnc_gym.effects.realism import EdgeHazard, ToolDraws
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
#: Floor of the measurement noise of the pass features [N m]: the sensor noise averaged over
#: a pass's thousands of samples (~1e-3 N m). The filter's R is the larger of this and the
#: pass model's residual spread (the entry/exit phase from pass to pass).
TORQUE_STD, AMPLITUDE_STD = 0.002, 0.002
#: Process noise per pass: VB [m], k, s (v1; the honest filter adds the published spreads).
PROCESS_STD = np.array([0.1e-6, 1e-4, 1e-5])
Z_90 = 1.6449
K_FLOOR = 1e-3  # smallest wear-rate multiplier the filter evaluates
#: Spread of the shop's pass features about a tool's own noise-free model, as a share of the
#: feature: the sensor chain's drift within a pass, outliers and dropouts, the friction's
#: change with the speed drop in the cut. Measured as the clairvoyant's residual on recorded
#: shop lives (0.13-0.33 % torque, 0.32-0.37 % amplitude, docs/model.md sec. 9.1): 0.4 %.
RELATIVE_NOISE = 0.004
#: Gate of the chip test on the normalised innovation: chi-square with dim z dof at p =
#: ``CHIP_GATE_P`` (18.42 for the torque's two features; ``chip_gate``).
CHIP_GATE, CHIP_GATE_P = 18.42, 1e-4
#: The clairvoyant's per-tool calibration grid (VB points, strengths, passes): it is told the
#: strength, so two strengths span its blanks' range (the model is linear in s).
CLAIRVOYANT_GRID = (4, 2, 2)
#: Variance of a state the filter is told (the clairvoyant's k, s, b): exact, yet positive.
TOLD_VARIANCE = 1e-16
#: The predictive RUL (``rul="predictive"``): this many states drawn from N(x, P) with fixed
#: standard normals (seed ``RUL_SEED``: the same draws every pass, a smooth track).
RUL_SAMPLES, RUL_SEED = 400, 27
#: How ``WearEKF`` reports the RUL: at the state's mean and the multiplier's +-z sigma_k
#: (``"clock"``), or from the state's predictive distribution (``"predictive"``).
RUL_MODES = ("clock", "predictive")


def predict(kf: ExtendedKalmanFilter, fx, f_jacobian) -> None:
    """The EKF's time update on ``kf``: x = f(x), P = F P F^T + Q, F = f_jacobian(x)."""
    F = f_jacobian(kf.x)
    kf.x = fx(kf.x)
    kf.P = F @ kf.P @ F.T + kf.Q


def correct(kf: ExtendedKalmanFilter, z, hx, h_jacobian) -> None:
    """The measurement update with filterpy's ``update`` (z, H(x), h(x)); P symmetrised."""
    kf.update(np.atleast_1d(z), h_jacobian, hx)
    kf.P = 0.5 * (kf.P + kf.P.T)


def predict_update(kf: ExtendedKalmanFilter, fx, f_jacobian, z, hx, h_jacobian) -> None:
    """One EKF cycle on ``kf``: ``predict``, then ``correct``."""
    predict(kf, fx, f_jacobian)
    correct(kf, z, hx, h_jacobian)


def finite_difference_jacobian(func, x: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """d func / dx by central differences with per-component ``steps``."""
    x = np.asarray(x, dtype=float).ravel()
    cols = []
    for j, h in enumerate(steps[: x.size]):
        dx = np.zeros_like(x)
        dx[j] = h
        cols.append((np.asarray(func(x + dx)).ravel() - np.asarray(func(x - dx)).ravel()) / (2 * h))
    return np.column_stack(cols)


def _inside(x: np.ndarray) -> np.ndarray:
    """Where the models clamp (VB >= 0, k >= K_FLOOR), evaluate the central differences one
    step inside, so that x - h is not clamped (a half-size derivative otherwise)."""
    x = np.array(x, dtype=float)
    x[0] = max(x[0], FD_STEP[0])
    x[1] = max(x[1], K_FLOOR + FD_STEP[1])
    return x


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


def chip_gate(dim: int) -> float:
    """The chip test's gate for a measurement of ``dim`` features (``CHIP_GATE``)."""
    return CHIP_GATE if dim == 2 else float(chi2.isf(CHIP_GATE_P, dim))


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


# --------------------------------------------------------------------------- what the filter knows

@dataclass(frozen=True)
class FilterSettings:
    """What the filter models, from nominal knowledge (``v1``, ``nominal``) -- frozen numbers.

    referenced : measure the in-cut torque against the part's air-cut level
    per_job : one pass model per job of the mix (else the scenario's first job)
    blank_strength : calibrate the strength on the blank (every coefficient) as material
        batches vary it (else on the material's k_c1.1, cnc-gym 0.1)
    vb0_max : new tool's VB ~ U(0, vb0_max) [m]
    rate_std, strength_std : prior std of k and s
    strength_range : (low, high) of s the pass model is calibrated over
    edge_std : prior std of the tool's K_tc and K_te factors (states e_c, e_e; 0: not modelled)
    shape_std : (break-in, acceleration) log-std of the wear curve's shape (states g_b, g_a,
        N(0, 1) each, through ``ShapeModes``; 0: not modelled)
    strength_walk : per-pass std of s's random walk (material batches change)
    part_strength_std : white blank-to-blank std of s (enters R through dh/ds)
    chip_hazard, chip_mean_square : the published chipping hazard and ``E[jump^2]`` [m^2] (VB's
        process noise p(VB / VB_lim) E[j^2]; ``None``: no chipping)
    chip_range : the published chip sizes (low, high) [m] (0, 0 without chipping)
    chip_monitor : follow declared chips in a state of their own (``CHIP_STATE``: the largest
        flute's chip excess c, ``cnc_gym.agents.chip``); off, no chip state
    gain_std : the published std of a drifting channel's sensor gain (a feed family's gain
        state; the torque's acts as a strength and is in ``strength_std``)
    torque_drift : (largest |k_t drift| as a share, shortest warm-up time constant [s]) of the
        spindle's warm-up (0, 0 without): with feed families the torque's gain is a state of
        its own (the feed currents pin s), walking along a warm-up curve by at most this much
    noise_floor : floor of R's std per feature [N m]
    process_std : base process noise per pass [VB m, k, s]
    relative_noise : floor of R's std as a share of each predicted feature (the shop's sensor
        chain: drift within a pass, outliers, dropouts, the friction's change with the
        speed drop in the cut -- ``RELATIVE_NOISE``)
    """

    referenced: bool
    per_job: bool
    blank_strength: bool
    vb0_max: float
    rate_std: float
    strength_std: float
    strength_range: tuple[float, float]
    edge_std: float = 0.0
    shape_std: tuple[float, float] = (0.0, 0.0)
    strength_walk: float = 0.0
    part_strength_std: float = 0.0
    chip_hazard: EdgeHazard | None = None
    chip_mean_square: float = 0.0
    noise_floor: tuple[float, float] = (TORQUE_STD, AMPLITUDE_STD)
    process_std: tuple[float, float, float] = tuple(PROCESS_STD)
    relative_noise: float = 0.0
    chip_range: tuple[float, float] = (0.0, 0.0)
    chip_monitor: bool = False
    gain_std: float = 0.0
    torque_drift: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not isinstance(self.chip_monitor, (bool, np.bool_)):
            raise ValueError(f"chip_monitor must be a bool, got {self.chip_monitor!r}")
        if len(self.chip_range) != 2 or not 0 <= self.chip_range[0] <= self.chip_range[1] < np.inf:
            raise ValueError(f"chip_range must be (low, high) with 0 <= low <= high [m], got {self.chip_range!r}")
        if self.chip_monitor and self.chip_range[1] <= 0:
            raise ValueError(f"chip_monitor needs the published chip sizes (chip_range), got {self.chip_range!r}")
        for name in ("vb0_max", "rate_std", "strength_std", "edge_std", "strength_walk", "part_strength_std",
                     "chip_mean_square", "relative_noise", "gain_std"):
            value = getattr(self, name)
            if isinstance(value, bool) or not np.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        drift = self.torque_drift
        if (not isinstance(drift, (tuple, list)) or len(drift) != 2 or any(isinstance(v, bool) for v in drift)
                or not all(np.isfinite(v) and v >= 0 for v in drift) or (drift[0] > 0 and drift[1] <= 0)):
            raise ValueError(f"torque_drift must be (share >= 0, time constant > 0 [s]), got {drift!r}")
        object.__setattr__(self, "torque_drift", (float(drift[0]), float(drift[1])))
        if len(self.shape_std) != 2 or any(not np.isfinite(v) or v < 0 for v in self.shape_std):
            raise ValueError(f"shape_std must be two numbers >= 0, got {self.shape_std!r}")
        for name in ("noise_floor", "process_std"):
            if any(not np.isfinite(v) or v <= 0 for v in getattr(self, name)):
                raise ValueError(f"{name} must hold positive numbers, got {getattr(self, name)!r}")

    @classmethod
    def v1(cls, context: EstimatorContext, torque_std: float = TORQUE_STD,
           amplitude_std: float = AMPLITUDE_STD) -> "FilterSettings":
        """cnc-gym 0.1's filter: the scenario's randomisation only (k, s, VB0 spreads)."""
        rnd = context.scenario.randomization
        spread = rnd.strength_spread
        return cls(False, False, False, rnd.initial_vb_max, 2 * rnd.wear_rate_spread / np.sqrt(12),
                   2 * spread / np.sqrt(12), (1 - spread, 1 + spread), noise_floor=(torque_std, amplitude_std))

    @classmethod
    def nominal(cls, context: EstimatorContext, torque_std: float = TORQUE_STD,
                amplitude_std: float = AMPLITUDE_STD) -> "FilterSettings":
        """The honest filter: every published spread of ``context.realism`` covered
        (docs/model.md sec. 9.1). Uniform U(a, b) spreads enter as std (b - a) / sqrt(12)."""
        rnd, real = context.scenario.randomization, context.realism
        var_s = (2 * rnd.strength_spread) ** 2 / 12
        walk = part = 0.0
        if real.material.enabled:
            lo, hi = real.material.batch_range
            var_batch = (hi - lo) ** 2 / 12
            var_s += var_batch
            walk = np.sqrt(2 * var_batch / real.material.batch_parts)  # a new batch's jump, spread over its parts
            part = 2 * real.material.part_spread / np.sqrt(12)
        if real.sensors.enabled:
            var_s += real.sensors.gain_std**2  # a torque-sensor gain acts as a strength
        drift = (0.0, 0.0)
        if real.thermal.enabled:  # k_t falls as the spindle warms: a gain 1 / (1 + c_k dT) <= rise_max c_k
            var_s += (abs(real.thermal.kt_per_kelvin) * real.thermal.rise_range[1]) ** 2 / 12
            drift = (abs(real.thermal.kt_per_kelvin) * real.thermal.rise_range[1], real.thermal.time_constant_range[0])
        s_std = float(np.sqrt(var_s))
        shape = (real.wear_shape.break_in_std, real.wear_shape.accel_std) if real.wear_shape.enabled else (0.0, 0.0)
        chip_hazard, chip_ms, chip_range = None, 0.0, (0.0, 0.0)
        if real.chipping.enabled:
            lo, hi = real.chipping.jump_range
            chip_hazard, chip_ms = real.chipping.hazard, (lo * lo + lo * hi + hi * hi) / 3  # E[j^2] of U(lo, hi)
            chip_range = (float(lo), float(hi))
        edge = real.edge_spread.std if real.edge_spread.enabled else 0.0
        return cls(True, True, True, rnd.initial_vb_max, 2 * rnd.wear_rate_spread / np.sqrt(12), s_std,
                   (max(1 - 3 * s_std, 0.5), 1 + 3 * s_std), edge, tuple(shape), float(walk), float(part),
                   chip_hazard, chip_ms, noise_floor=(torque_std, amplitude_std),
                   relative_noise=RELATIVE_NOISE if real.sensors.enabled else 0.0, chip_range=chip_range,
                   gain_std=float(real.sensors.gain_std) if real.sensors.enabled else 0.0,
                   torque_drift=tuple(float(v) for v in drift))


#: Relative step of the edge-factor calibrations (K_tc, K_te x (1 + EDGE_STEP)).
EDGE_STEP = 0.07
#: Clock fractions of the shape modes' tables (past 1: a tool kept beyond its life).
SHAPE_GRID = 1.5 * np.linspace(0.0, 1.0, 601) ** 2  # dense near 0: a break-in can be over in 1 % of a life


#: The edge factors ``edge_models`` steps, as ``ToolDraws.edge_factors`` (K_tc, K_rc, K_te, K_re):
#: K_tc and K_te, then with feed families K_rc and K_re.
EDGE_FACTORS = ((0, 2), (0, 2, 1, 3))


@lru_cache(maxsize=64)
def edge_models(scenario: Scenario, strength_range: tuple[float, float], job: int = 0,
                feed: tuple[str, ...] = ()) -> tuple[PassModel, ...]:
    """Pass models of a nominal tool with K_tc, then K_te, x (1 + ``EDGE_STEP``): their
    difference to the nominal model is dh/de_c, dh/de_e (the torque's response to a tool's
    edge factors; K_rc and K_re act radially and leave the spindle torque alone). With
    ``feed`` channels (``calibrate_pass_model``) also K_rc, then K_re: the table's force holds
    the radial ones."""
    models = []
    for i in EDGE_FACTORS[bool(feed)]:
        factors = [1.0] * 4
        factors[i] = 1.0 + EDGE_STEP
        models.append(calibrate_pass_model(scenario, True, ToolDraws(edge_factors=tuple(factors)), strength_range, job,
                                           feed=tuple(feed)))
    return tuple(models)


@dataclass(frozen=True)
class ShapeModes:
    """VB's response to the wear curve's shape: u_b(phi), u_a(phi) [m] at the clock fraction
    phi = Phi^-1(VB) / H of the nominal law, the half-difference of the laws with the
    break-in (acceleration) gains x exp(+-sigma) (``WearLaw.with_shape``) at the same clock
    fraction (their lives to VB_lim are equal). A tool's VB = Phi(tau) + g_b u_b + g_a u_a,
    g ~ N(0, 1): the first-order effect of the published shape spread."""

    grid: np.ndarray
    modes: np.ndarray  # (2, grid)

    def __call__(self, phi: float) -> np.ndarray:
        return np.array([np.interp(phi, self.grid, m) for m in self.modes])

    def share(self, phi, gains) -> np.ndarray:
        """VB's shape share u_b(phi) g_b + u_a(phi) g_a; phi and each gain scalars or (n,)."""
        return np.interp(phi, self.grid, self.modes[0]) * gains[0] + np.interp(phi, self.grid, self.modes[1]) * gains[1]


@lru_cache(maxsize=32)
def shape_modes(law, break_in_std: float, accel_std: float) -> ShapeModes:
    modes = []
    for factors in (((np.exp(break_in_std), 1.0), (np.exp(-break_in_std), 1.0)),
                    ((1.0, np.exp(accel_std)), (1.0, np.exp(-accel_std)))):
        hi, lo = (law.with_shape(*f) for f in factors)
        modes.append(0.5 * (hi.vb_at_clock(SHAPE_GRID * hi.clock_to_limit) - lo.vb_at_clock(SHAPE_GRID * lo.clock_to_limit)))
    return ShapeModes(SHAPE_GRID, np.array(modes))


@dataclass(frozen=True)
class ToolTruth:
    """Every draw of one tool life (the clairvoyant's knowledge, from the env's ``info``):
    the tool's (rate multiplier, initial VB, wear shape, runout, edge factors, thermal
    rise), the torque sensor's gain, and per pass t = 1..T the blank's strength (the
    episode's strength factor x the part's), the spindle's temperature rise and the job."""

    rate_multiplier: float
    initial_vb: float
    tool: ToolDraws
    torque_gain: float
    kt_per_kelvin: float
    strength: np.ndarray = field(repr=False)  # (T,)
    spindle_rise: np.ndarray = field(repr=False)  # (T,) K at the pass's end
    job: np.ndarray = field(repr=False)  # (T,)
    sensor_gain: tuple = ()  # every channel's gain, in the recording's channel order (() : nominal)

    @classmethod
    def from_draws(cls, draws: dict, context: EstimatorContext) -> "ToolTruth":
        """From a recorded life's draws (``cnc_gym.agents.episodes.ToolLife.draws``: the env's
        ``info["scenario"]`` over the life) and the context's published k_t drift."""
        gain = draws["sensor_gain"]
        torque_gain = 1.0 if gain is None or np.size(gain) == 0 else float(np.ravel(gain)[0])
        tool = ToolDraws.from_info(draws)
        thermal = context.realism.thermal
        return cls(float(draws["rate_multiplier"]), float(draws["initial_vb"]), tool, torque_gain,
                   thermal.kt_per_kelvin if thermal.enabled else 0.0,
                   float(draws["strength_factor"]) * np.asarray(draws["part_strength"], dtype=float),
                   np.asarray(draws["spindle_rise"], dtype=float), np.asarray(draws["job"], dtype=int),
                   () if gain is None or np.size(gain) == 0 else tuple(float(v) for v in np.ravel(gain)))


# --------------------------------------------------------------------------- the filter

class WearEKF:
    """EKF estimator with the baselines' interface (reset / update / estimate).

    State x = [VB_n, k, s, e_c, e_e, g_b, g_a] (``STATES``): VB_n the wear on the nominal
    curve's clock, k the wear-rate multiplier, s the strength, e_c and e_e the tool's K_tc
    and K_te factors less 1, g_b and g_a its wear-shape deviates. The tool's VB is
    VB_n + g_b u_b(phi) + g_a u_a(phi) (``ShapeModes``). States a setting does not model keep
    a told (zero) value.

    ``settings``: a ``FilterSettings``, or a function of the context that makes one (default
    ``FilterSettings.nominal``: the honest filter; ``FilterSettings.v1``: cnc-gym 0.1's).
    ``chip_monitor``: where the context publishes chipping, follow declared chips
    (``cnc_gym.agents.chip.ChipMonitor`` on the torque's 1 x rev energy) in an eighth state c,
    the largest flute's chip excess: the tool's VB is vb_of(x) + c, the mean torque rubs on
    vb_of(x) + c / flutes (a chip on one of N flutes), and a declared chip adds the jump's
    moments (``chip.jump_moments``) to c and its variance. Off, nothing of it is built.
    ``feed_currents``: where the layout has the feed-drive currents' features, measure them too
    (``cnc_gym.agents.measurements``): z gains each channel's [mean - air mean, tooth
    amplitude], and the state the tool's radial edge factors e_rc, e_re (which the table's
    force weighs), each feed channel's sensor gain less 1 (prior ``gain_std``) and the
    torque's own gain less 1 (the feed currents pin s, which otherwise absorbs the torque
    sensor's gain and the k_t drift of the warm-up: that state starts with each tool, cold, and
    walks by ``torque_drift``). Off by default (docs/model.md sec. 9.4: on shop lives it narrows
    the interval more than it cuts the error).
    ``rul``: ``"clock"`` -- the engaged time from the state's clock to VB_lim at its mean
    multiplier, the interval at k -+ z sigma_k; ``"predictive"`` -- the filter's own predictive
    distribution: ``RUL_SAMPLES`` states drawn from N(x, P) (VB_n, k, s and c, correlated as P
    says) each run to VB_lim at its rate, the median reported and the interval its quantiles
    (``rul_samples``).
    Prior of a new tool: VB ~ U(0, VB0_max), k ~ 1 +- rate_std, s ~ 1 +- strength_std,
    e ~ 0 +- edge_std, g ~ N(0, 1), as Gaussians of the same mean and variance.
    """

    chips: ChipMonitor | None = None  # the chip monitor of the present tool (``chip_monitor``)
    alarm = None  # the monitor's ChipAlarm of the last pass

    def __init__(self, torque_std: float = TORQUE_STD, amplitude_std: float = AMPLITUDE_STD,
                 settings=FilterSettings.nominal, chip_monitor: bool = True, rul: str = "predictive",
                 feed_currents: bool = False) -> None:
        for name, value in (("torque_std", torque_std), ("amplitude_std", amplitude_std)):
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive number [N m], got {value!r}")
        if not (isinstance(settings, FilterSettings) or callable(settings)):
            raise ValueError(f"settings must be a FilterSettings or a function of the context, got {settings!r}")
        if not isinstance(chip_monitor, (bool, np.bool_)):
            raise ValueError(f"chip_monitor must be a bool, got {chip_monitor!r}")
        if not isinstance(feed_currents, (bool, np.bool_)):
            raise ValueError(f"feed_currents must be a bool, got {feed_currents!r}")
        self.noise_floor = np.array([torque_std, amplitude_std])
        self._settings = settings
        self._chip_monitor = bool(chip_monitor)
        self._feed_currents = bool(feed_currents)
        if rul not in RUL_MODES:
            raise ValueError(f"rul must be one of {list(RUL_MODES)}, got {rul!r}")
        self.rul_mode = rul
        self.context: EstimatorContext | None = None

    @classmethod
    def v1(cls, **kwargs) -> "WearEKF":
        """cnc-gym 0.1's filter (``ekf_v1``): the torque only, chip-blind, the clock RUL."""
        return cls(settings=FilterSettings.v1, **{"feed_currents": False, "chip_monitor": False, "rul": "clock", **kwargs})

    # ------------------------------------------------------------------ set-up
    def _settings_for(self, context: EstimatorContext) -> FilterSettings:
        st = self._settings if isinstance(self._settings, FilterSettings) else self._settings(context, *self.noise_floor)
        if self._chip_monitor and not st.chip_monitor and st.chip_range[1] > 0:
            st = replace(st, chip_monitor=True)
        return st

    def _calibrate(self, context: EstimatorContext, settings: FilterSettings, tool: ToolDraws = ToolDraws(),
                   grid: tuple[int, int, int] = (CALIBRATION_VB_POINTS, CALIBRATION_S_POINTS, CALIBRATION_PASSES)) -> None:
        """The pass models (and edge responses) of every job the filter tells apart."""
        sc = context.scenario
        jobs = range(len(context.jobs) if settings.per_job else 1)
        feed = tuple(f.channel for f in self._feed)
        if settings.blank_strength:
            self.models = [calibrate_pass_model(sc, settings.referenced, tool, settings.strength_range, j, grid, feed)
                           for j in jobs]
        else:
            self.models = [calibrate_pass_model(sc, job=j, feed=feed) for j in jobs]
        self.edges = ([edge_models(sc, settings.strength_range, j, feed) for j in jobs] if settings.edge_std > 0
                      else None)
        self.model = self.models[0]

    def _read_layout(self, context: EstimatorContext) -> None:
        """The positions of the features the filter reads, by name (``ValueError`` naming the
        ones ``context.layout`` lacks)."""
        found = context.require(MEASURED + (CUT_TIME,), type(self).__name__)
        self._feed = feed_families(context.layout, self._feed_currents)
        self._columns, self._cut = found[:3], int(found[3])
        if self._feed:
            self._columns = np.vstack([found[None, :3], columns(context.layout, self._feed)])
        self._width = context.layout.size

    def reset(self, context: EstimatorContext, first_observation=None) -> None:
        if context.scenario is None:
            raise ValueError("WearEKF needs the context's nominal scenario (EstimatorContext.from_scenario)")
        self._read_layout(context)
        self.context = context
        self.settings = st = self._settings_for(context)
        self._calibrate(context, st)
        self._shape_law = context.wear_law
        g = st.shape_std
        self.shapes = shape_modes(context.wear_law, *g) if max(g) > 0 else None
        told = TOLD_VARIANCE
        x0 = [st.vb0_max / 2, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]
        var0 = [st.vb0_max**2 / 12 + 1e-14, st.rate_std**2 + 1e-8, st.strength_std**2 + 1e-8,
                max(st.edge_std**2, told), max(st.edge_std**2, told), 1.0 if g[0] > 0 else told,
                1.0 if g[1] > 0 else told]
        self.chips = None
        if st.chip_monitor:  # a new tool: no chip, c = 0 (told)
            self.chips = ChipMonitor(ChipMonitorParams(jump_range=st.chip_range))
            self.chips.reset(context.layout)  # ValueError naming the torque energies a layout lacks
            self.flutes = int(get_tool(context.scenario.tool).geometry.flutes)
            x0, var0 = x0 + [0.0], var0 + [told]
        x0, var0 = self._feed_states(x0, var0, [0.0] * len(self._feed), st.gain_std**2,
                                     st.gain_std**2 + 1e-8 if st.torque_drift[0] > 0 or st.gain_std > 0 else 0.0)
        self._init_filter(np.array(x0), np.array(var0))

    def _feed_states(self, x0: list, var0: list, gains: list, gain_var: float,
                     torque_var: float) -> tuple[list, list]:
        """Append the feed families' states to the prior: the radial edge factors e_rc, e_re
        (where the edges are modelled), each feed channel's gain less 1 (at ``gains``,
        variance ``gain_var``; where a gain is published) and the torque's gain less 1
        (variance ``torque_var``, where positive; it walks with the warm-up,
        ``torque_drift``). Sets the states' positions and the finite-difference steps."""
        st = self.settings
        self._edge_index = [3, 4]
        self._gain_index = []
        self._torque_gain = None
        n = len(x0)
        if self._feed and st.edge_std > 0:
            self._edge_index += [n, n + 1]
            x0, var0 = x0 + [0.0, 0.0], var0 + [st.edge_std**2] * 2
        if self._feed and gain_var > 0:
            self._gain_index = list(range(len(x0), len(x0) + len(gains)))
            x0, var0 = x0 + list(gains), var0 + [gain_var] * len(gains)
        if self._feed and torque_var > 0:
            self._torque_gain = len(x0)
            x0, var0 = x0 + [0.0], var0 + [torque_var]
        base = FD_STEP[:CHIP + 1] if self.chips is not None else FD_STEP[:CHIP]
        self._steps = np.concatenate([base, np.full(len(x0) - base.size, FEED_FD_STEP)])
        self._floor = np.concatenate([np.asarray(st.noise_floor, dtype=float)] + [f.floor for f in self._feed])
        return x0, var0

    def _init_filter(self, x0: np.ndarray, var0: np.ndarray) -> None:
        st = self.settings
        self.kf = ExtendedKalmanFilter(dim_x=x0.size, dim_z=self._floor.size)
        self.kf.x = x0.astype(float)
        self.kf.P = np.diag(var0)
        self._q = np.zeros(x0.size)
        self._q[:3] = np.asarray(st.process_std) ** 2
        self._q[2] += st.strength_walk**2
        self.kf.Q = np.diag(self._q)
        self._time = 0.0
        self._pass_time = 0.0
        self._job = 0

    # ------------------------------------------------------------------ models
    def _law(self):
        """The law of the filter's clock (the nominal one; the clairvoyant's is the tool's)."""
        return self._shape_law

    # The state-space model, batch-first: x is one state (S,) or a cloud of states (S, n) -- the
    # particle filter (``cnc_gym.agents.pf``) runs the same functions on its particles.
    def step(self, x, dt: float) -> np.ndarray:
        """x after ``dt`` engaged seconds of the current job: VB_n along the nominal clock by
        k rho_j(s) dt (the wear clock, ``WearLaw.clock``), every other state unchanged."""
        law = self._law()
        x = np.asarray(x, dtype=float)
        out = np.array(x)
        k = np.maximum(x[1], K_FLOOR)
        out[0] = law.vb_at_clock(law.clock(np.maximum(x[0], 0.0)) + k * self.models[self._job].rate(x[2]) * dt)
        return out

    @staticmethod
    def _value(v):
        v = np.asarray(v, dtype=float)
        return float(v) if v.ndim == 0 else v

    def vb_of(self, x):
        """The tool's VB [m] in state x: VB_n plus the shape modes' share."""
        x = np.asarray(x, dtype=float)
        vb = np.maximum(x[0], 0.0)
        if self.shapes is not None:
            law = self._law()
            vb = vb + self.shapes.share(law.clock(vb) / law.clock_to_limit, x[5:7])
        return self._value(np.maximum(vb, 0.0))

    def chip_of(self, x):
        """The largest flute's chip excess c [m] (0 without the chip state)."""
        return self._value(np.maximum(np.asarray(x, dtype=float)[CHIP], 0.0)) if self.chips is not None else 0.0

    def vb_max_of(self, x):
        """The tool's VB [m], its largest flute's, in state x: ``vb_of`` plus the chip excess."""
        return self.vb_of(x) + self.chip_of(x)

    def _rubbing_vb(self, x):
        """The flank land the mean torque rubs on: ``vb_of`` plus the chip shared by the flutes."""
        return self.vb_of(x) + (self.chip_of(x) / self.flutes if self.chips is not None else 0.0)

    def _gain(self) -> float:
        """Known gain of the torque channel (1: the nominal filters know none)."""
        return 1.0

    def outputs(self, x) -> np.ndarray:
        """The predicted measurement h(x) ([mean torque, tooth amplitude], then each feed family's
        pair): (M,) for a state, (M, n) for a cloud of states."""
        x = np.asarray(x, dtype=float)
        vb, strength = self._rubbing_vb(x), x[2]
        z = self.models[self._job].features(vb, strength)
        if self.edges is not None:
            base = z.copy()
            for i, model in zip(self._edge_index, self.edges[self._job]):
                z = z + x[i] / EDGE_STEP * (model.features(vb, strength) - base)
        if not self._feed:
            return self._gain() * z
        z = z.copy()
        z[:2] *= self._gain() * (1.0 + (x[self._torque_gain] if self._torque_gain is not None else 0.0))
        for j, i in enumerate(self._gain_index):
            z[2 + 2 * j:4 + 2 * j] *= 1.0 + x[i]
        return z

    def _H(self, x):
        return finite_difference_jacobian(self.outputs, _inside(x), self._steps)

    def noise(self, x, dt):
        """Q and R of this pass: the base terms plus the published spreads (``settings``)."""
        st = self.settings
        q = self._q.copy()
        if st.chip_hazard is not None:  # the chips no one declared, as VB_n's noise (on c, clamped at 0 and seen
            # through c / N only, the trickle biased c upwards: +2.4 um VB RMSE on chip-free shop steel-slot lives)
            q[0] += float(st.chip_hazard.probability(self.vb_max_of(x) / self.context.vb_limit)) * st.chip_mean_square
        if self._torque_gain is not None and st.torque_drift[0] > 0:  # the warm-up's k_t drift
            # up to share (1 - e^(-t/tau)) from a cold start: its increment over the pass, squared, as
            # the walk's variance (bounded: the squares sum to at most share^2). t runs on the engaged
            # clock, slower than the spindle's running time: the walk comes later than the drift.
            share, tau = st.torque_drift
            q[self._torque_gain] += (share * (np.exp(-(self._time - dt) / tau) - np.exp(-self._time / tau))) ** 2
        R = self._measurement_noise(x)
        if st.part_strength_std > 0:
            y, h = _inside(x), FD_STEP[2]
            step = np.zeros_like(y)
            step[2] = h
            ds = (self.outputs(y + step) - self.outputs(y - step)) / (2 * h)  # dh/ds alone, as the Jacobian's column
            R = R + np.outer(ds, ds) * st.part_strength_std**2
        return np.diag(q), R

    def _measurement_noise(self, x) -> np.ndarray:
        """R's diagonal: the largest of the noise floor, the pass model's residual spread and
        ``relative_noise`` x the predicted features."""
        st, model = self.settings, self.models[self._job]
        std = np.maximum(self._floor, model.residual_std)
        if st.relative_noise > 0:
            std = np.maximum(std, st.relative_noise * np.abs(self.outputs(x)))
        return np.diag(std**2)

    # ------------------------------------------------------------------ interface
    def _before(self, obs: np.ndarray) -> None:
        """Per-pass knowledge before the update (the job; the clairvoyant's draws)."""
        self._job = self.context.job_of(obs) if self.settings.per_job else 0

    def begin_pass(self, observation) -> tuple[np.ndarray, float]:
        """The pass's bookkeeping before an update (this filter's and the particle filter's): the
        observation checked against the layout, its engaged seconds ``dt`` since the last pass
        (from the cumulative cutting time), the longest pass so far, the job."""
        if self.context is None:
            raise RuntimeError("call reset(context) before update()")
        obs = np.asarray(observation, dtype=float)
        if obs.shape != (self._width,):
            raise ValueError(f"observation must have the context layout's {self._width} features, got shape {obs.shape}")
        cut_time = float(obs[self._cut])
        dt = max(cut_time - self._time, 0.0)
        self._pass_time = max(dt, self._pass_time)
        self._time = cut_time
        self._before(obs)
        return obs, dt

    def measurement(self, obs) -> np.ndarray:
        """The filter's z from an observation (``measured`` with this context's columns)."""
        return measured(obs, self.settings.referenced, self._columns)

    @property
    def pass_time(self) -> float:
        """The longest pass's engaged seconds so far (RUL in passes divides by it)."""
        return self._pass_time

    def update(self, observation) -> None:
        obs, dt = self.begin_pass(observation)
        self.kf.Q, self.kf.R = self.noise(self.kf.x, dt)
        fx = lambda x: self.step(x, dt)  # noqa: E731
        f_jacobian = lambda x: finite_difference_jacobian(lambda y: self.step(y, dt), _inside(x), self._steps)  # noqa: E731
        z = self.measurement(obs)
        predict(self.kf, fx, f_jacobian)
        self.alarm = self.chips.update(obs) if self.chips is not None else None
        if self.alarm is not None:  # a declared chip: its jump's moments in c
            mean, var = jump_moments(self.chip_of(self.kf.x), self.flutes, self.settings.chip_range)
            self.kf.x[CHIP] += mean
            self.kf.P[CHIP, CHIP] += var
        self.chipped = self.alarm is None and self._chip_gate(z)  # a declared chip is in c already
        if self.chipped:  # the measurement says a chip: the jump's variance in this pass's Q
            self.kf.Q = self.kf.Q.copy()
            self.kf.Q[0, 0] += self.settings.chip_mean_square
            self.kf.P[0, 0] += self.settings.chip_mean_square
        correct(self.kf, z, self.outputs, self._H)
        self.kf.x[0] = max(self.kf.x[0], 0.0)  # VB never negative
        self.kf.x[1] = max(self.kf.x[1], K_FLOOR)  # a wear rate stays positive (the clock needs k > 0)
        if self.chips is not None:
            self.kf.x[CHIP] = max(self.kf.x[CHIP], 0.0)  # a chip excess is never negative

    def _chip_gate(self, z) -> bool:
        """A chip is a jump, not the Gaussian trickle of its hazard in Q: when the chipping
        hazard is published and the predicted measurement's normalised innovation
        y^T S^-1 y exceeds ``chip_gate(dim z)`` (chi-square with dim z dof, p = 1e-4: 18.42 for
        the torque's two features), the pass is taken to have chipped (called between
        ``predict`` and ``correct``; Willsky & Jones 1976: a jump detected on the innovation,
        handled by widening the process noise of that step)."""
        st = self.settings
        if st.chip_hazard is None or st.chip_mean_square <= 0:
            return False
        x, P = self.kf.x, self.kf.P  # predicted
        H = self._H(x)
        S = H @ P @ H.T + self.kf.R
        y = z - self.outputs(x)
        return bool(y @ np.linalg.solve(S, y) > chip_gate(y.size))

    def vb_variance(self) -> float:
        """Var(VB) [m^2] of the state: J P J^T, J = d vb_max_of / dx."""
        J = finite_difference_jacobian(lambda y: np.array([self.vb_max_of(y)]), _inside(self.kf.x), self._steps)[0]
        return float(max(J @ self.kf.P @ J, 0.0))

    def estimate(self) -> Estimate:
        c = self.context
        if c is None:
            raise RuntimeError("call reset(context) before estimate()")
        vb, k = self.vb_max_of(self.kf.x), max(float(self.kf.x[1]), K_FLOOR)
        soh = 1.0 - vb / c.vb_limit
        soh_std = float(np.sqrt(self.vb_variance() + self.model_vb_variance())) / c.vb_limit
        rul = (float(np.median(self.rul_samples())) if self.rul_mode == "predictive"
               else self._rul(float(self.kf.x[0]), k))
        rul_passes = rul / self._pass_time if self._pass_time > 0 else float("inf")
        return Estimate(soh, soh_std, vb, rul_passes, rul)

    def model_vb_variance(self) -> float:
        """VB variance [m^2] of the pass model's systematic error, which the filter cannot
        average down: the fit's offset is the mean over ``CALIBRATION_PASSES`` spindle phases
        (every calibration machine runs the same phase sequence), standard error
        residual_std / sqrt(CALIBRATION_PASSES) per feature; mapped to VB as if VB and s were
        solved from the measured features: (H^T R_c^-1 H)^-1 [0, 0], H = dh/d(VB, s). The
        reported SOH spread adds it to the state's."""
        model = self.models[self._job]
        H = self._H(self.kf.x)[:, [0, 2]]
        R = np.diag(np.maximum(self._floor, model.residual_std) ** 2)  # the fit's own spread
        info = H.T @ np.linalg.inv(R / CALIBRATION_PASSES) @ H
        return float(np.linalg.inv(info)[0, 0])

    def _rul(self, vb_n: float, k: float) -> float:
        """Engaged seconds from the state's clock to the limit's at multiplier k (the last
        job's rate; the shape modes vanish at VB_lim: every shape has the same life); with a
        chip excess c the unchipped wear need only reach VB_lim - c."""
        return float(self.time_to_limit(vb_n, k, float(self.kf.x[2]), self.chip_of(self.kf.x)))

    def time_to_limit(self, vb_n, k, strength, chip):
        """Engaged seconds for VB_n to reach VB_lim - c at multiplier k and strength s (the last
        job's rate); arrays or scalars: the clock RUL's and the predictive RUL's one formula."""
        law = self._law()
        target = np.maximum(self.context.vb_limit - chip, 0.0)
        remaining = law.clock(target) - law.clock(np.minimum(vb_n, target))
        return np.maximum(remaining / (k * self.models[self._job].rate(strength)), 0.0)

    def rul_samples(self) -> np.ndarray:
        """The predictive RUL [s of engaged cutting]: ``RUL_SAMPLES`` states x + L n (L L^T = P,
        n fixed standard normals), each state's engaged time from VB_n to VB_lim - c at its
        multiplier and strength (the last job's rate; every shape has the same life)."""
        x, P = self.kf.x, self.kf.P
        w, V = np.linalg.eigh(0.5 * (P + P.T))
        draws = x + (_standard_normals(x.size) * np.sqrt(np.maximum(w, 0.0))) @ V.T
        chip = np.maximum(draws[:, CHIP], 0.0) if self.chips is not None else 0.0
        return self.time_to_limit(np.maximum(draws[:, 0], 0.0), np.maximum(draws[:, 1], K_FLOOR), draws[:, 2], chip)

    def rul_interval(self, level_z: float = Z_90) -> tuple[float, float]:
        """RUL [s of engaged cutting] at k -+ z sigma_k (a faster-wearing tool has the shorter
        RUL), or with ``rul="predictive"`` the predictive distribution's quantiles at -+z: the
        90 % interval by default."""
        if self.rul_mode == "predictive":
            tail = float(norm.cdf(-level_z))
            low, high = np.quantile(self.rul_samples(), [tail, 1.0 - tail])
            return float(low), float(high)
        vb, k = float(self.kf.x[0]), float(self.kf.x[1])
        sigma = float(np.sqrt(max(self.kf.P[1, 1], 0.0)))
        return self._rul(vb, max(k + level_z * sigma, K_FLOOR)), self._rul(vb, max(k - level_z * sigma, K_FLOOR))

    def rul_interval_passes(self, level_z: float = Z_90) -> tuple[float, float]:
        """``rul_interval`` in passes (at the largest engaged time per pass seen so far)."""
        if self._pass_time <= 0:
            return float("inf"), float("inf")
        low, high = self.rul_interval(level_z)
        return low / self._pass_time, high / self._pass_time


@lru_cache(maxsize=4)
def _standard_normals(dim: int) -> np.ndarray:
    """The predictive RUL's fixed draws: (RUL_SAMPLES, dim) standard normals (``RUL_SEED``)."""
    out = np.random.default_rng(RUL_SEED).standard_normal((RUL_SAMPLES, dim))
    out.setflags(write=False)
    return out


class ClairvoyantEKF(WearEKF):
    """The reference floor: ``WearEKF`` told every draw of the tool, part and sensor chain
    (``ToolTruth``). Its pass models are calibrated on this tool (its runout and edge
    factors; strengths over its blanks' range), its clock runs the tool's own wear law (its
    shape) at its multiplier from its initial wear, the blank's strength and the spindle's
    k_t drift of each pass are set, the torque gain divided out. Left unknown: the sensor
    noise, outliers and drift walk (the air-cut reference cancels the walk), the chips (the
    published hazard stays in its process noise) and the pass-to-pass phase.

    ``tell(truth)`` then ``reset(context)`` -- the benchmark hands it the recorded draws of
    the tool it is about to follow; nothing else gets them.
    """

    def __init__(self, torque_std: float = TORQUE_STD, amplitude_std: float = AMPLITUDE_STD,
                 feed_currents: bool = False) -> None:
        super().__init__(torque_std, amplitude_std, FilterSettings.nominal, chip_monitor=False, rul="clock",
                         feed_currents=feed_currents)

    def tell(self, truth: ToolTruth) -> None:
        """The draws of the tool the next ``reset`` starts (the reference's privilege)."""
        if not isinstance(truth, ToolTruth):
            raise ValueError(f"ClairvoyantEKF needs the tool's draws (a ToolTruth), got {truth!r}")
        self._told = truth

    def reset(self, context: EstimatorContext, first_observation=None) -> None:
        truth = getattr(self, "_told", None)
        if truth is None:
            raise ValueError("ClairvoyantEKF needs the tool's draws: call tell(ToolTruth(...)) before reset")
        self._told = None  # one tool's draws serve one life
        if context.scenario is None:
            raise ValueError("ClairvoyantEKF needs the context's nominal scenario (EstimatorContext.from_scenario)")
        self._read_layout(context)
        self.context = context
        self.truth = truth
        base = FilterSettings.nominal(context, *self.noise_floor)
        lo, hi = float(np.min(truth.strength)), float(np.max(truth.strength))
        pad = max(0.02 * (hi + lo) / 2, (hi - lo) * 0.1)
        # told: no strength walk, no blank spread, no edge or shape states (its own tool and law)
        self.settings = replace(base, strength_walk=0.0, part_strength_std=0.0, edge_std=0.0, shape_std=(0.0, 0.0),
                                strength_range=(round(lo - pad, 6), round(hi + pad, 6)))
        self._calibrate(context, self.settings, truth.tool, CLAIRVOYANT_GRID)
        law = context.wear_law
        self._shape_law = truth.tool.wear_law(law)
        self.shapes = None
        self._pass = 0
        told = TOLD_VARIANCE
        self.chips = None
        channels = tuple(context.layout.channels)
        if self._feed and len(truth.sensor_gain) not in (0, len(channels)):
            raise ValueError(f"ClairvoyantEKF: the tool's {len(truth.sensor_gain)} sensor gains do not match the layout's "
                             f"channels {list(channels)}")
        gains = [truth.sensor_gain[channels.index(f.channel)] - 1.0 if truth.sensor_gain else 0.0
                 for f in self._feed]  # the feed channels' gains, told (nominal: none drawn)
        x0, var0 = self._feed_states([truth.initial_vb, truth.rate_multiplier, float(truth.strength[0]), 0, 0, 0, 0],
                                     [told * 1e-6, told, told, told, told, told, told], gains, told, 0.0)
        self._init_filter(np.array(x0, dtype=float), np.array(var0))
        self._q[1:] = 0.0

    def _gain(self) -> float:
        """The torque sensor's gain / the k_t drift of the spindle's rise during the pass
        (its value at the previous pass's end: the simulator warms the spindle after a pass)."""
        t = min(self._pass, self.truth.spindle_rise.size) - 2
        rise = float(self.truth.spindle_rise[t]) if t >= 0 else 0.0
        return self.truth.torque_gain / (1.0 + self.truth.kt_per_kelvin * rise)

    def _before(self, obs: np.ndarray) -> None:
        t = min(self._pass, self.truth.strength.size - 1)
        self._job = int(self.truth.job[t])
        self.kf.x[2] = float(self.truth.strength[t])  # the blank's strength, told
        self._pass += 1
