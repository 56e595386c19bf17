"""Work materials and cutting tools as data, each number with its source.

Materials carry what every force model needs:

* Kienzle specific cutting force k_c1.1 (at h = b = 1 mm) and exponent m_c -- ISCAR,
  "ISO materials and grades -- material groups" (VDI 3323 / ISO 513 groups), table of
  K_c1 and m_c, reproduced in ISCAR's turning catalogue 2017 p. 558 and boring catalogue
  2022 p. 111 ("ISCAR table" below);
* tensile strength R_m or Brinell hardness HB for the thesis's Kronenberg formula
  (eq. 5.27 for steel, eq. 5.28 for cast iron, Table 5.1 for non-ferrous);
* mechanistic linear-edge coefficients for milling (K_tc, K_rc, K_ac [Pa]; K_te, K_re,
  K_ae [N/m]), obtained from Kienzle by a least-squares linearisation over the working
  chip-thickness range (see :func:`linearise_kienzle`) with radial/axial ratios from a
  published carbide end-milling set (CJME 2021 Table 5, ref. [190], Al7075-T6:
  K_rc/K_tc = 168.8/767.01, K_ac/K_tc = 222/767.01, K_re/K_te = 26.6/27.7,
  K_ae/K_te = 0.7/27.7) -- except where noted;
* the flank wear-land contact stress sigma_VB and friction mu_VB that make a worn tool
  rub (Smithey, Kapoor, DeVor, "A new mechanistic model for predicting worn tool cutting
  forces", Machining Science and Technology 5 (2001) 23-42: the flank normal stress is of
  the order of the work material's flow stress) -- values here are that order-of-magnitude
  assumption, flagged in ``docs/model.md``;
* the sliding friction coefficient f of the thesis's eq. 5.31-5.38 (mild steel on mild
  steel, dry, kinetic: 0.57, The Engineer's Handbook / Engineering Toolbox friction table).

Unknown names raise ``KeyError`` listing the known ones; non-physical values raise
``ValueError``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from cnc_gym._util.validation import bounded_size, finite_scalar, lookup, real_array, text
from cnc_gym.process.contact import EndMill

MPA = 1e6  # Pa per N/mm^2
MM = 1e-3

#: Chip-thickness range [m] over which Kienzle is linearised into K_c h + K_e: the feeds per
#: tooth of ordinary finishing to roughing end milling (0.02-0.2 mm).
KIENZLE_FIT_RANGE = (0.02 * MM, 0.2 * MM)
#: Most chip thicknesses :func:`linearise_kienzle` samples (a least-squares fit of two numbers).
MAX_FIT_SAMPLES = 10**6

#: Radial / axial ratios of a carbide end-milling coefficient set (CJME 2021, Table 5, [190]).
RADIAL_RATIO_CUT = 168.8 / 767.01
AXIAL_RATIO_CUT = 222.0 / 767.01
RADIAL_RATIO_EDGE = 26.6 / 27.7
AXIAL_RATIO_EDGE = 0.7 / 27.7
#: Edge (ploughing) force of a sharp tool as a share of the linearised Kienzle intercept
#: is folded into K_te directly; see linearise_kienzle.

FAMILIES = ("steel", "cast_iron", "aluminium", "brass", "bronze")


def linearise_kienzle(kc11: float, mc: float, h_range=KIENZLE_FIT_RANGE, samples: int = 64) -> tuple[float, float]:
    """Relative least-squares K_tc [Pa], K_te [N/m] with K_tc h + K_te ~ k_c1.1 h^(1-m_c) over ``h_range``.

    Kienzle: F_c / b = k_c1.1 (h / 1 mm)^(-m_c) h (h in m, k_c1.1 in Pa).
    """
    kc11 = finite_scalar("kc11", kc11, positive=True)
    mc = finite_scalar("mc", mc)
    if not 0.0 < mc < 1.0:
        raise ValueError(f"mc must lie in (0, 1), got {mc}")
    bounds = real_array("h_range", h_range, finite=True)
    if bounds.shape != (2,) or not 0.0 < bounds[0] < bounds[1]:
        raise ValueError(f"h_range must be (h_min, h_max) with 0 < h_min < h_max [m], got {bounds.tolist()}")
    samples = bounded_size("samples", samples, MAX_FIT_SAMPLES)
    if samples < 2:
        raise ValueError(f"samples must be at least 2 for a two-coefficient fit, got {samples}")
    h = np.linspace(bounds[0], bounds[1], samples)
    force_per_width = kc11 * (h / MM) ** (-mc) * h
    # relative least squares: every chip thickness of the range counts alike
    design = np.column_stack([h, np.ones_like(h)]) / force_per_width[:, None]
    (k_c, k_e), *_ = np.linalg.lstsq(design, np.ones_like(h), rcond=None)
    return float(k_c), float(k_e)


@dataclass(frozen=True)
class Material:
    """A work material.

    Parameters
    ----------
    name, family : identifiers; family in FAMILIES.
    kc11 : Kienzle k_c1.1 [Pa]; mc : Kienzle exponent m_c, in (0, 1).
    tensile_strength : R_m [Pa] (steels; None otherwise).
    brinell_hardness : HB (cast iron, non-ferrous; optional for steel).
    shear_strength : shear flow stress of the primary shear zone [Pa] (Merchant).
    flank_stress : sigma_VB, normal stress on the flank wear land [Pa].
    flank_friction : mu_VB, friction on the wear land [-].
    sliding_friction : the thesis's f (eq. 5.31) [-].
    radial_ratio_cut, axial_ratio_cut, radial_ratio_edge, axial_ratio_edge : K_rc/K_tc etc.
    source : where the numbers come from.
    """

    name: str
    family: str
    kc11: float
    mc: float
    shear_strength: float
    flank_stress: float
    flank_friction: float
    sliding_friction: float
    tensile_strength: float | None = None
    brinell_hardness: float | None = None
    radial_ratio_cut: float = RADIAL_RATIO_CUT
    axial_ratio_cut: float = AXIAL_RATIO_CUT
    radial_ratio_edge: float = RADIAL_RATIO_EDGE
    axial_ratio_edge: float = AXIAL_RATIO_EDGE
    source: str = ""

    def __post_init__(self) -> None:
        text("name", self.name)
        text("source", self.source)
        if not isinstance(self.family, str) or self.family not in FAMILIES:
            raise ValueError(f"family must be one of {FAMILIES}, got {self.family!r}")
        for name in ("kc11", "shear_strength", "flank_stress", "radial_ratio_cut", "axial_ratio_cut",
                     "radial_ratio_edge", "axial_ratio_edge"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), positive=True))
        for name in ("flank_friction", "sliding_friction"):
            object.__setattr__(self, name, finite_scalar(name, getattr(self, name), nonnegative=True))
        mc = finite_scalar("mc", self.mc)
        if not 0.0 < mc < 1.0:
            raise ValueError(f"mc must lie in (0, 1), got {mc}")
        object.__setattr__(self, "mc", mc)
        for name in ("tensile_strength", "brinell_hardness"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, finite_scalar(name, value, positive=True))
        if self.family == "steel" and self.tensile_strength is None:
            raise ValueError(f"tensile_strength is required for steel {self.name!r}")
        if self.family != "steel" and self.brinell_hardness is None:
            raise ValueError(f"brinell_hardness is required for {self.family} {self.name!r}")

    @property
    def cutting_coefficients(self) -> tuple[float, float, float, float, float, float]:
        """(K_tc, K_rc, K_ac [Pa], K_te, K_re, K_ae [N/m]) of a sharp tool."""
        k_tc, k_te = linearise_kienzle(self.kc11, self.mc)
        return (
            k_tc, self.radial_ratio_cut * k_tc, self.axial_ratio_cut * k_tc,
            k_te, self.radial_ratio_edge * k_te, self.axial_ratio_edge * k_te,
        )


# ---------------------------------------------------------------------------- steels and cast iron

#: ISCAR table, non-alloy steels: (R_m [N/mm^2], K_c1 [N/mm^2], m_c) for VDI 3323 groups 1-3.
_STEEL_KIENZLE = np.array([[420.0, 1350.0, 0.21], [650.0, 1500.0, 0.22], [850.0, 1675.0, 0.24]])
#: ISCAR table, grey cast iron groups 15-16: (HB, K_c1 [N/mm^2], m_c).
_CAST_IRON_KIENZLE = np.array([[180.0, 1150.0, 0.20], [260.0, 1350.0, 0.28]])
#: Shear flow stress of steel as a share of R_m: Groover's Example 21.1 data (S = 247 MPa
#: for a low-carbon steel) and the von Mises ratio 1/sqrt(3) bracket 0.45-0.6; 0.55 is used.
STEEL_SHEAR_PER_RM = 0.55
#: Flank wear-land stress as a share of R_m (Smithey et al. 2001: order of the flow stress).
STEEL_FLANK_PER_RM = 1.0
#: Carbide on steel, wear-land friction (order of the rake-face friction in Groover's
#: Example 21.2 data, mu ~ 1 for the apparent, 0.5 for sliding on a worn flank; assumption).
FLANK_FRICTION = 0.5
MILD_STEEL_SLIDING_FRICTION = 0.57


#: Grey cast iron, per HB unit (assumptions of the order of the material's strength: an
#: EN-GJL-250 iron of ~200 HB has R_m ~ 250 MPa and a compressive strength ~ 3-4 x that):
#: shear flow stress 1.5 HB MPa, wear-land stress 2 HB MPa; dry sliding friction on cast
#: iron 0.4 (Engineer's Handbook table: cast iron on cast iron, kinetic 0.15 lubricated -
#: 1.1 dry static; 0.4 is a mid value, assumption).
CAST_IRON_SHEAR_PER_HB = 1.5 * MPA
CAST_IRON_FLANK_PER_HB = 2.0 * MPA
CAST_IRON_SLIDING_FRICTION = 0.4


def _interpolate_kienzle(table: np.ndarray, name: str, value: float, unit: str, lo_factor: float, hi_factor: float):
    """(k_c1.1 [Pa], m_c) interpolated in the first column of ``table``, within its range."""
    lo, hi = lo_factor * table[0, 0], hi_factor * table[-1, 0]
    if not lo <= value <= hi:
        raise ValueError(f"{name}={value} {unit} is outside the tabulated {lo:.0f}-{hi:.0f} {unit}")
    return np.interp(value, table[:, 0], table[:, 1]) * MPA, float(np.interp(value, table[:, 0], table[:, 2]))


def steel(tensile_strength: float, name: str | None = None) -> Material:
    """Non-alloy steel of tensile strength R_m [Pa], Kienzle data interpolated in R_m."""
    r_m = finite_scalar("tensile_strength", tensile_strength, positive=True)
    text("name", name, optional=True)
    kc11, mc = _interpolate_kienzle(_STEEL_KIENZLE, "tensile_strength", r_m / MPA, "MPa", 1.0, 1.25)
    return Material(
        name=name or f"steel Rm{r_m / MPA:.0f}", family="steel", kc11=kc11, mc=mc, tensile_strength=r_m,
        shear_strength=STEEL_SHEAR_PER_RM * r_m, flank_stress=STEEL_FLANK_PER_RM * r_m,
        flank_friction=FLANK_FRICTION, sliding_friction=MILD_STEEL_SLIDING_FRICTION,
        source="Kienzle: ISCAR table (VDI 3323 groups 1-3), interpolated in R_m",
    )


def cast_iron(brinell_hardness: float, name: str | None = None) -> Material:
    """Grey cast iron of Brinell hardness HB, Kienzle data interpolated in HB."""
    hb = finite_scalar("brinell_hardness", brinell_hardness, positive=True)
    text("name", name, optional=True)
    kc11, mc = _interpolate_kienzle(_CAST_IRON_KIENZLE, "brinell_hardness", hb, "HB", 0.8, 1.2)
    return Material(
        name=name or f"grey cast iron HB{hb:.0f}", family="cast_iron", kc11=kc11, mc=mc, brinell_hardness=hb,
        shear_strength=CAST_IRON_SHEAR_PER_HB * hb, flank_stress=CAST_IRON_FLANK_PER_HB * hb,
        flank_friction=FLANK_FRICTION, sliding_friction=CAST_IRON_SLIDING_FRICTION,
        source="Kienzle: ISCAR table (VDI 3323 groups 15-16), interpolated in HB",
    )


# ---------------------------------------------------------------------------- the catalogue

def _non_ferrous(name, family, kc1_mpa, mc, hb, shear_mpa, flank_mpa, friction, source, **ratios) -> Material:
    return Material(
        name=name, family=family, kc11=kc1_mpa * MPA, mc=mc, brinell_hardness=hb,
        shear_strength=shear_mpa * MPA, flank_stress=flank_mpa * MPA, flank_friction=FLANK_FRICTION,
        sliding_friction=friction, source=source, **ratios,
    )


MATERIALS: dict[str, Material] = {
    "C45": steel(650 * MPA, "C45"),  # ISCAR group 2 (non-alloy, >= 0.25 % C), R_m 650
    "S235": steel(420 * MPA, "S235"),  # ISCAR group 1, R_m 420
    "C45-QT": steel(850 * MPA, "C45-QT"),  # ISCAR group 3, R_m 850
    "42CrMo4": Material(
        name="42CrMo4", family="steel", kc11=1675 * MPA, mc=0.24, tensile_strength=930 * MPA,
        shear_strength=STEEL_SHEAR_PER_RM * 930 * MPA, flank_stress=930 * MPA, flank_friction=FLANK_FRICTION,
        sliding_friction=0.42,  # hard steel on hard steel, kinetic (Engineer's Handbook table)
        source="Kienzle: ISCAR table group 7 (low-alloy, quenched and tempered, R_m 930)",
    ),
    "GG25": cast_iron(200, "GG25"),  # EN-GJL-250, ~200 HB
    "AlMg": _non_ferrous("AlMg", "aluminium", 700.0, 0.25, 67.5, 150.0, 150.0, 0.47,
                         "Kienzle: ISCAR group 21; HB: thesis Table 5.1 (65-70); friction Al on steel 0.47"),
    "Al6061": _non_ferrous("Al6061", "aluminium", 800.0, 0.25, 95.0, 200.0, 200.0, 0.47,
                           "Kienzle: ISCAR group 22 (hardenable wrought Al, HB 100)"),
    "brass": _non_ferrous("brass", "brass", 700.0, 0.27, 100.0, 250.0, 250.0, 0.36,
                          "Kienzle: ISCAR group 27; HB: thesis Table 5.1 (80-120); friction copper alloy on steel 0.36"),
    "bronze": _non_ferrous("bronze", "bronze", 700.0, 0.27, 65.0, 250.0, 250.0, 0.36,
                           "Kienzle: ISCAR copper-alloy groups 26-28 (no CuSn entry: assumption); HB: thesis Table 5.1 (60-70)"),
}
# The NASA milling data set's work materials (Agogino & Goebel 2007): cast iron and
# "steel J45" (JIS S45C, equivalent to C45).
MATERIALS["nasa-cast-iron"] = replace(MATERIALS["GG25"], name="nasa-cast-iron")
MATERIALS["nasa-steel"] = replace(MATERIALS["C45"], name="nasa-steel")


def get_material(name: str) -> Material:
    """Material by name; ``KeyError`` listing the known names otherwise."""
    return lookup(MATERIALS, name, "material")


@dataclass(frozen=True)
class Tool:
    """A cutting tool: geometry, edge geometry and wear criterion.

    rake_angle : normal rake angle gamma [rad]; vb_limit : flank-wear end-of-life criterion
    VB [m] (ISO 8688-2 for milling, uniform flank wear 0.3 mm); substrate : tool material.
    """

    name: str
    geometry: EndMill
    rake_angle: float
    vb_limit: float = 0.3 * MM
    substrate: str = "carbide"
    source: str = ""

    def __post_init__(self) -> None:
        text("name", self.name)
        text("substrate", self.substrate)
        text("source", self.source)
        if not isinstance(self.geometry, EndMill):
            raise ValueError(f"geometry must be an EndMill, got {type(self.geometry).__name__}")
        rake = finite_scalar("rake_angle", self.rake_angle)
        if not -np.pi / 4 < rake < np.pi / 4:
            raise ValueError(f"rake_angle must lie in (-45, 45) deg, got {np.rad2deg(rake)} deg")
        object.__setattr__(self, "rake_angle", rake)
        object.__setattr__(self, "vb_limit", finite_scalar("vb_limit", self.vb_limit, positive=True))


TOOLS: dict[str, Tool] = {
    # The thesis's cutter: D = 20 mm (Fraisa catalogue), "considering the tool as a single
    # cutter" (sec. 5.5): one flute; flute length 50 mm so that Tests 1-5 (dh up to 5 cm) fit.
    "thesis-d20": Tool("thesis-d20", EndMill(20 * MM, 1, 50 * MM), rake_angle=np.deg2rad(6.0),
                       substrate="HSS", source="thesis sec. 5.5"),
    # A common solid-carbide 4-flute end mill (DIN 6527 long: D 20, flute length 38 mm, 30 deg helix).
    "carbide-4f-d20": Tool("carbide-4f-d20", EndMill(20 * MM, 4, 38 * MM, np.deg2rad(30.0)), rake_angle=np.deg2rad(8.0),
                           source="DIN 6527 geometry"),
    "carbide-4f-d10": Tool("carbide-4f-d10", EndMill(10 * MM, 4, 22 * MM, np.deg2rad(30.0)), rake_angle=np.deg2rad(8.0),
                           source="DIN 6527 geometry"),
    # A 70 mm face mill with 6 inserts, as in the NASA milling data set (KC710 coated carbide);
    # modelled by its peripheral edges, insert cutting-edge length 6 mm.
    "face-mill-70-6": Tool("face-mill-70-6", EndMill(70 * MM, 6, 6 * MM), rake_angle=np.deg2rad(5.0),
                           source="Agogino & Goebel 2007 (NASA milling data set)"),
}


def get_tool(name: str) -> Tool:
    """Tool by name; ``KeyError`` listing the known names otherwise."""
    return lookup(TOOLS, name, "tool")
