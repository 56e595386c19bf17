"""Layer 3, the simulator: a machining program (``program``), its pass plan, machine state,
the batch-first simulator (``simulator``), its results and the worker pool.

Imports ``cnc_gym.effects``, ``cnc_gym.process``, ``cnc_gym.machine`` and ``cnc_gym._util``.
"""
