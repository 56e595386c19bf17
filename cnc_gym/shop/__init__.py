"""Layer 4, the shop: the G-code reader (``gcode``), the part library (``parts/``) and the
programs built from it (``programs``), and the named scenarios (``scenarios``).

Imports the simulator and the layers below it.
"""
