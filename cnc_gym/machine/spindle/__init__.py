"""Spindle drive: DC motor, mechanics, current loop and the two speed controllers.

Thesis sec. 2.2 (DC motor, eq. 2.2-2.3) and sec. 5.4 (speed control, eq. 5.39, 5.47-5.50):

    L di/dt   = V - R i - k_e omega                                  (eq. 2.2)
    I domega/dt = k_t i - b omega - T_c - T_load                     (eq. 2.2-2.3, 5.39)

with k_t = k_e (SI), viscous bearing friction b (the thesis's beta_0) and Coulomb friction
T_c; T_load is the cutting torque. The drive is a cascade, as in industrial DC drives:

* a **current loop** (PI with back-EMF feed-forward) at ``current_substeps`` x the sample
  rate, so the motor current is a state of the model, not a rescaled torque;
* a **speed loop** at the sample rate: a discrete PI in incremental (velocity) form with
  set-point weighting, ``T_ref,k = T_ref,k-1 + K_p (p_k - p_k-1) + K_i T_s (r_k - omega_k)``,
  ``p = w r - omega``. There are two of them, for no contact and for contact (eq. 5.49-5.50);
  the incremental form keeps T_ref as the shared state, so switching on the contact flag is
  bumpless by construction.

Given the load, the closed loop is linear: one pass is the recursion x+ = A x + B u of the
closed-loop matrices of the sample's mode (no contact / contact), run by a compiled kernel
(:func:`_closed_loop`, numba) over every sample and, in parallel, over the machines. Limits (current: |T_ref| <= k_t I_max; voltage |V| <= V_max) are checked
afterwards; only a pass that hits one is re-run step by step with the clamps, which also defines
the stall: if the load exceeds what the current limit allows, the spindle decelerates, and at
omega = 0 it is held (``stalled``) -- a cut cannot drive the spindle backwards.

Modules: ``motor`` (the motor and its presets), ``control`` (the speed and current controllers,
their design targets and ``step_metrics``), ``drive`` (the drive and its response) and ``loops``
(the compiled closed loops). Before cnc-gym 0.4 this package was the module ``cnc_gym.spindle``.
"""

from cnc_gym.machine.spindle.control import (
    CONTACT_ZETA,
    CURRENT_BANDWIDTH,
    CURRENT_SUBSTEPS,
    MAX_CURRENT_SUBSTEPS,
    MAX_POLE_PER_SAMPLE,
    NATURAL_FREQUENCY,
    NO_CONTACT_ZETA,
    SPEC_OVERSHOOT,
    SPEC_RISE_TIME,
    SPEC_SETTLING_TIME,
    CurrentController,
    SpeedController,
    step_metrics,
)
from cnc_gym.machine.spindle.drive import (
    REVERSAL_TOLERANCE,
    SpindleDrive,
    SpindleResponse,
    _broadcast,  # noqa: F401
    _flags,  # noqa: F401
)
from cnc_gym.machine.spindle.loops import _closed_loop, _extremes, _limited_loop, _row  # noqa: F401
from cnc_gym.machine.spindle.motor import (
    MOTORS,
    SpindleMotor,
    _motor,  # noqa: F401
    get_motor,
)

__all__ = [
    "SpindleMotor", "MOTORS", "get_motor", "SpeedController", "CurrentController",
    "SPEC_RISE_TIME", "SPEC_SETTLING_TIME", "SPEC_OVERSHOOT", "NO_CONTACT_ZETA",
    "CONTACT_ZETA", "NATURAL_FREQUENCY", "CURRENT_BANDWIDTH", "CURRENT_SUBSTEPS",
    "MAX_CURRENT_SUBSTEPS", "MAX_POLE_PER_SAMPLE", "step_metrics", "REVERSAL_TOLERANCE",
    "SpindleResponse", "SpindleDrive",
]
