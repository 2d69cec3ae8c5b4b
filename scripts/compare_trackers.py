"""Thin entry point: `wl-drake compare` (see `python scripts/compare_trackers.py --help`)."""

import sys

from wl_drake.cli import main

if __name__ == "__main__":
    sys.exit(main(["compare", *sys.argv[1:]]))
