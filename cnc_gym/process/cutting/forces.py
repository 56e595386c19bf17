"""Mechanistic milling forces (eq. 2.4-2.5): the per-point linear-edge forces summed over the
engagement moments (``mechanistic_forces``), fused with the engagement lookup in one compiled
pass (``lookup_forces``), and the closed-form mean torque of a slot (``mean_slot_torque``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.jit import inner, kernel
from cnc_gym.process.contact import (
    LOOKUP_BLOCK,
    EngagementLookup,
    EngagementMoments,
    _moments_block,
    _unclipped,
)
from cnc_gym.process.cutting.coefficients import EdgeCoefficients


@dataclass(frozen=True, eq=False)
class CuttingForces:
    """Forces on the tool at N x M positions, in the workpiece frame [N], torque [N m].

    fx, fy, fz : resultant force components
    tangential, radial, axial : sums of dF_t, dF_r, dF_a over the engaged points (the
        thesis's F_t and its normal force F_n ~ radial)
    torque : cutting torque on the spindle sum R dF_t (opposes the rotation)
    """

    fx: np.ndarray
    fy: np.ndarray
    fz: np.ndarray
    tangential: np.ndarray
    radial: np.ndarray
    axial: np.ndarray
    torque: np.ndarray


def mechanistic_forces(engagement: EngagementMoments, coefficients: EdgeCoefficients, vb, radius: float) -> CuttingForces:
    """Sum the per-point linear-edge forces over the engaged points (eq. 2.4-2.5).

    Per engaged point, with h = f_z sin(phi) (eq. 2.4 in linear-edge form):
    dF_t = (K_tc h + K_te) dz, dF_r = (K_rc h + K_re) dz, dF_a = (K_ac h + K_ae) dz, and on the
    tool along the feed e_f and its normal e_n (Altintas's convention; the thesis's eq. 2.5
    takes the reaction on the workpiece): dF_f = -dF_t cos(phi) - dF_r sin(phi),
    dF_n = dF_t sin(phi) - dF_r cos(phi). Summed over the points these are linear in the
    engagement moments S0 = sum 1, S_s = sum sin, S_c = sum cos, S_ss = sum sin^2,
    S_sc = sum sin cos, which ``engage_points`` provides.

    ``vb`` [m] broadcasts to (N, S), e.g. (N, 1) for one value per machine.

    Flutes that differ (``engagement.flute_terms``, see contact.engagement_moments): flute j
    cuts the chip h_j = (f_z + dc_j) sin(phi) (radial runout, Kline & DeVor 1983; Altintas
    2012 sec. 2.4: dc_j = r_j - r_{j-1}) and rubs with the wear land VB + delta_j, so its
    points add dF_t = (K_tc dc_j sin(phi) + mu_VB sigma_VB delta_j) dz,
    dF_r = (K_rc dc_j sin(phi) + sigma_VB delta_j) dz, dF_a = K_ac dc_j sin(phi) dz; summed,
    these are the flute-weighted moments sum_j dc_j S_.,j and sum_j delta_j S_.,j.
    """
    eng = engagement
    n, n_samp = eng.moments.shape[1:]
    wear = np.broadcast_to(np.asarray(vb, dtype=float), (n, n_samp))
    if np.any(~np.isfinite(wear)) or np.any(wear < 0):
        raise ValueError(f"vb must be non-negative and finite, got {vb}")
    out = np.empty((7, n, n_samp))
    flute_terms = np.zeros((6, 0, 0)) if eng.flute_terms is None else np.ascontiguousarray(eng.flute_terms, dtype=float)
    e_f, e_n = eng.feed_frame
    if eng.frame_index is None:  # a frame per sample
        e_f, e_n = (np.broadcast_to(f, (n, n_samp, 2)) for f in (e_f, e_n))
        index = np.broadcast_to(np.arange(n_samp), (n, n_samp))
    else:
        index = np.broadcast_to(eng.frame_index, (n, n_samp))
    _edge_forces(np.ascontiguousarray(eng.moments, dtype=float), flute_terms,
                 np.ascontiguousarray(np.broadcast_to(eng.feed_per_tooth, (n, n_samp)), dtype=float),
                 float(eng.dz), coefficients.table(n), np.ascontiguousarray(wear),
                 np.ascontiguousarray(e_f, dtype=float), np.ascontiguousarray(e_n, dtype=float),
                 np.ascontiguousarray(index, dtype=np.int64), float(radius), out)
    fx, fy, axial, tangential, radial, torque = out[0], out[1], out[2], out[3], out[4], out[5]
    return CuttingForces(fx=fx, fy=fy, fz=axial, tangential=tangential, radial=radial, axial=axial, torque=torque)


@kernel
def _edge_forces(moments, flute_terms, f_z, dz, k, vb, e_f, e_n, frame, radius, out):  # pragma: no cover - compiled
    """``mechanistic_forces`` for N machines and S samples: out (7, N, S) = fx, fy, axial,
    tangential, radial, torque (row 6 unused). k (N, 8): K_tc, K_rc, K_ac, K_te, K_re, K_ae,
    sigma_VB, mu_VB of each machine; flute_terms (6, N, S) or empty (flutes alike); the feed
    frame of sample (m, s) is e_f[m, frame[m, s]], e_n[m, frame[m, s]]."""
    n, n_samp = f_z.shape
    flutes_differ = flute_terms.shape[1] > 0
    block = LOOKUP_BLOCK
    mom = np.zeros((11, block))
    forces = np.empty((5, block))
    for m in range(n):
        for s0 in range(0, n_samp, block):
            count = min(block, n_samp - s0)
            for j in range(5):
                for b in range(count):
                    mom[j, b] = moments[j, m, s0 + b]
            if flutes_differ:
                for j in range(6):
                    for b in range(count):
                        mom[5 + j, b] = flute_terms[j, m, s0 + b]
            _forces_block(mom, count, flutes_differ, f_z, dz, k, m, vb, e_f, e_n, frame, s0, forces)
            for j in range(5):
                for b in range(count):
                    out[j, m, s0 + b] = forces[j, b]
            for b in range(count):
                out[5, m, s0 + b] = radius * forces[3, b]


@inner
def _forces_block(mom, count, flutes_differ, f_z, dz, k, m, vb, e_f, e_n, frame, s0, out):  # pragma: no cover
    """The linear-edge forces (``mechanistic_forces``) of machine m's samples s0 .. s0 +
    count - 1 from their moments mom[0:5, b] and flute terms mom[5:11, b] (used when
    ``flutes_differ``), feed per tooth f_z, machine m's coefficients k[m], wear land vb and
    feed frame e_f, e_n at frame[m, s]: out[:, b] = fx, fy, axial, tangential, radial."""
    k_tc, k_rc, k_ac, k_te0, k_re0, k_ae = k[m, 0], k[m, 1], k[m, 2], k[m, 3], k[m, 4], k[m, 5]
    sigma, mu = k[m, 6], k[m, 7]
    mu_sigma = mu * sigma  # K_te(VB + delta) - K_te(VB) = mu sigma delta
    for b in range(count):
        s = s0 + b
        s0_, s_s, s_c, s_ss, s_sc = mom[0, b], mom[1, b], mom[2, b], mom[3, b], mom[4, b]
        land = sigma * vb[m, s]
        k_te = k_te0 + mu * land  # K_te(VB) = K_te + mu_VB sigma_VB VB
        k_re = k_re0 + land  # K_re(VB) = K_re + sigma_VB VB
        c = f_z[m, s]
        tangential = dz * (k_tc * c * s_s + k_te * s0_)
        radial = dz * (k_rc * c * s_s + k_re * s0_)
        axial = dz * (k_ac * c * s_s + k_ae * s0_)
        t_cos = dz * (k_tc * c * s_sc + k_te * s_c)  # sum dF_t cos(phi)
        t_sin = dz * (k_tc * c * s_ss + k_te * s_s)  # sum dF_t sin(phi)
        r_cos = dz * (k_rc * c * s_sc + k_re * s_c)  # sum dF_r cos(phi)
        r_sin = dz * (k_rc * c * s_ss + k_re * s_s)  # sum dF_r sin(phi)
        if flutes_differ:
            c_s, c_sc, c_ss, w_0, w_s, w_c = mom[5, b], mom[6, b], mom[7, b], mom[8, b], mom[9, b], mom[10, b]
            tangential = tangential + dz * (k_tc * c_s + mu_sigma * w_0)
            radial = radial + dz * (k_rc * c_s + sigma * w_0)
            axial = axial + dz * k_ac * c_s
            t_cos = t_cos + dz * (k_tc * c_sc + mu_sigma * w_c)
            t_sin = t_sin + dz * (k_tc * c_ss + mu_sigma * w_s)
            r_cos = r_cos + dz * (k_rc * c_sc + sigma * w_c)
            r_sin = r_sin + dz * (k_rc * c_ss + sigma * w_s)
        f_feed = -(t_cos + r_sin)  # dF_f = -dF_t cos(phi) - dF_r sin(phi)
        f_norm = t_sin - r_cos  # dF_n = dF_t sin(phi) - dF_r cos(phi)
        p = frame[m, s]
        out[0, b] = f_feed * e_f[m, p, 0] + f_norm * e_n[m, p, 0]
        out[1, b] = f_feed * e_f[m, p, 1] + f_norm * e_n[m, p, 1]
        out[2, b] = axial
        out[3, b] = tangential
        out[4, b] = radial


def lookup_forces(lookup: EngagementLookup, coefficients: np.ndarray, vb: np.ndarray, radius: float,
                  outputs: tuple, rows: slice, cols: slice) -> None:
    """The engagement lookup and the edge forces of its samples in one compiled pass
    (``contact.engagement_moments`` then :func:`mechanistic_forces`, the same sums, without
    the (11, N, S) moments between them), written into ``outputs`` = (torque, tangential,
    radial, fx, fy), each an array whose block [rows, cols] holds the lookup's (N, S)
    samples. ``coefficients``: (N, 8) ``EdgeCoefficients.table``; ``vb`` (N, S) [m],
    non-negative and finite (the simulator's wear along the pass)."""
    n, n_samp = lookup.shape
    if rows.stop - rows.start != n or cols.stop - cols.start != n_samp:
        raise ValueError(f"the block [{rows}, {cols}] does not hold the lookup's {n} x {n_samp} samples")
    if coefficients.shape != (n, 8) or vb.shape != (n, n_samp):
        raise ValueError(f"coefficients must be ({n}, 8) and vb ({n}, {n_samp}), got {coefficients.shape}, {vb.shape}")
    e_f, e_n = lookup.feed_frame
    _lookup_forces(*lookup.args, float(lookup.dz), np.ascontiguousarray(coefficients, dtype=float),
                   np.ascontiguousarray(vb, dtype=float), np.ascontiguousarray(e_f, dtype=float),
                   np.ascontiguousarray(e_n, dtype=float), float(radius), rows.start, cols.start, *outputs)


@kernel
def _lookup_forces(store, plain, machine_slot, profile_id, position, m, rows, inv_step, offset, sin_o, cos_o, z, flute,
                   f_z, theta, chip, wear, flutes_differ, combo_of, combined, dz, k, vb, e_f, e_n, radius, r0, c0,
                   torque, tangential, radial, fx, fy):  # pragma: no cover - compiled
    """:func:`lookup_forces`: sample (i, s) -> block [r0 + i, c0 + s] of the five outputs."""
    n, n_samp = theta.shape
    block = LOOKUP_BLOCK
    acc = np.empty((chip.shape[1], 5))
    mom = np.empty((11, block))
    forces = np.empty((5, block))
    unclipped = _unclipped(chip)
    for i in range(n):
        for s0 in range(0, n_samp, block):
            count = min(block, n_samp - s0)
            _moments_block(i, s0, count, store, plain, machine_slot, profile_id, position, m, rows, inv_step, offset,
                           sin_o, cos_o, z, flute, f_z, theta, chip, wear, flutes_differ, combo_of, combined, unclipped,
                           acc, mom)
            _forces_block(mom, count, flutes_differ, f_z, dz, k, i, vb, e_f, e_n, position, s0, forces)
            row, at = r0 + i, c0 + s0
            for b in range(count):
                torque[row, at + b] = radius * forces[3, b]
            for b in range(count):
                tangential[row, at + b] = forces[3, b]
            for b in range(count):
                radial[row, at + b] = forces[4, b]
            for b in range(count):
                fx[row, at + b] = forces[0, b]
            for b in range(count):
                fy[row, at + b] = forces[1, b]


def mean_slot_torque(coefficients: EdgeCoefficients, flutes: int, axial_depth, feed_per_tooth, radius, vb=0.0,
                     entry=0.0, exit=np.pi) -> np.ndarray:
    """Closed-form torque averaged over a revolution for an engagement [entry, exit].

    T = R (N a / 2 pi) [-K_tc c cos(phi) + K_te phi]_entry^exit (Altintas 2012, sec. 2.3:
    average of the linear-edge tangential force; independent of the helix angle).
    """
    k_te, _, _ = coefficients.edge_terms(vb)
    a = np.asarray(axial_depth, dtype=float)
    c = np.asarray(feed_per_tooth, dtype=float)

    def primitive(phi):
        return -coefficients.K_tc * c * np.cos(phi) + k_te * phi

    return radius * flutes * a / (2 * np.pi) * (primitive(exit) - primitive(entry))
