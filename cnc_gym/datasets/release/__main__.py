"""``python -m cnc_gym.datasets.release`` = ``cnc-gym dataset`` (see ``--help``)."""

from cnc_gym.datasets.release.cli import main

main()
