"""Machine presets: a spindle drive, the feed drives and the kinematics of a 5-axis machine.

``Machine`` couples the DC spindle drive of ``cnc_gym.machine.spindle`` (thesis ch. 2) with the tool
and workpiece chains of ``cnc_gym.machine.kinematics`` (ch. 3) and a ball-screw ``FeedDrive``;
``MACHINES`` holds one preset per spindle motor.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cnc_gym._util.validation import finite_scalar, lookup
from cnc_gym.machine.kinematics import DHChain, thesis_workpiece_chain, tool_chain
from cnc_gym.machine.spindle import MOTORS, SpindleMotor


@dataclass(frozen=True)
class FeedDrive:
    """A ball-screw feed axis (X or Y table drive), referred to its motor.

    lead [m/rev], efficiency eta [-], torque_constant k_t [N m/A], coulomb_force F_c and
    viscous_force c [N s/m] of guideways + screw, table_mass [kg] (table + part). The motor
    torque at table speed v_t and acceleration a_t against the cutting force F on the table
    is T = (F + m a_t + F_c sign(v_t) + c v_t) lead / (2 pi eta) (Altintas, *Manufacturing
    Automation*, 2nd ed., 2012, sec. 6.2: feed drive torque of a ball-screw axis), and its
    current I = T / k_t. Defaults: a 10 mm lead screw, 90 % efficiency, a 1 N m/A servo,
    150 N Coulomb and 1000 N s/m viscous table friction, 300 kg table (assumptions of the
    order of a mid-size vertical machining centre's X/Y axes).
    """

    lead: float = 10e-3
    efficiency: float = 0.9
    torque_constant: float = 1.0
    coulomb_force: float = 150.0
    viscous_force: float = 1000.0
    table_mass: float = 300.0

    def __post_init__(self) -> None:
        for name in ("lead", "efficiency", "torque_constant", "table_mass"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))
        for name in ("coulomb_force", "viscous_force"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))
        if self.efficiency > 1.0:
            raise ValueError(f"efficiency must lie in (0, 1], got {self.efficiency}")

    def current(self, force, velocity, acceleration) -> np.ndarray:
        """Motor current [A] for the cutting force on the tool ``force`` [N] and the tool's
        velocity / acceleration relative to the part [m/s, m/s^2] along the axis: the table
        moves the part the opposite way (v_t = -v), and holds the reaction of the cut."""
        v_t, a_t = -np.asarray(velocity, dtype=float), -np.asarray(acceleration, dtype=float)
        table_force = force + self.table_mass * a_t + self.coulomb_force * np.sign(v_t) + self.viscous_force * v_t
        return table_force * self.lead / (2 * np.pi * self.efficiency) / self.torque_constant


@dataclass(frozen=True, eq=False)
class Machine:
    """A machine: its spindle drive and its kinematics (thesis ch. 3).

    The workpiece chain at ``workpiece_joints`` poses the stock (eq. 3.12): the simulator's
    tool-tip positions, given in the workpiece frame, are also reported in the base frame.
    The tool chain (eq. 3.6) is kept for joint-space use (e.g. ``kinematics.clik`` on those
    base-frame positions).
    """

    name: str
    motor: SpindleMotor
    workpiece: DHChain = field(default_factory=thesis_workpiece_chain)
    workpiece_joints: tuple[float, float, float] = (0.0, 0.0, 0.0)
    tool: DHChain = field(default_factory=lambda: tool_chain(0.10))
    feed_drive: FeedDrive = FeedDrive()

    @property
    def workpiece_pose(self) -> np.ndarray:
        return self.workpiece.fkine(np.asarray(self.workpiece_joints, dtype=float))


#: Machine presets: the spindle drives of cnc_gym.machine.spindle with the thesis's kinematics.
MACHINES: dict[str, Machine] = {name: Machine(name, motor) for name, motor in MOTORS.items()}


def get_machine(name: str) -> Machine:
    """Machine preset by name; ``KeyError`` listing the known names otherwise."""
    return lookup(MACHINES, name, "machine")

