"""Thin entry point: `wl-drake diagram` (see `python scripts/export_diagrams.py --help`)."""

import sys

from wl_drake.cli import main

if __name__ == "__main__":
    sys.exit(main(["diagram", *sys.argv[1:]]))
