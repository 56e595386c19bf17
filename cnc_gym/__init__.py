"""cnc-gym: a digital twin of a 5-axis CNC milling machine for tool state-of-health research.

Modules follow the thesis's chapters and import one way:
kinematics / trajectory -> contact -> cutting -> spindle -> simulator -> env.
Importing the package registers the Gymnasium environments ``CNCMill-v0`` (tool SOH
estimation) and ``CNCMillMaintenance-v0`` (tool replacement), each with a native vector env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``).
"""

from gymnasium.envs.registration import register

from cnc_gym.kinematics import DHChain, DHLink, clik, tool_chain, workpiece_chain
from cnc_gym.trajectory import (
    CircularPath,
    LinearPath,
    Toolpath,
    Trajectory,
    TrapezoidalProfile,
)

__version__ = "0.4.0.dev0"

#: Registered episode limit of CNCMill-v0: a safety cap above every scenario's pass budget
#: (the env truncates itself at the scenario's budget, 1000 passes for steel-slot).
MAX_EPISODE_STEPS = 10_000

register(
    id="CNCMill-v0",
    entry_point="cnc_gym.env:CNCMillingEnv",
    vector_entry_point="cnc_gym.env:CNCMillingVectorEnv",
    max_episode_steps=MAX_EPISODE_STEPS,
)
register(
    id="CNCMillMaintenance-v0",
    entry_point="cnc_gym.env:CNCMillMaintenanceEnv",  # truncates itself at the end of the shift
    vector_entry_point="cnc_gym.env:CNCMillMaintenanceVectorEnv",
)

__all__ = [
    "DHChain",
    "DHLink",
    "clik",
    "tool_chain",
    "workpiece_chain",
    "CircularPath",
    "LinearPath",
    "Toolpath",
    "Trajectory",
    "TrapezoidalProfile",
]
