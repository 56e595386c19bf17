"""Specific cutting force: Kienzle (``kienzle_specific_force``) and Kronenberg as in the thesis
(eq. 5.26-5.28, with the exponent fixed: ``kronenberg_kso``, ``kronenberg_specific_force``).
"""

from __future__ import annotations

import numpy as np

from cnc_gym.process.materials import MM, MPA, Material


def kienzle_specific_force(uncut_chip_thickness, material: Material) -> np.ndarray:
    """k_c = k_c1.1 (h / 1 mm)^(-m_c) [Pa] (Kienzle 1952; ISCAR/VDI 3323 data)."""
    h = np.asarray(uncut_chip_thickness, dtype=float)
    if np.any(~np.isfinite(h)) or np.any(h <= 0):
        raise ValueError("uncut_chip_thickness must be positive and finite")
    return material.kc11 * (h / MM) ** (-material.mc)


def kronenberg_kso(material: Material, angle_deg) -> np.ndarray:
    """Kronenberg's specific cutting pressure K_so [N/mm^2] as in the thesis.

    Steel (eq. 5.27): 2.4 R_m^0.454 beta^0.666 with R_m in N/mm^2; cast iron and non-ferrous
    (eq. 5.28, Table 5.1): 0.9 HB^0.4 beta^0.666. ``angle_deg`` is the thesis's beta in degrees.
    """
    angle = np.asarray(angle_deg, dtype=float)
    if np.any(~np.isfinite(angle)) or np.any(angle <= 0):
        raise ValueError(f"angle_deg must be positive, got {angle}")
    if material.family == "steel":
        return 2.4 * (material.tensile_strength / MPA) ** 0.454 * angle**0.666  # eq. 5.27
    return 0.9 * material.brinell_hardness**0.4 * angle**0.666  # eq. 5.28


def kronenberg_specific_force(chip_area, material: Material, angle_deg) -> np.ndarray:
    """K_s = K_so A^(-m) [N/mm^2], A in mm^2 (eq. 5.26 with the exponent fixed).

    The thesis writes A^(-1/n) with Taylor's n = 0.18 (A^(-5.6)); the exponent of a specific
    cutting force is the chip-size exponent, 0.2-0.3 for metals. The material's Kienzle m_c
    is used (for a fixed chip width, K_s ~ h^(-m_c) ~ A^(-m_c)).
    """
    area = np.asarray(chip_area, dtype=float)
    if np.any(~np.isfinite(area)) or np.any(area < 0):
        raise ValueError("chip_area must be non-negative and finite")
    with np.errstate(divide="ignore"):
        return kronenberg_kso(material, angle_deg) * np.where(area > 0, area, np.inf) ** (-material.mc)
