"""The release format: its files (``MANIFEST``, ``TRAIN_PASSES``, ...), columns with their units and
descriptions, the fixed Parquet settings, ``DatasetError`` and the optional pyarrow import.
"""

from __future__ import annotations

FORMAT = "cnc-gym-dataset"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
PARTIAL = ".partial"
REQUEST = "request.json"
TRAIN_PASSES = "train/passes.parquet"
TEST_PASSES = "test/passes.parquet"
TEST_LABELS = "test_labels.parquet"
SIGNALS_DIR = "signals"
#: A tool life longer than this many passes is an error (every shipped scenario wears out in
#: a few hundred); the scenarios' own pass budgets do not cut a release's lives.
MAX_LIFE_PASSES = 20_000
DEFAULT_TEST_FRACTION = 0.5
#: Parquet writer settings: fixed, so the same tables give the same bytes.
PARQUET_OPTIONS = {"compression": "zstd", "compression_level": 3, "row_group_size": 1 << 20,
                   "write_statistics": True, "use_dictionary": True}
DATA_INSTALL_HINT = 'pip install "cnc-gym[data]"  (or: pip install pyarrow)'

#: Columns before the features, and their units.
KEY_COLUMNS = {"tool_id": "-", "scenario": "-", "pass": "-"}
CONDITION_COLUMNS = {"job": "-", "tool": "-", "material": "-", "feed_per_tooth": "m"}
TRUTH_COLUMNS = {"vb": "m", "soh": "-", "rul_passes": "passes", "rul_seconds": "s"}
SIGNAL_COLUMNS = {"pass": "-", "t": "s"}
DESCRIPTIONS = {
    "tool_id": "tool (1-based, unique in the release); a life's rows share it",
    "scenario": "cnc-gym scenario of the tool's life",
    "pass": "part number in the tool's life (1 = its first part)",
    "job": "the job of this part (the scenario's name, or scenario:job for a job mix)",
    "tool": "catalogue id of the end mill (cnc_gym.process.materials)",
    "material": "workpiece material (cnc_gym.process.materials)",
    "feed_per_tooth": "programmed feed per tooth",
    "vb": "flank wear of the most worn flute after the pass (truth)",
    "soh": "1 - vb / VB_lim (truth)",
    "rul_passes": "passes left until the pass that reaches VB_lim (truth; 0 on a life's last pass)",
    "rul_seconds": "engaged cutting time left until the pass that reaches VB_lim (truth)",
}


class DatasetError(ValueError):
    """A directory that is not a valid cnc-gym release (the message names the file)."""


def _pyarrow():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ImportError(f"cnc-gym datasets need pyarrow, which is not installed: {DATA_INSTALL_HINT}") from None
    return pa, pq


def _tool_name(tool_id: int) -> str:
    return f"tool_{tool_id:05d}.parquet"
