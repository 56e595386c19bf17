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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cnc_gym._util.jit import inner, kernel

from cnc_gym._util.validation import finite_scalar
from cnc_gym.process.contact import LOOKUP_BLOCK, EngagementLookup, EngagementMoments, _moments_block, _unclipped
from cnc_gym.process.materials import MM, MPA, Material
from cnc_gym.process.wear import THESIS_TAYLOR_EXPONENT, thesis_tool_wear

# --------------------------------------------------------------------------- Merchant


@dataclass(frozen=True, eq=False)
class MerchantResult:
    """Forces and angles of an orthogonal cut (Merchant's circle, eq. 5.14-5.19).

    Angles in rad, forces in N. ``cutting_force`` F_c is along the cutting speed (the
    thesis's F_z), ``thrust_force`` F_t normal to it (the thesis's F_x).
    """

    shear_angle: np.ndarray
    friction_angle: np.ndarray
    cutting_force: np.ndarray
    thrust_force: np.ndarray
    shear_force: np.ndarray
    shear_normal_force: np.ndarray
    friction_force: np.ndarray
    rake_normal_force: np.ndarray
    resultant: np.ndarray
    chip_ratio: np.ndarray


def merchant_orthogonal(shear_strength, rake_angle, friction_coefficient, uncut_chip_thickness, width) -> MerchantResult:
    """Merchant's orthogonal cutting model, vectorised over its arguments.

    Parameters
    ----------
    shear_strength : tau_s, shear flow stress on the shear plane [Pa], > 0
    rake_angle : gamma [rad], in (-pi/2, pi/2)
    friction_coefficient : mu = tan(rho) on the rake face [-], >= 0
    uncut_chip_thickness : t_0 (the thesis's s_1) [m], > 0
    width : b, width of cut [m], > 0

    Notes
    -----
    The shear angle minimises the cutting force: 2 phi + rho - gamma = pi/2 (eq. 5.23).
    R = tau_s b t_0 / (sin(phi) cos(phi + rho - gamma)) from F_s = tau_s b t_0 / sin(phi) and
    F_s = R cos(phi + rho - gamma) (eq. 5.16, 5.21); then eq. 5.14-5.19.
    """
    tau = np.asarray(shear_strength, dtype=float)
    gamma = np.asarray(rake_angle, dtype=float)
    mu = np.asarray(friction_coefficient, dtype=float)
    t0 = np.asarray(uncut_chip_thickness, dtype=float)
    b = np.asarray(width, dtype=float)
    for name, arr, ok in (
        ("shear_strength", tau, tau > 0),
        ("friction_coefficient", mu, mu >= 0),
        ("uncut_chip_thickness", t0, t0 > 0),
        ("width", b, b > 0),
        ("rake_angle", gamma, np.abs(gamma) < np.pi / 2),
    ):
        if not np.all(np.isfinite(arr)) or not np.all(ok):
            raise ValueError(f"{name} out of range: {arr}")
    rho = np.arctan(mu)  # friction angle
    if np.any(rho - gamma >= np.pi / 2):
        raise ValueError(
            f"friction_coefficient={mu} with rake_angle={gamma} gives a friction angle minus rake >= 90 deg: "
            "no positive shear angle (eq. 5.23)"
        )
    phi = np.pi / 4 - 0.5 * (rho - gamma)  # eq. 5.23-5.24
    shear_force = tau * b * t0 / np.sin(phi)  # eq. 5.21 with the shear-plane area b t_0 / sin(phi)
    resultant = shear_force / np.cos(phi + rho - gamma)  # eq. 5.16
    return MerchantResult(
        shear_angle=phi,
        friction_angle=rho,
        cutting_force=resultant * np.cos(rho - gamma),  # eq. 5.14
        thrust_force=resultant * np.sin(rho - gamma),  # eq. 5.15
        shear_force=shear_force,
        shear_normal_force=resultant * np.sin(phi + rho - gamma),  # eq. 5.17
        friction_force=resultant * np.sin(rho),  # eq. 5.19
        rake_normal_force=resultant * np.cos(rho),  # eq. 5.18
        resultant=resultant,
        chip_ratio=np.sin(phi) / np.cos(phi - gamma),  # eq. 5.3
    )


# --------------------------------------------------------------------------- specific force

def kienzle_specific_force(uncut_chip_thickness, material: Material) -> np.ndarray:
    """k_c = k_c1.1 (h / 1 mm)^(-m_c) [Pa] (Kienzle 1952; ISCAR/VDI 3323 data)."""
    h = np.asarray(uncut_chip_thickness, dtype=float)
    if np.any(~np.isfinite(h)) or np.any(h <= 0):
        raise ValueError("uncut_chip_thickness must be positive and finite")
    return material.kc11 * (h / MM) ** (-material.mc)


def kronenberg_kso(material: Material, angle_deg) -> np.ndarray:
    """Kronenberg's specific cutting pressure K_so [N/mm^2] as in the thesis.

    Steel (eq. 5.27): 2.4 R_m^0.454 beta^0.666 with R_m in N/mm^2; cast iron and non-ferrous
    (eq. 5.28, Table 5.1): 0.9 HB^0.4 beta^0.666. ``angle_deg`` is the thesis's beta in degrees.
    """
    angle = np.asarray(angle_deg, dtype=float)
    if np.any(~np.isfinite(angle)) or np.any(angle <= 0):
        raise ValueError(f"angle_deg must be positive, got {angle}")
    if material.family == "steel":
        return 2.4 * (material.tensile_strength / MPA) ** 0.454 * angle**0.666  # eq. 5.27
    return 0.9 * material.brinell_hardness**0.4 * angle**0.666  # eq. 5.28


def kronenberg_specific_force(chip_area, material: Material, angle_deg) -> np.ndarray:
    """K_s = K_so A^(-m) [N/mm^2], A in mm^2 (eq. 5.26 with the exponent fixed).

    The thesis writes A^(-1/n) with Taylor's n = 0.18 (A^(-5.6)); the exponent of a specific
    cutting force is the chip-size exponent, 0.2-0.3 for metals. The material's Kienzle m_c
    is used (for a fixed chip width, K_s ~ h^(-m_c) ~ A^(-m_c)).
    """
    area = np.asarray(chip_area, dtype=float)
    if np.any(~np.isfinite(area)) or np.any(area < 0):
        raise ValueError("chip_area must be non-negative and finite")
    with np.errstate(divide="ignore"):
        return kronenberg_kso(material, angle_deg) * np.where(area > 0, area, np.inf) ** (-material.mc)


# --------------------------------------------------------------------------- mechanistic forces

@dataclass(frozen=True)
class EdgeCoefficients:
    """Linear-edge milling coefficients and the wear-land terms.

    K_tc, K_rc, K_ac : cutting (shearing) coefficients [Pa]
    K_te, K_re, K_ae : edge (ploughing) coefficients of a sharp tool [N/m]
    flank_stress : sigma_VB, normal stress on the flank wear land [Pa]
    flank_friction : mu_VB on the wear land [-]

    A wear land of width VB adds sigma_VB VB per unit edge length radially and
    mu_VB sigma_VB VB tangentially (Smithey, Kapoor, DeVor 2001; Waldorf et al. 1998):
    K_re(VB) = K_re + sigma_VB VB, K_te(VB) = K_te + mu_VB sigma_VB VB.
    """

    K_tc: float
    K_rc: float
    K_ac: float
    K_te: float
    K_re: float
    K_ae: float
    flank_stress: float
    flank_friction: float

    def __post_init__(self) -> None:
        for name in ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae", "flank_stress", "flank_friction"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))

    @classmethod
    def for_material(cls, material: Material) -> "EdgeCoefficients":
        k_tc, k_rc, k_ac, k_te, k_re, k_ae = material.cutting_coefficients
        return cls(k_tc, k_rc, k_ac, k_te, k_re, k_ae, material.flank_stress, material.flank_friction)

    def edge_terms(self, vb) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(K_te, K_re, K_ae) [N/m] with flank wear VB [m]."""
        vb = np.asarray(vb, dtype=float)
        if np.any(~np.isfinite(vb)) or np.any(vb < 0):
            raise ValueError(f"vb must be non-negative and finite, got {vb}")
        land = self.flank_stress * vb
        return self.K_te + self.flank_friction * land, self.K_re + land, self.K_ae + 0.0 * vb

    def scaled(self, *, K_tc=1.0, K_rc=1.0, K_ac=1.0, K_te=1.0, K_re=1.0, K_ae=1.0, strength=1.0) -> "EdgeCoefficients":
        """A new coefficient set with each coefficient multiplied by its factor (> 0, finite).

        ``strength`` multiplies every cutting and edge coefficient and the wear-land stress
        sigma_VB together -- a harder or stronger work material raises the shear flow stress
        that all of them are proportional to (Altintas 2012, sec. 2.2: K_tc, K_rc ~ tau_s);
        the per-coefficient factors model a tool-to-tool spread (coating, edge preparation).
        mu_VB is unchanged. Works on a :meth:`per_machine` set too (factors then broadcast
        against its (N, 1) fields, e.g. (N, 1) arrays of per-machine factors).
        """
        factors = {"K_tc": K_tc, "K_rc": K_rc, "K_ac": K_ac, "K_te": K_te, "K_re": K_re, "K_ae": K_ae,
                   "strength": strength}
        for name, value in factors.items():
            arr = np.asarray(value, dtype=float)
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise ValueError(f"scale factor {name} must be positive and finite, got {value!r}")
        values = {name: getattr(self, name) * factors[name] * strength
                  for name in ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae")}
        values["flank_stress"] = self.flank_stress * strength
        values["flank_friction"] = self.flank_friction
        if all(np.ndim(v) == 0 for v in values.values()):
            return EdgeCoefficients(**{k: float(v) for k, v in values.items()})
        stacked = object.__new__(EdgeCoefficients)  # a per-machine set: (N, 1) fields
        for name, value in values.items():
            object.__setattr__(stacked, name, np.asarray(value, dtype=float))
        return stacked

    #: The fields in the order of :meth:`table` (the compiled force kernel's columns).
    FIELDS = ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae", "flank_stress", "flank_friction")

    @classmethod
    def from_table(cls, table) -> "EdgeCoefficients":
        """A :meth:`per_machine` set from an (n, 8) :meth:`table`."""
        table = np.asarray(table, dtype=float)
        if table.ndim != 2 or table.shape[1] != len(cls.FIELDS):
            raise ValueError(f"table must be (n, {len(cls.FIELDS)}) coefficients, got shape {table.shape}")
        stacked = object.__new__(cls)
        for j, name in enumerate(cls.FIELDS):
            object.__setattr__(stacked, name, table[:, j : j + 1].copy())
        return stacked

    def table(self, n: int) -> np.ndarray:
        """(n, 8) the coefficients of each of n machines, columns in ``FIELDS`` order (a
        single set is repeated; a :meth:`per_machine` set gives its rows)."""
        out = np.empty((n, len(self.FIELDS)))
        for j, name in enumerate(self.FIELDS):
            out[:, j] = np.asarray(getattr(self, name), dtype=float).reshape(-1)
        return out

    @staticmethod
    def per_machine(coefficients: "list[EdgeCoefficients]") -> "EdgeCoefficients":
        """One coefficient set per machine, stacked as (N, 1) arrays in the same fields, so
        that ``mechanistic_forces`` evaluates N machines with different materials at once."""
        stacked = object.__new__(EdgeCoefficients)
        for name in ("K_tc", "K_rc", "K_ac", "K_te", "K_re", "K_ae", "flank_stress", "flank_friction"):
            object.__setattr__(stacked, name, np.array([getattr(c, name) for c in coefficients])[:, None])
        return stacked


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


# --------------------------------------------------------------------------- normal force, beta

def normal_force(tangential_force, friction_angle, rake_angle) -> np.ndarray:
    """F_n = F_t tan(beta_f - gamma) (eq. 5.36), beta_f the Merchant friction angle [rad]."""
    return np.asarray(tangential_force, dtype=float) * np.tan(np.asarray(friction_angle) - np.asarray(rake_angle))


def resistive_torque(sliding_friction, radius, normal) -> np.ndarray:
    """M_res = f r F_n (eq. 5.38) [N m]."""
    return sliding_friction * radius * np.asarray(normal, dtype=float)


def friction_angle_from_shear_angle(shear_angle, rake_angle) -> np.ndarray:
    """beta_f = pi/2 - 2 phi + gamma (eq. 5.37, from Merchant's eq. 5.23)."""
    return np.pi / 2 - 2 * np.asarray(shear_angle, dtype=float) + np.asarray(rake_angle, dtype=float)


#: Thesis constants: beta_0 = 0.30 (sec. 5.3), force gain 1.1 (eq. 5.45); the wear
#: indicator of eq. 5.44 is cnc_gym.process.wear.thesis_tool_wear.
THESIS_BETA0 = 0.30
THESIS_FORCE_GAIN = 1.1


@dataclass(frozen=True, eq=False)
class ThesisBeta:
    """Output of :func:`thesis_beta` (thesis units: N, mm, rad/s; beta as the thesis has it)."""

    beta: np.ndarray
    tangential_force: np.ndarray
    normal_force: np.ndarray
    tool_wear: np.ndarray
    wear_force: np.ndarray
    resistive_torque: np.ndarray


def thesis_beta(material: Material, chip_area_mm2, spindle_speed, radius_mm, shear_angle, rake_angle, time,
                cutting_speed, beta0: float = THESIS_BETA0, taylor_n: float = THESIS_TAYLOR_EXPONENT) -> ThesisBeta:
    """The thesis's beta(t), eq. 5.40-5.46, faithfully except for the Kronenberg exponent.

    F_t = K_so(beta_f) A^(1-m) (eq. 5.35, exponent fixed as in :func:`kronenberg_specific_force`),
    tool_wear = 1.2 V_t t^n (eq. 5.44), F_t,wear = F_t (1 + 1.1 tool_wear) (eq. 5.45),
    F_n,wear = F_t,wear tan(beta_f - gamma) (eq. 5.45), beta = beta_0 + F_n,wear f r / theta_dot
    (eq. 5.46). beta_f from eq. 5.37 enters K_so in degrees. As in the thesis, forces are in N
    with A in mm^2, r in mm, and beta has no consistent unit (see docs/model.md).
    """
    area = np.asarray(chip_area_mm2, dtype=float)
    omega = np.asarray(spindle_speed, dtype=float)
    if np.any(~np.isfinite(area)) or np.any(area < 0):
        raise ValueError(f"chip_area_mm2 must be non-negative and finite, got {area}")
    if np.any(omega <= 0):
        raise ValueError(f"spindle_speed must be positive, got {omega}")
    beta_f = friction_angle_from_shear_angle(shear_angle, rake_angle)  # eq. 5.37
    ft = kronenberg_kso(material, np.rad2deg(beta_f)) * area ** (1 - material.mc)  # eq. 5.35 (fixed)
    tool_wear = thesis_tool_wear(cutting_speed, time, n=taylor_n)  # eq. 5.44
    ft_wear = ft * (1 + THESIS_FORCE_GAIN * tool_wear)  # eq. 5.45
    fn_wear = normal_force(ft_wear, beta_f, rake_angle)  # eq. 5.45
    m_res = resistive_torque(material.sliding_friction, radius_mm, fn_wear)  # eq. 5.38
    return ThesisBeta(
        beta=beta0 + m_res / omega,  # eq. 5.46
        tangential_force=ft_wear,
        normal_force=fn_wear,
        tool_wear=tool_wear,
        wear_force=ft_wear - ft,
        resistive_torque=m_res,
    )


def physical_beta(load_torque, spindle_speed, bearing_friction) -> np.ndarray:
    """Equivalent spindle friction beta = beta_0 + T_load / theta_dot [N m s/rad].

    The dimensionally consistent reading of eq. 5.40-5.41: beta_0 is the spindle's viscous
    bearing friction [N m s/rad] and Delta beta theta_dot equals the cutting load torque
    T_load = sum R dF_t (which already contains the rubbing of the wear land), so that
    I theta_ddot = C_m - beta theta_dot (eq. 5.39) holds with the true load.
    """
    omega = np.asarray(spindle_speed, dtype=float)
    if np.any(omega <= 0):
        raise ValueError(f"spindle_speed must be positive, got min {omega.min()}")
    b0 = finite_scalar("bearing_friction", bearing_friction, nonnegative=True)
    return b0 + np.asarray(load_torque, dtype=float) / omega
