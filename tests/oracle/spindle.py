"""The numpy spindle loop of cnc-gym 0.1 (modal first-order filters, scipy.signal.lfilter;
the step-by-step loop with limits vectorised over machines): the test oracle of the compiled
``spindle._closed_loop`` / ``spindle._limited_loop``. Not part of the package."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

MODAL_COND_MAX = 1e8
ROWS_PER_BLOCK = 2


class OracleDrive:
    """The 0.1 implementation bound to a ``SpindleDrive``: its closed-loop matrices (built as
    in 0.1) filtered through their modes as 0.1 did."""

    def __init__(self, drive):
        self.motor, self.sample_time, self.current_substeps = drive.motor, drive.sample_time, drive.current_substeps
        self.controllers, self.current, self._plant = drive.controllers, drive.current, drive._plant
        self._modes = tuple(self._modal(*mats) for mats in zip(*drive._matrices))

    @staticmethod
    def _modal(a_cl, b_cl, c_cl, d_cl):
        """0.1's modes of one closed loop: eigenvalues, eigenvectors and their inverse (None
        when ill-conditioned: the state recursion then)."""
        eig, vec = np.linalg.eig(a_cl)
        inv = np.linalg.inv(vec) if np.linalg.cond(vec) < MODAL_COND_MAX else None
        return a_cl, b_cl, c_cl, d_cl, eig, vec, inv

    def _linear(self, inputs: np.ndarray, mode: np.ndarray, x0: np.ndarray):
        """Mode segments through modal first-order filters (or the recursion if ill-conditioned).

        Machines whose contact flags switch at the same samples (the same program and tool
        geometry) are filtered together, along the sample axis.
        """
        n_mach, n_samp, _ = inputs.shape
        outputs = np.empty((n_mach, n_samp, 5))
        final = np.empty((n_mach, 5))
        groups: dict[bytes, list[int]] = {}
        for k in range(n_mach):
            groups.setdefault(np.packbits(mode[k]).tobytes(), []).append(k)
        blocks = [members[i : i + ROWS_PER_BLOCK] for members in groups.values()
                  for i in range(0, len(members), ROWS_PER_BLOCK)]
        for members in blocks:  # loop over blocks of machines and mode segments, never samples
            rows = np.array(members)
            x = x0[rows].astype(float)
            flags = mode[rows[0]]
            edges = np.flatnonzero(np.diff(flags.astype(np.int8))) + 1
            bounds = np.concatenate([[0], edges, [n_samp]])
            for s0, s1 in zip(bounds[:-1], bounds[1:]):
                a, b, c, d, eig, vec, inv = self._modes[int(flags[s0])]
                u = inputs[rows, s0:s1]  # (G, L, 2)
                if inv is None:
                    for g, row in enumerate(rows):
                        states = self._recursion(a, b, u[g], x[g])
                        outputs[row, s0:s1] = states[:-1] @ c.T + u[g] @ d.T
                        x[g] = states[-1]
                    continue
                n_rows, length = rows.size, s1 - s0
                # Element-wise sums in a fixed order (no BLAS): a machine's result must not
                # depend on how many machines share the call.
                gain_in = inv @ b  # (n, 2)
                gain_out = c @ vec  # (5, n)
                z0 = _combine(inv, x)  # (G, n)
                # modal inputs, mode-major so each filter runs on contiguous rows: (n, G, L+1)
                w = np.zeros((eig.size, n_rows, length + 1), dtype=complex)
                for j, lam in enumerate(eig):
                    w[j, :, :length] = gain_in[j, 0] * u[..., 0] + gain_in[j, 1] * u[..., 1]
                    # z_{t+1} = lam z_t + w_t from z_{s0} = z0: DF2T with zi = z0
                    w[j] = lfilter([0.0, 1.0], [1.0, -lam], w[j], axis=-1, zi=z0[:, j : j + 1])[0]
                # outputs Re(gain_out w) + d u, summed term by term in place (contiguous real
                # and imaginary parts; the same order of sums whatever the batch)
                w_re = np.ascontiguousarray(w[:, :, :length].real)
                w_im = np.ascontiguousarray(w[:, :, :length].imag)
                u0, u1 = np.ascontiguousarray(u[..., 0]), np.ascontiguousarray(u[..., 1])
                acc = np.empty((n_rows, length))
                tmp = np.empty((n_rows, length))
                for o in (0, 1, 2, 4):  # output 3 (k_t i) follows from output 1 below
                    np.multiply(u0, d[o, 0], out=acc)
                    acc += np.multiply(u1, d[o, 1], out=tmp)
                    for j in range(eig.size):
                        acc += np.multiply(w_re[j], gain_out[o, j].real, out=tmp)
                        acc -= np.multiply(w_im[j], gain_out[o, j].imag, out=tmp)
                    outputs[rows, s0:s1, o] = acc
                outputs[rows, s0:s1, 3] = self.motor.torque_constant * outputs[rows, s0:s1, 1]
                x = _combine(vec, w[:, :, -1].T).real
            final[rows] = x
        return outputs, final

    @staticmethod
    def _recursion(a, b, u, x):
        states = np.empty((u.shape[0] + 1, x.size))
        states[0] = x
        bu = u @ b.T
        for t in range(u.shape[0]):
            states[t + 1] = a @ states[t] + bu[t]
        return states

    def _stepwise(self, inputs: np.ndarray, mode: np.ndarray, x0: np.ndarray):
        """Step-by-step closed loop with the current and voltage limits and the stall rule.

        Vectorised over machines; used only for passes that hit a limit.
        """
        m = self.motor
        h = self.sample_time / self.current_substeps
        kt = m.torque_constant
        a_d, b_d = self._plant
        n_mach, n_samp, _ = inputs.shape
        i, omega, x_i, t_prev, p_prev = (x0[:, j].copy() for j in range(5))
        out = np.empty((n_mach, n_samp, 5))
        stalled = np.zeros(n_mach, dtype=bool)
        kp = np.array([c.kp for c in self.controllers])
        ki = np.array([c.ki for c in self.controllers])
        wgt = np.array([c.setpoint_weight for c in self.controllers])
        for t in range(n_samp):
            r, load = inputs[:, t, 0], inputs[:, t, 1] - m.coulomb_friction
            omega_k, i_k = omega, i  # measured at the sample instant
            sel = mode[:, t].astype(int)
            p = wgt[sel] * r - omega
            t_ref = np.clip(t_prev + kp[sel] * (p - p_prev) + ki[sel] * self.sample_time * (r - omega), -m.max_torque, m.max_torque)
            v_first = None
            for _ in range(self.current_substeps):
                err = t_ref / kt - i
                v = np.clip(kt * omega + self.current.kp * err + x_i, -m.max_voltage, m.max_voltage)
                x_i = x_i + self.current.ki * h * err * (np.abs(v) < m.max_voltage)  # no wind-up at the limit
                v_first = v if v_first is None else v_first
                # the same exact (ZOH) plant step as the linear path; at rest, static friction
                # holds the spindle unless the drive torque exceeds load + T_c
                moving = omega > 0.0
                drive = kt * i - m.viscous_friction * omega - load
                coulomb = np.where(moving, m.coulomb_friction, np.clip(drive, 0.0, m.coulomb_friction))
                t_d = load + coulomb
                i, omega = (a_d[0, 0] * i + a_d[0, 1] * omega + b_d[0, 0] * v + b_d[0, 1] * t_d,
                            a_d[1, 0] * i + a_d[1, 1] * omega + b_d[1, 0] * v + b_d[1, 1] * t_d)
                omega = np.maximum(omega, 0.0)  # a cut cannot reverse the spindle
            stalled |= (omega <= 0.0) & (r > 0.0)  # stopped although commanded to turn
            out[:, t] = np.stack([omega_k, i_k, v_first, kt * i_k, t_ref], axis=-1)
            t_prev, p_prev = t_ref, p
        final = np.stack([i, omega, x_i, t_prev, p_prev], axis=-1)
        return out, final, stalled



def _combine(matrix: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``v @ matrix.T`` for vectors v (..., n) by element-wise sums in a fixed order."""
    out = np.zeros(v.shape[:-1] + (matrix.shape[0],), dtype=np.result_type(matrix, v))
    for i in range(matrix.shape[0]):
        acc = out[..., i]
        for j in range(matrix.shape[1]):
            acc = acc + matrix[i, j] * v[..., j]
        out[..., i] = acc
    return out


