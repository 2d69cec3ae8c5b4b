"""Print the table of working shifts: one row per ``wl-drake operate`` folder.

    python scripts/shift_table.py runs/shift20_default_lpv runs/shift20_default_nl ...

Each folder's label is its name; the figures are its ``shift.json`` (docs/operation.md). A ``shift.json``
from before the driving cycle was booked (2026-12-24) has it computed from the folder's ``cycles.csv``
(of any version: a file from before issue 29 has no fill or dump, its driving cycle is its cycle).
"""

import csv
import json
import math
import sys
from pathlib import Path

from wl_drake.analysis.shift.rows import driving_cycle_s, shift_table
from wl_drake.store import SUMMARY_NAME
from wl_drake.store.shift_files import CYCLES_NAME


def driving_figures(path: Path) -> dict:
    """``mean_driving_cycle_s`` and ``driving_cycles_per_hour`` of a ``cycles.csv`` read as plain text."""
    with path.open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "completed"]
    times = [driving_cycle_s({k: float(v) for k, v in r.items() if k.endswith("_s") and v}) for r in rows]
    mean = sum(times) / len(times) if times else math.nan
    return {"mean_driving_cycle_s": mean, "driving_cycles_per_hour": 3600.0 / mean if times else math.nan}


def main(folders: list[str]) -> int:
    if not folders:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    shifts = {}
    for folder in folders:
        path = Path(folder) / SUMMARY_NAME
        if not path.exists():
            print(f"shift_table: error: {path} does not exist (not a finished shift)", file=sys.stderr)
            return 2
        summary = json.loads(path.read_text())
        rows = Path(folder) / CYCLES_NAME
        if "driving_cycles_per_hour" not in summary and rows.exists():
            summary.update(driving_figures(rows))
        shifts[Path(folder).name] = summary
    print(shift_table(shifts))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
