"""The numpy edge forces of cnc-gym 0.1: the test oracle of ``cutting.mechanistic_forces``."""

import numpy as np

from cnc_gym.process.contact import EngagementMoments
from cnc_gym.process.cutting import CuttingForces, EdgeCoefficients


def mechanistic_forces(engagement: EngagementMoments, coefficients: EdgeCoefficients, vb, radius: float) -> CuttingForces:
    """0.1's ``cutting.mechanistic_forces``: eq. 2.4-2.5 summed over the engagement moments by numpy."""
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
