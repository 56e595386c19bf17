"""The spindle drive: motor, current loop and the two speed controllers at the sample period
(``SpindleDrive``), its closed-loop matrices and a pass's response (``SpindleResponse``), with
the limits and the stall rule.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from cnc_gym._util.validation import finite_scalar, integer, real_array
from cnc_gym.machine.spindle.control import (
    CONTACT_ZETA,
    CURRENT_BANDWIDTH,
    CURRENT_SUBSTEPS,
    MAX_CURRENT_SUBSTEPS,
    MAX_POLE_PER_SAMPLE,
    NATURAL_FREQUENCY,
    NO_CONTACT_ZETA,
    CurrentController,
    SpeedController,
)
from cnc_gym.machine.spindle.loops import _closed_loop, _extremes, _limited_loop
from cnc_gym.machine.spindle.motor import SpindleMotor, _motor

#: Speed below -tolerance x max(omega_ref, 1 rad/s) counts as a reversal (round-off is not one).
REVERSAL_TOLERANCE = 1e-9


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
