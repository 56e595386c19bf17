"""The numpy edge forces of cnc-gym 0.1: the test oracle of ``cutting.mechanistic_forces``."""

import numpy as np

from cnc_gym.contact import EngagementMoments
from cnc_gym.cutting import CuttingForces, EdgeCoefficients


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
    s0, s_s, s_c, s_ss, s_sc = eng.moments
    k_te, k_re, k_ae = coefficients.edge_terms(np.broadcast_to(np.asarray(vb, dtype=float), s0.shape))
    c = eng.feed_per_tooth
    dz = eng.dz
    tangential = dz * (coefficients.K_tc * c * s_s + k_te * s0)
    radial = dz * (coefficients.K_rc * c * s_s + k_re * s0)
    axial = dz * (coefficients.K_ac * c * s_s + k_ae * s0)
    t_cos = dz * (coefficients.K_tc * c * s_sc + k_te * s_c)  # sum dF_t cos(phi)
    t_sin = dz * (coefficients.K_tc * c * s_ss + k_te * s_s)  # sum dF_t sin(phi)
    r_cos = dz * (coefficients.K_rc * c * s_sc + k_re * s_c)  # sum dF_r cos(phi)
    r_sin = dz * (coefficients.K_rc * c * s_ss + k_re * s_s)  # sum dF_r sin(phi)
    if eng.flute_terms is not None:
        # flute_terms = (sum dc S_s, sum dc S_sc, sum dc S_ss, sum delta S0, sum delta S_s, sum delta S_c)
        c_s, c_sc, c_ss, w_0, w_s, w_c = eng.flute_terms
        mu_sigma = coefficients.flank_friction * coefficients.flank_stress  # K_te(VB + delta) - K_te(VB) = mu sigma delta
        sigma = coefficients.flank_stress  # K_re(VB + delta) - K_re(VB) = sigma delta
        tangential = tangential + dz * (coefficients.K_tc * c_s + mu_sigma * w_0)
        radial = radial + dz * (coefficients.K_rc * c_s + sigma * w_0)
        axial = axial + dz * coefficients.K_ac * c_s
        t_cos = t_cos + dz * (coefficients.K_tc * c_sc + mu_sigma * w_c)
        t_sin = t_sin + dz * (coefficients.K_tc * c_ss + mu_sigma * w_s)
        r_cos = r_cos + dz * (coefficients.K_rc * c_sc + sigma * w_c)
        r_sin = r_sin + dz * (coefficients.K_rc * c_ss + sigma * w_s)
    f_feed = -(t_cos + r_sin)
    f_norm = t_sin - r_cos
    e_f, e_n = eng.sample_frames()
    return CuttingForces(
        fx=f_feed * e_f[..., 0] + f_norm * e_n[..., 0],
        fy=f_feed * e_f[..., 1] + f_norm * e_n[..., 1],
        fz=axial,
        tangential=tangential,
        radial=radial,
        axial=axial,
        torque=radius * tangential,
    )
