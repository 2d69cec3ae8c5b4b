"""``python -m wl_drake``: the command line (:mod:`wl_drake.cli`)."""

import sys

from wl_drake.cli import main

sys.exit(main())
