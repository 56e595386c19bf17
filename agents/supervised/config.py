"""The hyperparameters of ``fit``: their defaults and the checked, saved set (``FitConfig``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import positive_int
from cnc_gym.agents.supervised.data import N_FEATURES

#: Default hyperparameters of ``fit``.
DEFAULT_EPOCHS = 100
DEFAULT_HIDDEN = (64, 64)
DEFAULT_LR = 3e-3
DEFAULT_WEIGHT_DECAY = 1e-4
DEFAULT_BATCH_SIZE = 128


@dataclass(frozen=True)
class FitConfig:
    """The checked hyperparameters of ``fit`` (saved with the network)."""

    seed: int
    epochs: int
    hidden: tuple[int, ...]
    lr: float
    weight_decay: float
    history: int
    first_pass: bool
    batch_size: int
    calibration_tools: int

    @property
    def n_inputs(self) -> int:
        return N_FEATURES * (self.history + 1 + int(self.first_pass))

    def to_dict(self) -> dict:
        """Plain types (``torch.load(weights_only=True)`` reads them back)."""
        return {"seed": self.seed, "epochs": self.epochs, "hidden": list(self.hidden), "lr": self.lr,
                "weight_decay": self.weight_decay, "history": self.history, "first_pass": self.first_pass,
                "batch_size": self.batch_size, "calibration_tools": self.calibration_tools}

    @classmethod
    def from_dict(cls, d: dict) -> "FitConfig":
        return cls(int(d["seed"]), int(d["epochs"]), tuple(int(h) for h in d["hidden"]), float(d["lr"]),
                   float(d["weight_decay"]), int(d["history"]), bool(d["first_pass"]), int(d["batch_size"]),
                   int(d["calibration_tools"]))


def _nonnegative_int(name: str, value) -> int:
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value == 0:
        return 0
    try:
        return positive_int(name, value)
    except ValueError:
        raise ValueError(f"{name} must be a non-negative integer, got {value!r}") from None


def _check_hidden(hidden) -> tuple[int, ...]:
    message = f"hidden must be a non-empty sequence of positive integers, got {hidden!r}"
    if isinstance(hidden, (str, bytes)):
        raise ValueError(message)
    try:
        sizes = tuple(hidden)
    except TypeError:
        raise ValueError(message) from None
    if not sizes:
        raise ValueError(message)
    try:
        return tuple(positive_int("hidden", h) for h in sizes)
    except ValueError:
        raise ValueError(message) from None


def _check_flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")
    return bool(value)
