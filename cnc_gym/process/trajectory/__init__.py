"""Operational-space trajectory planning (thesis ch. 4, eq. 4.1-4.29).

A *trajectory* is a geometric path p(s) parametrised by arc length s (eq. 4.2) together
with a timing law s(t) (eq. 4.6). Paths here are straight lines (eq. 4.10-4.11) and
circles/arcs (eq. 4.22-4.27), in 2-D or 3-D; the timing law is the trapezoidal velocity
profile (eq. 4.6-4.9). A :class:`Toolpath` chains segments end to end -- cutting moves
at their own feed and rapid moves -- and is what a machining program becomes.

Units: metres, seconds (the thesis's cm examples are converted in the tests).
All evaluation methods are vectorised over ``t`` (or ``s``).
Reference: Siciliano et al., *Robotics*, 2009, sec. 4.3 (the thesis's [17]).

Modules: ``timing`` (the trapezoidal timing law), ``paths`` (lines, circles, helices) and
``toolpath`` (trajectories and the toolpath of a program). Before cnc-gym 0.4 this package was the
module ``cnc_gym.trajectory``.
"""

from cnc_gym.process.trajectory.paths import (
    AXIS_UNIT_TOL,
    MIN_RADIUS,
    CircularPath,
    HelicalPath,
    LinearPath,
    Path,
)
from cnc_gym.process.trajectory.timing import TrapezoidalProfile
from cnc_gym.process.trajectory.toolpath import (
    CUT,
    LENGTH_RTOL,
    MAX_SAMPLES,
    RAPID,
    Segment,
    Toolpath,
    ToolpathSamples,
    Trajectory,
)

__all__ = [
    "TrapezoidalProfile", "AXIS_UNIT_TOL", "MIN_RADIUS", "Path", "LinearPath", "CircularPath",
    "HelicalPath", "LENGTH_RTOL", "MAX_SAMPLES", "Trajectory", "CUT", "RAPID", "Segment",
    "ToolpathSamples", "Toolpath",
]
