"""Observation modes and the observation space's bounds: a worst-case tool on the scenario's machine
and realism, evaluated through the same pass features as the episodes (``observation_bounds``).
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from cnc_gym.effects.realism import Realism, ToolDraws
from cnc_gym.machine.features import PATH_IDS, layout, pass_features
from cnc_gym.process.materials import MATERIALS, get_tool
from cnc_gym.shop.scenarios import build_simulator, episode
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
