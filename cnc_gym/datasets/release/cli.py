"""C-MAPSS-style dataset releases of simulated tool lives, in Parquet.

The command ``cnc-gym dataset`` (``main``; also ``python -m cnc_gym.datasets.release``). The
first line of this docstring is the command's ``--help`` description.
"""

from __future__ import annotations

from cnc_gym.datasets.release.generation import generate
from cnc_gym.datasets.release.schema import DEFAULT_TEST_FRACTION


def main(argv=None) -> dict:
    """``cnc-gym dataset``: see ``--help``."""
    import argparse

    parser = argparse.ArgumentParser(prog="cnc-gym dataset", description=__doc__.split("\n")[0])
    parser.add_argument("--format", default="parquet", choices=("parquet", "minari"),
                        help="parquet (default: a release directory) or minari (cnc_gym/datasets/minari_export.py)")
    parser.add_argument("--out", default=None, help="output directory (new, empty, or an interrupted run's); parquet")
    parser.add_argument("--track", default="shop", help="realism of the lives: shop (default) or clean")
    parser.add_argument("--scenarios", default="steel-slot", help="comma-separated scenario names")
    parser.add_argument("--tools", type=int, default=100, help="tool lives per scenario")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--test-fraction", type=float, default=DEFAULT_TEST_FRACTION)
    parser.add_argument("--signals", action="store_true", help="also write every pass's sensed samples")
    parser.add_argument("--signal-rate", type=float, default=None, help="Hz; the simulation rate / an integer")
    parser.add_argument("--sample-rate", type=float, default=None, help="simulation rate, Hz (default the scenario's)")
    parser.add_argument("--wear-scale", type=float, default=1.0, help="x every wear rate (shorter lives)")
    parser.add_argument("--backend", default="local", choices=("local", "ray"))
    parser.add_argument("--address", default=None, help="Ray cluster address (e.g. auto, ray://head:10001)")
    parser.add_argument("--workers", type=int, default=None, help="CPUs of a local Ray cluster")
    parser.add_argument("--no-progress", action="store_true")
    from cnc_gym.datasets import minari_export

    args = minari_export.parse_args(parser, argv)  # adds the minari options; refuses the other format's
    if args.format == "minari":
        return minari_export.main_from_args(args)
    manifest = generate(args.out, track=args.track, scenarios=args.scenarios, tools=args.tools, seed=args.seed,
                        test_fraction=args.test_fraction, signals=args.signals, signal_rate=args.signal_rate,
                        sample_rate=args.sample_rate, wear_scale=args.wear_scale, backend=args.backend,
                        address=args.address, workers=args.workers, progress=not args.no_progress)
    print(f"{args.out}: {manifest['rows']} rows; {len(manifest['files'])} files "
          f"({manifest.get('generation', {}).get('simulated', 0)} lives simulated, "
          f"{manifest.get('generation', {}).get('reused', 0)} reused)")
    return manifest


if __name__ == "__main__":
    main()
