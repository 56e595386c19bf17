"""Layer 1, process physics (thesis ch. 4-5): trajectories, the tool and the Z-map workpiece
(contact), cutting forces, the work materials and tool wear.

Imports only ``cnc_gym._util``; independent of ``cnc_gym.machine`` (``.importlinter``).
"""
