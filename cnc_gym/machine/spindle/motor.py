"""The DC spindle motor and spindle mechanics (``SpindleMotor``; eq. 2.2-2.3, 5.39) and its presets
(``MOTORS``, ``get_motor``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import finite_scalar, lookup, real_array, text


@dataclass(frozen=True)
class SpindleMotor:
    """DC spindle motor and spindle mechanics (eq. 2.2-2.3, 5.39), SI units.

    inertia [kg m^2] (rotor + spindle + tool), torque_constant k_t [N m/A] (= k_e [V s/rad]),
    resistance R [ohm], inductance L [H], viscous_friction b [N m s/rad], coulomb_friction
    T_c [N m], max_voltage [V], max_current [A], design_load: the nominal cutting torque
    [N m] the contact speed controller is tuned for.
    """

    name: str
    inertia: float
    torque_constant: float
    resistance: float
    inductance: float
    viscous_friction: float
    coulomb_friction: float
    max_voltage: float
    max_current: float
    design_load: float = 0.0
    source: str = ""

    def __post_init__(self) -> None:
        text("name", self.name)
        text("source", self.source)
        for name in ("inertia", "torque_constant", "resistance", "inductance", "max_voltage", "max_current"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))
        for name in ("viscous_friction", "coulomb_friction", "design_load"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))

    def friction_torque(self, omega) -> np.ndarray:
        """b omega + T_c sign(omega) [N m]."""
        omega = real_array("omega", omega)
        return self.viscous_friction * omega + self.coulomb_friction * np.sign(omega)

    def steady_current(self, load_torque, omega) -> np.ndarray:
        """Current at constant speed: (T_load + b omega + T_c) / k_t [A]."""
        return (real_array("load_torque", load_torque) + self.friction_torque(omega)) / self.torque_constant

    @property
    def max_torque(self) -> float:
        return self.torque_constant * self.max_current

    @property
    def no_load_speed(self) -> float:
        """Speed at which the back-EMF reaches max_voltage [rad/s]."""
        return self.max_voltage / self.torque_constant


MOTORS: dict[str, SpindleMotor] = {
    # A direct-drive DC spindle of an 11 kW-class vertical machining centre, sized from its
    # duty: 48 N m peak (k_t I_max), 600 V armature -> 500 rad/s (4800 rpm) no-load speed,
    # so 11 kW near 230 rad/s; armature time constant L/R = 15 ms and R chosen for ~4 %
    # copper loss at 40 A (typical of 10-15 kW DC motors; e.g. Hughes & Drury, *Electric
    # Motors and Drives*, 4th ed., ch. 3-4 for the scaling). Inertia: rotor 0.015 +
    # spindle/holder/tool 0.010 kg m^2. Friction: 0.2 N m drag at 200 rad/s (b) plus 0.3 N m
    # bearing preload (T_c) -- order of a grease-lubricated spindle's no-load loss.
    "machining-centre": SpindleMotor(
        "machining-centre", inertia=0.025, torque_constant=1.2, resistance=0.4, inductance=6e-3,
        viscous_friction=1e-3, coulomb_friction=0.3, max_voltage=600.0, max_current=40.0, design_load=24.0,
        source="derived (see docstring and docs/model.md)",
    ),
    # Effective constants of the NASA milling data set's machine (Matsuura MC-510V, geared
    # spindle) referred to the spindle, calibrated on case 1 run 1 (mill_case1_runs1-2.mat):
    # no-load smcDC 1.4 A at 95.2 rad/s, in-cut 7.03 A; the cut's model torque 18.4 N m
    # (70 mm face mill, 6 inserts, GG25, a_p 1.5 mm, f_z 0.083 mm, full immersion) gives
    # k_t = 18.4 / (7.03 - 1.4) = 3.3 N m/A; the no-load 4.6 N m split into 2.0 N m Coulomb
    # and 0.027 N m s/rad viscous (assumption: one speed only in the data).
    "nasa-mc510v": SpindleMotor(
        "nasa-mc510v", inertia=0.15, torque_constant=3.3, resistance=1.0, inductance=15e-3,
        viscous_friction=0.027, coulomb_friction=2.0, max_voltage=600.0, max_current=20.0, design_load=18.4,
        source="calibrated on NASA milling case 1 run 1 (docs/model.md)",
    ),
    # The thesis's spindle (sec. 5.3-5.4): beta_0 = 0.30 as viscous friction; inertia and
    # electrical constants are not given -- assumed as for "machining-centre" -- and the
    # thesis's controllers have no limits, so neither has this drive (1 MV, 1 MA): its toy
    # loads (10^2-10^3 N m) would stall any real spindle.
    "thesis": SpindleMotor(
        "thesis", inertia=0.025, torque_constant=1.2, resistance=0.4, inductance=6e-3,
        viscous_friction=0.30, coulomb_friction=0.0, max_voltage=1e6, max_current=1e6, design_load=100.0,
        source="thesis sec. 5.3 (beta_0 = 0.30); the rest assumed, limits removed",
    ),
}


def get_motor(name: str) -> SpindleMotor:
    """Spindle motor preset by name; ``KeyError`` listing the known names otherwise."""
    return lookup(MOTORS, name, "spindle motor")


def _motor(name: str, motor) -> SpindleMotor:
    if not isinstance(motor, SpindleMotor):
        raise ValueError(f"{name} must be a SpindleMotor, got {type(motor).__name__}")
    return motor
