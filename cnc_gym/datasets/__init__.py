"""Data sets: the measured NASA milling labels (``nasa``) and cnc-gym's own Parquet releases
of simulated tool lives (``release``: ``generate``, ``load``; the command ``cnc-gym dataset``).

``cnc_gym.datasets.load(DIR)`` reads a release; the NASA loaders keep their names
(``load_nasa_labels``, ``nasa_wear_series``, ``calibrate_nasa_wear``, ...).
"""

from cnc_gym.datasets.nasa import (
    DATA_ENV_VAR,
    MIN_MEASURED_POINTS,
    NASA_CUTTER_DIAMETER,
    NASA_CUTTING_SPEED,
    NASA_INSERTS,
    NASA_LABELS_FILE,
    NASA_MATERIALS,
    NASA_TRAIN_CASES,
    NASA_VALIDATION_CASES,
    NasaLabels,
    calibrate_nasa_wear,
    load_nasa_labels,
    nasa_data_dir,
    nasa_wear_series,
    predicted_time_to,
    project_root,
)
from cnc_gym.datasets.release import Dataset, DatasetError, DatasetSpec, generate, load

__all__ = [
    "DATA_ENV_VAR", "MIN_MEASURED_POINTS", "NASA_CUTTER_DIAMETER", "NASA_CUTTING_SPEED", "NASA_INSERTS",
    "NASA_LABELS_FILE", "NASA_MATERIALS", "NASA_TRAIN_CASES", "NASA_VALIDATION_CASES", "NasaLabels",
    "calibrate_nasa_wear", "load_nasa_labels", "nasa_data_dir", "nasa_wear_series", "predicted_time_to",
    "project_root", "Dataset", "DatasetError", "DatasetSpec", "generate", "load",
]
