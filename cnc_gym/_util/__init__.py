"""Layer 0, utilities: argument validation, atomic writes, the numba switch, run backends.

Imports nothing of cnc_gym; every other layer may import it.
"""
