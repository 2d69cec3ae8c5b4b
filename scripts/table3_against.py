"""Table 3 of this tree against another commit's, on one plan and one machine: the refactoring guard
of issue 24 in full (both plants, the default settings and the paper's setting).

Runs ``wl-drake compare --plan P`` with this tree's code and with REV's (a ``git worktree`` of REV put
first on PYTHONPATH, in the same venv), then prints, per comparison, how many metrics it compared and
the largest difference (wall-time figures left out: they are measurements, not results)::

    python scripts/table3_against.py --against cf34236
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = {
    "default": [],
    "paper": ["--weights", "paper", "--prediction-model", "lag", "--estimator", "none", "--supervisor", "off"],
}
TIMING = ("time", "wall", "_ms", "solve_s", "step_s")


def flat(d, prefix=""):
    if isinstance(d, dict):
        return {k2: v2 for k, v in d.items() for k2, v2 in flat(v, f"{prefix}.{k}" if prefix else k).items()}
    if isinstance(d, list):
        return {k2: v2 for i, v in enumerate(d) for k2, v2 in flat(v, f"{prefix}[{i}]").items()}
    return {prefix: d}


def compare(src: Path, plan: Path, plant: str, setting: str, out: Path) -> dict:
    env = {**os.environ, "PYTHONPATH": str(src)}
    argv = [sys.executable, "-m", "wl_drake", "compare", "--plant", plant, "--plan", str(plan), "--quiet"]
    subprocess.run([*argv, *SETTINGS[setting], "--out", str(out)], env=env, check=True, cwd=src)
    return flat(json.loads((out / "comparison.json").read_text())["results"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", required=True, help="the commit to compare with")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        other = tmp / "other"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(other), args.against], check=True)
        try:
            subprocess.run(
                [sys.executable, "-m", "wl_drake", "plan", "--out", str(tmp / "plan"), "--quiet"], check=True
            )
            plan = tmp / "plan" / "plan.json"
            for plant in ("kinematic", "highfidelity"):
                for setting in SETTINGS:
                    ours = compare(ROOT, plan, plant, setting, tmp / f"ours-{plant}-{setting}")
                    theirs = compare(other, plan, plant, setting, tmp / f"theirs-{plant}-{setting}")
                    keys = [
                        k
                        for k, v in ours.items()
                        if isinstance(v, (int, float)) and not isinstance(v, bool) and not any(t in k for t in TIMING)
                    ]
                    diffs = [
                        abs(ours[k] - theirs[k]) for k in keys if math.isfinite(ours[k]) and math.isfinite(theirs[k])
                    ]
                    print(f"{plant:12s} {setting:7s} {len(keys)} metrics, largest difference {max(diffs):.3g}")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(other)], check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
