"""``python -m cnc_gym`` = the ``cnc-gym`` command (``cnc_gym.cli``)."""

import sys

from cnc_gym.cli import main

sys.exit(main())
