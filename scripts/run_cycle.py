"""Thin entry point: `wl-drake run` (see `python scripts/run_cycle.py --help`)."""

import sys

from wl_drake.cli import main

if __name__ == "__main__":
    sys.exit(main(["run", *sys.argv[1:]]))
