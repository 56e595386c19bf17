"""A particle filter of the tool wear on the EKF's pass model: ``WearPF`` (the benchmark's ``pf``).

A chip is a jump of 20-60 um in one flute's wear. A Gaussian filter can only add the jump's
moments when it sees one; a particle filter carries the jump itself -- each particle chips by its
own size, on one of the tool's flutes -- and the measurements weigh the particles that chipped
large against those that chipped small. Where the edge/wear confound makes the posterior skewed
or two-humped, the particles hold that too.

**The filter** is ProgPy's ``ParticleFilter`` (NASA's Prognostics Python Packages,
``progpy.state_estimators``: propagate with process noise, weigh by the measurement likelihood,
resample, with filterpy's ``systematic_resample``) on a vectorised ``PrognosticsModel`` of the
pass model (``_model_class``).

**The model** is the shipped EKF's, nominal knowledge only (``cnc_gym.agents.ekf.WearEKF`` reset
on the same context: ``FilterSettings.nominal``, the pass models and edge responses of every job,
the shape modes, the chip monitor):

* state x = [VB_n, k, s, e_c, e_e, g_b, g_a, c] (``WearEKF``'s ``STATES`` and its chip state c,
  the largest flute's chip excess, 0 where no chipping is published), bounded as ProgPy's
  ``state_limits`` declare (VB_n >= 0, k >= ``K_FLOOR``, c >= 0);
* prior of a new tool: VB_n ~ U(0, VB0_max) itself (the EKF takes its moments), the rest the
  EKF's Gaussians;
* next state: VB_n moves along the nominal law's clock by k rho_j(s) per engaged second;
* process noise: the EKF's per-pass std of VB_n, k and s (and the strength's walk); the chips
  no one declared as VB_n's noise p(VB_max / VB_lim) E[j^2], as the EKF's Q (``hazard_chips``:
  instead each particle chips at the hazard -- measured worse, docs/model.md sec. 9.5); a chip
  the monitor declares (``cnc_gym.agents.chip.ChipMonitor``, the 1 x rev energy) is a jump in
  every particle, j ~ U(chip_range) on one of N flutes (on the largest flute c rises by j, on
  another by max(0, j - c)); after each resampling every state is moved by Liu & West's kernel
  (Liu & West 2001, "Combined parameter and state estimation in simulation-based filtering",
  in Doucet, de Freitas & Gordon, *Sequential Monte Carlo Methods in Practice*, ch. 10):
  x <- a x + (1 - a) mean + h L n, L L^T the particles' covariance, a = (3 delta - 1) /
  (2 delta), h^2 = 1 - a^2, which keeps the cloud's mean and covariance (the correlations of
  the edge/wear confound with them) while it refreshes the states that do not move (k, the edge
  factors, the shape deviates, c between chips) and that resampling would otherwise collapse
  onto a few values;
* measurement: the pass model h(VB_n + shapes + c / N, s) with its edge responses; R is the
  EKF's at the particles' mean (with the blank-to-blank strength's dh/ds term) times
  ``NOISE_SCALE``^2, whitened (ProgPy's likelihood is one independent Gaussian per output: the
  outputs are W h, W = L^-1, L L^T = R);
* tempering: a pass's likelihood is taken in powers phi_1 + phi_2 + ... = 1, each the largest
  that keeps the effective sample size at ``ESS_TARGET`` x N (``_temper``), with a resampling
  and the kernel between them (progressive correction: Oudjane & Musso 2000; adaptive as in
  Jasra et al. 2011): an outlier pass, which would leave one particle, moves the cloud in
  steps instead.

``NOISE_SCALE`` and ``DISCOUNT`` are fitted on the SOH benchmark's training lives
(``cnc_gym.benchmarks.pf_tuning``, ``results/pf_tuning.json``): at R as published the exact
posterior of the nominal model is far narrower than the EKF's linearised one, and on shop lives,
whose truth is richer than the model, confidently wrong (90 % coverage 0.4-0.5).

**Outputs**: VB = VB_n + shapes + c, the SOH and its std over the particles plus the pass model's
systematic error (``WearEKF.model_vb_variance`` at the particles' mean, which no filter can
average down); the RUL is the median over the particles of each one's engaged time to
VB_lim - c (its own predictive distribution; ``rul_samples``, ``rul_interval``).

Seeded: every tool starts from ``seed`` (the prior draws, the process noise and the resampling;
filterpy's resampler draws from numpy's global generator, which the filter seeds from its own and
then restores), so a life replayed twice gives the same track. The cost per pass is in
``benchmarks/results/filter_cost.json``.

Version history: 0.5 (issue 27) -- first release.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.stats import norm

from cnc_gym._util.validation import finite_scalar, flag, integer
from cnc_gym.agents.baselines import Estimate, EstimatorContext
from cnc_gym.agents.ekf import CHIP, CHIP_STATE, K_FLOOR, STATES, Z_90, WearEKF

#: Particles per tool, Liu & West's discount delta and every tool's seed.
PARTICLES, DISCOUNT, SEED = 1000, 0.995, 2027
#: R's standard deviation x this: the pass model's discrepancy on the shop floor (fitted on the
#: SOH benchmark's training lives: ``cnc_gym.benchmarks.pf_tuning``).
NOISE_SCALE = 6.0
#: Adaptive tempering (progressive correction): each step's power of the pass's likelihood keeps
#: the effective sample size at ``ESS_TARGET`` x N, in at most ``MAX_TEMPER_STEPS`` steps.
ESS_TARGET, MAX_TEMPER_STEPS = 0.5, 50
#: The particle state: the EKF's states and the chip excess.
PF_STATES = (*STATES, CHIP_STATE)
OUTPUTS = ("torque", "amplitude")


def _progpy():
    try:
        from progpy import PrognosticsModel
        from progpy.state_estimators import ParticleFilter
    except ImportError as exc:  # pragma: no cover - the extra is part of the test set-up
        raise ImportError("WearPF needs ProgPy: pip install 'cnc-gym[agents]' (progpy)") from exc
    return PrognosticsModel, ParticleFilter


@lru_cache(maxsize=1)
def _model_class():
    """The pass model as a vectorised ProgPy ``PrognosticsModel`` (module docstring); its
    functions are the EKF's model (``WearEKF.step``, ``outputs``) and the filter's noise on particle matrices."""
    PrognosticsModel, _ = _progpy()

    class PassParticles(PrognosticsModel):
        is_vectorized = True
        inputs = ["dt"]
        states = list(PF_STATES)
        outputs = list(OUTPUTS)
        state_limits = {"vb_n": (0.0, np.inf), "k": (K_FLOOR, np.inf), CHIP_STATE: (0.0, np.inf)}
        # a function as process_noise is ProgPy's documented hook for a noise model of one's own
        default_parameters = {"x0": {name: 0.0 for name in PF_STATES},
                              "process_noise": lambda m, x, dt=1: m.StateContainer(m.pf._noise(x.matrix))}

        def __init__(self, pf: "WearPF", **kwargs) -> None:
            self.pf = pf
            super().__init__(**kwargs)

        def next_state(self, x, u, dt):
            return self.StateContainer(self.pf.ekf.step(x.matrix, float(np.ravel(u["dt"])[0])))

        def output(self, x):
            z = self.pf._h(x.matrix)
            return self.OutputContainer({"torque": z[:, 0], "amplitude": z[:, 1]})

    return PassParticles


def _temper(log_lik: np.ndarray, left: float, target: float) -> float:
    """The largest power phi <= ``left`` of the likelihood whose weights exp(phi log_lik) keep
    the effective sample size >= ``target`` (bisection; Jasra, Stephens, Doucet & Tsagaris 2011,
    "Inference for Levy-driven stochastic volatility models via adaptive SMC", Scand. J. Stat.)."""
    def ess(phi):
        w = np.exp(phi * (log_lik - log_lik.max()))
        return w.sum() ** 2 / np.sum(w * w)

    if ess(left) >= target:
        return left
    low, high = 0.0, left
    for _ in range(30):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if ess(mid) >= target else (low, mid)
    return max(low, 1e-6 * left)


class WearPF:
    """The particle filter of the module docstring, with the baselines' interface (reset /
    update / estimate). ``particles``: how many per tool; ``seed``: every tool's first draw;
    ``discount``: Liu & West's delta in (0.5, 1] (1: no kernel); ``noise_scale``: R's std x
    this; ``hazard_chips``: each particle chips at the published hazard (else the undeclared
    chips are VB_n's noise, as in the EKF)."""

    def __init__(self, particles: int = PARTICLES, seed: int = SEED, discount: float = DISCOUNT,
                 noise_scale: float = NOISE_SCALE, hazard_chips: bool = False) -> None:
        self.hazard_chips = flag("hazard_chips", hazard_chips)
        self.n = integer("particles", particles, minimum=10)
        self.seed = integer("seed", seed, minimum=0)
        self.discount = finite_scalar("discount", discount)
        if not 0.5 < self.discount <= 1.0:
            raise ValueError(f"discount must be in (0.5, 1], got {discount!r}")
        self.noise_scale = finite_scalar("noise_scale", noise_scale, positive=True)
        self.context: EstimatorContext | None = None

    # ------------------------------------------------------------------ set-up
    def reset(self, context: EstimatorContext, first_observation=None) -> None:
        _, ParticleFilter = _progpy()
        self.ekf = ekf = WearEKF()  # the nominal settings, pass models, shapes and chip monitor
        ekf.reset(context)  # ValueError naming the features a layout lacks
        self.context, st = context, ekf.settings
        self.rng = np.random.default_rng(self.seed)
        n, rng = self.n, self.rng
        dim = ekf.kf.x.size
        x = np.zeros((len(PF_STATES), n))
        x[0] = rng.uniform(0.0, st.vb0_max, n)  # the prior itself, not its moments
        sd = np.sqrt(np.diag(ekf.kf.P)[1:CHIP])
        x[1:CHIP] = ekf.kf.x[1:CHIP, None] + sd[:, None] * rng.standard_normal((CHIP - 1, n))
        x[1] = np.maximum(x[1], K_FLOOR)
        self._dim = dim
        self._chips = ekf.chips is not None
        self._flutes = ekf.flutes if self._chips else 1
        self._q = np.sqrt(np.diag(ekf.kf.Q)[:3])  # the EKF's process noise (its prior's Q)
        self._W = np.eye(2)
        self._roughen, self._walk = False, True
        self.temper_steps = 0
        self.model = _model_class()(self)
        mean = self.model.StateContainer({k: float(v) for k, v in zip(PF_STATES, x.mean(axis=1))})
        self.filter = ParticleFilter(self.model, mean, num_particles=n, t0=0.0, dt=np.inf,
                                     resample_fcn=self._resample)
        self.filter.particles = self.model.StateContainer(x)
        self._t = 0
        self.alarm = None

    def _resample(self, weights) -> np.ndarray:
        """filterpy's systematic resampling, its draws from numpy's global generator seeded from
        the filter's own (the global state restored); the next step applies the kernel. (filterpy
        walks the weights' cumulative sum, which rounding can leave a hair below the last
        position, ~1e-12 per call: then it draws again.)"""
        from filterpy.monte_carlo import systematic_resample

        w = np.asarray(weights, dtype=float)
        w = w / w.sum()
        state = np.random.get_state()
        try:
            for attempt in range(3):
                np.random.seed(int(self.rng.integers(2**32)))
                try:
                    index = systematic_resample(w)
                    break
                except IndexError:
                    if attempt == 2:
                        raise
        finally:
            np.random.set_state(state)
        self._roughen = True
        return index

    # ------------------------------------------------------------------ the model on particles (states x n)
    def _kernel(self, x) -> np.ndarray:
        """Liu & West's kernel on every state (module docstring): x <- a x + (1 - a) mean + h L n,
        L L^T the particles' covariance, so the cloud keeps its mean and covariance, the states'
        correlations (the edge/wear confound) included; then the states' bounds."""
        if self.discount >= 1.0:
            return x
        a = (3.0 * self.discount - 1.0) / (2.0 * self.discount)
        mean = x.mean(axis=1, keepdims=True)
        w, V = np.linalg.eigh(np.cov(x, bias=True))
        L = V * np.sqrt(np.maximum(w, 0.0))
        return self._bounded(a * x + (1.0 - a) * mean + np.sqrt(1.0 - a * a) * (L @ self.rng.standard_normal(x.shape)))

    @staticmethod
    def _bounded(x) -> np.ndarray:
        """The states' bounds (``state_limits``; ProgPy would clip them with a warning)."""
        x[0] = np.maximum(x[0], 0.0)
        x[1] = np.maximum(x[1], K_FLOOR)
        x[CHIP] = np.maximum(x[CHIP], 0.0)
        return x

    def _noise(self, x) -> np.ndarray:
        """The process noise of a pass (module docstring): the EKF's Gaussian walk and the
        chips of the hazard, once per pass (``_walk``); ProgPy's calls within a pass's tempering
        steps only bound the states."""
        rng, st, n = self.rng, self.ekf.settings, x.shape[1]
        out = np.array(x, dtype=float)
        if self._walk:
            out[:3] += self._q[:, None] * rng.standard_normal((3, n))
            if st.chip_hazard is not None:
                p = st.chip_hazard.probability(self.ekf.vb_max_of(out) / self.context.vb_limit)
                if self._chips and self.hazard_chips:  # each particle chips at the hazard
                    hit = rng.uniform(size=n) < p
                    out[CHIP] += np.where(hit, self._jump(out[CHIP]), 0.0)
                else:  # the chips no one declared as VB_n's noise, as the EKF's Q
                    out[0] += np.sqrt(p * st.chip_mean_square) * rng.standard_normal(n)
        return self._bounded(out)

    def _jump(self, c) -> np.ndarray:
        """The rise of the largest flute's excess when each particle chips once: j ~ U(chip_range)
        on one of N flutes (j on the largest one, else max(0, j - c))."""
        lo, hi = self.ekf.settings.chip_range
        n = c.size
        j = self.rng.uniform(lo, hi, n)
        same = self.rng.uniform(size=n) < 1.0 / self._flutes
        return np.where(same, j, np.maximum(j - np.maximum(c, 0.0), 0.0))

    def _h(self, x) -> np.ndarray:
        """(n, 2) whitened predicted [mean torque, tooth amplitude] of each particle: the EKF's
        own measurement model on the cloud (``WearEKF.outputs``)."""
        return self.ekf.outputs(x).T @ self._W.T

    # ------------------------------------------------------------------ interface
    def update(self, observation) -> None:
        if self.context is None:
            raise RuntimeError("call reset(context) before update()")
        ekf = self.ekf
        obs, dt = ekf.begin_pass(observation)  # the layout's check, the pass's engaged seconds, the job
        x = self.filter.particles.matrix
        ekf.kf.x = x[:self._dim].mean(axis=1)
        # R as the EKF's (with the blank-to-blank strength's dh/ds term), whitened: ProgPy's
        # likelihood is one independent Gaussian per output, so the outputs are W h, W = L^-1
        self._W = np.linalg.inv(np.linalg.cholesky(ekf.noise(ekf.kf.x, dt)[1])) / self.noise_scale
        self.alarm = ekf.chips.update(obs) if self._chips else None
        if self._roughen:  # the kernel after the last resampling
            x, self._roughen = self._kernel(np.array(x, dtype=float)), False
        self._walk = True  # the pass's process noise
        x = self._noise(ekf.step(x, dt))
        if self.alarm is not None:  # a declared chip: a jump in every particle
            x[CHIP] += self._jump(x[CHIP])
        self.filter.particles = self.model.apply_limits(self.model.StateContainer(x))
        self._walk = False
        z = self._W @ ekf.measurement(obs)[:2]
        measurement = dict(zip(OUTPUTS, map(float, z)))
        self._t += 1
        done, step = 0.0, 0
        while done < 1.0:  # adaptive tempering: the likelihood in powers that keep ESS >= N / 2
            if self._roughen:  # the kernel after the last step's resampling, before the power is chosen
                self.filter.particles = self.model.StateContainer(self._kernel(self.particles()))
                self._roughen = False
            log_lik = -0.5 * np.sum((self._h(self.filter.particles.matrix) - z) ** 2, axis=1)
            phi = 1.0 - done if step + 1 >= MAX_TEMPER_STEPS else _temper(log_lik, 1.0 - done, ESS_TARGET * self.n)
            self.filter.parameters["measurement_noise"] = dict.fromkeys(OUTPUTS, 1.0 / np.sqrt(phi))
            done, step = done + phi, step + 1
            self.filter.estimate(self._t - 1 + min(done, 1.0), {"dt": 0.0}, measurement)
        self.temper_steps = step
        ekf.kf.x = self.filter.particles.matrix[:self._dim].mean(axis=1)

    def particles(self) -> np.ndarray:
        """The particles (``PF_STATES`` x n) after the last update."""
        return np.array(self.filter.particles.matrix, dtype=float)

    def estimate(self) -> Estimate:
        c = self.context
        if c is None:
            raise RuntimeError("call reset(context) before estimate()")
        x = self.particles()
        vb = self.ekf.vb_max_of(x)
        self.ekf.kf.x = x[:self._dim].mean(axis=1)
        var = float(vb.var()) + self.ekf.model_vb_variance()
        mean_vb = float(vb.mean())
        rul = float(np.median(self.rul_samples()))
        pass_time = self.ekf.pass_time
        rul_passes = rul / pass_time if pass_time > 0 else float("inf")
        return Estimate(1.0 - mean_vb / c.vb_limit, float(np.sqrt(var)) / c.vb_limit, mean_vb, rul_passes, rul)

    def rul_samples(self) -> np.ndarray:
        """Each particle's engaged seconds from its VB_n to VB_lim - c at its k and s (the last
        job's rate: ``WearEKF._time_to_limit``)."""
        x = self.particles()
        chip = np.maximum(x[CHIP], 0.0) if self._chips else 0.0
        return self.ekf.time_to_limit(np.maximum(x[0], 0.0), np.maximum(x[1], K_FLOOR), x[2], chip)

    def rul_interval(self, level_z: float = Z_90) -> tuple[float, float]:
        """The particles' RUL quantiles at -+z (engaged seconds; the 90 % interval by default)."""
        tail = float(norm.cdf(-level_z))
        low, high = np.quantile(self.rul_samples(), [tail, 1.0 - tail])
        return float(low), float(high)
