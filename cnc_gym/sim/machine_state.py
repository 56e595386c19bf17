"""The per-machine state of a simulator: one row per machine, every field an array."""

from __future__ import annotations

from dataclasses import dataclass, field
from dataclasses import fields as dataclass_fields

import numpy as np


def as_list(name: str, value, n: int, kind) -> list:
    """``value`` (one ``kind``, or a list/tuple of ``n``) as a list of ``n``; ``ValueError``
    naming ``name`` otherwise."""
    items = list(value) if isinstance(value, (list, tuple)) else [value] * n
    if len(items) != n or not all(isinstance(v, kind) for v in items):
        raise ValueError(f"{name} must be a {kind.__name__} or {n} of them")
    return items


def objects(items) -> np.ndarray:
    """A (N,) object array of Python objects (never unpacked into a deeper array)."""
    out = np.empty(len(items), dtype=object)
    out[:] = list(items)
    return out


@dataclass(eq=False)
class MachineState:
    """Everything that differs from machine to machine, one row per machine.

    Every field is an array whose leading axis is the machine (N, ...): numbers as float
    arrays, per-machine objects (tool, material, wear law, sensor chain, the moment-table
    usage counters) as (N,) object arrays. ``take(rows)`` and ``put(rows, part)`` work on all
    fields alike, so a new per-machine quantity is one new field here, or, for a shop-floor
    effect, an entry its module declares (``effects``) -- nothing else has to know its name
    (the vector env's autoreset and the machine pool run subsets of rows).
    """

    vb: np.ndarray  # (N,) flank wear VB [m]
    vb_initial: np.ndarray  # (N,) VB of the new tool [m]
    vb_limit: np.ndarray  # (N,) the tool's VB_lim [m]
    rate_multiplier: np.ndarray  # (N,) tool-to-tool wear-rate factor
    time: np.ndarray  # (N,) machine time of the tool [s]
    cut_time: np.ndarray  # (N,) engaged cutting time of the tool [s]
    theta: np.ndarray  # (N,) spindle angle at the next pass's start [rad]
    spindle_state: np.ndarray  # (N, 5) drive state (spindle.SpindleDrive)
    heights: np.ndarray  # (N, nx, ny) Z-map of the part on the machine [m]
    tools: np.ndarray  # (N,) Tool
    materials: np.ndarray  # (N,) Material
    wear_laws: np.ndarray  # (N,) WearLaw
    sensors: np.ndarray  # (N,) SensorModel
    usage: np.ndarray  # (N,) int arrays: samples each profile served, by profile id (contact.MomentTables)
    flute_wear: np.ndarray  # (N, F) extra flank wear of each flute (e.g. chipping) [m]
    sensor_walk: np.ndarray  # (N, C) random-walk offsets of the sensor channels
    job: np.ndarray  # (N,) the job (program of the simulator's job mix) of the machine's next part
    #: The effects' own per-machine state (``cnc_gym.effects``: name -> (N, ...) array, each
    #: effect's ``Effect.state``); read as attributes too (``state.thermal``).
    effects: dict = field(default_factory=dict)

    def __getattr__(self, name: str):
        effects = self.__dict__.get("effects")
        if effects is not None and name in effects:
            return effects[name]
        raise AttributeError(f"MachineState has no field or effect state {name!r}")

    def __setattr__(self, name: str, value) -> None:
        effects = self.__dict__.get("effects")
        if effects is not None and name in effects:
            effects[name] = value
        else:
            object.__setattr__(self, name, value)

    @property
    def vb_max(self) -> np.ndarray:
        """(N,) the tool's VB: its most worn flute's (VB + chipping), the SOH truth [m]."""
        return self.vb + self.flute_wear.max(axis=1)

    @property
    def n(self) -> int:
        return int(self.vb.shape[0])

    def take(self, rows, *, part: bool = True) -> "MachineState":
        """A copy of machines ``rows`` (object fields: the same objects); ``part=False``
        leaves out the parts' Z-maps (``heights`` empty), e.g. for reading the draws."""
        rows = np.asarray(rows, dtype=int)
        return MachineState(**{f.name: (getattr(self, f.name)[rows].copy() if part or f.name != "heights"
                                        else np.zeros((rows.size, 0, 0)))
                               for f in dataclass_fields(self) if f.name != "effects"},
                            effects={name: value[rows].copy() for name, value in self.effects.items()})

    def put(self, rows, part: "MachineState") -> None:
        """Write ``part`` (as many machines as ``rows``) back into machines ``rows``."""
        rows = np.asarray(rows, dtype=int)
        if part.n != rows.size:
            raise ValueError(f"part holds {part.n} machines, rows {rows.size}")
        for f in dataclass_fields(self):
            if f.name != "effects":
                getattr(self, f.name)[rows] = getattr(part, f.name)
        for name, value in self.effects.items():
            value[rows] = part.effects[name]
