"""A machining program (its passes' toolpaths and the spindle speed) and the size limits of a
pass that the simulator checks before it allocates anything."""

from __future__ import annotations

from dataclasses import dataclass

from cnc_gym._util.validation import finite_scalar
from cnc_gym.process.trajectory import CUT, CircularPath, HelicalPath, Toolpath

#: Most physics samples per machine and pass (a bound checked before anything is allocated:
#: 2e7 samples = 66 min of pass at 5 kHz, 160 MB per (N, S) float64 field and machine).
MAX_PASS_SAMPLES = 20_000_000
#: Most samples of one pass over all machines of a simulator (N x S): ~30 (N, S) float64
#: fields are alive in a pass, so 4e7 samples is ~10 GB -- within a 24 GB machine.
MAX_BATCH_SAMPLES = 40_000_000


@dataclass(frozen=True, eq=False)
class MachiningProgram:
    """Passes on one part: toolpaths of the tool tip in the workpiece frame (3-D, metres),
    cut at ``spindle_speed`` [rad/s]. Cutting moves must keep the tip height constant along
    arcs; lines may ramp."""

    passes: tuple[Toolpath, ...]
    spindle_speed: float
    name: str = "program"

    def __post_init__(self) -> None:
        passes = tuple(self.passes)
        if not passes:
            raise ValueError("passes must contain at least one Toolpath")
        for k, tp in enumerate(passes):
            if not isinstance(tp, Toolpath) or tp.dim != 3 or not tp.segments:
                raise ValueError(f"passes[{k}] must be a non-empty 3-D Toolpath")
            for j, seg in enumerate(tp.segments):
                path = seg.trajectory.path
                if isinstance(path, CircularPath) and seg.kind == CUT and abs(abs(path.axis[2]) - 1.0) > 1e-9:
                    raise ValueError(f"passes[{k}].segments[{j}]: cutting arcs must lie in a plane normal to the tool axis")
                if isinstance(path, HelicalPath) and seg.kind == CUT:
                    raise ValueError(f"passes[{k}].segments[{j}]: helical cutting moves are not simulated (the Z-map "
                                     f"removes material along arcs at a constant height); ramp in with straight moves")
        object.__setattr__(self, "passes", passes)
        object.__setattr__(self, "spindle_speed", finite_scalar("spindle_speed", self.spindle_speed, positive=True))


def check_pass_size(programs, sample_rate: float, n_machines: int) -> None:
    """``ValueError`` naming ``sample_rate`` if a pass of ``programs`` would exceed
    ``MAX_PASS_SAMPLES`` per machine or ``MAX_BATCH_SAMPLES`` for ``n_machines`` -- checked
    before anything is allocated."""
    longest = max(tp.duration for p in programs for tp in p.passes) * sample_rate
    if longest > MAX_PASS_SAMPLES or longest * n_machines > MAX_BATCH_SAMPLES:
        raise ValueError(
            f"sample_rate={sample_rate:g} Hz gives {longest:.3g} samples per pass for {n_machines} machine(s): "
            f"more than {MAX_PASS_SAMPLES:.0e} per machine or {MAX_BATCH_SAMPLES:.0e} in all; lower sample_rate or "
            f"the number of machines")

