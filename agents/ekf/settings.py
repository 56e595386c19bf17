"""What the filter is told: ``FilterSettings`` (the nominal noise terms and, for every published
shop-floor spread, the term that covers it) and the chip test's gate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from cnc_gym.agents.baselines import EstimatorContext
from cnc_gym.effects.realism import EdgeHazard

#: Floor of the measurement noise of the pass features [N m]: the sensor noise averaged over
#: a pass's thousands of samples (~1e-3 N m). The filter's R is the larger of this and the
#: pass model's residual spread (the entry/exit phase from pass to pass).
TORQUE_STD, AMPLITUDE_STD = 0.002, 0.002


#: Process noise per pass: VB [m], k, s (v1; the honest filter adds the published spreads).
PROCESS_STD = np.array([0.1e-6, 1e-4, 1e-5])


Z_90 = 1.6449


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


def chip_gate(dim: int) -> float:
    """The chip test's gate for a measurement of ``dim`` features (``CHIP_GATE``)."""
    return CHIP_GATE if dim == 2 else float(chi2.isf(CHIP_GATE_P, dim))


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
