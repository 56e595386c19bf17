"""Gymnasium environments of cnc-gym: tool state-of-health estimation and tool maintenance.

``CNCMillingEnv`` (``gym.make("CNCMill-v0")``)
    An episode is one tool's life: a new tool (small random initial wear) cuts one part per
    step, pass after pass, at full physics resolution (every sample at the scenario's rate,
    5 kHz by default). The tool wear is hidden; the agent sees what a machine's controller
    sees.

    **Observation** (``obs_mode="features"``, float32 Box of shape (28,) with the default
    channels, finite bounds): the feature vector of ``cnc_gym.machine.features`` (one layout for the
    env, the agents, the demo and the docs; ``env.unwrapped.feature_layout`` names every
    entry):

    | index | feature | unit |
    |---|---|---|
    | 0-4 | spindle torque while the tool is engaged: mean, std, RMS, peak abs, energy at the tooth-passing frequency | N m, N m, N m, N m, (N m)^2 |
    | 5-9 | spindle speed, the same five | rad/s, ..., (rad/s)^2 |
    | 10-14 | motor current, the same five | A, ..., A^2 |
    | 15 | commanded spindle speed | rad/s |
    | 16 | commanded feed of the cutting moves | m/s |
    | 17 | programmed depth of cut | m |
    | 18 | material id (``scenarios.MATERIAL_IDS``) | - |
    | 19 | cumulative engaged cutting time of this tool | s |
    | 20-25 | per channel: mean while not engaged (air cut, approach, exit), energy at the spindle frequency (1 x rev) | N m, (N m)^2, rad/s, ..., A^2 |
    | 26 | programmed radial depth of cut a_e (the tool diameter in a slot) | m |
    | 27 | path kind (``features.PATH_IDS``) | - |

    Entries 0-19 are those of cnc-gym 0.1. With ``channels=(...)`` every selected channel
    has its five statistics (in the order given), then entries 15-19's conditions, then the
    per-channel extras and the part's conditions. The energy at a frequency f is the squared
    amplitude of that DFT component. ``obs_mode="signals"``: a (C, window) float32 array --
    the channels while engaged, resampled to ``window`` points.

    **Action** Box(-1, 1, (1,)): the agent's SOH estimate, SOH_est = (a + 1) / 2.

    **Reward** -|SOH_est - SOH_true|, SOH_true = clip(1 - VB / VB_limit, 0, 1): in [-1, 0].

    **Termination** when VB reaches the tool's VB_limit (end of life); **truncation** at the
    scenario's pass budget (the registered ``max_episode_steps`` is a safety cap above it). The
    observation bounds are those of the scenario's machine and realism (a worst-case tool on
    it, see ``observation_bounds``); ``reset(options={"scenario": ...})`` switches among the
    scenarios named at construction (``scenarios=(...)``; the space is the union of theirs).

    **Realism** ``realism="shop"`` (default): every built-in shop-floor effect of
    ``cnc_gym.effects`` (one module each; a plug-in joins with ``Realism.with_effect``) -- runout, tool-to-tool edge coefficients, material batches, spindle
    warm-up, sensor gain / offset / drift / outliers / drops, wear-curve shape, chipping --
    at its default spread; ``"clean"``: none of them (cnc-gym 0.1's episodes). The tool's VB
    is its most worn flute's.

    **info** (ground truth the agent must not see): ``vb`` [m], ``soh``, ``beta`` (mean in-cut
    equivalent spindle friction, N m s/rad), ``tool_life_used`` [%], ``pass_index``,
    ``cutting_time`` [s of real contact], ``scenario`` (its parameters, the realism's switches,
    the episode's draws and the current part's: strength, spindle warm-up, chips, per-flute
    wear, sensor walk), and with ``record_signals=True`` the pass's per-sample ``signals``.

``CNCMillMaintenanceEnv`` (``gym.make("CNCMillMaintenance-v0")``)
    The same machine; Discrete(2): 0 = continue, 1 = replace the tool before the next pass.
    A shift of ``shift_passes`` passes across as many tools as needed; see the class.

``CNCMillingVectorEnv`` and ``CNCMillMaintenanceVectorEnv`` (``gym.make_vec(...,
vectorization_mode="vector_entry_point")``)
    The native vector envs of the two tasks: all sub-envs through one batched simulator,
    sub-env i seeded ``seed + i`` exactly the single env seeded ``seed + i`` (the single and
    the vector env of a task run the same rule object). Gymnasium's ``autoreset_mode``
    ``NEXT_STEP`` (default) or ``SAME_STEP``; ``render_mode="rgb_array"``: a tuple of the
    sub-envs' frames.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from functools import lru_cache

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from cnc_gym._util.validation import finite_scalar, flag, positive_int
from cnc_gym.machine.acquisition import get_acquisition
from cnc_gym.machine.features import PATH_IDS, FeatureLayout, conditions_vector, layout, pass_features
from cnc_gym.process.materials import MATERIALS, get_tool
from cnc_gym.effects.realism import DEFAULT_REALISM, EdgeHazard, Realism, ToolDraws, get_realism
from cnc_gym.shop.scenarios import (DEFAULT_SCENARIO, EpisodeParams, build_simulator, draw_episode, episode, gcode_scenario,
                               get_scenario, reset_tools)
from cnc_gym.machine.sensors import DEFAULT_CHANNELS, check_channels
from cnc_gym.sim.pool import MachinePool
from cnc_gym.sim.program import check_pass_size
from cnc_gym.sim.results import PassResult

OBS_MODES = ("features", "signals")
#: Features of cnc-gym 0.1 (the first entries of the default observation, in that order).
N_FEATURES = 20
DEFAULT_WINDOW = 1024


def _check_choice(field: str, value, choices) -> None:
    if value not in choices:
        raise ValueError(f"{field} must be one of {list(choices)}, got {value!r}")


def pass_signals(res: PassResult, row: int, window: int) -> np.ndarray:
    """(C, window): the sensed channels while engaged, linearly resampled."""
    cut = res.contact[row] if res.contact[row].any() else res.programmed_cut
    grid = np.linspace(0.0, cut.sum() - 1.0, window)
    idx = np.arange(int(cut.sum()))
    return np.stack([np.interp(grid, idx, sig[row, cut]) for sig in res.signals.values()])


#: Observation bounds: 2 x the largest feature of a worst-case tool (every spread at its
#: corner, VB past the limit, the most noise) plus the sensor chain's offsets, walks, noise
#: and outliers; energies as squared amplitudes of the same envelope.
BOUND_MARGIN = 2.0
#: Worst-case wear of the bounds' pass: x VB_lim, or VB_lim + this x the wear of one pass of
#: the fastest-wearing tool at the limit, whichever is larger (the episode ends at VB_lim;
#: its last pass may overshoot, and a chip adds to one flute).
BOUND_WEAR = 1.2
#: Wear-rate multiplier that holds a tool's wear during one pass (the bounds' sharp pass).
NO_WEAR = 1e-12
#: Standard deviations of the Gaussian draws (offsets, walks, noise) the bounds allow.
BOUND_SIGMAS = 6.0


def _worst_case_pass(sc, realism, channels, noise, wear_scale):
    """One noise-free pass of a worst-case tool of scenario ``sc`` under ``realism``, and
    the per-channel allowance of its sensor chain (offsets, walk, noise, outliers)."""
    r = sc.randomization
    strength = (1 + r.strength_spread)
    draws = {}
    on = [(effect, spec) for effect, spec in realism.active() if spec.enabled]
    for effect, spec in on:  # each effect's corner: the worst tool and blank it makes
        strength *= effect.bound_strength(spec)
        draws.update(effect.bound_draws(spec))
    tool = ToolDraws(**draws)
    vb_limit = get_tool(sc.tool).vb_limit
    fastest = (1 + r.wear_rate_spread) * wear_scale
    ep = episode(sc, rate_multiplier=fastest, strength=strength, initial_vb=vb_limit, noise=0.0, tool=tool,
                 channels=channels)
    # the built-in effects' corners are their draws and states; a plug-in effect also runs
    # its contributions to the pass
    sim = build_simulator(sc, [ep], channels=channels, realism=replace(Realism.off(), extra=realism.extra))
    for effect, spec in on:
        effect.bound_state(spec, sim.state)
    sim.state.vb[:] = 0.0
    sim.state.rate_multiplier[:] = NO_WEAR
    sharp = sim.run_pass([np.random.default_rng(0)])  # a new tool: the level the energies start from
    sim.state.vb[:] = vb_limit
    sim.state.rate_multiplier[:] = fastest
    first = sim.run_pass([np.random.default_rng(0)])  # the wear of one pass of the fastest tool at the limit
    overshoot = float(first.vb[0, -1]) - vb_limit
    # the last pass of a life: it starts just below the limit and may overshoot it by a pass's
    # wear; the thesis's load grows with the tool's cutting time, so at a whole life's
    sim.state.vb[:] = max(BOUND_WEAR * vb_limit, vb_limit + BOUND_WEAR * overshoot)
    sim.state.cut_time[:] = sc.pass_budget * first.cutting_time
    res = sim.run_pass([np.random.default_rng(0)])
    # every pass: the worst wear may also stall or saturate the drive (a lower speed, energies
    # away from the programmed tooth frequency)
    feats = np.max([np.abs(pass_features(p, [0], sc.part(), 0.0, sc.sample_rate, layout(channels))[0])
                    for p in (sharp, first, res)], axis=0)
    duration = sc.pass_budget * float(res.t[-1] + 1.0 / sc.sample_rate)  # machine time of a whole life
    # the noisiest sensor chain of the realism (its own recipe), with the largest per-tool offset
    chain = episode(sc, noise=noise, noise_scale=r.noise_scale_range[1], realism=realism, channels=channels).sensors
    allowance = {}
    for c, name in enumerate(channels):
        sigma = np.hypot(chain.noise_std[c], chain.quantization[c] / np.sqrt(12.0))  # noise and rounding
        gain, offset = 1.0, 0.0  # the effects' per-tool calibration errors of the channel (e.g. sensor drift)
        for effect, spec in on:
            g, o = effect.sensor_bound(spec, name, chain.walk_std[c] > 0, BOUND_SIGMAS)
            gain, offset = gain * g, offset + o
        extra = BOUND_SIGMAS * (offset + chain.walk_std[c] * np.sqrt(duration)) + chain.outlier_size[c]
        allowance[name] = (gain, extra + BOUND_SIGMAS * sigma + chain.quantization[c], sigma)
    cut_samples = max(int(res.contact[0].sum()), 1)
    return feats, allowance, duration, cut_samples


@lru_cache(maxsize=64)
def _feature_bounds(scenario, realism, channels, noise, wear_scale) -> tuple[np.ndarray, np.ndarray]:
    lay = layout(channels)
    feats, allowance, duration, n_cut = _worst_case_pass(scenario, realism, channels, noise, wear_scale)
    lo, hi = np.zeros(lay.size), np.zeros(lay.size)
    for name in channels:
        gain, extra, sigma = allowance[name]
        s = lay.channel(name)
        for k, stat in zip(range(s.start, s.stop), ("mean", "std", "rms", "peak", "tooth_energy")):
            if stat == "tooth_energy":
                amp = np.sqrt(max(feats[k], 0.0)) * gain + BOUND_SIGMAS * 2 * sigma / np.sqrt(n_cut)
                hi[k] = (BOUND_MARGIN * amp) ** 2 + 1e-12
            elif stat == "std":
                hi[k] = BOUND_MARGIN * (abs(feats[k]) * gain + 2 * sigma) + 1e-12
            else:
                hi[k] = BOUND_MARGIN * (abs(feats[k]) * gain + extra) + 1e-12
        lo[s.start] = -hi[s.start]  # the mean may be of either sign
        k_air, k_rev = lay.index(f"{name}.air_mean"), lay.index(f"{name}.rev_energy")
        hi[k_air] = BOUND_MARGIN * (abs(feats[k_air]) * gain + extra) + 1e-12
        lo[k_air] = -hi[k_air]
        amp = np.sqrt(max(feats[k_rev], 0.0)) * gain + BOUND_SIGMAS * 2 * sigma / np.sqrt(n_cut)
        hi[k_rev] = (BOUND_MARGIN * amp) ** 2 + 1e-12
    part = scenario.part()
    flute_length = get_tool(scenario.tool).geometry.flute_length  # a depth no program exceeds
    for name, value in (("spindle_speed", part.spindle_speed), ("feed", part.feed),
                        ("depth", part.depth or flute_length), ("radial_depth", part.radial_depth or flute_length)):
        hi[lay.index(name)] = BOUND_MARGIN * value
    hi[lay.index("material_id")] = len(MATERIALS)
    hi[lay.index("path_id")] = len(PATH_IDS)
    hi[lay.index("cutting_time")] = BOUND_MARGIN * duration
    return lo.astype(np.float32), hi.astype(np.float32)


def union_bounds(bounds) -> tuple[np.ndarray, np.ndarray]:
    """The smallest (low, high) pair holding every (low, high) of ``bounds``."""
    return np.min([b[0] for b in bounds], axis=0), np.max([b[1] for b in bounds], axis=0)


def observation_bounds(core: "_Episodes") -> tuple[np.ndarray, np.ndarray]:
    """Finite float32 bounds of the observation of ``core``'s scenario, realism, channels
    and noise: from the machine the scenario runs (a worst-case pass on it), not from a
    catalogue of every motor. ``signals`` mode: each channel's peak bound."""
    lo, hi = union_bounds([_feature_bounds(job, core.realism, core.channels, core.noise, core.wear_scale)
                           for job in core.jobs])
    if core.obs_mode == "signals":
        peak = np.array([hi[core.layout.index(f"{c}.peak")] for c in core.channels])
        top = np.repeat(peak[:, None], core.window, axis=1).astype(np.float32)
        return -top, top
    return lo, hi


class _Episodes:
    """Scenario, simulator and episode bookkeeping for N sub-environments (N = 1 for the
    single env): the one core both env classes use."""

    def __init__(self, n: int, scenario: str, noise: float, randomize: bool, obs_mode: str, window: int,
                 pass_budget: int | None = None, wear_scale: float = 1.0, workers: int = 1,
                 sample_rate: float | None = None, realism=DEFAULT_REALISM, channels=DEFAULT_CHANNELS,
                 program=None, stock=None, acquisition=None) -> None:
        _check_choice("obs_mode", obs_mode, OBS_MODES)
        noise = finite_scalar("noise", noise, nonnegative=True)
        window = positive_int("window", window)
        if window < 8:
            raise ValueError(f"window must be an integer >= 8, got {window!r}")
        self.n, self.noise, self.randomize, self.obs_mode, self.window = n, noise, flag("randomize", randomize), obs_mode, int(window)
        self.realism = get_realism(realism)
        self.channels = check_channels(channels)
        self.layout: FeatureLayout = layout(self.channels)
        self.scenario = get_scenario(scenario)
        if program is not None:
            self.scenario = gcode_scenario(self.scenario, program, stock)
        elif stock is not None:
            raise ValueError(f"stock is for a G-code program: give program=..., got stock={stock!r} alone")
        if pass_budget is not None:
            self.scenario = replace(self.scenario, pass_budget=positive_int("pass_budget", pass_budget))
        if sample_rate is not None:
            self.scenario = replace(self.scenario, sample_rate=finite_scalar("sample_rate", sample_rate, positive=True))
        self.wear_scale = finite_scalar("wear_scale", wear_scale, positive=True)
        self.acquisition = None if acquisition is None else get_acquisition(acquisition)
        if self.acquisition is not None:
            try:
                self.acquisition.factor(self.scenario.sample_rate)
            except ValueError:
                raise ValueError(f"acquisition={self.acquisition.name!r} samples at {self.acquisition.rate} Hz: "
                                 f"sample_rate={self.scenario.sample_rate} Hz must be an integer multiple of it") from None
        # default: one block per core (the kernels release the GIL, so blocks run in parallel)
        self.workers = min(default_workers() if workers is None else positive_int("workers", workers), n)
        self.sim: MachinePool | None = None
        self.params: list[EpisodeParams | None] = [None] * n
        self.jobs = self.scenario.job_scenarios()  # one scenario per job of the mix (or the scenario)
        self.parts = [job.part() for job in self.jobs]
        self.steps = np.zeros(n, dtype=int)
        self._info_memo: dict = {}  # (row, job) -> (the tool's EpisodeParams, its static info)
        # the size of a pass is checked before anything is allocated
        check_pass_size([job.program() for job in self.jobs], self.scenario.sample_rate, n)

    def build(self, rows_params: dict[int, EpisodeParams]) -> None:
        params = [rows_params[k] for k in range(self.n)]
        bounds = np.linspace(0, self.n, self.workers + 1).round().astype(int)
        self.sim = MachinePool([build_simulator(self.scenario, params[lo:hi], wear_scale=self.wear_scale,
                                                realism=self.realism, channels=self.channels)
                                for lo, hi in zip(bounds[:-1], bounds[1:])])
        self.params = params

    def reset_rows(self, rows, rngs) -> None:
        drawn = {k: draw_episode(self.scenario, rngs[k], self.randomize, self.noise, self.realism, self.channels)
                 for k in rows}
        if self.sim is None:
            self.build(drawn)
        else:
            reset_tools(self.sim, rows, [drawn[k] for k in rows], wear_scale=self.wear_scale)
            for k in rows:
                self.params[k] = drawn[k]
        for k in rows:
            self.steps[k] = 0

    def next_job(self, row: int) -> int:
        """The job of machine ``row``'s next part."""
        return int(self.sim.state_row(row, part=False).job[0])

    def observation(self, cut, row: int) -> np.ndarray:
        """Observation of machine ``row`` after ``cut`` = (PassResult, its row there, job)
        from :meth:`advance`; ``cut`` None: the reset observation (the tool has not cut yet:
        what the controller knows of the first part)."""
        if self.obs_mode == "signals":
            if cut is None:
                return np.zeros((len(self.channels), self.window), dtype=np.float32)
            res, r, _ = cut
            return pass_signals(res, r, self.window).astype(np.float32)
        if cut is None:
            return conditions_vector(self.parts[self.next_job(row)], self.sim.cut_time[row], self.layout)[0].astype(np.float32)
        res, r, job = cut
        return self.features(res, [r], [row], job)[0]

    def features(self, res: PassResult, rows, machines, job: int) -> np.ndarray:
        """float32 features of rows ``rows`` of ``res`` (machines ``machines``, a part of ``job``)."""
        return pass_features(res, rows, self.parts[job], self.sim.cut_time[np.asarray(machines, dtype=int)],
                             self.scenario.sample_rate, self.layout).astype(np.float32)

    def vb(self, row: int) -> float:
        """The tool's VB (its most worn flute) [m]."""
        return float(self.sim.vb_max[row])

    def ended(self, row: int) -> bool:
        """The tool reached its VB limit."""
        return bool(self.sim.vb_max[row] >= self.sim.vb_limit[row])

    def info(self, cut, row: int, record_signals: bool) -> dict:
        """Ground truth of machine ``row`` after ``cut`` (see :meth:`observation`)."""
        sim = self.sim
        res, r, job = cut if cut is not None else (None, None, self.next_job(row))
        vb = self.vb(row)
        limit = float(sim.vb_limit[row])
        engaged = res.contact[r] if res is not None else None
        info = {
            "vb": vb,
            "soh": float(1.0 - vb / limit),
            "beta": float(res.beta[r, engaged].mean()) if res is not None and engaged.any() else 0.0,
            "tool_life_used": float(res.tool_life_used[r, -1]) if res is not None else 0.0,
            "pass_index": int(self.steps[row]),
            "cutting_time": float(sim.cut_time[row]),
            "scenario": {**self._static_info(row, job), **self.part_info(row)},
        }
        if record_signals and res is not None:
            info["signals"] = {name: getattr(res, name)[r].copy() for name in
                               ("true_torque", "true_speed", "true_current", "contact", "depth", "vb", "beta",
                                "tangential", "normal")}
            info["signals"].update({name: sig[r].copy() for name, sig in res.signals.items()})
            info["signals"]["t"] = res.t.copy()
        if self.acquisition is not None and res is not None:
            info["acquired"] = self.acquisition.record_channels({name: sig[r] for name, sig in res.signals.items()},
                                                                self.scenario.sample_rate)
        return info

    def _static_info(self, row: int, job: int) -> dict:
        """The scenario's, the realism's and the tool's draws for ``info`` (fixed over an
        episode: built once per tool and job, handed out as a fresh copy)."""
        params = self.params[row]
        memo = self._info_memo.get((row, job))
        if memo is None or memo[0] is not params:
            memo = (params, {**self.jobs[job].parameters(), "job": job, **self.realism.info(), **params.as_info()})
            self._info_memo[(row, job)] = memo
        return {key: list(value) if isinstance(value, list) else value for key, value in memo[1].items()}

    def part_info(self, row: int) -> dict:
        """The per-part and per-pass draws of machine ``row`` now (truth, for ``info``)."""
        st = self.sim.state_row(row, part=False)
        out = {}
        for effect, _ in self.realism.active():
            out.update(effect.pass_info(st))
        return {**out, "flute_wear": st.flute_wear[0].tolist(), "sensor_walk": st.sensor_walk[0].tolist()}

    def advance(self, rngs, rows=None) -> dict:
        """One part for all machines, or for ``rows`` (``rngs`` indexed by machine): the
        machines' cuts {machine: (PassResult, its row there, job)}; ``self.groups`` keeps the
        PassResults by job (machines on the same job share one)."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=int)
        self.groups = self.sim.run_parts([rngs[k] for k in rows], rows=rows)
        self.steps[rows] += 1
        return {int(m): (g.result, i, g.job) for g in self.groups for i, m in enumerate(g.rows)}

    @property
    def obs_shape(self) -> tuple[int, ...]:
        """Shape of one machine's observation."""
        return (self.layout.size,) if self.obs_mode == "features" else (len(self.channels), self.window)

    def observations(self, cuts: dict, rows) -> np.ndarray:
        """(len(rows), ...) float32 observations of machines ``rows`` after ``cuts`` (the
        answer of :meth:`advance` for those rows): the features of the machines on one job in
        one call."""
        out = np.empty((len(rows),) + self.obs_shape, dtype=np.float32)
        if self.obs_mode == "features":
            at = {int(k): i for i, k in enumerate(rows)}
            for g in self.groups:
                out[[at[int(m)] for m in g.rows]] = self.features(g.result, np.arange(g.rows.size), g.rows, g.job)
        else:
            for i, k in enumerate(rows):
                out[i] = self.observation(cuts[int(k)], int(k))
        return out

    def frame(self, row: int, cut) -> np.ndarray:
        """RGB frame (H, W, 3) uint8 of machine ``row`` (``cnc_gym.viz.figures.render_machine``):
        its part and the torque of ``cut`` (see :meth:`observation`; None: no pass yet)."""
        from cnc_gym.viz.figures import render_machine

        block = int(np.searchsorted(self.sim.offsets, row, side="right")) - 1
        sim, local = self.sim.sims[block], int(row - self.sim.offsets[block])
        zmap = _MachineRow(sim.zmap, heights=sim.zmap.heights[local:local + 1])
        last = None if cut is None else _MachineRow(cut[0], torque=cut[0].torque[cut[1]:cut[1] + 1])
        return render_machine(_MachineRow(sim, zmap=zmap), last)


class _MachineRow:
    """One machine of a multi-machine object (simulator, Z-map, pass) seen as its machine 0,
    as ``render_machine`` draws it: the per-machine attributes given here, the rest the
    object's own."""

    def __init__(self, whole, **per_machine) -> None:
        self._whole = whole
        self.__dict__.update(per_machine)

    def __getattr__(self, name: str):
        return getattr(self.__dict__["_whole"], name)


def default_workers() -> int:
    """The vector envs' default thread blocks: the cores this process may use
    (``os.sched_getaffinity``; ``os.cpu_count()`` where that is not available)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on every platform
        return os.cpu_count() or 1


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


class CNCMillingEnv(gym.Env):
    """Tool state-of-health estimation on a CNC milling machine (see the module docstring).

    Parameters
    ----------
    scenario : name in ``cnc_gym.shop.scenarios.SCENARIOS`` (default ``"steel-slot"``)
    obs_mode : "features" (default) or "signals"
    noise : scale of the default sensor noise (1 = nominal)
    randomize : draw the episode's tool, material and sensor spread from ``np_random``
    record_signals : put the pass's per-sample signals in ``info["signals"]``
    window : length of the ``obs_mode="signals"`` observation
    pass_budget : passes before truncation (default: the scenario's)
    wear_scale : factor on every tool's wear rate (1 = the calibrated law; larger for short
        episodes, e.g. tests or curricula)
    sample_rate : physics sample rate [Hz] instead of the scenario's (5 kHz): every sample at
        that rate is still computed; below 5 kHz the drive's loops are slower (docs/model.md §6)
    realism : "shop" (default: every built-in shop-floor effect of ``cnc_gym.effects`` at its
        default spread), "clean" (none: cnc-gym 0.1's physics) or a ``realism.Realism``
    channels : the sensed channels (``cnc_gym.machine.sensors.CHANNELS``), default torque, speed,
        current; e.g. ``("torque", "speed", "current", "power", "feed_current_x",
        "feed_current_y")``
    scenarios : further scenarios ``reset(options={"scenario": ...})`` may switch to (the
        observation space covers them all)
    render_mode : None, "rgb_array" or "human"
    program : a G-code part (a file, or a name of the part library ``cnc_gym/shop/parts``), or a
        list of them (a job mix of equal weights): the scenario's machine, tool and material
        cut it instead of the scenario's program (``cnc_gym.shop.gcode``, ``scenarios.gcode_scenario``)
    stock : (length, width, height) [m] of the block the program cuts (its corner at the
        program's origin, its top at z = height); default the scenario's block
    acquisition : None (default), a name in ``cnc_gym.machine.acquisition.ACQUISITIONS`` (``"nasa"``:
        the NASA milling data set's 250 Hz, its low-pass and mains line) or an ``Acquisition``:
        every pass's sensed channels as that chain records them in ``info["acquired"]``
        (channel -> samples, and ``"t"`` [s]), to set beside a measured signal

    Version History
    ---------------
    The id stays ``CNCMill-v0``; the history is by package version (CHANGELOG.md).

    * cnc-gym 0.4.0 (unreleased, CNCMill-v0): the sensor noise is drawn by ``cnc_gym.machine.noise``
      (same distribution, another stream): a seed gives other episodes than under 0.3.0.
      The nasa-cast-iron and nasa-steel blanks are 178 mm long (0.3.0: 60 mm; NASA's
      workpiece side), so their passes hold a steady full engagement, last 34 s (0.3.0:
      19 s) and their tools live fewer passes. New argument ``acquisition`` (``info["acquired"]``).
      Spaces, observations' layout, rewards and the other ``info`` keys are unchanged.
    * cnc-gym 0.3.0 (CNCMill-v0): the features observation has 28 entries with the default
      channels (0.1.0: 20). Entries 0-19 are unchanged; appended are ``torque.air_mean``,
      ``torque.rev_energy``, ``speed.air_mean``, ``speed.rev_energy``, ``current.air_mean``,
      ``current.rev_energy`` (20-25), ``radial_depth`` (26) and ``path_id`` (27). Read them
      by name, ``env.unwrapped.feature_layout.index("torque.air_mean")``: positions depend
      on ``channels``. Default ``realism="shop"`` (0.1.0 had no such option and ran what is
      now ``"clean"``). The wear presets are recalibrated (a break-in amplitude in the
      three-stage law), so tool lives and wear curves differ from 0.1.0 under either
      realism. VB (``info["vb"]`` and the termination test) is the most worn flute's. The
      observation bounds are the scenario's own (0.1.0: one bound for every scenario), and
      ``reset(options={"scenario": ...})`` switches only to scenarios named in
      ``scenarios=(...)``. New arguments ``realism``, ``channels``, ``scenarios``,
      ``program``, ``stock``; new scenario ``job-shop``. Action, reward, termination at
      VB_limit and truncation at the pass budget are unchanged.
    * cnc-gym 0.1.0 (CNCMill-v0): initial release. 20 features (per torque, speed and
      current: mean, std, rms, peak, tooth_energy; then spindle_speed, feed, depth,
      material_id, cutting_time) or (3, window) signals; action Box(-1, 1, (1,)), the SOH
      estimate; reward -|SOH_est - SOH_true|; terminated at VB_limit, truncated at the
      scenario's pass budget; scenarios steel-slot, aluminium-side, nasa-cast-iron,
      nasa-steel, thesis.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 2}

    def __init__(self, scenario: str = DEFAULT_SCENARIO, obs_mode: str = "features", noise: float = 1.0,
                 randomize: bool = True, record_signals: bool = False, window: int = DEFAULT_WINDOW,
                 pass_budget: int | None = None, wear_scale: float = 1.0, sample_rate: float | None = None,
                 realism=DEFAULT_REALISM, channels=DEFAULT_CHANNELS, scenarios=(),
                 render_mode: str | None = None, program=None, stock=None, acquisition=None) -> None:
        super().__init__()
        if render_mode is not None:
            _check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.record_signals = flag("record_signals", record_signals)
        self._kwargs = dict(noise=noise, randomize=randomize, obs_mode=obs_mode, window=window, pass_budget=pass_budget,
                            wear_scale=wear_scale, sample_rate=sample_rate, realism=realism, channels=channels,
                            program=program, stock=stock, acquisition=acquisition)
        self._core = _Episodes(1, scenario, **self._kwargs)
        self._default_scenario = scenario
        if isinstance(scenarios, str) or not isinstance(scenarios, (tuple, list)):
            raise ValueError(f"scenarios must be a tuple of scenario names, got {scenarios!r}")
        self._scenarios = tuple(dict.fromkeys((scenario, *scenarios)))
        for name in self._scenarios:
            get_scenario(name)  # KeyError listing the valid names
        self._set_spaces()
        self._set_rule(_EstimationRule())
        self._last = None  # the last cut (PassResult, its row, job); None since a reset

    @property
    def feature_layout(self) -> FeatureLayout:
        """Names, units and slices of the features observation (``cnc_gym.machine.features``)."""
        return self._core.layout

    @property
    def nominal(self) -> tuple:
        """(scenario, realism) of the episode's nominal knowledge: the scenario's parameters
        (its program, tool, material, machine) and the realism whose published spreads the
        nuisances are drawn from -- what ``EstimatorContext.from_env`` gives a method."""
        return self._core.scenario, self._core.realism

    def _set_spaces(self) -> None:
        """One space for every scenario the env may run: the union of their bounds."""
        cores = [self._core] + [_Episodes(1, name, **self._kwargs) for name in self._scenarios[1:]]
        lo, hi = union_bounds([observation_bounds(core) for core in cores])
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)

    def _set_rule(self, rule) -> None:
        """The task's rule (actions, rewards, episode ends), the same object the vector env uses."""
        self._rule = rule
        self.action_space = rule.action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"scenario"}
        if unknown:
            raise ValueError(f"options may only contain 'scenario', got {sorted(unknown)}")
        name = options.get("scenario", self._default_scenario)
        if name != self._core.scenario.name:
            get_scenario(name)  # KeyError listing the valid names
            if name not in self._scenarios:
                raise ValueError(f"options['scenario']={name!r} is not one of this env's scenarios {self._scenarios}; "
                                 f"make the env with scenarios=({name!r}, ...) so that its observation space covers it")
            self._core = _Episodes(1, name, **self._kwargs)
        self._rule.start(self._core, [0], [self.np_random])
        self._last = None
        return self._core.observation(None, 0), self._rule.reset_info(self._core, 0)

    def step(self, action):
        if self._core.sim is None:
            raise RuntimeError("call reset() before step()")
        action = self._rule.action(action)
        out = self._rule.step(self._core, [0], [action], [self.np_random], self.record_signals)
        self._last = out.cuts[0]
        if self.render_mode == "human":
            self.render()
        return out.obs[0], float(out.rewards[0]), bool(out.terminated[0]), bool(out.truncated[0]), out.infos[0]

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        if self._core.sim is None:
            raise RuntimeError("call reset() before render()")
        image = self._core.frame(0, self._last)
        if self.render_mode == "human":
            import matplotlib.pyplot as plt

            plt.figure("cnc-gym")
            plt.clf()
            plt.imshow(image)
            plt.axis("off")
            plt.pause(0.001)
            return None
        return image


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


class CNCMillMaintenanceEnv(CNCMillingEnv):
    """When to replace the tool: Discrete(2), 0 = continue, 1 = replace before the next pass.

    A shift is ``shift_passes`` passes; each new tool draws its own wear rate. Reward per step
    (:class:`MaintenanceCosts`, each weight a constructor argument): ``part_value`` (+1) for a
    good pass (VB below the limit at its end), ``-tool_cost`` (10) when the tool is replaced,
    ``-scrap_penalty`` (50) for a pass finished beyond the VB limit, ``-breakage_penalty``
    (200) when the tool breaks -- a random failure with per-pass hazard
    ``hazard_base * exp(hazard_growth * (VB / VB_limit - 1))`` (0.2 % at the limit, x e every
    10 % of the limit past it), after which the tool is replaced and the part scrapped. The
    episode ends (truncated) at the end of the shift; it never terminates. Scores of an oracle,
    a fixed interval and never replacing (replayed): benchmarks/results/maintenance.json.

    The observation is the estimation env's, of the pass just cut (before a broken tool is
    replaced); ``info`` adds ``broke``, ``scrap`` and ``tools_used`` (tools of the shift so
    far, the new one included; 1 after ``reset``). ``CNCMillMaintenanceVectorEnv`` runs the
    same rule for N sub-envs.

    Version History
    ---------------
    The id stays ``CNCMillMaintenance-v0``; the history is by package version (CHANGELOG.md).

    * cnc-gym 0.4.0 (unreleased, CNCMillMaintenance-v0): CNCMill-v0's noise stream of 0.4.0
      (a seed gives other episodes than under 0.3.0); everything else unchanged.
    * cnc-gym 0.3.0 (CNCMillMaintenance-v0): the observation is CNCMill-v0's of 0.3.0 (28
      features with the default channels, ``realism="shop"`` by default, the recalibrated
      wear law; see :class:`CNCMillingEnv`), so scores differ from 0.1.0's. The reward
      weights and the breakage hazard are constructor arguments with 0.1.0's values as
      defaults (``env.costs``, a :class:`MaintenanceCosts`); ``pass_outcome`` and the class
      attributes ``hazard_base`` / ``hazard_growth`` moved there. A tool's wear ratio is its
      most worn flute's VB over VB_limit. New native vector env
      ``CNCMillMaintenanceVectorEnv``.
    * cnc-gym 0.1.0 (CNCMillMaintenance-v0): initial release. Discrete(2), 0 = continue,
      1 = replace; a shift of 600 passes, truncated at its end, never terminated; reward +1
      per good pass, -10 per tool, -50 per pass past VB_limit, -200 - 10 on breakage
      (per-pass hazard 0.002 exp(10 (VB / VB_limit - 1))).
    """

    def __init__(self, scenario: str = DEFAULT_SCENARIO, shift_passes: int = 600, *,
                 part_value: float = DEFAULT_COSTS.part_value, tool_cost: float = DEFAULT_COSTS.tool_cost,
                 scrap_penalty: float = DEFAULT_COSTS.scrap_penalty,
                 breakage_penalty: float = DEFAULT_COSTS.breakage_penalty,
                 hazard_base: float = DEFAULT_COSTS.breakage.base, hazard_growth: float = DEFAULT_COSTS.breakage.growth,
                 **kwargs) -> None:
        super().__init__(scenario, **kwargs)
        self.shift_passes = positive_int("shift_passes", shift_passes)
        self.costs = MaintenanceCosts(part_value, tool_cost, scrap_penalty, breakage_penalty,
                                      EdgeHazard(hazard_base, hazard_growth))
        self._set_rule(_ShiftRule(1, self.costs, self.shift_passes))

    part_value = property(lambda self: self.costs.part_value)
    tool_cost = property(lambda self: self.costs.tool_cost)
    scrap_penalty = property(lambda self: self.costs.scrap_penalty)
    breakage_penalty = property(lambda self: self.costs.breakage_penalty)


#: ``info`` entries that hold a pass's per-sample arrays (their length is the pass's).
PER_SAMPLE_INFO = ("signals", "acquired")

#: The autoreset modes of the native vector envs (gymnasium's ``AutoresetMode``).
AUTORESET_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)


def _autoreset_mode(value) -> AutoresetMode:
    """``value`` (an ``AutoresetMode`` or its string value) as one of :data:`AUTORESET_MODES`."""
    try:
        mode = AutoresetMode(value)
    except (ValueError, TypeError):
        mode = None
    if mode not in AUTORESET_MODES:
        raise ValueError(f"autoreset_mode must be one of {[m.value for m in AUTORESET_MODES]} "
                         f"(or the AutoresetMode members), got {value!r}")
    return mode


class _NativeVectorEnv(VectorEnv):
    """The machinery of both native vector envs: ``num_envs`` machines in one batched
    simulator (:class:`_Episodes`), each sub-env with its own ``np_random``; seeding,
    ``reset_mask``, the autoreset modes, rendering and gymnasium's batched infos. A subclass
    gives the task's rule (the object its single env uses: actions, rewards, episode ends)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, num_envs: int = 8, scenario: str = DEFAULT_SCENARIO, obs_mode: str = "features",
                 noise: float = 1.0, randomize: bool = True, record_signals: bool = False,
                 window: int = DEFAULT_WINDOW, pass_budget: int | None = None, wear_scale: float = 1.0,
                 workers: int | None = None, sample_rate: float | None = None, max_episode_steps: int | None = None,
                 realism=DEFAULT_REALISM, channels=DEFAULT_CHANNELS,
                 autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, render_mode: str | None = None,
                 program=None, stock=None, acquisition=None, **kwargs) -> None:
        if isinstance(num_envs, bool) or int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.num_envs = int(num_envs)
        if kwargs:
            raise ValueError(f"unknown arguments {sorted(kwargs)}")
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        if render_mode is not None:
            _check_choice("render_mode", render_mode, self.metadata["render_modes"])
        self.render_mode = render_mode
        self.record_signals = flag("record_signals", record_signals)
        self._core = _Episodes(self.num_envs, scenario, noise, randomize, obs_mode, window, pass_budget, wear_scale,
                               workers, sample_rate, realism, channels, program=program, stock=stock,
                               acquisition=acquisition)
        limit = None if max_episode_steps is None else positive_int("max_episode_steps", max_episode_steps)
        self._rule = self._make_rule(limit)
        lo, hi = observation_bounds(self._core)
        self.single_observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.single_action_space = self._rule.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] | None = None
        self._obs = np.zeros((self.num_envs,) + self._core.obs_shape, dtype=np.float32)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._last: list = [None] * self.num_envs  # each sub-env's last cut, None since its reset
        self.last_infos: list[dict] = [{} for _ in range(self.num_envs)]

    def _make_rule(self, max_episode_steps: int | None):
        """The task's rule; ``max_episode_steps``: the registry's limit, as ``TimeLimit``
        applies it to the single env."""
        raise NotImplementedError

    @property
    def feature_layout(self) -> FeatureLayout:
        """Names, units and slices of the features observation (``cnc_gym.machine.features``)."""
        return self._core.layout

    @property
    def nominal(self) -> tuple:
        """(scenario, realism) of the episode's nominal knowledge: the scenario's parameters
        (its program, tool, material, machine) and the realism whose published spreads the
        nuisances are drawn from -- what ``EstimatorContext.from_env`` gives a method."""
        return self._core.scenario, self._core.realism

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Reset every sub-env, or those of ``options["reset_mask"]`` (a bool array of shape
        (num_envs,)): sub-env i gets seed ``seed + i`` (or ``seed[i]``); ``seed=None`` goes on
        with each sub-env's generator. The observations of the others are their last ones;
        the infos are those of the sub-envs reset."""
        from gymnasium.utils import seeding

        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(f"options may only contain 'reset_mask', got {sorted(options)}")
        mask = np.ones(self.num_envs, dtype=bool) if mask is None else np.asarray(mask)
        if mask.shape != (self.num_envs,) or mask.dtype != bool or not mask.any():
            raise ValueError(f"reset_mask must be a bool array of shape ({self.num_envs},) with at least one True, "
                             f"got {mask!r}")
        if self._rngs is None and not mask.all():
            raise ValueError(f"the first reset() resets every sub-env, got reset_mask={mask!r}")
        if seed is None or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)):
            seeds = [None if seed is None else int(seed) + i for i in range(self.num_envs)]
        elif isinstance(seed, (list, tuple)) and len(seed) == self.num_envs:
            seeds = list(seed)
        else:
            raise ValueError(f"seed must be None, an int or a list of num_envs={self.num_envs} seeds, got {seed!r}")
        if seed is not None or self._rngs is None:
            rngs = [seeding.np_random(s)[0] for s in seeds]
            self._rngs = rngs if self._rngs is None else [rngs[i] if mask[i] else self._rngs[i]
                                                          for i in range(self.num_envs)]
        rows = np.flatnonzero(mask).tolist()
        self._start(rows)
        return self._obs.copy(), self._infos([self.last_infos[k] if mask[k] else None for k in range(self.num_envs)])

    def _start(self, rows: list[int]) -> None:
        """New episodes on sub-envs ``rows``: their reset observations and infos."""
        self._rule.start(self._core, rows, self._rngs)
        for k in rows:
            self._obs[k] = self._core.observation(None, k)
            self.last_infos[k] = self._rule.reset_info(self._core, k)
            self._last[k] = None
        self._autoreset[rows] = False

    def step(self, actions):
        """One step of every sub-env (see the autoreset mode in the class docstring)."""
        if self._rngs is None:
            raise RuntimeError("call reset() before step()")
        per_env = np.asarray(actions)
        if per_env.ndim == 0 or per_env.shape[0] != self.num_envs:
            raise ValueError(f"actions must hold one action per sub-env (num_envs={self.num_envs}), "
                             f"got shape {per_env.shape}")
        resetting = np.flatnonzero(self._autoreset).tolist()
        stepping = np.flatnonzero(~self._autoreset).tolist()
        checked = []
        for k in stepping:  # every action checked before any sub-env moves
            try:
                checked.append(self._rule.action(per_env[k]))
            except ValueError as error:
                raise ValueError(f"actions[{k}]: {error}") from None
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        if resetting:  # next-step autoreset: the reset observation, reward 0
            self._start(resetting)
        if stepping:
            out = self._rule.step(self._core, stepping, checked, self._rngs, self.record_signals)
            self._obs[stepping] = out.obs
            rewards[stepping], terminated[stepping], truncated[stepping] = out.rewards, out.terminated, out.truncated
            for i, k in enumerate(stepping):
                self.last_infos[k] = out.infos[i]
                self._last[k] = out.cuts[k]
        ended = np.flatnonzero(terminated | truncated).tolist()
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if ended:  # same-step autoreset: the final step in infos["final_obs"] / ["final_info"]
                final = {k: {"final_obs": self._obs[k].copy(), "final_info": self.last_infos[k]} for k in ended}
                self._start(ended)
                for k in ended:
                    self.last_infos[k] = {**final[k], **self.last_infos[k]}
        else:
            self._autoreset[ended] = True
        return self._obs.copy(), rewards, terminated, truncated, self._infos(self.last_infos)

    def _infos(self, per_env: list[dict | None]) -> dict:
        """Gymnasium's batched info dict from per-env dicts (None: no info from that sub-env)."""
        out: dict = {}
        for k, info in enumerate(per_env):
            if info is not None:
                out = self._add_info(out, info, k)
        return out

    def _add_info(self, vector_infos: dict, env_info: dict, env_num: int) -> dict:
        """Gymnasium's ``_add_info``, except for the per-sample records (``signals``,
        ``acquired``): (num_envs, S) arrays while every sub-env's pass has S samples, else an
        object array of each sub-env's own (S_k,) array (job mixes, parts of other lengths)."""
        records = {key: value for key, value in env_info.items() if key in PER_SAMPLE_INFO and isinstance(value, dict)}
        vector_infos = super()._add_info(vector_infos, {k: v for k, v in env_info.items() if k not in records}, env_num)
        for key, record in records.items():
            batched = vector_infos.get(key, {})
            for name, row in record.items():
                array, mask = batched.get(name), batched.get(f"_{name}", np.zeros(self.num_envs, dtype=bool))
                if array is None:
                    array = np.zeros((self.num_envs, *row.shape), dtype=row.dtype)
                elif array.dtype != object and array.shape[1:] != row.shape:
                    ragged = np.full(self.num_envs, None, dtype=object)
                    for j in np.flatnonzero(mask):
                        ragged[j] = array[j]
                    array = ragged
                array[env_num] = row
                mask[env_num] = True
                batched[name], batched[f"_{name}"] = array, mask
            vector_infos[key] = batched
            outer = vector_infos.get(f"_{key}", np.zeros(self.num_envs, dtype=bool))
            outer[env_num] = True
            vector_infos[f"_{key}"] = outer
        return vector_infos

    def render(self):
        """The sub-envs' frames: a tuple of (H, W, 3) uint8 arrays (``render_mode="rgb_array"``),
        each the single env's frame of that sub-env."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode")
            return None
        if self._rngs is None:
            raise RuntimeError("call reset() before render()")
        return tuple(self._core.frame(k, self._last[k]) for k in range(self.num_envs))


class CNCMillingVectorEnv(_NativeVectorEnv):
    """``num_envs`` CNCMillingEnv's (``CNCMill-v0``) through one batched simulator.

    Sub-env i seeded ``seed + i`` behaves exactly like ``CNCMillingEnv`` seeded ``seed + i``
    (as ``gymnasium.vector.SyncVectorEnv`` would run it): each sub-env has its own
    ``np_random``, draws its episodes and its sensor noise from it, and the batched physics
    gives a machine the same numbers as a single run. ``workers`` blocks of machines run
    their passes in parallel threads.

    ## Arguments

    Those of :class:`CNCMillingEnv` (but ``scenarios``), and

    - ``num_envs``: the number of sub-envs.
    - ``workers``: blocks of machines run in parallel threads (default ``default_workers()``:
      the cores this process may use, at most ``num_envs``).
    - ``max_episode_steps``: the registry's episode limit (``gym.make_vec`` passes it): a cap
      on the pass budget.
    - ``autoreset_mode``: gymnasium's ``AutoresetMode`` (or its string value).
      ``NEXT_STEP`` (default): an episode's last step is followed by a step that resets that
      sub-env and returns its reset observation and info, reward 0, not terminated or
      truncated. ``SAME_STEP``: the step that ends an episode resets the sub-env at once
      and returns its reset observation and info, the final observation in
      ``infos["final_obs"]`` (an object array, None for the other sub-envs) and the final
      info in ``infos["final_info"]`` (batched, with its ``_`` masks). ``metadata
      ["autoreset_mode"]`` is the mode chosen.
    - ``render_mode``: None or ``"rgb_array"``: ``render()`` returns a tuple of the
      sub-envs' frames, (H, W, 3) uint8 each (``cnc_gym.viz.figures.render_machine``).

    ``last_infos``: the per-env info dicts of the last ``reset`` or ``step`` (unbatched).

    ## Version History

    That of :class:`CNCMillingEnv` (native since cnc-gym 0.1.0; ``autoreset_mode`` and
    ``render_mode="rgb_array"`` since 0.3.0).
    """

    def _make_rule(self, max_episode_steps: int | None) -> _EstimationRule:
        if max_episode_steps is not None:
            budget = min(self._core.scenario.pass_budget, max_episode_steps)
            self._core.scenario = replace(self._core.scenario, pass_budget=budget)
        return _EstimationRule()


class CNCMillMaintenanceVectorEnv(_NativeVectorEnv):
    """``num_envs`` CNCMillMaintenanceEnv's (``CNCMillMaintenance-v0``) through one batched
    simulator: the rule of the single env (the same :class:`_ShiftRule` and
    :class:`MaintenanceCosts`), sub-env i seeded ``seed + i`` exactly the single env seeded
    ``seed + i`` (its replacements, breakages and new tools drawn from its ``np_random``).

    ## Action Space

    ``MultiDiscrete([2] * num_envs)``: per sub-env 0 = continue, 1 = replace the tool before
    the next pass.

    ## Arguments

    Those of :class:`CNCMillMaintenanceEnv` (``shift_passes`` and the cost weights) and of
    :class:`CNCMillingVectorEnv` (``num_envs``, ``workers``, ``autoreset_mode``,
    ``render_mode``); ``max_episode_steps`` caps the shift.

    ## Version History

    That of :class:`CNCMillMaintenanceEnv`; this native vector env is new in cnc-gym 0.3.0.
    """

    def __init__(self, num_envs: int = 8, scenario: str = DEFAULT_SCENARIO, shift_passes: int = 600, *,
                 part_value: float = DEFAULT_COSTS.part_value, tool_cost: float = DEFAULT_COSTS.tool_cost,
                 scrap_penalty: float = DEFAULT_COSTS.scrap_penalty,
                 breakage_penalty: float = DEFAULT_COSTS.breakage_penalty,
                 hazard_base: float = DEFAULT_COSTS.breakage.base, hazard_growth: float = DEFAULT_COSTS.breakage.growth,
                 **kwargs) -> None:
        self.shift_passes = positive_int("shift_passes", shift_passes)
        self.costs = MaintenanceCosts(part_value, tool_cost, scrap_penalty, breakage_penalty,
                                      EdgeHazard(hazard_base, hazard_growth))
        super().__init__(num_envs, scenario, **kwargs)

    def _make_rule(self, max_episode_steps: int | None) -> _ShiftRule:
        passes = self.shift_passes if max_episode_steps is None else min(self.shift_passes, max_episode_steps)
        return _ShiftRule(self.num_envs, self.costs, passes)
