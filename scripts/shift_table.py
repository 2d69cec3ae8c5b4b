"""Print the table of working shifts: one row per ``wl-drake operate`` folder.

    python scripts/shift_table.py runs/shift20_default_lpv runs/shift20_default_nl ...

Each folder's label is its name; the figures are its ``shift.json`` (docs/operation.md).
"""

import json
import sys
from pathlib import Path

from wl_drake.analysis.shift.rows import shift_table
from wl_drake.store import SUMMARY_NAME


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
        shifts[Path(folder).name] = json.loads(path.read_text())
    print(shift_table(shifts))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
