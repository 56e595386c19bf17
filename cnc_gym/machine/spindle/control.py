"""The drive's controllers: the discrete 2-DOF PI speed controller (``SpeedController``, designed
by pole placement) and the PI current controller (``CurrentController``), their design targets
(thesis sec. 5.4) and the step-response measures they are checked by (``step_metrics``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import finite_scalar, real_array
from cnc_gym.machine.spindle.motor import SpindleMotor, _motor


@dataclass(frozen=True)
class SpeedController:
    """Discrete 2-DOF PI speed controller in incremental form (torque reference out).

    T_ref,k = T_ref,k-1 + kp (p_k - p_k-1) + ki Ts (r_k - omega_k), p = setpoint_weight r - omega
    """

    kp: float
    ki: float
    setpoint_weight: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", finite_scalar("kp", self.kp, nonnegative=True))
        object.__setattr__(self, "ki", finite_scalar("ki", self.ki, nonnegative=True))
        object.__setattr__(self, "setpoint_weight", finite_scalar("setpoint_weight", self.setpoint_weight, nonnegative=True))

    @classmethod
    def pole_placement(cls, inertia: float, damping: float, natural_frequency: float, zeta: float) -> "SpeedController":
        """PI for the plant 1/(I s + beta): closed-loop I s^2 + (beta + kp) s + ki = I (s^2 + 2 zeta wn s + wn^2).

        With set-point weight 0 the reference path has no zero, so the step response is the
        second-order one: overshoot exp(-pi zeta / sqrt(1 - zeta^2)), 10-90 % rise time
        ~ (1 - 0.4167 zeta + 2.917 zeta^2) / wn, 2 % settling ~ 4 / (zeta wn) (Franklin,
        Powell, Emami-Naeini, *Feedback Control of Dynamic Systems*, sec. 3.4).
        """
        inertia = finite_scalar("inertia", inertia, positive=True)
        damping = finite_scalar("damping", damping, nonnegative=True)
        natural_frequency = finite_scalar("natural_frequency", natural_frequency, positive=True)
        zeta = finite_scalar("zeta", zeta, positive=True)
        kp = 2.0 * zeta * natural_frequency * inertia - damping
        if kp <= 0:
            raise ValueError(f"damping={damping} is too large for natural_frequency={natural_frequency}")
        return cls(kp=kp, ki=natural_frequency**2 * inertia, setpoint_weight=0.0)


@dataclass(frozen=True)
class CurrentController:
    """PI current controller with back-EMF feed-forward: V = k_e omega + kp (i_ref - i) + x_I."""

    kp: float
    ki: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", finite_scalar("kp", self.kp, nonnegative=True))
        object.__setattr__(self, "ki", finite_scalar("ki", self.ki, nonnegative=True))

    @classmethod
    def pole_zero_cancellation(cls, motor: SpindleMotor, bandwidth: float) -> "CurrentController":
        """kp = L wc, ki = R wc: the PI zero cancels the armature pole, i/i_ref = wc/(s + wc)."""
        _motor("motor", motor)
        wc = finite_scalar("bandwidth", bandwidth, positive=True)
        return cls(kp=motor.inductance * wc, ki=motor.resistance * wc)


#: Design targets (thesis sec. 5.4): rise time < 3 ms, settling time < 10 ms, overshoot < 12 %.
SPEC_RISE_TIME = 3e-3
SPEC_SETTLING_TIME = 10e-3
SPEC_OVERSHOOT = 0.12
#: Chosen second-order targets: zeta 0.8 (1.5 % overshoot), wn 1100 rad/s (rise 2.3 ms,
#: settling 4.5 ms) without contact; contact: zeta 0.85, same wn -- more damping against the
#: load's entry step, at the same speed of response. Current loop 6000 rad/s (> 5 wn).
NO_CONTACT_ZETA, CONTACT_ZETA = 0.8, 0.85
NATURAL_FREQUENCY = 1100.0
CURRENT_BANDWIDTH = 6000.0
CURRENT_SUBSTEPS = 4
#: Most current-loop sub-steps per sample (the step-by-step path loops over them).
MAX_CURRENT_SUBSTEPS = 1000
#: Largest continuous pole x sampling period the discretised designs are used with.
MAX_POLE_PER_SAMPLE = 0.3


def step_metrics(t, y, y0, y1) -> tuple[float, float, float]:
    """10-90 % rise time, 2 % settling time and overshoot of a step from y0 to y1."""
    t = real_array("t", t, finite=True)
    y = real_array("y", y, finite=True)
    if t.ndim != 1 or t.size == 0 or y.shape != t.shape:
        raise ValueError(f"t and y must be non-empty 1-D arrays of one shape, got {t.shape} and {y.shape}")
    y0 = finite_scalar("y0", y0)
    y1 = finite_scalar("y1", y1)
    if y1 == y0:
        raise ValueError(f"y1 must differ from y0={y0} (a step of zero height)")
    frac = (y - y0) / (y1 - y0)
    rise = t[np.argmax(frac >= 0.9)] - t[np.argmax(frac >= 0.1)]
    outside = np.flatnonzero(np.abs(frac - 1.0) > 0.02)
    settle = t[outside[-1] + 1] - t[0] if outside.size and outside[-1] + 1 < t.size else (0.0 if not outside.size else np.inf)
    return float(rise), float(settle), float(max(frac.max() - 1.0, 0.0))
