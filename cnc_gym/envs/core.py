"""The episode core of both tasks: scenario, simulator and per-machine bookkeeping for N sub-envs
(N = 1 for the single env), shared by the single and the vector envs.
"""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np

from cnc_gym._util.validation import finite_scalar, flag, positive_int
from cnc_gym.effects.realism import DEFAULT_REALISM, get_realism
from cnc_gym.envs.bounds import (
    OBS_MODES,
    _check_choice,
    _feature_bounds,
    pass_signals,
    union_bounds,
)
from cnc_gym.machine.acquisition import get_acquisition
from cnc_gym.machine.features import (
    FeatureLayout,
    conditions_vector,
    layout,
    pass_features,
)
from cnc_gym.machine.sensors import DEFAULT_CHANNELS, check_channels
from cnc_gym.shop.scenarios import (
    EpisodeParams,
    build_simulator,
    draw_episode,
    gcode_scenario,
    get_scenario,
    reset_tools,
)
from cnc_gym.sim.pool import MachinePool
from cnc_gym.sim.program import check_pass_size
from cnc_gym.sim.results import PassResult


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
