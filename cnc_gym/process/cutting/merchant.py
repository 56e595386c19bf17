"""Merchant's orthogonal-cutting theory (eq. 5.3-5.24): the shear angle that minimises the
cutting force and the forces of Merchant's circle (``merchant_orthogonal``, ``MerchantResult``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class MerchantResult:
    """Forces and angles of an orthogonal cut (Merchant's circle, eq. 5.14-5.19).

    Angles in rad, forces in N. ``cutting_force`` F_c is along the cutting speed (the
    thesis's F_z), ``thrust_force`` F_t normal to it (the thesis's F_x).
    """

    shear_angle: np.ndarray
    friction_angle: np.ndarray
    cutting_force: np.ndarray
    thrust_force: np.ndarray
    shear_force: np.ndarray
    shear_normal_force: np.ndarray
    friction_force: np.ndarray
    rake_normal_force: np.ndarray
    resultant: np.ndarray
    chip_ratio: np.ndarray


def merchant_orthogonal(shear_strength, rake_angle, friction_coefficient, uncut_chip_thickness, width) -> MerchantResult:
    """Merchant's orthogonal cutting model, vectorised over its arguments.

    Parameters
    ----------
    shear_strength : tau_s, shear flow stress on the shear plane [Pa], > 0
    rake_angle : gamma [rad], in (-pi/2, pi/2)
    friction_coefficient : mu = tan(rho) on the rake face [-], >= 0
    uncut_chip_thickness : t_0 (the thesis's s_1) [m], > 0
    width : b, width of cut [m], > 0

    Notes
    -----
    The shear angle minimises the cutting force: 2 phi + rho - gamma = pi/2 (eq. 5.23).
    R = tau_s b t_0 / (sin(phi) cos(phi + rho - gamma)) from F_s = tau_s b t_0 / sin(phi) and
    F_s = R cos(phi + rho - gamma) (eq. 5.16, 5.21); then eq. 5.14-5.19.
    """
    tau = np.asarray(shear_strength, dtype=float)
    gamma = np.asarray(rake_angle, dtype=float)
    mu = np.asarray(friction_coefficient, dtype=float)
    t0 = np.asarray(uncut_chip_thickness, dtype=float)
    b = np.asarray(width, dtype=float)
    for name, arr, ok in (
        ("shear_strength", tau, tau > 0),
        ("friction_coefficient", mu, mu >= 0),
        ("uncut_chip_thickness", t0, t0 > 0),
        ("width", b, b > 0),
        ("rake_angle", gamma, np.abs(gamma) < np.pi / 2),
    ):
        if not np.all(np.isfinite(arr)) or not np.all(ok):
            raise ValueError(f"{name} out of range: {arr}")
    rho = np.arctan(mu)  # friction angle
    if np.any(rho - gamma >= np.pi / 2):
        raise ValueError(
            f"friction_coefficient={mu} with rake_angle={gamma} gives a friction angle minus rake >= 90 deg: "
            "no positive shear angle (eq. 5.23)"
        )
    phi = np.pi / 4 - 0.5 * (rho - gamma)  # eq. 5.23-5.24
    shear_force = tau * b * t0 / np.sin(phi)  # eq. 5.21 with the shear-plane area b t_0 / sin(phi)
    resultant = shear_force / np.cos(phi + rho - gamma)  # eq. 5.16
    return MerchantResult(
        shear_angle=phi,
        friction_angle=rho,
        cutting_force=resultant * np.cos(rho - gamma),  # eq. 5.14
        thrust_force=resultant * np.sin(rho - gamma),  # eq. 5.15
        shear_force=shear_force,
        shear_normal_force=resultant * np.sin(phi + rho - gamma),  # eq. 5.17
        friction_force=resultant * np.sin(rho),  # eq. 5.19
        rake_normal_force=resultant * np.cos(rho),  # eq. 5.18
        resultant=resultant,
        chip_ratio=np.sin(phi) / np.cos(phi - gamma),  # eq. 5.3
    )
