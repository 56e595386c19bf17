"""``python -m cnc_gym.datasets`` = ``cnc-gym dataset`` (see ``--help``)."""

from cnc_gym.datasets.release import main

main()
