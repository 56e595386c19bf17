"""The calibrated wear presets: KC710 carbide in cast iron and in steel, fitted on the NASA
milling data (``nasa_cast_iron_wear``, ``nasa_steel_wear``, ``WEAR_PRESETS``).
"""

from __future__ import annotations

from cnc_gym.process.wear.law import _SHAPE_NAMES, WearLaw
from cnc_gym.process.wear.taylor import DEFAULT_SPEED_EXPONENT, TaylorLaw

#: NASA milling data (cases 1-8), KC710 coated carbide, 200 m/min, feed/depth exponents
#: shared by both materials (chosen by cross-validation), 5-parameter shape with the weak
#: shape prior (SHAPE_PRIOR_WEIGHT). Produced by ``python -m cnc_gym.benchmarks.wear_calibration``
#: (see docs/model.md, section 5); the literals keep the package usable without the data
#: folder. SI: times in s, lengths in m. The reference conditions are the geometric means of
#: the training conditions (feed per tooth = feed per rev / 6 inserts). No parameter is on a
#: bound of the fit; tests/test_wear.py checks that and checks the literals against a fresh
#: calibration. (First release, 4-parameter family, no prior: cast iron g_b = 20 and steel
#: s_b = VB_lim, m = 4 sat on their bounds; kept in benchmarks/wear_calibration.py.)
_NASA_PRESETS: dict[str, dict] = {
    "cast_iron": {
        "vb_limit": 0.3e-3,
        "break_in_gain": 47.0914,  # fresh-edge rate 48x steady up to A_b, then decays over s_b
        "break_in_scale": 1.24836e-05,
        "break_in_amplitude": 2.91744e-05,  # break-in ~ A_b + s_b ln(1 + g_b) = 0.077 mm
        "accel_gain": 0.339396,
        "accel_exponent": 1.87823,
        "taylor": {
            "life_ref_s": 2234.31,
            "speed_ref": 200.0 / 60.0,
            "feed_ref": 5.89256e-05,
            "depth_ref": 1.06066e-03,
            "n": DEFAULT_SPEED_EXPONENT,
            "feed_exponent": 0.0825966,
            "depth_exponent": 0.162731,
        },
    },
    "steel": {
        "vb_limit": 0.3e-3,
        "break_in_gain": 51.4697,  # with s_b ~ A_b ~ 0.2 mm: a nearly linear first ~0.3 mm
        "break_in_scale": 1.75587e-04,
        "break_in_amplitude": 1.84988e-04,
        "accel_gain": 9.62732,
        "accel_exponent": 2.33275,
        "taylor": {
            "life_ref_s": 504.202,
            "speed_ref": 200.0 / 60.0,
            "feed_ref": 6.61417e-05,
            "depth_ref": 9.44941e-04,
            "n": DEFAULT_SPEED_EXPONENT,
            "feed_exponent": 0.0825966,
            "depth_exponent": 0.162731,
        },
    },
}


def _preset(name: str) -> WearLaw:
    p = _NASA_PRESETS[name]
    t = dict(p["taylor"])
    taylor = TaylorLaw(life_ref=t.pop("life_ref_s"), **t)
    return WearLaw(taylor, p["vb_limit"], **{k: p[k] for k in _SHAPE_NAMES})


def nasa_cast_iron_wear() -> WearLaw:
    """Wear law of KC710 carbide in cast iron, calibrated on NASA milling cases 1-4."""
    return _preset("cast_iron")


def nasa_steel_wear() -> WearLaw:
    """Wear law of KC710 carbide in steel J45, calibrated on NASA milling cases 5-8."""
    return _preset("steel")


#: The calibrated presets by work-material name.
WEAR_PRESETS: dict[str, WearLaw] = {"cast_iron": nasa_cast_iron_wear(), "steel": nasa_steel_wear()}
