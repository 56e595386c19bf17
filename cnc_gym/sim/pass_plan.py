"""The plan of a pass: what its toolpath segments need of the program (the same for every
part, computed once per job and pass), and the part cache (a segment's engagement profile on
a part that every machine has, and the part after the cut)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cnc_gym._util.jit import kernel
from cnc_gym.process.contact import EngagementProfile
from cnc_gym.process.trajectory import CUT


@dataclass(frozen=True, eq=False)
class SegmentPlan:
    """What a toolpath segment of a pass needs of the program (the same every part)."""

    index: int
    segment: object  # the toolpath Segment
    cut: bool
    cols: slice  # its samples in the pass
    position: np.ndarray  # (S_seg,) engagement position (grid cell of travel) of each sample
    counts: np.ndarray  # (M,) samples per position
    mid: np.ndarray  # (M,) each position's representative sample (within the segment)
    feed_per_tooth: np.ndarray  # (S_seg,) f_z [m]
    centre: np.ndarray  # (M, 3) tool tip at each position [m]
    direction: np.ndarray  # (M, 2) feed velocity at each position [m/s]


@dataclass(frozen=True, eq=False)
class PartState:
    """A segment on a part: the part before it (``before``), its engagement profile on one
    machine, the part after it and the volume it removes [m^3]."""

    before: np.ndarray
    profile: object
    after: np.ndarray
    removed: float
    batches: dict = field(default_factory=dict)  # N -> the profile broadcast over N machines

    def profile_for(self, n: int):
        """The profile broadcast over ``n`` machines (not copied; the same object every pass,
        so that ``contact.engagement_moments`` indexes it once)."""
        if n == 1:
            return self.profile
        if n not in self.batches:
            p = self.profile
            self.batches[n] = EngagementProfile(
                p.angles, np.broadcast_to(p.depth, (n,) + p.depth.shape[1:]),
                tuple(np.broadcast_to(f, (n,) + f.shape[1:]) for f in p.feed_frame),
                *(np.broadcast_to(a, (n,) + a.shape[1:]) for a in (p.entry, p.exit, p.axial_depth, p.contact)))
        return self.batches[n]


def segment_plans(samples, toolpath, flutes: int, omega: float, resolution: float) -> list[SegmentPlan]:
    """The segments of a pass (``samples``: ``toolpath.sample(fs)``) with what depends on the
    program only: their samples, one engagement position per grid cell of travel
    (``resolution``, the design notes' spatial step) and the feed per tooth at ``omega``
    [rad/s] for a tool of ``flutes`` flutes."""
    plans = []
    for seg_index in np.unique(samples.segment):
        idx = np.flatnonzero(samples.segment == seg_index)
        cols = slice(int(idx[0]), int(idx[-1]) + 1)  # a segment's samples are contiguous
        pos = samples.position[cols]
        vel = samples.velocity[cols, :2]
        travel = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos[:, :2], axis=0), axis=1))])
        cell = np.floor(travel / resolution).astype(np.int64)
        _, first, position = np.unique(cell, return_index=True, return_inverse=True)
        counts = np.bincount(position, minlength=first.size)
        mid = first + counts // 2  # each cell's representative sample (not its first: a move
        # starting from rest has zero feed at its first sample)
        f_z = np.linalg.norm(vel, axis=1) * 2 * np.pi / (flutes * omega)  # feed per tooth
        seg = toolpath.segments[seg_index]
        plans.append(SegmentPlan(int(seg_index), seg, seg.kind == CUT, cols, position.astype(np.int64),
                                 counts, mid, f_z, pos[mid], vel[mid]))
    # the segments tile the pass, in order: every sample's depth, VB and clock are written
    # segment by segment (the simulator allocates them uninitialised)
    stops = [0] + [p.cols.stop for p in plans]
    if [p.cols.start for p in plans] != stops[:-1] or stops[-1] != samples.t.size:
        raise RuntimeError(f"the segments' samples {[(p.cols.start, p.cols.stop) for p in plans]} do not tile the "
                           f"pass's {samples.t.size} samples")
    return plans


def spread(position: np.ndarray, cols: slice, per_position: tuple, into: tuple) -> None:
    """Per-position values onto the segment's samples: ``into[i][:, cols] =
    per_position[i][:, position]`` for every pair, (N, M) -> (N, S_seg), in one compiled
    pass (numpy's gathers cost ~0.1 ms each on a 35 k-sample pass). Arrays of one dtype
    family per pair (float into float, bool into bool)."""
    for values, out in zip(per_position, into):
        _spread(position, cols.start, values, out)


@kernel
def _spread(position, c0, values, out):  # pragma: no cover - compiled
    for k in range(values.shape[0]):
        for s in range(position.size):
            out[k, c0 + s] = values[k, position[s]]
