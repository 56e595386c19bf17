"""What a pass or a run of the simulator returns: ``PassResult`` (one pass of N machines),
``PartGroup`` (the machines of one job of a job mix) and ``RunResult`` (run to failure)."""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import fields as dataclass_fields

import numpy as np

#: Fields of a PassResult that are the program's, the same for every machine of the pass.
SHARED_FIELDS = ("pass_index", "t", "position", "position_base", "programmed_cut", "feed")


@dataclass(frozen=True, eq=False)
class PassResult:
    """One pass of N machines; arrays (N, S) unless noted. Sensed signals carry noise,
    ``true_*`` do not. Forces: tangential = sum dF_t (the thesis's F_t), normal = sum dF_r
    (its F_n); depth = axial depth of cut dh; tool_life_used in percent of the Taylor life."""

    pass_index: int
    t: np.ndarray  # (S,) time within the pass [s]
    time: np.ndarray  # (N, S) machine time [s]
    position: np.ndarray  # (S, 3) tool tip, workpiece frame [m]
    position_base: np.ndarray  # (S, 3) tool tip, machine base frame [m] (eq. 3.12 pose)
    programmed_cut: np.ndarray  # (S,) bool: the sample lies on a cutting move of the program
    feed: np.ndarray  # (S,) commanded feed of the active move [m/s]
    signals: dict  # channel name -> (N, S) sensed signal (the config's channels, in order)
    true_signals: dict  # channel name -> (N, S) the same without the sensor chain
    true_torque: np.ndarray
    true_speed: np.ndarray
    true_current: np.ndarray
    voltage: np.ndarray
    load_torque: np.ndarray
    contact: np.ndarray
    depth: np.ndarray
    tangential: np.ndarray
    normal: np.ndarray
    fx: np.ndarray  # cutting force on the tool, workpiece x [N]
    fy: np.ndarray  # cutting force on the tool, workpiece y [N]
    beta: np.ndarray
    vb: np.ndarray
    tool_life_used: np.ndarray
    flute_wear: np.ndarray  # (N, F) extra flank wear of each flute (chipping) at the pass's end [m]
    removed_volume: np.ndarray  # (N,) [m^3]
    cutting_time: np.ndarray  # (N,) in-contact time of this pass [s]
    saturated: np.ndarray  # (N,)
    stalled: np.ndarray  # (N,)

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(self.signals)

    @property
    def vb_max_end(self) -> np.ndarray:
        """(N,) the tools' VB (most worn flute) at the pass's end [m]."""
        return self.vb[:, -1] + self.flute_wear.max(axis=1)

    def signal(self, name: str) -> np.ndarray:
        """(N, S) sensed channel ``name``; ``KeyError`` naming the channels measured."""
        if name not in self.signals:
            raise KeyError(f"channel {name!r} was not measured; this pass has {list(self.signals)}")
        return self.signals[name]

    torque = property(lambda self: self.signal("torque"), doc="(N, S) sensed spindle torque [N m]")
    speed = property(lambda self: self.signal("speed"), doc="(N, S) sensed spindle speed [rad/s]")
    current = property(lambda self: self.signal("current"), doc="(N, S) sensed spindle current [A]")

    def summary(self) -> dict[str, np.ndarray]:
        """Per-machine numbers of the pass, (N,) each."""
        cut = self.contact
        n_cut = np.maximum(cut.sum(axis=1), 1)

        def in_cut(x):
            return np.where(cut, x, 0.0).sum(axis=1) / n_cut

        true = {"torque": self.true_torque, "speed": self.true_speed, "current": self.true_current}
        sensed = {name: self.signals.get(name, true[name]) for name in true}
        return {
            "mean_torque_in_cut": in_cut(sensed["torque"]),
            "mean_current_in_cut": in_cut(sensed["current"]),
            "mean_speed_in_cut": in_cut(sensed["speed"]),
            "vb_end": self.vb_max_end,
            "tool_life_used_end": self.tool_life_used[:, -1],
            "cutting_time": self.cutting_time,
            "removed_volume": self.removed_volume,
        }


@dataclass(frozen=True, eq=False)
class PartGroup:
    """Machines ``rows`` that cut a part of job ``job`` in one call, and their PassResult."""

    job: int
    rows: np.ndarray
    result: "PassResult"


@dataclass(frozen=True, eq=False)
class RunResult:
    """Run-to-failure of N machines: per-pass summaries (P, N) and, optionally, the passes."""

    summaries: dict[str, np.ndarray]
    failed_at_pass: np.ndarray  # (N,) row of ``summaries`` whose pass reached VB_limit, -1 if none
    cutting_time_to_failure: np.ndarray  # (N,) [s], NaN if not reached
    passes: list[PassResult] | None
    simulated_time: float  # machine time simulated [s] (all passes, one machine)
    samples: int  # physics samples per machine


def merge(results: list[PassResult]) -> PassResult:
    """Stack the per-machine fields of passes of disjoint machine blocks (in order)."""
    if len(results) == 1:
        return results[0]
    values = {}
    for f in dataclass_fields(PassResult):
        items = [getattr(r, f.name) for r in results]
        if f.name in SHARED_FIELDS:
            values[f.name] = items[0]
        elif isinstance(items[0], dict):
            values[f.name] = {key: np.concatenate([item[key] for item in items]) for key in items[0]}
        else:
            values[f.name] = np.concatenate(items)
    return PassResult(**values)
