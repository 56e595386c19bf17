"""Extended Kalman filters of the tool wear (filterpy 2, ``ExtendedKalmanFilter``).

Three members of one filter family, one class (``WearEKF``) and the knowledge it is given:

* ``WearEKF(FilterSettings.v1())`` -- cnc-gym 0.1's filter (``ekf_v1`` in the benchmark): the
  nominal world of the ``clean`` track (one pass model, raw torque, no nuisance).
* ``WearEKF()`` -- the shipped, honest filter (``ekf``): the same states and laws, and for
  every published shop-floor spread (``EstimatorContext.realism``) a term that covers it
  (``FilterSettings.nominal``): the torque referenced to the air-cut level of the same part
  (spindle friction, its warm-up, a sensor offset and its drift cancel), one pass model per
  job of the mix (recognised from the programmed conditions), a random-walk strength for
  material batches, a per-tool torque offset for the edge-coefficient spread, the blank-to-
  blank spread and the wear-curve shape as noise, a chipping hazard in the VB process noise.
* ``ClairvoyantEKF`` -- the reference floor: the same filter told every draw of the tool,
  part and sensor chain (``ToolTruth``); what is left to estimate is what no draw tells:
  the sensor noise, the chips and the pass-to-pass phase.

State x = [VB (m), k (this tool's wear-rate multiplier), s (the cutting-strength factor),
b (torque offset, N m)], one step per pass:

* **process** (non-linear, the project's wear law): VB' = Phi(Phi^-1(VB) + k rho_j(s) dt), with
  Phi the nominal law's wear clock (``WearLaw.vb_at_clock``), dt the pass's engaged cutting
  time (observed) and rho_j the clock's advance per engaged second of a nominal pass of job j
  -- the simulator's own integral of R(v_c, f_z, a_p) over the pass (feed ramps and entry/exit
  engagement included); k' = k, s' = s (+ walk), b' = b. F = df/dx by central finite
  differences (``FD_STEP``, tested).
* **measurement**: z = [mean in-cut spindle torque (less the air-cut mean of the same part
  when ``referenced``), amplitude at the tooth-passing frequency] (``measured``). h(VB, s) + [b, 0]
  is the project's physics: nominal, noise-free passes of the job's program on the simulator
  over a grid of VB and strength, fitted by a polynomial in VB / VB_lim (cubic) times (1, s)
  (``PassModel``). The mean torque grows with VB (the flank-wear land rubs on every engaged
  edge) and with s; the tooth-passing amplitude scales with s but hardly with VB, so the two
  separate the wear from the strength. H = dh/dx by central differences.

Only ``EstimatorContext`` is used (the nominal scenario and the published spreads); nothing
is read from ``info``. Outputs the SOH and its standard deviation, and the RUL (seconds and
passes) as a mean with a 90 % interval from the multiplier's uncertainty.

Modules: ``kalman`` (the textbook predict / correct steps and the finite-difference Jacobian),
``pass_model`` (the states, the pass model and the measurement), ``settings`` (what the filter
is told), ``nominal`` (edge and shape responses, the clairvoyant's truth), ``filter``
(``WearEKF`` and its batch-first model, which the particle filter shares) and ``clairvoyant``.
Before cnc-gym 0.4 this package was one module.
"""


from cnc_gym.agents.ekf.kalman import correct, finite_difference_jacobian, predict, predict_update
from cnc_gym.agents.ekf.pass_model import (
    CALIBRATION_PASSES,
    CALIBRATION_S_POINTS,
    CALIBRATION_VB_MAX,
    CALIBRATION_VB_POINTS,
    CHIP,
    CHIP_STATE,
    DEFAULT_COLUMNS,
    FD_STEP,
    FEED_FD_STEP,
    K_FLOOR,
    MEASURED,
    MODEL_DEGREE,
    PassModel,
    STATES,
    calibrate_pass_model,
    measured,
)
from cnc_gym.agents.ekf.settings import (
    AMPLITUDE_STD,
    CHIP_GATE,
    CHIP_GATE_P,
    CLAIRVOYANT_GRID,
    FilterSettings,
    PROCESS_STD,
    RELATIVE_NOISE,
    RUL_MODES,
    RUL_SAMPLES,
    RUL_SEED,
    TOLD_VARIANCE,
    TORQUE_STD,
    Z_90,
    chip_gate,
)
from cnc_gym.agents.ekf.nominal import (
    EDGE_FACTORS,
    EDGE_STEP,
    SHAPE_GRID,
    ShapeModes,
    ToolTruth,
    edge_models,
    shape_modes,
)
from cnc_gym.agents.ekf.filter import WearEKF
from cnc_gym.agents.ekf.clairvoyant import ClairvoyantEKF

__all__ = [
    "correct",
    "finite_difference_jacobian",
    "predict",
    "predict_update",
    "CALIBRATION_PASSES",
    "CALIBRATION_S_POINTS",
    "CALIBRATION_VB_MAX",
    "CALIBRATION_VB_POINTS",
    "CHIP",
    "CHIP_STATE",
    "DEFAULT_COLUMNS",
    "FD_STEP",
    "FEED_FD_STEP",
    "K_FLOOR",
    "MEASURED",
    "MODEL_DEGREE",
    "PassModel",
    "STATES",
    "calibrate_pass_model",
    "measured",
    "AMPLITUDE_STD",
    "CHIP_GATE",
    "CHIP_GATE_P",
    "CLAIRVOYANT_GRID",
    "FilterSettings",
    "PROCESS_STD",
    "RELATIVE_NOISE",
    "RUL_MODES",
    "RUL_SAMPLES",
    "RUL_SEED",
    "TOLD_VARIANCE",
    "TORQUE_STD",
    "Z_90",
    "chip_gate",
    "EDGE_FACTORS",
    "EDGE_STEP",
    "SHAPE_GRID",
    "ShapeModes",
    "ToolTruth",
    "edge_models",
    "shape_modes",
    "WearEKF",
    "ClairvoyantEKF",
]
