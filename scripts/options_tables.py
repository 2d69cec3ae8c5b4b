"""Rewrite the options tables of docs/user_guide.md from the command line's parser.

    python scripts/options_tables.py           # rewrite the tables between <!-- options: CMD --> markers
    python scripts/options_tables.py --check   # exit 1 when a committed table differs from the parser's

The tables are :func:`wl_drake.cli.reference.options_table` of each command (every option with its
``--help`` text); ``tests/cli/test_options_tables.py`` fails when they are stale.
"""

import argparse
import sys
from pathlib import Path

from wl_drake.cli.reference import render

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "user_guide.md"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="only check; exit 1 when a table is stale")
    args = parser.parse_args(argv)
    text = GUIDE.read_text(encoding="utf-8")
    new = render(text)
    if args.check:
        if new != text:
            print(f"{GUIDE}: options tables differ from the parser's; run python scripts/options_tables.py")
            return 1
        return 0
    GUIDE.write_text(new, encoding="utf-8")
    print(f"wrote {GUIDE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
