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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from cnc_gym._util.jit import inner, kernel
from cnc_gym._util.validation import finite_scalar, integer, lookup, real_array, text

#: Speed below -tolerance x max(omega_ref, 1 rad/s) counts as a reversal (round-off is not one).
REVERSAL_TOLERANCE = 1e-9


@dataclass(frozen=True)
class SpindleMotor:
    """DC spindle motor and spindle mechanics (eq. 2.2-2.3, 5.39), SI units.

    inertia [kg m^2] (rotor + spindle + tool), torque_constant k_t [N m/A] (= k_e [V s/rad]),
    resistance R [ohm], inductance L [H], viscous_friction b [N m s/rad], coulomb_friction
    T_c [N m], max_voltage [V], max_current [A], design_load: the nominal cutting torque
    [N m] the contact speed controller is tuned for.
    """

    name: str
    inertia: float
    torque_constant: float
    resistance: float
    inductance: float
    viscous_friction: float
    coulomb_friction: float
    max_voltage: float
    max_current: float
    design_load: float = 0.0
    source: str = ""

    def __post_init__(self) -> None:
        text("name", self.name)
        text("source", self.source)
        for name in ("inertia", "torque_constant", "resistance", "inductance", "max_voltage", "max_current"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))
        for name in ("viscous_friction", "coulomb_friction", "design_load"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))

    def friction_torque(self, omega) -> np.ndarray:
        """b omega + T_c sign(omega) [N m]."""
        omega = real_array("omega", omega)
        return self.viscous_friction * omega + self.coulomb_friction * np.sign(omega)

    def steady_current(self, load_torque, omega) -> np.ndarray:
        """Current at constant speed: (T_load + b omega + T_c) / k_t [A]."""
        return (real_array("load_torque", load_torque) + self.friction_torque(omega)) / self.torque_constant

    @property
    def max_torque(self) -> float:
        return self.torque_constant * self.max_current

    @property
    def no_load_speed(self) -> float:
        """Speed at which the back-EMF reaches max_voltage [rad/s]."""
        return self.max_voltage / self.torque_constant


MOTORS: dict[str, SpindleMotor] = {
    # A direct-drive DC spindle of an 11 kW-class vertical machining centre, sized from its
    # duty: 48 N m peak (k_t I_max), 600 V armature -> 500 rad/s (4800 rpm) no-load speed,
    # so 11 kW near 230 rad/s; armature time constant L/R = 15 ms and R chosen for ~4 %
    # copper loss at 40 A (typical of 10-15 kW DC motors; e.g. Hughes & Drury, *Electric
    # Motors and Drives*, 4th ed., ch. 3-4 for the scaling). Inertia: rotor 0.015 +
    # spindle/holder/tool 0.010 kg m^2. Friction: 0.2 N m drag at 200 rad/s (b) plus 0.3 N m
    # bearing preload (T_c) -- order of a grease-lubricated spindle's no-load loss.
    "machining-centre": SpindleMotor(
        "machining-centre", inertia=0.025, torque_constant=1.2, resistance=0.4, inductance=6e-3,
        viscous_friction=1e-3, coulomb_friction=0.3, max_voltage=600.0, max_current=40.0, design_load=24.0,
        source="derived (see docstring and docs/model.md)",
    ),
    # Effective constants of the NASA milling data set's machine (Matsuura MC-510V, geared
    # spindle) referred to the spindle, calibrated on case 1 run 1 (mill_case1_runs1-2.mat):
    # no-load smcDC 1.4 A at 95.2 rad/s, in-cut 7.03 A; the cut's model torque 18.4 N m
    # (70 mm face mill, 6 inserts, GG25, a_p 1.5 mm, f_z 0.083 mm, full immersion) gives
    # k_t = 18.4 / (7.03 - 1.4) = 3.3 N m/A; the no-load 4.6 N m split into 2.0 N m Coulomb
    # and 0.027 N m s/rad viscous (assumption: one speed only in the data).
    "nasa-mc510v": SpindleMotor(
        "nasa-mc510v", inertia=0.15, torque_constant=3.3, resistance=1.0, inductance=15e-3,
        viscous_friction=0.027, coulomb_friction=2.0, max_voltage=600.0, max_current=20.0, design_load=18.4,
        source="calibrated on NASA milling case 1 run 1 (docs/model.md)",
    ),
    # The thesis's spindle (sec. 5.3-5.4): beta_0 = 0.30 as viscous friction; inertia and
    # electrical constants are not given -- assumed as for "machining-centre" -- and the
    # thesis's controllers have no limits, so neither has this drive (1 MV, 1 MA): its toy
    # loads (10^2-10^3 N m) would stall any real spindle.
    "thesis": SpindleMotor(
        "thesis", inertia=0.025, torque_constant=1.2, resistance=0.4, inductance=6e-3,
        viscous_friction=0.30, coulomb_friction=0.0, max_voltage=1e6, max_current=1e6, design_load=100.0,
        source="thesis sec. 5.3 (beta_0 = 0.30); the rest assumed, limits removed",
    ),
}


def get_motor(name: str) -> SpindleMotor:
    """Spindle motor preset by name; ``KeyError`` listing the known names otherwise."""
    return lookup(MOTORS, name, "spindle motor")


# --------------------------------------------------------------------------- controllers

@dataclass(frozen=True)
class SpeedController:
    """Discrete 2-DOF PI speed controller in incremental form (torque reference out).

    T_ref,k = T_ref,k-1 + kp (p_k - p_k-1) + ki Ts (r_k - omega_k), p = setpoint_weight r - omega
    """

    kp: float
    ki: float
    setpoint_weight: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", finite_scalar("kp", self.kp, nonnegative=True))
        object.__setattr__(self, "ki", finite_scalar("ki", self.ki, nonnegative=True))
        object.__setattr__(self, "setpoint_weight", finite_scalar("setpoint_weight", self.setpoint_weight, nonnegative=True))

    @classmethod
    def pole_placement(cls, inertia: float, damping: float, natural_frequency: float, zeta: float) -> "SpeedController":
        """PI for the plant 1/(I s + beta): closed-loop I s^2 + (beta + kp) s + ki = I (s^2 + 2 zeta wn s + wn^2).

        With set-point weight 0 the reference path has no zero, so the step response is the
        second-order one: overshoot exp(-pi zeta / sqrt(1 - zeta^2)), 10-90 % rise time
        ~ (1 - 0.4167 zeta + 2.917 zeta^2) / wn, 2 % settling ~ 4 / (zeta wn) (Franklin,
        Powell, Emami-Naeini, *Feedback Control of Dynamic Systems*, sec. 3.4).
        """
        inertia = finite_scalar("inertia", inertia, positive=True)
        damping = finite_scalar("damping", damping, nonnegative=True)
        natural_frequency = finite_scalar("natural_frequency", natural_frequency, positive=True)
        zeta = finite_scalar("zeta", zeta, positive=True)
        kp = 2.0 * zeta * natural_frequency * inertia - damping
        if kp <= 0:
            raise ValueError(f"damping={damping} is too large for natural_frequency={natural_frequency}")
        return cls(kp=kp, ki=natural_frequency**2 * inertia, setpoint_weight=0.0)


@dataclass(frozen=True)
class CurrentController:
    """PI current controller with back-EMF feed-forward: V = k_e omega + kp (i_ref - i) + x_I."""

    kp: float
    ki: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", finite_scalar("kp", self.kp, nonnegative=True))
        object.__setattr__(self, "ki", finite_scalar("ki", self.ki, nonnegative=True))

    @classmethod
    def pole_zero_cancellation(cls, motor: SpindleMotor, bandwidth: float) -> "CurrentController":
        """kp = L wc, ki = R wc: the PI zero cancels the armature pole, i/i_ref = wc/(s + wc)."""
        _motor("motor", motor)
        wc = finite_scalar("bandwidth", bandwidth, positive=True)
        return cls(kp=motor.inductance * wc, ki=motor.resistance * wc)


#: Design targets (thesis sec. 5.4): rise time < 3 ms, settling time < 10 ms, overshoot < 12 %.
SPEC_RISE_TIME = 3e-3
SPEC_SETTLING_TIME = 10e-3
SPEC_OVERSHOOT = 0.12
#: Chosen second-order targets: zeta 0.8 (1.5 % overshoot), wn 1100 rad/s (rise 2.3 ms,
#: settling 4.5 ms) without contact; contact: zeta 0.85, same wn -- more damping against the
#: load's entry step, at the same speed of response. Current loop 6000 rad/s (> 5 wn).
NO_CONTACT_ZETA, CONTACT_ZETA = 0.8, 0.85
NATURAL_FREQUENCY = 1100.0
CURRENT_BANDWIDTH = 6000.0
CURRENT_SUBSTEPS = 4
#: Most current-loop sub-steps per sample (the step-by-step path loops over them).
MAX_CURRENT_SUBSTEPS = 1000


def _motor(name: str, motor) -> SpindleMotor:
    if not isinstance(motor, SpindleMotor):
        raise ValueError(f"{name} must be a SpindleMotor, got {type(motor).__name__}")
    return motor
#: Largest continuous pole x sampling period the discretised designs are used with.
MAX_POLE_PER_SAMPLE = 0.3


# --------------------------------------------------------------------------- the drive

@dataclass(frozen=True, eq=False)
class SpindleResponse:
    """Spindle signals over a pass, each (N, S)."""

    speed: np.ndarray  # omega [rad/s]
    current: np.ndarray  # armature current i [A]
    voltage: np.ndarray  # armature voltage V [V]
    motor_torque: np.ndarray  # k_t i [N m]
    torque_reference: np.ndarray  # T_ref [N m]
    saturated: np.ndarray  # (N,) bool: the current or voltage limit was reached in the pass
    stalled: np.ndarray  # (N,) bool: the spindle stopped while commanded to turn
    final_state: np.ndarray  # (N, 5) state for the next pass


@dataclass(frozen=True, eq=False)
class SpindleDrive:
    """Motor + current loop + two speed controllers at the sample period ``sample_time``.

    State x = [i, omega, x_I, T_ref_prev, p_prev]; inputs u = [r, T_d] with
    T_d = T_load + T_c (Coulomb friction, omega > 0). ``controllers[0]`` is used without
    contact, ``controllers[1]`` in contact.
    """

    motor: SpindleMotor
    sample_time: float
    controllers: tuple[SpeedController, SpeedController]
    current: CurrentController
    current_substeps: int = CURRENT_SUBSTEPS
    _matrices: tuple = field(init=False, repr=False)
    _plant: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _motor("motor", self.motor)
        object.__setattr__(self, "sample_time", finite_scalar("sample_time", self.sample_time, positive=True))
        object.__setattr__(self, "current_substeps", integer("current_substeps", self.current_substeps, minimum=1,
                                                             maximum=MAX_CURRENT_SUBSTEPS))
        try:
            controllers = tuple(self.controllers)
        except TypeError:
            controllers = ()
        if len(controllers) != 2 or not all(isinstance(c, SpeedController) for c in controllers):
            raise ValueError(f"controllers must be two SpeedController (no contact, contact), got {self.controllers!r}")
        object.__setattr__(self, "controllers", controllers)
        if not isinstance(self.current, CurrentController):
            raise ValueError(f"current must be a CurrentController, got {type(self.current).__name__}")
        loops = [self._closed_loop(c) for c in self.controllers]  # (A, B, C, D) without / with contact
        object.__setattr__(self, "_matrices", tuple(np.ascontiguousarray(np.stack(m)) for m in zip(*loops)))

    @classmethod
    def design(cls, motor: SpindleMotor, sample_rate: float, contact_damping: float = 0.0) -> "SpindleDrive":
        """The two controllers for the spec, against the modelled plant.

        No contact: plant 1/(I s + b) (bearing friction only, as the thesis's beta = 0 case).
        Contact: plant 1/(I s + b + contact_damping), contact_damping the load's equivalent
        viscous term beta - b = T_load / omega of the thesis's eq. 5.41 at the nominal cut.
        """
        _motor("motor", motor)
        sample_rate = finite_scalar("sample_rate", sample_rate, positive=True)
        contact_damping = finite_scalar("contact_damping", contact_damping, nonnegative=True)
        # below 5 kHz the loops slow down with the sampling (wn Ts, wc h <= 0.3): the spec holds
        # at the default 5 kHz; a lower rate trades the speed of response for cheaper samples
        wn = min(NATURAL_FREQUENCY, MAX_POLE_PER_SAMPLE * sample_rate)
        wc = min(CURRENT_BANDWIDTH, MAX_POLE_PER_SAMPLE * sample_rate * CURRENT_SUBSTEPS)
        no_contact = SpeedController.pole_placement(motor.inertia, motor.viscous_friction, wn, NO_CONTACT_ZETA)
        contact = SpeedController.pole_placement(motor.inertia, motor.viscous_friction + contact_damping, wn, CONTACT_ZETA)
        current = CurrentController.pole_zero_cancellation(motor, wc)
        return cls(motor, 1.0 / sample_rate, (no_contact, contact), current)

    # ------------------------------------------------------------------ linear model
    def _closed_loop(self, ctrl: SpeedController):
        """Discrete closed loop over one sample: x+ = A x + B u, outputs y = C x + D u.

        Outputs: [omega, i, V (first sub-step), k_t i, T_ref].
        """
        m = self.motor
        h = self.sample_time / self.current_substeps
        ts = self.sample_time
        # plant [i, omega], inputs [V, T_d] (eq. 2.2-2.3): ZOH over h
        a_c = np.array([[-m.resistance / m.inductance, -m.torque_constant / m.inductance],
                        [m.torque_constant / m.inertia, -m.viscous_friction / m.inertia]])
        b_c = np.array([[1.0 / m.inductance, 0.0], [0.0, -1.0 / m.inertia]])
        aug = np.zeros((4, 4))
        aug[:2, :2], aug[:2, 2:] = a_c * h, b_c * h
        phi = expm(aug)
        a_d, b_d = phi[:2, :2], phi[:2, 2:]
        # augmented vector z = [i, omega, x_I, T_ref_prev, p_prev, r, T_d] -> linear maps
        n = 7
        speed = np.eye(n)  # speed-controller update at the sample instant
        w = ctrl.setpoint_weight
        # p_k = w r - omega; T_ref = T_ref_prev + kp (p_k - p_prev) + ki ts (r - omega)
        t_ref = np.zeros(n)
        t_ref[3] = 1.0
        t_ref[[5, 1, 4]] += ctrl.kp * np.array([w, -1.0, -1.0])
        t_ref[[5, 1]] += ctrl.ki * ts * np.array([1.0, -1.0])
        p_row = np.zeros(n)
        p_row[[5, 1]] = [w, -1.0]
        speed[3], speed[4] = t_ref, p_row  # T_ref_prev <- T_ref_k, p_prev <- p_k
        # one current sub-step: V = k_e omega + kp_i (T_ref/k_t - i) + x_I
        kt = m.torque_constant
        v_row = np.zeros(n)
        v_row[1] = kt
        v_row[3] += self.current.kp / kt
        v_row[0] -= self.current.kp
        v_row[2] = 1.0
        sub = np.eye(n)
        sub[0:2] = a_d[:, 0:1] * np.eye(n)[0] + a_d[:, 1:2] * np.eye(n)[1] + b_d[:, 0:1] * v_row + b_d[:, 1:2] * np.eye(n)[6]
        sub[2] = np.eye(n)[2] + self.current.ki * h * (np.eye(n)[3] / kt - np.eye(n)[0])
        period = np.linalg.matrix_power(sub, self.current_substeps) @ speed
        a_cl, b_cl = period[:5, :5], period[:5, 5:]
        out = np.zeros((5, n))
        out[0, 1] = 1.0
        out[1, 0] = 1.0
        out[2] = v_row @ speed
        out[3, 0] = kt
        out[4] = t_ref
        c_cl, d_cl = out[:, :5], out[:, 5:]
        object.__setattr__(self, "_plant", (a_d, b_d))
        radius = np.max(np.abs(np.linalg.eigvals(a_cl)))
        if radius >= 1.0:
            raise ValueError(f"closed loop is unstable (|eig| max {radius}); check the controller gains")
        return a_cl, b_cl, c_cl, d_cl

    def equilibrium(self, omega_ref, load_torque=0.0) -> np.ndarray:
        """Steady state x for constant speed ``omega_ref`` and load, (N, 5)."""
        omega = np.atleast_1d(real_array("omega_ref", omega_ref, finite=True))
        load = _broadcast("load_torque", real_array("load_torque", load_torque, finite=True), omega.shape)
        m = self.motor
        i = m.steady_current(load, omega)
        t_ref = m.torque_constant * i
        v = m.resistance * i + m.torque_constant * omega
        x_i = v - m.torque_constant * omega  # V = k_e omega + kp (i_ref - i) + x_I with i_ref = i
        p = self.controllers[0].setpoint_weight * omega - omega
        return np.stack([i, omega, x_i, t_ref, p], axis=-1)

    # ------------------------------------------------------------------ simulation
    def simulate(self, omega_ref, load_torque, contact, x0=None) -> SpindleResponse:
        """Run the closed loop over a pass for N machines.

        omega_ref, load_torque : (N, S) speed reference [rad/s] and cutting torque [N m]
        contact : (N, S) bool, selects the speed controller
        x0 : (N, 5) initial state; default the equilibrium at omega_ref[:, 0] without load
        """
        r = real_array("omega_ref", omega_ref)
        if r.ndim > 2 or r.size == 0:
            raise ValueError(f"omega_ref must be a non-empty (N, S) array, got shape {r.shape}")
        r = np.atleast_2d(r)
        load = _broadcast("load_torque", real_array("load_torque", load_torque), r.shape)
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(load))):
            raise ValueError("omega_ref and load_torque must be finite")
        mode = _broadcast("contact", _flags("contact", contact), r.shape)
        if np.any(r < 0):
            raise ValueError(f"omega_ref must be non-negative, got min {r.min()}")
        if x0 is None:
            x0 = self.equilibrium(r[:, 0])
        else:
            x0 = real_array("x0", x0, finite=True)
            if x0.shape != (r.shape[0], 5):
                raise ValueError(f"x0 must have shape ({r.shape[0]}, 5), got {x0.shape}")
        return self.respond(r, load, mode, x0)

    def respond(self, omega_ref: np.ndarray, load_torque: np.ndarray, contact: np.ndarray,
                x0: np.ndarray) -> SpindleResponse:
        """:meth:`simulate` without its input checks, for callers whose arrays are already
        what it checks for (the simulator's own): omega_ref, load_torque (N, S) finite floats,
        omega_ref >= 0, contact (N, S) bool, x0 (N, 5) finite."""
        r = omega_ref
        disturbance = load_torque + self.motor.coulomb_friction
        (speed, current, voltage, torque, t_ref), final = self._loop(r, disturbance, contact, x0)
        limit_t, limit_v = self.motor.max_torque, self.motor.max_voltage
        extremes = np.empty((r.shape[0], 4))  # max |T_ref|, max |V|, min omega, max omega_ref
        _extremes(t_ref, voltage, speed, np.ascontiguousarray(r, dtype=float), extremes)
        beyond = (extremes[:, 0] > limit_t) | (extremes[:, 1] > limit_v)
        # the linear model holds while omega > 0 (Coulomb friction of constant sign)
        reversed_ = extremes[:, 2] < -REVERSAL_TOLERANCE * np.maximum(extremes[:, 3], 1.0)
        stalled = np.zeros(r.shape[0], dtype=bool)
        redo = beyond | reversed_
        if redo.any():
            rows = np.flatnonzero(redo)
            inputs = np.stack([r[rows], disturbance[rows]], axis=-1)  # (rows, S, 2)
            out_sat, final_sat, stall = self._stepwise(inputs, contact[rows], x0[rows])
            speed[rows], current[rows], voltage[rows], torque[rows], t_ref[rows] = np.moveaxis(out_sat, -1, 0)
            final[rows], stalled[rows] = final_sat, stall
            _extremes(t_ref, voltage, speed, np.ascontiguousarray(r, dtype=float), extremes)
        at_limit = 1.0 - 1e-9
        saturated = (extremes[:, 0] >= at_limit * limit_t) | (extremes[:, 1] >= at_limit * limit_v)
        return SpindleResponse(speed, current, voltage, torque, t_ref, saturated, stalled, final)

    def _loop(self, reference, disturbance, mode, x0):
        """The closed loop of every machine, sample by sample (compiled :func:`_closed_loop`):
        x+ = A_m x + B_m u, y = C_m x + D_m u with m the sample's contact flag, u = [r, T_d].
        Returns ((speed, current, voltage, k_t i, T_ref), each (N, S); final state (N, 5))."""
        a, b, c, d = self._matrices
        n_mach, n_samp = mode.shape
        outputs = tuple(np.empty((n_mach, n_samp)) for _ in range(5))  # separate: each small enough to reuse
        final = np.empty((n_mach, 5))
        _closed_loop(a, b, c, d, self.motor.torque_constant, np.ascontiguousarray(reference, dtype=float),
                     np.ascontiguousarray(disturbance, dtype=float), np.ascontiguousarray(mode, dtype=np.bool_),
                     np.ascontiguousarray(x0, dtype=float), *outputs, final)
        return outputs, final

    def _stepwise(self, inputs: np.ndarray, mode: np.ndarray, x0: np.ndarray):
        """Step-by-step closed loop with the current and voltage limits and the stall rule
        (compiled :func:`_limited_loop`); used only for passes that hit a limit."""
        m = self.motor
        a_d, b_d = self._plant
        gains = np.array([[c.kp, c.ki, c.setpoint_weight] for c in self.controllers])
        limits = np.array([m.torque_constant, m.max_torque, m.max_voltage, m.viscous_friction, m.coulomb_friction,
                           self.current.kp, self.current.ki, self.sample_time])
        n_mach, n_samp, _ = inputs.shape
        out = np.empty((n_mach, n_samp, 5))
        final = np.empty((n_mach, 5))
        stalled = np.zeros(n_mach, dtype=np.bool_)
        _limited_loop(np.ascontiguousarray(a_d), np.ascontiguousarray(b_d), gains, limits, self.current_substeps,
                      np.ascontiguousarray(inputs, dtype=float), np.ascontiguousarray(mode, dtype=np.bool_),
                      np.ascontiguousarray(x0, dtype=float), out, final, stalled)
        return out, final, stalled


@kernel
def _closed_loop(a, b, c, d, kt, reference, disturbance, mode, x0, speed, current, voltage, torque, t_ref,
                 final):  # pragma: no cover - compiled
    """x_(t+1) = A_m x_t + B_m u_t, y_t = C_m x_t + D_m u_t (``SpindleDrive._closed_loop``),
    u = [r, T_d], m = mode[k, t] (0 no contact, 1 contact); outputs y = speed, current,
    voltage, k_t i (k_t times the current), T_ref, each (N, S).
    a (2, 5, 5), b (2, 5, 2), c (2, 5, 5), d (2, 5, 2); x0 (N, 5). Each machine's numbers
    depend on its own row only (the GIL is released: a machine pool's threads run their
    blocks on separate cores)."""
    n_mach, n_samp = mode.shape
    # the state in registers and every sum written out in the order of the textbook loop
    # (v = D u, then v += C_j x_j for j = 0..4): the same numbers, ~25 % faster than indexing
    # a state array (the recursion is latency-bound)
    for k in range(n_mach):
        x0_, x1, x2, x3, x4 = x0[k, 0], x0[k, 1], x0[k, 2], x0[k, 3], x0[k, 4]
        for t in range(n_samp):
            m = 1 if mode[k, t] else 0
            u0 = reference[k, t]
            u1 = disturbance[k, t]
            # (the mode's matrices indexed in place: a view a[m] per sample costs its
            # reference counting, more than the row's arithmetic)
            y0 = _row(c, d, m, 0, u0, u1, x0_, x1, x2, x3, x4)
            y1 = _row(c, d, m, 1, u0, u1, x0_, x1, x2, x3, x4)
            y2 = _row(c, d, m, 2, u0, u1, x0_, x1, x2, x3, x4)
            y4 = _row(c, d, m, 4, u0, u1, x0_, x1, x2, x3, x4)
            speed[k, t] = y0
            current[k, t] = y1
            voltage[k, t] = y2
            torque[k, t] = kt * y1
            t_ref[k, t] = y4
            x0_, x1, x2, x3, x4 = (_row(a, b, m, 0, u0, u1, x0_, x1, x2, x3, x4),
                                   _row(a, b, m, 1, u0, u1, x0_, x1, x2, x3, x4),
                                   _row(a, b, m, 2, u0, u1, x0_, x1, x2, x3, x4),
                                   _row(a, b, m, 3, u0, u1, x0_, x1, x2, x3, x4),
                                   _row(a, b, m, 4, u0, u1, x0_, x1, x2, x3, x4))
        final[k, 0] = x0_
        final[k, 1] = x1
        final[k, 2] = x2
        final[k, 3] = x3
        final[k, 4] = x4


@kernel
def _extremes(t_ref, voltage, speed, reference, out):  # pragma: no cover - compiled
    """out[k] = max |T_ref|, max |V|, min omega and max omega_ref of machine k's pass."""
    for k in range(t_ref.shape[0]):
        t_max = 0.0
        v_max = 0.0
        w_min = np.inf
        r_max = -np.inf
        for t in range(t_ref.shape[1]):
            t_max = max(t_max, abs(t_ref[k, t]))
            v_max = max(v_max, abs(voltage[k, t]))
            w_min = min(w_min, speed[k, t])
            r_max = max(r_max, reference[k, t])
        out[k, 0] = t_max
        out[k, 1] = v_max
        out[k, 2] = w_min
        out[k, 3] = r_max


@inner
def _row(m, u_gain, mode, i, u0, u1, x0, x1, x2, x3, x4):  # pragma: no cover - compiled
    """Row i of M x + G u of mode ``mode`` (M = m[mode], G = u_gain[mode]):
    (G_i0 u0 + G_i1 u1) + M_i0 x0 + ... + M_i4 x4, summed in that order."""
    v = u_gain[mode, i, 0] * u0 + u_gain[mode, i, 1] * u1
    v += m[mode, i, 0] * x0
    v += m[mode, i, 1] * x1
    v += m[mode, i, 2] * x2
    v += m[mode, i, 3] * x3
    v += m[mode, i, 4] * x4
    return v


@kernel
def _limited_loop(a_d, b_d, gains, limits, substeps, inputs, mode, x0, out, final, stalled):  # pragma: no cover
    """The closed loop with the clamps (speed loop |T_ref| <= k_t I_max; current loop
    |V| <= V_max, integrator frozen at the limit) and static friction at rest: the spindle
    is held at omega = 0 unless the drive torque exceeds load + T_c (``stalled`` when it
    stops although commanded to turn). Plant step: the exact ZOH (a_d, b_d) over a sub-step.
    gains (2, 3): kp, ki, setpoint weight of the two speed controllers; limits: k_t,
    T_max, V_max, b, T_c, kp_i, ki_i, T_s."""
    kt, t_max, v_max, visc, t_c, kp_i, ki_i, ts = (limits[0], limits[1], limits[2], limits[3], limits[4], limits[5],
                                                  limits[6], limits[7])
    h = ts / substeps
    n_mach, n_samp = mode.shape
    for k in range(n_mach):
        i, omega, x_i, t_prev, p_prev = x0[k, 0], x0[k, 1], x0[k, 2], x0[k, 3], x0[k, 4]
        for t in range(n_samp):
            r = inputs[k, t, 0]
            load = inputs[k, t, 1] - t_c
            omega_k, i_k = omega, i  # measured at the sample instant
            sel = 1 if mode[k, t] else 0
            p = gains[sel, 2] * r - omega
            t_ref = t_prev + gains[sel, 0] * (p - p_prev) + gains[sel, 1] * ts * (r - omega)
            t_ref = min(max(t_ref, -t_max), t_max)
            v_first = 0.0
            for sub in range(substeps):
                err = t_ref / kt - i
                v = min(max(kt * omega + kp_i * err + x_i, -v_max), v_max)
                if abs(v) < v_max:  # no wind-up at the limit
                    x_i = x_i + ki_i * h * err
                if sub == 0:
                    v_first = v
                if omega > 0.0:
                    coulomb = t_c
                else:
                    coulomb = min(max(kt * i - visc * omega - load, 0.0), t_c)
                t_d = load + coulomb
                i, omega = (a_d[0, 0] * i + a_d[0, 1] * omega + b_d[0, 0] * v + b_d[0, 1] * t_d,
                            a_d[1, 0] * i + a_d[1, 1] * omega + b_d[1, 0] * v + b_d[1, 1] * t_d)
                omega = max(omega, 0.0)  # a cut cannot reverse the spindle
            if omega <= 0.0 and r > 0.0:  # stopped although commanded to turn
                stalled[k] = True
            out[k, t, 0] = omega_k
            out[k, t, 1] = i_k
            out[k, t, 2] = v_first
            out[k, t, 3] = kt * i_k
            out[k, t, 4] = t_ref
            t_prev, p_prev = t_ref, p
        final[k, 0], final[k, 1], final[k, 2], final[k, 3], final[k, 4] = i, omega, x_i, t_prev, p_prev


def _broadcast(name: str, arr: np.ndarray, shape: tuple) -> np.ndarray:
    try:
        return np.broadcast_to(arr, shape)
    except ValueError:
        raise ValueError(f"{name} of shape {arr.shape} does not broadcast to {shape}") from None


def _flags(name: str, value) -> np.ndarray:
    """``value`` as a bool array; only bool input (Python, numpy) is accepted, not 0/1 or strings."""
    if isinstance(value, (str, bytes)) or value is None:
        raise ValueError(f"{name} must be a bool array, got {value!r}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a bool array, got {type(value).__name__} ({exc})") from None
    if arr.dtype.kind != "b":
        raise ValueError(f"{name} must be a bool array, got dtype {arr.dtype}")
    return arr


def step_metrics(t, y, y0, y1) -> tuple[float, float, float]:
    """10-90 % rise time, 2 % settling time and overshoot of a step from y0 to y1."""
    t = real_array("t", t, finite=True)
    y = real_array("y", y, finite=True)
    if t.ndim != 1 or t.size == 0 or y.shape != t.shape:
        raise ValueError(f"t and y must be non-empty 1-D arrays of one shape, got {t.shape} and {y.shape}")
    y0 = finite_scalar("y0", y0)
    y1 = finite_scalar("y1", y1)
    if y1 == y0:
        raise ValueError(f"y1 must differ from y0={y0} (a step of zero height)")
    frac = (y - y0) / (y1 - y0)
    rise = t[np.argmax(frac >= 0.9)] - t[np.argmax(frac >= 0.1)]
    outside = np.flatnonzero(np.abs(frac - 1.0) > 0.02)
    settle = t[outside[-1] + 1] - t[0] if outside.size and outside[-1] + 1 < t.size else (0.0 if not outside.size else np.inf)
    return float(rise), float(settle), float(max(frac.max() - 1.0, 0.0))
