"""The compiled closed loops of the drive (numba): the linear recursion of every machine
(``_closed_loop``), the pass's extremes (``_extremes``) and the step-by-step loop with the
clamps and the stall rule (``_limited_loop``).
"""

from __future__ import annotations

import numpy as np

from cnc_gym._util.jit import inner, kernel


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
