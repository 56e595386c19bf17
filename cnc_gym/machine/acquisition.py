"""How a data set's acquisition records a channel: a smoothing low-pass, then sampling at its rate.

A twin channel (sensed at the simulation rate) compared with a measured one must pass the same
chain first. :class:`Acquisition` is that chain, declared: a first-order low-pass of time
constant ``tau`` [s] (an averaging transducer, an RC stage), exact for a signal held between
samples,

    y_k = a y_(k-1) + (1 - a) x_k,   a = exp(-dt / tau)                               (A1)

(tau dy/dt = x - y solved exactly over a sample with x held at x_k over the interval that ends
at t_k -- the zero-order hold shifted by one sample, so the output has no extra delay; Franklin,
Powell & Workman, *Digital Control of Dynamic Systems*, 3rd ed., 1998, sec. 6.3), started at its steady state
y_0 = x_0, then every ``factor``-th sample kept, ``factor = rate_in / rate`` an integer.

A mains line picked up after the filter (the cable to the converter) is added to the channels
named in ``hum_channels``: sqrt(2) ``hum`` sin(2 pi ``hum_frequency`` t), t from the first
recorded sample (its phase is not known; 0 at the pass's start).

``ACQUISITIONS["nasa"]``: the NASA milling data set's 250 Hz (Agogino & Goebel 2007), a
first-order low-pass of tau = 0.010 s (corner 16 Hz) and a 60 Hz line of 0.087 A RMS on the
current. The data set documents neither; both are what case 1's ``smcDC`` shows
(``python -m cnc_gym.benchmarks.nasa_signals``, docs/model.md sec. 6.4):

* the line: 0.086-0.087 A RMS at 60.0 Hz (the US mains), the same before the cut and in it
  (runs 1 and 2), so it does not pass through the motor: pickup after the filter;
* the filter: in the cut the tooth passing (6 inserts) sits at 81.75 Hz with 0.033-0.034 A;
  the twin's sensed current holds 0.18-0.19 A at its 91 Hz over the same span (``shop`` /
  ``clean``), and a first-order low-pass brings that down to the data's with tau = 0.0095-0.0101
  s. The revolution line cannot set tau: it holds the runout draw (``shop``: 0.53 A before the
  filter, the data 0.095 A after it). A hypothesis from one line of one run, not a documented
  part of the set; a steeper filter with a higher corner fits the tooth line as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import finite_scalar, real_array


@dataclass(frozen=True)
class Acquisition:
    """A recording chain: first-order low-pass ``tau`` [s] (0 = none), sampling at ``rate`` [Hz]."""

    name: str
    rate: float
    tau: float = 0.0
    hum: float = 0.0
    hum_frequency: float = 60.0
    hum_channels: tuple = ("current",)
    source: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "rate", finite_scalar("rate", self.rate, positive=True))
        object.__setattr__(self, "tau", finite_scalar("tau", self.tau, nonnegative=True))
        object.__setattr__(self, "hum", finite_scalar("hum", self.hum, nonnegative=True))
        object.__setattr__(self, "hum_frequency", finite_scalar("hum_frequency", self.hum_frequency, positive=True))
        if self.hum_frequency >= self.rate / 2.0:
            raise ValueError(f"hum_frequency={self.hum_frequency} Hz must be below the Nyquist frequency "
                             f"{self.rate / 2.0} Hz of rate={self.rate} Hz")
        from cnc_gym.machine.sensors import check_channels

        try:
            object.__setattr__(self, "hum_channels", check_channels(self.hum_channels) if self.hum_channels else ())
        except ValueError as err:
            raise ValueError(f"hum_channels: {err}") from None

    def factor(self, rate_in: float) -> int:
        """The integer decimation factor from ``rate_in`` [Hz]; ``ValueError`` if it is not one."""
        rate_in = finite_scalar("rate_in", rate_in, positive=True)
        factor = rate_in / self.rate
        if factor < 1.0 or abs(factor - round(factor)) > 1e-9 * factor:
            raise ValueError(f"rate_in={rate_in} Hz is not an integer multiple of the acquisition's {self.rate} Hz")
        return int(round(factor))

    def record(self, signal, rate_in: float, name: str = "signal") -> np.ndarray:
        """``signal`` (..., S) sampled at ``rate_in`` [Hz] as this chain records it: (..., ceil(S / factor))
        samples at :attr:`rate` (eq. A1, then every factor-th sample, the first included);
        errors name it ``name``."""
        x = real_array(name, signal, finite=True)
        if x.ndim < 1 or x.shape[-1] == 0:
            raise ValueError(f"{name} must have at least one sample on its last axis, got shape {x.shape}")
        factor = self.factor(rate_in)
        y = x if self.tau == 0.0 else _lowpass(x, np.exp(-1.0 / (rate_in * self.tau)))
        return y[..., ::factor].copy()

    def record_channels(self, signals: dict, rate_in: float) -> dict:
        """Every channel of ``signals`` (name -> (..., S) at ``rate_in`` [Hz]) as this chain
        records it (:meth:`record`), the mains line added to ``hum_channels``, and ``"t"``: the
        recorded samples' times [s] from the first."""
        if not isinstance(signals, dict) or not signals:
            raise ValueError(f"signals must be a non-empty dict of channel -> samples, got {type(signals).__name__}")
        out = {name: self.record(x, rate_in, name=f"signals[{name!r}]") for name, x in signals.items()}
        n = next(iter(out.values())).shape[-1]
        t = np.arange(n) / self.rate
        if self.hum > 0.0:
            line = np.sqrt(2.0) * self.hum * np.sin(2.0 * np.pi * self.hum_frequency * t)
            for name in self.hum_channels:
                if name in out:
                    out[name] = out[name] + line
        out["t"] = t
        return out

    def gain(self, frequency) -> np.ndarray:
        """|H| of the low-pass of the continuous model, 1 / sqrt(1 + (2 pi f tau)^2)."""
        f = real_array("frequency", frequency, finite=True)
        return 1.0 / np.sqrt(1.0 + (2.0 * np.pi * f * self.tau) ** 2)

    @staticmethod
    def tau_for_gain(gain: float, frequency: float) -> float | None:
        """The tau [s] whose :meth:`gain` at ``frequency`` [Hz] is ``gain``: the inverse,
        sqrt(1 / gain^2 - 1) / (2 pi f); None for a gain >= 1 (no low-pass attenuates by it)."""
        gain = finite_scalar("gain", gain, positive=True)
        frequency = finite_scalar("frequency", frequency, positive=True)
        return None if gain >= 1.0 else float(np.sqrt(1.0 / gain ** 2 - 1.0) / (2.0 * np.pi * frequency))


def _lowpass(x: np.ndarray, a: float) -> np.ndarray:
    """Eq. A1 along the last axis, from the steady state y_0 = x_0 (``scipy.signal.lfilter``)."""
    from scipy.signal import lfilter, lfilter_zi

    b, den = [1.0 - a], [1.0, -a]
    zi = lfilter_zi(b, den)
    y, _ = lfilter(b, den, x, axis=-1, zi=zi * x[..., :1])
    return y


#: Recording chains by name.
ACQUISITIONS: dict[str, Acquisition] = {
    "nasa": Acquisition("nasa", 250.0, tau=0.010, hum=0.087, hum_frequency=60.0, hum_channels=("current",),
                        source="NASA milling data set: 250 Hz (Agogino & Goebel 2007); tau = 0.010 s from case 1's "
                               "smcDC tooth line, 60 Hz line 0.087 A RMS measured before and in the cut "
                               "(docs/model.md sec. 6.4)"),
}


def get_acquisition(name) -> Acquisition:
    """``name`` in :data:`ACQUISITIONS`, or an :class:`Acquisition` itself."""
    if isinstance(name, Acquisition):
        return name
    if not isinstance(name, str) or name not in ACQUISITIONS:
        raise ValueError(f"acquisition must be one of {sorted(ACQUISITIONS)}, got {name!r}")
    return ACQUISITIONS[name]
