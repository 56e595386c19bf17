"""Loaders for the measured data in ``../shared/data`` (relative to the project root).

NASA Ames / UC Berkeley milling data set (A. Agogino and K. Goebel, 2007, "Milling Data
Set", NASA Ames Prognostics Data Repository): face milling on a Matsuura MC-510V, a 70 mm
face mill with 6 KC710 coated carbide inserts (Goebel's documentation of the set, sec. 2:
"a 70mm face mill with 6 inserts"), cutting speed 200 m/min, 16 cases = 2 depths x 2 feeds
x 2 materials, each condition run twice. The CSV is in mm, mm/rev and minutes; this module
converts to SI at the edge (VB, DOC in m; feed in m/rev; time in s).

Set ``CNC_GYM_DATA`` to use a data folder elsewhere (the folder that holds ``nasa_milling/``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cnc_gym.process.wear import (
    DEFAULT_SPEED_EXPONENT,
    DEFAULT_VB_LIMIT,
    SHAPE_PRIOR_WEIGHT,
    WearLaw,
    WearSeries,
    first_crossing_time,
    fit_wear_conditions,
)

DATA_ENV_VAR = "CNC_GYM_DATA"
NASA_LABELS_FILE = "milling_labels.csv"
MM = 1e-3
MINUTE = 60.0
#: Cutting speed of every NASA case: 200 m/min (data README; Goebel's documentation).
NASA_CUTTING_SPEED = 200.0 / 60.0  # m/s
#: 70 mm face mill with 6 KC710 inserts (Goebel's documentation of the set).
NASA_CUTTER_DIAMETER = 70.0 * MM
NASA_INSERTS = 6
#: Material codes of the CSV's ``material`` column (data README).
NASA_MATERIALS = {1: "cast_iron", 2: "steel"}
NASA_TRAIN_CASES = tuple(range(1, 9))
NASA_VALIDATION_CASES = tuple(range(9, 17))
#: A series carries wear information only with this many measured VB values (case 6 has 1).
MIN_MEASURED_POINTS = 2
_COLUMNS = ("case", "run", "VB", "time", "DOC", "feed", "material")


def project_root() -> Path:
    """The folder that holds the ``cnc_gym`` package."""
    return Path(__file__).resolve().parents[2]


def nasa_data_dir() -> Path:
    """``$CNC_GYM_DATA/nasa_milling`` if the variable is set, else ``<root>/../shared/data/nasa_milling``."""
    base = os.environ.get(DATA_ENV_VAR)
    root = Path(base) if base else project_root().parent / "shared" / "data"
    return root / "nasa_milling"


@dataclass(frozen=True)
class NasaLabels:
    """The 167 runs of ``milling_labels.csv`` in SI; one entry per run, in file order.

    vb_m is NaN where VB was not measured. time_s is cutting time so far; feed is per
    spindle revolution (divide by ``NASA_INSERTS`` for feed per tooth); material is the
    CSV's code (see ``NASA_MATERIALS``).
    """

    case: np.ndarray
    run: np.ndarray
    vb_m: np.ndarray
    time_s: np.ndarray
    doc_m: np.ndarray
    feed_per_rev_m: np.ndarray
    material: np.ndarray

    def __post_init__(self):
        n = self.case.shape
        for name in ("run", "vb_m", "time_s", "doc_m", "feed_per_rev_m", "material"):
            if getattr(self, name).shape != n:
                raise ValueError(f"{name} must have shape {n}, got {getattr(self, name).shape}")

    @property
    def feed_per_tooth_m(self) -> np.ndarray:
        return self.feed_per_rev_m / NASA_INSERTS

    @property
    def cases(self) -> tuple[int, ...]:
        return tuple(int(c) for c in np.unique(self.case))

    def row(self, case: int) -> int:
        """Index of the first row of ``case`` (where its per-case constants are read)."""
        idx = np.nonzero(self.case == case)[0]
        if idx.size == 0:
            raise ValueError(f"case must be one of {self.cases}, got {case!r}")
        return int(idx[0])

    def condition(self, case: int) -> tuple[float, float, str]:
        """(depth of cut [m], feed per rev [m], material name) of ``case``."""
        k = self.row(case)
        return float(self.doc_m[k]), float(self.feed_per_rev_m[k]), NASA_MATERIALS[int(self.material[k])]

    def twin(self, case: int) -> int:
        """The other case run at the same (DOC, feed, material) -- e.g. twin(9) = 1, twin(10) = 4."""
        mine = self.condition(case)
        others = [c for c in self.cases if c != case and self.condition(c) == mine]
        if len(others) != 1:
            raise ValueError(f"case {case} has {len(others)} twins, expected 1")
        return others[0]

    def measured(self, case: int) -> tuple[np.ndarray, np.ndarray]:
        """(time [s], VB [m]) of the measured points of ``case``."""
        self.row(case)
        sel = (self.case == case) & np.isfinite(self.vb_m)
        return self.time_s[sel], self.vb_m[sel]

    def series(self, case: int) -> WearSeries:
        """The measured VB series of ``case`` as a :class:`WearSeries` (feed per tooth)."""
        t, vb = self.measured(case)
        k = self.row(case)
        return WearSeries(
            t, vb, NASA_CUTTING_SPEED, float(self.feed_per_tooth_m[k]), float(self.doc_m[k]), label=f"case {case}"
        )

    def time_to(self, case: int, vb_target: float = DEFAULT_VB_LIMIT) -> float | None:
        """Measured time [s] to ``vb_target`` (linear interpolation), None if never reached."""
        t, vb = self.measured(case)
        return first_crossing_time(t, vb, vb_target)


def load_nasa_labels(directory: Path | str | None = None) -> NasaLabels:
    """Read ``milling_labels.csv``; ``FileNotFoundError`` naming the path if it is absent."""
    folder = nasa_data_dir() if directory is None else Path(directory)
    path = folder / NASA_LABELS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"NASA milling labels not found: searched {path}; set {DATA_ENV_VAR} to the folder "
                                f"that holds nasa_milling/{NASA_LABELS_FILE} (the data ships with a source checkout's "
                                f"../shared/data, not with the wheel)")
    table = np.genfromtxt(path, delimiter=",", names=True, dtype=float, missing_values="", filling_values=np.nan)
    missing = [c for c in _COLUMNS if c not in table.dtype.names]
    if missing:
        raise ValueError(f"{path} lacks columns {missing}")
    return NasaLabels(
        case=table["case"].astype(int),
        run=table["run"].astype(int),
        vb_m=table["VB"] * MM,
        time_s=table["time"] * MINUTE,
        doc_m=table["DOC"] * MM,
        feed_per_rev_m=table["feed"] * MM,
        material=table["material"].astype(int),
    )


def nasa_wear_series(labels: NasaLabels, cases=NASA_TRAIN_CASES) -> dict[str, list[WearSeries]]:
    """Measured series of ``cases`` grouped by material; cases with < 2 measured VB skipped."""
    groups: dict[str, list[WearSeries]] = {}
    for case in cases:
        s = labels.series(case)
        if s.time.size < MIN_MEASURED_POINTS:
            continue  # case 6: a single VB = 0 reading carries no wear information
        groups.setdefault(labels.condition(case)[2], []).append(s)
    return groups


def calibrate_nasa_wear(
    labels: NasaLabels | None = None,
    cases=NASA_TRAIN_CASES,
    *,
    share_exponents: bool = True,
    speed_exponent: float = DEFAULT_SPEED_EXPONENT,
    fit_break_in_amplitude: bool = True,
    shape_prior_weight: float = SHAPE_PRIOR_WEIGHT,
    shared_shape=(),
) -> dict[str, WearLaw]:
    """Wear laws per material fitted to ``cases`` (default: the training cases 1-8).

    ``fit_break_in_amplitude=False`` fits the 4-parameter shape family (A_b = 0) of the
    first calibration; ``shape_prior_weight`` is the fit's weak shape prior (see
    ``cnc_gym.process.wear.SHAPE_PRIOR_WEIGHT``; 0 = none); ``shared_shape`` names shape parameters
    common to both materials (``cnc_gym.process.wear.fit_wear_conditions``).
    """
    labels = load_nasa_labels() if labels is None else labels
    return fit_wear_conditions(
        nasa_wear_series(labels, cases),
        share_exponents=share_exponents,
        speed_exponent=speed_exponent,
        fit_break_in_amplitude=fit_break_in_amplitude,
        shape_prior_weight=shape_prior_weight,
        shared_shape=shared_shape,
    )


def predicted_time_to(law: WearLaw, labels: NasaLabels, case: int, vb_target: float = DEFAULT_VB_LIMIT) -> float:
    """Time [s] ``law`` predicts for a fresh tool of ``case`` to reach ``vb_target``."""
    k = labels.row(case)
    return float(law.time_to(vb_target, NASA_CUTTING_SPEED, labels.feed_per_tooth_m[k], labels.doc_m[k]))
