"""Machines split over several simulators that run their passes in parallel threads."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from cnc_gym.process.contact import ZMap
from cnc_gym.sim.machine_state import MachineState
from cnc_gym.sim.program import MachiningProgram
from cnc_gym.sim.results import PartGroup, PassResult, merge
from cnc_gym.sim.simulator import MachiningSimulator


class MachinePool:
    """Machines split over several ``MachiningSimulator``s that run their passes in parallel
    threads (numpy and scipy release the GIL in their array work, so two blocks use two
    cores). Machine k's numbers do not depend on the split: every per-machine computation of
    the simulator is independent of the other machines in its call.
    """

    def __init__(self, sims: Sequence[MachiningSimulator]) -> None:
        self.sims = list(sims)
        if not self.sims:
            raise ValueError("sims must hold at least one MachiningSimulator")
        sizes = [s.n for s in self.sims]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)])
        self.n = int(self.offsets[-1])

    def _split(self, rows):
        """(simulator, local rows, positions in ``rows``) for each simulator touched."""
        rows = np.asarray(rows, dtype=int)
        parts = []
        for j, sim in enumerate(self.sims):
            inside = np.flatnonzero((rows >= self.offsets[j]) & (rows < self.offsets[j + 1]))
            if inside.size:
                parts.append((sim, rows[inside] - self.offsets[j], inside))
        return parts

    @property
    def program(self) -> MachiningProgram:
        return self.sims[0].program

    @property
    def zmap(self) -> ZMap:
        return self.sims[0].zmap

    def _gather(self, name: str) -> np.ndarray:
        return np.concatenate([getattr(s, name) for s in self.sims])

    vb = property(lambda self: self._gather("vb"))
    vb_max = property(lambda self: self._gather("vb_max"))
    vb_limit = property(lambda self: self._gather("vb_limit"))
    cut_time = property(lambda self: self._gather("cut_time"))

    def state_row(self, row: int, part: bool = True) -> MachineState:
        """A copy of global machine ``row``'s state (one row; ``part=False``: without its Z-map)."""
        ((sim, local, _),) = self._split([row])
        return sim.state_row(int(local[0]), part=part)

    def reset_machines(self, rows, **per_row) -> None:
        """``MachiningSimulator.reset_machines`` on global rows; list arguments follow ``rows``."""
        for sim, local, where in self._split(rows):
            kwargs = {key: ([value[i] for i in where] if isinstance(value, (list, tuple)) else value)
                      for key, value in per_row.items()}
            sim.reset_machines(local, **kwargs)

    def run_pass(self, rngs, rows=None) -> PassResult:
        """One pass of machines ``rows`` (default all), ``rngs`` one per row, in parallel."""
        return merge([res for _, res in self._parallel(rngs, rows, lambda sim, local, g: sim.run_pass(g, rows=local))])

    def run_parts(self, rngs, rows=None) -> list[PartGroup]:
        """``MachiningSimulator.run_parts`` on global rows, in parallel: one PartGroup per job
        and block (rows global, in increasing order within a group). A job's machines of
        different blocks are not merged into one PassResult: that copy of every (N, S) field
        cost more than the physics of the pass."""
        blocks = self._parallel(rngs, rows, lambda sim, local, g: sim.run_parts(
            g, np.arange(sim.n) if local is None else local))
        offsets = {id(sim): self.offsets[j] for j, sim in enumerate(self.sims)}
        groups = [PartGroup(g.job, g.rows + offsets[id(sim)], g.result) for sim, part in blocks for g in part]
        return sorted(groups, key=lambda g: (g.job, int(g.rows[0])))

    def _parallel(self, rngs, rows, call):
        """[(sim, ``call(sim, local rows or None, rngs)``)] for each simulator touched, in threads."""
        rows = np.arange(self.n) if rows is None else np.asarray(rows, dtype=int)
        rngs = list(rngs)
        jobs = [(sim, None if local.size == sim.n else local, [rngs[i] for i in where])
                for sim, local, where in self._split(rows)]
        if len(jobs) == 1:
            results = [call(*jobs[0])]
        else:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(max_workers=len(jobs)) as pool:
                results = list(pool.map(lambda job: call(*job), jobs))
        return [(job[0], result) for job, result in zip(jobs, results)]
