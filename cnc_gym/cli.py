"""The ``cnc-gym`` command.

    cnc-gym benchmark [options]   the SOH-method benchmark (benchmarks/soh.py; --help)
    cnc-gym dataset [options]     a Parquet release of simulated tool lives, or a Minari dataset of maintenance
                                  episodes with --format minari (cnc_gym/datasets/release.py, minari_export.py; --help)
    cnc-gym demo [options]        the main demo (cnc_gym/demo.py)
    cnc-gym plot PART.nc [...]    a G-code part's toolpath and the machined stock (cnc_gym/figures.py; --help)
    cnc-gym score DIR PRED        score predictions on a release's test split (cnc_gym/datasets/score.py; --help)
"""

from __future__ import annotations

import importlib
import sys

#: command -> (module, function) run with the remaining arguments (imported on use: the
#: benchmark pulls in the agents' extras, which the other commands do not need).
COMMANDS = {
    "benchmark": ("cnc_gym.benchmarks.soh", "main"),
    "dataset": ("cnc_gym.datasets.release", "main"),
    "demo": ("cnc_gym.demo", "main"),
    "plot": ("cnc_gym.viz.figures", "plot_main"),
    "score": ("cnc_gym.datasets.score", "main"),
}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    command, rest = argv[0], argv[1:]
    if command not in COMMANDS:
        print(f"cnc-gym: unknown command {command!r}; choose one of {list(COMMANDS)}", file=sys.stderr)
        return 2
    module, function = COMMANDS[command]
    getattr(importlib.import_module(module), function)(rest)
    return 0


if __name__ == "__main__":
    sys.exit(main())
