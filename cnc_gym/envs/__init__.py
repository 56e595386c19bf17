"""Layer 6, the Gymnasium environments ``CNCMill-v0`` and ``CNCMillMaintenance-v0`` and their
native vector envs.
"""

from cnc_gym.envs.env import (
    BOUND_MARGIN,
    DEFAULT_COSTS,
    N_FEATURES,
    OBS_MODES,
    CNCMillingEnv,
    CNCMillingVectorEnv,
    CNCMillMaintenanceEnv,
    CNCMillMaintenanceVectorEnv,
    MaintenanceCosts,
    default_workers,
    estimation_reward,
    observation_bounds,
    pass_signals,
    soh_from_action,
    union_bounds,
)

__all__ = [
    "BOUND_MARGIN", "DEFAULT_COSTS", "N_FEATURES", "OBS_MODES", "CNCMillingEnv", "CNCMillingVectorEnv",
    "CNCMillMaintenanceEnv", "CNCMillMaintenanceVectorEnv", "MaintenanceCosts", "default_workers",
    "estimation_reward", "observation_bounds", "pass_signals", "soh_from_action", "union_bounds",
]
