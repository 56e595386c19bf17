"""Layer 1, the machine (thesis ch. 2-3): kinematics, spindle and feed drives, sensors and their
noise, the features the controller computes, acquisition, and the machine presets.

Imports only ``cnc_gym._util``; independent of ``cnc_gym.process`` (``.importlinter``).
"""
