"""Nominal responses the filter linearises: the edge-coefficient models (``edge_models``), the
wear-curve shape modes (``shape_modes``) and a tool's true draws for the clairvoyant
(``ToolTruth``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from cnc_gym.agents.baselines import EstimatorContext
from cnc_gym.agents.ekf.pass_model import PassModel, calibrate_pass_model
from cnc_gym.effects.realism import ToolDraws
from cnc_gym.shop.scenarios import Scenario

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
