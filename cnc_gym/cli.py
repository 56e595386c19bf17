"""The ``cnc-gym`` command.

    cnc-gym benchmark [options]   the SOH-method benchmark (benchmarks/soh.py; --help)
    cnc-gym dataset [options]     a Parquet release of simulated tool lives (cnc_gym/datasets/release.py; --help)
    cnc-gym demo [options]        the main demo (cnc_gym/demo.py)
    cnc-gym plot PART.nc [...]    a G-code part's toolpath and the machined stock (cnc_gym/figures.py; --help)
"""

from __future__ import annotations

import sys

COMMANDS = ("benchmark", "dataset", "demo", "plot")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    command, rest = argv[0], argv[1:]
    if command == "benchmark":
        from cnc_gym.benchmarks.soh import main as benchmark

        benchmark(rest)
        return 0
    if command == "dataset":
        from cnc_gym.datasets.release import main as dataset

        dataset(rest)
        return 0
    if command == "plot":
        from cnc_gym.figures import plot_main

        plot_main(rest)
        return 0
    if command == "demo":
        from cnc_gym.demo import main as demo

        demo(rest)
        return 0
    print(f"cnc-gym: unknown command {command!r}; choose one of {list(COMMANDS)}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
