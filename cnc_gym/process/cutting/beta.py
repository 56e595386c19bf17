"""Normal force and resistive torque (eq. 5.36-5.38) and the spindle friction coefficient beta
(eq. 5.40-5.46): the thesis's form (``thesis_beta``) and the physical one (``physical_beta``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.validation import finite_scalar
from cnc_gym.process.cutting.specific_force import kronenberg_kso
from cnc_gym.process.materials import Material
from cnc_gym.process.wear import THESIS_TAYLOR_EXPONENT, thesis_tool_wear


def normal_force(tangential_force, friction_angle, rake_angle) -> np.ndarray:
    """F_n = F_t tan(beta_f - gamma) (eq. 5.36), beta_f the Merchant friction angle [rad]."""
    return np.asarray(tangential_force, dtype=float) * np.tan(np.asarray(friction_angle) - np.asarray(rake_angle))


def resistive_torque(sliding_friction, radius, normal) -> np.ndarray:
    """M_res = f r F_n (eq. 5.38) [N m]."""
    return sliding_friction * radius * np.asarray(normal, dtype=float)


def friction_angle_from_shear_angle(shear_angle, rake_angle) -> np.ndarray:
    """beta_f = pi/2 - 2 phi + gamma (eq. 5.37, from Merchant's eq. 5.23)."""
    return np.pi / 2 - 2 * np.asarray(shear_angle, dtype=float) + np.asarray(rake_angle, dtype=float)


#: Thesis constants: beta_0 = 0.30 (sec. 5.3), force gain 1.1 (eq. 5.45); the wear
#: indicator of eq. 5.44 is cnc_gym.process.wear.thesis_tool_wear.
THESIS_BETA0 = 0.30
THESIS_FORCE_GAIN = 1.1


@dataclass(frozen=True, eq=False)
class ThesisBeta:
    """Output of :func:`thesis_beta` (thesis units: N, mm, rad/s; beta as the thesis has it)."""

    beta: np.ndarray
    tangential_force: np.ndarray
    normal_force: np.ndarray
    tool_wear: np.ndarray
    wear_force: np.ndarray
    resistive_torque: np.ndarray


def thesis_beta(material: Material, chip_area_mm2, spindle_speed, radius_mm, shear_angle, rake_angle, time,
                cutting_speed, beta0: float = THESIS_BETA0, taylor_n: float = THESIS_TAYLOR_EXPONENT) -> ThesisBeta:
    """The thesis's beta(t), eq. 5.40-5.46, faithfully except for the Kronenberg exponent.

    F_t = K_so(beta_f) A^(1-m) (eq. 5.35, exponent fixed as in :func:`kronenberg_specific_force`),
    tool_wear = 1.2 V_t t^n (eq. 5.44), F_t,wear = F_t (1 + 1.1 tool_wear) (eq. 5.45),
    F_n,wear = F_t,wear tan(beta_f - gamma) (eq. 5.45), beta = beta_0 + F_n,wear f r / theta_dot
    (eq. 5.46). beta_f from eq. 5.37 enters K_so in degrees. As in the thesis, forces are in N
    with A in mm^2, r in mm, and beta has no consistent unit (see docs/model.md).
    """
    area = np.asarray(chip_area_mm2, dtype=float)
    omega = np.asarray(spindle_speed, dtype=float)
    if np.any(~np.isfinite(area)) or np.any(area < 0):
        raise ValueError(f"chip_area_mm2 must be non-negative and finite, got {area}")
    if np.any(omega <= 0):
        raise ValueError(f"spindle_speed must be positive, got {omega}")
    beta_f = friction_angle_from_shear_angle(shear_angle, rake_angle)  # eq. 5.37
    ft = kronenberg_kso(material, np.rad2deg(beta_f)) * area ** (1 - material.mc)  # eq. 5.35 (fixed)
    tool_wear = thesis_tool_wear(cutting_speed, time, n=taylor_n)  # eq. 5.44
    ft_wear = ft * (1 + THESIS_FORCE_GAIN * tool_wear)  # eq. 5.45
    fn_wear = normal_force(ft_wear, beta_f, rake_angle)  # eq. 5.45
    m_res = resistive_torque(material.sliding_friction, radius_mm, fn_wear)  # eq. 5.38
    return ThesisBeta(
        beta=beta0 + m_res / omega,  # eq. 5.46
        tangential_force=ft_wear,
        normal_force=fn_wear,
        tool_wear=tool_wear,
        wear_force=ft_wear - ft,
        resistive_torque=m_res,
    )


def physical_beta(load_torque, spindle_speed, bearing_friction) -> np.ndarray:
    """Equivalent spindle friction beta = beta_0 + T_load / theta_dot [N m s/rad].

    The dimensionally consistent reading of eq. 5.40-5.41: beta_0 is the spindle's viscous
    bearing friction [N m s/rad] and Delta beta theta_dot equals the cutting load torque
    T_load = sum R dF_t (which already contains the rubbing of the wear land), so that
    I theta_ddot = C_m - beta theta_dot (eq. 5.39) holds with the true load.
    """
    omega = np.asarray(spindle_speed, dtype=float)
    if np.any(omega <= 0):
        raise ValueError(f"spindle_speed must be positive, got min {omega.min()}")
    b0 = finite_scalar("bearing_friction", bearing_friction, nonnegative=True)
    return b0 + np.asarray(load_torque, dtype=float) / omega
