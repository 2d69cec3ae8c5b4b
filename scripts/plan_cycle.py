"""Thin entry point: `wl-drake plan` (see `python scripts/plan_cycle.py --help`)."""

import sys

from wl_drake.cli import main

if __name__ == "__main__":
    sys.exit(main(["plan", *sys.argv[1:]]))
