"""Cutting forces and the thesis's friction coefficient beta (thesis sec. 2.2.1, 5.1-5.3).

* Merchant's orthogonal-cutting theory (eq. 5.3-5.24): :func:`merchant_orthogonal`.
* Specific cutting force: Kronenberg as in the thesis (eq. 5.26-5.28) and Kienzle.
* Per-point mechanistic milling forces in the linear-edge form (eq. 2.4-2.5;
  Altintas, *Manufacturing Automation*, 2nd ed. 2012, sec. 2.3):
  dF_t = (K_tc h + K_te) dz, dF_r = (K_rc h + K_re) dz, dF_a = (K_ac h + K_ae) dz,
  with the edge terms raised by flank wear VB (rubbing on the wear land).
* Normal force and resistive torque (eq. 5.36, 5.38), and beta (eq. 5.40-5.46) in two
  forms: ``thesis`` (faithful, with the Kronenberg exponent fixed) and ``physical``
  (dimensionally consistent, the default).

Symbols kept apart: the thesis's beta is both the Merchant friction angle and the spindle
friction coefficient. Here ``friction_angle`` (rad) is the former and ``beta`` /
``spindle_friction`` (N m s/rad) the latter.

Modules: ``merchant`` (orthogonal cutting), ``specific_force`` (Kienzle, Kronenberg),
``coefficients`` (the linear-edge coefficients), ``forces`` (the milling forces and their compiled
kernels) and ``beta`` (normal force, resistive torque and beta). Before cnc-gym 0.4 this package
was the module ``cnc_gym.cutting``.
"""

from cnc_gym.process.cutting.beta import (
    THESIS_BETA0,
    THESIS_FORCE_GAIN,
    ThesisBeta,
    friction_angle_from_shear_angle,
    normal_force,
    physical_beta,
    resistive_torque,
    thesis_beta,
)
from cnc_gym.process.cutting.coefficients import EdgeCoefficients
from cnc_gym.process.cutting.forces import (
    CuttingForces,
    _edge_forces,  # noqa: F401
    _forces_block,  # noqa: F401
    _lookup_forces,  # noqa: F401
    lookup_forces,
    mean_slot_torque,
    mechanistic_forces,
)
from cnc_gym.process.cutting.merchant import MerchantResult, merchant_orthogonal
from cnc_gym.process.cutting.specific_force import (
    kienzle_specific_force,
    kronenberg_kso,
    kronenberg_specific_force,
)

__all__ = [
    "MerchantResult", "merchant_orthogonal", "kienzle_specific_force", "kronenberg_kso",
    "kronenberg_specific_force", "EdgeCoefficients", "CuttingForces", "mechanistic_forces",
    "lookup_forces", "mean_slot_torque", "normal_force", "resistive_torque",
    "friction_angle_from_shear_angle", "THESIS_BETA0", "THESIS_FORCE_GAIN", "ThesisBeta",
    "thesis_beta", "physical_beta",
]
