"""The timing law s(t): the trapezoidal velocity profile (``TrapezoidalProfile``; eq. 4.6-4.9,
4.13).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cnc_gym._util.validation import finite_scalar as _scalar
from cnc_gym._util.validation import real_array


def _times(t) -> np.ndarray:
    return real_array("t", t, allow_nan=False)


@dataclass(frozen=True)
class TrapezoidalProfile:
    """Trapezoidal velocity timing law s(t) on [0, duration] (eq. 4.6-4.9).

    Parameters
    ----------
    length : float
        Arc length s_f to travel [m], > 0.
    duration : float
        Time t_f of the move [s], > 0.
    cruise_speed : float
        Cruise speed |pdot_c| [m/s]; must satisfy eq. 4.7:
        length/duration < cruise_speed <= 2*length/duration.

    Attributes
    ----------
    t_c : float
        Acceleration time [s], (pdot_c t_f - s_f) / pdot_c (eq. 4.13; eq. 4.8 has a typo).
    accel : float
        Acceleration magnitude pddot_c [m/s^2], pdot_c^2 / (pdot_c t_f - s_f) (eq. 4.9).

    Outside [0, duration] the point is at rest: s = 0 before, s = length after.
    """

    length: float
    duration: float
    cruise_speed: float
    t_c: float = field(init=False)
    accel: float = field(init=False)

    def __post_init__(self) -> None:
        length = _scalar("length", self.length, positive=True)
        duration = _scalar("duration", self.duration, positive=True)
        speed = _scalar("cruise_speed", self.cruise_speed, positive=True)
        lower, upper = length / duration, 2.0 * length / duration
        # eq. 4.7 (upper bound inclusive: triangular profile, t_c = t_f/2)
        if speed <= lower:
            raise ValueError(
                f"cruise_speed={speed} must exceed length/duration={lower} (eq. 4.7 lower bound): "
                "the move cannot be completed in time"
            )
        if speed > upper * (1.0 + 1e-12):
            raise ValueError(
                f"cruise_speed={speed} must not exceed 2*length/duration={upper} (eq. 4.7 upper bound): "
                "the profile would have no cruise phase"
            )
        speed = min(speed, upper)
        object.__setattr__(self, "length", length)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "cruise_speed", speed)
        object.__setattr__(self, "t_c", (speed * duration - length) / speed)  # eq. 4.13
        object.__setattr__(self, "accel", speed**2 / (speed * duration - length))  # eq. 4.9

    @classmethod
    def from_accel(cls, length: float, cruise_speed: float, accel: float) -> "TrapezoidalProfile":
        """Fastest profile for a feed ``cruise_speed`` [m/s] and axis acceleration ``accel`` [m/s^2].

        duration = length/v + v/a; if the move is too short to reach v (length < v^2/a) the
        profile is triangular with peak speed sqrt(length*a).
        """
        length = _scalar("length", length, positive=True)
        speed = _scalar("cruise_speed", cruise_speed, positive=True)
        accel = _scalar("accel", accel, positive=True)
        speed = min(speed, np.sqrt(length * accel))
        return cls(length=length, duration=length / speed + speed / accel, cruise_speed=speed)

    def s(self, t) -> np.ndarray:
        """Arc length s(t) [m] (eq. 4.6)."""
        t = np.clip(_times(t), 0.0, self.duration)
        t_c, t_f, a = self.t_c, self.duration, self.accel
        return np.where(
            t <= t_c,
            0.5 * a * t**2,
            np.where(t <= t_f - t_c, a * t_c * (t - 0.5 * t_c), self.length - 0.5 * a * (t_f - t) ** 2),
        )

    def sdot(self, t) -> np.ndarray:
        """Speed along the path ds/dt [m/s]."""
        t = _times(t)
        t_c, t_f, a = self.t_c, self.duration, self.accel
        inside = (t >= 0.0) & (t <= t_f)
        ramp = np.minimum(np.minimum(t, t_f - t), t_c)
        return np.where(inside, a * ramp, 0.0)

    def sddot(self, t) -> np.ndarray:
        """Tangential acceleration d^2s/dt^2 [m/s^2]: +a, 0, -a on the three phases."""
        t = _times(t)
        t_c, t_f, a = self.t_c, self.duration, self.accel
        return np.where(
            (t >= 0.0) & (t < t_c), a, np.where((t > t_f - t_c) & (t <= t_f), -a, 0.0)
        )
