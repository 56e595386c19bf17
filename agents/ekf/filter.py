"""``WearEKF``: the shipped wear filter, its batch-first state-space model (``step``, ``vb_of``,
``outputs``, ``noise``; the particle filter runs the same functions) and its estimates.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import norm

from cnc_gym.agents.baselines import CUT_TIME, Estimate, EstimatorContext
from cnc_gym.agents.chip import ChipMonitor, ChipMonitorParams, jump_moments
from cnc_gym.agents.ekf.kalman import correct, finite_difference_jacobian, predict
from cnc_gym.agents.ekf.nominal import EDGE_STEP, edge_models, shape_modes
from cnc_gym.agents.ekf.pass_model import (
    CALIBRATION_PASSES,
    CALIBRATION_S_POINTS,
    CALIBRATION_VB_POINTS,
    CHIP,
    FD_STEP,
    FEED_FD_STEP,
    K_FLOOR,
    MEASURED,
    _inside,
    calibrate_pass_model,
    measured,
)
from cnc_gym.agents.ekf.settings import (
    AMPLITUDE_STD,
    RUL_MODES,
    RUL_SAMPLES,
    RUL_SEED,
    TOLD_VARIANCE,
    TORQUE_STD,
    Z_90,
    FilterSettings,
    chip_gate,
)
from cnc_gym.agents.measurements import columns, feed_families
from cnc_gym.effects.realism import ToolDraws
from cnc_gym.process.materials import get_tool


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
