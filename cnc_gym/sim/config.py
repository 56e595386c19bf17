"""The simulator's configuration: ``SimulationConfig`` (sample rate, load model, channels, ...)
and the batching constants of a pass.
"""

from __future__ import annotations

from dataclasses import dataclass

from cnc_gym._util.validation import finite_scalar, positive_int
from cnc_gym.machine.sensors import (
    DEFAULT_CHANNELS,
    check_channels,
)
from cnc_gym.process.materials import MM

LOAD_MODELS = ("physical", "thesis")
#: Machines whose engagement and forces are computed in one call (see _segment).
MACHINES_PER_CHUNK = 4
#: Largest commanded speed as a share of the motor's no-load speed V_max / k_e.
SPEED_HEADROOM = 0.9
#: A machine whose spindle turns more than this share away from the next part's commanded
#: speed changes speed first (it is set to the new speed's equilibrium: a job change).
SPEED_CHANGE_TOLERANCE = 0.05


@dataclass(frozen=True)
class SimulationConfig:
    """sample_rate [Hz] (>= 5 kHz by default); load_model "physical" or "thesis";
    axial_slices of the edge cloud;
    thesis_feed: the thesis's a [m] in A = a dh (thesis model only); channels: the sensed
    signals (``sensors.CHANNELS``), default torque, speed, current."""

    sample_rate: float = 5000.0
    load_model: str = "physical"
    axial_slices: int = 10
    thesis_feed: float = 20 * MM
    channels: tuple = DEFAULT_CHANNELS

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", check_channels(self.channels))
        object.__setattr__(self, "sample_rate", finite_scalar("sample_rate", self.sample_rate, positive=True))
        if self.load_model not in LOAD_MODELS:
            raise ValueError(f"load_model must be one of {LOAD_MODELS}, got {self.load_model!r}")
        for name in ("axial_slices",):
            object.__setattr__(self, name, positive_int(name, getattr(self, name)))
