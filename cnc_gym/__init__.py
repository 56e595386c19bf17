"""cnc-gym: a digital twin of a 5-axis CNC milling machine for tool state-of-health research.

The package is layered; each layer imports only the layers below it (``.importlinter`` holds
the contract, CI checks it with import-linter):

====================  =====================================================================
``benchmarks``        the SOH and maintenance benchmarks, profiling (``cnc_gym.benchmarks``)
``cli``, ``demo``     the ``cnc-gym`` command line and the README demo
``datasets``          Parquet / Minari datasets, the NASA data, dataset scoring
``agents``            estimators (EKF, PF, baselines) and RL agents (``cnc_gym.agents``)
``envs``              ``CNCMill-v0``, ``CNCMillMaintenance-v0`` and their native vector envs
``viz``               figures
``shop``              G-code reader, part library and programs, scenarios
``sim``               the batch-first simulator, its program, pass plan, results, pool
``effects``           shop-floor realism: each nuisance effect one module
``process``           trajectories, tool and Z-map contact, cutting, materials, wear
``machine``           kinematics, spindle and feed drives, sensors, features, presets
``_util``, metrics    validation, atomic writes, the numba switch, backends; SOH metrics
====================  =====================================================================

``process`` and ``machine`` are independent of each other. Importing the package registers
the Gymnasium environments ``CNCMill-v0`` (tool SOH estimation) and ``CNCMillMaintenance-v0``
(tool replacement), each with a native vector env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``). The names in ``__all__``
are importable from ``cnc_gym`` directly (loaded on first use); the pre-0.4 module paths
(``cnc_gym.env``, ``cnc_gym.contact``, ...) still import, with a ``DeprecationWarning``
(``cnc_gym._moved``).
"""

import importlib

from gymnasium.envs.registration import register

from cnc_gym import _moved

__version__ = "0.4.0.dev0"

#: Registered episode limit of CNCMill-v0: a safety cap above every scenario's pass budget
#: (the env truncates itself at the scenario's budget, 1000 passes for steel-slot).
MAX_EPISODE_STEPS = 10_000

register(
    id="CNCMill-v0",
    entry_point="cnc_gym.envs:CNCMillingEnv",
    vector_entry_point="cnc_gym.envs:CNCMillingVectorEnv",
    max_episode_steps=MAX_EPISODE_STEPS,
)
register(
    id="CNCMillMaintenance-v0",
    entry_point="cnc_gym.envs:CNCMillMaintenanceEnv",  # truncates itself at the end of the shift
    vector_entry_point="cnc_gym.envs:CNCMillMaintenanceVectorEnv",
)

_moved.install()

#: Public name -> the module that defines it (PEP 562: loaded on first use, so that
#: ``import cnc_gym`` stays cheap and no layer imports a layer above it through the package).
_EXPORTS = {
    **dict.fromkeys(("DHChain", "DHLink", "clik", "tool_chain", "workpiece_chain"), "cnc_gym.machine.kinematics"),
    **dict.fromkeys(("CircularPath", "LinearPath", "Toolpath", "Trajectory", "TrapezoidalProfile"),
                    "cnc_gym.process.trajectory"),
    **dict.fromkeys(("CNCMillingEnv", "CNCMillMaintenanceEnv", "CNCMillingVectorEnv",
                     "CNCMillMaintenanceVectorEnv", "MaintenanceCosts"), "cnc_gym.envs"),
    **dict.fromkeys(("Scenario", "get_scenario"), "cnc_gym.shop.scenarios"),
    **dict.fromkeys(("MachiningSimulator", "SimulationConfig"), "cnc_gym.sim.simulator"),
    "MachiningProgram": "cnc_gym.sim.program",
    **dict.fromkeys(("Realism", "get_realism"), "cnc_gym.effects.realism"),
    **dict.fromkeys(("FeatureLayout", "layout"), "cnc_gym.machine.features"),
    **dict.fromkeys(("Machine", "get_machine"), "cnc_gym.machine.presets"),
}

__all__ = sorted(_EXPORTS) + ["MAX_EPISODE_STEPS", "__version__"]


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cnc_gym' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
