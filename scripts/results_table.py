"""Markdown table of `comparison.json` files (for docs/results.md): one row per run directory."""

import argparse
import json
import sys
from pathlib import Path

LABELS = {"nl": "NL-MPC", "lpv": "LPV-MPC", "lti": "LTI-MPC"}


def cell(m: dict) -> str:
    s = f"{m['mean_abs_tracking_error_m']:.3f}"
    if "std_abs_tracking_error_m" in m:
        s += f" ± {m['std_abs_tracking_error_m']:.3f}"
    return s


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("dirs", nargs="+", help="compare output directories")
    args = parser.parse_args(argv)
    missing = [str(Path(d) / "comparison.json") for d in args.dirs if not (Path(d) / "comparison.json").is_file()]
    if missing:  # before the table: a wrong folder is named, not a traceback after the header
        print(f"results_table: error: {missing[0]} does not exist (not a `wl-drake compare` folder)", file=sys.stderr)
        return 2
    print(
        "| plant | site | formulation | offset | seeds | NL-MPC | LPV-MPC | LTI-MPC | ordering NL <= LPV < LTI | failures (NL/LPV/LTI) | collisions |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for d in args.dirs:
        doc = json.loads((Path(d) / "comparison.json").read_text())
        r = doc["results"]
        e = {c: r[c]["mean_abs_tracking_error_m"] for c in r}
        order = "yes" if e["nl"] <= e["lpv"] < e["lti"] else ("LPV < LTI only" if e["lpv"] < e["lti"] else "no")
        fails = "/".join(str(r[c]["solver_failures"]) for c in ("nl", "lpv", "lti"))
        coll = "/".join(str(r[c]["collisions"]) for c in ("nl", "lpv", "lti"))
        print(
            f"| {doc['plant']} | {doc['scenario']} | {doc['formulation']} | {doc['lateral_offset_m']:+g} m | {doc['seeds']} | "
            f"{cell(r['nl'])} | {cell(r['lpv'])} | {cell(r['lti'])} | {order} | {fails} | {coll} |"
        )
    print("| paper (AGX Dynamics) | | | +0.5 m | | 0.103 | 0.120 | 0.246 | yes | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
