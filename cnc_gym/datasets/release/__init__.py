"""C-MAPSS-style dataset releases of simulated tool lives, in Parquet.

``generate(out, track="shop", scenarios=("steel-slot",), tools=100, seed=0)`` (the command
``cnc-gym dataset``) simulates whole tool lives on ``CNCMill-v0`` and writes::

    DIR/manifest.json            format, package versions, realism, scenario parameters,
                                 seeds, row counts, SHA-256 and size of every file below
    DIR/train/passes.parquet     whole lives, one row per pass, with the truth
    DIR/test/passes.parquet      lives cut at a random pass, no truth columns
    DIR/test_labels.parquet      the test truth at each test tool's last pass
    DIR/train/signals/tool_00001.parquet   (signals=True) the sensed samples of every pass,
    DIR/test/signals/tool_00051.parquet     the test tools' up to their cut

A row of ``passes.parquet`` is one part cut by one tool: ``tool_id`` (1-based, unique in the
release), ``scenario``, ``pass`` (1 = the tool's first part), the part's programmed
conditions (``job``, ``tool``, ``material``, ``feed_per_tooth`` and the features'
``spindle_speed``, ``feed``, ``depth``, ``radial_depth``, ``material_id``, ``path_id``),
every feature of ``cnc_gym.machine.features`` under its name (``torque.mean``, ...; float32, as the
env observes it), and the truth: ``vb`` [m] (the most worn flute's flank wear after the pass),
``soh`` = 1 - vb / VB_lim, ``rul_passes`` (passes left until the pass that reaches VB_lim:
0 on the last row) and ``rul_seconds`` (engaged cutting time left until then [s]). Each
field's unit is in the Parquet schema (field metadata ``unit``) and in the manifest. A life
ends at the pass whose wear reaches the tool's VB_lim, as C-MAPSS's run-to-failure units.

The split is per scenario: of its ``tools`` lives the first ``round(tools * (1 -
test_fraction))`` are ``train`` and the others ``test``; a test life is cut at a pass drawn
uniformly in 1 .. T - 1 (T its last pass), and ``test_labels.parquet`` holds ``tool_id``,
``scenario``, ``pass`` (the cut), ``vb``, ``soh``, ``rul_passes``, ``rul_seconds`` there.
A signals file has the columns ``pass``, ``t`` (s since the pass began) and one float32
column per sensed channel (``torque`` N m, ``speed`` rad/s, ``current`` A), block-averaged to
``signal_rate``.

Every tool life is a function of ``(seed, scenario, its index)`` only, so the same arguments
give byte-identical files whichever backend simulates them and in whichever order. Every
file is written atomically; finished lives are kept in ``DIR/.partial`` until the release is
complete, so an interrupted generation, rerun with the same arguments, simulates only the
lives not yet written. ``manifest.json`` is written last: a directory without one is not a
release. ``load(DIR)`` checks the manifest (format version, checksums) and returns the tables.

Modules: ``schema`` (the files, columns and units of a release), ``spec`` (``DatasetSpec``),
``lives`` (one tool life), ``parquet`` (tables and checksums), ``loading`` (``load``, ``Dataset``),
``generation`` (``generate``) and ``cli`` (the command). Before cnc-gym 0.4 this package was the
module ``cnc_gym.datasets.release``.
"""

from cnc_gym.datasets.release.cli import main
from cnc_gym.datasets.release.generation import (
    _prepare,  # noqa: F401
    generate,
)
from cnc_gym.datasets.release.lives import simulate_tool
from cnc_gym.datasets.release.loading import LIBRARIES, Dataset, load
from cnc_gym.datasets.release.parquet import _sha256  # noqa: F401
from cnc_gym.datasets.release.schema import (
    CONDITION_COLUMNS,
    DATA_INSTALL_HINT,
    DEFAULT_TEST_FRACTION,
    DESCRIPTIONS,
    FORMAT,
    FORMAT_VERSION,
    KEY_COLUMNS,
    MANIFEST,
    MAX_LIFE_PASSES,
    PARQUET_OPTIONS,
    PARTIAL,
    REQUEST,
    SIGNAL_COLUMNS,
    SIGNALS_DIR,
    TEST_LABELS,
    TEST_PASSES,
    TRAIN_PASSES,
    TRUTH_COLUMNS,
    DatasetError,
    _pyarrow,  # noqa: F401
)
from cnc_gym.datasets.release.spec import DatasetSpec

__all__ = [
    "FORMAT", "FORMAT_VERSION", "MANIFEST", "PARTIAL", "REQUEST", "TRAIN_PASSES",
    "TEST_PASSES", "TEST_LABELS", "SIGNALS_DIR", "MAX_LIFE_PASSES", "DEFAULT_TEST_FRACTION",
    "PARQUET_OPTIONS", "DATA_INSTALL_HINT", "KEY_COLUMNS", "CONDITION_COLUMNS",
    "TRUTH_COLUMNS", "SIGNAL_COLUMNS", "DESCRIPTIONS", "DatasetError", "DatasetSpec",
    "simulate_tool", "Dataset", "LIBRARIES", "load", "generate", "main",
]
