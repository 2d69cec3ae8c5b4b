"""CPU time of ``wl-drake validate`` (nearly all of it imports), here and at another revision.

    python scripts/bench_imports.py                      # this tree
    python scripts/bench_imports.py --against main~3     # and a git worktree of that revision, and the ratio

Each run is a fresh ``python -m wl_drake validate`` on the default site; its CPU time (user + system)
is read from ``resource.getrusage(RUSAGE_CHILDREN)``, so the figure does not depend on the wall
clock of a busy machine. The trees' runs alternate and the median of ``--runs`` is printed. The
other revision runs from a temporary ``git worktree`` put first on ``PYTHONPATH`` (the same
interpreter and installed packages), removed at the end. docs/performance.md has the measurement.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COMMAND = ["-m", "wl_drake", "validate"]
WHERE = "import wl_drake, sys; print(wl_drake.__file__, file=sys.stderr)"


def _cpu_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(tree: Path) -> float:
    """CPU seconds of one ``wl-drake validate`` run from ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree), MPLBACKEND="Agg")
    before = _cpu_children()
    subprocess.run([sys.executable, *COMMAND], cwd=tree, env=env, check=True, stdout=subprocess.DEVNULL)
    return _cpu_children() - before


def package_file(tree: Path) -> str:
    """The ``wl_drake/__init__.py`` a run from ``tree`` imports (to check that it is ``tree``'s)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    r = subprocess.run([sys.executable, "-c", WHERE], cwd=tree, env=env, check=True, capture_output=True, text=True)
    return r.stderr.strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=7, help="runs per tree; the median is printed (default: 7)")
    parser.add_argument(
        "--against", metavar="REV", default=None, help="also time a git worktree of this revision, and print the ratio"
    )
    args = parser.parse_args(argv)
    trees = {"this tree": REPO}
    with tempfile.TemporaryDirectory(prefix="bench_imports_") as tmp:
        if args.against:
            other = Path(tmp) / "rev"
            subprocess.run(
                ["git", "-C", str(REPO), "worktree", "add", "--detach", "--quiet", str(other), args.against], check=True
            )
            trees[args.against] = other
        try:
            for name, tree in trees.items():
                found = package_file(tree)
                if not found.startswith(str(tree)):
                    raise SystemExit(f"{name}: imports {found}, not the tree's own wl_drake")
            times: dict[str, list[float]] = {name: [] for name in trees}
            for _ in range(args.runs):
                for name, tree in trees.items():  # alternating, so a change of machine load hits both
                    times[name].append(run_once(tree))
        finally:
            if args.against:
                subprocess.run(
                    ["git", "-C", str(REPO), "worktree", "remove", "--force", str(trees[args.against])], check=False
                )
    medians = {name: statistics.median(t) for name, t in times.items()}
    for name, t in times.items():
        print(
            f"{name:>12}: wl-drake validate {medians[name]:.2f} s CPU (median of {len(t)}; "
            f"min {min(t):.2f}, max {max(t):.2f})"
        )
    if args.against:
        print(f"ratio this tree / {args.against}: {medians['this tree'] / medians[args.against]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
