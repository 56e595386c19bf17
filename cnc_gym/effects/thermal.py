"""Spindle warm-up: dT/dt = (T_ss - T) / tau while the spindle runs, from a cold start with
each new tool (a tool change is a pause).

Bearing drag falls as the grease warms (viscous bearing torque ~ (nu n)^(2/3), Palmgren;
Harris & Kotzalas, *Rolling Bearing Analysis*, 5th ed., 2007, ch. 12: base-oil viscosity
halves over ~15-20 K) and the permanent-magnet torque constant with the magnets' remanence
(NdFeB about -0.12 %/K). Warm-up time constants of machine-tool spindles: tens of minutes
(Bryan, CIRP Annals 39(2), 1990). The idle current falls over a warm-up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym.effects.base import Effect, EffectSpec


@dataclass(frozen=True)
class SpindleThermal(EffectSpec):
    """``rise_range`` [K], ``time_constant_range`` [s], ``friction_per_kelvin`` and
    ``kt_per_kelvin`` [1/K]."""

    enabled: bool = True
    rise_range: tuple = (10.0, 25.0)
    time_constant_range: tuple = (15 * 60.0, 40 * 60.0)
    friction_per_kelvin: float = -0.012
    kt_per_kelvin: float = -0.0012
    _ranges = ("rise_range", "time_constant_range")
    _signed = ("friction_per_kelvin", "kt_per_kelvin")
    _spreads = ("rise_range",)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.time_constant_range[0] <= 0:
            raise ValueError(f"time_constant_range must be positive, got {self.time_constant_range}")
        for name in ("friction_per_kelvin", "kt_per_kelvin"):
            if abs(getattr(self, name)) * self.rise_range[1] >= 1.0:
                raise ValueError(f"{name}={getattr(self, name)} x the largest rise {self.rise_range[1]} K reaches -100 %")


class ThermalEffect(Effect):
    name = "thermal"
    spec_type = SpindleThermal
    pass_draws = ("spindle_rise",)
    tool_draws = {"thermal_rise": 0.0, "thermal_tau": 1.0}  # steady rise [K], time constant [s]
    draw_rank = 3

    def draw(self, spec, rng, channels) -> dict:
        return {"thermal_rise": float(rng.uniform(*spec.rise_range)),
                "thermal_tau": float(rng.uniform(*spec.time_constant_range))}

    def state(self, n, flutes, channels) -> dict:
        return {"thermal": np.tile([0.0, 1.0, 0.0], (n, 1))}  # steady rise [K], time constant [s], rise now [K]

    def new_tools(self, st, rows, draws) -> None:
        st.effects["thermal"][rows] = [(d["thermal_rise"], d["thermal_tau"], 0.0) for d in draws]

    def restart(self, st, rows) -> None:
        st.effects["thermal"][rows, 2] = 0.0  # a cold spindle; the tool's draws kept

    def drive_load(self, spec, st, load, omega, motor):
        """The load as the drive's nominal loop sees it, with the spindle's thermal state:
        the friction is F = (b omega_ref + T_c)(1 + c_f dT), and a torque constant
        k_t (1 + c_k dT) needs the current of (load + F) / (1 + c_k dT) on the nominal k_t;
        the drive adds its nominal friction itself, so it is given
        (load + F) / (1 + c_k dT) - (b omega_ref + T_c). The loops are tuned for the nominal
        k_t; their ~2 % slower response at full warm-up is neglected (docs/model.md)."""
        rise = st.effects["thermal"][:, 2:3]
        friction = motor.viscous_friction * omega + motor.coulomb_friction  # the drive's own, nominal
        warm = (load + friction * (1.0 + spec.friction_per_kelvin * rise)) / (1.0 + spec.kt_per_kelvin * rise)
        return warm - friction

    def after_pass(self, spec, st, rngs, duration) -> None:
        """dT/dt = (T_ss - T) / tau over the pass (exact for a constant steady rise)."""
        thermal = st.effects["thermal"]
        rise, tau, now = thermal.T
        thermal[:, 2] = rise + (now - rise) * np.exp(-duration / tau)

    def pass_info(self, st) -> dict:
        return {"spindle_rise": float(st.effects["thermal"][0, 2])}


EFFECT = ThermalEffect()
